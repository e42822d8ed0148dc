# States of all modules, head first.
std_msgs/Header header      # stamp: time of the state read; frame_id: "pipe"
ModuleState[] modules       # one entry per module, ordered by id
