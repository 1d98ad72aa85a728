"""The common shape of a task prop: its parameters, its physical check and the base class."""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar, TypeVar

import numpy as np
import pybullet as p

from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.pose import Pose


@dataclass(frozen=True)
class PropCheck:
    """The outcome of a prop's physical success check.

    Attributes:
        success: whether the measured physics state meets the threshold.
        measured: quantity name -> value read from the physics state (units in the names).
        threshold: a human-readable statement of what success requires.
    """

    success: bool
    measured: dict[str, float]
    threshold: str

    def __post_init__(self) -> None:
        """Check the types and that every measured value is a finite number."""
        if not isinstance(self.success, bool):
            raise ScenarioError(f"PropCheck.success: expected a bool, got {self.success!r}")
        if not isinstance(self.threshold, str) or not self.threshold:
            raise ScenarioError("PropCheck.threshold: expected a non-empty string")
        measured = {str(k): float(v) for k, v in self.measured.items()}
        bad = [k for k, v in measured.items() if not math.isfinite(v)]
        if bad:
            raise ScenarioError(f"PropCheck.measured: non-finite values for {bad}")
        object.__setattr__(self, "measured", measured)


@dataclass(frozen=True)
class PropParams:
    """Base of every prop's parameters: numbers only, validated on construction.

    Every field must be a finite number (an ``int`` where annotated so) and strictly positive,
    except the fields a subclass lists in ``MAY_BE_ZERO`` (non-negative) or ``ANY_SIGN``.
    """

    MAY_BE_ZERO: ClassVar[frozenset[str]] = frozenset()
    ANY_SIGN: ClassVar[frozenset[str]] = frozenset()

    def __post_init__(self) -> None:
        """Check every field's type and sign, then the subclass's relations between fields."""
        for field in dataclasses.fields(self):
            _check_number(field.name, getattr(self, field.name), field.type, self)
        self._check_relations()

    def _check_relations(self) -> None:
        """Check constraints between fields (subclasses override); raise ScenarioError."""

    @classmethod
    def from_overrides(cls, overrides: Mapping[str, object], where: str) -> PropParams:
        """Return the defaults with ``overrides`` applied.

        Args:
            overrides: field name -> value, e.g. from a scenario file.
            where: location prefix for error messages, e.g. ``"cooking.json: props[1]"``.

        Returns:
            The validated parameters.

        Raises:
            ScenarioError: on an unknown field (the valid ones are listed) or a bad value.
        """
        names = sorted(f.name for f in dataclasses.fields(cls))
        for key in overrides:
            if key not in names:
                raise ScenarioError(
                    f"{where}: unknown parameter {key!r} (known: {', '.join(names)})"
                )
        try:
            return cls(**dict(overrides))
        except ScenarioError as err:
            raise ScenarioError(f"{where}.{err}") from err


def _check_number(name: str, value: object, annotation: object, params: PropParams) -> None:
    """Raise ScenarioError naming ``name`` unless ``value`` is a valid number for it."""
    wants_int = annotation in ("int", int)
    if isinstance(value, bool) or not isinstance(value, int | float):
        kind = "an integer" if wants_int else "a number"
        raise ScenarioError(f"{name}: expected {kind}, got {value!r}")
    if wants_int and not isinstance(value, int):
        raise ScenarioError(f"{name}: expected an integer, got {value!r}")
    if not math.isfinite(value):
        raise ScenarioError(f"{name}: expected a finite number, got {value!r}")
    if name in params.ANY_SIGN:
        return
    if name in params.MAY_BE_ZERO:
        if value < 0:
            raise ScenarioError(f"{name}: expected a non-negative number, got {value!r}")
    elif value <= 0:
        raise ScenarioError(f"{name}: expected a positive number, got {value!r}")


class Prop(ABC):
    """A task prop in a PyBullet client whose success is read from the physics state.

    Subclasses build their bodies in ``_build`` (called once by ``__init__`` after ``params``
    is checked) and implement ``measure``, ``_passes``, ``threshold`` and ``target_position``.
    ``check`` never reads a flag: it calls ``measure``.

    Attributes:
        kind: the registry name, e.g. ``"nail"``.
        params_type: the subclass's parameter dataclass.
        client_id: the PyBullet physics client the bodies live in.
        pose: the prop frame in the world (z up; the origin on the supporting surface).
        body_ids: every body the prop created.
    """

    kind: ClassVar[str]
    params_type: ClassVar[type[PropParams]]
    params: PropParams

    def __init__(
        self,
        client_id: int,
        pose: Pose,
        params: PropParams | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        """Record the client and pose, check ``params`` and build the bodies.

        Args:
            client_id: the PyBullet physics client.
            pose: the prop frame in the world.
            params: the subclass's parameters, or None for its defaults.
            rng: the generator for seeded placement, or None for a fixed seed of 0.
        """
        self.client_id = client_id
        self.pose = pose
        self.body_ids: list[int] = []
        self.params = params_or_default(self.kind, params, self.params_type)
        self._build(rng)

    @abstractmethod
    def _build(self, rng: np.random.Generator | None) -> None:
        """Create the prop's bodies from ``self.params`` and add them to ``body_ids``."""

    @abstractmethod
    def measure(self) -> dict[str, float]:
        """Return the task quantities read from the current physics state."""

    @property
    @abstractmethod
    def threshold(self) -> str:
        """What success requires, in words and numbers."""

    @abstractmethod
    def _passes(self, measured: Mapping[str, float]) -> bool:
        """Whether ``measured`` (from ``measure``) meets the threshold."""

    @abstractmethod
    def target_position(self) -> tuple[float, float, float]:
        """The world point (m) where a tool should act on this prop now."""

    def check(self) -> PropCheck:
        """Measure the physics state and judge it against the threshold."""
        return self.judge(self.measure())

    def judge(self, measured: Mapping[str, float]) -> PropCheck:
        """Judge quantities measured before (``measure``'s keys) against the threshold now.

        A stored verification's verdicts can so be checked against the props as they are.
        """
        return PropCheck(bool(self._passes(measured)), dict(measured), self.threshold)

    def remove(self) -> None:
        """Remove every body of the prop from the client."""
        for body_id in self.body_ids:
            p.removeBody(body_id, physicsClientId=self.client_id)
        self.body_ids.clear()


ParamsT = TypeVar("ParamsT", bound=PropParams)


def params_or_default(kind: str, params: PropParams | None, params_type: type[ParamsT]) -> ParamsT:
    """Return ``params`` checked to be a ``params_type``, or the defaults when it is None.

    Raises:
        ScenarioError: when ``params`` belongs to another prop kind.
    """
    if params is None:
        return params_type()
    if not isinstance(params, params_type):
        raise ScenarioError(f"{kind}: expected {params_type.__name__}, got {type(params).__name__}")
    return params


def seeded_rng(rng: np.random.Generator | None) -> np.random.Generator:
    """Return ``rng``, or a generator seeded with 0 so placement stays deterministic."""
    return rng if rng is not None else np.random.default_rng(0)
