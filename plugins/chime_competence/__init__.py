"""chime_competence: first-party competence measure (k-NN gain over a context baseline) and screens."""

from chime_competence.knn_gain import KnnGain, KnnGainParams
from chime_competence.screening import distance_correlation, knn_skill

__all__ = ["KnnGain", "KnnGainParams", "distance_correlation", "knn_skill"]
