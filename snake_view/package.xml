<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>snake_view</name>
  <version>0.1.0</version>
  <description>Live view of the graph in Foxglove: a WebSocket server on the Foxglove SDK.</description>
  <maintainer email="snake-stack@example.org">Snake stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>snake_common</exec_depend>
  <!-- the schema text, topic selection and QoS adaptation are the recorder's -->
  <exec_depend>snake_record</exec_depend>
  <!-- rosdistro has no key for the Foxglove SDK's Python wheel; docker/rosdep.yaml
       defines python3-foxglove-sdk (pip). -->
  <exec_depend>python3-foxglove-sdk</exec_depend>
  <!-- On the robot PC the standard bridge does the live view's job
       (docs/live_view.md); depending on it here makes rosdep install it there. -->
  <exec_depend>foxglove_bridge</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <!-- testing.py: the independent Foxglove WebSocket client of the tests. -->
  <test_depend>python3-websockets</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>snake_sim</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>visualization_msgs</test_depend>
  <test_depend>rosgraph_msgs</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
