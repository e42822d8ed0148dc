"""The console scripts of this package, each importing its module only when run."""

from snake_common.entry import lazy_main

recorder = lazy_main("snake_record.recorder_node:main")
player = lazy_main("snake_record.player_node:main")
snake_bag = lazy_main("snake_record.cli:main")
