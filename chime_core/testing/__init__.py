"""The conformance kit: the interface contracts, as checks a plugin author runs.

Modelled on scikit-learn's ``check_estimator`` / ``parametrize_with_checks``
and Gymnasium's ``check_env``: each ``check_*`` function exercises one
interface of :mod:`chime_core.interfaces` on small problems whose answer is
known, and raises :class:`AssertionError` whose message starts with the
check's name and says which contract point failed, e.g.
``check_environment: step('joints', …) returned shape (5,), expected (7,) =
sum of observable dims (hand 2 + …)``.

In a plugin's own test suite::

    from chime_core.testing import check_component, check_environment, parametrize_components

    def test_arm_conforms():
        check_environment(lambda: ArmEnvironment())

    @pytest.mark.parametrize("component", parametrize_components(distribution="chime-arm"))
    def test_registered_components(component):
        check_component(component)

Every check is deterministic (its own seeded generators) and meant to take
well under two seconds on a reasonable component. The checks never use
``assert`` statements, so they also work under ``python -O``.
"""

from __future__ import annotations

from .competence import check_competence
from .components import check_component, parametrize_components
from .environment import check_environment
from .interest import check_interest_model
from .inverse_model import check_inverse_model
from .planner import check_planner

__all__ = [
    "check_competence",
    "check_component",
    "check_environment",
    "check_interest_model",
    "check_inverse_model",
    "check_planner",
    "parametrize_components",
]
