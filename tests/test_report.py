"""Ground truth, hierarchy metrics and ``chime report`` on a real (tiny) run folder."""

from __future__ import annotations

import argparse
import itertools
import json
import pickle
import struct
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from chime_core.engine.model import ContextRef, ModelStructure
from chime_core.errors import ChimeError
from chime_core.experiment.hierarchy_metrics import (
    compare,
    first_found,
    first_full_discovery,
    history,
    parse_label,
    space_of,
    structures_at,
    truth_summary,
)
from chime_core.experiment.run_folder import ReportFolder, RunFolder
from chime_core.interfaces import BenchmarkEnvironment, DrawableEnvironment, GroundTruth, TrueEdge, ground_truth_of
from chime_core.registry import load_registry
from chime_core.report import build_report
from chime_core.report.command import HELP, configure_report, run_report
from chime_core.report.graph import SpaceInfo, hierarchy_graph, layered_positions
from chime_plugins_pymunk.environment import RoomEnvironment
from chime_plugins_pymunk.params import RoomParams
from chime_plugins_pymunk.scripted import push_commands


@pytest.fixture(scope="module")
def registry():
    return load_registry()


@pytest.fixture(scope="module")
def truth() -> GroundTruth:
    return RoomEnvironment(RoomParams(preset="paper")).ground_truth()


def S(outcome, policy, *contexts, dims=None):  # capital S: reads like the paper's M(outcome <- policy)
    return {"outcome": outcome, "policy": policy, "policy_dims": dims, "contexts": list(contexts)}


EXACT = [
    S("robot", "wheels", "robot[2]"),
    S("object1", "robot", "obstacle", "robot"),
    S("object2", "robot", "obstacle[0,1]", "robot"),
    S("r_spots", "object2", "object2", "spot"),
    S("object1_offset", "robot"),  # a legitimate extra
]


# --------------------------------------------------------------------------- ground truth


def test_room_declares_its_ground_truth_and_can_draw(truth):
    env = RoomEnvironment(RoomParams(preset="paper"))
    assert isinstance(env, BenchmarkEnvironment) and isinstance(env, DrawableEnvironment)
    assert [e.outcome for e in truth.edges] == ["robot", "object1", "object2", "r_spots"]
    assert truth.edge("r_spots").policies == ("object1", "object2")
    assert truth.edge("object1").contexts == ("obstacle",)
    assert len(truth.distractors) == 9 + 94
    assert {"distractor_0", "noise_0", "constant_46"} <= truth.distractors
    assert not truth.distractors & truth.spaces()
    assert ground_truth_of(RoomEnvironment()).distractors == frozenset()  # plain room: none
    assert ground_truth_of(object()) is None


def test_ground_truth_rejects_contradictions():
    with pytest.raises(ValueError, match="more than one edge into a"):
        GroundTruth(edges=(TrueEdge("a", ("p",)), TrueEdge("a", ("q",))))
    with pytest.raises(ValueError, match="distractors: noise_1"):
        GroundTruth(edges=(TrueEdge("a", ("p",), ("noise_1",)),), distractors={"noise_1"})
    with pytest.raises(ValueError, match="no policy"):
        TrueEdge("a", ())


def test_arm_ground_truth_is_joints_to_hand():
    arm = pytest.importorskip("chime_arm.environment")
    truth = arm.ArmEnvironment().ground_truth()
    assert compare([S("hand", "joints")], truth)["exact"]


# --------------------------------------------------------------------------- metrics


def test_labels_and_feature_names_parse():
    assert space_of("robot[2]") == "robot" and space_of("obstacle[0,1]") == "obstacle" and space_of("spot") == "spot"
    assert {k: v for k, v in parse_label("object1 <- robot[0,1] | obstacle, robot[2]").items() if k != "absolute"} == S(
        "object1", "robot", "obstacle", "robot[2]", dims=[0, 1])
    assert parse_label("robot <- wheels") == {**S("robot", "wheels"), "absolute": False}
    assert parse_label("hand <- joints (absolute) | hand")["absolute"] is True
    assert parse_label("hand <- joints (absolute) | hand")["policy"] == "joints"
    with pytest.raises(ValueError, match="not a model label"):
        parse_label("robot wheels")


def test_exact_hierarchy(truth):
    r = compare(EXACT, truth)
    assert (r["recall"], r["precision"], r["context_recall"]) == (1.0, 1.0, 1.0)
    assert r["exact"] and r["exact_contexts"]
    assert r["extra"] == ["object1_offset"] and r["wrong"] == [] and r["distractors"] == []


