"""Re-verify a built suite by physics: does each scene's stored truth still hold?

A suite's truth (which pairs work, in which copies) was decided by the skills and physics of the
code that built it. :func:`reverify_suite` runs every accepted scene's trials again
(:func:`~toolsmith.executive.lab.scene_verification.verify_scene`, the same pairs in the same
copies) and compares each trial's outcome with the stored one. A scene of a retired fixed-pair
suite has no copies: it is verified in its own scenario file as copy 0, where its pairs were
tried. A scene is *kept* when some pair still works and *rejected* otherwise. With ``update``, a
kept scene's verification file is rewritten with the new outcomes, and a rejected scene's
scenario and verification files are moved aside to ``<name>.stale.json`` and
``<name>.verification.stale.json``, its manifest entry is marked not accepted (``stale``) and a
``<name>.rejected.json`` records its draws up to the stored one as rejected, so that
``toolsmith bench sim`` leaves it out and ``toolsmith suite build`` draws it again from the next
attempt.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.progress import SceneEvent
from toolsmith.executive.lab.scene_records import (
    RejectedDraws,
    VerificationFile,
    read_verification,
    write_rejected,
    write_verification,
)
from toolsmith.executive.lab.scene_verification import (
    PairOutcome,
    SceneVerification,
    pair_pool,
    verify_scene,
)
from toolsmith.executive.lab.suite_build import stale_files
from toolsmith.executive.lab.suite_manifest import (
    MANIFEST_FILE,
    UPDATING,
    SceneEntry,
    SuiteManifest,
    WorkingPair,
    read_suite_folder,
)
from toolsmith.worlds.scenario import load_scenario

VerifyEvent = SceneEvent
"""Progress of a re-verification; kinds: ``pair`` (a pair verified), ``scene`` (a scene kept),
``failed`` (a scene no longer accepted)."""

VerifyCallback = Callable[[VerifyEvent], None]


def stored_outcomes(stored: VerificationFile) -> dict[tuple[str, str, str, int], str]:
    """Return (action part, handle, tool, copy) -> outcome of a verification file's trials."""
    return {
        (t.action_part, t.handle, t.tool, t.copy): t.outcome.value
        for pair in stored.verification.pairs
        for t in pair.trials
    }


def _check_update(
    folder: Path, manifest: SuiteManifest, new_parameters: bool, only: frozenset[str] | None
) -> None:
    """Refuse ``--update`` where it would rewrite a truth that is not this code's to rewrite.

    A built suite's truth belongs to the parameters its ``parameters.json`` froze before the
    build: rewriting it under other code would leave the record naming code that did not make
    it, unless ``new_parameters`` says so, for the whole suite (:func:`_replace_parameters`).
    A fault suite's truth is its source's, and its faults were found for the source's pairs: it
    is derived again, not updated.

    Raises:
        ExecutiveError: A fault suite; parameters that differ from the recorded ones without
            ``new_parameters``; ``new_parameters`` for some scenes only.
    """
    from toolsmith.executive.lab.frozen_parameters import check_parameters, frozen_parameters

    if manifest.source_suite is not None:
        raise ExecutiveError(
            f"--update: {folder} is derived from {manifest.source_suite} (suite faults): "
            "verify and update the source, then derive it again with toolsmith suite faults"
        )
    if new_parameters:
        if only is not None:
            raise ExecutiveError(
                "--new-parameters: the whole suite is verified under the new parameters, "
                "not some --scenes"
            )
        _replace_parameters(folder, frozen_parameters())
        return
    check_parameters(folder, frozen_parameters(), "SUITE", hint=(
        "--update would rewrite its truth under other code; run without --update to see what "
        "changed, then with --update --new-parameters to verify the whole suite under this "
        "code (or build it again)"
    ))  # fmt: skip


