"""Models that rate a stroke's expert probability H(x) on scaled features."""

from nnfb.models.mlp import MLPClassifier

__all__ = ["MLPClassifier"]
