"""The console scripts of this package, each importing its module only when run."""

from snake_common.entry import lazy_main

gait_planner = lazy_main("snake_gait.gait_planner_node:main")