def test_missing_reward(truth):
    r = compare(EXACT[:3] + EXACT[4:], truth)
    assert r["recall"] == 0.75 and r["precision"] == 1.0
    assert r["missing"] == ["r_spots"] and not r["exact"]


def test_distractor_context_spoils_exactness_but_not_the_edges(truth):
    tainted = [S("robot", "wheels", "noise_3"), *EXACT[1:]]
    r = compare(tainted, truth)
    assert r["distractors"] == ["noise_3"]
    assert r["recall"] == 1.0 and r["precision"] == 1.0 and not r["exact"]


def test_wrong_policy_and_model_on_a_distractor(truth):
    r = compare([*EXACT[:1], S("object1", "object2_offset"), *EXACT[2:], S("noise_5", "distractor_2")], truth)
    assert r["wrong"] == [("distractor_2", "noise_5"), ("object2_offset", "object1")]
    assert r["recall"] == 0.75 and r["precision"] == pytest.approx(1 - 2 / 6)
    assert r["missing"] == ["object1"] and set(r["distractors"]) == {"noise_5", "distractor_2"}


def test_missing_context_is_reported_apart_from_the_edge(truth):
    r = compare([S("robot", "wheels"), S("object1", "robot"), *EXACT[2:]], truth)
    assert r["exact"] and not r["exact_contexts"]
    assert r["context_recall"] == 0.75
    assert next(e for e in r["edges"] if e["outcome"] == "object1")["missing_contexts"] == ["obstacle"]


def test_accepts_model_structures_and_summary_records(truth):
    structures = [ModelStructure("robot", "wheels", (ContextRef("robot", (2,)),))]
    assert compare(structures, truth)["recall"] == 0.25
    records = {"robot": {"structure": S("robot", "wheels"), "created_at": 600, "competence": 0.5}}
    assert compare(records, truth)["recall"] == 0.25


def _event(it, action, label):
    return {"iteration": it, "action": action, "outcome": label.split(" <- ")[0], "model": label,
            "previous": None, "gain": 0.5, "previous_gain": None, "samples": 100}


EVENTS = [
    _event(600, "create", "robot <- wheels | robot"),
    _event(600, "create", "object1_offset <- wheels"),
    _event(1000, "create", "object1 <- object1_offset | object1"),
    _event(1200, "swap_policy", "object1 <- robot | object1, robot"),
    _event(1300, "create", "object2 <- robot | object2, robot"),
    _event(1500, "create", "r_spots <- object1 | object1, spot"),
    _event(1600, "add_context", "robot <- wheels | noise_4, robot"),
    _event(1700, "remove_context", "robot <- wheels | robot"),
]


def test_history_and_first_full_discovery(truth):
    h = history(EVENTS, truth)
    assert [x["iteration"] for x in h] == [e["iteration"] for e in EVENTS]
    assert [x["recall"] for x in h] == [0.25, 0.25, 0.25, 0.5, 0.75, 1.0, 1.0, 1.0]
    assert h[2]["precision"] == pytest.approx(2 / 3)  # object1 through an offset: wrong
    assert [x["exact"] for x in h] == [False] * 5 + [True, False, True]
    assert first_full_discovery(EVENTS, truth) == 1500
    assert first_full_discovery(EVENTS, truth, contexts=True) is None  # nobody looked at the obstacle
    assert first_full_discovery(EVENTS[:5], truth) is None
    assert structures_at(EVENTS, 1250)["object1"]["policy"] == "robot"
    gone = [*EVENTS, {"iteration": 1800, "action": "remove_model", "outcome": "r_spots", "model": None}]
    assert "r_spots" not in structures_at(gone) and not history(gone, truth)[-1]["exact"]


def test_truth_summary_scores_the_final_hierarchy_and_dates_its_discovery(truth):
    record = truth_summary(structures_at(EVENTS), EVENTS, truth)
    assert {k: v for k, v in record.items() if not k.startswith("discovered")} == {
        **compare(structures_at(EVENTS), truth), "wrong": []}
    assert record["exact"] and not record["exact_contexts"] and record["recall"] == 1.0
    assert record["discovered_at"] == 1500 and record["discovered_with_contexts_at"] is None
    assert record["distractors"] == [] and record["missing"] == [] and record["wrong"] == []
    early = truth_summary(structures_at(EVENTS, 1250), EVENTS[:4], truth)
    assert not early["exact"] and early["discovered_at"] is None and early["missing"] == ["object2", "r_spots"]
    on_noise = truth_summary([*EXACT[:3], S("r_spots", "noise_2")], [], truth)
    assert on_noise["distractors"] == ["noise_2"] and on_noise["wrong"] == [["noise_2", "r_spots"]]
    json.dumps(record)  # it goes into summary.json as it is


