"""Manipulation: Panda arm, IK, collision checks, planning, trajectories, execution, grasping."""

from worlds.numerics import pin_blas_kernels

pin_blas_kernels()
