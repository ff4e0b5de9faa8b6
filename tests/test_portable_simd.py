"""Importing chime_core pins numpy to its baseline SIMD loops and OpenBLAS to one set of kernels, so a seed runs
the same on any CPU."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest

from chime_core.portable_simd import BLAS_CORE, BLAS_VARIABLE, NATIVE_VARIABLE, NUMPY_VARIABLE, _probe, simd_mode

_DISPATCH = (
    "from chime_core.portable_simd import simd_mode, _probe\n"
    "print(simd_mode()); print(' '.join((_probe() or ([], False))[0]))\n"
)


def _python(code: str, **env: str) -> subprocess.CompletedProcess:
    clean = {k: v for k, v in os.environ.items() if k not in (NUMPY_VARIABLE, NATIVE_VARIABLE, BLAS_VARIABLE)}
    return subprocess.run([sys.executable, "-W", "always", "-c", code], capture_output=True, text=True,
                          env={**clean, **env}, timeout=120, check=False)


def _targets() -> list[str]:
    out = _python(_DISPATCH, **{NATIVE_VARIABLE: "1"})
    assert out.returncode == 0, out.stderr
    return out.stdout.splitlines()[1].split() if len(out.stdout.splitlines()) > 1 else []


def test_this_test_process_runs_numpys_baseline_loops():
    assert simd_mode() == "portable"  # conftest imports chime_core before numpy


def test_importing_chime_core_first_disables_every_dispatched_target():
    out = _python("import os, chime_core\nfrom chime_core.portable_simd import simd_mode\n"
                  f"print(simd_mode()); print(os.environ[{NUMPY_VARIABLE!r}])")
    assert out.returncode == 0, out.stderr
    mode, variable = out.stdout.splitlines()
    assert mode == "portable"
    assert variable.split() == _targets()


def test_opting_out_or_a_variable_already_set_is_respected():
    targets = _targets()
    if not targets:
        pytest.skip("this numpy build dispatches to no SIMD target")
    native = _python(f"import os, chime_core\nprint({NUMPY_VARIABLE!r} in os.environ)", **{NATIVE_VARIABLE: "1"})
    assert native.stdout.strip() == "False"
    own = _python("import os, chime_core\nprint(os.environ['NPY_DISABLE_CPU_FEATURES'])",
                  **{NUMPY_VARIABLE: targets[-1]})
    assert own.stdout.strip() == targets[-1]


def test_numpy_imported_first_is_named_in_a_warning():
    out = _python("import numpy, chime_core\nfrom chime_core.portable_simd import simd_mode\nprint(simd_mode())")
    assert out.returncode == 0, out.stderr
    if out.stdout.strip() == "portable":
        pytest.skip("this CPU runs no dispatched SIMD target: nothing to warn about")
    assert "numpy was imported before chime_core with CPU-specific SIMD loops" in out.stderr


_BLAS = ("import os, chime_core\nimport numpy, scipy.linalg\nfrom chime_core.portable_simd import blas_mode\n"
         f"print(os.environ.get({BLAS_VARIABLE!r}, '-')); print(blas_mode())")


def _haswell_cpu() -> bool:
    probe = _probe()
    return probe is not None and probe[1] and platform.machine().lower() in ("x86_64", "amd64")


def test_openblas_runs_the_pinned_kernels_where_the_cpu_has_them():
    """A Gaussian-process run took another path with OpenBLAS's SkylakeX kernels than with its Haswell ones on
    the same machine; the k-NN runs did not (docs/user-guide.md, Reproducibility)."""
    if not _haswell_cpu():
        pytest.skip("not an x86-64 CPU with AVX2 and FMA: OpenBLAS is left to choose")
    out = _python(_BLAS)
    assert out.returncode == 0, out.stderr
    variable, mode = out.stdout.splitlines()
    assert variable == BLAS_CORE
    if mode.startswith("openblas"):
        assert all(lib.endswith(BLAS_CORE) for lib in mode.split("; ")), mode


def test_a_chosen_openblas_core_or_opting_out_is_respected():
    if not _haswell_cpu():
        pytest.skip("not an x86-64 CPU with AVX2 and FMA: OpenBLAS is left to choose")
    own = _python(_BLAS, **{BLAS_VARIABLE: "Prescott"})
    assert own.stdout.splitlines()[0] == "Prescott"
    native = _python(_BLAS, **{NATIVE_VARIABLE: "1"})
    assert native.stdout.splitlines()[0] == "-"