def test_first_found_dates_a_part_of_the_hierarchy(truth):
    # object1 through its offset (1000) is a wrong edge; through the robot at 1200, with object2 at 1300
    assert first_found(EVENTS, truth, ["robot"]) == 600
    assert first_found(EVENTS, truth, ["robot", "object1"]) == 1200
    assert first_found(EVENTS, truth, ["robot", "object1", "object2"]) == 1300
    assert first_found(EVENTS[:4], truth, ["object2"]) is None


def test_events_within_one_update_are_judged_together(truth):
    events = [_event(600, "create", "robot <- wheels"), _event(600, "create", "object1 <- robot"),
              _event(600, "create", "object2 <- robot"), _event(600, "create", "r_spots <- object2"),
              _event(600, "create", "noise_1 <- distractor_0")]
    assert first_full_discovery(events, truth) is None


# --------------------------------------------------------------------------- graph layout


def test_layers_follow_depth_and_distractors_show_only_when_used(truth):
    structures = {s["outcome"]: s for s in [*EXACT, S("spot", "robot", "constant_3")]}
    spaces = SpaceInfo(("wheels", "distractor_0"), ("robot", "object1", "object2", "r_spots", "spot", "constant_3"))
    g = hierarchy_graph(structures, truth, spaces)
    level = {n: d["level"] for n, d in g.nodes(data=True)}
    assert level["wheels"] == 0 and level["robot"] == 1 and level["object1"] == 2 and level["r_spots"] == 3
    assert g.nodes["constant_3"]["kind"] == "distractor" and "distractor_0" not in g
    assert g.nodes["obstacle"]["kind"] == "context" and level["obstacle"] == 1  # just below its reader
    assert g.edges["wheels", "robot", "policy"]["status"] == "true"
    assert g.edges["robot", "object1_offset", "policy"]["status"] == "extra"
    assert g.edges["obstacle", "object1", "context"]["status"] == "true"  # an expected context
    pos = layered_positions(g)
    assert pos == layered_positions(hierarchy_graph(structures, truth, spaces))  # no randomness
    for lvl in set(level.values()):
        xs = sorted(x for n, (x, y) in pos.items() if y == lvl)
        assert all(b - a >= 1.0 for a, b in itertools.pairwise(xs))  # boxes never overlap


def test_missing_true_edges_become_nodes_and_dashed_edges(truth):
    g = hierarchy_graph({"robot": S("robot", "wheels")}, truth)
    assert g.nodes["r_spots"]["kind"] == "missing"
    assert g.has_edge("robot", "object1", "missing") and g.has_edge("object2", "r_spots", "missing")
    assert "true policy: robot" == g.nodes["object1"]["truth_note"]


