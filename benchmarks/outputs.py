"""The benchmarks' results files: ``--out`` checked before any work, written atomically."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from toolsmith.worlds.errors import FileAccessError
from toolsmith.worlds.files import check_output_file, check_output_folder, write_atomic


def check_out(
    parser: argparse.ArgumentParser, path: Path, option: str = "--out", folder: bool = False
) -> None:
    """Refuse an unwritable results path before the benchmark runs (a usage error, exit 2).

    Args:
        parser: The benchmark's parser (its ``error`` prints the one line and exits 2).
        path: The results file (or, with ``folder``, a folder written into).
        option: The option that gave it.
        folder: Whether ``path`` is a folder rather than a file.
    """
    try:
        (check_output_folder if folder else check_output_file)(path, option)
    except FileAccessError as exc:
        parser.error(str(exc))


def write_text(path: Path, text: str) -> None:
    """Write a results file atomically; a failure is one line and exit code 2, no traceback.

    Args:
        path: The results file (its folder is created if needed).
        text: Its text.

    Raises:
        SystemExit: The file cannot be written (a full disk keeps the previous file).
    """
    try:
        write_atomic(path, text)
    except FileAccessError as exc:
        raise SystemExit(f"error: {exc}") from None


def write_json(path: Path, data: object, indent: int = 1) -> None:
    """Write ``data`` as indented JSON with :func:`write_text`."""
    write_text(path, json.dumps(data, indent=indent) + "\n")
