"""A suite scene's verification and rejected-draws files, each read and written as a typed value.

``<scene>.verification.json`` holds a :class:`~toolsmith.executive.lab.scene_verification.
SceneVerification` plus the build's fields (``attempt``, ``scene_seconds``, ``rejected_draws``:
why every earlier draw was rejected) and, for a faulted scene, the ``faults`` record of ``suite
faults``; :class:`VerificationFile` is it, :func:`read_verification` and
:func:`write_verification` its one reader and writer. ``<scene>.rejected.json`` records the draws
rejected so far (a resumed build draws on from there); :class:`RejectedDraws` is it. Keys are
written in a fixed order, so a file of this format read and written again is byte-identical. A
retired fixed-pair suite's file (with ``designated``) is read as each pair one trial in the scene
itself, and written back in this format.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from toolsmith.executive.errors import ExecutiveError
from toolsmith.executive.lab.json_files import write_json_atomic
from toolsmith.executive.lab.scene_verification import PairOutcome, PairTruth, SceneVerification
from toolsmith.worlds.errors import FileAccessError
from toolsmith.worlds.files import decode_text
from toolsmith.worlds.scenario import Construction

_MISSING = object()


class _Fields:
    """Typed access to one JSON object's fields; errors name the file and the field."""

    def __init__(self, data: object, where: str) -> None:
        """Keep ``data`` (which must be an object) and where it is, for messages.

        Raises:
            ExecutiveError: When ``data`` is not an object.
        """
        if not isinstance(data, dict):
            raise ExecutiveError(f"{where}: expected an object, got {type(data).__name__}")
        self.data: dict[str, Any] = data
        self.where = where

    def error(self, key: str, why: str) -> ExecutiveError:
        """Return the error for field ``key``."""
        return ExecutiveError(f"{self.where}: {key}: {why}")

    def get(self, key: str, required: bool = True) -> Any:
        """Return field ``key``, :data:`_MISSING` when absent and not required."""
        if key not in self.data:
            if required:
                raise self.error(key, "missing required field")
            return _MISSING
        return self.data[key]

    def string(self, key: str, required: bool = True, none: bool = False) -> Any:
        """Return a string field (None allowed when ``none``)."""
        value = self.get(key, required)
        if value is _MISSING or (none and value is None) or isinstance(value, str):
            return value
        raise self.error(key, f"expected a string, got {value!r}")

    def number(self, key: str, required: bool = True) -> Any:
        """Return a number field, as written (an int stays an int)."""
        value = self.get(key, required)
        if value is _MISSING or (isinstance(value, int | float) and not isinstance(value, bool)):
            return value
        raise self.error(key, f"expected a number, got {value!r}")

    def boolean(self, key: str) -> bool:
        """Return a required boolean field."""
        value = self.get(key)
        if isinstance(value, bool):
            return value
        raise self.error(key, f"expected true or false, got {value!r}")

    def strings(self, key: str, required: bool = True) -> Any:
        """Return a list-of-strings field as a tuple."""
        value = self.get(key, required)
        if value is _MISSING:
            return value
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self.error(key, f"expected a list of strings, got {value!r}")
        return tuple(value)

    def objects(self, key: str) -> list[Any]:
        """Return a required list field."""
        value = self.get(key)
        if not isinstance(value, list):
            raise self.error(key, f"expected a list, got {value!r}")
        return value


