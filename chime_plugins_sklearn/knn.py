"""The k-nearest-neighbour inverse model (``inverse_model: knn``).

The non-parametric model of SAGG-RIAC (Baranes & Oudeyer 2013) and of
explauto's ``nearest_neighbor`` / ``lwlr`` models, made incremental:

* inverse ``L_M(goal, context)``: the nearest stored example in the joint
  space ``[outcome, context_weight · context]``. In ``nearest`` mode its
  policy is returned as is (policies are never averaged: for a redundant
  map, the mean of two good policies can be a bad one). In
  ``local_linear`` mode the forward map is linearised over the k examples
  nearest to that example in ``[policy, context_weight · context]`` (LWLR)
  and solved for the policy that reaches the goal *in the query context*
  by ridge least squares, clipped to the neighbours' policy range ± a
  margin — one Jacobian step from the nearest example, as in SAGG-RIAC.
* forward ``(policy, context) → outcome``: inverse-distance weighted mean of
  the ``forward_k`` nearest examples, or LWLR at the query in
  ``local_linear`` mode, vectorised over batches (random-shooting MPC);
  ``forward_spread`` adds how much those neighbours disagree.

``source_context`` is always the context of the nearest example, the
evidence the answer rests on; the engine compares it with the current
context to decide whether to reach that context first (context planning).

Data live in doubling buffers; two exact incremental KD-tree indices (one
per joint space, built lazily on first use) keep predict + add flat in n.
A tiny jitter on the indexed keys breaks exact ties (objects at rest) so
tied points do not all share one neighbour list.

A goal is usually pursued over several attempts, each adding one example.
So the indices remember their last single answers and bring them up to date
from the rows added since, and the local fit around an example is kept while
its neighbours stay the same (the stored rows never change): the answers are
those of a fresh search and fit, to the bit, at a fraction of the cost. Both
need jittered keys: with exact ties, which tied point comes first is the
search's choice, so ``jitter: 0`` searches every time.
"""

from __future__ import annotations

import pickle
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from chime_core.interfaces import InverseModel, Prediction
from chime_plugins_sklearn._arrays import as_rows, as_vector, check_dims, check_rng
from chime_plugins_sklearn._growable import GrowableRows
from chime_plugins_sklearn._index import IncrementalKnnIndex
from chime_plugins_sklearn._local_linear import (
    kernel_weights,
    kernel_weights_one,
    local_linear_fit,
    local_linear_fit_one,
    policy_step,
    regularised_normal,
)
from chime_plugins_sklearn.params import KnnParams  # re-exported from the light module

__all__ = ["KnnInverseModel", "KnnParams"]

_NO_DATA = "the {kind} model holds no example yet: add (policy, outcome, context) data before calling {call}()"
_FITS_KEPT = 32  # local fits remembered (the anchors of the most recent inverse predictions)
_SKIP_WIDENING = 8  # a look-up that passes over examples asks this many times as many, again if need be


