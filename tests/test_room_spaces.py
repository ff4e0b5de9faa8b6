"""The room's contract: spaces, parameters and presets, registration, errors, rendering."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

pytest.importorskip("pymunk")

from chime_core.errors import ChimeError
from chime_core.interfaces import Environment
from chime_core.registry import load_registry
from chime_plugins_pymunk import PAPER_PRESET, RoomEnvironment, RoomParams

REAL = ["robot", "object1", "object2", "obstacle", "spot", "r_spots",
        "object1_offset", "object2_offset", "obstacle_offset"]


def test_observables_in_the_papers_order_with_context_helpers_after():
    env = RoomEnvironment()
    assert isinstance(env, Environment)
    spaces = env.observable_spaces
    assert [s.name for s in spaces] == REAL
    assert [s.dim for s in spaces] == [3, 2, 2, 2, 2, 1, 2, 2, 2]
    assert all(s.kind == "observable" and s.description for s in spaces)
    robot = spaces[0]
    assert robot.low == (0.0, 0.0, -math.pi) and robot.high == (240.0, 240.0, math.pi)
    assert spaces[6].low == (-240.0, -240.0) and spaces[6].high == (240.0, 240.0)
    assert spaces[5].low == (0.0,) and spaces[5].high == (1.0,)
    assert [s.name for s in env.primitive_spaces] == ["wheels"]
    wheels = env.primitive_spaces[0]
    assert wheels.kind == "primitive" and wheels.low == (-1.0, -1.0) and wheels.high == (1.0, 1.0)
    assert env.observe().dtype == np.float64 and env.observe().shape == (18,)


def test_paper_preset_adds_the_benchmark_distractors_and_resets():
    p = RoomParams(preset="paper")
    assert (p.distractor_primitives, p.noise_observables, p.constant_observables, p.reset_every) == (9, 47, 47, 10)
    env = RoomEnvironment(p)
    assert len(env.primitive_spaces) == 10 and len(env.observable_spaces) == 9 + 94
    assert env.observe().shape == (18 + 94,)
    # the geometry is the same as plain
    plain = RoomParams()
    geometry = {k for k in RoomParams.model_fields if k not in PAPER_PRESET and k != "preset"}
    assert all(getattr(p, k) == getattr(plain, k) for k in geometry)


def test_explicit_values_win_over_the_preset_and_survive_a_round_trip():
    p = RoomParams(preset="paper", reset_every=0, noise_observables=3)
    assert (p.reset_every, p.noise_observables, p.constant_observables) == (0, 3, 47)
    again = RoomParams.model_validate(p.model_dump())
    assert again == p


def test_preset_works_in_frozen_subclasses_like_the_specs_variant_models():
    from typing import Literal

    from pydantic import create_model

    frozen = create_model(
        "FrozenRoom", __base__=RoomParams, __cls_kwargs__={"frozen": True}, type=(Literal["room"], "room")
    )
    p = frozen.model_validate({"type": "room", "preset": "paper", "reset_every": 3})
    assert (p.reset_every, p.noise_observables, p.distractor_primitives) == (3, 47, 9)
    env = load_registry().build("environment", "room", p)
    assert env.params.reset_every == 3 and len(env.observable_spaces) == 103


def test_registered_as_environment_room_and_builds_from_nothing():
    registry = load_registry()
    component = registry.get("environment", "room")
    assert component.params is RoomParams
    env = component.build({})
    assert isinstance(env, RoomEnvironment)
    env = registry.build("environment", "room", {"preset": "paper", "width": 300.0, "height": 260.0})
    assert env.observable_spaces[0].high[:2] == (300.0, 260.0)
    schema = RoomParams.model_json_schema()
    assert all(field.get("description") for field in schema["properties"].values())


@pytest.mark.parametrize(
    "kw, message",
    [
        (dict(robot_position=(5.0, 100.0)), "does not fit"),
        (dict(object_positions=[(125.0, 120.0), (150.0, 120.0)]), "overlaps"),
        (dict(obstacle_positions=[(300.0, 10.0)]), "does not fit"),
        (dict(primitive_duration=0.51), "whole number of substeps"),
        (dict(changes=[{"at": 3, "action": "remove", "target": "spot2"}], spot_positions=[(60.0, 60.0)]),
         "only 1 spot"),
        (dict(changes=[{"at": 0, "action": "remove", "target": "object1"}]), "greater than or equal to 1"),
        (dict(colour="red"), "Extra inputs"),
    ],
)
def test_bad_parameters_are_named(kw, message):
    with pytest.raises(ValidationError, match=message):
        RoomParams(**kw)


def test_bad_commands_are_named():
    env = RoomEnvironment(RoomParams(distractor_primitives=2))
    with pytest.raises(ChimeError, match="did you mean 'wheels'"):
        env.step("wheel", [0.0, 0.0])
    with pytest.raises(ChimeError, match="takes 2 finite"):
        env.step("wheels", [0.0])
    with pytest.raises(ChimeError, match="takes 1 finite"):
        env.step("distractor_1", [np.nan])


def test_out_of_range_wheel_commands_are_clipped():
    a, b = RoomEnvironment(), RoomEnvironment()
    assert np.array_equal(a.step("wheels", [3.0, 3.0]), b.step("wheels", [1.0, 1.0]))


def test_a_rearranged_room_works_the_same_way():
    p = RoomParams(
        width=300.0, height=200.0, obstacle_positions=[(150.0, 60.0)], spot_positions=[(250.0, 150.0)],
        robot_position=(40.0, 150.0), robot_heading=0.0, object_positions=[(80.0, 150.0), (200.0, 60.0)],
    )
    env = RoomEnvironment(p)
    o = env.observe()
    assert np.array_equal(o[7:9], [150.0, 60.0]) and np.array_equal(o[9:11], [250.0, 150.0])
    for _ in range(8):
        o = env.step("wheels", [1.0, 1.0])
    assert o[3] > 200.0 and o[11] == 0.5  # object1 pushed onto the moved spot


def test_render_room_writes_a_png_with_tracks(tmp_path):
    pytest.importorskip("matplotlib")
    from chime_plugins_pymunk.render import render_room

    env = RoomEnvironment(RoomParams(changes=[{"at": 2, "action": "remove", "target": "spot1"}]))
    rows = [env.observe()] + [env.step("wheels", [1.0, 0.6]) for _ in range(4)]
    out = render_room(env, tmp_path / "room.png", trajectory=np.array(rows), title="test")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    render_room(env, tmp_path / "robot_only.png", trajectory=np.array(rows)[:, :2])
    with pytest.raises(ValueError, match="trajectory"):
        render_room(env, tmp_path / "bad.png", trajectory=np.zeros(5))
