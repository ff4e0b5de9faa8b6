"""The spec: reading files, overrides, validation messages, schema, resolved form, docs."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import pytest
from conftest import SPECS, KnnParams, RRTParams
from pydantic import BaseModel, ConfigDict, Field

from chime_core.engine.config import LearnerConfig
from chime_core.errors import SpecError
from chime_core.registry import KINDS, PluginLoadError, Registrar, Registry, load_registry
from chime_core.spec import (
    EvaluationConfig,
    RunSpec,
    apply_overrides,
    build_spec_model,
    load_spec,
    load_spec_file,
    resolved_spec_dict,
    spec_json_schema,
    validate_spec,
)

REPO = Path(__file__).resolve().parents[1]
MINIMAL = {"environment": {"type": "line"}, "iterations": 10}


def problems(data, registry) -> str:
    with pytest.raises(SpecError) as caught:
        validate_spec(data, registry, source="s.yaml")
    return str(caught.value)


# --------------------------------------------------------------------------- the model


def test_minimal_spec_fills_every_default(fake_registry):
    spec = validate_spec(MINIMAL, fake_registry)
    assert isinstance(spec, RunSpec)
    assert (spec.name, spec.seed, spec.iterations, spec.output) == ("chime", 0, 10, None)
    assert {kind: spec.component(kind).type for kind in KINDS} == {
        "environment": "line",
        "inverse_model": "knn",
        "competence": "knn_gain",
        "planner": "straight_line",
        "interest": "sagg_riac",
    }
    assert spec.environment.length == 1.0 and spec.inverse_model.k == 5
    assert isinstance(spec.inverse_model, KnnParams)  # the plugin's own model, plus `type`
    assert spec.learner == LearnerConfig() and spec.evaluation == EvaluationConfig()
    assert spec.run_folder() == Path("runs/chime-seed0")
    assert validate_spec({**MINIMAL, "output": "elsewhere/x"}, fake_registry).run_folder() == Path("elsewhere/x")


def test_spec_is_immutable(fake_registry):
    spec = validate_spec(MINIMAL, fake_registry)
    with pytest.raises(Exception, match="frozen"):
        spec.seed = 4
    with pytest.raises(Exception, match="frozen"):
        spec.inverse_model.k = 4


def test_yaml_toml_and_json_give_the_same_spec(fake_registry):
    specs = [load_spec(SPECS / f"valid.{suffix}", fake_registry) for suffix in ("yaml", "toml", "json")]
    assert specs[0] == specs[1] == specs[2]
    spec = specs[0]
    assert (spec.name, spec.seed, spec.environment.length, spec.planner.max_nodes) == ("fake-line", 3, 2.5, 100)
    assert spec.planner.step == 0.1 and spec.learner.hierarchy.beta == 0.1 and spec.learner.hierarchy.every == 50
    assert spec.run_folder() == Path("runs/fake-line-seed3")


def test_resolved_dict_is_json_ready_complete_and_round_trips(fake_registry):
    spec = load_spec(SPECS / "valid.yaml", fake_registry)
    resolved = resolved_spec_dict(spec)
    assert json.loads(json.dumps(resolved)) == resolved
    assert list(resolved["planner"]) == ["type", "max_nodes", "step"]  # `type` first, defaults filled
    assert resolved["learner"]["execution"]["learning"]["step_budget"] == 10
    assert resolved["learner"]["execution"]["testing"]["chain"]["samples"] == 128
    assert validate_spec(resolved, fake_registry) == spec


def test_build_spec_model_is_cached_per_registry(fake_registry):
    assert build_spec_model(fake_registry) is build_spec_model(fake_registry)
    other = Registry()
    assert build_spec_model(other) is not build_spec_model(fake_registry)


def test_defaults_apply_only_to_installed_components():
    registry = Registry()
    Registrar(registry, "w", None, None).add("environment", "line", lambda params: None)
    message = problems({"environment": {"type": "line"}, "iterations": 1}, registry)
    for kind in ("inverse_model", "competence", "planner", "interest"):
        assert f"{kind}: required, but no {kind} is installed" in message


def test_single_component_union_reports_like_a_larger_one():
    registry = Registry()
    Registrar(registry, "w", None, None).add("environment", "line", lambda params: None)
    Registrar(registry, "m", None, None).add("planner", "rrt", lambda params: None, params=RRTParams)
    for kind in ("inverse_model", "competence", "interest"):
        Registrar(registry, "m", None, None).add(kind, "only", lambda params, **rt: None)
    base = {"environment": {"type": "line"}, "iterations": 1, "inverse_model": {"type": "only"},
            "competence": {"type": "only"}, "interest": {"type": "only"}}
    assert validate_spec({**base, "planner": {"type": "rrt"}}, registry).planner.max_nodes == 500
    message = problems({**base, "planner": {"type": "rrr", "max_nodes": 5}}, registry)
    assert message == "s.yaml: planner.type: unknown planner 'rrr' (did you mean 'rrt'?); installed: rrt (plugin 'm')"
    message = problems({**base, "planner": {"type": "rrt", "max_nodes": 5}}, registry)
    assert message.startswith("s.yaml: planner.max_nodes: Input should be greater than or equal to 10 (got 5)")


# --------------------------------------------------------------------------- messages


def test_unknown_type_suggests_and_lists_choices_with_their_distribution():
    registry = Registry()
    Registrar(registry, "room", "chime", "0.1.0").add("environment", "room", lambda params: None)
    planners = Registrar(registry, "planners", "chime", "0.1.0")
    planners.add("planner", "rrt", lambda params: None)
    planners.add("planner", "straight_line", lambda params: None)
    Registrar(registry, "sklearn", "chime", "0.1.0").add("inverse_model", "knn", lambda p, **rt: None, params=KnnParams)
    registry.errors.append(PluginLoadError("broken", "other", "ImportError: no libfoo"))
    data = {"environment": {"type": "room"}, "iterations": 1, "planner": {"type": "rtt"},
            "inverse_model": {"type": "knn", "k": 0}, "competence": {}, "interest": {"type": "sagg"}}
    message = problems(data, registry)
    assert (
        "planner.type: unknown planner 'rtt' (did you mean 'rrt'?); installed: rrt (plugin 'planners', chime 0.1.0), "
        "straight_line (plugin 'planners', chime 0.1.0)"
    ) in message
    assert (
        "inverse_model.k: Input should be greater than or equal to 1 (got 0) "
        "(parameter of inverse_model 'knn' from plugin 'sklearn' (chime 0.1.0))"
    ) in message
    assert "competence: no competence is installed, so {} cannot be used" in message
    assert "interest: no interest is installed, so 'sagg' cannot be used" in message
    assert "note: plugin 'broken' (from other) failed to load: ImportError: no libfoo" in message
    assert message.startswith("s.yaml: invalid spec, 4 problems:\n  ")


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        ({"planner": {"type": "rtt"}},
         "planner.type: unknown planner 'rtt' (did you mean 'rrt'?); installed: rrt (plugin 'fakemodels'), "
         "straight_line (plugin 'fakemodels')"),
        ({"planner": {"max_nodes": 10}},
         "planner.type: missing; choose one of: rrt (plugin 'fakemodels'), straight_line (plugin 'fakemodels')"),
        ({"planner": "rrt"},
         "planner: expected a mapping with a 'type' key, got 'rrt'; write  planner: {type: rrt}"),
        ({"learner": {"hierarchy": {"betta": 0.1}}},
         "learner.hierarchy.betta: unknown key (did you mean 'beta'?); valid keys: enabled, every, beta, epsilon, "),
        ({"planer": {"type": "rrt"}}, "planer: unknown key (did you mean 'planner'?); valid keys: name, seed, "),
        ({"planner": {"type": "rrt", "max_node": 100}},
         "planner.max_node: unknown key (did you mean 'max_nodes'?); valid keys: type, max_nodes, step "
         "(parameter of planner 'rrt' from plugin 'fakemodels')"),
        ({"planner": {"type": "rrt", "step": 0}},
         "planner.step: Input should be greater than 0 (got 0) (parameter of planner 'rrt' from plugin 'fakemodels')"),
        ({"iterations": 0}, "iterations: Input should be greater than or equal to 1 (got 0)"),
        ({"iterations": "many"},
         "iterations: Input should be a valid integer (got 'many')"),
        ({"seed": -2}, "seed: Input should be greater than or equal to 0 (got -2)"),
        ({"name": "a/b"}, "name: String should match pattern"),
        ({"evaluation": {"every": -1}}, "evaluation.every: Input should be greater than or equal to 0 (got -1)"),
        ({"evaluation": {"environment": {"lenght": 2}}},
         "evaluation.environment.lenght: unknown key (did you mean 'length'?); valid keys: length, noise "
         "(parameters of environment 'line' from plugin 'fakeworlds')"),
        ({"evaluation": {"environment": {"noise": -1}}},
         "evaluation.environment.noise: Input should be greater than or equal to 0 (got -1)"),
        ({"evaluation": {"environment": {"type": "line"}}},
         "evaluation.environment.type: the testbench tests in the run's own environment ('line')"),
        ({"evaluation": {"environment": {"length": 2}, "start": "current"}},
         "evaluation.environment: needs evaluation.start: reset"),
        ({"learner": {"execution": {"testing": {"tolerence": 0.02}}}},
         "learner.execution.testing.tolerence: unknown key (did you mean 'tolerance'?); valid keys: step_budget, "),
        ({"learner": {"execution": {"testing": {"tolerance": 0}}}},
         "learner.execution.testing.tolerance: Input should be greater than 0 (got 0)"),
        ({"learner": {"execution": {"testing": {"contexts": {"noise": 0.1}}}}},
         "learner.execution.testing.contexts.noise: unknown key; valid keys: planning, tolerance, budget, "
         "free_tolerance"),
        ({"learner": {"execution": {"learning": {"chain": {"fallback": False}}}}},
         "learner.execution.learning.chain.fallback: unknown key; valid keys: enabled, samples, horizon, "),
        ({"learner": {"hierarchy": {"policies": "all"}}},
         "learner.hierarchy.policies: Input should be 'controllable' or 'primitive' (got 'all')"),
        ({"learner": 5}, "learner: Input should be a valid dictionary or instance of LearnerConfig (got 5)"),
    ],
)
def test_each_problem_gets_its_own_specific_message(fake_registry, change, expected):
    message = problems({**MINIMAL, **change}, fake_registry)
    assert message.startswith("s.yaml: ") and expected in message
    assert "\n" not in message  # a single problem is a single line


def test_evaluation_environment_changes_only_the_testbench_instance(fake_registry):
    spec = validate_spec({**MINIMAL, "evaluation": {"environment": {"length": 2.5}}}, fake_registry)
    assert spec.test_environment().length == 2.5 and spec.test_environment().type == "line"
    assert spec.environment.length == 1.0
    plain = validate_spec(MINIMAL, fake_registry)
    assert plain.test_environment() is plain.environment


def test_learning_and_testing_execution_are_set_apart(fake_registry):
    spec = validate_spec({**MINIMAL, "learner": {"execution": {"learning": {"contexts": {"budget": 5}},
                                                               "testing": {"tolerance": 0.03}}}}, fake_registry)
    assert spec.test_execution().tolerance == 0.03 and spec.test_execution().contexts.budget == 8
    assert spec.learner.execution.learning.tolerance == 0.05 and spec.learner.execution.learning.contexts.budget == 5
    assert spec.test_execution() is spec.learner.execution.testing


@pytest.mark.parametrize(
    ("old", "new_place"),
    [
        ({"learner": {"execution": {"chain_samples": 64}}},
         "learner.execution.chain_samples: moved to learner.execution.learning.chain.samples (the testbench's: "
         "learner.execution.testing.chain.samples)"),
        ({"learner": {"execution": {"context_noise": 0.01}}},
         "learner.execution.context_noise: moved to learner.execution.learning.contexts.noise"),
        ({"learner": {"hierarchy": {"min_events": 10}}},
         "learner.hierarchy.min_events: moved to learner.hierarchy.statistics.min_events"),
        ({"evaluation": {"step_budget": 20}},
         "evaluation.step_budget: moved to learner.execution.testing.step_budget"),
        ({"evaluation": {"execution": {"tolerance": 0.02}}},
         "evaluation.execution: moved: the testbench's execution settings are learner.execution.testing"),
        ({"learner": {"goals": "change"}}, "learner.goals: retired"),
        ({"learner": {"execution": {"chain_fallback": False}}}, "learner.execution.chain_fallback: retired"),
    ],
)
def test_a_key_of_the_earlier_settings_layout_is_refused_with_its_new_place(fake_registry, old, new_place):
    message = problems({**MINIMAL, **old}, fake_registry)
    assert message.startswith("s.yaml: ") and new_place in message, message


def test_the_settings_tables_of_the_spec_reference_are_generated_from_the_code():
    import importlib.util

    spec = importlib.util.spec_from_file_location("spec_tables", REPO / "tools" / "spec_tables.py")
    tables = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tables)
    reference = (REPO / "docs" / "spec-reference.md").read_text(encoding="utf-8")
    between = reference.split(tables.BEGIN)[1].split(tables.END)[0]
    assert between.strip() == tables.settings_markdown().strip(), "run: python tools/spec_tables.py --write"


def test_missing_required_fields(fake_registry):
    message = problems({}, fake_registry)
    assert message.splitlines() == [
        "s.yaml: invalid spec, 2 problems:",
        "  iterations: required field missing",
        "  environment: required; choose a type from: line (plugin 'fakeworlds')",
    ]


def test_every_problem_is_reported_at_once(fake_registry):
    message = problems({**MINIMAL, "seed": -1, "iterations": 0, "planner": {"type": "rtt"}, "extra": 1}, fake_registry)
    assert len(message.splitlines()) == 5


def test_top_level_must_be_a_mapping(fake_registry):
    with pytest.raises(SpecError, match="top level of a spec must be a mapping, got a list"):
        validate_spec([1, 2], fake_registry)


# --------------------------------------------------------------------------- reading files


def test_unknown_suffix(write_spec):
    path = write_spec("iterations: 3\n", "spec.txt")
    with pytest.raises(SpecError,
                       match=r"spec.txt: unsupported spec format '.txt'; use one of .yaml, .yml, .toml, .json"):
        load_spec_file(path)


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(SpecError, match=r"nothere.yaml: spec file not found"):
        load_spec_file(tmp_path / "nothere.yaml")
    (tmp_path / "folder.yaml").mkdir()
    with pytest.raises(SpecError, match=r"folder.yaml: is a directory, not a spec file"):
        load_spec_file(tmp_path / "folder.yaml")


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="needs POSIX permissions and a non-root user")
def test_unreadable_file(write_spec):
    path = write_spec("iterations: 3\n")
    path.chmod(0)
    try:
        with pytest.raises(SpecError, match=r"spec.yaml: cannot read spec file: Permission denied"):
            load_spec_file(path)
    finally:
        path.chmod(0o644)


def test_unreadable_file_even_as_root(write_spec, monkeypatch):
    path = write_spec("iterations: 3\n")

    def denied(self, *args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "read_text", denied)
    with pytest.raises(SpecError, match=r"spec.yaml: cannot read spec file: Permission denied"):
        load_spec_file(path)


def test_not_utf8(write_spec, tmp_path):
    path = tmp_path / "latin.yaml"
    path.write_bytes("name: caf\xe9\n".encode("latin-1"))
    with pytest.raises(SpecError, match=r"latin.yaml: not UTF-8 text"):
        load_spec_file(path)


@pytest.mark.parametrize(
    ("name", "text", "expected"),
    [
        ("bad.yaml", "iterations: 3\nplanner:\n  type: rrt\n    step: 1\n",
         r"bad.yaml:4:9: YAML syntax error: mapping values"),
        ("bad.yaml", "a: [1, 2\n", r"bad.yaml:2:1: YAML syntax error: expected ',' or ']'"),
        ("dup.yaml", "seed: 1\nseed: 2\n", r"dup.yaml:2:1: YAML syntax error: duplicate key 'seed'"),
        ("bad.toml", "seed = 1\nplanner =\n", r"bad.toml:2:10: TOML syntax error: Invalid value$"),
        ("bad.json", '{"seed": 1,\n "x": }', r"bad.json:2:7: JSON syntax error: Expecting value$"),
    ],
)
def test_syntax_errors_give_file_line_and_column(write_spec, name, text, expected):
    with pytest.raises(SpecError, match=expected):
        load_spec_file(write_spec(text, name))


@pytest.mark.parametrize(
    ("name", "text", "got"),
    [
        ("list.yaml", "- iterations: 3\n", "a list"),
        ("list.json", "[1, 2]", "a list"),
        ("scalar.yaml", "just words\n", "a string"),
        ("empty.yaml", "# nothing here\n", "nothing (the file is empty)"),
    ],
)
def test_top_level_that_is_not_a_mapping(write_spec, name, text, got):
    expected = f"{name}: the top level of a spec must be a mapping of field: value, got {got}"
    with pytest.raises(SpecError, match=re.escape(expected)):
        load_spec_file(write_spec(text, name))


def test_yml_suffix_and_uppercase(write_spec):
    assert load_spec_file(write_spec("seed: 1\n", "a.yml")) == {"seed": 1}
    assert load_spec_file(write_spec("seed: 1\n", "A.YAML")) == {"seed": 1}


# --------------------------------------------------------------------------- overrides


def test_override_values_are_yaml_scalars():
    data = apply_overrides(
        {"seed": 0},
        ["seed=3", "learner.p_random=0.5", "learner.hierarchy.enabled=false", "x.list=[1, 2]", "name=run-a", "output="],
    )
    assert data == {
        "seed": 3,
        "learner": {"p_random": 0.5, "hierarchy": {"enabled": False}},
        "x": {"list": [1, 2]},
        "name": "run-a",
        "output": None,
    }


def test_overrides_do_not_touch_the_input_and_apply_in_order():
    original = {"learner": {"hierarchy": {"beta": 0.1}}}
    data = apply_overrides(original, ["learner.hierarchy.beta=0.2", "learner.hierarchy.beta=0.3"])
    assert data["learner"]["hierarchy"]["beta"] == 0.3
    assert original == {"learner": {"hierarchy": {"beta": 0.1}}}


def test_changing_a_component_type_drops_the_old_components_parameters(fake_registry):
    data = {**MINIMAL, "planner": {"type": "rrt", "max_nodes": 100}}
    swapped = apply_overrides(data, ["planner.type=straight_line"])
    assert swapped["planner"] == {"type": "straight_line"}
    assert validate_spec(swapped, fake_registry).planner.type == "straight_line"
    same = apply_overrides(data, ["planner.type=rrt", "planner.step=0.5"])
    assert same["planner"] == {"type": "rrt", "max_nodes": 100, "step": 0.5}
    whole = apply_overrides(data, ["planner={type: rrt, step: 0.2}"])
    assert whole["planner"] == {"type": "rrt", "step": 0.2}


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("seed", r"--set 'seed': expected KEY=VALUE, e.g. --set planner.type=straight_line"),
        ("=3", r"--set '=3': empty key in ''"),
        ("learner..beta=1", r"--set 'learner..beta=1': empty key in 'learner..beta'"),
        ("seed.x=1", r"--set 'seed.x=1': cannot set 'seed.x': 'seed' is a number \(0\), not a mapping"),
        ("a=[1, 2", r"--set 'a=\[1, 2': value '\[1, 2' is not valid YAML"),
    ],
)
def test_malformed_overrides_name_the_override(override, expected):
    with pytest.raises(SpecError, match=expected):
        apply_overrides({"seed": 0}, [override])


def test_load_spec_names_the_overrides_in_messages(fake_registry):
    with pytest.raises(SpecError, match=r"valid.yaml \(with --set seed=-1\): seed: Input should be greater"):
        load_spec(SPECS / "valid.yaml", fake_registry, ["seed=-1"])


# --------------------------------------------------------------------------- schema


def _component_names(schema: dict, kind: str) -> set[str]:
    section = schema["properties"][kind]
    names = set(section["discriminator"]["mapping"])
    consts = {schema["$defs"][ref["$ref"].split("/")[-1]]["properties"]["type"]["const"] for ref in section["oneOf"]}
    assert names == consts
    return names


def test_schema_lists_the_components_in_its_discriminators(fake_registry):
    schema = spec_json_schema(fake_registry)
    assert json.loads(json.dumps(schema)) == schema
    assert schema["$schema"].endswith("2020-12/schema")
    assert schema["title"] == "CHIME run spec" and "installed plugins" in schema["description"]
    assert schema["additionalProperties"] is False
    assert set(schema["required"]) == {"iterations", "environment"}
    for kind in KINDS:
        assert _component_names(schema, kind) == set(fake_registry.names(kind))
    rrt = schema["$defs"]["planner__rrt"]
    assert rrt["properties"]["max_nodes"] == {
        "default": 500, "description": "Tree size limit.", "minimum": 10, "title": "Max Nodes", "type": "integer"
    }
    assert rrt["additionalProperties"] is False
    assert schema["properties"]["inverse_model"]["default"] == {"k": 5, "type": "knn"}


def test_schema_includes_the_installed_plugins():
    registry = load_registry()
    schema = spec_json_schema(registry)
    for kind in KINDS:
        if registry.names(kind):
            assert _component_names(schema, kind) == set(registry.names(kind))


def _shipped_specs() -> list[Path]:
    """The run specs of ``specs/`` and of the suite of worlds (``specs/worlds/``)."""
    folders = (REPO / "specs", REPO / "specs" / "worlds")
    suffixes = ("yaml", "yml", "toml", "json")
    return sorted(p for folder in folders for suffix in suffixes for p in folder.glob(f"*.{suffix}"))


def test_the_worlds_of_the_suite_differ_in_their_environment_and_budget_only():
    """One learner for all: every world's spec has the same components and no learner section."""
    worlds = sorted((REPO / "specs" / "worlds").glob("*.yaml"))
    assert len(worlds) >= 5
    shared = None
    for path in worlds:
        data = load_spec_file(path)
        assert "learner" not in data, path.name
        components = {k: data.get(k) for k in ("inverse_model", "competence", "planner", "interest")}
        shared = components if shared is None else shared
        assert components == shared, path.name


