# Robot-PC image: the snake stack built natively on ROS 2 Jazzy.
#   docker build -f docker/Dockerfile -t snake-stack .      (from the repository root)
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ENV DEBIAN_FRONTEND=noninteractive \
    PIP_BREAK_SYSTEM_PACKAGES=1 \
    ROS_DISTRO=jazzy
WORKDIR /ws

# Dependencies first, from the package manifests alone, so that a code change
# does not invalidate this layer. Keys with no entry in rosdistro (the Python
# mcap writer, the Foxglove SDK) come from our own rosdep source; snake_view's
# manifest also brings ros-jazzy-foxglove-bridge, the robot PC's live view.
COPY docker/rosdep.yaml /etc/ros/rosdep/snake.yaml
COPY snake_msgs/package.xml src/snake_msgs/package.xml
COPY snake_common/package.xml src/snake_common/package.xml
COPY snake_gait/package.xml src/snake_gait/package.xml
COPY snake_sim/package.xml src/snake_sim/package.xml
COPY snake_driver/package.xml src/snake_driver/package.xml
COPY snake_record/package.xml src/snake_record/package.xml
COPY snake_analysis/package.xml src/snake_analysis/package.xml
COPY snake_view/package.xml src/snake_view/package.xml
RUN echo "yaml file:///etc/ros/rosdep/snake.yaml" > /etc/ros/rosdep/sources.list.d/10-snake.list \
    && apt-get update \
    && rosdep update --rosdistro "${ROS_DISTRO}" \
    && rosdep install --from-paths src --ignore-src --rosdistro "${ROS_DISTRO}" -y \
    && rm -rf /var/lib/apt/lists/*

COPY snake_msgs src/snake_msgs
COPY snake_common src/snake_common
COPY snake_gait src/snake_gait
COPY snake_sim src/snake_sim
COPY snake_driver src/snake_driver
COPY snake_record src/snake_record
COPY snake_analysis src/snake_analysis
COPY snake_view src/snake_view
RUN . "/opt/ros/${ROS_DISTRO}/setup.sh" \
    && colcon build --install-base /opt/snake --cmake-args -DBUILD_TESTING=OFF \
    && rm -rf build log

COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["bash"]
