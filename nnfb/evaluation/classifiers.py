"""The six evaluation classifiers (the paper's NN, RF, LR, SVM, NB, KNN), trained on a fold's scaled strokes.

They judge every method's targets, so none of them is a model a method searches on: NN is scikit-learn's
``MLPClassifier`` (100 hidden units, early stopping, batches of 512 — a different implementation, size and seed
from NNFB's own network), RF scikit-learn's random forest (100 trees, a seed of its own), and the SVM (RBF kernel)
trains on a seeded, stratified subsample of ``svm_train_size`` strokes because its cost grows quadratically.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from nnfb.data import EXPERT, NOVICE

CLASSIFIERS: tuple[str, ...] = ("NN", "RF", "LR", "SVM", "NB", "KNN")
KNN_NEIGHBOURS = 10  # the paper's KNN (k = 10)


def train_classifiers(X: np.ndarray, y: np.ndarray, *, random_state: int, svm_train_size: int) -> dict[str, Any]:
    """The six evaluation classifiers (fitted scikit-learn estimators) on scaled training strokes ``X``."""
    from sklearn.ensemble import RandomForestClassifier
    from sklearn.linear_model import LogisticRegression
    from sklearn.naive_bayes import GaussianNB
    from sklearn.neighbors import KNeighborsClassifier
    from sklearn.neural_network import MLPClassifier as SKMLPClassifier
    from sklearn.svm import SVC

    rng = np.random.default_rng(random_state)
    seeds = rng.integers(0, 2**31 - 1, size=3)
    svm_rows = _stratified_subsample(y, svm_train_size, rng)
    classifiers = {
        # Batches of 512 rather than scikit-learn's 200: half the training time (75 s → 34 s on 60K strokes,
        # measured), the same accuracy within 0.5 %.
        "NN": SKMLPClassifier(
            hidden_layer_sizes=(100,), early_stopping=True, batch_size=512, max_iter=200, random_state=int(seeds[0])
        ),
        "RF": RandomForestClassifier(n_estimators=100, random_state=int(seeds[1]), n_jobs=1),
        "LR": LogisticRegression(max_iter=1000),
        "SVM": SVC(kernel="rbf", gamma="scale", random_state=int(seeds[2])),
        "NB": GaussianNB(),
        "KNN": KNeighborsClassifier(n_neighbors=KNN_NEIGHBOURS),
    }
    for name, classifier in classifiers.items():
        rows = svm_rows if name == "SVM" else slice(None)
        with warnings.catch_warnings():
            # A fold under 512 strokes: scikit-learn clips the batches to it, as wanted, and would say so.
            warnings.filterwarnings("ignore", message="Got `batch_size` less than 1 or larger than sample size")
            classifier.fit(X[rows], y[rows])
    return classifiers


def describe_classifiers(svm_train_size: int) -> dict[str, str]:
    """What :func:`train_classifiers` trains, in words, for a run's recorded configuration."""
    return {
        "NN": "sklearn MLPClassifier(hidden_layer_sizes=(100,), early_stopping=True, batch_size=512)",
        "RF": "sklearn RandomForestClassifier(n_estimators=100)",
        "LR": "sklearn LogisticRegression(max_iter=1000)",
        "SVM": f"sklearn SVC(kernel='rbf') on a stratified subsample of {svm_train_size} training strokes",
        "NB": "sklearn GaussianNB()",
        "KNN": f"sklearn KNeighborsClassifier(n_neighbors={KNN_NEIGHBOURS})",
    }


def _stratified_subsample(y: np.ndarray, size: int, rng: np.random.Generator) -> np.ndarray:
    """At most ``size`` row numbers, the classes in their training proportions, sorted."""
    if size >= len(y):
        return np.arange(len(y))
    rows = []
    for label in (EXPERT, NOVICE):
        members = np.flatnonzero(y == label)
        take = max(1, int(round(size * len(members) / len(y))))
        rows.append(rng.choice(members, size=min(take, len(members)), replace=False))
    return np.sort(np.concatenate(rows))


__all__ = ["CLASSIFIERS", "KNN_NEIGHBOURS", "describe_classifiers", "train_classifiers"]
