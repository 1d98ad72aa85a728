"""Errors raised by the manipulation package."""

from __future__ import annotations


class ManipulationError(Exception):
    """Bad manipulation input (invalid limits, a joint that does not exist, ...).

    Expected outcomes such as an unreachable pose or a failed grasp are results, not errors.
    """
