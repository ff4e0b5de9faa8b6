"""Plugin discovery and the registry: entry points, blocking, broken and duplicate plugins."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from importlib import metadata

import pytest
from pydantic import BaseModel, ConfigDict, Field

from chime_core.errors import PluginError, UnknownComponentError
from chime_core.hookspecs import ENTRY_POINT_GROUP, hookimpl
from chime_core.registry import (
    AUTOLOAD_ENV,
    BLOCK_ENV,
    LazyFactory,
    PluginLoadError,
    Registrar,
    Registry,
    load_registry,
)

DISTRIBUTION = "chime-explore"  # the framework's distribution, which ships the first-party plugins


def first_party_entry_points() -> list[metadata.EntryPoint]:
    return [ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP) if ep.dist and ep.dist.name == DISTRIBUTION]


class Registers:
    """An in-process plugin adding whatever (kind, name) pairs it is given."""

    def __init__(self, *pairs: tuple[str, str]):
        self.pairs = pairs

    @hookimpl
    def chime_register(self, registry):
        for kind, name in self.pairs:
            registry.add(kind, name, self.factory(kind, name))

    @staticmethod
    def factory(kind: str, name: str):
        """A factory that builds ``(kind, name, params)``: each registered pair keeps its own kind and name."""
        return lambda params, **runtime: (kind, name, params)


@pytest.fixture(autouse=True)
def _clean_env(monkeypatch):
    monkeypatch.delenv(AUTOLOAD_ENV, raising=False)
    monkeypatch.delenv(BLOCK_ENV, raising=False)


# --------------------------------------------------------------------------- entry points


def test_first_party_entry_points_are_discovered_with_their_distribution():
    eps = first_party_entry_points()
    assert {"room", "sklearn", "planners", "interest", "competence"} <= {ep.name for ep in eps}
    registry = load_registry()
    failed = {e.plugin: e for e in registry.errors}
    for ep in eps:
        # each first-party plugin either registered (recorded with its distribution) or is reported by name
        assert ep.name in registry.plugins or ep.name in failed, ep.name
        if ep.name in registry.plugins:
            assert registry.plugins[ep.name] == (DISTRIBUTION, metadata.version(DISTRIBUTION))
        else:
            assert isinstance(failed[ep.name], PluginLoadError)
            assert failed[ep.name].distribution == DISTRIBUTION
            assert ep.name in str(failed[ep.name])
    version = metadata.version(DISTRIBUTION)
    for component in registry.components():
        if component.plugin in {ep.name for ep in eps}:
            assert component.distribution == DISTRIBUTION
            assert component.provider == f"plugin {component.plugin!r} ({DISTRIBUTION} {version})"


def test_disabling_autoload_skips_entry_points_but_keeps_in_process_plugins(monkeypatch):
    monkeypatch.setenv(AUTOLOAD_ENV, "1")
    registry = load_registry(plugins={"mine": Registers(("planner", "mine"))})
    assert list(registry.plugins) == ["mine"]
    assert registry.errors == []
    assert registry.names("planner") == ["mine"]


@pytest.mark.parametrize("value", ["", "0", "false"])
def test_autoload_env_values_that_mean_no(monkeypatch, value):
    monkeypatch.setenv(AUTOLOAD_ENV, value)
    registry = load_registry()
    assert {ep.name for ep in first_party_entry_points()} <= set(registry.plugins) | {e.plugin for e in registry.errors}


def test_blocking_plugins_by_name_from_the_environment(monkeypatch):
    monkeypatch.setenv(BLOCK_ENV, " planners , mine ")
    registry = load_registry(plugins={"mine": Registers(("planner", "mine")), "kept": Registers(("planner", "kept"))})
    everything = set(registry.plugins) | {e.plugin for e in registry.errors}
    assert "planners" not in everything and "mine" not in everything
    assert "kept" in registry.plugins
    assert registry.names("planner") == ["kept"]


def test_blocking_by_argument_adds_to_the_environment(monkeypatch):
    monkeypatch.setenv(BLOCK_ENV, "a")
    registry = load_registry(
        autoload=False, blocked=["b"], plugins={"a": Registers(("planner", "a")), "b": Registers(("planner", "b"))}
    )
    assert registry.plugins == {}


# --------------------------------------------------------------------------- a temporary distribution


@pytest.fixture
def temp_distribution(tmp_path, monkeypatch):
    """A distribution ``tmpchime 2.5`` on sys.path with one broken and one working plugin."""
    dist_info = tmp_path / "tmpchime-2.5.dist-info"
    dist_info.mkdir()
    (dist_info / "METADATA").write_text("Metadata-Version: 2.1\nName: tmpchime\nVersion: 2.5\n")
    (dist_info / "entry_points.txt").write_text(
        "[chime]\ntmp_broken = tmpchime_broken\ntmp_good = tmpchime_good\n"
    )
    (tmp_path / "tmpchime_broken.py").write_text("raise ImportError('needs libfoo, which is not installed')\n")
    (tmp_path / "tmpchime_good.py").write_text(
        textwrap.dedent(
            '''
            from chime_core.hookspecs import hookimpl

            def make_world(params):
                """A world from a temporary distribution."""
                return "world"

            @hookimpl
            def chime_register(registry):
                registry.add("environment", "tmp_world", make_world)
            '''
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    for module in ("tmpchime_broken", "tmpchime_good"):
        monkeypatch.delitem(sys.modules, module, raising=False)
    yield
    for module in ("tmpchime_broken", "tmpchime_good"):
        sys.modules.pop(module, None)


def test_broken_plugin_is_reported_by_name_and_the_others_still_load(temp_distribution):
    others = [ep.name for ep in metadata.entry_points(group=ENTRY_POINT_GROUP) if ep.dist.name != "tmpchime"]
    registry = load_registry(blocked=others)  # only the temporary distribution's plugins

    assert [e.plugin for e in registry.errors] == ["tmp_broken"]
    failure = registry.errors[0]
    assert isinstance(failure, PluginLoadError)
    assert failure.distribution == "tmpchime"
    assert "ImportError: needs libfoo" in failure.error
    assert "tmpchime_broken.py" in failure.detail  # the traceback is kept for --debug
    assert str(failure) == (
        "plugin 'tmp_broken' (from tmpchime) failed to load: ImportError: needs libfoo, which is not installed"
    )

    assert registry.plugins == {"tmp_good": ("tmpchime", "2.5")}
    world = registry.get("environment", "tmp_world")
    assert (world.plugin, world.distribution, world.version) == ("tmp_good", "tmpchime", "2.5")
    assert world.summary == "A world from a temporary distribution."
    assert world.provider == "plugin 'tmp_good' (tmpchime 2.5)"
    assert world.build() == "world"


def test_failure_inside_chime_register_is_recorded_not_raised():
    class Fails:
        @hookimpl
        def chime_register(self, registry):
            raise RuntimeError("cannot find the robot")

    registry = load_registry(autoload=False, plugins={"fails": Fails(), "ok": Registers(("planner", "ok"))})
    assert [str(e) for e in registry.errors] == ["plugin 'fails' failed to load: RuntimeError: cannot find the robot"]
    assert registry.names("planner") == ["ok"]


def test_unknown_component_lookup_mentions_failed_plugins():
    class Fails:
        @hookimpl
        def chime_register(self, registry):
            raise ImportError("no pymunk")

    registry = load_registry(autoload=False, plugins={"room": Fails()})
    with pytest.raises(UnknownComponentError, match=r"note: plugin 'room' failed to load: ImportError: no pymunk"):
        registry.get("environment", "room")


# --------------------------------------------------------------------------- mistakes plugin authors make


def test_duplicate_component_names_both_plugins():
    with pytest.raises(PluginError) as caught:
        load_registry(
            autoload=False,
            plugins={"alpha": Registers(("planner", "same")), "beta": Registers(("planner", "same"))},
        )
    message = str(caught.value)
    assert "planner 'same' is registered twice" in message
    assert "plugin 'alpha'" in message and "plugin 'beta'" in message
    assert f"{BLOCK_ENV}=" in message


def test_same_name_in_different_kinds_is_fine():
    registry = load_registry(autoload=False, plugins={"a": Registers(("planner", "x"), ("interest", "x"))})
    assert registry.names("planner") == registry.names("interest") == ["x"]


def test_misspelt_hook_fails_loudly():
    class Misspelt:
        @hookimpl
        def chime_regster(self, registry):  # the typo is the point
            registry.add("planner", "never", lambda params: None)

    with pytest.raises(PluginError, match=r"implements a hook CHIME does not define: unknown hook 'chime_regster'"):
        load_registry(autoload=False, plugins={"misspelt": Misspelt()})


def test_unknown_kind_in_add_suggests_the_right_one():
    with pytest.raises(PluginError) as caught:
        load_registry(autoload=False, plugins={"typo": Registers(("planer", "rrt"))})
    message = str(caught.value)
    assert "plugin 'typo' registers 'rrt' with unknown kind 'planer' (did you mean 'planner'?)" in message
    assert "valid kinds: environment, inverse_model, competence, planner, interest" in message


@pytest.mark.parametrize("name", ["", "has space", "a/b"])
def test_bad_component_names_are_rejected(name):
    with pytest.raises(PluginError, match="must be letters, digits"):
        Registrar(Registry(), "p", None, None).add("planner", name, lambda params: None)


def test_params_must_be_a_pydantic_model():
    with pytest.raises(PluginError, match="must be a pydantic BaseModel class"):
        Registrar(Registry(), "p", None, None).add("planner", "x", lambda params: None, params=dict)


def test_unknown_component_lookup_suggests_a_close_name():
    registry = load_registry(autoload=False, plugins={"p": Registers(("planner", "rrt"), ("planner", "straight_line"))})
    with pytest.raises(UnknownComponentError) as caught:
        registry.get("planner", "rtt")
    assert str(caught.value) == "unknown planner 'rtt' (did you mean 'rrt'?); installed: rrt, straight_line"
    with pytest.raises(UnknownComponentError, match="installed: none installed"):
        registry.get("environment", "room")


# --------------------------------------------------------------------------- building components


class StepParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    step: float = Field(0.1, gt=0.0, description="Step length.")


def test_build_validates_params_and_passes_runtime_arguments():
    registry = Registry()
    Registrar(registry, "p", "dist", "1.0").add(
        "inverse_model", "fake", lambda params, **runtime: (params.step, runtime), params=StepParams
    )
    assert registry.build("inverse_model", "fake", {"step": 0.5}, policy_dim=2) == (0.5, {"policy_dim": 2})
    assert registry.build("inverse_model", "fake", {"type": "fake"})[0] == 0.1  # a spec section's `type` is ignored
    with pytest.raises(PluginError, match=r"inverse_model 'fake' from plugin 'p' \(dist 1.0\): invalid parameters"):
        registry.build("inverse_model", "fake", {"step": -1})


# --------------------------------------------------------------------------- light registration


@pytest.fixture
def lazy_modules(tmp_path, monkeypatch):
    """Two importable modules: ``tmplazy_impl`` (a world factory; importing it is recorded) and
    ``tmplazy_params`` (its parameters)."""
    (tmp_path / "tmplazy_impl.py").write_text(textwrap.dedent(
        '''
        import builtins
        builtins.tmplazy_imported = True

        class World:
            """A world imported only when built."""

            def __init__(self, params):
                self.params = params
        '''
    ))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "tmplazy_impl", raising=False)
    import builtins

    monkeypatch.setattr(builtins, "tmplazy_imported", False, raising=False)
    yield builtins
    sys.modules.pop("tmplazy_impl", None)


class RegistersLazily:
    """An in-process plugin naming its factory as ``module:attribute``, with optional requirements."""

    def __init__(self, target: str, requires: tuple[str, ...] = (), first: bool = False):
        self.target, self.requires, self.first = target, requires, first

    @hookimpl
    def chime_register(self, registry):
        if self.first:  # registered before the failing one: must not stay half-registered
            registry.add("planner", "eager", lambda params: "eager")
        registry.add("environment", "lazy", self.target, params=StepParams, summary="A lazy world.",
                     requires=self.requires)


def test_a_named_factory_is_imported_when_first_built_not_when_registered(lazy_modules):
    registry = load_registry(autoload=False, plugins={"lazy": RegistersLazily("tmplazy_impl:World")})
    component = registry.get("environment", "lazy")
    assert lazy_modules.tmplazy_imported is False
    assert (component.summary, component.params) == ("A lazy world.", StepParams)
    # what blame reads to trace a failure to the plugin's package, without importing it
    assert (component.factory.__module__, component.factory.__name__) == ("tmplazy_impl", "World")
    world = registry.build("environment", "lazy", {"step": 0.3})
    assert lazy_modules.tmplazy_imported is True
    assert type(world).__name__ == "World" and world.params.step == 0.3


class RegistersLazyInverse:
    """An in-process plugin naming an inverse model's factory as ``module:attribute``."""

    @hookimpl
    def chime_register(self, registry):
        registry.add("inverse_model", "lazy", "tmplazy_impl:World", params=StepParams, summary="A lazy model.")


