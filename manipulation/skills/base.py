"""The engine under every skill: a generator that yields once per physics step.

A skill's body is a generator (``_body``) that plans, then executes motions through
:meth:`SkillBase.execute`, which steps the arm's :class:`TrajectoryExecutor`, turns the virtual
wrist on schedule and checks the held tool's join after every step. ``step(n)`` resumes the
generator for ``n`` physics steps, so a behaviour tree can poll a skill without blocking.

Expected failures end the body with a :class:`SkillResult`; inside the body they are raised as
:class:`SkillFailed` (and a cancel as :class:`SkillCancelled`) so that helpers several calls
deep can stop the skill. Neither exception leaves ``step``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Generator, Sequence
from typing import TYPE_CHECKING

import numpy as np
import pybullet as p

from toolsmith.manipulation.collision import CollisionChecker
from toolsmith.manipulation.errors import ManipulationError
from toolsmith.manipulation.execution import ExecutionResult, ExecutionStatus
from toolsmith.manipulation.kinematics import JointStateSaver, current_end_effector_pose
from toolsmith.manipulation.skills.context import TIME_STEP_S, SkillContext
from toolsmith.manipulation.skills.geometry import best_yaw, matrix
from toolsmith.manipulation.skills.keyframes import (
    Keyframe,
    Limits,
    PlannedMotion,
    WristSchedule,
    plan_joint_move,
    plan_keyframes,
)
from toolsmith.manipulation.skills.results import CANCELLED, SkillResult
from toolsmith.manipulation.skills.results import SkillFailed as SkillFailed  # the context's too

if TYPE_CHECKING:
    from toolsmith.manipulation.skills.tool import HeldTool
    from toolsmith.worlds.spectrometer import SpectrumReading

Steps = Generator[None, None, None]


class SkillCancelled(Exception):
    """The skill was cancelled; raised after the arm has stopped."""


class SkillBase:
    """Start/step/cancel on top of a generator body; subclasses implement ``_body``."""

    name = "skill"

    def __init__(self, ctx: SkillContext) -> None:
        """Keep the context; nothing runs before ``start``."""
        self.ctx = ctx
        self.measured: dict[str, float] = {}
        self._generator: Generator[None, None, SkillResult] | None = None
        self._result: SkillResult | None = None
        self._cancel_requested = False
        self._steps = 0
        self._wall_start = 0.0
        self._phase = "starting"

    @property
    def sim_time_s(self) -> float:
        """Simulated time spent so far, s."""
        return self._steps * TIME_STEP_S

    @property
    def result(self) -> SkillResult | None:
        """The outcome once done, else None."""
        return self._result

    def start(self) -> None:
        """Create the body generator (nothing is simulated yet)."""
        self._generator = self._body()
        self._wall_start = time.perf_counter()

    def cancel(self) -> None:
        """Ask the skill to stop: the arm brakes smoothly at the next step."""
        self._cancel_requested = True

    def step(self, max_steps: int = 1) -> bool:
        """Advance by at most ``max_steps`` physics steps; return True when done."""
        if self._result is not None:
            return True
        if self._generator is None:
            self.start()
        assert self._generator is not None
        try:
            for _ in range(max_steps):
                next(self._generator)
        except StopIteration as stop:
            self._finish(stop.value)
        except SkillFailed as failure:
            self.measured.update(failure.measured)
            self._finish(self._outcome(False, failure.reason))
        except SkillCancelled:
            self._finish(self._outcome(False, f"{CANCELLED} while {self._phase}"))
        return self._result is not None

    def _body(self) -> Generator[None, None, SkillResult]:
        """The skill: yields once per physics step and returns the result."""
        raise NotImplementedError(f"{type(self).__name__} has no skill body")

    def _outcome(
        self,
        success: bool,
        reason: str,
        spectrum: SpectrumReading | None = None,
        tool: HeldTool | None = None,
    ) -> SkillResult:
        """Build the result with the timings and the measurements so far."""
        return SkillResult(
            success,
            reason,
            dict(self.measured),
            time.perf_counter() - self._wall_start,
            self.sim_time_s,
            spectrum,
            tool,
        )

    def _finish(self, result: SkillResult) -> None:
        self._result = result

    def _tick(self) -> None:
        """Bookkeeping after one physics step: count it and check the held tool's join."""
        self._steps += 1
        held = self.ctx.held
        if held is not None:
            held.monitor()

    def _check_cancel(self) -> None:
        if self._cancel_requested:
            raise SkillCancelled

    @property
    def phase_name(self) -> str:
        """What the skill does now."""
        return self._phase

    def phase(self, description: str) -> None:
        """Name what the skill does now (it appears in a cancel's reason)."""
        self._phase = description

    # -- motion -------------------------------------------------------------------------------

    def execute(
        self, motion: PlannedMotion, on_step: Callable[[], None] | None = None
    ) -> Generator[None, None, ExecutionResult]:
        """Run ``motion`` to the end, braking on cancel or when the tool comes apart.

        ``on_step`` is called after every physics step (e.g. to watch for an impact).

        Raises (inside the body):
            SkillCancelled: after the arm stopped on a cancel.
            SkillFailed: when the execution failed or the held tool came apart.
        """
        self._check_cancel()
        executor, held = self.ctx.executor, self.ctx.held
        wrist = motion.wrist
        executor.start(motion.trajectory)
        t, stopping = 0.0, False
        while True:
            t += TIME_STEP_S
            if wrist is not None and held is not None:
                held.set_wrist(wrist.at(t))
            done = executor.step()
            self._tick()
            if on_step is not None:
                on_step()
            yield
            if done:
                break
            broken = held is not None and held.broken is not None
            if not stopping and (self._cancel_requested or broken):
                executor.cancel()
                if wrist is not None:
                    wrist = self._stop_wrist(wrist, t)
                stopping, t = True, 0.0
        result = executor.result
        assert result is not None
        return self._judge(result)

    def _stop_wrist(self, wrist: WristSchedule, t: float) -> WristSchedule:
        cfg = self.ctx.config
        return wrist.stopped(
            t, cfg.wrist_velocity_rad_s, cfg.wrist_acceleration_rad_s2, TIME_STEP_S
        )

    def _judge(self, result: ExecutionResult) -> ExecutionResult:
        held = self.ctx.held
        if held is not None and held.broken is not None:
            raise SkillFailed(held.broken)
        if result.status is ExecutionStatus.CANCELLED or self._cancel_requested:
            raise SkillCancelled
        if result.status is ExecutionStatus.FAILED:
            raise SkillFailed(f"{self._phase}: execution failed: {result.message}")
        return result

    def wait(self, seconds: float) -> Steps:
        """Simulate ``seconds`` with the arm holding still (the tool's join is checked)."""
        for _ in range(round(seconds / TIME_STEP_S)):
            self._check_cancel()
            p.stepSimulation(physicsClientId=self.ctx.client_id)
            self._tick()
            yield

    def keyframe(self) -> Keyframe:
        """The hand's measured state as a keyframe, with the held tool's wrist."""
        pose = current_end_effector_pose(self.ctx.arm)
        yaw = best_yaw(matrix(pose.quaternion))
        held = self.ctx.held
        wrist = held.wrist if held is not None else (0.0, 0.0, 0.0, 1.0)
        return Keyframe(pose.position, yaw, wrist)

    def plan(
        self,
        keyframes: Sequence[Keyframe],
        speed: float | None = None,
        checker: CollisionChecker | None = None,
        wrist_scale: float = 1.0,
    ) -> PlannedMotion | str:
        """Plan from the hand's current state through ``keyframes``; a reason when impossible.

        Args:
            keyframes: the targets (the current state is prepended).
            speed: share of the joint limits (default the config's).
            checker: collision check of the IK waypoints (default :meth:`arm_checker`: the
                arm, not the tool, which is meant to touch things).
            wrist_scale: multiplies the wrist's velocity and acceleration limits.
        """
        cfg = self.ctx.config
        checker = self.arm_checker() if checker is None else checker
        limits = Limits(
            cfg.speed if speed is None else speed,
            cfg.wrist_velocity_rad_s * wrist_scale,
            cfg.wrist_acceleration_rad_s2 * wrist_scale,
        )
        return self._plan_from(self.keyframe(), keyframes, limits, checker)[0]

    def plan_chain(self, moves: Sequence[tuple[Keyframe, float]]) -> list[PlannedMotion] | str:
        """Plan several moves one after the other before any of them runs.

        Each move (a target keyframe and a speed share) is planned from where the previous one
        ends: the arm is set there for planning and put back afterwards. Once a move needs the
        hand turned half a turn (:meth:`Keyframe.flipped`), the later ones keep it turned.

        Returns:
            The motions, or the reason the first impossible one is impossible.
        """
        arm, plans, cfg = self.ctx.arm, [], self.ctx.config
        checker = self.arm_checker()
        flipped = False
        with JointStateSaver(self.ctx.client_id, arm.body_id):
            start = self.keyframe()
            for wanted, speed in moves:
                target = wanted.flipped() if flipped else wanted
                limits = Limits(speed, cfg.wrist_velocity_rad_s, cfg.wrist_acceleration_rad_s2)
                plan, used = self._plan_from(start, [target], limits, checker)
                flipped = flipped != (used[-1] is not target)
                if isinstance(plan, str):
                    return plan
                plans.append(plan)
                arm.set_joint_positions(plan.trajectory.positions[-1])
                start = Keyframe(self.keyframe().position, self.keyframe().yaw, used[-1].wrist)
        return plans

    def _plan_from(
        self,
        start: Keyframe,
        keyframes: Sequence[Keyframe],
        limits: Limits,
        checker: CollisionChecker,
    ) -> tuple[PlannedMotion | str, Sequence[Keyframe]]:
        """Plan through ``keyframes``, or else through them with the hand turned half a turn.

        The second try uses :meth:`Keyframe.flipped` (the last joint may run out of range one
        way). Returns the plan (or the first try's reason) and the keyframes it used.
        """
        arm, seed = self.ctx.arm, self.ctx.config.seed
        plan = plan_keyframes(arm, [start, *keyframes], limits, TIME_STEP_S, checker, seed)
        if isinstance(plan, str):
            flipped = [keyframe.flipped() for keyframe in keyframes]
            retry = plan_keyframes(arm, [start, *flipped], limits, TIME_STEP_S, checker, seed)
            if not isinstance(retry, str):
                return retry, flipped
        return plan, keyframes

    def move(
        self,
        keyframes: Sequence[Keyframe],
        speed: float | None = None,
        checker: CollisionChecker | None = None,
        wrist_scale: float = 1.0,
        on_step: Callable[[], None] | None = None,
    ) -> Generator[None, None, Keyframe]:
        """Plan (as :meth:`plan`) and execute; return the last keyframe.

        Raises (inside the body):
            SkillFailed: when there is no plan or the execution fails.
        """
        self._check_cancel()
        plan = self.plan(keyframes, speed, checker, wrist_scale)
        if isinstance(plan, str):
            raise SkillFailed(f"{self._phase}: {plan}")
        yield from self.execute(plan, on_step)
        return keyframes[-1]

    def move_joints(self, q_goal: np.ndarray, speed: float) -> Generator[None, None, None]:
        """Move straight in joint space to ``q_goal`` (7,) rad at ``speed`` of the limits."""
        self._check_cancel()
        plan = plan_joint_move(self.ctx.arm, q_goal, speed, TIME_STEP_S)
        if isinstance(plan, str):
            raise SkillFailed(f"{self._phase}: {plan}")
        yield from self.execute(plan)

    def arm_checker(self) -> CollisionChecker:
        """Return a collision checker of the arm's links (not the tool) against the obstacles.

        The obstacles are the table, the objects and the props' static bodies, less the held
        tool's bodies.
        """
        ctx = self.ctx
        tool = ctx.held.body_ids if ctx.held is not None else ()
        obstacles = [body for body in ctx.obstacles if body not in tool]
        return CollisionChecker(ctx.client_id, ctx.arm, obstacles, margin_m=0.0)

    @property
    def held(self) -> HeldTool:
        """The tool in the hand.

        Raises (inside the body):
            SkillFailed: when the hand holds nothing.
        """
        if self.ctx.held is None:
            raise SkillFailed("the hand holds no tool")
        return self.ctx.held


class PairSkill(SkillBase):
    """A skill on an (action part, handle) pair: the join, and the helpers that grasp or clamp."""

    def __init__(self, ctx: SkillContext, action_part: str, handle: str) -> None:
        """Check the names; nothing moves before ``step``.

        Raises:
            ManipulationError: on an unknown object or when both names are the same.
        """
        super().__init__(ctx)
        if action_part == handle:
            raise ManipulationError(f"join: the action part and the handle are both {handle!r}")
        self.part_name, self.handle_name = action_part, handle
        self.part_spec, self.handle_spec = ctx.spec(action_part), ctx.spec(handle)
        self.part_id = ctx.body(action_part)
