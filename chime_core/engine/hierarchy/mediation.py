"""Direct or indirect parent: does a deeper space screen off the shallower one below it?

The reward changes when an object reaches a spot, and the object moves when
the robot pushes it, so the robot's motion explains the reward about as well
as the object's, and parsimony, which prefers the space closest to the
primitives, picks the robot (docs/decisions/0013). k-NN gains cannot tell the
two apart; the rows can. If the robot acts on the reward only through the
object, then on the rows where the robot moved and the object did not, the
reward (almost) never changes, while it does change on a fair share of the
rows where the object moved: the object *screens off* the robot. That is the
add/remove question (does F still help once F' is there?) asked of the data
directly.

The outcome may have other direct parents (object 1 moves the reward too),
so the test compares rates and does not ask for zero: the outcome must
change at most ``SCREEN_RATIO`` times as often on the shallow-only rows as
on the deep rows. An object's motion does not screen off the robot's for the
other object (the robot pushes object 1 on rows where object 2 stays put), so
the test never turns a push model into one of an object pushing the other.
"""

from __future__ import annotations

import numpy as np

from chime_core.engine.dataset import Dataset

__all__ = ["SCREEN_RATIO", "screens_off"]

SCREEN_RATIO = 0.25  # outcome-change rate without the deep space / with it, at most
MIN_SHALLOW_ONLY = 50  # rows where only the shallow space changed, for a rate worth comparing
WINDOW = 5000  # the latest rows of D the rates are counted on


def screens_off(
    dataset: Dataset,
    outcome: str,
    shallow: tuple[str, tuple[int, ...] | None],
    deep: tuple[str, tuple[int, ...] | None],
    min_events: int,
    window: int = WINDOW,
) -> bool:
    """Does ``deep`` screen off ``shallow`` from ``outcome`` over the last ``window`` rows?

    True when the outcome changed on at least ``min_events`` rows where
    ``deep`` changed, and changes at most ``SCREEN_RATIO`` times as often on
    the (≥ ``MIN_SHALLOW_ONLY``) rows where ``shallow`` changed and ``deep``
    did not.
    """
    rows = np.arange(max(0, len(dataset) - window), len(dataset))
    y = dataset.changed(outcome, rows)
    a = dataset.changed(shallow[0], rows, shallow[1])
    b = dataset.changed(deep[0], rows, deep[1])
    only_a = a & ~b
    events_b = int((y & b).sum())
    if events_b < min_events or only_a.sum() < MIN_SHALLOW_ONLY:
        return False
    rate_b = events_b / b.sum()
    rate_only_a = (y & only_a).sum() / only_a.sum()
    return bool(rate_only_a <= SCREEN_RATIO * rate_b)
