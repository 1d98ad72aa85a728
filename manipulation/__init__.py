"""Manipulation: IK, motion planning, trajectories and skills (later issues)."""
