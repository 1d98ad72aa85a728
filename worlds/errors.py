"""Errors raised by the worlds package."""

from __future__ import annotations


class ScenarioError(Exception):
    """Bad world input: a scenario, catalogue or data file that is malformed (file and field named)."""
