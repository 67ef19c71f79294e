"""The paper's evaluation protocol (section 5), reproducible: leave-one-novice-out, six classifiers, Tables 1–2.

Protocol, per fold (one randomly chosen test novice, seeded):

1. Every stroke of the test novice is held out; every other participant's strokes train. The model bundle (scaler,
   the network, and the random forest if a requested method searches on one) is trained on the training strokes
   only, with :func:`~nnfb.bundle.train_bundle` and the library's default hyper-parameters (no tuning on the test
   novice: every parameter is either a library default or given by the caller).
2. Six *evaluation* classifiers (:mod:`nnfb.evaluation.classifiers`: NN, RF, LR, SVM, NB, KNN) are trained on
   the same scaled training strokes; none of them is a model a method searches on.
3. Every method generates feedback with C = 1 for every test stroke (the paper's choice: all of the novice's
   strokes, whatever a model thinks of them) — or a seeded subsample of ``max_test_strokes`` of them, if given.
   Each target x_f is checked with :func:`~nnfb.constraints.check_targets`; a target that breaks a constraint is
   *counted* as a violation and as not expert, never raised, so one broken method cannot hide the others.
4. Effectiveness (Eq. 8) per classifier = share of the x_f it labels expert. Also recorded: seconds per feedback
   (per stroke within a batch, and the latency of one stroke searched alone), mean number of changed features,
   mean L1 distance (scaled units), violations, plausibility (share of x_f whose 10 nearest training strokes are
   mostly — more than half — expert) and the method's own model's verdict on x_f.

The steps of one fold, and :func:`~nnfb.evaluation.steps.evaluate_fold` that runs them, are in
:mod:`nnfb.evaluation.steps`; the scores in :mod:`nnfb.evaluation.scoring`. Folds run at once through joblib
(``n_jobs``, :mod:`nnfb.evaluation.parallel`), or on a Dask cluster (``client``, :mod:`nnfb.evaluation.cluster`),
which also splits each method's strokes into parts of about ``chunk_strokes``; every target, and with it every
table, is the one a local run computes. Timings do depend on how busy the machines are.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from nnfb.constraints import FeedbackSettings
from nnfb.data import StrokeTable
from nnfb.errors import InputError
from nnfb.evaluation.classifiers import CLASSIFIERS, describe_classifiers
from nnfb.evaluation.folds import choose_test_novices
from nnfb.evaluation.parallel import Progress, parallel_folds
from nnfb.evaluation.results import ProtocolResult
from nnfb.evaluation.steps import FoldOptions, evaluate_fold, resolve_methods
from nnfb.methods import PROTOCOL_METHODS, FeedbackMethod
from nnfb.params import check_param
from nnfb.text import count_text

DEFAULT_CHUNK_STROKES = 500  # test strokes per search task on a cluster (a few seconds of RI/SV/ILP each)


def run_protocol(
    table: StrokeTable,
    *,
    test_novices: int = 3,
    methods: str | Sequence[str | FeedbackMethod] | None = None,
    settings: FeedbackSettings | None = None,
    method_params: Mapping[str, Mapping[str, Any]] | None = None,
    model_params: Mapping[str, Mapping[str, Any]] | None = None,
    max_test_strokes: int | None = FoldOptions.max_test_strokes,
    svm_train_size: int = FoldOptions.svm_train_size,
    latency_strokes: int = FoldOptions.latency_strokes,
    random_state: int = FoldOptions.random_state,
    n_jobs: int = 1,
    torch_threads: int | None = FoldOptions.torch_threads,
    progress: Progress | None = None,
    client: Any = None,
    chunk_strokes: int = DEFAULT_CHUNK_STROKES,
) -> ProtocolResult:
    """Leave-one-novice-out over ``test_novices`` seeded novices; every method scored on every fold.

    ``methods`` defaults to :data:`~nnfb.methods.PROTOCOL_METHODS` (NNFB, NNFB as published, RR, RI, SV, ILP);
    entries are registry names (``"all"`` included; configured by ``method_params``) or configured
    :class:`FeedbackMethod` instances (e.g. a variant under study), each with a distinct ``name``. The fold options
    (``settings``, ``model_params``, ``max_test_strokes``, ``svm_train_size``, ``latency_strokes``,
    ``random_state``, ``torch_threads``) are :class:`FoldOptions`'. ``n_jobs`` folds run at once through joblib
    (any joblib backend; -1 = one per core). With a ``client`` (a :class:`distributed.Client`) the folds run on
    its cluster's workers instead, each method's test strokes in parts of about ``chunk_strokes``
    (:mod:`nnfb.evaluation.cluster`); the numbers are the same as a local run's. ``progress(done, total,
    message)`` is called on the caller's thread. Raises :class:`InputError` for a table the protocol cannot use
    (no participants, too few novices, ...).
    """
    options = FoldOptions(
        settings=settings or FoldOptions.settings,
        model_params={k: dict(v) for k, v in (model_params or {}).items()},
        max_test_strokes=max_test_strokes,
        svm_train_size=svm_train_size,
        latency_strokes=latency_strokes,
        random_state=random_state,
        torch_threads=torch_threads,
    )
    # Resolving here validates every name and parameter before hours of work, with the messages seen later.
    instances = resolve_methods(list(PROTOCOL_METHODS) if methods is None else methods, method_params)
    options.validate()
    if n_jobs == 0:
        raise InputError("n_jobs must not be 0; use 1 for one fold at a time or -1 for one per core.")
    check_param(chunk_strokes >= 1, "chunk_strokes", "at least 1", chunk_strokes)
    novices = choose_test_novices(table, test_novices, random_state)
    steps_per_fold = 2 + len(instances)
    total = steps_per_fold * len(novices)
    progress = progress or (lambda done, total, message: None)
    started = time.perf_counter()
    execution: dict[str, Any] = {"executor": "local", "n_jobs": n_jobs}
    if client is not None:
        from nnfb.evaluation.cluster import cluster_folds, worker_count

        execution = {"executor": "dask", "workers": worker_count(client), "chunk_strokes": chunk_strokes}
        folds = cluster_folds(
            client, table, novices, instances, options, chunk_strokes=chunk_strokes, progress=progress
        )
    elif n_jobs == 1:
        progress(0, total, f"{count_text(len(novices), 'fold')}: {', '.join(novices)}")
        done = [0]

        def report(message: str) -> None:
            done[0] += 1
            progress(done[0], total, message)

        folds = [evaluate_fold(table, novice, instances, options, report=report) for novice in novices]
    else:
        progress(0, total, f"{count_text(len(novices), 'fold')}: {', '.join(novices)}")
        folds = parallel_folds(
            evaluate_fold,
            table,
            novices,
            instances,
            options,
            n_jobs=n_jobs,
            progress=progress,
            total=total,
            steps_per_fold=steps_per_fold,
        )
    config = {
        "test_novices": list(novices),
        "n_test_novices": len(novices),
        "methods": [method.name for method in instances],
        "classifiers": list(CLASSIFIERS),
        "settings": options.settings.to_dict(),
        "method_params": {method.name: dict(method.params) for method in instances},
        "model_params": {k: dict(v) for k, v in options.model_params.items()},
        "max_test_strokes": max_test_strokes,
        "svm_train_size": svm_train_size,
        "latency_strokes": latency_strokes,
        "random_state": random_state,
        **execution,
        "evaluation_classifiers": describe_classifiers(svm_train_size),
    }
    return ProtocolResult(
        dataset=Path(table.name).stem or table.name,
        config=config,
        folds=tuple(folds),
        seconds=round(time.perf_counter() - started, 3),
        data_sha256=table.content_hash,
    )
