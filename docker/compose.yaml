# One service per node. Profiles:
#   docker compose --profile sim up      the simulator stands in for the robot
#   docker compose --profile robot up    the real robot on the RS422 adapter
#   add --profile view                   foxglove_bridge: Foxglove connects to ws://<robot-pc>:8765
#   docker compose run --rm cli ros2 topic list   the ros2 command line, e.g. next to a laptop graph
# Host networking so DDS discovery works with the rest of the lab's graph;
# ROS_DOMAIN_ID comes from the caller's environment.
x-node: &node
  image: snake-stack:latest
  build:
    context: ..
    dockerfile: docker/Dockerfile
  network_mode: host
  ipc: host
  restart: unless-stopped
  environment:
    ROS_DOMAIN_ID: ${ROS_DOMAIN_ID:-0}
    ROS_AUTOMATIC_DISCOVERY_RANGE: ${ROS_AUTOMATIC_DISCOVERY_RANGE:-SUBNET}
  volumes:
    - ../snake_common/config:/config:ro

services:
  gait_planner:
    <<: *node
    profiles: [sim, robot]
    command: ["ros2", "run", "snake_gait", "gait_planner", "--ros-args", "--params-file", "/config/robot.yaml"]

  kinematic_sim:
    <<: *node
    profiles: [sim]
    command: ["ros2", "run", "snake_sim", "kinematic_sim", "--ros-args", "--params-file", "/config/robot.yaml"]

  bus_driver:
    <<: *node
    profiles: [robot]
    # The whole /dev, not one device node: an adapter that is unplugged and
    # replugged comes back as a new node, and the driver reconnects by itself
    # only if the container can see it. Only USB-serial ttys (major 188) and
    # ACM ttys (166) are allowed.
    volumes:
      - ../snake_common/config:/config:ro
      - /dev:/dev
    device_cgroup_rules:
      - "c 188:* rmw"
      - "c 166:* rmw"
    command: ["ros2", "run", "snake_driver", "bus_driver", "--ros-args", "--params-file", "/config/robot.yaml",
              "-p", "driver.port:=${SNAKE_BUS_DEVICE:-/dev/snake_bus}", "-p", "driver.autostart:=true"]

  recorder:
    <<: *node
    profiles: [sim, robot]
    restart: "no"
    volumes:
      - ../snake_common/config:/config:ro
      - ${SNAKE_BAG_DIR:-./bags}:/bags
    command: ["ros2", "run", "snake_record", "recorder", "--ros-args", "--params-file", "/config/robot.yaml",
              "-p", "recorder.output:=/bags"]

  player:
    <<: *node
    profiles: [replay]
    restart: "no"
    volumes:
      - ${SNAKE_BAG_DIR:-./bags}:/bags:ro
    command: ["ros2", "run", "snake_record", "player", "--ros-args", "-p", "player.bag:=/bags/latest"]

  # The robot PC's live view: the standard bridge (docs/live_view.md). It listens
  # on every interface so that a laptop can connect: keep the robot PC on a
  # network you trust, or set FOXGLOVE_ADDRESS=127.0.0.1 and tunnel.
  foxglove_bridge:
    <<: *node
    profiles: [view]
    command: ["ros2", "run", "foxglove_bridge", "foxglove_bridge", "--ros-args",
              "-p", "port:=${FOXGLOVE_PORT:-8765}", "-p", "address:=${FOXGLOVE_ADDRESS:-0.0.0.0}"]

  # The real ros2 command line (the laptop's PyPI wheels carry none), with the
  # stack's interfaces, on the caller's domain and discovery range; the laptop's
  # default range is LOCALHOST, as ros2_ws/setup.sh sets it. UDP only: Fast DDS'
  # shared memory does not reach across the container's user and /dev/shm.
  #   docker compose -f docker/compose.yaml run --rm cli ros2 topic list
  cli:
    <<: *node
    profiles: [cli]
    restart: "no"
    stdin_open: true
    tty: true
    environment:
      ROS_DOMAIN_ID: ${ROS_DOMAIN_ID:-0}
      ROS_AUTOMATIC_DISCOVERY_RANGE: ${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
      FASTDDS_BUILTIN_TRANSPORTS: UDPv4
    command: ["bash"]
