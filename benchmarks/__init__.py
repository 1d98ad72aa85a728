"""Benchmarks: each module runs with ``python -m benchmarks.NAME`` and writes a results file."""

from toolsmith.worlds.numerics import pin_blas_kernels

# The benchmarks are entry points: the same BLAS kernels as `toolsmith` (see worlds.numerics),
# set before any benchmark module imports numpy.
pin_blas_kernels()
