"""The room (or any drawable environment) with one goal episode of the test bench.

The evaluation keeps some episodes as ``evaluation/iter_NNNNNN_<model>.pkl``:
the environment's state at the start, the observations after each
primitive, the goal and whether it was reached. The report shows the most
telling one: a goal of the highest model in the hierarchy (it is reached
through every level below it), the latest, reached if any was. The
environment is rebuilt from the run's resolved spec and put back into the
episode's start state, so the picture is the real world, not a sketch.
"""

from __future__ import annotations

import inspect
from collections import Counter
from pathlib import Path
from typing import Any

from chime_core.errors import ChimeError
from chime_core.interfaces.benchmark import DrawableEnvironment
from chime_core.registry import Registry
from chime_core.report.run_folder import RunFolder
from chime_core.report.style import new_figure

__all__ = ["pick_episode", "rebuild_environment", "trajectory_figure"]

_MAX_LOADS = 40  # episodes opened while looking for a reached one


def rebuild_environment(run: RunFolder, registry: Registry) -> Any:
    """The run's environment, built again from ``spec.json`` through the registry."""
    section = run.spec.get("environment")
    if not isinstance(section, dict) or "type" not in section:
        raise ChimeError(f"{run.path / 'spec.json'} has no environment section with a type")
    return registry.build("environment", section["type"], section)


def pick_episode(run: RunFolder) -> tuple[Path, dict[str, Any]] | None:
    """The episode to picture: highest model, reached if possible, latest; ``None`` if none was saved."""
    files = run.episode_files()
    if not files:
        return None
    top = max(run.depth(model) for _, model, _ in files)
    candidates = sorted(((it, path) for it, model, path in files if run.depth(model) == top), reverse=True)
    first = None
    for _, path in candidates[:_MAX_LOADS]:
        episode = run.load_episode(path)
        if first is None:
            first = (path, episode)
        if episode.get("reached"):
            return path, episode
    return first


def _accepts_goal(draw: Any) -> bool:
    try:
        params = inspect.signature(draw).parameters
    except (TypeError, ValueError):
        return False
    return "goal" in params or any(p.kind is p.VAR_KEYWORD for p in params.values())


def _title(run: RunFolder, episode: dict[str, Any]) -> str:
    model = episode["model"]
    s = run.structures.get(model)
    chain = [model]
    while s is not None and len(chain) < 12:
        chain.append(s["policy"])
        s = run.structures.get(s["policy"])
    reached = episode.get("reached")
    status = "reached" if reached else "not reached" if reached is not None else "outcome unknown"
    competence = episode.get("competence")
    comp = f", competence {competence:.2f}" if competence is not None else ""
    prims = Counter(name for name, _ in episode.get("primitives", ()))
    used = ", ".join(f"{n} ×{c}" for n, c in prims.most_common()) or "none"
    return (f"Test goal for {model} at iteration {episode.get('iteration', '?')}: {status}{comp}\n"
            f"through {' ← '.join(chain)};  primitives executed: {used}")


def trajectory_figure(run: RunFolder, env: Any, episode: dict[str, Any]) -> Any:
    """The environment at the episode's start with its tracks and goal, or a :class:`ChimeError`."""
    if not isinstance(env, DrawableEnvironment):
        raise ChimeError(f"environment {type(env).__name__} cannot draw itself (it has no draw(ax, ...) method)")
    env.set_state(episode["env_state"])
    fig = new_figure(6.4, 6.9)
    ax = fig.add_subplot(1, 1, 1)
    goal = (episode["model"], episode["goal"])
    if _accepts_goal(env.draw):
        env.draw(ax, episode["observations"], title=None, goal=goal)
    else:
        env.draw(ax, episode["observations"], title=None)
    ax.set_title(_title(run, episode), fontsize=9, loc="left")
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="lower right", fontsize=8, framealpha=0.9)
    return fig
