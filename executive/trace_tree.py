"""The behaviour tree as it was at a tick of a run, rebuilt from a trace and drawn as text or dot.

The structure comes from the latest ``tree`` event at or before the tick; the statuses from
every ``tick`` event up to and including it (each reports only the behaviours whose status
changed). Statuses are kept by behaviour name across subtree swaps, so a behaviour the runner
never reported is ``INVALID``. Works from the trace alone: no py_trees, no simulator.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass

from toolsmith.executive.errors import TraceError
from toolsmith.executive.trace import TraceContents

STATUSES = ("RUNNING", "SUCCESS", "FAILURE", "INVALID")
STATUS_MARKS = {"SUCCESS": "✓", "FAILURE": "✕", "RUNNING": "*", "INVALID": "-"}
"""py_trees' unicode status marks."""

DOT_STATUS_COLOURS = {
    "SUCCESS": "green3",
    "FAILURE": "red",
    "RUNNING": "blue",
    "INVALID": "gray60",
}
"""Border colour of a node in the dot drawing, by status."""


@dataclass(frozen=True)
class TreeNode:
    """One behaviour of a recorded tree.

    Attributes:
        name: the behaviour's name (unique within its tree).
        type: its class name, for example ``"Sequence"`` or ``"JoinTool"``.
        children: its children, in order.
        memory: a composite's memory flag where the trace records one, else None.
    """

    name: str
    type: str
    children: tuple[TreeNode, ...] = ()
    memory: bool | None = None

    def walk(self) -> Iterator[TreeNode]:
        """Yield this node and its descendants, depth first."""
        yield self
        for child in self.children:
            yield from child.walk()

    @property
    def kind(self) -> str:
        """Return ``parallel``, ``selector``, ``sequence``, ``decorator`` or ``behaviour``.

        Judged from the type name (``PlanSequence`` is a sequence) and, for the rest, whether
        the node has children.
        """
        lowered = self.type.lower()
        for kind, words in (
            ("parallel", ("parallel",)),
            ("selector", ("selector", "fallback")),
            ("sequence", ("sequence",)),
        ):
            if any(word in lowered for word in words):
                return kind
        return "decorator" if self.children else "behaviour"


def parse_tree(data: object, where: str) -> TreeNode:
    """Return the tree of a ``tree`` event's ``tree`` field.

    Args:
        data: ``{"name": str, "type": str, "children": [...]}``, nested; ``memory`` optional.
        where: ``file:line``, for error messages.

    Raises:
        TraceError: on a malformed node or a name used twice.
    """
    root = _parse_node(data, where, "tree")
    seen: set[str] = set()
    for node in root.walk():
        if node.name in seen:
            raise TraceError(f"{where}: tree: behaviour name {node.name!r} is used twice")
        seen.add(node.name)
    return root


def _parse_node(data: object, where: str, path: str) -> TreeNode:
    """Parse one node and its children; ``path`` locates it in the message."""
    if not isinstance(data, dict):
        raise TraceError(f"{where}: {path}: expected an object, got {data!r}")
    name, kind, children = data.get("name"), data.get("type"), data.get("children", [])
    memory = data.get("memory")
    if not isinstance(name, str) or not name:
        raise TraceError(f"{where}: {path}.name: expected a non-empty string, got {name!r}")
    if not isinstance(kind, str):
        raise TraceError(f"{where}: {path}.type: expected a string, got {kind!r}")
    if not isinstance(children, list):
        raise TraceError(f"{where}: {path}.children: expected a list, got {children!r}")
    if memory is not None and not isinstance(memory, bool):
        raise TraceError(f"{where}: {path}.memory: expected a bool, got {memory!r}")
    parsed = tuple(
        _parse_node(child, where, f"{path}.children[{i}]") for i, child in enumerate(children)
    )
    return TreeNode(name, kind, parsed, memory)


@dataclass(frozen=True)
class TreeSnapshot:
    """The tree at one tick.

    Attributes:
        tick: the tick it shows.
        tree_tick: the tick of the ``tree`` event its structure comes from.
        tree: the structure.
        statuses: behaviour name -> status, as accumulated up to the tick.
    """

    tick: int
    tree_tick: int
    tree: TreeNode
    statuses: Mapping[str, str]

    def status(self, name: str) -> str:
        """Return a behaviour's status at the tick (INVALID when never reported)."""
        return self.statuses.get(name, "INVALID")


def _tick_of(contents: TraceContents, index: int) -> int:
    """Return the ``tick`` field of a ``tree`` or ``tick`` event, checked."""
    tick = contents.events[index].get("tick")
    if isinstance(tick, bool) or not isinstance(tick, int) or tick < 0:
        raise TraceError(f"{contents.where(index)}: tick: expected a whole number, got {tick!r}")
    return tick


