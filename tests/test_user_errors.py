"""What a user can fix is a user error (exit 2) that names the path or the problem, never a traceback."""

import pytest

from chime_core.cli import main


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_a_spec_nested_thousands_deep_is_a_user_error(tmp_path, fake_registry, capsys, suffix):
    if suffix == ".yaml":
        text = "iterations: 10\nenvironment: {type: line}\na: " + "{b: " * 3000 + "1" + "}" * 3000 + "\n"
    else:
        text = '{"iterations": 10, "a": ' + '{"b": ' * 3000 + "1" + "}" * 3000 + "}"
    (tmp_path / f"deep{suffix}").write_text(text)
    assert main(["validate", str(tmp_path / f"deep{suffix}")], registry_factory=lambda: fake_registry) == 2
    assert "nested too deeply to be a spec" in capsys.readouterr().err


def test_a_spec_nested_past_the_limit_is_refused_with_the_depth(tmp_path, fake_registry, capsys):
    (tmp_path / "deep.yaml").write_text("iterations: 10\nenvironment: {type: line}\na: " + "{b: " * 40 + "1"
                                        + "}" * 40 + "\n")
    assert main(["validate", str(tmp_path / "deep.yaml")], registry_factory=lambda: fake_registry) == 2
    assert "deep.yaml: nested more than 32 levels deep" in capsys.readouterr().err


def test_a_run_into_a_file_or_under_one_is_a_user_error(tmp_path, room_registry, capsys):
    spec = tmp_path / "s.yaml"
    spec.write_text("iterations: 10\nenvironment: {type: room, preset: plain}\nevaluation: {every: 0}\n")
    (tmp_path / "taken").write_text("not a folder")
    assert main(["run", str(spec), "-o", str(tmp_path / "taken"), "--no-progress"],
                registry_factory=lambda: room_registry) == 2
    assert "taken is a file, not a folder" in capsys.readouterr().err
    assert main(["schema", "-o", str(tmp_path / "taken" / "schema.json")], registry_factory=lambda: room_registry) == 2
    err = capsys.readouterr().err
    assert "chime: error:" in err and "internal error" not in err
