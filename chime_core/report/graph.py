"""The discovered hierarchy as a graph, like the paper's Fig. 4 (top).

Spaces are nodes, each model an arrow policy → outcome, its contexts dotted
arrows into the outcome (its own value, always a context, is not drawn).
Layers are fixed by depth — primitives at the bottom, each model one layer
above its policy — so the picture is the same for the same hierarchy and
reads bottom-up the way the hierarchy grew. With a ground truth, policy
arrows are green (a true edge), blue (a legitimate extra) or red (wrong),
missing true edges are drawn dashed, and the distractor spaces are counted
in one grey box instead of drawn: a hundred labels would hide the ten that
matter.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import networkx as nx

from chime_core.experiment.hierarchy_metrics import space_of
from chime_core.interfaces.benchmark import GroundTruth
from chime_core.report.style import new_figure

if TYPE_CHECKING:
    import numpy as np
    from matplotlib.patches import FancyBboxPatch

    #: A box in display space: its lower-left and upper-right corners.
    Extent = tuple[np.ndarray, np.ndarray]

__all__ = ["SpaceInfo", "hierarchy_figure", "hierarchy_graph", "layered_positions"]

TRUE, EXTRA, WRONG, UNJUDGED, MISSING = "true", "extra", "wrong", "unjudged", "missing"
EDGE_COLOURS = {TRUE: "#2ca02c", EXTRA: "#1f77b4", WRONG: "#d62728", UNJUDGED: "0.15", MISSING: "#d62728"}
NODE_STYLE = {  # kind: (face, edge, line style)
    "primitive": ("#fde4c8", "#b35806", "-"),
    "model": ("#dcebf7", "#2b6ca3", "-"),
    "context": ("white", "0.45", "--"),
    "distractor": ("#f9d3d3", "#d62728", "-"),
    "missing": ("white", "#d62728", "--"),
}


@dataclass(frozen=True)
class SpaceInfo:
    """What the report knows of the environment's spaces (empty when it could not be rebuilt)."""

    primitives: tuple[str, ...] = ()
    observables: tuple[str, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        return self.primitives + self.observables


def _policy_status(outcome: str, policy: str, truth: GroundTruth | None) -> str:
    if truth is None:
        return UNJUDGED
    edge = truth.edge(outcome)
    if edge is not None:
        return TRUE if policy in edge.policies else WRONG
    if outcome in truth.legitimate_extra and policy not in truth.distractors:
        return EXTRA
    return WRONG


def hierarchy_graph(structures: dict[str, dict[str, Any]], truth: GroundTruth | None = None,
                    spaces: SpaceInfo = SpaceInfo(), node_notes: dict[str, str] | None = None) -> nx.MultiDiGraph:
    """Spaces and models as a :class:`networkx.MultiDiGraph`.

    Nodes carry ``kind`` (primitive, model, context, distractor, missing),
    ``level`` and an optional ``note``; edges are keyed by their ``role``
    (policy, context, or missing: a true edge no model has), so a policy that
    is also a context, or a missing true edge beside a context, stays
    visible. Edges carry ``status`` (true, extra, wrong, unjudged, missing).
    """
    g = nx.MultiDiGraph()
    distractors = truth.distractors if truth is not None else frozenset()
    primitives = set(spaces.primitives) or {s["policy"] for s in structures.values() if s["policy"] not in structures}

    def kind(name: str) -> str:
        if name in distractors:
            return "distractor"
        if name in primitives:
            return "primitive"
        return "model" if name in structures else "context"

    for s in structures.values():
        for name in (s["outcome"], s["policy"], *map(space_of, s["contexts"])):
            g.add_node(name, kind=kind(name))
    for s in structures.values():
        g.add_edge(s["policy"], s["outcome"], key="policy", role="policy",
                   status=_policy_status(s["outcome"], s["policy"], truth))
        true_edge = truth.edge(s["outcome"]) if truth is not None else None
        expected = set(true_edge.contexts) if true_edge is not None else set()
        for c in dict.fromkeys(map(space_of, s["contexts"])):
            if c == s["outcome"]:
                continue
            status = WRONG if c in distractors else TRUE if c in expected else UNJUDGED
            g.add_edge(c, s["outcome"], key="context", role="context", status=status)
    if truth is not None:
        for edge in truth.edges:
            model = structures.get(edge.outcome)
            if model is not None and model["policy"] in edge.policies:
                continue
            if edge.outcome not in g:
                g.add_node(edge.outcome, kind="missing")
            for p in edge.policies:
                if p not in g:
                    g.add_node(p, kind="missing" if p not in primitives else "primitive")
                g.add_edge(p, edge.outcome, key="missing", role="missing", status=MISSING)
        for edge in truth.edges:
            model = structures.get(edge.outcome)
            if model is None or model["policy"] not in edge.policies:
                g.nodes[edge.outcome]["truth_note"] = "true policy: " + " or ".join(edge.policies)
            else:
                seen = {space_of(c) for c in model["contexts"]}
                lacking = [c for c in edge.contexts if c not in seen]
                if lacking:
                    g.nodes[edge.outcome]["truth_note"] = "lacks context " + ", ".join(lacking)
                    g.nodes[edge.outcome]["truth_colour"] = "#b35806"
    for name, level in _levels(g).items():
        g.nodes[name]["level"] = level
    for name, note in (node_notes or {}).items():
        if name in g:
            g.nodes[name]["note"] = note
    return g


def _policy_parents(g: nx.MultiDiGraph) -> dict[str, str]:
    """Each space's policy (a missing true edge counts when no model has one): the tree the layout follows."""
    parent = {v: u for u, v, role in g.edges(keys=True) if role == "policy"}
    for u, v, role in sorted(g.edges(keys=True)):
        if role == "missing":
            parent.setdefault(v, u)
    return parent


def _levels(g: nx.MultiDiGraph) -> dict[str, int]:
    """Primitives 0; a modelled space 1 + its policy's level; a space seen only as context
    one layer below the lowest model that reads it."""
    parent = _policy_parents(g)
    levels: dict[str, int] = {}

    def level(name: str, seen: frozenset[str] = frozenset()) -> int:
        if name in levels:
            return levels[name]
        if g.nodes[name]["kind"] == "primitive" or name not in parent or name in seen:
            return 0
        return 1 + level(parent[name], seen | {name})

    for name in g:
        if name in parent or g.nodes[name]["kind"] == "primitive":
            levels[name] = level(name)
    for name in g:
        if name not in levels:  # context-only (or a stray node): one layer under the lowest model reading it
            readers = [levels.get(v, 1) for v in g.successors(name)]
            levels[name] = max(0, min(readers, default=1) - 1)
    return levels


def layered_positions(g: nx.MultiDiGraph) -> dict[str, tuple[float, float]]:
    """Fixed layered layout: y = level; x a tidy tree along the policy edges.

    The policies form a forest rooted in the primitives (each model has one
    policy), so every space gets its own column range and sits centred above
    the spaces controlled through it: policy arrows never cross a box.
    Deterministic (children and roots in name order, primitives first): the
    same hierarchy always gives the same picture.
    """
    parent = _policy_parents(g)
    children: dict[str, list[str]] = {}
    for child, p in parent.items():
        children.setdefault(p, []).append(child)
    loose = {n for n in g if n not in parent and n not in children and g.nodes[n]["kind"] != "primitive"}
    roots = sorted((n for n in g if (n not in parent or parent[n] not in g) and n not in loose),
                   key=lambda n: (g.nodes[n]["kind"] != "primitive", g.nodes[n]["level"], n))
    x: dict[str, float] = {}
    slot = [0.0]

    def place(name: str, seen: frozenset[str]) -> float:
        kids = sorted(c for c in children.get(name, ()) if c not in seen and c not in x)
        if kids:
            xs = [place(c, seen | {name}) for c in kids]
            x[name] = (min(xs) + max(xs)) / 2
        else:
            x[name] = slot[0]
            slot[0] += 1.0
        return x[name]

    for root in roots:
        place(root, frozenset())
    for name in sorted(g):  # anything left (a cycle, which the engine forbids): on the right
        if name not in x and name not in loose:
            place(name, frozenset())
    for name in sorted(loose):  # spaces only looked at: in the free spot nearest to the models reading them
        readers = [x[v] for v in g.successors(name) if v in x] or [0.0]
        target = sum(readers) / len(readers)
        taken = [x[n] for n in x if g.nodes[n]["level"] == g.nodes[name]["level"]]
        spots = [target] + [t + d for t in taken for d in (-1.0, 1.0)]
        free = [c for c in spots if all(abs(c - t) >= 1.0 - 1e-9 for t in taken)]
        x[name] = min(free, key=lambda c: (abs(c - target), c))
    mid = (min(x.values()) + max(x.values())) / 2 if x else 0.0
    return {n: (x[n] - mid, float(g.nodes[n]["level"])) for n in g}


def _group(names: list[str]) -> str:
    """``noise_0 … noise_46`` → ``47 noise_*``, grouped by the name without its trailing number."""
    counts = Counter(re.sub(r"\d+$", "*", n) for n in names)
    return ", ".join(f"{c} {p}" if p.endswith("*") else p for p, c in sorted(counts.items(), key=lambda kv: -kv[1]))


def _distractor_text(g: nx.MultiDiGraph, truth: GroundTruth | None, spaces: SpaceInfo) -> str | None:
    if truth is None or not truth.distractors:
        return None
    used = sorted(n for n in truth.distractors if n in g)
    unused = sorted(truth.distractors - set(used))
    prims = [n for n in unused if n in spaces.primitives]
    obs = [n for n in unused if n not in spaces.primitives]
    head = (f"{len(unused)} distractor spaces ignored" if not used
            else f"{len(used)} of {len(truth.distractors)} distractor spaces used (red), {len(unused)} ignored")
    parts = []
    if prims and spaces.primitives:
        parts.append(f"primitive: {_group(prims)}")
        parts.append(f"observable: {_group(obs)}")
    elif unused:
        parts.append(_group(unused))
    return head + ("\n" + "   ·   ".join(parts) if parts else "")


def _arc_points(p0: np.ndarray, p1: np.ndarray, rad: float, n: int = 40) -> np.ndarray:
    """Points of matplotlib's ``arc3`` connection (a quadratic Bézier in display space)."""
    import numpy as np

    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    mid, d = (p0 + p1) / 2, p1 - p0
    control = mid + rad * np.array([d[1], -d[0]])
    t = np.linspace(0.0, 1.0, n)[:, None]
    points: np.ndarray = (1 - t) ** 2 * p0 + 2 * (1 - t) * t * control + t**2 * p1
    return points


def _route(ax: Any, pos: dict[str, tuple[float, float]], extents: dict[str, Extent], u: str, v: str,
           candidates: tuple[float, ...]) -> tuple[float, int]:
    """(curvature, points hidden) of the candidate whose arrow runs least behind other boxes or off
    the drawing (first if tied): a long arc between distant boxes otherwise bows out of the figure."""
    p0, p1 = ax.transData.transform(pos[u]), ax.transData.transform(pos[v])
    drawing_lo, drawing_hi = ax.bbox.get_points()
    best, best_hidden = candidates[0], None
    for rad in candidates:
        pts = _arc_points(p0, p1, rad)
        hidden = sum(int(((pts >= lo) & (pts <= hi)).all(axis=1).sum())
                     for name, (lo, hi) in extents.items() if name not in (u, v))
        hidden += int((~((pts >= drawing_lo) & (pts <= drawing_hi)).all(axis=1)).sum())  # off the drawing
        if best_hidden is None or hidden < best_hidden:
            best, best_hidden = rad, hidden
        if hidden == 0:
            break
    return best, best_hidden or 0


def _arrow(ax: Any, boxes: dict[str, FancyBboxPatch], u: str, v: str, pos: dict[str, tuple[float, float]], *,
           rad: float, colour: Any, lw: float, style: str, head: float, zorder: int) -> None:
    from matplotlib.patches import FancyArrowPatch

    ax.add_patch(FancyArrowPatch(pos[u], pos[v], patchA=boxes[u], patchB=boxes[v], shrinkA=1, shrinkB=1,
                                 arrowstyle="-|>", mutation_scale=head, lw=lw, linestyle=style, color=colour,
                                 connectionstyle=f"arc3,rad={rad}", zorder=zorder))


_BOX_W, _BOX_H = 0.9, 0.5


def _draw_nodes(ax: Any, g: nx.MultiDiGraph, pos: dict[str, tuple[float, float]]) -> dict[str, FancyBboxPatch]:
    from matplotlib.patches import FancyBboxPatch

    boxes: dict[str, FancyBboxPatch] = {}
    for name, (x, y) in pos.items():
        data = g.nodes[name]
        face, edge, ls = NODE_STYLE[data["kind"]]
        box = FancyBboxPatch((x - _BOX_W / 2, y - _BOX_H / 2), _BOX_W, _BOX_H,
                             boxstyle="round,pad=0.0,rounding_size=0.08",
                             facecolor=face, edgecolor=edge, lw=1.3, linestyle=ls, zorder=3)
        ax.add_patch(box)
        boxes[name] = box
        notes = ((data.get("note"), "0.3"), (data.get("truth_note"), data.get("truth_colour", "#b01c1c")))
        lines = [(text, colour) for text, colour in notes if text]
        label = name + (" (missing)" if data["kind"] == "missing" else "")
        top = y + 0.06 * len(lines)
        ax.text(x, top, label, ha="center", va="center", fontsize=9.5, zorder=4,
                fontweight="bold" if data["kind"] in ("model", "primitive") else "normal",
                color="#b01c1c" if data["kind"] in ("missing", "distractor") else "0.1",
                style="italic" if data["kind"] == "context" else "normal")
        for i, (text, colour) in enumerate(lines):
            ax.text(x, top - 0.15 - 0.12 * i, text, ha="center", va="center", fontsize=7, color=colour, zorder=4)
    return boxes


def _draw_edges(ax: Any, g: nx.MultiDiGraph, pos: dict[str, tuple[float, float]], boxes: dict[str, FancyBboxPatch],
                avoid: tuple[Extent, ...] = ()) -> None:
    """Policy arrows straight (the tidy layout keeps them clear); the others curved around the boxes
    (and around the display-space extents ``avoid``, e.g. the distractor box)."""
    extents = {f"_avoid{i}": extent for i, extent in enumerate(avoid)}
    for name, (x, y) in pos.items():
        lo = ax.transData.transform((x - _BOX_W / 2, y - _BOX_H / 2)) - 3
        hi = ax.transData.transform((x + _BOX_W / 2, y + _BOX_H / 2)) + 3
        extents[name] = (lo, hi)
    for u, v, role, d in sorted(g.edges(keys=True, data=True), key=lambda e: (e[2] != "policy", e[0], e[1])):
        sign = 1.0 if pos[v][0] >= pos[u][0] else -1.0
        if role == "policy":
            _arrow(ax, boxes, u, v, pos, rad=0.0, colour=EDGE_COLOURS[d["status"]], lw=2.2, style="solid",
                   head=13, zorder=2)
        elif role == "missing":  # drawn only where it can run clear; the box's red line names it anyway
            rad, hidden = _route(ax, pos, extents, u, v, (0.0, *(sign * r for r in (0.25, -0.25, 0.45, -0.45))))
            if hidden == 0:
                _arrow(ax, boxes, u, v, pos, rad=rad, colour=EDGE_COLOURS[MISSING], lw=1.6, style="dashed",
                       head=12, zorder=2)
        else:
            parallel = g.has_edge(u, v, "policy") or g.has_edge(u, v, "missing")  # keep off a straight arrow
            bends = (0.2, -0.2) + (() if parallel else (0.0,)) + (0.35, -0.35, 0.5, -0.5, 0.7, -0.7, 1.0, -1.0)
            rad, _ = _route(ax, pos, extents, u, v, tuple(sign * r for r in bends))
            colour = "0.55" if d["status"] == UNJUDGED else EDGE_COLOURS[d["status"]]
            _arrow(ax, boxes, u, v, pos, rad=rad, colour=colour, lw=1.0, style="dotted", head=8, zorder=1)


def _legend(ax: Any, truth: GroundTruth | None, notes: bool, distractors: bool) -> None:
    from matplotlib.lines import Line2D

    context = Line2D([], [], color="0.55", lw=1.1, ls=":", label="context")
    if truth is not None:
        handles = [
            Line2D([], [], color=EDGE_COLOURS[TRUE], lw=2, label="policy: true edge"),
            Line2D([], [], color=EDGE_COLOURS[EXTRA], lw=2, label="policy: legitimate extra"),
            Line2D([], [], color=EDGE_COLOURS[WRONG], lw=2, label="policy: wrong"),
            Line2D([], [], color=EDGE_COLOURS[MISSING], lw=1.6, ls="--", label="true edge not found"),
            Line2D([], [], color=EDGE_COLOURS[TRUE], lw=1.1, ls=":", label="expected context"),
            context,
        ]
    else:
        handles = [Line2D([], [], color=EDGE_COLOURS[UNJUDGED], lw=2, label="policy"), context]
    handles += [
        Line2D([], [], marker="s", ls="none", ms=10, mfc=NODE_STYLE["primitive"][0], mec=NODE_STYLE["primitive"][1],
               label="primitive space"),
        Line2D([], [], marker="s", ls="none", ms=10, mfc=NODE_STYLE["model"][0], mec=NODE_STYLE["model"][1],
               label="controlled space (has a model)"),
        Line2D([], [], marker="s", ls="none", ms=10, mfc="white", mec="0.45", label="observed only (context)"),
    ]
    if distractors:
        handles.append(Line2D([], [], marker="s", ls="none", ms=10, mfc=NODE_STYLE["distractor"][0],
                              mec=NODE_STYLE["distractor"][1], label="distractor space (nothing may use it)"))
    if notes:
        handles.append(Line2D([], [], ls="none",
                              label="test / train: competence on the test\nbench / on its own recent goals"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)


def hierarchy_figure(structures: dict[str, dict[str, Any]], truth: GroundTruth | None = None,
                     spaces: SpaceInfo = SpaceInfo(), node_notes: dict[str, str] | None = None,
                     title: str | None = None) -> Any:
    """Draw :func:`hierarchy_graph` with :func:`layered_positions`; returns the figure."""
    g = hierarchy_graph(structures, truth, spaces, node_notes)
    pos = layered_positions(g)
    box_text = _distractor_text(g, truth, spaces)
    n_levels = 1 + int(max((lvl for _, lvl in pos.values()), default=0))
    xs = [p[0] for p in pos.values()] or [0.0]
    left, right = min(xs) - 0.75, max(xs) + 0.75
    fig = new_figure(max(7.5, 1.85 * (right - left) + 2.6), 1.15 * n_levels + (1.1 if box_text else 0.3) + 0.6)
    ax = fig.add_subplot(1, 1, 1)
    boxes = _draw_nodes(ax, g, pos)
    bottom = -0.6
    distractor_box = None
    if box_text:
        bottom = -1.45
        distractor_box = ax.text((left + right) / 2, -0.95, box_text, ha="center", va="center", fontsize=8.5,
                                 color="0.35", linespacing=1.5, zorder=3,
                                 bbox=dict(boxstyle="round,pad=0.5", facecolor="0.93", edgecolor="0.7"))
    if not pos:
        ax.text(0, 0, "no model was created", ha="center", va="center", fontsize=11, color="0.4")
    ax.set_xlim(left, right)
    ax.set_ylim(bottom, n_levels - 1 + 0.6)
    ax.axis("off")
    _legend(ax, truth, bool(node_notes), any(d["kind"] == "distractor" for _, d in g.nodes(data=True)))
    ax.set_title(title or "Discovered hierarchy", fontsize=11, loc="left")
    fig.draw_without_rendering()  # settle the layout, then freeze it: arrows are routed in display space
    fig.set_layout_engine("none")
    avoid: tuple[Extent, ...] = ()
    if distractor_box is not None:
        extent = distractor_box.get_bbox_patch().get_window_extent()
        avoid = ((extent.p0 - 3, extent.p1 + 3),)
    _draw_edges(ax, g, pos, boxes, avoid)
    return fig
