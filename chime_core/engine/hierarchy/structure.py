"""H itself: the set of models keyed by the outcome each controls, seen as a graph of spaces.

The graph has the spaces as nodes and an edge from each model's policy and
contexts into its outcome. Every change of H must keep it acyclic; the depth
of a space (how many models stand between it and the primitives) orders
explanations by parsimony.
"""

from __future__ import annotations

from typing import Any

import networkx as nx

from chime_core.engine.model import LearnedModel, ModelStructure

__all__ = ["Hierarchy"]

UNSCORED_GAIN = 1.0  # the gain a space without a recorded one (a primitive) counts with in parsimony


class Hierarchy:
    """The set of models, keyed by the outcome space each controls."""

    def __init__(self) -> None:
        self.models: dict[str, LearnedModel] = {}
        self.gains: dict[str, float] = {}  # last data competence of each model

    def parsimony_key(self, space: str) -> tuple[int, float]:
        """Smaller is simpler: closer to the primitives, then better controlled."""
        return (self.depth(space), -self.gains.get(space, UNSCORED_GAIN))

    def __contains__(self, outcome: str) -> bool:
        return outcome in self.models

    def __len__(self) -> int:
        return len(self.models)

    def structures(self) -> list[ModelStructure]:
        return [m.structure for m in self.models.values()]

    def graph(self, structures: list[ModelStructure] | None = None) -> nx.DiGraph:
        """Spaces as nodes; policy and context edges into each model's outcome."""
        g = nx.DiGraph()
        for s in structures if structures is not None else self.structures():
            g.add_edge(s.policy, s.outcome, role="policy", model=s.label)
            for c in s.contexts:  # a policy's own value as context must not relabel the policy edge
                if c.space != s.outcome and not g.has_edge(c.space, s.outcome):
                    g.add_edge(c.space, s.outcome, role="context", model=s.label)
        return g

    def depth(self, space: str) -> int:
        """0 for a primitive (no model), else 1 + the depth of its model's policy."""
        seen: set[str] = set()
        d = 0
        while space in self.models and space not in seen:
            seen.add(space)
            space = self.models[space].structure.policy
            d += 1
        return d

    def below(self, space: str) -> set[str]:
        """The spaces down the chain of policies under ``space``: its policy, that one's policy, and so on."""
        found: set[str] = set()
        while space in self.models:
            space = self.models[space].structure.policy
            if space in found:
                break
            found.add(space)
        return found

    def acyclic_with(self, structure: ModelStructure) -> bool:
        """Would H stay acyclic with ``structure`` in place of its outcome's model (if any)?"""
        others = [s for s in self.structures() if s.outcome != structure.outcome]
        return _acyclic([*others, structure])

    def acyclic_among(self, structures: list[ModelStructure], dropped: tuple[str, ...] = ()) -> bool:
        """Would H stay acyclic with ``structures`` in place of their outcomes' models (if any), and
        without the models of the outcomes ``dropped``?"""
        replaced = {s.outcome for s in structures} | set(dropped)
        others = [s for s in self.structures() if s.outcome not in replaced]
        return _acyclic([*others, *structures])

    def node_link(self) -> dict[str, Any]:
        data: dict[str, Any] = nx.node_link_data(self.graph(), edges="edges")
        return data


def _acyclic(structures: list[ModelStructure]) -> bool:
    """Whether the graph of :meth:`Hierarchy.graph` over ``structures`` has no cycle (a policy that is its
    own outcome is one; a model's own outcome among its contexts is not). Asked for every candidate of
    every update, of a handful of models: a depth-first search over a dict, not a graph library's."""
    inputs: dict[str, set[str]] = {}
    for s in structures:
        into = inputs.setdefault(s.outcome, set())
        into.add(s.policy)
        into.update(c.space for c in s.contexts if c.space != s.outcome)
    done: set[str] = set()  # spaces from which no cycle can be reached
    for start in inputs:
        if start in done:
            continue
        path, stack = {start}, [(start, iter(inputs[start]))]
        while stack:
            node, pending = stack[-1]
            nxt = next(pending, None)
            if nxt is None:
                stack.pop()
                path.discard(node)
                done.add(node)
            elif nxt in path:
                return False
            elif nxt not in done and nxt in inputs:
                path.add(nxt)
                stack.append((nxt, iter(inputs[nxt])))
    return True
