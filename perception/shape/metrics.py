"""Shape-model metrics: per-output AUC, accuracy and Brier score against soft labels."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.stats import rankdata

from toolsmith.perception.errors import PerceptionError
from toolsmith.perception.shape.labels import OUTPUTS, check_label_rows


def shape_metrics(
    probabilities: NDArray[np.float64], labels: NDArray[np.float32]
) -> dict[str, object]:
    """Return per-output and mean AUC, accuracy and Brier score of predictions.

    A cloud is a positive for an output when its soft label is at least 0.5; AUC is the
    Mann-Whitney probability that a positive outranks a negative (ties count half), None where
    an output has only one class. Accuracy thresholds the probability at 0.5. The Brier score
    is the mean squared difference from the soft label.

    Args:
        probabilities: (K, 7) predictions in ``OUTPUTS`` order.
        labels: (K, 7) soft labels.

    Returns:
        ``{"outputs": {name: {"auc", "accuracy", "brier", "positives"}}, "mean_auc",
        "mean_accuracy", "mean_brier", "clouds"}``.

    Raises:
        PerceptionError: If the arrays are not both (K, 7) with K > 0.
    """
    check_label_rows(len(probabilities), labels)
    if probabilities.shape != labels.shape:
        raise PerceptionError(f"expected {labels.shape} probabilities, got {probabilities.shape}")
    outputs: dict[str, dict[str, float | int | None]] = {}
    aucs: list[float] = []
    accuracies: list[float] = []
    briers: list[float] = []
    for i, name in enumerate(OUTPUTS):
        truth, score = labels[:, i] >= 0.5, probabilities[:, i]
        auc = _auc(score, truth)
        accuracies.append(float(np.mean((score >= 0.5) == truth)))
        briers.append(float(np.mean((score - labels[:, i]) ** 2)))
        if auc is not None:
            aucs.append(auc)
        outputs[name] = {
            "auc": auc,
            "accuracy": accuracies[-1],
            "brier": briers[-1],
            "positives": int(truth.sum()),
        }
    return {
        "outputs": outputs,
        "mean_auc": float(np.mean(aucs)) if aucs else None,
        "mean_accuracy": float(np.mean(accuracies)),
        "mean_brier": float(np.mean(briers)),
        "clouds": len(labels),
    }


def _auc(score: NDArray[np.float64], truth: NDArray[np.bool_]) -> float | None:
    """Return the ROC AUC of ``score`` for the binary ``truth``, None with one class only."""
    positives = int(truth.sum())
    negatives = len(truth) - positives
    if positives == 0 or negatives == 0:
        return None
    ranks = rankdata(score)
    return float((ranks[truth].sum() - positives * (positives + 1) / 2) / (positives * negatives))
