<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The Fast DDS profile every snake node process starts with (snake_common.dds_profile),
  unless FASTRTPS_DEFAULT_PROFILES_FILE or FASTDDS_DEFAULT_PROFILES_FILE names one of
  your own (then put this max_blocking_time in yours).

  One setting: a writer's max_blocking_time, 1 s instead of Fast DDS's 100 ms.
  rmw_fastrtps answers a service request (and an action goal: its send_goal is a
  service) only once the server has matched the client's response reader, and waits
  for that match max_blocking_time of the response writer; past it the answer is
  dropped ("failed to send response (timeout): client will not receive response",
  ros2/rmw_fastrtps#842) while the request was served: a goal runs that its client
  never hears was accepted. A client that sends as soon as it sees the server does so
  before the server has seen it, and on a loaded machine that took longer than
  100 ms (docs/workspace.md, "Service answers").
  It also bounds how long a KEEP_ALL writer (the player replaying such a topic) blocks
  on a full history before the publish fails.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="snake_stack_writer" is_default_profile="true">
    <qos>
      <reliability>
        <max_blocking_time>
          <sec>1</sec>
          <nanosec>0</nanosec>
        </max_blocking_time>
      </reliability>
    </qos>
  </data_writer>
</profiles>
