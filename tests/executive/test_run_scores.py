"""Live scores: perception's evidence becomes the planner's features as the score tables do."""

from __future__ import annotations

import math

import pytest

from toolsmith.executive.live_scores import LiveScoreSource, ObjectEvidence, object_features
from toolsmith.perception.io.score_tables import SHAPE_OUTPUTS, ObjectScores, material_fitness
from toolsmith.perception.material.data import MATERIAL_CLASSES
from toolsmith.perception.material.model import MaterialPrediction
from toolsmith.planner.errors import ScoreError
from toolsmith.planner.feature_score import TOOLS, FeatureWeights, score_candidate


def _prediction(material: str, p: float, p_pierceable: float = 0.1) -> MaterialPrediction:
    rest = (1.0 - p) / (len(MATERIAL_CLASSES) - 1)
    probabilities = {c: (p if c == material else rest) for c in MATERIAL_CLASSES}
    return MaterialPrediction(probabilities, material, p, p_pierceable)


def _shape(**values: float) -> dict[str, float]:
    return {k: values.get(k, 0.1) for k in SHAPE_OUTPUTS}


def test_material_fitness_and_rejects_follow_the_score_tables() -> None:
    prediction = _prediction("metal", 0.7)
    evidence = ObjectEvidence("pan_lid", _shape(flip=0.8), prediction, grasps=3, magnets=1)
    features = object_features(evidence)
    scores = ObjectScores("pan_lid", _shape(flip=0.8), prediction.probabilities, 0.1, 3, 1)
    for tool in TOOLS:
        table = material_fitness(scores, tool)
        expected = -math.inf if math.isinf(table) else table
        assert features.material[tool] == expected
    # metal is no squeegee material: a hard reject, as the tables' inf.
    assert features.material["squeegee"] == -math.inf
    assert features.material["hit"] == pytest.approx(0.7 + 0.06)  # metal or wood
    assert features.shape["flip"] == 0.8 and features.grasps == 3 and features.magnets == 1


def test_pierceable_means_p_at_least_a_half() -> None:
    soft = object_features(ObjectEvidence("foam", _shape(), _prediction("foam", 0.9, 0.5)))
    hard = object_features(ObjectEvidence("wood", _shape(), _prediction("wood", 0.9, 0.49)))
    assert soft.pierceable and not hard.pierceable


def test_an_unscanned_object_has_an_unsuitable_material_and_an_unseen_one_no_shape() -> None:
    unscanned = object_features(ObjectEvidence("cup", _shape(scoop=0.9, handle=0.4)))
    assert all(v == -math.inf for v in unscanned.material.values())
    assert unscanned.shape["scoop"] == 0.9 and unscanned.handle == 0.4
    unseen = object_features(ObjectEvidence("hidden", magnets=2))
    assert all(v == 0.0 for v in unseen.shape.values()) and unseen.handle == 0.0
    assert unseen.magnets == 2


def test_the_source_scores_candidates_and_rejects_unknown_names() -> None:
    source = LiveScoreSource(
        {
            "square": ObjectEvidence(
                "square", _shape(flip=0.9), _prediction("metal", 0.9), grasps=2
            ),
            "tongs": ObjectEvidence("tongs", _shape(handle=0.8), _prediction("plastic", 0.9)),
        }
    )
    part, handle = source.features("square"), source.features("tongs")
    candidate = score_candidate("flip", part, handle, FeatureWeights())
    assert candidate.score == pytest.approx(0.9 * 0.8 + (0.9 + 2 * 0.1 / 5))
    with pytest.raises(ScoreError, match="no live scores for object 'spoon'"):
        source.features("spoon")
    assert source.describe()["square"]["seen"] is True


def test_partial_shape_scores_are_refused() -> None:
    with pytest.raises(ScoreError, match="shape scores lack"):
        ObjectEvidence("x", {"flip": 0.5})
