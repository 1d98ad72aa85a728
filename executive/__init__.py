"""The executive: CLI and (later) the py_trees behaviour trees."""

from worlds.numerics import pin_blas_kernels

pin_blas_kernels()
