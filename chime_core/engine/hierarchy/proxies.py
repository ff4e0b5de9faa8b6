"""Verdicts on what a policy space stands for: a restatement of a simpler one, or its direct parent.

Spaces derived from the same motion explain an outcome about equally well: an
observable that, where the outcome changes, changes as an affine function of a
space closer to the primitives carries nothing that space does not (e.g. in the
room of the paper, another object's offset from the robot changes by exactly
minus the robot's motion while that object rests). Such a *proxy* must not stand
in for the space it restates (:func:`is_proxy`). Conversely a space further from
the primitives may be the *direct* parent of the outcome while a space below it,
which moves it, predicts the outcome about as well: the deeper space screens the
shallower off (:meth:`ProxyJudge.is_direct_over`, :mod:`.mediation`).
"""

from __future__ import annotations

import numpy as np

from chime_core.engine.config import HierarchyConfig
from chime_core.engine.dataset import Dataset
from chime_core.engine.hierarchy.dataset_memo import DatasetMemo
from chime_core.engine.hierarchy.mediation import screens_off
from chime_core.engine.hierarchy.structure import Hierarchy
from chime_core.engine.model import ModelStructure, model_arrays, model_rows

__all__ = ["ProxyJudge", "is_proxy"]

PROXY_WINDOW = 2000  # the latest rows where the outcome changed that the restatement is fitted on
MIN_PROXY_ROWS = 20  # such rows below which no feature counts as a proxy
PROXY_FITS = 3  # fit, keep the better half, fit again: rounds of the robust affine fit
KEPT_QUANTILE = 0.5  # each round keeps the rows whose residual is at most this quantile
EXACT_RESIDUAL = 0.05  # a residual within this share of the feature's typical change is an exact fit ...
EXACT_SHARE = 0.6  # ... and a restatement fits exactly on at least this share of the rows
DIRECT_EVENTS_DIVISOR = 2  # a direct parent needs min_events / this many outcome changes on its rows


def is_proxy(policy: ModelStructure, other: ModelStructure, dataset: Dataset) -> bool:
    """Does ``policy``'s feature merely restate ``other``'s where the outcome moves?

    On the rows where the outcome changed, a restatement is an affine
    function of the other feature on most rows (residual within
    ``EXACT_RESIDUAL`` of its typical change on at least ``EXACT_SHARE`` of
    them; the rest are jumps, rows where something else moved it): it
    restates the shallower space and must not stand in for it.
    A true parent is not a restatement: it moves on only some of the rows
    where the space that acts on it moves, so no affine fit holds on most.
    """
    layout = dataset.layout
    if layout.is_primitive(policy.policy):
        return False
    rows = model_rows(other, dataset)  # primitive rows, or all rows
    moved = dataset.changed(policy.outcome, rows)
    rows = rows[moved][-PROXY_WINDOW:]
    if len(rows) < MIN_PROXY_ROWS:
        return False
    y = model_arrays(policy, dataset, rows)[0]
    x = np.column_stack([model_arrays(other, dataset, rows)[0], np.ones(len(rows))])
    keep = np.ones(len(rows), dtype=bool)
    for _ in range(PROXY_FITS):  # jumps do not bend the fit
        coef, *_ = np.linalg.lstsq(x[keep], y[keep], rcond=None)
        residual = np.linalg.norm(y - x @ coef, axis=1)
        keep = residual <= np.quantile(residual, KEPT_QUANTILE)
    scale = float(np.median(np.linalg.norm(y - y.mean(axis=0), axis=1)))
    # a restatement fits (almost) exactly on most rows; a space acted on (moved on some rows only) on few
    return bool(scale > 0 and (residual <= EXACT_RESIDUAL * scale).mean() >= EXACT_SHARE)


class ProxyJudge:
    """Proxy and direct-parent verdicts on D, the screening-off ones kept while D keeps its length."""

    def __init__(self, config: HierarchyConfig, memo: DatasetMemo) -> None:
        self.config = config
        self.memo = memo

    def is_direct_over(self, deep: ModelStructure, shallow: ModelStructure, dataset: Dataset,
                       hierarchy: Hierarchy) -> bool:
        """Is ``deep``'s policy the direct parent where ``shallow``'s, below it, is an indirect one?

        The space the outcome responds to, not the space that moves it: the
        deeper policy screens off the shallower (see :mod:`.mediation`).
        """
        if deep.policy == shallow.policy or shallow.policy not in hierarchy.below(deep.policy):
            return False
        verdicts = self.memo.direct_over(dataset)
        key = (deep.outcome, deep.policy, deep.policy_dims, shallow.policy, shallow.policy_dims)
        if key not in verdicts:
            # An observable that mirrors the outcome (an affine copy of it) screens everything off too,
            # since it changes exactly when the outcome does; a parent is not an affine copy of its child.
            verdicts[key] = screens_off(
                dataset, deep.outcome, (shallow.policy, shallow.policy_dims), (deep.policy, deep.policy_dims),
                max(1, self.config.statistics.min_events // DIRECT_EVENTS_DIVISOR),
            ) and not is_proxy(deep, deep.with_policy(deep.outcome), dataset)
        return verdicts[key]

    def proxy_source(self, structure: ModelStructure, dataset: Dataset, hierarchy: Hierarchy) -> ModelStructure | None:
        """``structure`` acting through the space its policy restates, if it restates one.

        Walks down the models below the policy (its model's policy, that one's policy, …) and returns
        the structure with the first ancestor its feature is a proxy of, contexts unchanged.
        """
        seen, space = {structure.outcome}, structure.policy
        while space in hierarchy.models and space not in seen:
            seen.add(space)
            below = hierarchy.models[space].structure
            candidate = structure.with_policy(below.policy, below.policy_dims)
            # a parent moved along with the space below it fits affine on those rows, yet is the direct parent
            if (below.policy != structure.outcome and is_proxy(structure, candidate, dataset)
                    and not self.is_direct_over(structure, candidate, dataset, hierarchy)):
                return candidate
            space = below.policy
        return None
