"""Robot skills in the simulated world: scan, join, use and release, each polled and cancellable.

Build a :class:`SkillContext` from a world, then run skills with :func:`run_skill` (blocking,
with a :class:`CancelToken` checked every physics step) or poll them (``start``/``step``/
``cancel``, the :class:`Skill` protocol) from a behaviour tree. Cancelling brakes the arm with
a ruckig jerk-limited stop (``TrajectoryExecutor.cancel``). ``SKILLS`` names the skill classes.
Every arm motion is a trajectory timed by toppra (:mod:`.keyframes`, or the existing
``MotionGenerator``) and tracked by the ``TrajectoryExecutor``; every outcome of a use is the
prop's physical check.

Simplifications, each explained where it is made:

- The hand holds the grasped handle with a ``JOINT_FIXED`` constraint limited to 10 N and
  10 N m rather than by finger friction alone, and the robot stops colliding with the tool
  (:mod:`.tool`).
- The hand always points down; the tool's tilts come from a virtual wrist, a rotation of that
  constraint about the grasp point timed with the arm's joints; its flick to turn an egg over
  runs at up to 24 rad/s, beyond the Panda's wrist (:mod:`.tool`, :mod:`.cooking`).
- The catalogue's pliers and tongs are rigid and always open: their lower jaw passes through
  the table while sliding under a part, and the closing is a fit rule plus a squaring-up of
  the part by the join's constraint (:mod:`.jaws`).
- Whether a tip goes in is the part's ``pierceable`` flag; a pierced part stops colliding with
  the tip (:mod:`.join`).
- While a tool is used, its handle does not collide with the prop, only its action part does
  (:mod:`.use`).
- The spectrometer is a ray cast from the hand that reads the true material of the body it hits
  (:mod:`.scan`).
- Bodies at rest are let sleep (PyBullet's deactivation) for speed: the world creates objects and
  dirt able to sleep, and :mod:`.context` puts those at rest to sleep.
"""

from __future__ import annotations

from collections.abc import Mapping

from toolsmith.manipulation.skills.context import SkillConfig, SkillContext
from toolsmith.manipulation.skills.join import JoinSkill
from toolsmith.manipulation.skills.release import Frame, ReleaseSkill, object_poses
from toolsmith.manipulation.skills.results import CancelToken, Skill, SkillResult, run_skill
from toolsmith.manipulation.skills.scan import ScanSkill, true_scan_target
from toolsmith.manipulation.skills.tool import HeldTool, Join
from toolsmith.manipulation.skills.use import TASK_PROPS, UseSkill

SKILLS: dict[str, type[ScanSkill] | type[JoinSkill] | type[UseSkill] | type[ReleaseSkill]] = {
    "scan": ScanSkill,
    "join": JoinSkill,
    "use": UseSkill,
    "release": ReleaseSkill,
}
"""Skill name -> skill class."""


def scan(ctx: SkillContext, name: str, token: CancelToken | None = None) -> SkillResult:
    """Run :class:`ScanSkill` on object ``name`` to the end, aimed from the simulator's truth.

    For skill tests and benchmarks (:func:`~.scan.true_scan_target`); the robot aims its scans
    from the camera's cloud.
    """
    return run_skill(ScanSkill(ctx, name, true_scan_target(ctx, name)), token)


def join(
    ctx: SkillContext, action_part: str, handle: str, token: CancelToken | None = None
) -> SkillResult:
    """Run :class:`JoinSkill` to the end; the result's ``tool`` is the held tool."""
    return run_skill(JoinSkill(ctx, action_part, handle), token)


def use(
    ctx: SkillContext, tool: HeldTool | None, task: str, token: CancelToken | None = None
) -> SkillResult:
    """Run :class:`UseSkill` for ``task`` with ``tool`` (default the held one) to the end."""
    return run_skill(UseSkill(ctx, tool, task), token)


def release(
    ctx: SkillContext,
    rest_poses: Mapping[str, Frame] | None = None,
    token: CancelToken | None = None,
) -> SkillResult:
    """Run :class:`ReleaseSkill` to the end: set down what the hand holds and go home."""
    return run_skill(ReleaseSkill(ctx, rest_poses), token)


__all__ = [
    "SKILLS",
    "TASK_PROPS",
    "CancelToken",
    "Frame",
    "HeldTool",
    "Join",
    "JoinSkill",
    "ReleaseSkill",
    "ScanSkill",
    "Skill",
    "SkillConfig",
    "SkillContext",
    "SkillResult",
    "UseSkill",
    "join",
    "object_poses",
    "release",
    "run_skill",
    "scan",
    "use",
]
