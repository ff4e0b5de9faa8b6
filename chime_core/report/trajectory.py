"""A drawable environment with one goal episode of the test bench.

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
from chime_core.interfaces.environment import Environment
from chime_core.registry import Registry
from chime_core.report.finished_run import FinishedRun
from chime_core.report.style import new_figure

__all__ = ["pick_episodes", "rebuild_environment", "testbench_environment", "trajectory_figure"]

_MAX_LOADS = 40  # episodes opened while looking for a reached one


def rebuild_environment(run: FinishedRun, registry: Registry,
                        overrides: dict[str, Any] | None = None) -> Environment:
    """The run's environment, built again from ``spec.json`` through the registry, with ``overrides`` of
    its parameters applied."""
    section = run.spec.get("environment")
    if not isinstance(section, dict) or "type" not in section:
        raise ChimeError(f"{run.folder.spec} has no environment section with a type")
    return registry.build("environment", section["type"], {**section, **(overrides or {})})


def testbench_environment(run: FinishedRun, registry: Registry, env: Environment) -> Environment:
    """Where the testbench's episodes were taken: ``env`` (the run's own, rebuilt) unless
    ``evaluation.environment`` changes it (e.g. no periodic reset), then the testbench's own instance."""
    overrides = (run.spec.get("evaluation") or {}).get("environment")
    return rebuild_environment(run, registry, overrides) if overrides else env


def pick_episodes(run: FinishedRun) -> list[tuple[Path, dict[str, Any]]]:
    """The episodes to picture, best first: a goal of the highest model, reached if one was, the latest;
    if that one failed, also the latest reached goal of the highest model that reached one."""
    files = run.episode_files()
    if not files:
        return []
    by_depth = sorted({run.depth(model) for _, model, _ in files}, reverse=True)
    first: tuple[Path, dict[str, Any]] | None = None
    loads = 0
    for depth in by_depth:
        for _, _, path in sorted(((it, m, p) for it, m, p in files if run.depth(m) == depth), reverse=True):
            if loads >= _MAX_LOADS:
                return [first] if first else []
            episode = run.load_episode(path)
            loads += 1
            if first is None:
                first = (path, episode)
            if episode.get("reached"):
                return [first] if first[1] is episode else [first, (path, episode)]
            if depth != by_depth[0] and first is not None:
                break  # below the top only a reached goal is worth a second panel
    return [first] if first else []


def _accepts_goal(draw: Any) -> bool:
    try:
        params = inspect.signature(draw).parameters
    except (TypeError, ValueError):
        return False
    return "goal" in params or any(p.kind is p.VAR_KEYWORD for p in params.values())


def _title(run: FinishedRun, episode: dict[str, Any]) -> str:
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
    route = f"through {' ← '.join(chain)}" if len(chain) > 1 else f"(no model of {model} in the final hierarchy)"
    return (f"Test goal for {model} at iteration {episode.get('iteration', '?')}: {status}{comp}\n"
            f"{route}\nprimitives executed: {used}")


def trajectory_figure(run: FinishedRun, env: Environment, episodes: list[dict[str, Any]]) -> Any:
    """The environment at each episode's start with its tracks and goal, side by side."""
    if not isinstance(env, DrawableEnvironment):
        raise ChimeError(f"environment {type(env).__name__} cannot draw itself (it has no draw(ax, ...) method)")
    fig = new_figure(6.2 * len(episodes), 6.9)
    axes = fig.subplots(1, len(episodes), squeeze=False)[0]
    for ax, episode in zip(axes, episodes):
        env.set_state(episode["env_state"])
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