def _changes_of(contents: TraceContents, index: int) -> Mapping[str, str]:
    """Return a ``tick`` event's ``changes``, checked."""
    changes = contents.events[index].get("changes", {})
    if not isinstance(changes, dict):
        raise TraceError(f"{contents.where(index)}: changes: expected an object, got {changes!r}")
    for name, status in changes.items():
        if status not in STATUSES:
            raise TraceError(
                f"{contents.where(index)}: changes.{name}: expected one of "
                f"{', '.join(STATUSES)}, got {status!r}"
            )
    return changes


def tick_range(contents: TraceContents) -> tuple[int, int] | None:
    """Return the first and last tick of the ``tree`` and ``tick`` events, or None if none."""
    ticks = [
        _tick_of(contents, i)
        for i, event in enumerate(contents.events)
        if event["event"] in ("tree", "tick")
    ]
    return (min(ticks), max(ticks)) if ticks else None


def tree_at_tick(contents: TraceContents, tick: int) -> TreeSnapshot:
    """Rebuild the tree at ``tick``: the latest structure at or before it, statuses up to it.

    Args:
        contents: the trace.
        tick: the tick to show.

    Returns:
        The snapshot.

    Raises:
        TraceError: when the tick lies outside the trace's ticks, no tree was recorded by then,
            or a ``tree`` or ``tick`` event is malformed.
    """
    span = tick_range(contents)
    if span is None:
        raise TraceError(f"{contents.path}: the trace records no tree")
    if not span[0] <= tick <= span[1]:
        raise TraceError(f"--tick {tick}: the trace has ticks {span[0]} to {span[1]}")
    found: tuple[int, TreeNode] | None = None
    statuses: dict[str, str] = {}
    for index, event in enumerate(contents.events):
        if event["event"] not in ("tree", "tick") or _tick_of(contents, index) > tick:
            continue
        if event["event"] == "tree":
            found = (
                _tick_of(contents, index),
                parse_tree(event.get("tree"), contents.where(index)),
            )
        else:
            statuses.update(_changes_of(contents, index))
    if found is None:
        raise TraceError(f"--tick {tick}: no tree was recorded at or before tick {tick}")
    return TreeSnapshot(tick, found[0], found[1], statuses)


ASCII_SYMBOLS = {
    "parallel": "/_/",
    "selector": "[o]",
    "sequence": "[-]",
    "decorator": "-^-",
    "behaviour": "-->",
}
"""py_trees' type symbols; composites with memory are drawn ``{o}`` and ``{-}``."""


def _symbol(node: TreeNode) -> str:
    """Return the node's py_trees type symbol."""
    symbol = ASCII_SYMBOLS[node.kind]
    if node.memory and node.kind in ("selector", "sequence"):
        symbol = "{" + symbol[1] + "}"
    return symbol


def render_ascii(snapshot: TreeSnapshot) -> str:
    """Draw the snapshot as py_trees' unicode tree: ``[o] Name [✓]``, four spaces a level."""
    lines: list[str] = []

    def draw(node: TreeNode, depth: int) -> None:
        mark = STATUS_MARKS[snapshot.status(node.name)]
        lines.append(f"{'    ' * depth}{_symbol(node)} {node.name} [{mark}]")
        for child in node.children:
            draw(child, depth + 1)

    draw(snapshot.tree, 0)
    return "\n".join(lines) + "\n"


DOT_SHAPES = {
    "parallel": ("parallelogram", "gold"),
    "selector": ("octagon", "cyan"),
    "sequence": ("box", "orange"),
    "decorator": ("ellipse", "ghostwhite"),
    "behaviour": ("ellipse", "gray"),
}
"""Shape and fill of each kind of node, as py_trees' dot drawing."""


def _quoted(text: str) -> str:
    """Return ``text`` as a dot double-quoted string."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def render_dot(snapshot: TreeSnapshot) -> str:
    """Return Graphviz dot text of the snapshot: py_trees' shapes, status as border and mark."""
    lines = [
        f"digraph {_quoted(f'tick {snapshot.tick}')} {{",
        '  graph [fontname="times-roman", ordering=out];',
        '  node [style=filled, fontname="times-roman", penwidth=3];',
    ]
    for node in snapshot.tree.walk():
        status = snapshot.status(node.name)
        shape, fill = DOT_SHAPES[node.kind]
        label = f"{node.name}\n[{STATUS_MARKS[status]}] {status}"
        lines.append(
            f"  {_quoted(node.name)} [label={_quoted(label)}, shape={shape}, "
            f"fillcolor={fill}, color={DOT_STATUS_COLOURS[status]}];"
        )
    for node in snapshot.tree.walk():
        lines.extend(f"  {_quoted(node.name)} -> {_quoted(c.name)};" for c in node.children)
    lines.append("}")
    return "\n".join(lines) + "\n"
