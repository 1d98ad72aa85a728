"""Results and suite files written so that a crash never leaves a half-written one.

Every JSON file goes through :func:`toolsmith.worlds.files.write_atomic` (a temporary file in
the same folder, fsync, rename), so a full disk or a signal keeps the previous file whole.
"""

from __future__ import annotations

import json
import platform
import sys
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from toolsmith.executive.errors import ExecutiveError
from toolsmith.worlds.errors import FileAccessError
from toolsmith.worlds.files import read_text, write_atomic


def read_json_if_any(path: Path, option: str) -> Any:
    """Return the parsed JSON of ``path``, or None when there is no such file.

    Args:
        path: A small record a command keeps in a folder (a build stamp, frozen parameters).
        option: The option that named the folder, at the start of the message.

    Raises:
        ExecutiveError: ``OPTION: PATH: unreadable (why)``: a bad byte, not JSON, nested too deep.
    """
    if not path.is_file():
        return None
    try:
        return json.loads(read_text(path))
    except (FileAccessError, ValueError, RecursionError) as exc:
        raise ExecutiveError(f"{option}: {path}: unreadable ({exc})") from None


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as indented JSON, atomically (:func:`toolsmith.worlds.files.write_atomic`).

    Args:
        path: The file to write; its folder is created if needed.
        data: JSON-ready data (other values are written as their ``str``).

    Raises:
        FileAccessError: The file cannot be written (a full disk: the previous file is kept).
    """
    write_atomic(path, json.dumps(data, indent=1, default=str) + "\n")


def run_header(options: dict[str, Any], identity: dict[str, Any] | None = None) -> dict[str, Any]:
    """Return a results file's description of the run: when, the command, the machine, options.

    Args:
        options: The run's options as stored under ``options``.
        identity: What the file belongs to (:class:`~toolsmith.executive.lab.results_identity.
            RunIdentity` as JSON), checked before a resume; None: left out.

    Returns:
        ``created``, ``command``, ``machine``, ``options`` and ``identity``, JSON-ready.
    """
    header = {
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "command": "toolsmith " + " ".join(sys.argv[1:]),
        "machine": {"python": platform.python_version(), "platform": platform.platform()},
        "options": options,
    }
    if identity is not None:
        header["identity"] = identity
    return header
