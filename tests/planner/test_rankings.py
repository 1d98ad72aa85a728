"""Tests of the baseline rankings that replace the feature score in ``bench sim``."""

from __future__ import annotations

import math

import pytest

from toolsmith.planner.errors import PlannerError
from toolsmith.planner.feature_score import ToolCandidate
from toolsmith.planner.rankings import RANKINGS, Ranking, memo_score, rerank


def candidate(part: str, handle: str, *, attachable: bool = True, shape: float = 0.5,
              material: float = 0.7) -> ToolCandidate:  # fmt: skip
    """A scored flip candidate with the breakdown the planner writes."""
    breakdown = {"shape": shape, "material": material if material >= 0.6 else -math.inf,
                 "attachable": float(attachable), "material_fitness": material}  # fmt: skip
    score = shape + material if attachable and material >= 0.6 else -math.inf
    return ToolCandidate("flip", part, handle, score, shape, breakdown)


CANDIDATES = {
    0: candidate("coin", "tongs", shape=0.9, material=0.2),
    1: candidate("metal_square", "tongs", shape=0.3, material=0.95),
    2: candidate("foam_plate", "pliers", shape=0.6, material=0.65),
    3: candidate("disc", "fork", attachable=False, shape=0.99, material=0.99),
}


def order(ranked: dict[int, ToolCandidate]) -> list[int]:
    """Operators in the order the planner tries them: trusted by score, then rejected ones."""
    trusted = sorted(
        (op for op, c in ranked.items() if not c.rejected), key=lambda o: -ranked[o].score
    )
    rejected = sorted((op for op, c in ranked.items() if c.rejected),
                      key=lambda o: -ranked[o].shape_score)  # fmt: skip
    return trusted + rejected


def test_random_is_seeded_uniform_among_the_attachable_pairs() -> None:
    first = rerank(CANDIDATES, Ranking("random", 1))
    assert rerank(CANDIDATES, Ranking("random", 1)) == first
    assert first[3].rejected and not any(first[op].rejected for op in (0, 1, 2))
    # The material threshold does not reject a pair for random (coin on tongs is allowed).
    orders = {tuple(order(rerank(CANDIDATES, Ranking("random", seed)))) for seed in range(40)}
    assert {o[:3] for o in orders} >= {(0, 1, 2), (2, 1, 0)}
    assert all(o[3] == 3 for o in orders)


def test_shape_and_material_rank_by_their_one_feature() -> None:
    assert order(rerank(CANDIDATES, Ranking("shape", 0))) == [0, 2, 1, 3]
    assert order(rerank(CANDIDATES, Ranking("material", 0))) == [1, 2, 0, 3]


def test_memo_ranks_by_the_other_suites_counts_and_oracle_puts_working_pairs_first() -> None:
    memo = Ranking(
        "memo", 0, {("flip", "foam_plate", "pliers"): 0.4, ("flip", "coin", "tongs"): 0.1}
    )
    assert order(rerank(CANDIDATES, memo))[:2] == [2, 0]
    oracle = Ranking("oracle", 0, {("flip", "disc", "fork"): 0.67, ("flip", "coin", "tongs"): 1.0})
    ranked = rerank(CANDIDATES, oracle)
    # Working pairs first whatever the sensors say (disc on the fork is not attachable as sensed).
    assert order(ranked)[:2] == [0, 3]
    assert {op for op, c in ranked.items() if c.rejected} == {1, 2}


def test_memo_falls_back_on_how_often_the_handle_then_the_part_worked() -> None:
    table = {("flip", "", "pliers"): 0.5, ("flip", "metal_square", ""): 0.9}
    ranked = order(rerank(CANDIDATES, Ranking("memo", 0, table)))
    assert ranked[:2] == [2, 1]  # foam_plate on the pliers (handle), then metal_square (part)
    # Escalation orders the rejected ones by memo's value too, not at random.
    assert rerank(CANDIDATES, Ranking("memo", 3, table))[3].shape_score < 1e-5


def test_an_unknown_ranking_lists_the_known_ones() -> None:
    with pytest.raises(PlannerError, match=r"unknown ranking .best..*random, shape, material"):
        Ranking("best")
    assert RANKINGS == ("random", "shape", "material", "memo", "oracle")


def test_memo_ranks_a_pair_seen_once_before_a_popular_handle() -> None:
    """Lexicographic: the pair's share first, however often the other pair's handle worked."""
    once = 1 / 30
    table = {("flip", "coin", "tongs"): once, ("flip", "coin", ""): once,
             ("flip", "", "tongs"): once, ("flip", "", "pliers"): 12 / 30}  # fmt: skip
    ranked = order(rerank(CANDIDATES, Ranking("memo", 0, table)))
    assert ranked[:2] == [0, 2]  # coin on the tongs (seen once), then the pliers' pair
    assert memo_score(table, ("flip", "coin", "tongs")) > memo_score(
        table, ("flip", "foam_plate", "pliers")
    )


def test_random_puts_each_allowed_pair_first_equally_often() -> None:
    firsts = [order(rerank(CANDIDATES, Ranking("random", seed)))[0] for seed in range(3000)]
    for op in (0, 1, 2):
        assert abs(firsts.count(op) / len(firsts) - 1 / 3) < 0.03, op
    assert 3 not in firsts  # the pair the rules rule out is never first
