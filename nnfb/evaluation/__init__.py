"""The paper's evaluation (section 5), reproducible: leave-one-novice-out, six classifiers, Tables 1–2, Figure 3.

- :mod:`~nnfb.evaluation.protocol` — :func:`run_protocol`; the protocol itself is described there.
  :mod:`~nnfb.evaluation.steps` — one fold as steps (:func:`evaluate_fold` runs them in turn);
  :mod:`~nnfb.evaluation.scoring` scores one method's targets. :mod:`~nnfb.evaluation.folds` chooses the test
  novices and each fold's seed; :mod:`~nnfb.evaluation.parallel` runs folds at once through joblib,
  :mod:`~nnfb.evaluation.cluster` on a Dask cluster (:func:`dask_client`; ``run_protocol(..., client=client)``).
- :mod:`~nnfb.evaluation.classifiers` — the six evaluation classifiers.
- :mod:`~nnfb.evaluation.results` — :class:`MethodScores`, :class:`FoldResult`, :class:`ProtocolResult` and their
  JSON file (:func:`results_to_json`, :func:`load_results`).
- :mod:`~nnfb.evaluation.tables` — Table 1, Table 2, the quality table and their Markdown.
- :mod:`~nnfb.evaluation.sweep` — the λ sweep behind Figure 3 (:func:`lambda_sweep`).
"""

from __future__ import annotations

from nnfb.evaluation.classifiers import CLASSIFIERS, KNN_NEIGHBOURS, describe_classifiers, train_classifiers
from nnfb.evaluation.cluster import dask_client
from nnfb.evaluation.folds import choose_test_novices, fold_seed, novice_participants, participants_of
from nnfb.evaluation.parallel import Progress
from nnfb.evaluation.protocol import DEFAULT_CHUNK_STROKES, run_protocol
from nnfb.evaluation.results import (
    RESULTS_FORMAT,
    RESULTS_FORMAT_VERSION,
    FoldResult,
    MethodScores,
    ProtocolResult,
    load_results,
    results_to_json,
)
from nnfb.evaluation.scoring import PLAUSIBILITY_NEIGHBOURS, score_method
from nnfb.evaluation.steps import FoldOptions, evaluate_fold, resolve_methods
from nnfb.evaluation.sweep import DEFAULT_LAMBDAS, advice_curve, lambda_sweep
from nnfb.evaluation.tables import (
    effectiveness_summary,
    frame_to_markdown,
    long_frame,
    quality_table,
    table1,
    table2,
    tables_markdown,
)

__all__ = [
    "CLASSIFIERS",
    "DEFAULT_CHUNK_STROKES",
    "DEFAULT_LAMBDAS",
    "advice_curve",
    "KNN_NEIGHBOURS",
    "PLAUSIBILITY_NEIGHBOURS",
    "RESULTS_FORMAT",
    "RESULTS_FORMAT_VERSION",
    "FoldOptions",
    "FoldResult",
    "MethodScores",
    "Progress",
    "ProtocolResult",
    "choose_test_novices",
    "dask_client",
    "describe_classifiers",
    "effectiveness_summary",
    "evaluate_fold",
    "fold_seed",
    "frame_to_markdown",
    "lambda_sweep",
    "load_results",
    "long_frame",
    "novice_participants",
    "participants_of",
    "quality_table",
    "resolve_methods",
    "results_to_json",
    "run_protocol",
    "score_method",
    "table1",
    "table2",
    "tables_markdown",
    "train_classifiers",
]