# --------------------------------------------------------------------------- report on a real run


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, registry):
    """A real 300-iteration run of a small room, plus test-bench files as the evaluation writes them."""
    from chime_core.experiment.runner import run_from_spec
    from chime_core.spec import validate_spec

    data = {
        "name": "tiny-room", "seed": 3, "iterations": 300,
        "environment": {"type": "room", "preset": "plain", "distractor_primitives": 2, "noise_observables": 2,
                        "constant_observables": 1, "reset_every": 0},
        "inverse_model": {"type": "knn"}, "competence": {"type": "knn_gain"},
        "planner": {"type": "straight_line"}, "interest": {"type": "sagg_riac"},
        "learner": {"hierarchy": {"every": 25}}, "evaluation": {"every": 0},
    }
    folder = tmp_path_factory.mktemp("runs") / "tiny"
    run_from_spec(validate_spec(data, registry), registry, folder, progress=False)
    summary = json.loads(RunFolder(folder).summary.read_text())
    assert summary["models"], "the tiny run should discover some models"
    # An evaluation record per 100 iterations and one recorded push of object 1 (the scripted pusher).
    with open(RunFolder(folder).evaluation, "w") as f:
        for it in (100, 200, 300):
            models = {n: {"competence": 0.1 * it / 100, "goals": 5, "present": m["created_at"] <= it}
                      for n, m in summary["models"].items()}
            f.write(json.dumps({"iteration": it, "models": models, "mean": 0.05 * it / 100}) + "\n")
    spec = json.loads(RunFolder(folder).spec.read_text())
    env = registry.build("environment", "room", spec["environment"])
    start = env.get_state()
    goal = np.array([60.0, 180.0])  # onto spot 1, as the room tests push it
    commands = list(push_commands(env, 0, tuple(goal), max_steps=40))
    env.set_state(start)
    observations = [env.observe()] + [env.step("wheels", c) for c in commands]
    obj = env.observation_slices()["object1"]
    assert np.linalg.norm(observations[-1][obj] - observations[0][obj]) > 15.0  # a real push happened
    episode = {"iteration": 300, "model": "object1", "goal": goal, "observations": np.array(observations),
               "primitives": [("wheels", c) for c in commands], "env_state": start, "reached": True,
               "competence": 0.9}
    RunFolder(folder).episodes_folder.mkdir()
    RunFolder(folder).episode(300, "object1").write_bytes(pickle.dumps(episode))
    return folder


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name} is not a PNG"
    return struct.unpack(">II", data[16:24])


def test_report_writes_figures_and_summary(run_dir, registry):
    report = build_report(run_dir, registry)
    names = sorted(p.name for p in report.files)
    assert names == ["competence.png", "hierarchy.png", "summary.md", "trajectory.png"], report.notes
    for png in ("competence.png", "hierarchy.png", "trajectory.png"):
        width, height = _png_size(run_dir / "report" / png)
        assert 600 <= width <= 6000 and 400 <= height <= 4000, (png, width, height)
        import matplotlib.image

        pixels = matplotlib.image.imread(run_dir / "report" / png)
        assert pixels[..., :3].std() > 0.05  # not blank
    text = RunFolder(run_dir).report.markdown.read_text()
    summary = json.loads(RunFolder(run_dir).summary.read_text())
    for name, model in summary["models"].items():
        assert f"| {name} ← {model['structure']['policy']}" in text
    assert "tiny-room" in text and "recall" in text and "![" in text
    assert report.comparison is not None and 0.0 <= report.comparison["recall"] <= 1.0
    recorded = summary["truth"]  # the run scored itself against the room's ground truth when it finished
    assert recorded["recall"] == report.comparison["recall"] and recorded["exact"] == report.comparison["exact"]
    assert recorded["discovered_at"] == report.discovery
    assert not list(RunFolder(run_dir).report.path.glob(".*.tmp"))  # atomic writes leave no temp files


def test_report_command_prints_what_it_wrote(run_dir, registry, tmp_path, capsys):
    parser = argparse.ArgumentParser()
    configure_report(parser)
    args = parser.parse_args([str(run_dir), "-o", str(tmp_path / "out")])
    assert run_report(args, SimpleNamespace(registry=registry)) == 0
    out = capsys.readouterr().out
    assert f"wrote {ReportFolder(tmp_path / 'out').markdown}" in out and "vs ground truth: recall" in out
    assert "finished run" in HELP


def test_report_without_registry_still_has_curves_and_graph(run_dir, tmp_path):
    report = build_report(run_dir, None, tmp_path / "bare")
    assert sorted(p.name for p in report.files) == ["competence.png", "hierarchy.png", "summary.md"]
    assert "no ground truth" in report.notes[0] and "the one the run recorded" in report.notes[1]
    text = ReportFolder(tmp_path / "bare").markdown.read_text()
    assert report.comparison == json.loads(RunFolder(run_dir).summary.read_text())["truth"]
    assert "## Comparison with the ground truth" in text and "does not declare" not in text
    assert f"recall {report.comparison['recall']:.2f} (true edges found)" in text


def test_training_competence_when_there_is_no_evaluation(run_dir, registry, tmp_path):
    import shutil

    copy = tmp_path / "noeval"
    shutil.copytree(run_dir, copy, ignore=shutil.ignore_patterns("evaluation*", "report"))
    report = build_report(copy, registry)
    assert any("no evaluation episodes" in n for n in report.notes)
    assert RunFolder(copy).report.competence_png.exists()


