"""The search node shared by searches and heuristics."""

from __future__ import annotations


class SearchNode:
    """One node of a search: a state plus the path that reached it.

    Attributes:
        state: The state as a bitset (see :mod:`planner.task`).
        g: Cost of the path from the initial state.
        phi: Feature score of the constructions made on that path (0 before any join).
        parent: The node this one was generated from, or ``None`` at the root.
        op: Index into ``Task.operators`` of the operator applied to ``parent``.
        h_data: Per-node data owned by a path-dependent heuristic (landmark count keeps the
            landmarks not yet reached here); ``None`` until a heuristic sets it.

    """

    __slots__ = ("g", "h_data", "op", "parent", "phi", "state")

    def __init__(
        self,
        state: int,
        g: float = 0.0,
        phi: float = 0.0,
        parent: SearchNode | None = None,
        op: int | None = None,
    ) -> None:
        self.state = state
        self.g = g
        self.phi = phi
        self.parent = parent
        self.op = op
        self.h_data: object | None = None

    def path(self) -> list[int]:
        """Return the operator indices from the root to this node, in order."""
        ops: list[int] = []
        node: SearchNode | None = self
        while node is not None and node.op is not None:
            ops.append(node.op)
            node = node.parent
        ops.reverse()
        return ops
