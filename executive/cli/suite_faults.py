"""``toolsmith suite faults``: derive a failure-injection suite from a built one, with progress."""

from __future__ import annotations

import argparse
from pathlib import Path

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.progress import progress_bar
from toolsmith.executive.lab.suite_faults import FaultEvent, build_fault_suite, read_source


def suite_faults_command(args: argparse.Namespace) -> int:
    """Write the faulted copy of the ``--from`` suite into ``--out``, one line per scene.

    Returns:
        0 when every scene's designated pair was made trusted-rejected, 1 when some was not.

    Raises:
        ExecutiveError: No source manifest, or ``--out`` is a file (the option is named).
        PerceptionError: The perception models are missing (the message says how to train).
    """
    from rich.console import Console

    from toolsmith.executive.live_scores import load_components
    from toolsmith.perception.model_folder import DEFAULT_MODELS_DIR

    source, out = Path(args.source), Path(args.out)
    if out.exists() and not out.is_dir():
        raise ExecutiveError(f"--out: {out} is a file, expected a folder")
    _, scenes = read_source(source)
    components = load_components(Path(args.models) if args.models else DEFAULT_MODELS_DIR)
    err = Console(stderr=True)
    with progress_bar(err) as progress:
        bar = progress.add_task("scenes", total=len(scenes))

        def on_event(event: FaultEvent) -> None:
            if event.kind == "tried":
                progress.update(bar, description=f"{event.scene}: {event.detail}")
                progress.console.print(f"{event.scene}: tried {event.detail}")
            else:
                progress.advance(bar)
                progress.console.print(f"{event.scene}: {event.kind}: {event.detail}")

        manifest = build_fault_suite(source, out, components, on_event)
    total = len(manifest.scenes)
    print(
        f"{manifest.accepted_count}/{total} scenes accepted in {manifest.seconds or 0.0:.1f} s; "
        f"wrote {out / 'manifest.json'}"
    )
    return 0 if manifest.accepted_count == total else 1
