"""A hand-written pusher: drives the robot behind an object and pushes it to a goal.

Not part of any learner: it is here to check that the room's geometry is
usable (every spot reachable with an object), to draw example trajectories for the docs, and as
a reference policy for baselines. It knows the room's kinematics; it does
not plan around obstacles.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from chime_plugins_pymunk.environment import RoomEnvironment
from chime_plugins_pymunk.world import wrap_angle

__all__ = ["drive_to_command", "push_commands"]


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _pose(env: RoomEnvironment, obs: np.ndarray) -> tuple[np.ndarray, float]:
    return obs[0:2], float(obs[2])


def drive_to_command(env: RoomEnvironment, obs: np.ndarray, target: np.ndarray, heading: float | None = None,
                     tol: float = 2.0) -> np.ndarray | None:
    """One wheel command bringing the robot towards ``target`` (then ``heading``); ``None`` when there."""
    p = env.params
    step_len = p.max_wheel_speed * p.primitive_duration  # forward travel of [1, 1]
    turn_rate = 2.0 * p.max_wheel_speed / p.wheel_base * p.primitive_duration  # rotation of [-1, 1]
    pos, theta = _pose(env, obs)
    d = np.asarray(target, dtype=float) - pos
    dist = float(np.hypot(*d))
    if dist > tol:
        err = wrap_angle(math.atan2(d[1], d[0]) - theta)
        if abs(err) > 0.15:
            s = float(np.clip(err / turn_rate, -1.0, 1.0))
            return np.array([-s, s])
        f = float(np.clip(dist / step_len, 0.0, 1.0))
        return np.array([f, f])
    if heading is not None:
        err = wrap_angle(heading - theta)
        if abs(err) > 0.05:
            s = float(np.clip(err / turn_rate, -1.0, 1.0))
            return np.array([-s, s])
    return None


def push_commands(env: RoomEnvironment, obj: int, goal: tuple[float, float], max_steps: int = 60,
                  tol: float = 4.0) -> Iterator[np.ndarray]:
    """Wheel commands that push object ``obj`` (0 or 1) to ``goal``; consumes ``env`` by stepping it."""
    p = env.params
    contact = p.robot_radius + p.object_radius
    goal_v = np.asarray(goal, dtype=float)
    obs = env.observe()
    for _ in range(max_steps):
        o = obs[3 + 2 * obj : 5 + 2 * obj]
        to_goal = goal_v - o
        dist = float(np.hypot(*to_goal))
        if dist < tol:
            return
        u = to_goal / dist
        heading = math.atan2(u[1], u[0])
        pos, theta = _pose(env, obs)
        behind = (pos - o) @ u < -0.5 * contact and abs(_cross(u, pos - o)) < 0.3 * contact
        if behind and abs(wrap_angle(heading - theta)) < 0.15:
            f = float(np.clip((dist + contact - (o - pos) @ u) / (p.max_wheel_speed * p.primitive_duration), 0.0, 1.0))
            cmd = np.array([f, f])
        else:
            stage = o - u * (contact + 6.0)
            if (pos - o) @ u > -0.5 * contact and np.hypot(*(pos - o)) < contact + 12.0:
                # on the wrong side and close: go round the object, first beside it, then beside and
                # behind it, each leg clear of it (from beside it a straight drive behind it would touch it)
                lateral = _cross(u, pos - o)
                side = np.array([-u[1], u[0]]) * (1.0 if lateral >= 0 else -1.0)
                stage = o + side * (contact + 8.0)
                if abs(lateral) >= contact + 4.0:
                    stage = stage - u * (contact + 6.0)
            cmd = drive_to_command(env, obs, stage, heading, tol=2.0)
            if cmd is None:
                cmd = np.array([0.3, 0.3])
        yield cmd
        obs = env.step("wheels", cmd)