@dataclass(frozen=True)
class VerificationFile:
    """A scene's ``<scene>.verification.json``.

    Attributes:
        verification: The physics verification.
        settle_s: The settled-world check's idle time as written (s), None without one.
        attempt: The accepted draw's attempt (``suite build``), None when absent.
        scene_seconds: Wall-clock time of the scene's build (s), None when absent.
        excluded_distractors: A retired suite's distractors left out of the draw, or None.
        faults: The ``suite faults`` record of a faulted scene, None otherwise.
        rejections: Why each draw before the accepted one was rejected, None when absent.
    """

    verification: SceneVerification
    settle_s: float | None = None
    attempt: int | None = None
    scene_seconds: float | None = None
    excluded_distractors: tuple[str, ...] | None = None
    faults: Mapping[str, Any] | None = None
    rejections: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        """Check the build fields.

        Raises:
            ValueError: Naming the field.
        """
        if self.attempt is not None and self.attempt < 0:
            raise ValueError(f"attempt: expected >= 0, got {self.attempt}")
        if self.faults is not None and not isinstance(self.faults, Mapping):
            raise ValueError(f"faults: expected an object, got {self.faults!r}")

    def to_json(self) -> dict[str, Any]:
        """Return the file's document (absent fields left out)."""
        document = self.verification.to_json()
        extra = {
            "attempt": self.attempt,
            "scene_seconds": self.scene_seconds,
            "excluded_distractors": (
                list(self.excluded_distractors) if self.excluded_distractors is not None else None
            ),
            "faults": dict(self.faults) if self.faults is not None else None,
            "rejected_draws": list(self.rejections) if self.rejections is not None else None,
        }
        document.update({k: v for k, v in extra.items() if v is not None})
        return document

    @classmethod
    def from_json(cls, data: object, where: str) -> VerificationFile:
        """Return the file read from its parsed JSON ``data``.

        Raises:
            ExecutiveError: On a missing or mistyped field (``where: FIELD: why``).
        """
        fields = _Fields(data, where)
        if "designated" in fields.data:
            copies, pairs = _legacy_pairs(fields, where)
        else:
            copies = fields.strings("copies")
            raw_pairs = fields.objects("pairs")
            pairs = tuple(_pair_truth(raw, f"{where}: pairs[{i}]")
                          for i, raw in enumerate(raw_pairs))  # fmt: skip
        verification = SceneVerification(
            fields.string("scenario"), copies, pairs, fields.boolean("accepted"),
            fields.string("reason"), fields.number("seconds"),
        )  # fmt: skip
        settle_s = None
        attempt = fields.number("attempt", required=False)
        if attempt is not _MISSING and not isinstance(attempt, int):
            raise fields.error("attempt", f"expected an integer, got {attempt!r}")
        faults = fields.get("faults", required=False)
        if faults is not _MISSING and not isinstance(faults, dict):
            raise fields.error("faults", f"expected an object, got {faults!r}")
        try:
            return cls(
                verification,
                settle_s,
                _absent(attempt),
                _absent(fields.number("scene_seconds", required=False)),
                _absent(fields.strings("excluded_distractors", required=False)),
                _absent(faults),
                _absent(fields.strings("rejected_draws", required=False)),
            )
        except ValueError as exc:
            raise ExecutiveError(f"{where}: {exc}") from None


def _absent(value: Any) -> Any:
    """Return None for :data:`_MISSING`, else ``value``."""
    return None if value is _MISSING else value


def _legacy_pairs(fields: _Fields, where: str) -> tuple[tuple[str, ...], tuple[PairTruth, ...]]:
    """Read a retired fixed-pair suite's file: each pair tried once, in the scene itself.

    Its ``designated`` pair and settled-world check are not part of the truth any more: the
    truth is every pair that worked (the designated one, in an accepted scene).
    """
    designated = _Fields(fields.get("designated"), f"{where}: designated")
    tool = designated.string("tool")
    pairs = []
    for i, raw in enumerate(fields.objects("pairs")):
        trial = _legacy_trial(raw, f"{where}: pairs[{i}]", tool)
        pairs.append(PairTruth(trial.construction, (trial,)))
    return (), tuple(pairs)


def _legacy_trial(data: object, where: str, default_tool: str) -> PairOutcome:
    """Return one pair of a retired suite's file (files before adaptability name no tool)."""
    fields = _Fields(data, where)
    tool = fields.string("tool", required=False)
    construction = Construction(fields.string("action_part"), fields.string("handle"),
                                default_tool if tool is _MISSING else tool)  # fmt: skip
    return _trial({**fields.data, "copy": 0}, where, construction)


