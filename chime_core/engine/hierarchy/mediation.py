"""Direct or indirect parent: does a deeper space screen off the shallower one below it?

When an outcome changes as a space further from the primitives changes, and
that space changes as a shallower space below it moves it, the shallower
space's motion explains the outcome about as well as the deeper one's, and
parsimony, which prefers the space closest to the primitives, picks the
shallower (docs/decisions/0013). k-NN gains cannot tell the two apart; the
rows can. If the shallower space acts on the outcome only through the deeper
one, then on the rows where the shallower moved and the deeper did not, the
outcome (almost) never changes, while it does change on a fair share of the
rows where the deeper moved: the deeper space *screens off* the shallower.
That is the add/remove question (does F still help once F' is there?) asked
of the data directly. E.g. in the room of the paper, the robot pushes an
object onto a spot and the reward changes: the object screens off the robot.

The outcome may have other direct parents, so the test compares rates and
does not ask for zero: the outcome must change at most ``SCREEN_RATIO``
times as often on the shallow-only rows as on the deep rows. When the
shallower space moves the outcome directly, another space it also moves does
not screen it off (the outcome changes on rows where that other space stays
put), so the test never makes one of two spaces moved by the same policy the
parent of the other.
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
