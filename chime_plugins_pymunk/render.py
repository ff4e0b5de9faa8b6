"""Pictures of the room (PNG through matplotlib's Agg backend, imported only when drawing).

:func:`draw_room` draws on any matplotlib axes (for run reports);
:func:`draw_episode` adds where an episode ended and the goal it pursued;
:func:`render_room` writes a PNG. Removed objects and spots are drawn as
dashed outlines where they were; wandering discs as translucent purple discs
(they touch nothing, so they may lie over anything).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from chime_plugins_pymunk.environment import RoomEnvironment
from chime_plugins_pymunk.world import WALL_THICKNESS

__all__ = ["draw_episode", "draw_goal", "draw_room", "render_room"]

_OBJECT_COLOURS = ("tab:orange", "tab:blue")
_WANDERER_COLOUR = "tab:purple"


def _track_colour(name: str) -> str:
    if name == "robot":
        return "tab:red"
    if name.startswith("wanderer_"):
        return _WANDERER_COLOUR
    return _OBJECT_COLOURS[int(name[-1]) - 1]


def _tracks(env: RoomEnvironment, trajectory: Any) -> dict[str, np.ndarray]:
    """Accept a (T, 2) robot track, a mapping name -> (T, 2), or a (T, obs_dim) matrix of observations."""
    if trajectory is None:
        return {}
    if isinstance(trajectory, Mapping):
        return {k: np.asarray(v, dtype=float)[:, :2] for k, v in trajectory.items()}
    arr = np.asarray(trajectory, dtype=float)
    if arr.ndim != 2 or arr.shape[1] < 2:
        raise ValueError(
            f"trajectory must be (T, 2), (T, observation dim) or a mapping of tracks, got shape {arr.shape}"
        )
    dim = sum(s.dim for s in env.observable_spaces)
    if arr.shape[1] == dim:
        sl = env.observation_slices()
        names = ("robot", "object1", "object2", *(f"wanderer_{i}" for i in range(env.params.wanderers)))
        return {k: arr[:, sl[k]][:, :2] for k in names}
    return {"robot": arr[:, :2]}


def draw_room(ax: Any, env: RoomEnvironment, trajectory: Any = None, title: str | None = None) -> Any:
    """Draw walls, obstacles, spots, objects, the robot with its heading, and optional tracks on ``ax``."""
    from matplotlib.patches import Circle, FancyArrow, Rectangle

    p, world = env.params, env.world
    t = WALL_THICKNESS
    ax.add_patch(Rectangle((-t, -t), p.width + 2 * t, p.height + 2 * t, facecolor="0.35", edgecolor="none", zorder=0))
    ax.add_patch(Rectangle((0, 0), p.width, p.height, facecolor="#f7f4ec", edgecolor="none", zorder=0))
    for j, c in enumerate(p.spot_positions):
        present = world.spot_present[j]
        ax.add_patch(Circle(c, p.spot_radius, facecolor="#9fd89f" if present else "none", alpha=0.8,
                            edgecolor="#3c8c3c", linestyle="-" if present else "--", zorder=1))
        ax.annotate(f"spot{j + 1}", (c[0], c[1] + 0.7 * p.spot_radius), ha="center", va="center", fontsize=7,
                    color="#2d6b2d", zorder=1)
    for c in p.obstacle_positions:
        ax.add_patch(Circle(c, p.obstacle_radius, facecolor="0.45", edgecolor="0.2", zorder=2))
    for name, track in _tracks(env, trajectory).items():
        colour = _track_colour(name)
        ax.plot(track[:, 0], track[:, 1], color=colour, lw=0.8, alpha=0.7, marker=".", ms=2.5, zorder=3)
    for i, obj in enumerate(world.objects):
        pos = world.object_position(i)
        ax.add_patch(Circle(pos, p.object_radius, facecolor=_OBJECT_COLOURS[i] if obj.present else "none",
                            edgecolor=_OBJECT_COLOURS[i], linestyle="-" if obj.present else "--", zorder=4))
        ax.annotate(str(i + 1), pos, ha="center", va="center", fontsize=7,
                    color="white" if obj.present else "k", zorder=5)
    for i in range(p.wanderers):
        pos = world.wanderer_position(i)
        ax.add_patch(Circle(pos, p.wanderer_radius, facecolor=_WANDERER_COLOUR, alpha=0.6,
                            edgecolor=_WANDERER_COLOUR, linestyle="--", zorder=6.5))
        ax.annotate(f"w{i}", pos, ha="center", va="center", fontsize=7, color="white", zorder=6.6)
    x, y, heading = world.robot_pose()
    r = p.robot_radius
    ax.add_patch(Circle((x, y), r, facecolor="tab:red", edgecolor="darkred", zorder=4))
    half_base = min(0.5 * p.wheel_base, 0.8 * r)  # drawn inside the body even if the axle is wider
    for side in (-1.0, 1.0):  # the two wheels, perpendicular to the heading
        wx = x + side * half_base * -math.sin(heading)
        wy = y + side * half_base * math.cos(heading)
        ax.plot([wx - 0.4 * r * math.cos(heading), wx + 0.4 * r * math.cos(heading)],
                [wy - 0.4 * r * math.sin(heading), wy + 0.4 * r * math.sin(heading)], color="0.15", lw=2.5,
                solid_capstyle="butt", zorder=5)
    ax.add_patch(FancyArrow(x, y, 2.0 * r * math.cos(heading), 2.0 * r * math.sin(heading), width=1.2,
                            head_width=5, head_length=5, length_includes_head=True, facecolor="white",
                            edgecolor="k", lw=0.6, zorder=6))
    ax.set_xlim(-t - 2, p.width + t + 2)
    ax.set_ylim(-t - 2, p.height + t + 2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (cm)")
    ax.set_ylabel("y (cm)")
    if title:
        ax.set_title(title)
    return ax


def render_room(env: RoomEnvironment, path: str | Path, trajectory: Any = None, title: str | None = None) -> Path:
    """Write a PNG of the room as it is now (plus ``trajectory`` tracks) to ``path``."""
    from matplotlib.figure import Figure  # no pyplot: the Agg canvas, no global backend switched

    p, t = env.params, WALL_THICKNESS
    aspect = (p.height + 2 * t) / (p.width + 2 * t)
    fig = Figure(figsize=(5.0, min(8.0, max(2.5, 5.0 * aspect)) + 0.4), dpi=120)
    ax = fig.add_subplot(1, 1, 1)
    draw_room(ax, env, trajectory, title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


_POSITIONS = ("robot", "object1", "object2", "obstacle", "spot")  # observables whose first two dims are (x, y)
_OFFSETS = {"object1_offset": "object1", "object2_offset": "object2", "obstacle_offset": "obstacle"}


def _goal_colour(name: str) -> str:
    if name.startswith("wanderer_"):
        return _WANDERER_COLOUR
    if name.startswith("object"):
        return _OBJECT_COLOURS[int(name[6]) - 1]
    return {"robot": "tab:red", "spot": "#2d6b2d"}.get(name, "k")


def draw_goal(ax: Any, env: RoomEnvironment, space: str, goal: Any, final: np.ndarray | None = None) -> Any:
    """Mark a goal of outcome ``space`` (absolute value in its units) on ``ax``.

    A position goal is a star where the thing should end; a robot goal adds
    the wanted heading; an offset goal (thing minus robot) is a star where
    the robot should end, given where the thing is in ``final`` (the last
    observation; the current state if omitted). Other goals (r_spots, a
    distractor) are written in the corner.
    """
    g = np.asarray(goal, dtype=float).reshape(-1)
    obs = env.observe() if final is None else np.asarray(final, dtype=float)
    sl = env.observation_slices()
    style = dict(marker="*", ms=16, mec="k", mew=0.8, ls="none", zorder=7)
    if (space in _POSITIONS or space.startswith("wanderer_")) and g.size >= 2:
        start = env.observe()[sl[space]][:2]  # the state drawn: where the episode began
        ax.annotate("", (g[0], g[1]), (start[0], start[1]), zorder=6,
                    arrowprops=dict(arrowstyle="->", color=_goal_colour(space), lw=1.2, ls=":", shrinkA=4, shrinkB=8))
        ax.plot(g[0], g[1], color=_goal_colour(space), label=f"goal of {space}", **style)
        if space == "robot" and g.size >= 3:
            r = env.params.robot_radius
            ax.annotate("", (g[0] + 1.8 * r * math.cos(g[2]), g[1] + 1.8 * r * math.sin(g[2])), (g[0], g[1]),
                        arrowprops=dict(arrowstyle="->", color="tab:red", lw=1.2), zorder=7)
    elif space in _OFFSETS and g.size == 2:
        thing = obs[sl[_OFFSETS[space]]][:2]
        target = thing - g
        ax.plot(target[0], target[1], color="tab:red", label=f"goal of {space}: robot here", **style)
        ax.plot([target[0], thing[0]], [target[1], thing[1]], color="tab:red", ls=":", lw=1.0, zorder=6)
    else:
        text = ", ".join(f"{v:.3g}" for v in g)
        ax.text(0.02, 0.98, f"goal {space} = {text}", transform=ax.transAxes, ha="left", va="top", fontsize=8,
                bbox=dict(boxstyle="round", facecolor="white", alpha=0.85), zorder=8)
    return ax


def draw_episode(ax: Any, env: RoomEnvironment, trajectory: Any = None, title: str | None = None,
                 goal: tuple[str, Any] | None = None) -> Any:
    """:func:`draw_room` (the state at the episode's start), outlines where robot and objects ended, the goal.

    ``trajectory`` as for :func:`draw_room`; with ``(T, observation dim)``
    observations the end positions are known and drawn as dashed outlines.
    """
    from matplotlib.patches import Circle

    draw_room(ax, env, trajectory, title)
    final = None
    arr = None if trajectory is None or isinstance(trajectory, Mapping) else np.asarray(trajectory, dtype=float)
    if arr is not None and arr.ndim == 2 and arr.shape[1] == sum(s.dim for s in env.observable_spaces):
        final = arr[-1]
        sl, p = env.observation_slices(), env.params
        for name, radius, colour in (("robot", p.robot_radius, "tab:red"), ("object1", p.object_radius,
                                     _OBJECT_COLOURS[0]), ("object2", p.object_radius, _OBJECT_COLOURS[1])):
            end = final[sl[name]][:2]
            if np.hypot(*(end - arr[0][sl[name]][:2])) > 0.5:  # only what moved
                ax.add_patch(Circle(end, radius, facecolor="none", edgecolor=colour, lw=1.2, linestyle="--", zorder=4))
    if goal is not None:
        draw_goal(ax, env, goal[0], goal[1], final)
    return ax
