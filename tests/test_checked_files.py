"""Checkpoints and kept learners are checked before they are unpickled: damage is refused, never used."""

import pytest

from chime_core.cli import main
from chime_core.experiment.checked_file import DamagedFileError, frame, unframe
from chime_core.experiment.run_folder import RunFolder

SPEC = """\
name: tiny
seed: 2
iterations: 120
checkpoint_every: 50
environment: {type: room, preset: plain}
evaluation: {every: 0}
"""


def test_a_frame_refuses_every_kind_of_damage():
    data = frame(b"payload" * 100, "checkpoint", 6)
    assert unframe(data, "checkpoint", 6, "f", "redo") == b"payload" * 100
    flipped = bytearray(data)
    flipped[-10] ^= 0x01
    cases = {
        "damaged (its checksum does not match": bytes(flipped),
        "cut short or extended (690 bytes where its header says 700)": data[:-10],
        "not a checkpoint file of this version of CHIME": b"\x80\x04junk",
        "a learner file, not a checkpoint file": frame(b"x", "learner", 6),
        "written by another version of CHIME (format 5, this version reads format 6)": frame(b"x", "checkpoint", 5),
    }
    for message, bad in cases.items():
        with pytest.raises(DamagedFileError, match=r"^f: ") as caught:
            unframe(bad, "checkpoint", 6, "f", "redo")
        assert message in str(caught.value) and str(caught.value).endswith("; redo")


def _killed_run(tmp_path, room_registry, monkeypatch):
    """A run stopped after its checkpoint at iteration 100, as a kill would leave it."""
    import chime_core.experiment.runner as runner

    (tmp_path / "s.yaml").write_text(SPEC)
    real = runner.checkpoint_and_reload

    def stop_after(*args, **kwargs):
        real(*args, **kwargs)
        if args[1].iteration >= 100:
            raise RuntimeError("stopped here")

    monkeypatch.setattr(runner, "checkpoint_and_reload", stop_after)
    assert main(["run", str(tmp_path / "s.yaml"), "-o", str(tmp_path / "run"), "--no-progress"],
                registry_factory=lambda: room_registry) != 0
    monkeypatch.setattr(runner, "checkpoint_and_reload", real)
    return RunFolder(tmp_path / "run")


@pytest.mark.parametrize("offset", [200, -300, -40])
def test_a_flipped_byte_in_a_checkpoint_is_refused_with_exit_2(tmp_path, room_registry, monkeypatch, capsys, offset):
    folder = _killed_run(tmp_path, room_registry, monkeypatch)
    data = bytearray(folder.checkpoint.read_bytes())
    data[offset] ^= 0x10
    folder.checkpoint.write_bytes(bytes(data))
    assert main(["resume", str(folder.path), "--no-progress"], registry_factory=lambda: room_registry) == 2
    err = capsys.readouterr().err
    assert "checkpoint.pkl: damaged (its checksum does not match its contents)" in err
    assert "delete it and `chime resume` starts the run again from the beginning" in err
    assert not folder.is_finished


def test_a_damaged_learner_file_is_refused_by_retest_with_exit_2(tmp_path, room_registry, capsys):
    (tmp_path / "s.yaml").write_text(SPEC)
    assert main(["run", str(tmp_path / "s.yaml"), "-o", str(tmp_path / "run"), "--no-progress"],
                registry_factory=lambda: room_registry) == 0
    folder = RunFolder(tmp_path / "run")
    data = bytearray(folder.learner.read_bytes())
    data[len(data) // 2] ^= 0xFF
    folder.learner.write_bytes(bytes(data))
    capsys.readouterr()
    assert main(["retest", str(folder.path), "--name", "again"], registry_factory=lambda: room_registry) == 2
    assert "learner.pkl: damaged (its checksum does not match its contents)" in capsys.readouterr().err


def test_resume_refuses_a_damaged_record_it_would_keep(tmp_path, room_registry, monkeypatch, capsys):
    folder = _killed_run(tmp_path, room_registry, monkeypatch)
    lines = folder.metrics.read_text().splitlines(keepends=True)
    lines[2] = "garbage that is not JSON\n"  # inside what the checkpoint keeps
    folder.metrics.write_text("".join(lines))
    assert main(["resume", str(folder.path), "--no-progress"], registry_factory=lambda: room_registry) == 2
    err = capsys.readouterr().err
    assert f"{folder.metrics}:3: not a JSON record" in err and "cannot be resumed exactly" in err
    assert not folder.is_finished
