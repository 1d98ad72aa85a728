"""Perception: point clouds, shape descriptors, spectra, grasps (later issues)."""

from worlds.numerics import pin_blas_kernels

pin_blas_kernels()
