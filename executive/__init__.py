"""The executive: CLI and (later) the py_trees behaviour trees."""
