"""Pictures of the switch-and-lamp world (matplotlib, imported only when drawing).

:func:`draw_world` draws the box with its pads, the agent, the wanderers and an episode's tracks, and
beside the box the switch and the lamp (its brightness its level), with a goal marked where it applies;
:func:`render_world` writes a PNG.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from chime_switch.environment import SwitchLampEnvironment

__all__ = ["draw_world", "render_world"]

_PANEL_X = 1.22  # centre x of the switch-and-lamp panel, right of the box
_LAMP_Y, _SWITCH_Y = 0.78, 0.35
_OFF_COLOUR, _ON_COLOUR = np.array([0.25, 0.25, 0.28]), np.array([1.0, 0.85, 0.15])


def _lamp_colour(level: float) -> tuple[float, float, float]:
    r, g, b = _OFF_COLOUR + (_ON_COLOUR - _OFF_COLOUR) * float(np.clip(level, 0.0, 1.0))
    return (float(r), float(g), float(b))


def _tracks(env: SwitchLampEnvironment, trajectory: Any) -> dict[str, np.ndarray]:
    """Accept a (T, 2) agent track, a mapping name -> (T, 2), or a (T, observation dim) matrix."""
    if trajectory is None:
        return {}
    if isinstance(trajectory, Mapping):
        return {k: np.asarray(v, dtype=float)[:, :2] for k, v in trajectory.items()}
    arr = np.asarray(trajectory, dtype=float)
    dim = sum(s.dim for s in env.observable_spaces)
    if arr.ndim == 2 and arr.shape[1] == dim:
        sl = env.observation_slices()
        names = ["agent", *(n for n in sl if n.startswith("wanderer_"))]
        return {n: arr[:, sl[n]] for n in names} | {"lamp": arr[:, sl["lamp"]], "switch": arr[:, sl["switch"]]}
    if arr.ndim == 2 and arr.shape[1] == 2:
        return {"agent": arr}
    raise ValueError(f"trajectory must be (T, 2), (T, observation dim = {dim}) or a mapping of tracks, "
                     f"got shape {arr.shape}")


def draw_world(ax: Any, env: SwitchLampEnvironment, trajectory: Any = None, title: str | None = None,
               goal: Any = None) -> Any:
    """Draw the box, the pads, the agent, the wanderers, the switch and the lamp, tracks and a goal on ``ax``."""
    from matplotlib.patches import Circle, FancyBboxPatch, Rectangle

    p = env.params
    ax.add_patch(Rectangle((-0.02, -0.02), 1.04, 1.04, facecolor="0.35", edgecolor="none", zorder=0))
    ax.add_patch(Rectangle((0, 0), 1, 1, facecolor="#f7f4ec", edgecolor="none", zorder=0))
    for centre, label, colour in ((p.pad_on, "ON", "#f2c744"), (p.pad_off, "OFF", "#8a8f99")):
        ax.add_patch(Circle(centre, p.pad_radius, facecolor=colour, alpha=0.6, edgecolor="0.3", zorder=1))
        ax.annotate(f"pad {label}", (centre[0], centre[1] - 0.55 * p.pad_radius), ha="center", va="center",
                    fontsize=8, color="0.1", zorder=1)
    tracks = _tracks(env, trajectory)
    for name, track in tracks.items():
        if name in ("lamp", "switch") or len(track) == 0:
            continue
        colour = "tab:red" if name == "agent" else "0.55"
        ax.plot(track[:, 0], track[:, 1], "-", color=colour, lw=1.2, alpha=0.8, zorder=2)
        ax.plot(track[-1, 0], track[-1, 1], "o", ms=3, color=colour, zorder=2)
    for w in env.observe()[_wanderer_columns(env)].reshape(-1, 2):
        ax.add_patch(Circle((float(w[0]), float(w[1])), 0.018, facecolor="0.6", edgecolor="0.35", zorder=3))
    x, y = env.agent.tolist()
    ax.add_patch(Circle((x, y), 0.025, facecolor="tab:red", edgecolor="0.2", zorder=4))
    # the panel: the lamp (brightness = level) and the switch
    ax.add_patch(Circle((_PANEL_X, _LAMP_Y), 0.1, facecolor=_lamp_colour(env.lamp), edgecolor="0.2", zorder=3))
    ax.annotate(f"lamp {env.lamp:.2f}", (_PANEL_X, _LAMP_Y - 0.16), ha="center", fontsize=8)
    on = env.switch >= 0.5
    ax.add_patch(FancyBboxPatch((_PANEL_X - 0.08, _SWITCH_Y - 0.04), 0.16, 0.08, boxstyle="round,pad=0.01",
                                facecolor="#f2c744" if on else "#8a8f99", edgecolor="0.2", zorder=3))
    ax.add_patch(Circle((_PANEL_X + (0.045 if on else -0.045), _SWITCH_Y), 0.03, facecolor="white",
                        edgecolor="0.2", zorder=4))
    ax.annotate(f"switch {'ON' if on else 'OFF'}", (_PANEL_X, _SWITCH_Y - 0.12), ha="center", fontsize=8)
    if "lamp" in tracks and len(tracks["lamp"]):
        levels = tracks["lamp"][:, 0]
        ax.annotate(f"episode: lamp {levels[0]:.2f} → {levels[-1]:.2f}", (_PANEL_X, 0.08), ha="center", fontsize=7)
    if goal is not None:
        _draw_goal(ax, goal)
    ax.set_xlim(-0.05, 1.45)
    ax.set_ylim(-0.05, 1.05)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def _wanderer_columns(env: SwitchLampEnvironment) -> list[int]:
    sl = env.observation_slices()
    return [i for name, s in sl.items() if name.startswith("wanderer_") for i in range(s.start, s.stop)]


def _draw_goal(ax: Any, goal: Any) -> None:
    """Mark an ``(outcome, target)`` goal: a cross in the box, a ring around the lamp, a label at the switch."""
    from matplotlib.patches import Circle

    outcome, target = goal
    target = np.asarray(target, dtype=float).reshape(-1)
    if outcome == "agent" or outcome.startswith("wanderer_"):
        ax.plot(target[0], target[1], "x", ms=9, mew=2, color="tab:green", zorder=5)
    elif outcome == "lamp":
        ax.add_patch(Circle((_PANEL_X, _LAMP_Y), 0.13, facecolor="none", edgecolor=_lamp_colour(target[0]), lw=4,
                            zorder=2))
        ax.annotate(f"goal {target[0]:.2f}", (_PANEL_X, _LAMP_Y + 0.14), ha="center", fontsize=8, color="tab:green")
    elif outcome == "switch":
        ax.annotate(f"goal {'ON' if target[0] >= 0.5 else 'OFF'}", (_PANEL_X, _SWITCH_Y + 0.07), ha="center",
                    fontsize=8, color="tab:green")


def render_world(env: SwitchLampEnvironment, path: str | Path, trajectory: Any = None, title: str | None = None,
                 goal: Any = None) -> Path:
    """Draw the world as it is now into a PNG at ``path`` (matplotlib's Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.5))
    draw_world(ax, env, trajectory, title, goal)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
