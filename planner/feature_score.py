"""The feature score phi of a tool construction (Nair & Chernova, Algorithms 1 and 2).

For a tool made from action part x and grasp part (handle) y:

- shape = p(tool | x) * p(handle | y);
- material = the fitness of x's material for the tool; minus infinity below the threshold t;
- attachable: a screwdriver handle pierces x (x must be pierceable), pliers or tongs grasp x
  (x must offer a grasp), anything else needs magnets on both parts;
- phi = lambda1 * shape + lambda2 * material when attachable and material is finite, and minus
  infinity otherwise (trusted). Without trust in the sensors, phi = lambda1 * shape.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol

from toolsmith.planner.errors import ScoreError

TOOLS = ("hit", "screw", "flip", "scoop", "rake", "squeegee")
"""Tool-use actions, as the score tables and the ``join-<tool>`` actions name them."""

ATTACHMENTS = ("pierce", "grasp", "magnet")


def attachment_kind(handle_name: str) -> str:
    """Return how a handle attaches to an action part, by the paper's rule on its name.

    Args:
        handle_name: The handle's real object name.

    Returns:
        ``pierce`` for a screwdriver, ``grasp`` for pliers or tongs, else ``magnet``.

    """
    name = handle_name.lower()
    if "screwdriver" in name:
        return "pierce"
    if "pliers" in name or "tongs" in name:
        return "grasp"
    return "magnet"


@dataclass(frozen=True)
class ObjectFeatures:
    """What the planner knows of one object (the executive fills it from perception).

    Attributes:
        name: The object's real name.
        shape: p(part suits the action) per tool action, in [0, 1].
        handle: p(object suits a grasp part), in [0, 1].
        material: Material fitness as an action part per tool; ``-inf`` marks unsuitable.
        pierceable: Whether a screwdriver can pierce it.
        grasps: Number of pliers/tongs grasp poses found on it.
        magnets: Number of magnets on it.
        attachment: How it attaches as a handle (``pierce``, ``grasp``, ``magnet``); by
            default from its name.

    """

    name: str
    shape: Mapping[str, float]
    handle: float
    material: Mapping[str, float]
    pierceable: bool = False
    grasps: int = 0
    magnets: int = 0
    attachment: str = ""

    def __post_init__(self) -> None:
        """Check ranges and fill in the attachment kind."""
        for tool, p in self.shape.items():
            if not 0.0 <= p <= 1.0:
                raise ScoreError(f"{self.name}: shape score for {tool} is {p}, expected 0..1")
        if not 0.0 <= self.handle <= 1.0:
            raise ScoreError(f"{self.name}: handle score {self.handle}, expected 0..1")
        for tool, m in self.material.items():
            if math.isnan(m) or m == math.inf:
                raise ScoreError(f"{self.name}: material fitness for {tool} is {m}")
        if self.grasps < 0 or self.magnets < 0:
            raise ScoreError(f"{self.name}: negative grasp or magnet count")
        if not self.attachment:
            object.__setattr__(self, "attachment", attachment_kind(self.name))
        if self.attachment not in ATTACHMENTS:
            raise ScoreError(f"{self.name}: attachment {self.attachment!r}, expected {ATTACHMENTS}")


class ScoreSource(Protocol):
    """Where feature scores come from: a score table now, live perception later."""

    def features(self, name: str) -> ObjectFeatures:
        """Return the features of the object called ``name``.

        Raises:
            ScoreError: The source knows no such object.

        """
        ...


@dataclass(frozen=True)
class FeatureWeights:
    """Weights and threshold of the feature score.

    Attributes:
        shape: lambda1.
        material: lambda2.
        threshold: Material fitness below this is unsuitable (minus infinity).

    """

    shape: float = 1.0
    material: float = 1.0
    threshold: float = 0.6


@dataclass(frozen=True)
class ToolCandidate:
    """One scored construction.

    Attributes:
        tool: The tool action (``flip``, ``hit``, ...).
        action_part: Real name of the action part x.
        handle: Real name of the grasp part y.
        score: phi when trusted (``-inf`` when rejected).
        shape_score: lambda1 * shape, the score used without trust.
        breakdown: shape, material (``-inf`` below the threshold), attachable (1/0) and the
            material fitness before the threshold.

    """

    tool: str
    action_part: str
    handle: str
    score: float
    shape_score: float
    breakdown: Mapping[str, float] = field(default_factory=dict)

    @property
    def rejected(self) -> bool:
        """Whether the trusted score rejects the construction (it goes to O_reject)."""
        return math.isinf(self.score)


def is_attachable(part: ObjectFeatures, handle: ObjectFeatures) -> bool:
    """Return whether ``handle`` can be attached to ``part`` by the paper's rule."""
    if handle.attachment == "pierce":
        return part.pierceable
    if handle.attachment == "grasp":
        return part.grasps > 0
    return part.magnets > 0 and handle.magnets > 0


def score_candidate(
    tool: str, part: ObjectFeatures, handle: ObjectFeatures, weights: FeatureWeights
) -> ToolCandidate:
    """Score the construction of ``tool`` from action part ``part`` and handle ``handle``.

    Raises:
        ScoreError: A table lacks the tool's column for one of the objects.

    """
    if tool not in part.shape or tool not in part.material:
        raise ScoreError(f"{part.name}: no shape or material score for tool {tool!r}")
    shape = part.shape[tool] * handle.handle
    material = part.material[tool]
    if material < weights.threshold:
        material = -math.inf
    attachable = is_attachable(part, handle)
    trusted = weights.shape * shape + weights.material * material if attachable else -math.inf
    breakdown = {"shape": shape, "material": material, "attachable": float(attachable),
                 "material_fitness": part.material[tool]}  # fmt: skip
    return ToolCandidate(tool, part.name, handle.name, trusted, weights.shape * shape, breakdown)
