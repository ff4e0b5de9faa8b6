"""``chime retest``: a finished run's learner, kept in ``learner.pkl``, scored again on a changed testbench."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from chime_core.cli import main
from chime_core.experiment.run_folder import LEARNER_FILE, ReportFolder, RunFolder

# The plain room with a small hierarchy interval: by iteration 300 it has models
# whose tests really execute (robot and offsets), scored at 0, 150 and 300.
TINY = """\
name: tiny
seed: 3
iterations: 300
environment: {type: room, preset: plain}
learner:
  hierarchy: {every: 20}
evaluation: {every: 150, goals: 3}
"""


@pytest.fixture(scope="module")
def finished(tmp_path_factory, room_registry) -> Path:
    folder = tmp_path_factory.mktemp("retest")
    (folder / "tiny.yaml").write_text(TINY)
    assert main(["run", str(folder / "tiny.yaml"), "-o", str(folder / "run"), "--no-progress"],
                registry_factory=lambda: room_registry) == 0
    return folder / "run"


def _retest(registry, *args: str) -> int:
    return main(["retest", *args], registry_factory=lambda: registry)


def _last_evaluation(run: Path) -> dict:
    return json.loads(RunFolder(run).evaluation.read_text().splitlines()[-1])


@pytest.mark.slow
def test_a_retest_on_the_runs_own_testbench_repeats_its_last_record(finished, room_registry, capsys):
    assert RunFolder(finished).learner.exists()
    assert json.loads(RunFolder(finished).summary.read_text())["platform"]["numpy_simd"] == "portable"
    logs = {name: (finished / name).read_bytes() for name in ("evaluation.jsonl", "summary.json", "events.jsonl")}
    assert _retest(room_registry, str(finished), "--name", "same") == 0
    out = capsys.readouterr().out
    result = json.loads(RunFolder(finished).retest("same").read_text())
    last = _last_evaluation(finished)
    assert any(m["present"] and m["goals"] for m in last["models"].values()), "nothing was tested: proves little"
    assert result["evaluation"] == last  # the kept learner is the one the run scored last, bit for bit
    assert result["overrides"] == [] and result["run"] == "run"
    assert "its own testbench" in out and "wrote" in out
    assert {name: (finished / name).read_bytes() for name in logs} == logs  # the run's own records are untouched


def test_a_retest_applies_the_changed_protocol(finished, room_registry):
    assert _retest(room_registry, str(finished), "--name", "longer", "--set", "evaluation.goals=2",
                   "--set", "learner.execution.testing.step_budget=4",
                   "--set", "evaluation.environment={reset_every: 0}") == 0
    result = json.loads(RunFolder(finished).retest("longer").read_text())
    assert result["evaluation_spec"]["goals"] == 2 and result["testing_execution"]["step_budget"] == 4
    assert result["evaluation_spec"]["environment"] == {"reset_every": 0}
    tested = [m for m in result["evaluation"]["models"].values() if m["present"]]
    assert tested and all(m["goals"] == 2 for m in tested)
    assert result["evaluation"]["iteration"] == 300


def test_a_retest_can_pursue_its_goals_differently(finished, room_registry):
    robot = {}
    for name, tolerance in (("strict", 0.0001), ("loose", 2.0)):
        assert _retest(room_registry, str(finished), "--name", name, "--set",
                       f"learner.execution.testing.tolerance={tolerance}") == 0
        result = json.loads(RunFolder(finished).retest(name).read_text())
        assert result["testing_execution"]["tolerance"] == tolerance
        robot[name] = result["evaluation"]["models"]["robot"]
    assert robot["strict"]["reached"] == 0  # no pose is ever that close
    assert robot["loose"]["reached"] == robot["loose"]["goals"] == 3  # every pose is within 2 of its goal


def test_retest_refuses_what_would_not_be_the_same_run(finished, room_registry, tmp_path, capsys):
    assert _retest(room_registry, str(finished), "--set", "learner.p_random=0.5") == 2
    err = capsys.readouterr().err
    assert "retest changes only the testbench: 'learner.p_random' is not under 'evaluation.'" in err
    assert _retest(room_registry, str(finished), "--name", "../escape") == 2
    assert "retest name '../escape'" in capsys.readouterr().err
    assert _retest(room_registry, str(tmp_path)) == 2
    assert "is not a run folder: it has no spec.json" in capsys.readouterr().err
    RunFolder(tmp_path).spec.write_text(RunFolder(finished).spec.read_text())
    assert _retest(room_registry, str(tmp_path)) == 2
    assert "holds no finished run (no summary.json)" in capsys.readouterr().err
    RunFolder(tmp_path).summary.write_text(RunFolder(finished).summary.read_text())
    assert _retest(room_registry, str(tmp_path)) == 2
    assert f"has no {LEARNER_FILE}" in capsys.readouterr().err
    RunFolder(tmp_path).learner.write_bytes(b"not a pickle")
    assert _retest(room_registry, str(tmp_path)) == 2
    assert "learner.pkl: not a learner file of this version of CHIME" in capsys.readouterr().err
    assert not RunFolder(tmp_path).retest_folder.exists()


def test_keep_learner_false_keeps_no_learner(tmp_path, room_registry):
    spec = tmp_path / "tiny.yaml"
    spec.write_text(TINY.replace("iterations: 300", "iterations: 30\nkeep_learner: false"))
    assert main(["run", str(spec), "-o", str(tmp_path / "run"), "--no-progress"],
                registry_factory=lambda: room_registry) == 0
    assert RunFolder(tmp_path / "run").summary.exists()
    assert not RunFolder(tmp_path / "run").learner.exists()


def test_the_report_sets_the_retests_beside_the_runs_own_scores(finished, room_registry, tmp_path):
    assert _retest(room_registry, str(finished), "--name", "goals2", "--set", "evaluation.goals=2") == 0
    assert main(["report", str(finished), "-o", str(tmp_path / "report")], registry_factory=lambda: room_registry) == 0
    summary = ReportFolder(tmp_path / "report").markdown.read_text()
    section = summary.split("## Retests of the final learner", 1)[1].split("\n## ", 1)[0]
    assert "- `goals2`: `evaluation.goals=2`" in section
    own = _last_evaluation(finished)["models"]["robot"]["competence"]
    assert f"| robot | {own:.2f} |" in section


def test_one_command_retests_several_runs(finished, room_registry, tmp_path, capsys):
    import shutil

    other = tmp_path / "copy"
    shutil.copytree(finished, other)
    assert _retest(room_registry, str(finished), str(other), "--name", "both", "--set", "evaluation.goals=1") == 0
    out = capsys.readouterr().out
    for run in (finished, other):
        assert json.loads(RunFolder(run).retest("both").read_text())["evaluation_spec"]["goals"] == 1
        assert f"wrote {run / 'retest' / 'both.json'}" in out


def test_a_retest_never_replaces_a_record_of_the_same_name_unless_forced(finished, room_registry, capsys):
    assert _retest(room_registry, str(finished), "--name", "once", "--set", "evaluation.goals=1") == 0
    first = RunFolder(finished).retest("once").read_bytes()
    capsys.readouterr()
    assert _retest(room_registry, str(finished), "--name", "once", "--set", "evaluation.goals=2") == 2
    assert "once.json exists: choose another --name, or pass --force to replace it" in capsys.readouterr().err
    assert RunFolder(finished).retest("once").read_bytes() == first
    assert _retest(room_registry, str(finished), "--name", "once", "--force", "--set", "evaluation.goals=2") == 0
    assert json.loads(RunFolder(finished).retest("once").read_text())["evaluation_spec"]["goals"] == 2
