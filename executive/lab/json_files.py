"""Results and suite files written so that a crash never leaves a half-written one."""

from __future__ import annotations

import json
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
