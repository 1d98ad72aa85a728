"""``toolsmith suite verify``: verify a built suite's scenes again by physics, with progress."""

from __future__ import annotations

import argparse
from pathlib import Path

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.json_files import write_json_atomic
from toolsmith.executive.lab.progress import progress_bar
from toolsmith.executive.lab.suite_verify import VerifyEvent, reverify_suite


def suite_verify_command(args: argparse.Namespace) -> int:
    """Verify the suite in SUITE again, print what changed and write the report.

    Returns:
        0 when every scene is still accepted, 1 when some is not.

    Raises:
        ExecutiveError: On bad arguments or a malformed suite (the option or file is named).
    """
    from rich.console import Console

    folder = Path(args.suite)
    if args.jobs < 1:
        raise ExecutiveError(f"--jobs must be >= 1, got {args.jobs}")
    out = Path(args.out) if args.out else folder / "reverification.json"
    if not out.parent.is_dir():
        raise ExecutiveError(f"--out: {out.parent}: no such folder")
    err = Console(stderr=True)
    with progress_bar(err) as progress:
        bar = progress.add_task("scenes", total=None)

        def on_event(event: VerifyEvent) -> None:
            if event.kind == "pair":
                progress.update(bar, description=f"{event.scene}: {event.detail}")
            else:
                progress.advance(bar)
                progress.console.print(f"{event.scene}: {event.kind}: {event.detail}")

        only = frozenset(n.strip() for n in args.scenes.split(",")) if args.scenes else None
        report = reverify_suite(folder, args.jobs, args.update, on_event, only)
    write_json_atomic(out, report)
    total = len(report["scenes"])
    print(
        f"{report['kept']}/{total} scenes still accepted, {report['changed_pairs']} pair "
        f"outcomes changed, in {report['seconds']:.1f} s; wrote {out}"
    )
    if report["rejected"]:
        moved = " (moved aside as .stale.json; `toolsmith suite build` draws them again)"
        print(f"no longer accepted: {', '.join(report['rejected'])}{moved if args.update else ''}")
    return 0 if not report["rejected"] else 1
