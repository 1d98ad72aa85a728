"""A sample of the shipped suites' stored truth, checked again by physics in ``make test``.

For the first accepted scene of the first and the last tool of paper-sim and adapt-sim, and of
faults-sim's first tool, the trials of the best working pair and of one pair that does not work
(and ran physics) are run again (:func:`verify_pair` on the copy each trial ran in) and must give
the stored outcomes.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from toolsmith.executive.lab.scene_records import read_verification
from toolsmith.executive.lab.scene_verification import PairOutcome, verify_pair
from toolsmith.executive.lab.suite_manifest import SceneEntry, SuiteManifest
from toolsmith.worlds.foreign import missing_families
from toolsmith.worlds.scenario import DATA

SUITES = DATA / "suites"
SAMPLED = {"paper-sim": 2, "adapt-sim": 2, "faults-sim": 1}
"""Scenes re-verified per suite: the first accepted scene of the first and the last tool
(a fault suite's trials are its source's, run again on its faulted copies: sensors only lie)."""

pytestmark = pytest.mark.skipif(
    bool(missing_families()),
    reason=f"foreign mesh folders absent ({', '.join(missing_families())}; ../shared/data)",
)


def _sample(suite: str) -> list[tuple[Path, PairOutcome]]:
    """Return (the file it ran in, stored trial) for the sampled trials of the sampled scenes."""
    folder = SUITES / suite
    manifest = SuiteManifest.read(folder / "manifest.json")
    firsts: dict[str, SceneEntry] = {}
    for _, entry in manifest.accepted_scenes():
        firsts.setdefault(str(entry.tool), entry)
    tools = list(firsts)
    chosen = [firsts[t] for t in dict.fromkeys([tools[0], tools[-1]][: SAMPLED[suite]])]
    sample = []
    for entry in chosen:
        stored = read_verification(folder / str(entry.verification)).verification
        working = sorted((p for p in stored.pairs if p.works), key=lambda p: -p.success_rate)
        # A failing pair whose trials ran physics (not one an instant check stops).
        failing = [p for p in stored.pairs
                   if not p.works and all(t.sim_seconds > 0 for t in p.trials)]  # fmt: skip
        assert working and failing, f"{entry.scenario}: nothing to check on both sides"
        files = [folder / c for c in stored.copies] or [folder / str(entry.file)]
        sample += [(files[t.copy], t) for pair in (working[0], failing[0]) for t in pair.trials]
    return sample


@pytest.mark.parametrize("suite", SAMPLED)
def test_a_sample_of_the_stored_truth_is_what_physics_says_now(suite: str) -> None:
    sample = _sample(suite)
    assert any(t.outcome == "success" for _, t in sample), f"{suite}: no working pair stored"
    for file, trial in sample:
        now = verify_pair(str(file), trial.action_part, trial.handle, trial.tool, 0.0, trial.copy)
        assert now.outcome == trial.outcome, (
            f"{file.name}: {trial.action_part} on {trial.handle} as {trial.tool}: stored "
            f"{trial.outcome}, now {now.outcome} ({now.use_reason or now.join_reason})"
        )
