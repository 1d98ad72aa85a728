"""The planner's text files (PDDL, score tables, scene-set manifests) read as UTF-8 safely.

The planner imports no other project package, so it decodes on its own the way
``toolsmith.worlds.files`` does for the rest: UTF-8 with a leading byte-order mark allowed, and a
byte that is not UTF-8 is one :class:`PlannerError` naming the file and the byte offset.
"""

from __future__ import annotations

from pathlib import Path

from toolsmith.planner.errors import PlannerError

__all__ = ["read_text"]


def read_text(path: Path, name: str | None = None) -> str:
    """Read a UTF-8 text file (a byte-order mark allowed).

    Args:
        path: The file.
        name: How messages name it (default: the path as given).

    Returns:
        The text, without a byte-order mark.

    Raises:
        PlannerError: The file cannot be read, or is not UTF-8 (file and byte offset named).
    """
    shown = str(path) if name is None else name
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise PlannerError(f"{shown}: cannot read: {exc.strerror or exc}") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        offset = exc.start + (3 if data.startswith(b"\xef\xbb\xbf") else 0)
        raise PlannerError(
            f"{shown}: not UTF-8 text: byte 0x{data[offset : offset + 1].hex()} at byte offset "
            f"{offset} ({exc.reason}); save the file as UTF-8"
        ) from None
