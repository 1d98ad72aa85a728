"""Baseline rankings: FGS's numbers beside a random choice, one feature, a lookup and an oracle.

Used by ``bench sim`` (every ranking) and ``bench real`` (random, shape, material, oracle: a
lookup table needs another suite's answers).

A ranking replaces the feature score phi the planner orders constructions by, and leaves
everything else (the search, the attempts, the replanning, physics) as FS+H runs it:

- ``random``: uniform among the pairs the attachment rules allow (as sensed: magnets, grasps,
  pierceability), seeded per case; the pairs the rules rule out come after, also in random order.
- ``shape``: shape fitness only (action part times handle), the rules kept.
- ``material``: material fitness only (no threshold), the rules kept.
- ``memo``: how often the construction (tool, action part, handle) worked in another suite's
  manifest, then how often its handle did for the tool, then its action part (keys with ``""``
  for the part or the handle: :func:`memo_score`), the rules kept, ties in random order: it
  shows whether a benchmark can be gamed by memorising answers.
- ``oracle``: the scene's working pairs first, best success rate first, whatever the sensors say;
  the rest in random order. It reads the truth on purpose: it is the floor of failed attempts.

Escalation keeps its meaning: the pairs a ranking puts in ``O_reject`` are searched once the
others are used up, ordered by the ranking's own value (the oracle's and random's: at random),
as FS+H orders them by shape.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from toolsmith.planner.errors import PlannerError
from toolsmith.planner.feature_score import ToolCandidate

RANKINGS = ("random", "shape", "material", "memo", "oracle")
"""The baseline rankings; ``fgs`` (no ranking) is the planner's own feature score."""

REAL_RANKINGS = ("random", "shape", "material", "oracle")
"""The rankings ``bench real`` runs (``memo`` needs another suite's working pairs)."""

SEARCH_OF_RANKINGS = "fs+h"
"""The search configuration every ranking runs with."""

Key = tuple[str, str, str]
"""(tool, action part, handle)."""


@dataclass(frozen=True)
class Ranking:
    """A baseline ranking of one case.

    Attributes:
        name: One of :data:`RANKINGS`.
        seed: The case's seed (ties and random orders are drawn from it).
        table: ``memo``: how often each construction worked elsewhere; ``oracle``: the scene's
            working pairs and their success rates. Empty for the others.
    """

    name: str
    seed: int = 0
    table: Mapping[Key, float] = field(default_factory=lambda: MappingProxyType({}))

    def __post_init__(self) -> None:
        """Check the name.

        Raises:
            PlannerError: An unknown ranking (the known ones listed).
        """
        if self.name not in RANKINGS:
            raise PlannerError(f"unknown ranking {self.name!r} (known: {', '.join(RANKINGS)})")

    def draw(self, candidate: ToolCandidate) -> float:
        """Return the case's uniform draw in [0, 1) for a construction, the same in any process."""
        key = ("rank", self.seed, candidate.tool, candidate.action_part, candidate.handle)
        text = "\x1f".join(str(part) for part in key).encode("utf-8")
        value = int.from_bytes(hashlib.blake2b(text, digest_size=8).digest(), "big")
        return (value % 2**53) / 2**53


def rerank(candidates: Mapping[int, ToolCandidate], ranking: Ranking) -> dict[int, ToolCandidate]:
    """Return the candidates with their scores replaced by the ranking's.

    A candidate is rejected (``score = -inf``) when the attachment rules rule it out (for the
    oracle: when it is not a working pair), and its untrusted score orders it among the rejected.
    """
    return {op: _reranked(c, ranking) for op, c in candidates.items()}


def _reranked(candidate: ToolCandidate, ranking: Ranking) -> ToolCandidate:
    """Return one candidate under the ranking."""
    allowed = candidate.breakdown.get("attachable", 0.0) > 0.0
    draw = ranking.draw(candidate)
    key = (candidate.tool, candidate.action_part, candidate.handle)
    if ranking.name == "oracle":
        rate = ranking.table.get(key)
        # A working pair before everything else, by its rate; the rest after, at random.
        return _scored(candidate, 1.0 + rate if rate is not None else -math.inf, draw)
    if ranking.name == "random":
        value = draw
    elif ranking.name == "shape":
        value = candidate.breakdown.get("shape", 0.0) + 1e-6 * draw
    elif ranking.name == "material":
        material = candidate.breakdown.get("material_fitness", 0.0)
        value = (material if math.isfinite(material) else 0.0) + 1e-6 * draw
    else:
        value = memo_score(ranking.table, key) + 1e-6 * draw
    return _scored(candidate, value if allowed else -math.inf, value)


def memo_score(table: Mapping[Key, float], key: Key) -> float:
    """Return ``memo``'s value of a construction: the pair's share, then the handle's, the part's.

    Lexicographic (:data:`MEMO_WEIGHT`): the handle's share only breaks ties of the pair's.

    Args:
        table: Share of another suite's scenes in which a key worked: (tool, part, handle) for
            the pair, (tool, "", handle) for the handle, (tool, part, "") for the part.
        key: The construction (tool, action part, handle).
    """
    tool, part, handle = key
    pair = table.get(key, 0.0)
    handle_share = table.get((tool, "", handle), 0.0)
    return MEMO_WEIGHT**2 * pair + MEMO_WEIGHT * handle_share + table.get((tool, part, ""), 0.0)


MEMO_WEIGHT = 1000.0
"""How much a memo key outweighs the next: shares are counts over the other suite's scenes, so
with fewer than 999 of them a pair seen once outranks any handle share, and a handle seen once
any part share (the order is lexicographic)."""


def _scored(candidate: ToolCandidate, score: float, untrusted: float) -> ToolCandidate:
    """Return ``candidate`` with a trusted and an untrusted score."""
    return dataclasses.replace(candidate, score=score, shape_score=untrusted)
