"""Live view of the snake graph in Foxglove (docs/live_view.md)."""
