"""Typed, path-aware access to parsed JSON so that data-file errors name the file and field."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Collection
from pathlib import Path
from typing import TypeGuard

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.files import decode_text

_FIELD_PREFIX = re.compile(r"[A-Za-z_][\w\[\].]*: ")


def read_json(path: Path) -> object:
    """Parse the JSON file at ``path``.

    Args:
        path: The file.

    Returns:
        The parsed document.

    Raises:
        ScenarioError: If the file cannot be read, is not UTF-8 (the byte offset named) or is
            not valid JSON (file, line and column).
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"{path.name}: cannot read: {exc.strerror}") from exc
    text = decode_text(data, path.name)
    try:
        return json.loads(text)
    except RecursionError:
        raise ScenarioError(f"{path.name}: nested too deeply to read as JSON") from None
    except json.JSONDecodeError as exc:
        raise ScenarioError(
            f"{path.name}:{exc.lineno}:{exc.colno}: invalid JSON: {exc.msg}"
        ) from exc


def _is_number(value: object) -> TypeGuard[int | float]:
    """Return whether ``value`` is a finite JSON number (booleans excluded)."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


class JsonObject:
    """One JSON object plus where it sits, e.g. ``objects.json`` / ``objects[3].parts[0]``."""

    def __init__(self, data: object, file: str, path: str, allowed: Collection[str]) -> None:
        """Check that ``data`` is an object whose keys are all in ``allowed``.

        Args:
            data: The parsed value.
            file: File name for messages.
            path: Field path of ``data`` in the file.
            allowed: The keys this object may have.

        Raises:
            ScenarioError: If ``data`` is not an object or has an unknown key.
        """
        self.file, self.path = file, path
        if not isinstance(data, dict):
            raise self.error(None, f"expected an object, got {data!r}")
        self.data: dict[str, object] = data
        for key in data:
            if key not in allowed:
                raise self.error(key, f"unknown field (allowed: {', '.join(sorted(allowed))})")

    def where(self, key: str | None) -> str:
        """Return the path of ``key`` (or of this object when None)."""
        if key is None:
            return self.path
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str | None, message: str) -> ScenarioError:
        """Return a ScenarioError ``"<file>: <path>.<key>: <message>"``."""
        return ScenarioError(f"{self.file}: {self.where(key)}: {message}")

    def nested(self, exc: ScenarioError) -> ScenarioError:
        """Return ``exc`` (raised by a constructor, ``"field: message"``) under this path."""
        message = str(exc)
        joiner = "." if _FIELD_PREFIX.match(message) and self.path else ": "
        return ScenarioError(f"{self.file}: {self.path}{joiner}{message}")

    def has(self, key: str) -> bool:
        """Return whether ``key`` is present."""
        return key in self.data

    def get(self, key: str) -> object:
        """Return the raw value of a required ``key``."""
        if key not in self.data:
            raise self.error(key, "missing required field")
        return self.data[key]

    def string(self, key: str, default: str | None = None) -> str:
        """Return a non-empty string field (``default`` when absent and given)."""
        if default is not None and key not in self.data:
            return default
        value = self.get(key)
        if not isinstance(value, str) or not value:
            raise self.error(key, f"expected a non-empty string, got {value!r}")
        return value

    def number(self, key: str, default: float | None = None, positive: bool = False) -> float:
        """Return a finite number field, optionally required positive."""
        if default is not None and key not in self.data:
            return default
        value = self.get(key)
        if not _is_number(value) or (positive and value <= 0.0):
            kind = "a positive number" if positive else "a finite number"
            raise self.error(key, f"expected {kind}, got {value!r}")
        return float(value)

    def integer(self, key: str, default: int | None = None) -> int:
        """Return an integer field."""
        if default is not None and key not in self.data:
            return default
        value = self.get(key)
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.error(key, f"expected an integer, got {value!r}")
        return value

    def boolean(self, key: str, default: bool) -> bool:
        """Return a boolean field (``default`` when absent)."""
        value = self.data.get(key, default)
        if not isinstance(value, bool):
            raise self.error(key, f"expected true or false, got {value!r}")
        return value

    def numbers(self, key: str, count: int, positive: bool = False) -> tuple[float, ...]:
        """Return a list field of exactly ``count`` finite (optionally positive) numbers."""
        return self.numbers_in(self.get(key), key, count, positive)

    def numbers_in(
        self, value: object, key: str, count: int, positive: bool = False
    ) -> tuple[float, ...]:
        """Return ``value`` as ``count`` numbers; ``key`` names it (e.g. ``magnets[2]``)."""
        floats = [float(v) for v in value if _is_number(v)] if isinstance(value, list) else []
        ok = isinstance(value, list) and len(floats) == len(value) == count
        if not ok or (positive and any(v <= 0.0 for v in floats)):
            kind = "positive numbers" if positive else "numbers"
            raise self.error(key, f"expected {count} {kind}, got {value!r}")
        return tuple(floats)

    def array(self, key: str) -> list[object]:
        """Return a list field."""
        value = self.get(key)
        if not isinstance(value, list):
            raise self.error(key, f"expected a list, got {value!r}")
        return value
