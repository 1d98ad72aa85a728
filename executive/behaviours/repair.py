"""Plan repair after a failed step: release, look again, then give the pair up or try it again.

:class:`Repair` is polled by :class:`~executive.behaviours.planning.PlanOrRepair` once a plan
step has failed, a bounded amount of work a tick:

1. The release skill sets down what the hand holds and returns the arm home.
2. The camera takes a frame, and the scene is bound to it by where and how big each object was
   last seen (:func:`~executive.behaviours.perceive.look_again`); the believed state takes what
   the world now reports (the tool is gone; facts achieved by other actions stay).
3. A failure that is not an execution failure with retries left is recorded with the planner
   (the pair is given up; trace ``repair``). An execution failure starts the same plan again,
   after clearing what the arm ran into when the failure says where that was and the camera
   sees an object there (:mod:`executive.behaviours.recovery`; trace ``recovery``): the plan's
   steps from its join on run again (those before it are done), and the join takes the handle
   another way (the plan's ``retry`` is its variant). When those steps no longer reach the goal
   from the reported state the pair is given up instead.

Before deciding, the repair looks at the props' areas
(:mod:`executive.behaviours.neighbourhood`): an object lying in one is reported (trace
``neighbourhood``), and a use that fell short beside it is an execution failure (the
neighbourhood was disturbed), recovered by moving that object away first.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Protocol

import numpy as np

from toolsmith.executive import blackboard_keys as keys
from toolsmith.executive.behaviours.neighbourhood import intruders
from toolsmith.executive.behaviours.perceive import Sight, look_again
from toolsmith.executive.behaviours.recovery import Move, RecoveryMove, choose_move, free_spot
from toolsmith.executive.behaviours.stepping import SkillRunner
from toolsmith.executive.failures import classify
from toolsmith.executive.plan_mapping import replays
from toolsmith.planner.construction import Outcome

if TYPE_CHECKING:
    from collections.abc import Mapping

    import py_trees

    from toolsmith.executive.behaviours.base import Services
    from toolsmith.executive.behaviours.records import ActionFailure, CurrentPlan
    from toolsmith.executive.plan_mapping import PlanStep
    from toolsmith.manipulation.skills.results import SkillResult
    from toolsmith.planner.replanning import FeatureGuidedPlanner
    from toolsmith.planner.task import Task
    from toolsmith.worlds.camera import CameraFrame


class RepairOwner(Protocol):
    """The behaviour a repair works for (:class:`~executive.behaviours.planning.PlanOrRepair`)."""

    bb: py_trees.blackboard.Client
    planner: FeatureGuidedPlanner | None
    feedback_message: str

    @property
    def services(self) -> Services:
        """The run's services."""
        ...

    def record_attempt(
        self,
        plan: CurrentPlan,
        outcome: Outcome,
        reason: str,
        measured: Mapping[str, float] | None = None,
        kind: str = "",
    ) -> None:
        """Record the plan's attempt on the blackboard and in the trace."""
        ...

    def publish(self, plan: CurrentPlan) -> None:
        """Publish ``plan`` (the runner swaps its subtree in)."""
        ...


def _from_the_join(plan: CurrentPlan, task: Task, state: int) -> tuple[PlanStep, ...] | None:
    """Return the plan's steps from its join on, if they reach the goal from ``state``.

    The steps before the join are done (their effects are in the believed state); the join and
    what follows it run again. None when they no longer reach the goal.
    """
    join = plan.join_step
    if join is None:
        return None
    steps = plan.steps[plan.steps.index(join) :]
    return steps if replays(task, state, tuple(s.index for s in steps)) else None