def _pair_truth(data: object, where: str) -> PairTruth:
    """Return one pair's record: the construction and its trials."""
    fields = _Fields(data, where)
    construction = Construction(fields.string("action_part"), fields.string("handle"),
                                fields.string("tool"))  # fmt: skip
    trials = tuple(
        _trial(raw, f"{where}: trials[{i}]", construction)
        for i, raw in enumerate(fields.objects("trials"))
    )
    return PairTruth(construction, trials)


def _trial(data: object, where: str, construction: Construction) -> PairOutcome:
    """Return one trial's outcome."""
    fields = _Fields(data, where)
    measured = fields.get("measured")
    if not isinstance(measured, dict) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in measured.values()
    ):
        raise fields.error("measured", f"expected an object of name -> number, got {measured!r}")
    copy = fields.number("copy")
    if not isinstance(copy, int) or copy < 0:
        raise fields.error("copy", f"expected an integer >= 0, got {copy!r}")
    try:
        return PairOutcome(
            construction.action_part,
            construction.handle,
            fields.string("kind"),
            fields.string("outcome"),
            str(construction.tool),
            fields.string("join_reason"),
            fields.string("use_reason", none=True),
            measured,
            fields.number("seconds"),
            fields.number("sim_seconds"),
            copy,
        )
    except ValueError as exc:
        raise ExecutiveError(f"{where}: {exc}") from None


@dataclass(frozen=True)
class RejectedDraws:
    """A scene's ``<scene>.rejected.json``: the draws no build accepted.

    Attributes:
        scenario: The scene's name.
        rejections: Why each draw was rejected, in attempt order (``attempt N: why``).
        excluded: The distractors the next draw leaves out, sorted.
    """

    scenario: str
    rejections: tuple[str, ...]
    excluded: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        """Check the fields.

        Raises:
            ValueError: Naming the field.
        """
        if not self.scenario:
            raise ValueError("scenario: expected a name")
        if list(self.excluded) != sorted(self.excluded):
            raise ValueError(f"excluded: expected sorted names, got {list(self.excluded)}")

    def to_json(self) -> dict[str, Any]:
        """Return the file's document."""
        return {
            "scenario": self.scenario,
            "rejections": list(self.rejections),
            "excluded": list(self.excluded),
        }

    @classmethod
    def from_json(cls, data: object, where: str) -> RejectedDraws:
        """Return the record read from its parsed JSON ``data``.

        Raises:
            ExecutiveError: On a missing or mistyped field (``where: FIELD: why``).
        """
        fields = _Fields(data, where)
        try:
            return cls(fields.string("scenario"), fields.strings("rejections"),
                       fields.strings("excluded"))  # fmt: skip
        except ValueError as exc:
            raise ExecutiveError(f"{where}: {exc}") from None


def _read_json(path: Path) -> object:
    """Return the parsed JSON of ``path``.

    Raises:
        ExecutiveError: No such file or not JSON (``FILE: why``).
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ExecutiveError(f"{path}: cannot read: {exc.strerror}") from None
    try:
        return json.loads(decode_text(data, str(path)))
    except FileAccessError as exc:
        raise ExecutiveError(str(exc)) from None
    except RecursionError:
        raise ExecutiveError(f"{path}: nested too deeply to read as JSON") from None
    except json.JSONDecodeError as exc:
        raise ExecutiveError(f"{path}: not JSON: {exc}") from None


def read_verification(path: Path) -> VerificationFile:
    """Read a scene's verification file.

    Raises:
        ExecutiveError: No such file, not JSON, or a bad field (``FILE: FIELD: why``).
    """
    return VerificationFile.from_json(_read_json(path), str(path))


def write_verification(path: Path, record: VerificationFile) -> None:
    """Write a scene's verification file (atomically, as every suite file is written)."""
    write_json_atomic(path, record.to_json())


def read_rejected(path: Path) -> RejectedDraws:
    """Read a scene's rejected-draws file.

    Raises:
        ExecutiveError: No such file, not JSON, or a bad field (``FILE: FIELD: why``).
    """
    return RejectedDraws.from_json(_read_json(path), str(path))


def write_rejected(path: Path, record: RejectedDraws) -> None:
    """Write a scene's rejected-draws file (atomically)."""
    write_json_atomic(path, record.to_json())
