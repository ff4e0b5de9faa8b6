"""The layering the code relies on: the engine runs on what it is handed, and core never imports a plugin."""

import ast
from pathlib import Path

import pytest

CORE = Path(__file__).resolve().parent.parent / "chime_core"
PLUGINS = ("chime_plugins_pymunk", "chime_plugins_sklearn", "chime_planners", "chime_interest", "chime_competence",
           "chime_arm")


def _imports(path: Path) -> set[str]:
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return found


def _modules(folder: Path) -> list[Path]:
    return sorted(folder.rglob("*.py"))


@pytest.mark.parametrize("path", _modules(CORE / "engine"), ids=lambda p: str(p.relative_to(CORE)))
def test_the_engine_imports_no_spec_registry_or_tooling(path):
    """The composition root (``experiment.compose``) builds the components; the engine never reads a spec."""
    forbidden = ("chime_core.spec", "chime_core.registry", "chime_core.experiment", "chime_core.report",
                 "chime_core.cli", "chime_core.testing")
    bad = sorted(m for m in _imports(path) if m.startswith(forbidden))
    assert not bad, f"{path.relative_to(CORE)} imports {bad}"


@pytest.mark.parametrize("path", _modules(CORE), ids=lambda p: str(p.relative_to(CORE)))
def test_core_imports_no_plugin(path):
    """Every concrete component comes through the ``chime`` entry points, first-party ones included."""
    bad = sorted(m for m in _imports(path) if m.split(".")[0] in PLUGINS)
    assert not bad, f"{path.relative_to(CORE)} imports {bad}"
