"""An ablation on a real Dask cluster (a scheduler and two worker processes on the loopback) survives a
worker killed with SIGKILL mid-run: every run finishes once, with the results of a local run."""

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from chime_core.cli import main
from chime_core.experiment.run_folder import AblationFolder

pytest.importorskip("distributed")
DASK = shutil.which("dask", path=str(Path(sys.executable).parent))
REPO = Path(__file__).resolve().parent.parent

BASE = """\
name: cluster
iterations: 400
checkpoint_every: 100
keep_learner: false
environment: {type: room, preset: plain}
learner:
  hierarchy: {every: 20}
evaluation: {every: 0}
"""

ABLATION = """\
name: cluster
base: base.yaml
seeds: {count: 2, root: 5}
variants:
  chime: []
"""


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def _lines(path: Path) -> int:
    return path.read_text().count("\n") if path.exists() else 0


@pytest.mark.slow
@pytest.mark.skipif(DASK is None, reason="the dask command is not installed")
def test_an_ablation_on_a_cluster_survives_a_killed_worker(tmp_path, room_registry):
    (tmp_path / "base.yaml").write_text(BASE)
    (tmp_path / "ablation.yaml").write_text(ABLATION)
    address = f"tcp://127.0.0.1:{_free_port()}"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env, "cwd": tmp_path}
    processes = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1],
                                   "--no-dashboard"], **quiet)]
    try:
        workers = [subprocess.Popen([DASK, "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                                     "--host", "127.0.0.1"], **quiet) for _ in range(2)]
        processes += workers
        from distributed import Client

        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=60)
        ablation = subprocess.Popen([sys.executable, "-m", "chime_core.cli", "ablate", "ablation.yaml", "-o", "dask",
                                     "--executor", "dask", "--scheduler", address, "--no-progress"], **quiet)
        processes.append(ablation)
        runs = [AblationFolder(tmp_path / "dask").run("chime", i) for i in (0, 1)]
        deadline = time.monotonic() + 120
        while not any(_lines(run.metrics) >= 15 for run in runs):  # past the checkpoint at 100
            assert ablation.poll() is None, "the ablation ended before a worker could be killed"
            assert time.monotonic() < deadline, "no run got going within 120 s"
            time.sleep(0.05)
        os.kill(workers[0].pid, signal.SIGKILL)
        assert ablation.wait(timeout=300) == 0
    finally:
        for process in reversed(processes):
            process.kill()
            process.wait()

    assert main(["ablate", str(tmp_path / "ablation.yaml"), "-o", str(tmp_path / "local"), "--executor", "serial",
                 "--no-progress"], registry_factory=lambda: room_registry) == 0
    for index, run in enumerate(runs):
        local = AblationFolder(tmp_path / "local").run("chime", index)
        assert run.summary.exists()
        assert run.events.read_bytes() == local.events.read_bytes()
        ours, theirs = np.load(run.dataset), np.load(local.dataset)
        for key in theirs:
            np.testing.assert_array_equal(ours[key], theirs[key], err_msg=f"run {index}: {key}")
        iterations = [line.split(",")[0] for line in run.metrics.read_text().splitlines()]
        assert len(iterations) == len(set(iterations)) == _lines(local.metrics)  # no record written twice
