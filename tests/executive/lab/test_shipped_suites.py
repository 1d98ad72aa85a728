"""The shipped suites' stored truth agrees with the task props as they are now, and with itself.

A suite's ground truth is what physics measured when it was verified; the verdict on each
measurement is the prop's threshold. When a threshold changes, the suites must be verified
again (``toolsmith suite verify``); these tests fail until they are. The manifest's working pairs
are the verification's, each scene holds the foreign objects the issue asks for, and the retired
fixed-pair suites (``retired/``) are checked by the same rule.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from pathlib import Path

import pytest

from toolsmith.executive.lab.scene_records import read_verification
from toolsmith.executive.lab.scene_verification import PairOutcome
from toolsmith.executive.lab.suite_manifest import SceneEntry, SuiteManifest
from toolsmith.manipulation.skills.use import TASK_PROPS
from toolsmith.worlds.catalogue import load_catalogue
from toolsmith.worlds.foreign import missing_families, training_may_see
from toolsmith.worlds.props import PotParams
from toolsmith.worlds.scenario import DATA, load_scenario
from toolsmith.worlds.suites import FOREIGN_PER_SCENE
from toolsmith.worlds.world import World

SUITES = DATA / "suites"
needs_foreign = pytest.mark.skipif(
    bool(missing_families()),
    reason=f"foreign mesh folders absent ({', '.join(missing_families())}; ../shared/data)",
)
BUILT = ("paper-sim", "adapt-sim", "faults-sim")
"""The open-world suites (drawn scenes, truth over perturbed copies)."""
RETIRED = tuple(f"retired/{name}" for name in BUILT)
"""The fixed-pair suites issue 17 retired, kept for the results measured on them."""


def _scenes(suite: str) -> list[tuple[Path, SceneEntry]]:
    """Return (suite folder, manifest entry) of every accepted scene of ``suite``."""
    folder = SUITES / suite
    manifest = SuiteManifest.read(folder / "manifest.json")
    return [(folder, entry) for _, entry in manifest.accepted_scenes()]


def _used_trials(folder: Path, entry: SceneEntry) -> Iterator[PairOutcome]:
    """Yield every stored trial whose use was measured."""
    record = read_verification(folder / str(entry.verification))
    for pair in record.verification.pairs:
        for trial in pair.trials:
            if trial.outcome != "attach_failed" and trial.use_reason:
                yield trial


def _use_measured(trial: PairOutcome) -> dict[str, float]:
    """Return a stored trial's use measurements under the prop's own names."""
    return {k.removeprefix("use."): v for k, v in trial.measured.items() if k.startswith("use.")}


@needs_foreign
@pytest.mark.parametrize("suite", BUILT + RETIRED)
def test_every_stored_use_verdict_is_the_props_verdict_now(suite: str) -> None:
    scenes = _scenes(suite)
    checked = 0
    for folder, entry in scenes:
        scenario_file = folder / str(entry.file)
        with World.create(load_scenario(scenario_file)) as world:
            props = {prop.kind: prop for prop in world.props}
            for trial in _used_trials(folder, entry):
                verdict = props[TASK_PROPS[trial.tool]].judge(_use_measured(trial))
                where = f"{scenario_file.name}: {trial.action_part} on {trial.handle}"
                assert f"(needs {verdict.threshold})" in str(trial.use_reason), where
                assert verdict.success is (trial.outcome == "success"), where
                checked += 1
    assert checked > len(scenes)


@pytest.mark.parametrize("suite", BUILT)
def test_a_manifests_working_pairs_are_its_verifications(suite: str) -> None:
    scenes = _scenes(suite)
    assert len(scenes) >= 25
    for folder, entry in scenes:
        verification = read_verification(folder / str(entry.verification)).verification
        stored = {(p.tool, p.action_part, p.handle): p.success_rate for p in entry.working_pairs}
        physics = {
            (p.construction.tool, p.construction.action_part, p.construction.handle): round(
                p.success_rate, 4
            )
            for p in verification.working
        }
        assert stored == physics and stored, entry.scenario
        assert len(entry.copies) == len(verification.copies) == 3, entry.scenario


@needs_foreign
@pytest.mark.parametrize("suite", ("paper-sim", "adapt-sim"))
def test_every_scene_draws_test_only_foreign_objects(suite: str) -> None:
    catalogue = load_catalogue(foreign=True)
    for folder, entry in _scenes(suite):
        scenario = load_scenario(folder / str(entry.file))
        foreign = [o for o in entry.objects if o.family != "catalogue"]
        assert len(foreign) >= FOREIGN_PER_SCENE, entry.scenario
        assert {o.name for o in entry.objects} == set(scenario.object_names), entry.scenario
        for item in foreign:
            spec = catalogue.spec(item.name)
            assert spec.family == item.family, item.name
            assert not training_may_see(spec.family, spec.source), item.name


def test_the_retired_pots_threshold_lies_between_working_and_failing_ladles() -> None:
    """In the retired suites every designated ladle landed more spheres than needed, every other
    scoop use fewer (the threshold was moved to 2 after measuring them: issue 17's point)."""
    needed = PotParams().min_spheres
    designated, others = [], []
    for suite in ("retired/paper-sim", "retired/adapt-sim"):
        for folder, entry in _scenes(suite):
            document = json.loads((folder / str(entry.verification)).read_text(encoding="utf-8"))
            for pair in document["pairs"]:
                if pair["tool"] == "scoop" and pair.get("use_reason"):
                    count = pair["measured"]["use.spheres_in_bowl"]
                    (designated if pair.get("designated") else others).append(count)
    assert len(designated) >= 20 and others
    assert min(designated) > needed > max(others)


ISSUE_18_SKILLS = [
    f"sources.manipulation/skills/{name}"
    for name in ("__init__.py", "base.py", "context.py", "estimate.py only in the code",
                 "geometry.py", "hold.py", "jaws.py", "join.py", "release.py",
                 "relocate.py only in the code", "results.py", "scan.py", "tool.py")
]  # fmt: skip
"""Issue 18's skill sources (aim at estimates when given, ``aim_at_truth``, relocate, the tip's
and jaws' misses): under truth aim, as suite verification runs, they change no stored trial
re-run by ``benchmarks/truth_unchanged.py``."""

PROP_READING_SKILLS = [
    f"sources.manipulation/skills/{name}"
    for name in ("cooking.py", "prop_estimate.py only in the code", "woodworking.py")
]
"""The props' readings' skill sources: the use skills aim at ``SkillContext.prop_target`` /
``slot_yaw`` / ``prop_carried``, which under truth aim with no prop estimate (suite
verification) call the same ``target_position`` and ``slot_yaw`` of the prop as before, so the
same numbers reach the same motions; ``context.py`` (in :data:`ISSUE_18_SKILLS`) gains them."""

REACH_SKILLS = ["sources.manipulation/skills/transport.py"]
"""The carry at the edge of reach (``transport.RISE_M``, ``_rise``): where the straight rise is
out of reach and the hand is already above the crossing height, it crosses from there instead
of failing; no stored trial changes (``benchmarks/truth_unchanged.py`` at 6728053)."""

SAME_WAYPOINT = "sources.manipulation/trajectory.py"
"""Waypoints within ``SAME_WAYPOINT_RAD`` count as one (a path of microradians, which TOPP-RA
called infeasible, is a rest); no stored trial changes (the same run)."""

SKILL_SOURCES = sorted([*ISSUE_18_SKILLS, *PROP_READING_SKILLS, *REACH_SKILLS])
"""The changed skill sources of both issues, in the order the differences are listed."""

KNOWN_DIFFERENCES = {
    "paper-sim": [
        # issue 18: the skills aim at perception's estimates when the context holds one; suite
        # verification gives none, and the stored trials re-run at issue18b give the same
        # outcomes and measurements (benchmarks/results/truth_unchanged.json)
        "constants.toolsmith.manipulation.skills.estimate only in the code",
        "constants.toolsmith.manipulation.skills.hold.VARIANT_SEED_STEP only in the code",
        "constants.toolsmith.manipulation.skills.jaws.MOUTH_MARGIN_M only in the code",
        "constants.toolsmith.manipulation.skills.join.TIP_MARGIN_M only in the code",
        # the props' readings: PropEstimate's module (no constants), unused under truth aim
        "constants.toolsmith.manipulation.skills.prop_estimate only in the code",
        "constants.toolsmith.manipulation.skills.relocate only in the code",
        "constants.toolsmith.manipulation.skills.transport.RISE_M only in the code",
        # built before the verification's and the build's own sources were digested, and
        # before the meshes and the package versions were recorded (no physics changed)
        "sources.executive/lab/scene_verification.py only in the code",
        "sources.executive/lab/suite_build.py only in the code",
        *SKILL_SOURCES,
        SAME_WAYPOINT,
        "sources.worlds/foreign.py",  # issue 16: shipped YCB copies for Ray workers
        "sources.worlds/props/registry.py",  # ToldProp and told_params added; spawning unchanged
        "sources.worlds/suites.py",  # adapt-sim's cook props moved (no paper-sim scene)
        "sources.worlds/worker_pool.py",  # issue 16: the spawn bootstrap, no physics
        "meshes not recorded in the folder",
        "environment not recorded in the folder",
    ],
    "adapt-sim": [
        # issue 18: the skills aim at perception's estimates when the context holds one; suite
        # verification gives none, and the stored trials re-run at issue18b give the same
        # outcomes and measurements (benchmarks/results/truth_unchanged.json)
        "constants.toolsmith.manipulation.skills.estimate only in the code",
        "constants.toolsmith.manipulation.skills.hold.VARIANT_SEED_STEP only in the code",
        "constants.toolsmith.manipulation.skills.jaws.MOUTH_MARGIN_M only in the code",
        "constants.toolsmith.manipulation.skills.join.TIP_MARGIN_M only in the code",
        # the props' readings: PropEstimate's module (no constants), unused under truth aim
        "constants.toolsmith.manipulation.skills.prop_estimate only in the code",
        "constants.toolsmith.manipulation.skills.relocate only in the code",
        "constants.toolsmith.manipulation.skills.transport.RISE_M only in the code",
        # issue 18: failure_cause moved to executive/failures.py (whole-word "slid", "lost");
        # it names why a trial failed, no outcome depends on it
        "sources.executive/lab/scene_verification.py",
        # suite_build.py changed after the build only in what it refuses (issue 16: dropping
        # scenes, stamping unrecorded folders), not in how a scene or a trial runs
        "sources.executive/lab/suite_build.py",
        *SKILL_SOURCES,
        SAME_WAYPOINT,
        "sources.worlds/foreign.py",  # issue 16: shipped YCB copies for Ray workers
        "sources.worlds/props/registry.py",  # ToldProp and told_params added; spawning unchanged
        "sources.worlds/worker_pool.py",  # issue 16: the spawn bootstrap, no physics
    ],
}
"""How the shipped suites' recorded parameters differ from this code's, and why it is harmless.

A change to a skill, a prop, the drawing or the meshes adds a difference and fails the test
below: the suites' truth must then be verified again (``suite verify --update``), or the
difference added here with the reason it changes no trial."""


DIGESTS_NOW = {
    "executive/lab/scene_verification.py": "efd2547a7b4c",
    "executive/lab/suite_build.py": "99554544be90",
    "manipulation/skills/__init__.py": "7b8f880fb9f6",
    "manipulation/skills/base.py": "0044bca172ed",
    "manipulation/skills/context.py": "60e2a00cfde3",
    "manipulation/skills/cooking.py": "94ad0dab4120",
    "manipulation/skills/geometry.py": "34e81eb40aea",
    "manipulation/skills/hold.py": "92cc2c8f438c",
    "manipulation/skills/jaws.py": "64e287a6fa06",
    "manipulation/skills/join.py": "016d3286164d",
    "manipulation/skills/release.py": "9c1cb45c160d",
    "manipulation/skills/results.py": "00f3d3f2d4bc",
    "manipulation/skills/scan.py": "b649eac788df",
    "manipulation/skills/tool.py": "aaa5f1f86b2c",
    "manipulation/skills/transport.py": "0b41ac2f1775",
    "manipulation/skills/woodworking.py": "c7c89c807de8",
    "manipulation/trajectory.py": "7adaa7fe3720",
    "worlds/foreign.py": "755b1c8c35cf",
    "worlds/props/registry.py": "36c11907c0e2",
    "worlds/suites.py": "fd2fbf2a0902",
    "worlds/worker_pool.py": "ef763b4bd45b",
}
"""The digest (first 12 hex digits) of each changed source the known differences were shown
harmless for: a later change to one of these files fails the test below again."""

_CHANGED = re.compile(r"sources\.(\S+) was '[0-9a-f]+', is '([0-9a-f]+)'")


@needs_foreign
@pytest.mark.parametrize("suite", sorted(KNOWN_DIFFERENCES))
def test_the_shipped_truth_was_verified_under_this_codes_physics(suite: str) -> None:
    from toolsmith.executive.lab.frozen_parameters import frozen_parameters, parameter_differences

    differences = parameter_differences(SUITES / suite, frozen_parameters())
    assert differences is not None
    known = KNOWN_DIFFERENCES[suite]
    assert len(differences) == len(known), differences
    for found, expected in zip(differences, known, strict=True):
        assert found.startswith(expected), differences
        changed = _CHANGED.match(found)
        if changed is not None:
            name, digest = changed.groups()
            assert digest.startswith(DIGESTS_NOW[name]), f"{name} changed again: {found}"