def _replace_parameters(folder: Path, parameters: Mapping[str, Any]) -> None:
    """Record that the suite's truth is verified again under ``parameters``, before any scene.

    ``parameters.json`` names the code that writes the verifications from now on; the replaced
    record goes to its ``history`` with the date, so the file never names code that did not
    write what follows it.
    """
    from datetime import UTC, datetime

    from toolsmith.executive.lab.frozen_parameters import PARAMETERS_FILE, write_parameters
    from toolsmith.executive.lab.json_files import read_json_if_any

    held = read_json_if_any(folder / PARAMETERS_FILE, "SUITE")
    now = datetime.now(UTC).isoformat(timespec="seconds")
    history = []
    if isinstance(held, dict):
        history = held.pop("history", [])
        if not held.pop(UPDATING, None):  # an unfinished update's record is replaced, not kept
            history = [*history, {
                "replaced": now,
                "by": "toolsmith suite verify --update --new-parameters",
                "parameters": held,
            }]  # fmt: skip
    write_parameters(folder, {**parameters, "history": history, UPDATING: now})


def _finish_parameters(folder: Path) -> None:
    """Mark ``parameters.json`` whole: every scene is verified under its parameters now."""
    from toolsmith.executive.lab.frozen_parameters import PARAMETERS_FILE, write_parameters
    from toolsmith.executive.lab.json_files import read_json_if_any

    held = read_json_if_any(folder / PARAMETERS_FILE, "SUITE")
    if isinstance(held, dict) and held.pop(UPDATING, None) is not None:
        write_parameters(folder, held)


def reverify_suite(
    folder: Path,
    jobs: int = 1,
    update: bool = False,
    on_event: VerifyCallback | None = None,
    only: frozenset[str] | None = None,
    save: Callable[[dict[str, Any]], None] | None = None,
    new_parameters: bool = False,
) -> dict[str, Any]:
    """Verify every accepted scene of the suite in ``folder`` again and compare.

    Args:
        folder: A ``toolsmith suite build`` (or ``suite faults``) folder.
        jobs: Worker processes for the pairs.
        update: Rewrite kept scenes' verifications; move rejected scenes aside.
        on_event: Progress callback.
        only: Only these scenes (names); default every accepted scene.
        save: Called with the report so far (``complete: false``) after every scene, so that
            an interrupted run keeps the scenes it verified.
        new_parameters: With ``update``, verify the whole suite under this code although its
            ``parameters.json`` records other parameters, and record this code's instead (the
            replaced ones in its ``history``).

    Returns:
        The report: per scene whether it is kept and which pairs changed outcome (before and
        now), with the totals and the wall-clock seconds.

    Raises:
        ExecutiveError: No manifest, a malformed entry or verification file, or a scene of
            ``only`` that is not an accepted scene of the suite.
    """
    emit = on_event or (lambda event: None)
    manifest, entries = read_suite_folder(folder, "SUITE", ("scenario", "file", "verification"),
                                          updating_allowed=True)  # fmt: skip
    if new_parameters and not update:
        raise ExecutiveError("--new-parameters: only with --update")
    if only is not None:
        unknown = sorted(only - {entry.scenario for _, entry in entries})
        if unknown:
            raise ExecutiveError(f"--scenes: not accepted scenes of {folder}: {', '.join(unknown)}")
        entries = [(where, entry) for where, entry in entries if entry.scenario in only]
    if update:
        _check_update(folder, manifest, new_parameters, only)
    started = time.perf_counter()
    scenes: list[dict[str, Any]] = []
    with pair_pool(jobs) as pool:
        for where, entry in entries:
            report, verification = _reverify_scene(folder, where, entry, pool, update, emit)
            scenes.append(report)
            if update and not report["kept"]:
                # Written after each scene so that an interrupted update leaves a true manifest.
                manifest = manifest.marked_stale(entry.scenario)
                manifest.write(folder / MANIFEST_FILE)
            elif update and entry.working_pairs is not None:
                # The manifest's truth is the verification's: one fact, one record.
                working = tuple(
                    WorkingPair(str(c.tool), c.action_part, c.handle, round(p.success_rate, 4))
                    for p in verification.working
                    for c in (p.construction,)
                )
                manifest = manifest.with_working_pairs(entry.scenario, working,
                                                       len(verification.pairs))  # fmt: skip
                manifest.write(folder / MANIFEST_FILE)
            if save is not None and len(scenes) < len(entries):
                save(_report(folder, scenes, update, started, complete=False))
    if update and new_parameters:
        _finish_parameters(folder)
    return _report(folder, scenes, update, started, complete=True)


