"""Live feature scores: what perception found about each object, as the planner's features.

This module is the one place where perception's types become the planner's. Per object, the
perception components give the shape fitness per tool and as a handle (from the points), the
material probabilities and p(pierceable) (from the spectrum) and the number of pliers/tongs
grasps (from the points and the jaws on the table); magnets are declared by hand from the
catalogue spec, not sensed. :func:`object_features` turns that evidence into an
:class:`~planner.feature_score.ObjectFeatures` exactly as the score tables would: material
fitness by :func:`perception.io.score_tables.material_fitness`, whose ``inf`` reject becomes the
planner's ``-inf`` as :mod:`planner.score_table` reads it, and pierceable means
``p_pierceable >= 0.5``. An object perception did not find, or could not scan, has no evidence
for what is missing: shape 0, or material ``-inf`` (unsuitable while the sensors are trusted).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from toolsmith.perception.errors import PerceptionError, PointCloudError
from toolsmith.perception.io.score_tables import SHAPE_OUTPUTS, ObjectScores, material_fitness
from toolsmith.perception.material.model import MaterialPrediction
from toolsmith.perception.model_folder import read_model_folder
from toolsmith.perception.point_cloud import TablePlane
from toolsmith.perception.scene_object import SceneObject
from toolsmith.planner.errors import ScoreError
from toolsmith.planner.feature_score import TOOLS, ObjectFeatures
from toolsmith.worlds.object_spec import GraspTool
from toolsmith.worlds.spectrometer import SpectrumReading


class MaterialClassifier(Protocol):
    """Classifies a scanned object's spectrum (None when the object has no spectrum)."""

    def __call__(self, obj: SceneObject) -> MaterialPrediction | None:
        """Return the material prediction of ``obj``'s spectrum, or None without one."""
        ...


class ShapeScorer(Protocol):
    """Scores an object's points: p(suits) for every name in ``SHAPE_OUTPUTS``."""

    def __call__(self, obj: SceneObject) -> Mapping[str, float]:
        """Return the shape fitness of ``obj`` per tool and as a handle, in [0, 1]."""
        ...


class GraspCounter(Protocol):
    """Counts the pliers/tongs grasps on an object's points."""

    def __call__(
        self,
        obj: SceneObject,
        jaws: GraspTool,
        viewpoint: NDArray[np.float64] | None,
        support: TablePlane | None,
    ) -> int:
        """Return how many distinct grasps ``jaws`` find on ``obj`` (0: it cannot hold it)."""
        ...


@dataclass(frozen=True)
class ScoringComponents:
    """The perception components the Score phase uses (injected, so tests can script them)."""

    material: MaterialClassifier
    shape: ShapeScorer
    grasps: GraspCounter


@dataclass(frozen=True)
class ObjectEvidence:
    """What perception found about one declared object.

    Attributes:
        name: The object's name.
        shape: p(suits) per name of ``SHAPE_OUTPUTS``; empty when the object was not seen.
        material: The spectrum's classification, or None when it was not scanned.
        grasps: Pliers/tongs grasps found on its points.
        magnets: Magnets on it (declared, not sensed).
    """

    name: str
    shape: Mapping[str, float] = field(default_factory=dict)
    material: MaterialPrediction | None = None
    grasps: int = 0
    magnets: int = 0

    def __post_init__(self) -> None:
        """Check the shape outputs; freeze the mapping."""
        missing = [k for k in SHAPE_OUTPUTS if k not in self.shape]
        if self.shape and missing:
            raise ScoreError(f"{self.name}: shape scores lack {missing}")
        object.__setattr__(self, "shape", MappingProxyType(dict(self.shape)))

    @property
    def seen(self) -> bool:
        """Whether perception found the object's points."""
        return bool(self.shape)


def object_features(evidence: ObjectEvidence) -> ObjectFeatures:
    """Return the planner's features of an object from perception's evidence."""
    shape = {t: float(evidence.shape.get(t, 0.0)) for t in TOOLS}
    handle = float(evidence.shape.get("handle", 0.0))
    prediction = evidence.material
    if prediction is None:
        material = {t: -math.inf for t in TOOLS}
        pierceable = False
    else:
        scores = ObjectScores(
            evidence.name,
            {k: float(evidence.shape.get(k, 0.0)) for k in SHAPE_OUTPUTS},
            prediction.probabilities,
            prediction.p_pierceable,
            evidence.grasps,
            evidence.magnets,
        )
        fitness = {t: material_fitness(scores, t) for t in TOOLS}
        # The tables write an unsuitable material as inf; the planner reads it as -inf.
        material = {t: -math.inf if math.isinf(v) else v for t, v in fitness.items()}
        pierceable = prediction.p_pierceable >= 0.5
    return ObjectFeatures(
        name=evidence.name,
        shape=shape,
        handle=handle,
        material=material,
        pierceable=pierceable,
        grasps=evidence.grasps,
        magnets=evidence.magnets,
    )


