"""tools/reproduction_page.py: the reproduction page from run folders, and its check of what made them."""

from __future__ import annotations

import copy
import importlib.util
import json
import sys
from pathlib import Path

import pytest

from chime_core.registry import load_registry

REPO = Path(__file__).resolve().parent.parent
EARLIER_LAYOUT = REPO / "tests" / "data" / "paper-chime-earlier-layout.json"  # a spec.json of the earlier layout


def _tool():
    spec = importlib.util.spec_from_file_location("reproduction_page", REPO / "tools" / "reproduction_page.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while the class is made
    spec.loader.exec_module(module)
    return module


page = _tool()

ROBOT = {"outcome": "robot", "policy": "wheels", "policy_dims": None, "absolute": False, "contexts": ["robot[2]"]}
PUSH = {"outcome": "object1", "policy": "robot", "policy_dims": [0, 1], "absolute": False,
        "contexts": ["object1_offset"]}
NOISY = {"outcome": "object1", "policy": "distractor_0", "policy_dims": None, "absolute": False, "contexts": []}


def _edges(object1_policy: str | None, found: bool) -> list[dict]:
    return [
        {"outcome": "robot", "expected_policies": ["wheels"], "policy": "wheels", "found": True, "contexts_ok": True,
         "missing_contexts": []},
        {"outcome": "object1", "expected_policies": ["robot"], "policy": object1_policy, "found": found,
         "contexts_ok": False, "missing_contexts": ["obstacle"]},
    ]


def _run_folder(root: Path, seed: int, models: list[dict], truth: dict, final: dict[str, float] | None) -> Path:
    folder = root / f"seed{seed}"
    folder.mkdir()
    (folder / "spec.json").write_text(json.dumps({"name": "toy", "seed": seed, "iterations": 100}))
    summary = {"name": "toy", "seed": seed, "iterations": 100, "episodes": 20, "wall_s": 12.5,
               "models": {m["outcome"]: {"structure": m, "created_at": 50} for m in models}, "events": [],
               "evaluation": None, "truth": truth,
               "platform": {"python": "3.11.7", "numpy": "2.4.6", "machine": "x86_64", "numpy_simd": "portable"}}
    (folder / "summary.json").write_text(json.dumps(summary))
    if final is not None:
        (folder / "retest").mkdir()
        record = {"evaluation": {"models": {m: {"competence": c} for m, c in final.items()}}}
        (folder / "retest" / "final.json").write_text(json.dumps(record))
    return folder


@pytest.fixture(scope="module")
def registry():
    return load_registry()


@pytest.fixture
def two_runs(tmp_path):
    exact = {"exact": True, "discovered_at": 60, "edges": _edges("robot", True), "wrong": [], "distractors": [],
             "extra": []}
    wrong = {"exact": False, "discovered_at": None, "edges": _edges("distractor_0", False),
             "wrong": [["distractor_0", "object1"]], "distractors": ["distractor_0"], "extra": []}
    return [
        _run_folder(tmp_path, 0, [ROBOT, PUSH], exact, {"robot": 0.95, "object1": 0.85}),
        _run_folder(tmp_path, 1, [ROBOT, NOISY], wrong, {"robot": 0.9, "object1": 0.1}),
    ]


def test_the_page_scores_each_seed_against_the_truth_and_sums_them_up(two_runs, tmp_path):
    text = page.build_page(two_runs, scores="final", spec=None, overrides=[], runs_at=None,
                           output=tmp_path / "page.md", argv=["RUNS"], shown_as="runs/toy")
    assert "| exact hierarchy | 1 of 2 |" in text
    assert "| no distractor used | 1 of 2 |" in text
    assert "| iteration of discovery: median (range) | 60 (60–60), in 1 of 2 |" in text
    assert "| final test competence, object1: mean (range) | 0.475 (0.10–0.85) |" in text
    assert "| every tested model at 0.8 or more | 1 of 2 |" in text
    assert "| 0 | yes | 60 | 0.95 | 0.85 | none | none |" in text
    assert "| 1 | no | — | 0.90 | 0.10 | `object1 ← distractor_0` | distractor_0 |" in text
    assert "✓ `object1 ← robot[0,1] \\| object1_offset`" in text and "✗ `object1 ← distractor_0`" in text
    assert "true edge, without the context obstacle" in text
    assert "wrong policy (true: robot); uses the distractor distractor_0" in text
    assert "chime run SPEC --set seed=1 -o runs/toy/seed1" in text
    assert "chime retest runs/toy/seed1 --name final" in text


def test_the_page_names_what_the_run_folders_do_not_record(two_runs, tmp_path):
    text = page.build_page(two_runs, scores="final", spec=None, overrides=[], runs_at=None,
                           output=tmp_path / "page.md", argv=["RUNS"])
    provenance = text[text.index(page.PROVENANCE):]
    assert "python 3.11.7; numpy 2.4.6; machine x86_64; numpy_simd portable" in provenance
    assert "Not recorded by the run folders: scipy, pymunk, chime, blas." in provenance
    assert "not recorded by the run folders (give it with `--runs-commit`)" in provenance
    given = page.build_page(two_runs, scores="final", spec=None, overrides=[], runs_at="0123abc",
                            output=tmp_path / "page.md", argv=["RUNS"])
    assert "`0123abc` (as given to the script: a run folder does not record it)" in given


def test_missing_scores_are_shown_as_not_measured(two_runs, tmp_path):
    text = page.build_page(two_runs, scores="other", spec=None, overrides=[], runs_at=None,
                           output=tmp_path / "page.md", argv=["RUNS"])
    assert "| 0 | yes | 60 | none | none |" in text  # no competence columns: nothing was scored
    assert "every tested model" not in text


def _as_run(spec: dict, seed: int = 0):
    return page.SeedResult(folder=Path("seed0"), name="paper-chime", seed=seed, iterations=5000, wall_s=None,
                           exact=None, discovered_at=None, edges=[], wrong=[], distractors=[], models=[],
                           scores=None, platform={}, spec=spec)


def test_a_spec_of_the_earlier_layout_is_compared_at_the_present_places(registry):
    earlier = json.loads(EARLIER_LAYOUT.read_text())
    spec = REPO / "specs" / "paper-chime.yaml"
    # the testbench's chained search drew 256 sequences then (record 0095); nothing else moved
    assert page.spec_differences(_as_run(earlier), spec, ["evaluation.every=0"], registry) == [
        "learner.execution.testing.chain.samples: 256 in the run, 128 now",
    ]
    changed = copy.deepcopy(earlier)
    changed["learner"]["hierarchy"]["min_events"] = 12
    changed["evaluation"]["execution"]["chain_samples"] = 512
    assert page.spec_differences(_as_run(changed), spec, ["evaluation.every=0"], registry) == [
        "learner.execution.testing.chain.samples: 512 in the run, 128 now",
        "learner.hierarchy.statistics.min_events: 12 in the run, 20 now",
    ]
    retired = copy.deepcopy(earlier)
    retired["learner"]["goals"] = "change"
    assert page.spec_differences(_as_run(retired), spec, ["evaluation.every=0"], registry)[0].startswith(
        "learner.goals: 'change', which the present code cannot express")


def test_a_spec_of_the_present_layout_is_compared_as_it_is(registry):
    from chime_core.spec import load_spec, resolved_spec_dict

    spec = REPO / "specs" / "paper-chime.yaml"
    present = resolved_spec_dict(load_spec(spec, registry, ["seed=3"]))
    assert page.present_layout(present) == (present, [])
    assert page.spec_differences(_as_run(present, seed=3), spec, [], registry) == []
    assert page.spec_differences(_as_run(present, seed=3), spec, ["iterations=100"], registry) == [
        "iterations: 5000 in the run, 100 now"]