def test_summary_says_when_test_cases_were_cut_short(run_dir, registry, tmp_path):
    import shutil

    copy = tmp_path / "cut"
    shutil.copytree(run_dir, copy, ignore=shutil.ignore_patterns("report"))
    build_report(copy, registry)
    assert "cut short" not in RunFolder(copy).report.markdown.read_text()
    records = [json.loads(line) for line in RunFolder(copy).evaluation.read_text().splitlines()]
    name = next(iter(records[-1]["models"]))
    records[-1]["models"][name]["interrupted"] = 3
    RunFolder(copy).evaluation.write_text("".join(json.dumps(r) + "\n" for r in records))
    build_report(copy, registry)
    text = RunFolder(copy).report.markdown.read_text()
    assert f"cut short by the environment changing on its own (a periodic reset) before their step budget " \
           f"was spent: {name} 3 of 5" in text


def test_the_trajectory_is_drawn_in_the_testbench_s_own_room(run_dir, registry, tmp_path):
    """Episodes start from states of the testbench's room (``evaluation.environment`` applied, here no
    periodic reset), which the run's own room (a reset every 10 steps) refuses to be set to."""
    import shutil

    copy = tmp_path / "own-room"
    shutil.copytree(run_dir, copy, ignore=shutil.ignore_patterns("report"))
    spec = json.loads(RunFolder(copy).spec.read_text())
    spec["environment"]["reset_every"] = 10
    spec["evaluation"]["environment"] = {"reset_every": 0}
    RunFolder(copy).spec.write_text(json.dumps(spec))
    report = build_report(copy, registry)
    assert RunFolder(copy).report.trajectory_png.exists(), report.notes
    assert not any("trajectory" in note for note in report.notes), report.notes


def test_a_broken_episode_costs_only_the_trajectory(run_dir, registry, tmp_path):
    import shutil

    copy = tmp_path / "broken"
    shutil.copytree(run_dir, copy, ignore=shutil.ignore_patterns("report"))
    RunFolder(copy).episode(300, "object1").write_bytes(b"not a pickle")
    report = build_report(copy, registry)
    assert any("iter_000300_object1.pkl" in n for n in report.notes)
    assert RunFolder(copy).report.hierarchy_png.exists() and not RunFolder(copy).report.trajectory_png.exists()


def test_bad_folders_give_clear_errors(tmp_path, run_dir):
    with pytest.raises(ChimeError, match=r"run folder .*nowhere does not exist"):
        build_report(tmp_path / "nowhere")
    (tmp_path / "file.txt").write_text("x")
    with pytest.raises(ChimeError, match="is a file, not a run folder"):
        build_report(tmp_path / "file.txt")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ChimeError, match=r"not a run folder: no spec\.json"):
        build_report(tmp_path / "empty")
    unfinished = tmp_path / "unfinished"
    unfinished.mkdir()
    RunFolder(unfinished).spec.write_text(RunFolder(run_dir).spec.read_text())
    with pytest.raises(ChimeError, match=r"unfinished: no summary\.json"):
        build_report(unfinished)
    RunFolder(unfinished).summary.write_text("{not json")
    with pytest.raises(ChimeError, match=r"summary\.json: the run summary is not valid JSON"):
        build_report(unfinished)
    RunFolder(unfinished).summary.write_text("{}")
    with pytest.raises(ChimeError, match="lacks 'iterations'"):
        build_report(unfinished)


def test_a_curved_arrow_is_routed_inside_the_drawing():
    """A context arrow from a top-row box to a far box one row lower: bowing upward would leave the
    figure (and be cut off), bowing downward stays in; routing counts points off the drawing as hidden."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from chime_core.report.graph import _arc_points, _route

    fig, ax = plt.subplots(figsize=(8, 4))
    ax.set_xlim(-0.75, 6.75)
    ax.set_ylim(-0.6, 3.6)
    fig.canvas.draw()
    pos = {"r_spots": (0.0, 3.0), "spot": (6.0, 2.0)}
    up = -0.5  # for this direction (+x), a negative curvature bows the arc upward
    top = ax.transData.transform((0, 3.6))[1]
    p0, p1 = ax.transData.transform(pos["r_spots"]), ax.transData.transform(pos["spot"])
    assert _arc_points(p0, p1, up)[:, 1].max() > top  # the test's premise: this one leaves the figure
    assert _arc_points(p0, p1, -up)[:, 1].max() < top
    rad, hidden = _route(ax, pos, {}, "r_spots", "spot", (up, -up))
    assert rad == -up and hidden == 0
    plt.close(fig)
