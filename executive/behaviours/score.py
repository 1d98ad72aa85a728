"""The Score phase: perception's components applied to each object, one object a tick.

For every declared object, :class:`ScoreObjects` asks the injected components (shape fitness
from the points, material from the spectrum, pliers/tongs grasps from the points and the jaws on
the table) and adds the declared magnets; :mod:`executive.live_scores` turns the evidence into
the planner's score source, which is written to the blackboard for the planner.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

from toolsmith.executive import blackboard_keys as keys
from toolsmith.executive.behaviours.base import ExecutiveBehaviour, Status

if TYPE_CHECKING:
    from toolsmith.executive.live_scores import ObjectEvidence
    from toolsmith.perception.scene_object import SceneObject


class ScoreObjects(ExecutiveBehaviour):
    """Score every declared object (one a tick), then publish the live score source."""

    phase = "score"
    reads = (keys.SCENE, keys.SUPPORT)
    writes = (keys.SCORES,)

    def __init__(self, name: str = "Score objects") -> None:
        super().__init__(name)
        self._queue: list[str] = []
        self._evidence: dict[str, ObjectEvidence] = {}

    def initialise(self) -> None:
        """Queue every declared object."""
        self._queue = [d.name for d in self.services.declared]
        self._evidence = {}

    def poll(self) -> Status:
        """Score the next object; publish the scores after the last."""
        # perception (torch, open3d) is imported when scoring starts, not when the tree is built
        from toolsmith.executive.live_scores import LiveScoreSource

        if self._queue:
            name = self._queue.pop(0)
            self._evidence[name] = self._score(name)
            return Status.RUNNING
        source = LiveScoreSource(self._evidence)
        self.bb.set(keys.SCORES, source)
        self.services.trace.emit("scores", stage="objects", objects=source.describe())
        seen = sum(1 for e in self._evidence.values() if e.seen)
        self.feedback_message = f"scored {len(self._evidence)} objects ({seen} seen)"
        return Status.SUCCESS

    def _score(self, name: str) -> ObjectEvidence:
        """Return the evidence of one object (shape and material empty when it was not seen)."""
        from toolsmith.executive.live_scores import ObjectEvidence

        services = self.services
        magnets = services.magnets.get(name, 0)
        scene: Mapping[str, SceneObject] = self.bb.get(keys.SCENE)
        obj = scene.get(name)
        if obj is None:
            return ObjectEvidence(name, magnets=magnets)
        components = services.components
        grasps = 0
        if services.jaws is not None:
            support = self.bb.get(keys.SUPPORT)
            grasps = components.grasps(obj, services.jaws, services.viewpoint, support)
        return ObjectEvidence(
            name,
            shape=components.shape(obj),
            material=components.material(obj),
            grasps=grasps,
            magnets=magnets,
        )