def _report(
    folder: Path, scenes: list[dict[str, Any]], update: bool, started: float, complete: bool
) -> dict[str, Any]:
    """Return the reverification report of the scenes verified so far."""
    return {
        "suite": str(folder),
        "complete": complete,
        "scenes": scenes,
        "kept": sum(1 for s in scenes if s["kept"]),
        "rejected": [s["scenario"] for s in scenes if not s["kept"]],
        "changed_pairs": sum(len(s["changed"]) for s in scenes),
        "updated": update,
        "seconds": round(time.perf_counter() - started, 3),
    }


def _reverify_scene(
    folder: Path,
    where: str,
    entry: SceneEntry,
    pool: Any,
    update: bool,
    emit: VerifyCallback,
) -> tuple[dict[str, Any], SceneVerification]:
    """Verify one scene again; return its report entry and the new verification.

    Its files are updated when asked.
    """
    name = entry.scenario
    scene_file, check_file = folder / str(entry.file), folder / str(entry.verification)
    for path in (scene_file, check_file):
        if not path.is_file():
            raise ExecutiveError(f"{where}: {path}: no such file")
    stored = read_verification(check_file)
    scenario = load_scenario(scene_file)
    before = stored_outcomes(stored)
    # A retired fixed-pair suite's scene has no copies: its pairs were tried in the scene itself.
    copies = [folder / name for name in stored.verification.copies] or [scene_file]
    for path in copies:
        if not path.is_file():
            raise ExecutiveError(f"{where}: {path}: no such file (a copy of the scene)")

    def on_pair(outcome: PairOutcome) -> None:
        emit(VerifyEvent("pair", name, f"{outcome.action_part} on {outcome.handle}: "
                                       f"{outcome.outcome}"))  # fmt: skip

    verification = verify_scene(scenario, copies, pool, on_pair)
    changed = []
    for pair in verification.pairs:
        for trial in pair.trials:
            key = (trial.action_part, trial.handle, trial.tool, trial.copy)
            was = before.get(key)
            if was != trial.outcome:
                changed.append({"action_part": key[0], "handle": key[1], "tool": key[2],
                                "copy": key[3], "before": was, "now": trial.outcome.value,
                                "reason": trial.use_reason or trial.join_reason})  # fmt: skip
    if update:
        _update_files(scene_file, check_file, stored, verification, stale_files(folder, name))
        if not verification.accepted:
            record = rejected_record(name, stored, verification.reason)
            write_rejected(folder / f"{name}.rejected.json", record)
    kind = "scene" if verification.accepted else "failed"
    detail = verification.reason + (f"; {len(changed)} pairs changed" if changed else "")
    emit(VerifyEvent(kind, name, detail))
    report = {"scenario": name, "kept": verification.accepted, "reason": verification.reason,
              "pairs_tried": len(verification.pairs), "trials": verification.trials,
              "working": len(verification.working), "changed": changed,
              "seconds": round(verification.seconds, 3)}  # fmt: skip
    return report, verification


def rejected_record(name: str, stored: VerificationFile, reason: str) -> RejectedDraws:
    """Return the ``.rejected.json`` of a scene no longer accepted, for the build to go on.

    The draws before the stored one were rejected by the build that accepted it, and the stored
    one is rejected now: a later ``suite build`` draws from the next attempt on.
    """
    attempt = stored.attempt or 0
    rejections = [f"attempt {i}: rejected by the build that accepted attempt {attempt}"
                  for i in range(attempt)]  # fmt: skip
    rejections.append(f"attempt {attempt}: no longer accepted by suite verify: {reason}")
    return RejectedDraws(name, tuple(rejections))


def _update_files(
    scene_file: Path,
    check_file: Path,
    stored: VerificationFile,
    verification: SceneVerification,
    stale: tuple[Path, Path],
) -> None:
    """Rewrite a kept scene's verification (keeping its build fields), or move both aside."""
    if verification.accepted:
        # The build's fields (and a faulted scene's faults record) are the stored ones.
        kept = dataclasses.replace(stored, verification=verification)
        write_verification(check_file, kept)
        return
    scene_file.replace(stale[0])
    check_file.replace(stale[1])
