"""The perception model folder: where the shipped models live.

A model folder holds ``shape_model.pt``, ``material_model.pt`` and ``manifest.json``, written by
:func:`toolsmith.perception.training.train_perception`.
"""

from __future__ import annotations

from pathlib import Path

DEFAULT_MODELS_DIR = Path(__file__).resolve().parent / "models"
"""The models shipped with toolsmith (trained by ``toolsmith train``)."""
