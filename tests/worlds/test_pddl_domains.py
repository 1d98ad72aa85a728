"""The project's PDDL domains parse, match their scenarios, and `toolsmith plan` solves them."""

from __future__ import annotations

import json

import pytest

from toolsmith.executive.cli.main import main
from toolsmith.planner.pddl.parsing import parse_domain, parse_problem
from toolsmith.worlds.scenario import (
    DOMAIN_TOOLS,
    builtin_scenarios,
    load_scenario,
    part_binding,
    pddl_files,
)


@pytest.mark.parametrize("domain_name", sorted(DOMAIN_TOOLS))
def test_domains_have_joins_and_exactly_the_checked_tool_actions(domain_name: str) -> None:
    scenario = next(
        load_scenario(n) for n in builtin_scenarios() if load_scenario(n).domain == domain_name
    )
    domain = parse_domain(pddl_files(scenario)[0])
    tools = DOMAIN_TOOLS[domain_name]
    names = {action.name for action in domain.actions}
    assert names == {*tools, *(f"join-{tool}" for tool in tools)}
    for tool in tools:
        join = domain.action(f"join-{tool}")
        assert [kind for _, kind in join.parameters] == ["cons-part", "cons-part"]
    assert domain.requirements <= {"strips", "typing", "equality", "negative-preconditions"}


@pytest.mark.parametrize("name", sorted(builtin_scenarios()))
def test_problems_bind_one_part_per_scenario_object(name: str) -> None:
    scenario = load_scenario(name)
    domain_path, problem_path = pddl_files(scenario)
    problem = parse_problem(problem_path, parse_domain(domain_path))
    parts = [obj for obj, kind in problem.objects.items() if kind == "cons-part"]
    assert sorted(parts) == sorted(part_binding(scenario))
    text = problem_path.read_text(encoding="utf-8")
    for symbol, object_name in part_binding(scenario).items():
        assert f";   {symbol} = {object_name}\n" in text


@pytest.mark.parametrize("name", sorted(builtin_scenarios()))
def test_toolsmith_plan_builds_the_tool_then_uses_it(
    name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = load_scenario(name)
    domain_path, problem_path = pddl_files(scenario)
    code = main(["plan", str(domain_path), str(problem_path), "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 0 and report["status"] == "solved"
    steps = [step.strip("()").split()[0] for step in report["plan"]]
    tool = scenario.task.tool
    assert steps == [f"join-{tool}", tool]
