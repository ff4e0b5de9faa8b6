"""What every check of the conformance kit shares: failing with a message, guarded calls, value checks.

Every failure is an :class:`AssertionError` whose message starts with the
check's name (``check_planner: ...``), so a plugin author's test runner
shows which contract point broke. The checks never use ``assert``
statements: they must also work under ``python -O``.
"""

from __future__ import annotations

import pickle
from collections.abc import Callable
from typing import NoReturn, ParamSpec, TypeVar, cast

import numpy as np
from numpy.typing import ArrayLike

P = ParamSpec("P")
R = TypeVar("R")
T = TypeVar("T")

# Appended to a failure whose exception mentions a read-only array: the kit's inputs cannot be written to.
READONLY_HINT = " (the kit passes read-only arrays: a component must not modify its inputs in place)"


def fail(check: str, message: str) -> NoReturn:
    """Raise the kit's failure: an AssertionError whose message starts with the check's name."""
    raise AssertionError(f"{check}: {message}")


def require(condition: object, check: str, message: str) -> None:
    """Fail with ``message`` unless ``condition`` is true."""
    if not condition:
        fail(check, message)


def fmt(value: object) -> str:
    """A short rendering of an array for messages."""
    return np.array2string(np.asarray(value, dtype=float), precision=4, separator=", ", threshold=8)


def call(check: str, what: str, fn: Callable[P, R], /, *args: P.args, **kwargs: P.kwargs) -> R:
    """Call ``fn``; an unexpected exception becomes an AssertionError naming the call."""
    try:
        return fn(*args, **kwargs)
    except Exception as exc:  # any failure of the component is a contract failure
        hint = ""
        if "read-only" in str(exc):
            hint = READONLY_HINT
        raise AssertionError(f"{check}: {what} raised {type(exc).__name__}: {exc}{hint}") from exc


def readonly(value: ArrayLike) -> np.ndarray:
    """A float64 copy the component cannot write to (inputs belong to the caller)."""
    arr = np.array(value, dtype=float)
    arr.setflags(write=False)
    return arr


def roundtrip(check: str, what: str, obj: T) -> T:
    """``pickle`` round trip; checkpoints and process pools depend on it."""
    try:
        return cast(T, pickle.loads(pickle.dumps(obj)))
    except Exception as exc:
        raise AssertionError(
            f"{check}: pickle round trip of {what} failed with {type(exc).__name__}: {exc} "
            "(components must pickle for checkpoints and worker processes: keep callbacks module-level, "
            "no open files or lambdas in attributes)"
        ) from exc


def check_vector(check: str, what: str, value: object, shape: tuple[int, ...], float64: bool = False) -> np.ndarray:
    """``value`` is a finite floating ndarray of ``shape``."""
    if not isinstance(value, np.ndarray):
        fail(check, f"{what} returned {type(value).__name__}, expected a numpy array")
    require(value.shape == shape, check, f"{what} returned shape {value.shape}, expected {shape}")
    if float64:
        require(value.dtype == np.float64, check, f"{what} returned dtype {value.dtype}, expected float64")
    else:
        require(
            np.issubdtype(value.dtype, np.floating), check, f"{what} returned dtype {value.dtype}, expected floats"
        )
    bad = ~np.isfinite(value)
    require(not bad.any(), check, f"{what} returned non-finite values at {np.argwhere(bad).tolist()[:5]}")
    return value


def check_scalar(check: str, what: str, value: object, low: float, high: float) -> float:
    """``value`` is a real scalar inside ``[low, high]``."""
    # np.ndim answers for any object (0 for a non-array); its stub only names array-likes.
    if not (
        np.ndim(cast(ArrayLike, value)) == 0
        and isinstance(value, (int, float, np.integer, np.floating))
        and not isinstance(value, bool)
    ):
        fail(check, f"{what} returned {type(value).__name__} {value!r}, expected a float")
    v = float(value)
    require(np.isfinite(v), check, f"{what} returned {v}, expected a finite float")
    require(low <= v <= high, check, f"{what} returned {v:.6g}, outside [{low:g}, {high:g}]")
    return v
