"""Leave-one-object-out evaluation of the material classifier on the real SCiO spectra.

For each real object of a known class (skin is not one), all of its scans are held out, a model
is trained on the remaining real objects plus the simulated data, and the held-out scans are
classified. The real file holds only foam, plastic and ceramic objects, so this measures how
well real materials generalise to unseen objects; wood, metal and paper exist only as
simulated spectra and are not measured on real data here.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from toolsmith.perception.errors import SpectrumError
from toolsmith.perception.material.data import MATERIAL_CLASSES, PIERCEABLE_CLASSES
from toolsmith.perception.material.model import MaterialModel
from toolsmith.perception.material.network import MaterialModelConfig
from toolsmith.perception.material.spectra import ScioTable
from toolsmith.perception.material.training import train_material_model
from toolsmith.worlds.catalogue import load_catalogue
from toolsmith.worlds.spectrometer import Spectrometer

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ObjectResult:
    """The held-out scans of one real object.

    Attributes:
        object_name: The real object.
        material: Its true material.
        scans: How many scans were classified.
        material_correct: Scans whose most probable class is the true material.
        pierce_correct: Scans whose ``p_pierceable >= 0.5`` matches the truth.
        pierce_from_material_correct: Scans whose predicted class has the true pierceability.
        predicted: Class -> scans predicted as it.
        mean_p_pierceable: Mean p(pierceable) over the scans.
        train_seconds: Training time of this fold's model.
    """

    object_name: str
    material: str
    scans: int
    material_correct: int
    pierce_correct: int
    pierce_from_material_correct: int
    predicted: Mapping[str, int]
    mean_p_pierceable: float
    train_seconds: float

    def to_json(self) -> dict[str, object]:
        """Return the result as a JSON-ready dict, accuracies included."""
        return {
            "object": self.object_name,
            "material": self.material,
            "scans": self.scans,
            "material_accuracy": self.material_correct / self.scans,
            "pierce_accuracy": self.pierce_correct / self.scans,
            "pierce_from_material_accuracy": self.pierce_from_material_correct / self.scans,
            "predicted": dict(self.predicted),
            "mean_p_pierceable": self.mean_p_pierceable,
            "train_seconds": self.train_seconds,
        }


@dataclass(frozen=True)
class Accuracy:
    """Scan-level accuracies over a group of held-out objects.

    Attributes:
        objects: Objects in the group.
        scans: Scans in the group.
        material: Share of scans with the right material.
        pierceable: Share of scans with the right pierceability (pierceability head).
        pierceable_from_material: The same, read from the predicted material.
        objects_majority_correct: Objects whose majority-vote material is right.
    """

    objects: int
    scans: int
    material: float
    pierceable: float
    pierceable_from_material: float
    objects_majority_correct: int


def _accuracy(results: Sequence[ObjectResult]) -> Accuracy:
    """Return the pooled accuracies of ``results``."""
    scans = sum(r.scans for r in results)
    majority = sum(max(r.predicted, key=r.predicted.__getitem__) == r.material for r in results)
    return Accuracy(
        objects=len(results),
        scans=scans,
        material=sum(r.material_correct for r in results) / scans,
        pierceable=sum(r.pierce_correct for r in results) / scans,
        pierceable_from_material=sum(r.pierce_from_material_correct for r in results) / scans,
        objects_majority_correct=majority,
    )


@dataclass(frozen=True)
class LooReport:
    """Leave-one-object-out results.

    Attributes:
        objects: One result per held-out object, in file order.
        seed: Training seed of every fold.
    """

    objects: tuple[ObjectResult, ...]
    seed: int

    def overall(self) -> Accuracy:
        """Return the accuracies over every held-out scan."""
        return _accuracy(self.objects)

    def per_material(self) -> Mapping[str, Accuracy]:
        """Return the accuracies per true material, for the materials present."""
        groups: dict[str, list[ObjectResult]] = {}
        for result in self.objects:
            groups.setdefault(result.material, []).append(result)
        return MappingProxyType({m: _accuracy(g) for m, g in sorted(groups.items())})

    def confusion(self) -> Mapping[str, Mapping[str, int]]:
        """Return true material -> predicted class -> scans."""
        table: dict[str, dict[str, int]] = {}
        for result in self.objects:
            row = table.setdefault(result.material, dict.fromkeys(MATERIAL_CLASSES, 0))
            for name, count in result.predicted.items():
                row[name] += count
        return MappingProxyType(table)

    def training_seconds(self) -> float:
        """Return the summed training time of all folds."""
        return sum(r.train_seconds for r in self.objects)


def evaluable_objects(real: ScioTable) -> tuple[str, ...]:
    """Return the real objects whose material is one of the classes, in file order.

    Raises:
        SpectrumError: If an object has scans of more than one material.
    """
    materials: dict[str, set[str | None]] = {}
    for name, material in zip(real.object_names, real.materials, strict=True):
        materials.setdefault(name, set()).add(material)
    for name, found in materials.items():
        if len(found) > 1:
            raise SpectrumError(
                f"{real.source}: object {name!r} has scans of {sorted(map(str, found))}"
            )
    return tuple(n for n in real.objects() if next(iter(materials[n])) in MATERIAL_CLASSES)


def evaluate_held_out(
    real: ScioTable, object_name: str, config: MaterialModelConfig, seed: int
) -> ObjectResult:
    """Train without ``object_name`` and classify its real scans.

    Args:
        real: Labelled real scans.
        object_name: The object to hold out (its material must be a class).
        config: Model configuration of the fold.
        seed: Training seed.

    Returns:
        The object's result.

    Raises:
        SpectrumError: If the object is unknown or not of a class.
    """
    if object_name not in evaluable_objects(real):
        raise SpectrumError(
            f"{real.source}: cannot hold out {object_name!r} "
            f"(objects of a class: {', '.join(evaluable_objects(real))})"
        )
    material = real.material_of()[object_name]
    if material is None:
        raise SpectrumError(f"{real.source}: {object_name!r} has no material")
    model, metrics = train_material_model(config, seed, real=real, exclude_objects=(object_name,))
    probabilities, p_pierce = model.predict_batch(real.scans_of(object_name))
    predicted = [MATERIAL_CLASSES[i] for i in probabilities.argmax(axis=1)]
    truth = material in PIERCEABLE_CLASSES
    return ObjectResult(
        object_name=object_name,
        material=material,
        scans=len(predicted),
        material_correct=sum(p == material for p in predicted),
        pierce_correct=int(np.sum((p_pierce >= 0.5) == truth)),
        pierce_from_material_correct=sum((p in PIERCEABLE_CLASSES) == truth for p in predicted),
        predicted=MappingProxyType({c: predicted.count(c) for c in MATERIAL_CLASSES}),
        mean_p_pierceable=float(np.mean(p_pierce)),
        train_seconds=metrics.seconds,
    )


def leave_one_object_out(
    real: ScioTable,
    config: MaterialModelConfig,
    seed: int,
    objects: Sequence[str] | None = None,
    progress: Callable[[ObjectResult], None] | None = None,
) -> LooReport:
    """Run the leave-one-object-out evaluation.

    Args:
        real: Labelled real scans (e.g. ``everyday_objects.csv``).
        config: Model configuration of every fold (the same for all; nothing is tuned per fold).
        seed: Training seed of every fold.
        objects: Objects to hold out; default every object of a class.
        progress: Called with each object's result as it is done.

    Returns:
        The report.

    Raises:
        SpectrumError: If an object cannot be held out.
    """
    names = evaluable_objects(real) if objects is None else tuple(objects)
    results = []
    for name in names:
        result = evaluate_held_out(real, name, config, seed)
        logger.info(
            "held out %s (%s): %d/%d right",
            name,
            result.material,
            result.material_correct,
            result.scans,
        )
        if progress is not None:
            progress(result)
        results.append(result)
    return LooReport(tuple(results), seed)


def report_to_json(report: LooReport) -> dict[str, object]:
    """Return the report as a JSON-ready dict: overall, per material, per object, confusion."""

    def accuracy_json(accuracy: Accuracy) -> dict[str, object]:
        return {
            "objects": accuracy.objects,
            "scans": accuracy.scans,
            "material_accuracy": accuracy.material,
            "pierce_accuracy": accuracy.pierceable,
            "pierce_from_material_accuracy": accuracy.pierceable_from_material,
            "objects_majority_correct": accuracy.objects_majority_correct,
        }

    return {
        "seed": report.seed,
        "overall": accuracy_json(report.overall()),
        "per_material": {m: accuracy_json(a) for m, a in report.per_material().items()},
        "confusion": {m: dict(row) for m, row in report.confusion().items()},
        "per_object": [r.to_json() for r in report.objects],
        "training_seconds_total": report.training_seconds(),
    }


def catalogue_accuracy(
    model: MaterialModel, spectrometer: Spectrometer, readings_per_object: int
) -> dict[str, dict[str, float]]:
    """Return per-material accuracies of ``model`` on the simulated world's catalogue objects.

    This is the in-simulation number, not a held-out one for foam, plastic and ceramic: the
    world's spectrometer returns noisy copies of real scans, and a model trained on the whole
    SCiO file has seen those real objects. For wood, metal and paper a spectrometer seed other
    than the training seed gives parameter draws the model has not seen. Organic (food)
    objects have no class; for them only the pierceability accuracy is meaningful.

    Args:
        model: The classifier.
        spectrometer: The world's spectrometer (with or without real scans).
        readings_per_object: Readings of each catalogue object.

    Returns:
        Material -> ``{"objects", "readings", "material_accuracy", "pierce_accuracy"}``.
    """
    catalogue = load_catalogue(foreign=False)  # the catalogue's own objects, as measured before
    totals: dict[str, list[int]] = {}
    for name, spec in catalogue.items():
        readings = np.stack(
            [spectrometer.read(spec.material, name).values for _ in range(readings_per_object)]
        )
        probabilities, p_pierce = model.predict_batch(readings)
        predicted = [MATERIAL_CLASSES[i] for i in probabilities.argmax(axis=1)]
        row = totals.setdefault(spec.material, [0, 0, 0, 0])
        row[0] += 1
        row[1] += readings_per_object
        row[2] += predicted.count(spec.material)
        row[3] += int(np.sum((p_pierce >= 0.5) == spec.pierceable))
    return {
        material: {
            "objects": objects,
            "readings": readings,
            "material_accuracy": right / readings,
            "pierce_accuracy": pierce / readings,
        }
        for material, (objects, readings, right, pierce) in sorted(totals.items())
    }
