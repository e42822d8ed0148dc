"""The console scripts of this package, each importing its module only when run."""

from snake_common.entry import lazy_main

kinematic_sim = lazy_main("snake_sim.kinematic_sim_node:main")
