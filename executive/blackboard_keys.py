"""The executive's blackboard keys, their defaults, and READ/WRITE registration.

Every key lives under ``/toolsmith``. A behaviour registers each key it uses with
:func:`register` (py_trees then refuses an unregistered read or write), and the runner resets
the blackboard with :func:`reset_blackboard` before a run, so runs in one process never see
each other's values.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from types import MappingProxyType

import py_trees

NAMESPACE = "/toolsmith"

SCENE = f"{NAMESPACE}/scene"
"""Mapping[str, SceneObject]: the perceived objects by name (with spectra once scanned)."""

SUPPORT = f"{NAMESPACE}/support"
"""TablePlane | None: the table plane perception found under the objects."""

SCORES = f"{NAMESPACE}/scores"
"""LiveScoreSource | None: the feature scores from live perception, once scored."""

STATE = f"{NAMESPACE}/state"
"""int: the believed symbolic state (a fact bitset of the grounded task)."""

PLAN = f"{NAMESPACE}/plan"
"""CurrentPlan | None: the plan whose subtree runs."""

FAILURE = f"{NAMESPACE}/failure"
"""ActionFailure | None: a failed plan step waiting for the repair (release, home, replan)."""

ATTEMPTS = f"{NAMESPACE}/attempts"
"""tuple[AttemptRecord, ...]: every construction attempt so far."""

EXHAUSTED = f"{NAMESPACE}/exhausted"
"""bool: the planner found no construction left to try."""

ABORT = f"{NAMESPACE}/abort"
"""bool: the operator answered a proposal with abort."""

EXPANDED = f"{NAMESPACE}/expanded"
"""int: nodes expanded by every search of the run."""

SEARCHES = f"{NAMESPACE}/searches"
"""tuple[SearchRecord, ...]: every search of the run (and every edited plan), in order."""

OUTCOME = f"{NAMESPACE}/outcome"
"""RunOutcome | None: why the run stopped, once it has."""

PROP_AREAS = f"{NAMESPACE}/prop_areas"
"""tuple[PropArea, ...]: where each prop stands and how far it reaches (the first frame)."""

PROP_READINGS = f"{NAMESPACE}/prop_readings"
"""Mapping[str, PropReading]: each task prop's moving part as the latest camera frame showed it
(prop kind -> reading; an unread one says why)."""

DEFAULTS: Mapping[str, object] = MappingProxyType(
    {
        SCENE: MappingProxyType({}),
        SUPPORT: None,
        SCORES: None,
        STATE: 0,
        PLAN: None,
        FAILURE: None,
        ATTEMPTS: (),
        EXHAUSTED: False,
        ABORT: False,
        EXPANDED: 0,
        SEARCHES: (),
        OUTCOME: None,
        PROP_AREAS: (),
        PROP_READINGS: MappingProxyType({}),
    }
)
"""Every key and its value at the start of a run (STATE is set to the task's initial state)."""

READ = py_trees.common.Access.READ
WRITE = py_trees.common.Access.WRITE


def register(
    behaviour: py_trees.behaviour.Behaviour,
    reads: Iterable[str] = (),
    writes: Iterable[str] = (),
) -> py_trees.blackboard.Client:
    """Attach a blackboard client to ``behaviour`` with the given keys registered.

    Args:
        behaviour: The behaviour (its name names the client).
        reads: Keys it reads only.
        writes: Keys it writes (and may read).

    Raises:
        KeyError: A key that is not one of :data:`DEFAULTS`.
    """
    client = behaviour.attach_blackboard_client(name=behaviour.name)
    writes = tuple(writes)
    for key in (*reads, *writes):
        if key not in DEFAULTS:
            raise KeyError(f"unknown blackboard key {key!r} (known: {', '.join(DEFAULTS)})")
    for key in reads:
        if key not in writes:
            client.register_key(key=key, access=READ)
    for key in writes:
        client.register_key(key=key, access=WRITE)
    return client


def reset_blackboard(initial_state: int = 0) -> None:
    """Clear the blackboard and write every key's default (STATE = ``initial_state``)."""
    py_trees.blackboard.Blackboard.clear()
    writer = py_trees.blackboard.Client(name="reset")
    for key, value in DEFAULTS.items():
        writer.register_key(key=key, access=WRITE)
        writer.set(key, initial_state if key == STATE else value)
    writer.unregister(clear=False)
