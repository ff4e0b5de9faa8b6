"""Pool workers die with the ablation that started them: none is left writing run folders after a SIGKILL."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

BASE = """\
name: long
iterations: 20000
checkpoint_every: 0
keep_learner: false
environment: {type: room, preset: plain}
evaluation: {every: 0}
"""

ABLATION = """\
name: orphans
base: base.yaml
seeds: {count: 2, root: 3}
variants:
  chime: []
"""


def _holders(folder: Path) -> list[int]:
    """The pids holding the run folders' locks (see ``folder_lock``)."""
    pids = []
    for path in folder.rglob(".*.holder.json"):
        try:
            pids.append(int(json.loads(path.read_text())["pid"]))
        except (OSError, ValueError, KeyError):
            continue
    return pids


def _gone(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/status") as status:
            return "zombie" in status.read()
    except FileNotFoundError:
        return True


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc to see the workers")
def test_killing_the_ablation_alone_ends_its_workers(tmp_path):
    (tmp_path / "base.yaml").write_text(BASE)
    (tmp_path / "ablation.yaml").write_text(ABLATION)
    parent = subprocess.Popen(
        [sys.executable, "-m", "chime_core.cli", "ablate", "ablation.yaml", "-o", "abl", "--workers", "2",
         "--no-progress"], cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        env={**os.environ, "PYTHONPATH": str(REPO)})
    deadline = time.monotonic() + 60
    workers: list[int] = []
    try:
        while len(workers) < 2:
            assert parent.poll() is None, "the ablation ended before its workers could be seen"
            assert time.monotonic() < deadline, "no two workers within 60 s"
            time.sleep(0.05)
            workers = [pid for pid in _holders(tmp_path / "abl") if pid != parent.pid]
    finally:
        parent.send_signal(signal.SIGKILL)  # the parent alone, not its process group
        parent.wait()
    deadline = time.monotonic() + 15
    while not all(_gone(pid) for pid in workers):
        assert time.monotonic() < deadline, f"workers {workers} outlived their ablation"
        time.sleep(0.1)
