"""The switch-and-lamp world: a point agent, a two-pad switch and a lamp that follows the switch.

One step, in this order:

1. the agent moves by ``max_step · move`` (clipped to the unit box) if the command was ``move``; a
   distractor primitive leaves it where it is;
2. if the step ends on a pad, the switch takes that pad's value (1 on ``pad_on``, 0 on ``pad_off``);
   elsewhere it keeps its value;
3. the lamp goes ``lamp_rate`` of the way from its level toward the switch's value just set:
   ``lamp += lamp_rate · (switch - lamp)``;
4. each wanderer takes a Gaussian step, reflected at the walls; the noise observables are drawn anew.

Every effect of a command shows in the observation the step returns, the lamp's included: the switch and
the lamp change in the same step. The lamp approaches the switch geometrically and never quite reaches it,
so it changes on most rows, and its change given its own level determines the switch's value
(``switch = lamp + Δlamp / lamp_rate``): from one-step rows alone, "the switch drives the lamp" and "the
lamp drives the switch" explain each other equally well. Only the pads tell the direction: the agent
moves the switch, and nothing moves the lamp but the switch.

The world has no periodic reset: nothing gets stuck (the agent reaches either pad from anywhere in the
box, so the switch can always be set either way, and the lamp then follows).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from chime_core.errors import ChimeError, did_you_mean
from chime_core.interfaces import Environment, GroundTruth, TrueEdge
from chime_core.spaces import Space
from chime_switch.params import SwitchLampParams

__all__ = ["MOVE", "SWITCH_OFF", "SWITCH_ON", "SwitchLampEnvironment", "SwitchLampParams"]

MOVE = "move"
SWITCH_ON = 1.0  # the switch's value after a step that ends on pad_on
SWITCH_OFF = 0.0  # ... and on pad_off
DISTRACTOR_PREFIXES = ("distractor_", "noise_", "constant_", "wanderer_")


@dataclass
class _State:
    """Everything that changes while the world runs; copied whole by snapshots."""

    agent: np.ndarray
    switch: float
    lamp: float
    wanderers: np.ndarray  # (n, 2)
    noise: np.ndarray  # (n,)
    rng: np.random.Generator


def _reflected(values: np.ndarray) -> np.ndarray:
    """Positions reflected back into [0, 1] at both walls (then clipped, for a step longer than the box)."""
    inside = 1.0 - np.abs(1.0 - np.abs(values))
    reflected: np.ndarray = np.clip(inside, 0.0, 1.0)
    return reflected


class SwitchLampEnvironment(Environment):
    """A point agent in the unit box, a switch set by two pads, a lamp that follows the switch."""

    def __init__(self, params: SwitchLampParams | None = None) -> None:
        self.params = params if params is not None else SwitchLampParams()
        p = self.params
        self._pads = ((np.asarray(p.pad_on, dtype=float), SWITCH_ON), (np.asarray(p.pad_off, dtype=float), SWITCH_OFF))
        self._constants = np.array([(i + 1) / (p.constant_observables + 1) for i in range(p.constant_observables)])
        self._primitives = (
            Space(MOVE, "primitive", (-1.0, -1.0), (1.0, 1.0),
                  description=f"displacement (dx, dy) of the agent as a fraction of {p.max_step:g} per axis"),
            *(Space(f"distractor_{i}", "primitive", (-1.0,), (1.0,),
                    description="distractor: a command with no effect (the agent stands still)")
              for i in range(p.distractor_primitives)),
        )
        self._observables = (
            Space("agent", "observable", (0.0, 0.0), (1.0, 1.0), description="agent position (x, y) in the unit box"),
            Space("switch", "observable", (0.0,), (1.0,),
                  description="the switch: 1 once a step ended on pad_on, 0 once one ended on pad_off"),
            Space("lamp", "observable", (0.0,), (1.0,),
                  description=f"lamp level: goes {p.lamp_rate:g} of the way toward the switch each step"),
            *(Space(f"wanderer_{i}", "observable", (0.0, 0.0), (1.0, 1.0),
                    description="distractor: a point random-walking in the box by itself")
              for i in range(p.wanderers)),
            *(Space(f"noise_{i}", "observable", (0.0,), (1.0,),
                    description="distractor: white noise, uniform in [0, 1], new every step")
              for i in range(p.noise_observables)),
            *(Space(f"constant_{i}", "observable", (float(c),), (float(c),), description="distractor: a fixed value")
              for i, c in enumerate(self._constants)),
        )
        self._primitive_names = [s.name for s in self._primitives]
        self._state: _State
        self.reset(0)

    # -- the Environment contract ---------------------------------------------------------

    @property
    def primitive_spaces(self) -> Sequence[Space]:
        return self._primitives

    @property
    def observable_spaces(self) -> Sequence[Space]:
        return self._observables

    def reset(self, seed: int) -> np.ndarray:
        """The agent, the wanderers and the lamp's level at random, the switch as a pad under the agent
        sets it (else at random), all from a generator seeded with ``seed``."""
        p = self.params
        rng = np.random.default_rng(seed)
        agent = rng.random(2)
        switch = SWITCH_ON if rng.random() < 0.5 else SWITCH_OFF
        lamp = float(rng.random())
        wanderers = rng.random((p.wanderers, 2))
        noise = rng.random(p.noise_observables)
        self._state = _State(agent, self._pad_value(agent, switch), lamp, wanderers, noise, rng)
        return self.observe()

    def observe(self) -> np.ndarray:
        st = self._state
        return np.concatenate([st.agent, [st.switch, st.lamp], st.wanderers.ravel(), st.noise, self._constants])

    def step(self, primitive: str, value: np.ndarray) -> np.ndarray:
        if primitive not in self._primitive_names:
            raise ChimeError(f"switch_lamp: unknown primitive space {primitive!r}"
                             f"{did_you_mean(primitive, self._primitive_names)}; "
                             f"valid: {', '.join(self._primitive_names)}")
        dim = 2 if primitive == MOVE else 1
        v = np.asarray(value, dtype=float).reshape(-1)
        if v.shape != (dim,) or not np.all(np.isfinite(v)):
            raise ChimeError(f"switch_lamp: primitive {primitive!r} takes {dim} finite number(s), got {value!r}")
        p, st = self.params, self._state
        if primitive == MOVE:
            st.agent = np.clip(st.agent + p.max_step * np.clip(v, -1.0, 1.0), 0.0, 1.0)
        st.switch = self._pad_value(st.agent, st.switch)
        st.lamp = st.lamp + p.lamp_rate * (st.switch - st.lamp)
        # Drawn whatever the command, so the stream of random numbers does not depend on it.
        steps = st.rng.standard_normal(st.wanderers.shape)
        st.wanderers = _reflected(st.wanderers + p.wanderer_step * steps)
        st.noise = st.rng.random(p.noise_observables)
        return self.observe()

    def get_state(self) -> dict[str, Any]:
        st = self._state
        return {"agent": st.agent.copy(), "switch": st.switch, "lamp": st.lamp, "wanderers": st.wanderers.copy(),
                "noise": st.noise.copy(), "rng": copy.deepcopy(st.rng)}

    def set_state(self, state: dict[str, Any]) -> None:
        if not isinstance(state, dict) or set(state) != {"agent", "switch", "lamp", "wanderers", "noise", "rng"}:
            raise ChimeError("switch_lamp: set_state expects a snapshot from get_state()")
        self._state = _State(np.array(state["agent"], dtype=float), float(state["switch"]), float(state["lamp"]),
                             np.array(state["wanderers"], dtype=float).reshape(-1, 2),
                             np.array(state["noise"], dtype=float), copy.deepcopy(state["rng"]))

    # -- optional capabilities (chime_core.interfaces.benchmark) ----------------------------

    def ground_truth(self) -> GroundTruth:
        """move → agent; agent → switch (where the step starts, and the switch's value: a pad sets it only
        when it differs); switch → lamp (the lamp's level, and the switch's value before the step). Nothing
        may be built on a distractor, the wanderers included.

        The switch may act through ``move`` as well as ``agent``: away from the walls the agent's change
        is the command times ``max_step``, a restatement of the command, and a learner rightly prefers the
        space it restates (the primitive, with the agent's position as context)."""
        names = [s.name for s in (*self._primitives, *self._observables)]
        return GroundTruth(
            edges=(
                TrueEdge("agent", (MOVE,)),
                TrueEdge("switch", ("agent", MOVE), ("agent", "switch")),
                TrueEdge("lamp", ("switch",), ("lamp", "switch")),
            ),
            distractors=GroundTruth.distractors_by_prefix(names, DISTRACTOR_PREFIXES),
        )

    def test_goal(self, outcome: str, rng: np.random.Generator) -> np.ndarray | None:
        """A meaningful test goal for ``outcome`` from the current state (see :mod:`.testbench`)."""
        from chime_switch.testbench import test_goal

        return test_goal(self, outcome, rng)

    def draw(self, ax: Any, trajectory: Any = None, title: str | None = None, goal: Any = None) -> Any:
        """The world as it is now on matplotlib ``ax``, with an episode's tracks and a goal (see ``render``)."""
        from chime_switch.render import draw_world  # matplotlib only when drawing

        return draw_world(ax, self, trajectory, title, goal)

    # -- helpers for tests, renderers and curious users ---------------------------------

    @property
    def agent(self) -> np.ndarray:
        return self._state.agent.copy()

    @property
    def switch(self) -> float:
        return self._state.switch

    @property
    def lamp(self) -> float:
        return self._state.lamp

    def observation_slices(self) -> dict[str, slice]:
        """Where each observable sits in the vector of :meth:`observe`."""
        out, i = {}, 0
        for s in self._observables:
            out[s.name] = slice(i, i + s.dim)
            i += s.dim
        return out

    def on_pad(self, point: np.ndarray) -> float | None:
        """The switch value of the pad ``point`` lies on, or None off both pads."""
        for centre, value in self._pads:
            if float(np.hypot(*(np.asarray(point, dtype=float) - centre))) <= self.params.pad_radius:
                return value
        return None

    def _pad_value(self, point: np.ndarray, switch: float) -> float:
        value = self.on_pad(point)
        return switch if value is None else value
