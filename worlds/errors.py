"""Errors raised by the worlds package."""

from __future__ import annotations


class ScenarioError(Exception):
    """Bad world input: a malformed scenario, catalogue or data file (file and field named)."""
