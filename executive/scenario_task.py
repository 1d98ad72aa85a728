"""A scenario's grounded planning task: its PDDL domain and problem, and the part binding.

A built-in scenario has its own problem, ``worlds/data/pddl/<domain>/<name>.pddl``. A scenario
built in code or read from another file (a test's small table, say) has none; its problem is
then written from the built-in problem of the same domain and tool with the scenario's parts
``obj0 .. obj<n-1>`` declared instead (``worlds/data/pddl/README.md``: "a problem of the same
shape with the parts it perceives"). The part symbols stand for the scenario's objects in file
order (:func:`worlds.scenario.part_binding`). An adaptability task (``fasten``, ``cook``,
``clean``: either of two tools) has no built-in scenario; its template is
``worlds/data/pddl/<domain>/adapt-<task>.pddl``.
"""

from __future__ import annotations

import re
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

from toolsmith.planner.grounding import ground
from toolsmith.planner.pddl.parsing import parse_domain, parse_problem
from toolsmith.planner.task import Task
from toolsmith.worlds.errors import ScenarioError
from toolsmith.worlds.files import read_text
from toolsmith.worlds.scenario import (
    PDDL_DIR,
    Scenario,
    builtin_scenarios,
    load_scenario,
    part_binding,
)

_PARTS = re.compile(r"(?:obj\d+\s+)*obj\d+\s*-\s*cons-part")
_NAME = re.compile(r"\(\s*problem\s+[^\s)]+\s*\)")


@dataclass(frozen=True)
class ScenarioTask:
    """The grounded task of a scenario.

    Attributes:
        task: The grounded STRIPS task.
        binding: Part symbol (``obj3``) -> the scenario's object name.
        tool: The scenario's tool-use action (``flip``, ``hit``, ...), or its adaptability
            task (``fasten``, ...).
        domain_file: The PDDL domain it was parsed from.
        problem_text: The PDDL problem it was parsed from (written, for custom scenarios).
        uses: The tool-use actions that achieve the task (``(tool,)``, or an adapt task's two).
    """

    task: Task
    binding: Mapping[str, str]
    tool: str
    domain_file: Path
    problem_text: str
    uses: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        """Default ``uses`` to the one tool."""
        if not self.uses:
            object.__setattr__(self, "uses", (self.tool,))

    def symbol_of(self, name: str) -> str | None:
        """Return the part symbol bound to object ``name``, or None when it has none."""
        for symbol, bound in self.binding.items():
            if bound == name:
                return symbol
        return None

    def real(self, symbol: str) -> str:
        """Return the object a symbol stands for (the symbol itself when it is not a part)."""
        return self.binding.get(symbol, symbol)


def problem_text(scenario: Scenario) -> str:
    """Return the PDDL problem of a scenario: its own file, else one written for its parts.

    Raises:
        ScenarioError: No built-in problem of the scenario's domain and tool to start from.
    """
    own = PDDL_DIR / scenario.domain / f"{scenario.name}.pddl"
    if own.is_file():
        return read_text(own)
    template = _template(scenario)
    text = read_text(template)
    parts = " ".join(f"obj{i}" for i in range(len(scenario.objects)))
    if not _PARTS.search(text) or not _NAME.search(text):
        raise ScenarioError(f"{template}: expected '(problem NAME)' and 'obj0 ... - cons-part'")
    text = _PARTS.sub(f"{parts} - cons-part", text, count=1)
    text = _NAME.sub(f"(problem {scenario.name})", text, count=1)
    # The template's comments describe its own objects; say what this problem binds instead.
    body = [line for line in text.splitlines() if not line.lstrip().startswith(";")]
    head = [f"; {scenario.name}: written from {template.name} for its own parts:"]
    head += [f";   obj{i} = {name}" for i, name in enumerate(scenario.object_names)]
    return "\n".join([*head, *body]) + "\n"


def _template(scenario: Scenario) -> Path:
    """Return the built-in problem of a scenario with the same domain and tool (or task)."""
    if scenario.task.adaptive:
        return PDDL_DIR / scenario.domain / f"adapt-{scenario.task.tool}.pddl"
    for name, path in builtin_scenarios().items():
        builtin = load_scenario(path)
        if builtin.domain == scenario.domain and builtin.task.tool == scenario.task.tool:
            return PDDL_DIR / builtin.domain / f"{name}.pddl"
    raise ScenarioError(
        f"{scenario.origin}: no PDDL problem for a {scenario.domain} {scenario.task.tool} task "
        f"(expected {PDDL_DIR / scenario.domain / (scenario.name + '.pddl')})"
    )


def ground_scenario(scenario: Scenario) -> ScenarioTask:
    """Parse and ground the scenario's domain and problem.

    Raises:
        ScenarioError: No problem can be found or written for it.
        PlannerError: The PDDL does not parse or ground.
    """
    domain_file = PDDL_DIR / scenario.domain / "domain.pddl"
    if not domain_file.is_file():
        raise ScenarioError(f"scenario {scenario.name!r}: no PDDL file {domain_file}")
    domain = parse_domain(domain_file)
    text = problem_text(scenario)
    own = PDDL_DIR / scenario.domain / f"{scenario.name}.pddl"
    if own.is_file():
        task = ground(domain, parse_problem(own, domain))
    else:
        with tempfile.TemporaryDirectory(prefix="toolsmith-") as folder:
            problem_file = Path(folder) / f"{scenario.name}.pddl"
            problem_file.write_text(text, encoding="utf-8")
            task = ground(domain, parse_problem(problem_file, domain))
    binding = MappingProxyType(part_binding(scenario))
    return ScenarioTask(task, binding, scenario.task.tool, domain_file, text, scenario.task.uses)
