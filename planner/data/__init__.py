"""Data the planner ships: the default cooking task and its score table.

The paths are exported here so that every command uses the same embedded default.
"""

from __future__ import annotations

from pathlib import Path

DATA_DIR = Path(__file__).resolve().parent
"""This folder."""

DEFAULT_DOMAIN = DATA_DIR / "cooking" / "domain.pddl"
"""The embedded cooking domain."""

DEFAULT_PROBLEM = DATA_DIR / "cooking" / "eggs.pddl"
"""The embedded fried-eggs task, whose spatula must be built."""

DEFAULT_SCORES = DATA_DIR / "scores"
"""The example score tables of the embedded task's ten objects."""

DEFAULT_SET = DATA_DIR / "eggs_set.json"
"""The scene-set manifest binding the embedded task's obj0..obj9 to real objects."""