@pytest.mark.parametrize("path", _shipped_specs(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_shipped_specs_validate_with_the_installed_plugins(path):
    registry = load_registry()
    data = load_spec_file(path)
    for kind in KINDS:
        name = data.get(kind, {}).get("type") if isinstance(data.get(kind), dict) else None
        if name and name not in registry.names(kind) and registry.errors:
            pytest.skip(f"{kind} {name!r} is not installed yet: {'; '.join(map(str, registry.errors))}")
    spec = validate_spec(data, registry, source=str(path))
    assert validate_spec(resolved_spec_dict(spec), registry) == spec
    try:
        import jsonschema
    except ImportError:  # not a dependency; validate_spec above is the authority
        return
    jsonschema.validate(data, spec_json_schema(registry))


# --------------------------------------------------------------------------- the reference stays true


def _field_names(schema: dict, node: dict) -> set[str]:
    """Every property name under ``node``, following $refs (not into plugin component models)."""
    names: set[str] = set()
    for name, prop in node.get("properties", {}).items():
        names.add(name)
        for ref in [prop.get("$ref"), *(alt.get("$ref") for alt in prop.get("anyOf", []))]:
            if ref:
                names |= _field_names(schema, schema["$defs"][ref.split("/")[-1]])
    return names


def test_spec_reference_documents_every_core_field(fake_registry):
    reference = (REPO / "docs" / "spec-reference.md").read_text(encoding="utf-8")
    schema = spec_json_schema(fake_registry)
    top = set(schema["properties"])
    core = set(top)
    for section in ("learner", "evaluation"):
        core |= _field_names(schema, schema["$defs"][schema["properties"][section]["$ref"].split("/")[-1]])
    missing = sorted(name for name in core if f"`{name}`" not in reference)
    assert not missing, f"docs/spec-reference.md does not mention: {', '.join(missing)}"


class _WithAlias(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)
    rate: float = Field(0.5, alias="learning_rate", description="An aliased field.")


def test_aliased_plugin_fields_round_trip():
    registry = Registry()
    Registrar(registry, "p", None, None).add("environment", "w", lambda params: None, params=_WithAlias)
    for kind in ("inverse_model", "competence", "planner", "interest"):
        Registrar(registry, "p", None, None).add(kind, "x", lambda params, **rt: None)
    data = {"environment": {"type": "w", "learning_rate": 0.25}, "iterations": 1, "inverse_model": {"type": "x"},
            "competence": {"type": "x"}, "planner": {"type": "x"}, "interest": {"type": "x"}}
    spec = validate_spec(data, registry)
    assert resolved_spec_dict(spec)["environment"] == {"type": "w", "learning_rate": 0.25}
    assert validate_spec(resolved_spec_dict(spec), registry) == spec


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (["iterations=true"], "iterations: Input should be a valid integer (got True)"),
        (["seed=true"], "seed: Input should be a valid integer (got True)"),
        (["learner.p_random=true"], "learner.p_random: Input should be a valid number (got True)"),
        (["learner.hierarchy.every=2.5"], "learner.hierarchy.every: Input should be a valid integer (got 2.5)"),
        (["keep_learner=1"], "keep_learner: Input should be a valid boolean (got 1)"),
    ],
)
def test_a_boolean_is_not_a_number_nor_a_number_a_boolean(fake_registry, change, expected):
    with pytest.raises(SpecError) as caught:
        validate_spec(apply_overrides(MINIMAL, change), fake_registry, source="s.yaml")
    assert expected in str(caught.value)


def test_a_whole_number_is_still_a_fine_probability(fake_registry):
    spec = validate_spec(apply_overrides(MINIMAL, ["learner.p_random=1", "learner.uniform_model_choice=0"]),
                         fake_registry)
    assert spec.learner.p_random == 1.0 and isinstance(spec.learner.p_random, float)
