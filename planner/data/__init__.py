"""Data the planner ships: the default cooking task and its score table."""