def test_building_a_learner_imports_the_components_of_the_models_it_will_build(lazy_modules):
    # Its models come at its first hierarchy update; a plugin that cannot be imported must stop the run before it
    # starts, and the first update must not spend its time importing.
    from chime_core.experiment.compose import build_learner
    from chime_core.spec import validate_spec

    registry = load_registry(plugins={"lazyinverse": RegistersLazyInverse()})
    spec = validate_spec({"iterations": 10, "environment": {"type": "room", "preset": "paper"},
                          "inverse_model": {"type": "lazy"}, "evaluation": {"every": 0}}, registry)
    assert lazy_modules.tmplazy_imported is False
    learner = build_learner(spec, registry)
    assert lazy_modules.tmplazy_imported is True and learner.iteration == 0


def test_a_missing_requirement_fails_the_plugin_as_an_import_would_and_registers_none_of_it(lazy_modules):
    plugin = RegistersLazily("tmplazy_impl:World", requires=("libfoo_not_installed",), first=True)
    registry = load_registry(autoload=False, plugins={"lazy": plugin, "ok": Registers(("planner", "ok"))})
    assert [str(e) for e in registry.errors] == [
        "plugin 'lazy' failed to load: ModuleNotFoundError: No module named 'libfoo_not_installed'"
    ]
    assert registry.names("planner") == ["ok"] and registry.names("environment") == []  # 'eager' went too
    assert "lazy" not in registry.plugins
    assert lazy_modules.tmplazy_imported is False
    with pytest.raises(UnknownComponentError, match="note: plugin 'lazy' failed to load: ModuleNotFoundError"):
        registry.get("environment", "lazy")


