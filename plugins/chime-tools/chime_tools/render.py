"""Pictures of the tool-use world (matplotlib, imported only when drawing).

:func:`draw_world` draws the table, the arm, the stick, the toy and the cats
on any matplotlib axes (run reports call it through ``env.draw``), with an
episode's tracks and the goal it pursued; :func:`render_world` writes a PNG
through matplotlib's Agg canvas (no pyplot, no global backend switch).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from chime_tools.kinematics import arm_points

if TYPE_CHECKING:
    from chime_tools.environment import ToolUseEnvironment

__all__ = ["draw_world", "render_world"]

#: Colours of the things the picture shows, and of their tracks.
_COLOURS = {"hand": "tab:red", "stick": "#8b5a2b", "toy": "tab:blue", "cat": "0.45"}


def _tracks(env: ToolUseEnvironment, trajectory: Any) -> dict[str, np.ndarray]:
    """The hand's, the stick end's and the toy's (T, 2) tracks from a (T, observation dim) matrix."""
    if trajectory is None:
        return {}
    rows = np.asarray(trajectory, dtype=float)
    dim = sum(s.dim for s in env.observable_spaces)
    if rows.ndim != 2 or rows.shape[1] != dim:
        raise ValueError(f"trajectory must be (T, {dim}) observations of this world, got shape {rows.shape}")
    slices = env.observation_slices()
    return {name: rows[:, slices[name]][:, :2] for name in ("hand", "stick", "toy")}


def _draw_goal(ax: Any, env: ToolUseEnvironment, goal: Any) -> None:
    """A cross where the goal puts the hand, the stick's end or the toy (other outcomes are not pictured)."""
    if goal is None:
        return
    name, value = goal
    if name not in ("hand", "stick", "toy"):
        return
    target = np.asarray(value, dtype=float)
    colour = _COLOURS[name]
    ax.plot([target[0]], [target[1]], marker="x", markersize=11, mew=2.5, color=colour, zorder=9)
    if name == "stick":  # the pose asked for: the stick drawn faintly back to its handle
        handle = target[:2] - env.params.stick_length * np.array([math.cos(target[2]), math.sin(target[2])])
        ax.plot([handle[0], target[0]], [handle[1], target[1]], color=colour, lw=2, ls="--", alpha=0.6, zorder=9)
    ax.annotate(f"goal ({name})", (target[0], target[1]), xytext=(6, 6), textcoords="offset points",
                fontsize=7, color=colour, zorder=9)


def draw_world(ax: Any, env: ToolUseEnvironment, trajectory: Any = None, title: str | None = None,
               goal: Any = None) -> Any:
    """Draw the world as it is now on ``ax``, with optional episode tracks and a goal; returns ``ax``."""
    from matplotlib.patches import Circle, Rectangle

    p, st = env.params, env.state
    b = env.table
    ax.add_patch(Rectangle((-b, -b), 2 * b, 2 * b, facecolor="#f7f4ec", edgecolor="0.3", zorder=0))
    ax.add_patch(Circle((0.0, 0.0), env.reach, facecolor="none", edgecolor="0.6", ls=":", lw=1, zorder=1))
    ax.add_patch(Circle((0.0, 0.0), env.table, facecolor="none", edgecolor="0.75", ls=":", lw=1, zorder=1))
    # The toy with the circle within which the stick's end catches it.
    ax.add_patch(Circle(tuple(st.toy), p.capture_radius, facecolor=_COLOURS["toy"], alpha=0.15, edgecolor="none",
                        zorder=2))
    ax.add_patch(Circle(tuple(st.toy), 0.06, facecolor=_COLOURS["toy"], edgecolor="navy", zorder=6))
    ax.annotate("toy", tuple(st.toy), xytext=(8, 4), textcoords="offset points", fontsize=8, color="navy", zorder=6)
    for i, cat in enumerate(st.cats):
        ax.plot([cat[0]], [cat[1]], marker="o", markersize=8, color=_COLOURS["cat"], zorder=3)
        ax.annotate(f"cat_{i}", tuple(cat), xytext=(5, 5), textcoords="offset points", fontsize=7,
                    color=_COLOURS["cat"])
    for name, track in _tracks(env, trajectory).items():
        label = "stick's end" if name == "stick" else name
        ax.plot(track[:, 0], track[:, 1], "-", color=_COLOURS[name], alpha=0.5, lw=1, zorder=4, label=f"{label} track")
        ax.plot(track[:1, 0], track[:1, 1], "o", color=_COLOURS[name], alpha=0.5, markersize=3, zorder=4)
    # The stick: handle (a ring the hand must come within grasp_radius of) to far end.
    end = env.stick_end()
    ax.plot([st.handle[0], end[0]], [st.handle[1], end[1]], color=_COLOURS["stick"], lw=5, solid_capstyle="round",
            zorder=5)
    middle = (st.handle + end) / 2
    ax.annotate("stick", tuple(middle), xytext=(-30, 0), textcoords="offset points", fontsize=8,
                color=_COLOURS["stick"], zorder=5)
    if not st.held:
        ax.add_patch(Circle(tuple(st.handle), p.grasp_radius, facecolor="none", edgecolor=_COLOURS["stick"],
                            ls="--", lw=1, zorder=5))
    # The arm: links, joints, and the gripper (filled when closed).
    points = arm_points(st.angles, env.lengths)
    ax.plot(points[:, 0], points[:, 1], "-", color="0.2", lw=3, zorder=7)
    ax.plot(points[:-1, 0], points[:-1, 1], "o", color="0.2", markersize=5, zorder=7)
    ax.plot([points[-1, 0]], [points[-1, 1]], "o", markersize=9, mew=2, color=_COLOURS["hand"],
            markerfacecolor=_COLOURS["hand"] if st.closed else "white", zorder=8)
    _draw_goal(ax, env, goal)
    ax.set_xlim(-b - 0.05, b + 0.05)
    ax.set_ylim(-b - 0.05, b + 0.05)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def render_world(env: ToolUseEnvironment, path: str | Path, trajectory: Any = None, title: str | None = None,
                 goal: Any = None, size: float = 5.0) -> Path:
    """Write the picture of :func:`draw_world` to ``path`` (PNG) and return the path."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(size, size))
    FigureCanvasAgg(figure)
    draw_world(figure.add_subplot(1, 1, 1), env, trajectory, title, goal)
    figure.tight_layout()
    out = Path(path)
    figure.savefig(out, dpi=110)
    return out
