"""A sample of the shipped suites' stored truth, checked again by physics in ``make test``.

One scene of every paper-sim tool and adapt-sim task, spread over the suites: the trial of its
best working pair and of the failing pair that came nearest to working are run again
(:func:`verify_pair` on the copy the trial ran in) and must give the stored outcomes.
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
SAMPLED = ("paper-sim", "adapt-sim")
"""The suites re-verified: one scene of every tool (or adapt task) each. faults-sim is left out:
its trials are paper-sim's, run again on faulted copies, where only the sensors lie."""

pytestmark = pytest.mark.skipif(
    bool(missing_families()),
    reason=f"foreign mesh folders absent ({', '.join(missing_families())}; ../shared/data)",
)


def _sample(suite: str) -> list[tuple[Path, PairOutcome]]:
    """Return (the file it ran in, stored trial) for the sampled trials of the sampled scenes.

    For the i-th tool, its accepted scene number 3i (modulo their count), so the sample is
    spread over the suite rather than its first scenes; in that scene, the best working pair's
    trial and the trial of the failing pair that came nearest to working (among those that
    ran physics), both in copy i modulo the copies.
    """
    folder = SUITES / suite
    manifest = SuiteManifest.read(folder / "manifest.json")
    by_tool: dict[str, list[SceneEntry]] = {}
    for _, entry in manifest.accepted_scenes():
        by_tool.setdefault(str(entry.tool), []).append(entry)
    sample = []
    for i, entries in enumerate(by_tool[tool] for tool in sorted(by_tool)):
        entry = entries[(3 * i) % len(entries)]
        stored = read_verification(folder / str(entry.verification)).verification
        files = [folder / c for c in stored.copies] or [folder / str(entry.file)]
        copy = i % len(files)
        working = sorted((p for p in stored.pairs if p.works), key=lambda p: -p.success_rate)
        ran = [p for p in stored.pairs if not p.works and p.trials[copy].sim_seconds > 0]
        failing = sorted(ran, key=lambda p: -p.success_rate)
        assert working and failing, f"{entry.scenario}: nothing to check on both sides"
        for pair in (working[0], failing[0]):
            sample.append((files[pair.trials[copy].copy], pair.trials[copy]))
    return sample


@pytest.mark.parametrize("suite", SAMPLED)
def test_a_sample_of_the_stored_truth_is_what_physics_says_now(suite: str) -> None:
    sample = _sample(suite)
    assert len(sample) == 2 * (6 if suite == "paper-sim" else 3)
    assert any(t.outcome == "success" for _, t in sample), f"{suite}: no working pair stored"
    for file, trial in sample:
        now = verify_pair(str(file), trial.action_part, trial.handle, trial.tool, 0.0, trial.copy)
        assert now.outcome == trial.outcome, (
            f"{file.name}: {trial.action_part} on {trial.handle} as {trial.tool}: stored "
            f"{trial.outcome}, now {now.outcome} ({now.use_reason or now.join_reason})"
        )
