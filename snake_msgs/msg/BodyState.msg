# Ground truth of the simulated body in the pipe frame "pipe"
# (x along the pipe axis in the direction of travel, y lateral, origin at the start).
std_msgs/Header header                  # stamp: sim time; frame_id: "pipe"
geometry_msgs/Point[] module_positions  # m, centre of each module, head first
float64[] module_headings               # rad, heading of each module's axis from +x, CCW positive
bool[] wall_contact                     # per module: touching a side wall
float64[] normal_force                  # N, wall normal force on each module (sum over walls)
float64[] support_force                 # N, floor normal force on each module (weight, less the wall's lift in a tube)
float64[] friction_force                # N, friction force on each module along x (floor + walls)
float64[] velocity                      # m/s, velocity of each module along x
float64 head_x                          # m, x of the head module's front end
