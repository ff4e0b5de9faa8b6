"""H and its adaptive update (the paper's Algorithm 1).

Every ``every`` iterations the updater

1. *creates* a model for each uncovered observable whose best candidate
   policy beats the context-only baseline by at least β, after a cheap
   distance-correlation screen (:mod:`.creation`, :mod:`.choice`, :mod:`.screen`);
2. *refines* one existing model, the one the schedule picks (:mod:`.refinement`,
   :mod:`.schedule`): adds the context feature that improves its skill by more
   than ε (and beats a permutation null, so that picking the best of many
   options does not pick noise), or else replaces a context by a better one
   by more than ε, removes a context whose loss costs less than ε/2 (the
   hysteresis band that stops flapping) (:mod:`.contexts`), or swaps its
   policy for a controllable one better by ε (:mod:`.policy_swap`), or turns
   an edge between two observables that explain each other the way their
   common policy says (:mod:`.orientation`).

Two judges (:mod:`.candidates`): the *gain* over the context-only baseline
decides whether a policy controls an outcome (creation, swaps); the *skill* of
policy and contexts together decides what the model looks at.

Policies come only from controllable spaces — primitive, or already some
model's outcome — so the hierarchy grows bottom-up, and every change keeps
the graph of spaces acyclic (:mod:`.structure`). Proxies and direct parents are
told apart from the rows (:mod:`.proxies`, :mod:`.mediation`). Every change is
logged with the competences behind it (:mod:`.events`).
"""

from chime_core.engine.hierarchy.candidates import Candidate, Evaluation
from chime_core.engine.hierarchy.events import HierarchyEvent
from chime_core.engine.hierarchy.structure import Hierarchy
from chime_core.engine.hierarchy.updater import HierarchyUpdater

__all__ = ["Candidate", "Evaluation", "Hierarchy", "HierarchyEvent", "HierarchyUpdater"]
