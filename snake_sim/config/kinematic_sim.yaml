# kinematic_sim's own parameters (sim.*), defaults; snake_sim/snake_sim/settings.py is the source
# (snake_sim/test/test_sim_models.py checks they agree). Use with the shared robot.yaml:
#   kinematic_sim --ros-args --params-file snake_common/config/robot.yaml --params-file <this>
/**:
  ros__parameters:
    sim:
      mode: "auto"  # realtime: wall-clock timer; fast: owns /clock, steps as fast as the graph keeps up; auto: fast when use_sim_time is true
      rate_hz: 100.0  # model steps per second of (sim) time [Hz]
      real_time_factor: 0.0  # fast mode: maximum sim time per wall time, 0 = as fast as the graph keeps up
      lock_timeout: 0.2  # fast mode: wall time to wait for joint_commands of the current sim time before stepping anyway [s]
      hold_until_release: false  # fast mode: at the start and after ~/reset, sim time stands still (the state repeated) until ~/release
      wait_for_commands: true  # fast mode: sim time starts only once a joint_commands publisher exists, and goes no further than one command period until its first command arrives
      first_command_timeout: 10.0  # fast mode: wall time a new commander may take for its first command before sim time runs on without it [s]
      consumer_timeout: 2.0  # fast mode: wall time to wait for every registered consumer (a step_received publisher, e.g. the recorder) to take the current step before stepping anyway [s]
      consumers: 0  # fast mode: sim time starts only once this many consumers publish step_received and have reported (the experiment runner: 1, its recorder)
      start_x: 0.0  # x of the head's front at reset [m]
      obstacle_x: 2.0  # x of the pipe end or obstacle the head sensor sees [m]
      range_min: 0.1  # head sensor minimum range [m]
      range_max: 0.8  # head sensor maximum range [m]
      range_noise: 0.002  # head sensor noise (standard deviation) [m]
      seed: 0  # seed of the sensor noise
      servo_band: 0.05  # servo position error at which it reaches its stall torque (proportional band) [rad]
      statics: "coupled"  # coupled: one convex program per step (joints, floor and walls together, friction in the joint torques); decoupled: the v1 lateral-then-axial pair (rigid limit)
      tube_model: "wedge"  # circular tube, coupled statics: wedge = v1's fixed-height side contact with the lagged wedge; roll = each support section rolls on its two lower corners about the pipe axis, gravity restoring (docs/sim.md, Roll in the tube)
      wall_friction: "lagged"  # coupled statics: relaxed = Anitescu's cone (a sliding wall contact moves off the wall by mu times its slip per step, which makes a slipping anchor's slide depend on the step); lagged = exact Coulomb on the last step's wall normal force (docs/sim.md, Wall friction)
      solver: "clarabel_reuse"  # backend of the coupled step's program (docs/sim.md Numerics): clarabel_reuse: one Clarabel solver per sparsity pattern, its data updated each step; clarabel: a new Clarabel solver per program (the reference)
      linear_stiffness: 0.0  # axial stiffness of a linear joint beyond its play (gear train, lead-screw nut, mount); 0 = rigid (default: no measured value; 2e4 is an engineering estimate) [N/m]
      linear_backlash: 0.0  # total axial play of a compliant linear joint (L12 datasheet: 0.00025, 0.25 mm mechanical backlash; default 0, see docs/sim.md Joints) [m]
      linear_rated_voltage: 6.0  # voltage the linear actuator's force/speed are rated at; 0 = not scaled with linear_supply_voltage [V]
      friction_backward_scale: 1.0  # friction for motion towards -x relative to +x (1 = symmetric)
      command_timeout: 0.0  # hold (log) when joint_commands are older than this; 0 = never stale [s]
