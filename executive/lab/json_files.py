"""Results and suite files written so that a crash never leaves a half-written one."""

from __future__ import annotations

import json
import platform
import sys
from datetime import UTC, datetime
from pathlib import Path
from typing import Any


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as indented JSON to a temporary file beside ``path``, then rename it over.

    Args:
        path: The file to write; its folder is created if needed.
        data: JSON-ready data (other values are written as their ``str``).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=str) + "\n", encoding="utf-8")
    tmp.replace(path)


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