def test_a_named_factory_in_a_module_that_does_not_exist_fails_the_plugin():
    registry = load_registry(autoload=False, plugins={"lazy": RegistersLazily("tmplazy_nowhere:World")})
    assert [str(e) for e in registry.errors] == [
        "plugin 'lazy' failed to load: ModuleNotFoundError: No module named 'tmplazy_nowhere'"
    ]


@pytest.mark.parametrize("target", ["tmplazy_impl", "tmplazy_impl:", ":World", "tmplazy impl:World"])
def test_a_malformed_factory_name_is_a_plugin_authors_mistake(target):
    with pytest.raises(PluginError, match=r"plugin 'lazy': environment 'lazy': factory .* must be "
                                          r"'package.module:attribute'"):
        load_registry(autoload=False, plugins={"lazy": RegistersLazily(target)})


def test_a_named_factory_missing_from_its_module_is_named_when_built(lazy_modules):
    registry = load_registry(autoload=False, plugins={"lazy": RegistersLazily("tmplazy_impl:Wrold")})
    with pytest.raises(PluginError, match="environment 'lazy' from plugin 'lazy': factory 'tmplazy_impl:Wrold': "
                                          "module 'tmplazy_impl' has no callable 'Wrold'"):
        registry.build("environment", "lazy")


