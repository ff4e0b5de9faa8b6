"""One floating-point code path on every CPU, so a seed gives the same run on any machine.

numpy picks, at import, the fastest SIMD loops the CPU offers (AVX2,
AVX-512, ...). Transcendental functions and some reductions then round
differently in the last bit from one CPU to another, and a learner is
chaotic in them: seed 28 of the paper room ran the same for 1,500 iterations
on one machine with AVX-512 on and off only until the first differing push,
then had 24 against 20 hierarchy changes. Results published with CHIME must
come out again on the reader's machine.

So, unless ``CHIME_NATIVE_SIMD=1`` is set or ``NPY_DISABLE_CPU_FEATURES``
already is, importing :mod:`chime_core` first asks a child interpreter which
SIMD targets this numpy build dispatches to, and disables them all through
``NPY_DISABLE_CPU_FEATURES`` before numpy is imported here. Only numpy's
baseline loops run then; on the paper room that cost nothing measurable
(14.3 s against 15.1 s of CPU for 1,500 iterations). Child processes (a
process pool, Dask's local workers) inherit the variable. The same versions of
numpy, scipy and pymunk are still needed for identical runs.

If numpy was imported before :mod:`chime_core` with SIMD dispatch on, it is
too late for this process; :func:`simd_mode` says so, and the run records it.
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings

__all__ = ["NATIVE_VARIABLE", "NUMPY_VARIABLE", "pin_numpy_simd", "simd_mode"]

NATIVE_VARIABLE = "CHIME_NATIVE_SIMD"  # "1": leave numpy's CPU dispatch alone (faster elsewhere, not portable)
NUMPY_VARIABLE = "NPY_DISABLE_CPU_FEATURES"

_PROBE = (
    "try:\n"
    "    from numpy._core._multiarray_umath import __cpu_dispatch__ as d\n"
    "except ImportError:\n"
    "    from numpy.core._multiarray_umath import __cpu_dispatch__ as d\n"
    "print(' '.join(d))\n"
)


def _dispatch_targets() -> list[str] | None:
    """The SIMD targets numpy dispatches to on this build (from a child interpreter), or None."""
    env = {k: v for k, v in os.environ.items() if k != NUMPY_VARIABLE}
    try:
        out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, env=env, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.split() if out.returncode == 0 else None


def pin_numpy_simd() -> None:
    """Disable numpy's CPU-specific loops for this process and its children, if numpy is not loaded yet."""
    if os.environ.get(NATIVE_VARIABLE) == "1" or NUMPY_VARIABLE in os.environ:
        return
    if "numpy" in sys.modules:
        mode = simd_mode()
        if mode.startswith("native"):
            warnings.warn(
                f"numpy was imported before chime_core with CPU-specific SIMD loops ({mode}); runs in this "
                "process are identical only on machines with the same CPU features. Import chime_core first, or set "
                f"{NATIVE_VARIABLE}=1 to accept it (docs/user-guide.md, Reproducibility).",
                stacklevel=3,
            )
        return
    targets = _dispatch_targets()
    if targets is not None:
        os.environ[NUMPY_VARIABLE] = " ".join(targets)


def simd_mode() -> str:
    """``'portable'`` (baseline loops only), or ``'native: <targets in use>'``; imports numpy."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # numpy 1.x
        from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    active = [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]
    return f"native: {' '.join(active)}" if active else "portable"
