"""A sample of the shipped suites' stored truth, checked again by physics in ``make test``.

For the first accepted scene of each built suite, the trials of its best working pair and of
one pair that does not work are run again (:func:`verify_pair` on the copy each trial ran in)
and must give the stored outcomes. A scene of a retired fixed-pair suite was tried once, in the
scene itself: its stored trials are checked the same way there.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from toolsmith.executive.lab.scene_records import read_verification
from toolsmith.executive.lab.scene_verification import PairOutcome, verify_pair
from toolsmith.executive.lab.suite_manifest import SuiteManifest
from toolsmith.worlds.scenario import DATA

SUITES = DATA / "suites"
BUILT = ("paper-sim", "adapt-sim")


def _sample(suite: str) -> list[tuple[Path, PairOutcome]]:
    """Return (the file it ran in, stored trial) for the sampled trials of the first scene."""
    folder = SUITES / suite
    manifest = SuiteManifest.read(folder / "manifest.json")
    _, entry = next(manifest.accepted_scenes())
    stored = read_verification(folder / str(entry.verification)).verification
    working = sorted((p for p in stored.pairs if p.works), key=lambda p: -p.success_rate)
    # A failing pair whose trials ran physics (not one an instant check stops).
    failing = [p for p in stored.pairs if not p.works and all(t.sim_seconds > 0 for t in p.trials)]
    files = [folder / c for c in stored.copies] or [folder / str(entry.file)]
    pairs = [*working[:1], *failing[:1]]
    return [(files[t.copy], t) for pair in pairs for t in pair.trials]


@pytest.mark.parametrize("suite", BUILT)
def test_a_sample_of_the_stored_truth_is_what_physics_says_now(suite: str) -> None:
    sample = _sample(suite)
    assert any(t.outcome == "success" for _, t in sample), f"{suite}: no working pair stored"
    for file, trial in sample:
        now = verify_pair(str(file), trial.action_part, trial.handle, trial.tool, 0.0, trial.copy)
        assert now.outcome == trial.outcome, (
            f"{file.name}: {trial.action_part} on {trial.handle} as {trial.tool}: stored "
            f"{trial.outcome}, now {now.outcome} ({now.use_reason or now.join_reason})"
        )
