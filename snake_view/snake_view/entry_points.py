"""The console scripts of this package, each importing its module only when run."""

from snake_common.entry import lazy_main

live_view = lazy_main("snake_view.live_view_node:main")
