"""Manipulation: Panda arm, IK, collision checks, planning, trajectories, execution, grasping."""