class Repair:
    """One repair, from the release to the next plan (or the same one again).

    Args:
        owner: The behaviour that runs it (its blackboard, services and planner).
    """

    def __init__(self, owner: RepairOwner) -> None:
        self.owner = owner
        self._release: SkillRunner | None = SkillRunner(
            owner.services.robot.release(), owner.services
        )
        self._released: SkillResult | None = None
        self._frame: CameraFrame | None = None
        self._move: RecoveryMove | None = None
        self._steps: tuple[PlanStep, ...] | None = None

    def poll(self) -> bool:
        """Do this tick's share; True once the repair is done."""
        owner = self.owner
        if self._release is not None:
            released = self._release.poll()
            if released is None:
                owner.feedback_message = "releasing the parts and going home"
                return False
            self._release, self._released = None, released
            self._frame = owner.services.robot.capture()
            owner.feedback_message = "looking at the table again"
            return False
        if self._move is not None:
            if not self._move.poll():
                owner.feedback_message = f"recovering: {self._move.move.why}"
                return False
            return self._restart()
        return self._decide()

    def stop(self) -> None:
        """Stop a motion that is still running (an abort)."""
        if self._release is not None:
            self._release.stop()
            self._release = None
        if self._move is not None:
            self._move.stop()
            self._move = None

    def _decide(self) -> bool:
        """Look at the new frame, take the world's report, then give up or start a recovery."""
        owner, bb, services = self.owner, self.owner.bb, self.owner.services
        assert self._released is not None and self._frame is not None
        sight = look_again(services, self._frame, bb.get(keys.SCENE),
                           props_before=bb.get(keys.PROP_READINGS))  # fmt: skip
        bb.set(keys.SCENE, sight.scene)
        bb.set(keys.PROP_READINGS, sight.props)
        bb.set(keys.STATE, services.world_facts.reported(bb.get(keys.STATE)))
        failure: ActionFailure = bb.get(keys.FAILURE)
        plan: CurrentPlan | None = bb.get(keys.PLAN)
        failure, disturbed = self._neighbourhood(failure, plan, sight)
        if failure.recover and plan is not None and plan.construction is not None:
            self._steps = _from_the_join(plan, services.grounded.task, bb.get(keys.STATE))
            if self._steps is not None:
                keep = plan.construction.pair
                joining = failure.outcome is Outcome.ATTACH_FAILED
                move = disturbed or choose_move(failure.reason, sight, keep, joining)
                if not services.settings.recovery_moves:
                    move = Move(None, None, "recovery moves are off")
                self._move = RecoveryMove(services, move, sight)
                return False
            owner.record_attempt(plan, failure.outcome, failure.reason, failure.measured,
                                 failure.kind)  # fmt: skip
            self._emit_recovery(plan, failure, retried=False)
        self._give_up(plan, failure)
        return True

    def _neighbourhood(
        self, failure: ActionFailure, plan: CurrentPlan | None, sight: Sight
    ) -> tuple[ActionFailure, Move | None]:
        """Report what lies in a prop's area; a use short beside it is an execution failure.

        Returns:
            The failure (made recoverable when a use fell short with an object in a prop's
            area and retries are left) and the move that clears the first such object.
        """
        owner, bb = self.owner, self.owner.bb
        keep = plan.construction.pair if plan is not None and plan.construction else ()
        found = intruders(bb.get(keys.PROP_AREAS), sight.scene, keep)
        if not found:
            return failure, None
        owner.services.trace.emit(
            "neighbourhood", n=failure.n, objects=[{"object": o, "prop": k} for o, k in found]
        )
        short = classify(failure.outcome, failure.reason).cause == "use_short"
        retries = owner.services.settings.recoveries
        if not short or failure.recover or plan is None or plan.retry >= retries:
            return failure, None
        name, kind = found[0]
        others = [o.points_world for n, o in sight.scene.items() if n != name]
        occupied = np.concatenate([sight.occupied, *others]) if others else sight.occupied
        spot = free_spot(occupied)
        why = f"{name} lies in the {kind}'s area"
        move = Move(name, spot, f"{why}: moved to ({spot[0]:.2f}, {spot[1]:.2f}) m"
                    if spot is not None else f"{why}, but no free spot is in reach")  # fmt: skip
        disturbed = dataclasses.replace(
            failure, kind="execution", recover=True, reason=f"{failure.reason} ({why})"
        )
        bb.set(keys.FAILURE, disturbed)
        return disturbed, move

    def _give_up(self, plan: CurrentPlan | None, failure: ActionFailure) -> None:
        """Record the failed construction with the planner and clear the plan."""
        owner, bb = self.owner, self.owner.bb
        released = self._released
        assert released is not None
        if owner.planner is not None and plan is not None and plan.op is not None:
            owner.planner.record_failure(plan.op)
        bb.set(keys.FAILURE, None)
        # The failed plan is dead: its subtree's gate must not let it run again.
        bb.set(keys.PLAN, None)
        owner.services.trace.emit(
            "repair", n=failure.n, released=released.success, reason=released.reason
        )
        owner.feedback_message = f"repaired: {released.reason}"

    def _restart(self) -> bool:
        """After the recovery's move: publish the same plan again, one retry on."""
        owner, bb = self.owner, self.owner.bb
        assert self._move is not None
        bb.set(keys.SCENE, self._move.sight.scene)
        bb.set(keys.PROP_READINGS, self._move.sight.props)
        plan: CurrentPlan = bb.get(keys.PLAN)
        failure: ActionFailure = bb.get(keys.FAILURE)
        assert self._steps is not None
        retried = dataclasses.replace(plan, steps=self._steps, retry=plan.retry + 1,
                                      pending=failure)  # fmt: skip
        self._emit_recovery(plan, failure, retried=True)
        bb.set(keys.FAILURE, None)
        owner.publish(retried)
        owner.feedback_message = f"retrying plan {plan.n} ({retried.retry}): {failure.reason}"
        return True

    def _emit_recovery(self, plan: CurrentPlan, failure: ActionFailure, retried: bool) -> None:
        """Trace the recovery: what failed, what was moved, whether the plan starts again."""
        released = self._released
        assert released is not None
        move = self._move.move if self._move is not None else None
        moved = self._move.result if self._move is not None else None
        self.owner.services.trace.emit(
            "recovery",
            n=plan.n,
            retry=plan.retry + 1,
            step=failure.step,
            kind=failure.kind,
            reason=failure.reason,
            released=released.success,
            release_reason=released.reason,
            moved=move.name if move is not None and move.spot is not None else None,
            spot=list(move.spot) if move is not None and move.spot is not None else None,
            why=move.why if move is not None else "the plan no longer reaches the goal",
            move_success=moved.success if moved is not None else None,
            move_reason=moved.reason if moved is not None else None,
            arrived=self._move.arrived if self._move is not None else None,
            retried=retried,
        )
