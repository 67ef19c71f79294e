"""One fold of the protocol (:mod:`nnfb.evaluation.protocol`) as steps: its options, what each step returns, and
:func:`evaluate_fold`, which runs them in turn.

A fold is made of steps that are functions of the data, the novice, the seed and the parameters only, so a fold's
numbers do not depend on where or how they run: :func:`train_fold_models` (the bundle and the problems its
methods search), :func:`train_fold_classifiers` (the six classifiers, on the same scaling), :func:`search_part`
(one method on a contiguous part of the test strokes) and :func:`score_targets` (one method's targets, all parts
joined, scored by :mod:`nnfb.evaluation.scoring`). :func:`evaluate_fold` runs them with one part per method; a
Dask cluster (:mod:`nnfb.evaluation.cluster`) runs them as separate tasks, each method's strokes in parts cut only
at multiples of the method's :attr:`~nnfb.methods.base.FeedbackMethod.batch_block` (:func:`method_parts`), so that
every target is the one a local run computes.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nnfb.bundle import ModelBundle, train_bundle
from nnfb.constraints import FeedbackProblem, FeedbackSettings
from nnfb.data import EXPERT, StrokeTable
from nnfb.errors import InputError
from nnfb.evaluation.classifiers import train_classifiers
from nnfb.evaluation.folds import fold_seed, participants_of
from nnfb.evaluation.parallel import limited_threads
from nnfb.evaluation.results import FoldResult, FoldSplit, MethodScores
from nnfb.evaluation.scoring import score_found
from nnfb.feedback import method_rng
from nnfb.methods import METHODS, FeedbackMethod, expand_method_names, get_method
from nnfb.params import check_param
from nnfb.scaling import RangeScaler
from nnfb.text import quote


@dataclass(frozen=True, kw_only=True)
class FoldOptions:
    """How every fold of a run trains and scores: all of :func:`run_protocol`'s options but the choice of folds.

    ``settings`` are the constraints (C = 1 and the schema's bounds by default); ``model_params`` the bundle's
    per-kind hyper-parameters (default: the library's); ``max_test_strokes`` a seeded subsample of each test
    novice's strokes (None: all of them, as in the paper); ``svm_train_size`` the SVM's stratified training
    subsample; ``latency_strokes`` how many strokes per method are also searched alone, for the latency;
    ``torch_threads`` caps torch's and BLAS's threads while the fold runs (restored afterwards): these networks are
    small, and on a busy 2-core machine two threads made training 13× slower than one (measured).
    """

    settings: FeedbackSettings = FeedbackSettings(max_changes=1)
    model_params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    max_test_strokes: int | None = None
    svm_train_size: int = 5000
    latency_strokes: int = 10
    random_state: int = 0
    torch_threads: int | None = 1

    def validate(self) -> None:
        """Raise :class:`InputError` for an option no fold can run with (before any work starts)."""
        check_param(
            self.max_test_strokes is None or self.max_test_strokes >= 1,
            "max_test_strokes",
            "at least 1 (or None for all strokes)",
            self.max_test_strokes,
        )
        check_param(self.svm_train_size >= 10, "svm_train_size", "at least 10", self.svm_train_size)


def evaluate_fold(
    table: StrokeTable,
    novice: str,
    methods: Sequence[str | FeedbackMethod],
    options: FoldOptions = FoldOptions(),  # noqa: B008  # frozen: one shared default is safe
    *,
    method_params: Mapping[str, Mapping[str, Any]] | None = None,
    report: Callable[[str], None] | None = None,
) -> FoldResult:
    """Hold out every stroke of ``novice``, train on the rest, and score every method on the held-out strokes.

    ``methods`` are registry names (configured by ``method_params``) or :class:`FeedbackMethod` instances.
    ``report(message)`` is called after each step (models trained, classifiers trained, each method done).
    """
    report = report or (lambda message: None)
    instances = resolve_methods(methods, method_params)
    with limited_threads(options.torch_threads):
        models = train_fold_models(table, novice, instances, options)
        report(f"{novice}: trained {', '.join(models.kinds)}")
        classifiers = train_fold_classifiers(table, novice, options)
        report(f"{novice}: trained the six evaluation classifiers")
        scores: list[MethodScores] = []
        for method in instances:
            part = search_part(models, method, 0, models.n_evaluated)
            scores.append(score_targets(models, classifiers, method, [part], options))
            report(f"{novice}: {method.name} done")
    return assemble_fold(models.facts, classifiers.facts, scores)


@dataclass(frozen=True, kw_only=True)
class FoldFacts(FoldSplit):
    """What a fold's training step records (small: it travels from a cluster's worker to the caller)."""

    seconds: float
    scaler: RangeScaler  # the scaling the step used: both training steps of a fold must agree on it
    baseline: Mapping[str, float] | None = None  # classifiers only: share of unchanged strokes labelled expert


@dataclass(frozen=True, eq=False, kw_only=True)
class FoldModels:
    """A fold's bundle and the problems its methods search, by advice-range policy (see :func:`problem_for`)."""

    facts: FoldFacts
    kinds: tuple[str, ...]
    bundle: ModelBundle
    problems: Mapping[str | None, FeedbackProblem]

    @property
    def n_evaluated(self) -> int:
        return self.facts.n_evaluated

    def problem_for(self, method: FeedbackMethod) -> FeedbackProblem:
        # The paper's NNFB searches the data's range; every other method the run's advice range.
        return self.problems[getattr(method, "advice_range", None)]


@dataclass(frozen=True, eq=False, kw_only=True)
class FoldClassifiers:
    """A fold's six fitted evaluation classifiers and the training labels (for plausibility)."""

    facts: FoldFacts
    classifiers: Mapping[str, Any]
    y_train: np.ndarray


@dataclass(frozen=True, eq=False)
class SearchPart:
    """One method's targets for the test strokes ``start:stop`` (scaled, as the method returned them) and its
    seconds per stroke."""

    start: int
    stop: int
    X_f: np.ndarray
    seconds: np.ndarray


def fold_rows(table: StrokeTable, novice: str, options: FoldOptions) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """``(seed, train_rows, test_rows, evaluated_rows)`` of the fold holding out ``novice`` (seeded subsample)."""
    seed = fold_seed(options.random_state, novice)
    participants = participants_of(table)
    test_rows = np.flatnonzero(participants == novice)
    train_rows = np.flatnonzero(participants != novice)
    if test_rows.size == 0:
        raise InputError(f"{quote(table.name)} has no strokes of participant {quote(novice)}.")
    evaluated = test_rows
    if options.max_test_strokes is not None and test_rows.size > options.max_test_strokes:
        sample = np.random.default_rng([seed, 1]).choice(test_rows.size, size=options.max_test_strokes, replace=False)
        evaluated = test_rows[np.sort(sample)]
    return seed, train_rows, test_rows, evaluated


def fold_kinds(methods: Sequence[FeedbackMethod]) -> tuple[str, ...]:
    """The model kinds a fold's bundle trains: those ``methods`` search on (the network if none)."""
    return tuple(dict.fromkeys(method.model_kind for method in methods)) or ("nn",)


def train_fold_models(
    table: StrokeTable, novice: str, methods: Sequence[FeedbackMethod], options: FoldOptions
) -> FoldModels:
    """Step 1 of a fold: the bundle (every model kind ``methods`` search on) trained without ``novice``'s strokes,
    and the problems (scaled test strokes and constraints) the methods search."""
    rows = fold_rows(table, novice, options)
    seed, train_rows, _, evaluated = rows
    started = time.perf_counter()
    train_table = table.subset(train_rows, name=f"{table.name} without {novice}")
    kinds = fold_kinds(methods)
    bundle = train_bundle(
        train_table, kinds=kinds, params={k: dict(v) for k, v in options.model_params.items()}, random_state=seed
    )
    X_test = bundle.scale(table.X[evaluated])
    problems: dict[str | None, FeedbackProblem] = {}
    for method in methods:
        policy = getattr(method, "advice_range", None)
        if policy not in problems:
            problems[policy] = FeedbackProblem(X_test, bundle.constraints(options.settings, advice_range=policy))
    participants = participants_of(table)
    facts = _step_facts(
        novice,
        rows,
        started,
        train_participants=tuple(sorted(set(participants[train_rows].tolist()))),
        scaler=bundle.scaler,
    )
    return FoldModels(facts=facts, kinds=kinds, bundle=bundle, problems=problems)


def train_fold_classifiers(table: StrokeTable, novice: str, options: FoldOptions) -> FoldClassifiers:
    """Step 2 of a fold (independent of step 1): the six evaluation classifiers on the scaled training strokes.

    The scaling is fitted here as :func:`~nnfb.bundle.train_bundle` fits it (min–max of the training strokes), so
    that both steps can run at once; :func:`assemble_fold` checks that they agree.
    """
    rows = fold_rows(table, novice, options)
    seed, train_rows, _, evaluated = rows
    started = time.perf_counter()
    X = table.X
    scaler = RangeScaler.fit(X[train_rows], table.feature_names)
    y_train = np.asarray(table.labels)[train_rows]
    classifiers = train_classifiers(
        scaler.transform(X[train_rows]), y_train, random_state=seed, svm_train_size=options.svm_train_size
    )
    X_test = scaler.transform(X[evaluated])
    baseline = {name: float(np.mean(c.predict(X_test) == EXPERT)) for name, c in classifiers.items()}
    facts = _step_facts(novice, rows, started, train_participants=(), scaler=scaler, baseline=baseline)
    return FoldClassifiers(facts=facts, classifiers=classifiers, y_train=y_train)


def _step_facts(
    novice: str, rows: tuple[int, np.ndarray, np.ndarray, np.ndarray], started: float, **recorded: Any
) -> FoldFacts:
    """The record of a training step of the fold on ``rows`` (:func:`fold_rows`) that began at ``started``."""
    seed, train_rows, test_rows, evaluated = rows
    return FoldFacts(
        novice=novice,
        seed=seed,
        n_train=int(train_rows.size),
        n_test=int(test_rows.size),
        n_evaluated=int(evaluated.size),
        seconds=time.perf_counter() - started,
        **recorded,
    )


def method_parts(method: FeedbackMethod, n_strokes: int, chunk_strokes: int | None) -> list[tuple[int, int]]:
    """``(start, stop)`` of the parts a method's ``n_strokes`` test strokes are searched in: about
    ``chunk_strokes`` each (None: one part), cut only at multiples of the method's ``batch_block``, so that every
    target is the one a search of all strokes at once finds."""
    block = getattr(method, "batch_block", None)
    if chunk_strokes is None or block is None or n_strokes <= chunk_strokes:
        return [(0, n_strokes)]
    size = max(block, -(-chunk_strokes // block) * block)  # a multiple of the block, at least chunk_strokes
    return [(start, min(start + size, n_strokes)) for start in range(0, n_strokes, size)]


def search_part(models: FoldModels, method: FeedbackMethod, start: int, stop: int) -> SearchPart:
    """Step 3: ``method``'s targets for test strokes ``start:stop`` of the fold (its own model, its seed)."""
    problem = models.problem_for(method).take(slice(start, stop))
    output = method.search(models.bundle.model(method.model_kind), problem, method_rng(models.facts.seed, method.name))
    return SearchPart(
        start, stop, np.asarray(output.X_f, dtype=np.float64), np.asarray(output.seconds, dtype=np.float64)
    )


def score_targets(
    models: FoldModels,
    classifiers: FoldClassifiers,
    method: FeedbackMethod,
    parts: Sequence[SearchPart],
    options: FoldOptions,
) -> MethodScores:
    """Step 4: ``method``'s parts joined in stroke order (together they cover every test stroke) and scored."""
    parts = sorted(parts, key=lambda part: part.start)
    edges = [0, *(part.stop for part in parts)]
    if [part.start for part in parts] != edges[:-1] or edges[-1] != models.n_evaluated:
        raise ValueError(f"The parts of {method.name!r} do not cover the fold's {models.n_evaluated} test strokes.")
    problem = models.problem_for(method)
    wrong = [part.X_f for part in parts if part.X_f.shape != (part.stop - part.start, problem.X.shape[1])]
    # A target of the wrong shape is counted as a violation of every stroke, as for a search of all strokes.
    X_f = wrong[0] if wrong else np.concatenate([part.X_f for part in parts])
    seconds = np.concatenate([part.seconds.ravel() for part in parts])
    return score_found(
        method,
        models.bundle.model(method.model_kind),
        problem,
        X_f,
        seconds,
        classifiers.classifiers,
        classifiers.y_train,
        seed=models.facts.seed,
        latency_strokes=options.latency_strokes,
    )


def assemble_fold(models: FoldFacts, classifiers: FoldFacts, scores: Sequence[MethodScores]) -> FoldResult:
    """The fold's record from what its steps returned."""
    same = np.array_equal(models.scaler.minimum, classifiers.scaler.minimum) and np.array_equal(
        models.scaler.maximum, classifiers.scaler.maximum
    )
    if not same or models.n_evaluated != classifiers.n_evaluated:
        raise RuntimeError(f"Fold {models.novice}: the classifiers were not trained on the bundle's scaling.")
    return FoldResult(
        **models.split(),
        baseline=dict(classifiers.baseline or {}),
        train_seconds=round(models.seconds + classifiers.seconds, 3),
        methods=tuple(scores),
    )


def resolve_methods(
    methods: str | Sequence[str | FeedbackMethod], method_params: Mapping[str, Mapping[str, Any]] | None = None
) -> tuple[FeedbackMethod, ...]:
    """Method instances for names (expanded like ``--method``, configured by ``method_params``) and instances."""
    params = {k: dict(v) for k, v in (method_params or {}).items()}
    if isinstance(methods, str):
        methods = [methods]
    out: list[FeedbackMethod] = []
    for entry in methods:
        if isinstance(entry, FeedbackMethod):
            out.append(entry)
        else:
            out.extend(get_method(name, **params.get(name, {})) for name in expand_method_names(entry))
    names = [method.name for method in out]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise InputError(f"Method {quote(duplicates[0])} is given twice; give each method once (or rename it).")
    if not out:
        raise InputError("No method given; choose from " + ", ".join(sorted(METHODS)) + " or 'all'.")
    return tuple(out)
