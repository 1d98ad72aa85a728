"""Experiments around the executive: suites, simulated sweeps, the Ray backend and reports."""
