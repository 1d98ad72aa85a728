"""Where the robot believes a task prop's moving part is: the nail head, the screw slot, the egg.

The use skills aim at a :class:`PropEstimate` when the context holds one
(``SkillContext.prop_estimates``, set by the executive from the camera's latest frame). Without
one, a context that may aim at the truth (``SkillContext.aim_at_truth``: suite verification,
``toolsmith try`` and the skill tests) aims at the simulator's prop; the executive's does not,
and the skill fails with "the nail is not perceived (why)". A prop's fixed body (the nail's
block, the pan, the pot, the pane, the rake's zone) is told to the robot with its place and
dimensions and needs no estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from toolsmith.manipulation.errors import ManipulationError


@dataclass(frozen=True)
class PropEstimate:
    """A prop's moving part as perceived.

    Attributes:
        kind: the prop kind, e.g. ``"nail"``.
        target_m: (3,) float64 where a tool should act, world frame, m: the nail head's top
            centre, the screw slot's centre (half-way up its ridges), the egg's centre.
        slot_yaw_rad: the screw slot's direction (yaw about world z, rad; the slot looks the
            same half a turn round); None for the other kinds.
    """

    kind: str
    target_m: NDArray[np.float64]
    slot_yaw_rad: float | None = None

    def __post_init__(self) -> None:
        """Check the fields and store a read-only copy of the target.

        Raises:
            ManipulationError: an empty kind, a target not (3,) finite, or a slot yaw that is
                not finite or belongs to a kind other than ``"screw"``.
        """
        if not isinstance(self.kind, str) or not self.kind:
            raise ManipulationError(f"PropEstimate.kind: expected a prop kind, got {self.kind!r}")
        target = np.array(self.target_m, dtype=np.float64)
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            raise ManipulationError(
                f"PropEstimate({self.kind}).target_m: expected 3 finite numbers, got {target}"
            )
        target.setflags(write=False)
        object.__setattr__(self, "target_m", target)
        yaw = self.slot_yaw_rad
        if yaw is not None and (self.kind != "screw" or not math.isfinite(yaw)):
            raise ManipulationError(
                f"PropEstimate({self.kind}).slot_yaw_rad: expected a finite yaw on a screw, "
                f"got {yaw!r}"
            )
        if yaw is None and self.kind == "screw":
            raise ManipulationError("PropEstimate(screw): expected a slot yaw")
