"""The console scripts of this package, each importing its module only when run."""

from snake_common.entry import lazy_main

bus_driver = lazy_main("snake_driver.bus_driver_node:main")
bus_emulator = lazy_main("snake_driver.emulator:main")
