"""Simulated worlds: scenarios, PyBullet tabletop, sensors (later issues)."""

from worlds.numerics import pin_blas_kernels

pin_blas_kernels()
