"""The executive: py_trees behaviours and trees, the runner, plan mapping, monitors and traces.

Its subpackages sit above it: :mod:`toolsmith.executive.lab` (suites, sweeps, reports) and
:mod:`toolsmith.executive.cli` (every command).
"""