class LiveScoreSource:
    """The planner's score source over the objects perceived in this run.

    Args:
        evidence: Per object name, what perception found.
    """

    def __init__(self, evidence: Mapping[str, ObjectEvidence]) -> None:
        self.evidence: Mapping[str, ObjectEvidence] = MappingProxyType(dict(evidence))
        self._features = {name: object_features(e) for name, e in self.evidence.items()}

    def features(self, name: str) -> ObjectFeatures:
        """Return the features of ``name``.

        Raises:
            ScoreError: The object was not declared in this run (the known ones are listed).
        """
        if name not in self._features:
            known = ", ".join(self._features)
            raise ScoreError(f"no live scores for object {name!r} (objects: {known})")
        return self._features[name]

    def describe(self) -> dict[str, dict[str, object]]:
        """Return every object's features for the trace (``-inf`` stays a float)."""
        return {
            name: {
                "seen": self.evidence[name].seen,
                "shape": dict(f.shape),
                "handle": f.handle,
                "material": dict(f.material),
                "pierceable": f.pierceable,
                "grasps": f.grasps,
                "magnets": f.magnets,
            }
            for name, f in self._features.items()
        }


def load_components(folder: Path) -> ScoringComponents:
    """Load the trained shape and material models of a ``toolsmith train`` folder.

    Args:
        folder: A folder with ``manifest.json``, the shape model and the material model.

    Raises:
        PerceptionError: The folder, its manifest or a model is missing or unreadable (the
            message says how to train them).
    """
    from toolsmith.perception.grasp_sampler import sample_antipodal_grasps
    from toolsmith.perception.material.model import MaterialModel
    from toolsmith.perception.shape.models import load_shape_model

    try:
        files = read_model_folder(folder)
        shape_model = load_shape_model(files.shape_file)
        material_model = MaterialModel.load(files.material_file)
    except PerceptionError as exc:
        raise PerceptionError(
            f"--models: {exc}; train them with `toolsmith train --out {folder}`"
        ) from None

    def material(obj: SceneObject) -> MaterialPrediction | None:
        return None if obj.spectrum is None else material_model.predict_reading(obj.spectrum)

    def shape(obj: SceneObject) -> Mapping[str, float]:
        return shape_model.predict(obj.points_world)

    def grasps(
        obj: SceneObject,
        jaws: GraspTool,
        viewpoint: NDArray[np.float64] | None,
        support: TablePlane | None,
    ) -> int:
        if len(obj.points_world) < 2:
            return 0
        found = sample_antipodal_grasps(
            obj.points_world, jaws, viewpoint=viewpoint, support=support
        )
        return found.count

    return ScoringComponents(material, shape, grasps)


def mean_spectra(path: Path) -> dict[str, SpectrumReading]:
    """Return object name -> the mean of its scans in a SCiO export.

    Raises:
        PerceptionError: The export is unreadable or malformed.
    """
    from toolsmith.perception.material.spectra import read_scio_csv

    table = read_scio_csv(path)
    readings = {}
    for name in sorted(set(table.object_names)):
        rows = [i for i, n in enumerate(table.object_names) if n == name]
        values = np.asarray(table.values)[rows].mean(axis=0)
        readings[name] = SpectrumReading(np.asarray(table.wavelengths_nm), values)
    return readings


def score_objects(
    clouds: Mapping[str, NDArray[np.float64]],
    spectra: Mapping[str, SpectrumReading],
    magnets: Mapping[str, int],
    models: Path,
) -> list[ObjectScores]:
    """Score each object's shape, material, pierceability and grasps with the trained models.

    Args:
        clouds: Object name -> (N, 3) float64 points in m, in the camera frame (camera at the
            origin).
        spectra: Object name -> its spectrum; every object of ``clouds`` needs one.
        magnets: Object name -> declared magnet count (missing: 0).
        models: A ``toolsmith train`` folder.

    Returns:
        One :class:`ObjectScores` per object, sorted by name.

    Raises:
        PerceptionError: The models are missing or unreadable, or an object's cloud is
            unusable for the shape or grasp model (a PointCloudError naming the object).
    """
    components = load_components(models)
    jaws = widest_jaws()
    scores = []
    for name in sorted(clouds):
        obj = SceneObject.from_points(name, clouds[name], spectra[name])
        material = components.material(obj)
        assert material is not None  # every object has a spectrum
        try:
            shape = components.shape(obj)
            grasps = components.grasps(obj, jaws, np.zeros(3), None)
        except PointCloudError as exc:
            raise PointCloudError(f"{name}: {exc}") from None
        probabilities, p_pierceable = material.probabilities, material.p_pierceable
        scores.append(
            ObjectScores(name, shape, probabilities, p_pierceable, grasps, magnets.get(name, 0))
        )
    return scores


def widest_jaws() -> GraspTool:
    """Return the catalogue's grasping tool with the widest opening (the tongs)."""
    from toolsmith.worlds.catalogue import load_catalogue

    tools = [s.grasp_tool for s in load_catalogue().values() if s.grasp_tool is not None]
    return max(tools, key=lambda t: (t.jaw_width_m, t.jaw_depth_m))
