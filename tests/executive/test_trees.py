"""The run tree: built and rendered without a simulator, ticked whole over a scripted robot."""

from __future__ import annotations

import subprocess
import sys

import py_trees
from run_doubles import (
    FOAM_JOIN,
    HIT_MATERIALS,
    HIT_SHAPE,
    HIT_USE,
    RecordingTrace,
    ScriptedRobot,
    failed,
    hit_scenario,
    run_hit,
    scripted_components,
    scripted_services,
)

from toolsmith.executive import blackboard_keys as keys
from toolsmith.executive.behaviours.base import ExecutiveSettings
from toolsmith.executive.behaviours.records import CurrentPlan
from toolsmith.executive.plan_mapping import PlanStep
from toolsmith.executive.runner import Runner
from toolsmith.executive.trees.plan_tree import create_plan_tree
from toolsmith.executive.trees.run_tree import (
    NO_PLAN_NAME,
    PLAN_SLOT,
    create_run_tree,
    find_selector,
)
from toolsmith.planner.construction import Construction

Status = py_trees.common.Status
SCENARIO = hit_scenario()
USE = HIT_USE


def test_the_tree_builds_and_renders_without_a_simulator() -> None:
    code = (
        "import sys\n"
        "import py_trees\n"
        "from toolsmith.executive.trees.run_tree import create_run_tree\n"
        "root = create_run_tree()\n"
        "print(py_trees.display.ascii_tree(root))\n"
        "heavy = [m for m in ('pybullet', 'torch', 'open3d') if m in sys.modules]\n"
        "print('heavy:', heavy)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert "heavy: []" in out
    for name in ("Toolsmith", "Gather data", "Run until done", "Plan or repair", "Task done?"):
        assert name in out


def test_the_root_is_a_parallel_of_data_and_a_guarded_priority_selector() -> None:
    root = create_run_tree()
    assert isinstance(root, py_trees.composites.Parallel)
    gather, task = root.children
    assert [c.name for c in gather.children] == ["Perceive scene", "Scan objects", "Score objects"]
    selector = find_selector(root)
    assert task.children == [selector, task.children[1]]
    names = [c.name for c in selector.children]
    assert names[:PLAN_SLOT] == [
        "Abort requested?",
        "Run timed out?",
        "Budget spent?",
        "Goal reached?",
        "No candidate left?",
    ]
    assert names[PLAN_SLOT:] == [NO_PLAN_NAME, "Plan or repair", "Idle"]
    every = [node.name for node in root.iterate()]
    assert len(every) == len(set(every))


def test_a_plan_subtree_is_a_gated_memory_sequence_named_by_its_attempt() -> None:
    steps = (
        PlanStep(3, "join", "(join-hit a b)", "hit", "a", "b"),
        PlanStep(7, "symbolic", "(grab nail1)"),
        PlanStep(9, "use", "(hit nail1 wood-block)", "hit"),
    )
    tree = create_plan_tree(CurrentPlan(4, steps, 3, Construction("hit", "a", "b", True, 1.0)))
    assert isinstance(tree, py_trees.composites.Sequence) and tree.memory
    assert [c.name for c in tree.children] == [
        "Plan 4 current?",
        "4.1 (join-hit a b)",
        "4.2 (grab nail1)",
        "4.3 (hit nail1 wood-block)",
    ]
    assert [type(c).__name__ for c in tree.children[1:]] == [
        "RunSkillStep",
        "ApplySymbolicStep",
        "RunSkillStep",
    ]


def test_a_failed_use_is_repaired_and_the_next_plan_is_swapped_in() -> None:
    robot = ScriptedRobot(outcomes={USE: (48, failed("nail 0.1 mm deep"))})
    # only the first use fails: afterwards the scripted use succeeds
    runner, trace = run_hit(_FailOnce(robot))
    result = runner.result(SCENARIO.name, SCENARIO.seed, None)
    assert runner.root.status == Status.SUCCESS and result.success
    assert [(*a.construction.pair, a.outcome) for a in result.attempts] == [
        ("yellow_foam", "screwdriver_small", "use_failed"),
        ("metal_square", "wood_long_endPoint", "success"),
    ]
    assert robot.log.count("release") == 2  # home after the scans, the repair
    trees = trace.of("tree")
    assert len(trees) == 3  # the start, plan 1, plan 2
    slot = [t["tree"]["children"][1]["children"][0]["children"][PLAN_SLOT] for t in trees]
    assert [s["name"] for s in slot] == [NO_PLAN_NAME, "Plan 1", "Plan 2"]
    ticks = trace.of("tick")
    assert ticks[0]["tick"] == 1 and ticks[0]["changes"]["Perceive scene"] == "RUNNING"
    assert ticks[-1]["changes"]["Toolsmith"] == "SUCCESS"
    assert result.outcome == "success" and result.failed_attempts == 1


def test_the_budget_stops_the_run_after_the_repair() -> None:
    robot = ScriptedRobot(outcomes={USE: (48, failed("nail 0.1 mm deep"))})
    runner, _ = run_hit(robot, ExecutiveSettings(budget=2))
    result = runner.result(SCENARIO.name, SCENARIO.seed, None)
    assert runner.root.status == Status.FAILURE
    assert result.outcome == "budget" and result.failed_attempts == 2
    assert robot.log.count("release") == 3 and robot.held is None  # home, two repairs


def test_when_nothing_works_the_run_ends_exhausted() -> None:
    robot = ScriptedRobot(outcomes={USE: (24, failed("nail 0.1 mm deep"))})
    runner, trace = run_hit(robot)
    result = runner.result(SCENARIO.name, SCENARIO.seed, None)
    assert result.outcome == "exhausted" and not result.success
    pairs = {a.construction.pair for a in result.attempts}
    assert len(pairs) == len(result.attempts) == 12  # every ordered pair of four objects
    assert trace.of("plan")[-1]["status"] == "unsolvable"


def test_a_scripted_run_is_deterministic() -> None:
    first = run_hit(_FailOnce(ScriptedRobot(outcomes={USE: (48, failed("no"))})))[1].events
    second = run_hit(_FailOnce(ScriptedRobot(outcomes={USE: (48, failed("no"))})))[1].events
    strip = [{k: v for k, v in e.items() if k not in ("seconds", "t_wall")} for e in first]
    assert strip == [{k: v for k, v in e.items() if k not in ("seconds", "t_wall")} for e in second]


class _FailOnce:
    """A scripted robot whose scripted outcomes apply to the first attempt only."""

    def __init__(self, robot: ScriptedRobot) -> None:
        self.robot = robot
        self.log = robot.log
        self.joined = False

    def __getattr__(self, name: str) -> object:
        return getattr(self.robot, name)

    def skill(self, step: PlanStep, variant: int = 0) -> object:
        skill = self.robot.skill(step, variant)
        self.joined = self.joined or step.label.startswith("(join")
        if step.label.startswith("(join") and step.label != FOAM_JOIN:
            self.robot.outcomes.clear()
        return skill

    def release(self) -> object:
        if self.joined:  # a repair, not the arm going home after the scans
            self.robot.outcomes.clear()
        return self.robot.release()


def test_a_perception_failure_fails_the_run_with_the_reason() -> None:
    from toolsmith.perception.errors import PerceptionError

    def broken(frame: object, declared: object) -> object:
        raise PerceptionError("no table in view")

    trace = RecordingTrace()
    services = scripted_services(
        SCENARIO, ScriptedRobot(), scripted_components(HIT_SHAPE, HIT_MATERIALS), trace=trace
    )
    services.segmenter = broken  # type: ignore[assignment]
    keys.reset_blackboard(services.grounded.task.initial_state)
    runner = Runner(create_run_tree(), services)
    assert runner.run() == Status.FAILURE
    result = runner.result(SCENARIO.name, SCENARIO.seed, None)
    assert result.outcome == "perception_failed"
    assert result.reason == "perception failed: no table in view"
    assert runner.ticks == 2 and result.attempts == ()
