"""One writer per run folder: a second ``chime run`` or ``chime resume`` on a folder being written is refused."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from chime_core.cli import main
from chime_core.experiment.folder_lock import FolderBusyError, hold_folder, lock_path

SPEC = """\
name: tiny
seed: 1
iterations: 30
environment: {type: room, preset: plain}
evaluation: {every: 0}
"""

HOLDER = """
import sys, time
from pathlib import Path
from chime_core.experiment.folder_lock import hold_folder
with hold_folder(Path(sys.argv[1]), "chime run"):
    print("held", flush=True)
    time.sleep(60)
"""


def _hold_elsewhere(folder: Path) -> subprocess.Popen:
    """Another process holding ``folder``'s lock, as a running ``chime run`` does."""
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(folder)], stdout=subprocess.PIPE, text=True)
    assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
    return holder


def test_a_second_writer_is_refused_with_the_holder_named_and_a_dead_holders_lock_is_taken_over(
        tmp_path, room_registry, capsys):
    (tmp_path / "s.yaml").write_text(SPEC)
    run = tmp_path / "run"
    holder = _hold_elsewhere(run)
    try:
        code = main(["run", str(tmp_path / "s.yaml"), "-o", str(run), "--no-progress"],
                    registry_factory=lambda: room_registry)
        err = capsys.readouterr().err
        assert code == 2, err
        assert f"is being written by chime run (pid {holder.pid} on " in err
        assert not (run / "spec.json").exists()  # nothing was written by the refused writer
        assert main(["resume", str(run), "--no-progress"], registry_factory=lambda: room_registry) == 2
        assert "is being written by chime run" in capsys.readouterr().err
    finally:
        os.kill(holder.pid, signal.SIGKILL)  # the holder dies without releasing anything
        holder.wait()
    assert main(["run", str(tmp_path / "s.yaml"), "-o", str(run), "--no-progress"],
                registry_factory=lambda: room_registry) == 0
    assert (run / "summary.json").exists()
    assert not any(p.name.startswith(".") for p in run.iterdir())  # the lock is never part of the run folder
    assert lock_path(run).parent == run.parent


def test_the_lock_is_exclusive_and_released_after_the_block(tmp_path):
    folder = tmp_path / "f"
    holder = _hold_elsewhere(folder)
    try:
        started = time.perf_counter()
        with pytest.raises(FolderBusyError, match=r"f is being written by chime run \(pid"), \
                hold_folder(folder, "chime resume"):
            pass
        assert time.perf_counter() - started < 5  # refused at once, not after a wait
    finally:
        holder.kill()
        holder.wait()
    with hold_folder(folder, "chime resume"):  # the dead holder's lock is taken over
        with pytest.raises(FolderBusyError, match=r"being written by chime resume \(pid"), hold_folder(folder, "x"):
            pass
    with hold_folder(folder, "chime run"):  # released after the block
        pass
