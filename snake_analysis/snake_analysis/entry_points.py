"""The console scripts of this package, each importing its module only when run."""

from snake_common.entry import lazy_main

snake_experiment = lazy_main("snake_analysis.cli:experiment_entry")
snake_analyze = lazy_main("snake_analysis.cli:analyze_entry")