def test_a_factory_that_is_neither_callable_nor_named_is_refused():
    with pytest.raises(PluginError, match="factory of planner 'x' must be callable or 'module:attribute', not int"):
        Registrar(Registry(), "p", None, None).add("planner", "x", 3)


_HEAVY = ("numpy", "scipy", "sklearn", "pymunk", "networkx", "matplotlib", "chime_core.engine.learner",
          "chime_plugins_sklearn.knn", "chime_plugins_pymunk.environment", "chime_planners.rrt",
          "chime_interest.sagg_riac", "chime_competence.knn_gain", "chime_arm.environment")


def test_loading_the_first_party_plugins_imports_no_implementation_and_no_heavy_library():
    code = ("import sys\nfrom chime_core.registry import load_registry\nregistry = load_registry()\n"
            f"print(len(registry.errors), *[m for m in {_HEAVY!r} if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["0"]


def test_first_party_summaries_are_the_first_lines_of_their_implementations_docstrings():
    """A named factory's summary is written at registration; it must say what the class itself says."""
    registry = load_registry()
    checked = 0
    for component in registry.components():
        first_party = component.distribution in ("chime-explore", "chime-arm", "chime-gymnasium")
        if first_party and isinstance(component.factory, LazyFactory):
            implementation = component.factory.resolve()
            assert component.summary == implementation.__doc__.strip().splitlines()[0], component.name
            checked += 1
    assert checked >= 8


def test_params_classes_moved_to_light_modules_are_still_importable_from_their_old_places():
    from chime_arm import environment as arm
    from chime_arm import params as arm_params

    from chime_competence import knn_gain
    from chime_competence import params as competence_params
    from chime_interest import params as interest_params
    from chime_interest import random_goals, sagg_riac
    from chime_planners import params as planner_params
    from chime_planners import rrt, straight_line
    from chime_plugins_sklearn import gp, knn
    from chime_plugins_sklearn import params as sklearn_params

    assert knn.KnnParams is sklearn_params.KnnParams and gp.GpParams is sklearn_params.GpParams
    assert rrt.RRTParams is planner_params.RRTParams
    assert straight_line.StraightLineParams is planner_params.StraightLineParams
    assert sagg_riac.SaggRiacParams is interest_params.SaggRiacParams
    assert random_goals.RandomGoalsParams is interest_params.RandomGoalsParams
    assert knn_gain.KnnGainParams is competence_params.KnnGainParams
    assert arm.ArmParams is arm_params.ArmParams


def test_package_exports_load_their_implementation_on_first_use():
    import chime_interest
    import chime_plugins_sklearn

    assert chime_plugins_sklearn.KnnInverseModel.__name__ == "KnnInverseModel"
    assert chime_interest.SaggRiac.__module__ == "chime_interest.sagg_riac"
    with pytest.raises(AttributeError, match="has no attribute 'SagRiac'"):
        chime_interest.SagRiac  # noqa: B018


def test_first_party_plugins_without_their_optional_libraries_fail_to_load_as_before():
    """pymunk and scikit-learn are optional (extras): without them the room and the sklearn plugin (knn with gp,
    as when the plugin module imported both) are reported missing when the plugins load, as an import was."""
    code = ("import sys\nsys.modules['pymunk'] = sys.modules['sklearn'] = None  # as if not installed\n"
            "from chime_core.registry import load_registry\nregistry = load_registry()\n"
            "for e in registry.errors: print(e)\n"
            "print(*registry.names('inverse_model'), *registry.names('environment'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert out.returncode == 0, out.stderr
    *errors, environments = out.stdout.splitlines()
    assert errors == [
        "plugin 'room' (from chime-explore) failed to load: ModuleNotFoundError: No module named 'pymunk'",
        "plugin 'sklearn' (from chime-explore) failed to load: ModuleNotFoundError: No module named 'sklearn'",
    ]
    assert "room" not in environments.split() and "arm" in environments.split()  # other plugins load as before
