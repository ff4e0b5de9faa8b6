"""chime_plugins_sklearn: the k-NN / local-linear and Gaussian-process inverse models.

``inverse_model: knn`` (:class:`KnnInverseModel`) is the incremental
non-parametric model of SAGG-RIAC; ``inverse_model: gp``
(:class:`GpInverseModel`) a forward Gaussian process inverted by
optimisation, for small data sets of smooth maps.
"""

from chime_plugins_sklearn.gp import GpInverseModel, GpParams
from chime_plugins_sklearn.knn import KnnInverseModel, KnnParams

__all__ = ["GpInverseModel", "GpParams", "KnnInverseModel", "KnnParams"]