class KnnInverseModel(InverseModel):
    """Incremental k-NN / local-linear inverse and forward model."""

    def __init__(
        self,
        params: KnnParams | None = None,
        *,
        policy_dim: int,
        outcome_dim: int,
        context_dim: int = 0,
        rng: np.random.Generator,
    ):
        self.params = params or KnnParams()
        self.policy_dim, self.outcome_dim, self.context_dim = check_dims(policy_dim, outcome_dim, context_dim)
        self._rng = check_rng(rng)
        self._policies = GrowableRows(self.policy_dim)
        self._outcomes = GrowableRows(self.outcome_dim)
        self._contexts = GrowableRows(self.context_dim)
        recall = self.params.jitter > 0.0  # remembered answers differ from searches on exact ties only
        self._inverse_index = IncrementalKnnIndex(self.outcome_dim + self.context_dim, recall=recall)
        self._forward_index = IncrementalKnnIndex(self.policy_dim + self.context_dim, recall=recall)
        self._fits: OrderedDict[int, _LocalFit] = OrderedDict()  # by anchor example, most recent last
        self._held_scale: np.ndarray | None = None  # per context column in inverse keys, in a copy of holding()
        self._answers_with_changes = False  # in a copy of holding(changes=True): unchanged examples passed over
        self._end_columns: np.ndarray | None = None  # in such a copy: the own-value columns its keys add to changes
        self._corrects_within: float | None = None  # ... and how near an example must be to be corrected to here
        self._forward_mode: str | None = None  # in a copy of interpolating(): the forward's mode (else params.mode)

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_fits"] = OrderedDict()  # remembered fits are not pickled: a copy fits afresh, same answers
        return state

    def __setstate__(self, state: dict) -> None:
        state.setdefault("_fits", OrderedDict())  # a model pickled before fits were remembered
        state.setdefault("_held_scale", None)  # ... or before holding() existed
        state.setdefault("_answers_with_changes", False)
        state.setdefault("_end_columns", None)
        state.setdefault("_corrects_within", None)
        state.setdefault("_forward_mode", None)  # ... or before interpolating() existed
        self.__dict__.update(state)

    # -- data -----------------------------------------------------------------

    @property
    def n_samples(self) -> int:
        return len(self._policies)

    @property
    def policies(self) -> np.ndarray:
        """Stored policies ``(n, p)`` (a read-only view)."""
        return _read_only(self._policies.data)

    @property
    def outcomes(self) -> np.ndarray:
        """Stored outcomes ``(n, o)`` (a read-only view)."""
        return _read_only(self._outcomes.data)

    @property
    def contexts(self) -> np.ndarray:
        """Stored contexts ``(n, c)`` (a read-only view)."""
        return _read_only(self._contexts.data)

    def add(self, policies: np.ndarray, outcomes: np.ndarray, contexts: np.ndarray) -> None:
        policies = as_rows("policies", policies, self.policy_dim)
        n = policies.shape[0]
        outcomes = as_rows("outcomes", outcomes, self.outcome_dim, n)
        contexts = as_rows("contexts", contexts, self.context_dim, n)
        self._policies.extend(policies)
        self._outcomes.extend(outcomes)
        self._contexts.extend(contexts)
        inverse_keys, forward_keys = self._jittered(self._inverse_keys(outcomes, contexts),
                                                    self._forward_keys(policies, contexts))
        self._inverse_index.add(inverse_keys)
        self._forward_index.add(forward_keys)

    # -- inverse --------------------------------------------------------------

    def nearest(self, goal: np.ndarray, context: np.ndarray | None, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """Distances and indices of the ``k`` examples nearest to (goal, context), nearest first.

        The joint space is ``[outcome, context_weight · context]``; indices
        refer to :attr:`policies`, :attr:`outcomes`, :attr:`contexts`.
        """
        self._require_data("nearest")
        goal = as_vector("goal", goal, self.outcome_dim)
        context = as_vector("context", context, self.context_dim)
        dist, idx = self._nearest(goal, context, k)
        return dist.copy(), idx.copy()

    def _nearest(self, goal: np.ndarray, context: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        asks_a_change = bool(np.any(goal))
        if self._end_columns is not None:  # a copy keyed by where examples left the outcome: ask for the target
            goal = goal + context[self._end_columns]
        query = np.concatenate([goal, self._inverse_scale * context]) if self.context_dim else goal
        if not self._answers_with_changes or not asks_a_change:
            return self._inverse_index.query_one(query, k)
        return self._nearest_making_a_change(query, k)

    def _nearest_making_a_change(self, query: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest examples to ``query`` that changed the outcome (the plain nearest when none did):
        the look-up of a copy made by :meth:`holding` with ``changes``, for a goal other than no change."""
        dist, idx = self._nearest_that_changed(self._inverse_index, query, k)
        return (dist, idx) if len(idx) else self._inverse_index.query_one(query, k)

    def _nearest_that_changed(self, index: IncrementalKnnIndex, point: np.ndarray,
                              k: int) -> tuple[np.ndarray, np.ndarray]:
        """The (up to) ``k`` nearest examples to ``point`` in ``index`` whose outcome changed, nearest first:
        the index is asked for ``_SKIP_WIDENING`` times as many, and again, until enough of them did."""
        n, asked = self.n_samples, min(k * _SKIP_WIDENING, self.n_samples)
        while True:
            dist, idx = index.query_one(point, asked)
            changed = np.flatnonzero(np.any(self._outcomes.data[idx], axis=1))
            if len(changed) >= k or asked == n:
                chosen = changed[:k]
                return dist[chosen], idx[chosen]
            asked = min(asked * _SKIP_WIDENING, n)

    def holding(self, columns: tuple[int, ...], *, changes: bool = False,
                near: float | None = None) -> KnnInverseModel | None:
        """A deep copy whose inverse look-ups act from the context ``columns`` (the outcome's own value) as
        they stand; None when no column is named, or when there is nothing to change (the two weights are
        equal and the outcomes are not ``changes``).

        Its inverse keys weigh those columns by ``context_weight`` (the forward keys' weight) instead of
        ``inverse_context_weight``: the index is built anew from the stored examples, the held columns
        recomputed without jitter (the outcome columns keep theirs). With ``changes`` (the outcomes are
        changes: zero where the outcome did not move), a look-up for a goal other than no change passes
        over the examples that made none: the nearest are those made from where the outcome lies now, and
        most of them show a command the world ignores from there, which it would ignore again. And when
        ``columns`` hold the whole own value (column ``i`` its dimension ``i``), the copy keys each example
        by where it left the outcome (its value before plus its change, unwrapped) and asks for the target
        (the value now plus the goal): keyed by the change, an example that brought the outcome from
        elsewhere to here is half-way to any goal (``|u - g|² + |u|²`` is least at ``u = g / 2``), and
        re-enacting it moves nothing. Start and end are then compared apart, the start in full. With
        ``near`` as well, an example made within ``near`` of the context now in every column is corrected
        to here rather than re-enacted, when the forward model predicts the correction lands nearer the
        target than the example left the outcome: the policy of a local linear map fitted over the nearest
        examples that changed the outcome and were made within ``near`` of where it was made (with too few
        of them, the example is re-enacted), solved for the goal from the context now, which the prediction
        gives as its source context (no context is reached first). Re-enacting an example made a little
        elsewhere repeats where it ended, not the change wanted from here; where the outcome jumps (a
        count) the linear map is wrong, and the forward check keeps the example. Farther, the example is
        answered with as it is, its context to be reached first (a stick lying elsewhere is grasped first).
        """
        held = sorted({int(c) for c in columns})
        reweigh = self.params.context_weight != self._inverse_weight
        if not held or not (reweigh or changes):
            return None
        if held[0] < 0 or held[-1] >= self.context_dim:
            raise ValueError(f"knn inverse: held context columns {held} outside its {self.context_dim} context "
                             "columns")
        twin: KnnInverseModel = pickle.loads(pickle.dumps(self))  # remembered fits and answers stay behind
        twin._answers_with_changes = changes
        if not reweigh:
            return twin
        scale = np.full(self.context_dim, self._inverse_weight)
        scale[held] = self.params.context_weight
        twin._held_scale = scale
        keys = self._inverse_index.points.copy()
        keys[:, self.outcome_dim + np.asarray(held)] = self.params.context_weight * self._contexts.data[:, held]
        if changes and len(held) == self.outcome_dim:  # the whole own value: key each example by where it ended
            twin._end_columns = np.asarray(held)
            twin._corrects_within = near
            keys[:, : self.outcome_dim] += self._contexts.data[:, held]
        twin._inverse_index = IncrementalKnnIndex(self.outcome_dim + self.context_dim,
                                                  recall=self._inverse_index.recall)
        if len(keys):
            twin._inverse_index.add(keys)
            twin._inverse_index.rebuild()
        return twin

    def predict(self, goal: np.ndarray, context: np.ndarray) -> Prediction:
        self._require_data("predict")
        goal = as_vector("goal", goal, self.outcome_dim)
        context = as_vector("context", context, self.context_dim)
        dist, idx = self._nearest(goal, context, 1)
        best = int(idx[0])
        corrected = self._corrected_to_here(best, goal, context)
        if corrected is not None:  # its evidence is the context now: nothing to reach first
            return Prediction(policy=corrected, source_context=context.copy(), distance=float(dist[0]))
        if self.params.mode == "local_linear" and self.n_samples > 1:
            policy = self._local_linear_policy(best, goal, context)
        else:
            policy = self._policies.data[best].copy()
        return Prediction(policy=policy, source_context=self._contexts.data[best].copy(), distance=float(dist[0]))

    def _corrected_to_here(self, best: int, goal: np.ndarray, context: np.ndarray) -> np.ndarray | None:
        """In a copy made by :meth:`holding` with ``near``: the policy that corrects example ``best`` to
        ``context`` (:meth:`_step_from_here`), when the goal is a change, the example was made within
        ``near`` of ``context`` in every column, and this model's forward prediction of that policy from
        here lands nearer the target than the example left the outcome; otherwise None (re-enact it)."""
        near = self._corrects_within
        if near is None or self._end_columns is None or self.n_samples < 2 or not np.any(goal):
            return None
        made_at = self._contexts.data[best]
        if np.max(np.abs(made_at - context), initial=0.0) > near:
            return None
        policy = self._step_from_here(best, goal, context, near)
        if policy is None:
            return None
        predicted = self.forward(policy[None], context[None])[0]
        left_at = made_at[self._end_columns] + self._outcomes.data[best]
        target = context[self._end_columns] + goal
        return policy if np.linalg.norm(predicted - goal) < np.linalg.norm(left_at - target) else None

    def _step_from_here(self, best: int, goal: np.ndarray, context: np.ndarray, near: float) -> np.ndarray | None:
        """The policy that makes ``goal`` in ``context`` by a local linear map fitted around example ``best``
        over those of its nearest examples that changed the outcome (in the forward keys) and were made
        within ``near`` of where it was made (every context column), clipped to their policies' range ±
        ``margin``: one Jacobian step from the example to here. None when fewer than the policy's
        dimension + 2 such examples were made there: a map fitted across contexts where the outcome
        answers otherwise (a stick lying, a stick held) sends the policy where neither answers so."""
        dist, nb = self._nearest_that_changed(self._forward_index, self._forward_index.points[best],
                                              self._fit_size(self.params.k))
        made_there = np.max(np.abs(self._contexts.data[nb] - self._contexts.data[best]), axis=1) <= near
        if np.count_nonzero(made_there) < self.policy_dim + 2:
            return None
        dist, nb = dist[made_there], nb[made_there]
        return self._solve_local(best, self._local_fit(best, dist, nb), goal, context)

    def _local_linear_policy(self, best: int, goal: np.ndarray, context: np.ndarray) -> np.ndarray:
        dist, nb = self._forward_index.query_one(self._forward_index.points[best], self._fit_size(self.params.k))
        return self._solve_local(best, self._local_fit(best, dist, nb), goal, context)

    def _solve_local(self, best: int, fit: _LocalFit, goal: np.ndarray, context: np.ndarray) -> np.ndarray:
        """The policy ``fit`` (around example ``best``) says makes ``goal`` in ``context``, clipped to its
        neighbours' range; remembered while the goal, the context and the neighbourhood stay the same."""
        asked = goal.tobytes() + context.tobytes()
        if fit.last_asked == asked:  # the same goal, context and neighbourhood: the same answer
            return fit.last_policy.copy()
        residual = goal - fit.value
        if self.context_dim:
            residual = residual - fit.jac_context @ (context - self._contexts.data[best])
        policy = self._policies.data[best] + policy_step(fit.normal, fit.jac_policy, residual)
        policy = np.clip(policy, fit.low, fit.high)
        fit.last_asked, fit.last_policy = asked, policy.copy()
        return policy

    def _local_fit(self, best: int, dist: np.ndarray, nb: np.ndarray) -> _LocalFit:
        """The linear model around example ``best`` over its neighbours ``nb``, remembered while they stay.

        A goal pursued over several attempts keeps asking from the same
        example, and an attempt adds one example that is often not among its
        neighbours; the fit is a function of the neighbourhood alone (the
        stored rows never change), so it is made again only when that changes.
        """
        fit = self._fits.pop(best, None)
        neighbourhood = nb.tobytes() + dist.tobytes()
        if fit is None or fit.neighbourhood != neighbourhood:
            p0 = self._policies.data[best]
            neigh_p = self._policies.data[nb]
            inputs = neigh_p - p0
            if self.context_dim:
                inputs = np.concatenate([inputs, self._contexts.data[nb] - self._contexts.data[best]], axis=1)
            value, slopes = local_linear_fit_one(
                inputs, self._outcomes.data[nb], kernel_weights_one(dist), self.params.ridge
            )
            jac_policy = slopes[: self.policy_dim].T
            low, high = _neighbour_box(neigh_p, self.params.margin)
            fit = _LocalFit(neighbourhood, value, jac_policy, slopes[self.policy_dim :].T,
                            regularised_normal(jac_policy, self.params.ridge), low, high)
        self._fits[best] = fit
        if len(self._fits) > _FITS_KEPT:
            self._fits.popitem(last=False)
        return fit

    def interpolating(self) -> KnnInverseModel | None:
        """In ``nearest`` mode, a deep copy whose forward predictions are the ``local_linear`` mode's (LWLR at
        the query over its ``forward_k`` nearest, at least ``policy_dim + context_dim + 2``) instead of the
        inverse-distance mean; its inverse look-ups are this model's. None in ``local_linear`` mode, or for
        such a copy (its forward model fits already)."""
        if self._forward_kind == "local_linear":
            return None
        twin: KnnInverseModel = pickle.loads(pickle.dumps(self))
        twin._forward_mode = "local_linear"
        return twin

    # -- forward --------------------------------------------------------------

    def forward(self, policies: np.ndarray, contexts: np.ndarray) -> np.ndarray:
        return self._forward(policies, contexts, spread=False)[0]

    def forward_spread(self, policies: np.ndarray, contexts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forward predictions and the neighbours' disagreement: the weighted variance of their outcomes
        about the prediction (about the local linear fit, in ``local_linear`` mode)."""
        return self._forward(policies, contexts, spread=True)

    def _forward(
        self, policies: np.ndarray, contexts: np.ndarray, spread: bool
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Predictions, and with ``spread`` the neighbours' weighted variance about them (else None)."""
        self._require_data("forward")
        policies = as_rows("policies", policies, self.policy_dim)
        contexts = as_rows("contexts", contexts, self.context_dim, policies.shape[0])
        keys = self._forward_keys(policies, contexts)
        if self._forward_kind == "nearest":
            dist, nb = self._forward_index.query(keys, self.params.forward_k)
            weights = 1.0 / np.maximum(dist, 1e-12)
            weights /= weights.sum(axis=1, keepdims=True)
            neigh_y = self._outcomes.data[nb]
            value = np.einsum("mk,mko->mo", weights, neigh_y)
            return value, _weighted_variance(weights, neigh_y - value[:, None, :]) if spread else None
        dist, nb = self._forward_index.query(keys, self._fit_size(self.params.forward_k))
        inputs = np.concatenate(
            [self._policies.data[nb] - policies[:, None, :], self._contexts.data[nb] - contexts[:, None, :]], axis=2
        )
        neigh_y = self._outcomes.data[nb]
        weights = kernel_weights(dist)
        value, slopes = local_linear_fit(inputs, neigh_y, weights, self.params.ridge)
        value = _clip_to_neighbours(value, neigh_y, self.params.margin)
        if not spread:
            return value, None
        fitted = value[:, None, :] + np.einsum("mkd,mdo->mko", inputs, slopes)
        return value, _weighted_variance(weights / weights.sum(axis=1, keepdims=True), neigh_y - fitted)

    # -- helpers --------------------------------------------------------------

    def _fit_size(self, k: int) -> int:
        return max(int(k), self.policy_dim + self.context_dim + 2)

    @property
    def _forward_kind(self) -> str:
        """How forward predictions are made: ``params.mode``, or an :meth:`interpolating` copy's own."""
        return self._forward_mode or self.params.mode

    @property
    def _inverse_weight(self) -> float:
        w = self.params.inverse_context_weight
        return self.params.context_weight if w is None else w

    @property
    def _inverse_scale(self) -> float | np.ndarray:
        """What the context is multiplied by in inverse keys: ``_inverse_weight``, or per column in a copy made
        by :meth:`holding`."""
        return self._inverse_weight if self._held_scale is None else self._held_scale

    def _inverse_keys(self, outcomes: np.ndarray, contexts: np.ndarray) -> np.ndarray:
        if not self.context_dim:
            return outcomes
        if self._end_columns is not None:
            outcomes = outcomes + contexts[:, self._end_columns]
        return np.concatenate([outcomes, self._inverse_scale * contexts], axis=1)

    def _forward_keys(self, policies: np.ndarray, contexts: np.ndarray) -> np.ndarray:
        if not self.context_dim:
            return policies
        return np.concatenate([policies, self.params.context_weight * contexts], axis=1)

    def _jittered(self, inverse_keys: np.ndarray, forward_keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Both keys plus jitter, drawn in one call: the inverse keys' numbers first, then the forward
        keys' (the generator gives the same numbers as two draws in turn)."""
        if self.params.jitter <= 0.0:
            return inverse_keys, forward_keys
        split = inverse_keys.size
        noise = self._rng.normal(0.0, self.params.jitter, size=split + forward_keys.size)
        return (inverse_keys + noise[:split].reshape(inverse_keys.shape),
                forward_keys + noise[split:].reshape(forward_keys.shape))

    def _require_data(self, call: str) -> None:
        if self.n_samples == 0:
            raise ValueError(_NO_DATA.format(kind="knn inverse", call=call))


@dataclass
class _LocalFit:
    """The local linear model around one example, and the last answer read from it."""

    neighbourhood: bytes  # the neighbours' indices and distances it was fitted on
    value: np.ndarray  # (o,) the outcome at the example
    jac_policy: np.ndarray  # (o, p) outcome per unit policy
    jac_context: np.ndarray  # (o, c) outcome per unit context
    normal: np.ndarray  # (p, p) the regularised normal matrix of jac_policy
    low: np.ndarray  # (p,) the clip box of an answer: the neighbours' range ± margin
    high: np.ndarray
    last_asked: bytes = b""  # goal and context of the last answer
    last_policy: np.ndarray | None = None


def _neighbour_box(neighbours: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """The neighbours' range ± ``margin`` × spread (over axis -2: ``(k, d)`` or ``(m, k, d)``)."""
    lo = neighbours.min(axis=-2)
    hi = neighbours.max(axis=-2)
    pad = margin * (hi - lo)
    return lo - pad, hi + pad


def _clip_to_neighbours(values: np.ndarray, neighbours: np.ndarray, margin: float) -> np.ndarray:
    """Clip ``values`` (``(d,)`` or ``(m, d)``) to the neighbours' range ± ``margin`` × spread."""
    return np.clip(values, *_neighbour_box(neighbours, margin))


def _weighted_variance(weights: np.ndarray, residuals: np.ndarray) -> np.ndarray:
    """Per row ``(m,)``: the ``weights`` ``(m, k)``-weighted mean of the squared ``residuals`` ``(m, k, o)``,
    summed over the outcome dimensions."""
    return np.einsum("mk,mk->m", weights, (residuals**2).sum(axis=2))


def _read_only(view: np.ndarray) -> np.ndarray:
    view = view.view()
    view.flags.writeable = False
    return view
