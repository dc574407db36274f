"""Other planners run on the same problems, for side-by-side numbers."""
