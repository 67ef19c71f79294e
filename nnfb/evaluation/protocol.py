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

A fold is made of steps that are functions of the data, the novice, the seed and the parameters only, so a fold's
numbers do not depend on where or how they run: :func:`train_fold_models` (the bundle and the problems its
methods search), :func:`train_fold_classifiers` (the six classifiers, on the same scaling), :func:`search_part`
(one method on a contiguous part of the test strokes) and :func:`score_targets` (one method's targets, all parts
joined, scored). :func:`evaluate_fold` runs them in turn with one part per method; folds run at once through
joblib (``n_jobs``, :mod:`nnfb.evaluation.parallel`), or on a Dask cluster (``client``,
:mod:`nnfb.evaluation.cluster`), which also splits each method's strokes into parts of about ``chunk_strokes``
— only at multiples of the method's :attr:`~nnfb.methods.base.FeedbackMethod.batch_block`, so that every target,
and with it every table, is the one a local run computes. Timings do depend on how busy the machines are.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from nnfb.bundle import ModelBundle, train_bundle
from nnfb.constraints import FeedbackProblem, FeedbackSettings, changed_mask, check_targets
from nnfb.data import EXPERT, StrokeTable
from nnfb.errors import InputError
from nnfb.evaluation.classifiers import CLASSIFIERS, describe_classifiers, train_classifiers
from nnfb.evaluation.folds import MAJORITY, choose_test_novices, fold_seed, participants_of
from nnfb.evaluation.parallel import Progress, limited_threads, parallel_folds
from nnfb.evaluation.results import FoldResult, MethodScores, ProtocolResult
from nnfb.feedback import method_rng
from nnfb.methods import METHODS, PROTOCOL_METHODS, FeedbackMethod, expand_method_names, get_method
from nnfb.params import check_param
from nnfb.results import NOVICE_THRESHOLD
from nnfb.scaling import RangeScaler
from nnfb.text import quote

PLAUSIBILITY_NEIGHBOURS = 10  # x_f is plausible when most of its 10 nearest training strokes are expert
DEFAULT_CHUNK_STROKES = 500  # test strokes per search task on a cluster (a few seconds of RI/SV/ILP each)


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
class FoldFacts:
    """What a fold's training step records (small: it travels from a cluster's worker to the caller)."""

    novice: str
    seed: int
    n_train: int
    n_test: int
    n_evaluated: int
    train_participants: tuple[str, ...]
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
    seed, train_rows, test_rows, evaluated = fold_rows(table, novice, options)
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
    facts = FoldFacts(
        novice=novice,
        seed=seed,
        n_train=int(train_rows.size),
        n_test=int(test_rows.size),
        n_evaluated=int(evaluated.size),
        train_participants=tuple(sorted(set(participants[train_rows].tolist()))),
        seconds=time.perf_counter() - started,
        scaler=bundle.scaler,
    )
    return FoldModels(facts=facts, kinds=kinds, bundle=bundle, problems=problems)


def train_fold_classifiers(table: StrokeTable, novice: str, options: FoldOptions) -> FoldClassifiers:
    """Step 2 of a fold (independent of step 1): the six evaluation classifiers on the scaled training strokes.

    The scaling is fitted here as :func:`~nnfb.bundle.train_bundle` fits it (min–max of the training strokes), so
    that both steps can run at once; :func:`assemble_fold` checks that they agree.
    """
    seed, train_rows, test_rows, evaluated = fold_rows(table, novice, options)
    started = time.perf_counter()
    X = table.X
    scaler = RangeScaler.fit(X[train_rows], table.feature_names)
    y_train = np.asarray(table.labels)[train_rows]
    classifiers = train_classifiers(
        scaler.transform(X[train_rows]), y_train, random_state=seed, svm_train_size=options.svm_train_size
    )
    X_test = scaler.transform(X[evaluated])
    baseline = {name: float(np.mean(c.predict(X_test) == EXPERT)) for name, c in classifiers.items()}
    facts = FoldFacts(
        novice=novice,
        seed=seed,
        n_train=int(train_rows.size),
        n_test=int(test_rows.size),
        n_evaluated=int(evaluated.size),
        train_participants=(),
        seconds=time.perf_counter() - started,
        scaler=scaler,
        baseline=baseline,
    )
    return FoldClassifiers(facts=facts, classifiers=classifiers, y_train=y_train)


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
    return _scores(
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
        novice=models.novice,
        seed=models.seed,
        n_train=models.n_train,
        n_test=models.n_test,
        n_evaluated=models.n_evaluated,
        train_participants=models.train_participants,
        baseline=dict(classifiers.baseline or {}),
        train_seconds=round(models.seconds + classifiers.seconds, 3),
        methods=tuple(scores),
    )


def score_method(
    method: FeedbackMethod,
    bundle: ModelBundle,
    problem: FeedbackProblem,
    classifiers: Mapping[str, Any],
    y_train: np.ndarray,
    *,
    seed: int,
    latency_strokes: int,
) -> MethodScores:
    """Run ``method`` on every stroke of ``problem`` and score its targets (violations counted, not raised)."""
    model = bundle.model(method.model_kind)
    output = method.search(model, problem, method_rng(seed, method.name))
    return _scores(
        method,
        model,
        problem,
        np.asarray(output.X_f, dtype=np.float64),
        np.asarray(output.seconds, dtype=np.float64),
        classifiers,
        y_train,
        seed=seed,
        latency_strokes=latency_strokes,
    )


def _scores(
    method: FeedbackMethod,
    model: Any,
    problem: FeedbackProblem,
    X_found: np.ndarray,
    seconds: np.ndarray,
    classifiers: Mapping[str, Any],
    y_train: np.ndarray,
    *,
    seed: int,
    latency_strokes: int,
) -> MethodScores:
    """Score a method's raw targets ``X_found`` for every stroke of ``problem`` (violations counted, not raised)."""
    X_f = problem.finalise(X_found)
    reasons = check_targets(problem, X_f)
    valid = np.array([r is None for r in reasons], dtype=bool)
    # A broken target is neither expert nor plausible; its values may be non-finite, so classify a safe stand-in.
    X_safe = np.where(valid[:, None], X_f, problem.X) if X_f.shape == problem.X.shape else problem.X
    effectiveness = {
        name: float(np.mean((classifier.predict(X_safe) == EXPERT) & valid)) for name, classifier in classifiers.items()
    }
    neighbours = classifiers["KNN"].kneighbors(X_safe, n_neighbors=PLAUSIBILITY_NEIGHBOURS, return_distance=False)
    plausible = (y_train[neighbours] == EXPERT).mean(axis=1) > MAJORITY
    if X_f.shape == problem.X.shape:
        changes = (changed_mask(problem.X, X_f) & ~problem.constraints.derived[None, :]).sum(axis=1)  # direct only
        l1 = np.abs(X_f - problem.X).sum(axis=1)
    else:
        changes = l1 = np.full(problem.n_strokes, np.nan)
    p_after = model.expert_probability(X_safe)
    advice = advice_quality(problem, X_safe, valid)
    latency = _single_stroke_latency(method, model, problem, seed, latency_strokes)
    return MethodScores(
        method=method.name,
        params=dict(method.params),
        n_strokes=problem.n_strokes,
        effectiveness=effectiveness,
        seconds_mean=float(seconds.mean()) if seconds.size else float("nan"),
        seconds_std=float(seconds.std()) if seconds.size else float("nan"),
        latency_mean=float(latency.mean()) if latency.size else float("nan"),
        latency_std=float(latency.std()) if latency.size else float("nan"),
        mean_changes=float(np.mean(changes)) if problem.n_strokes else float("nan"),
        mean_l1=float(np.mean(l1)) if problem.n_strokes else float("nan"),
        violations=int((~valid).sum()),
        violation_examples=tuple(sorted({r for r in reasons if r is not None}))[:3],
        plausibility=float(np.mean(plausible & valid)),
        own_share_expert=float(np.mean((p_after >= NOVICE_THRESHOLD) & valid)),
        own_mean_p_after=float(np.mean(p_after)),
        **advice,
    )


def advice_quality(problem: FeedbackProblem, X_f: np.ndarray, valid: np.ndarray) -> dict[str, float]:
    """How realistic the suggested values are, over every value a method changed directly (derived ones aside):

    ``share_inside_experts`` — inside the experts' 5th–95th percentile of the training data (whatever range the
    method searched); ``share_on_edge`` — exactly on an edge of the range the method searched; and
    ``median_change_iqr`` — the median |change| in units of the experts' inter-quartile range of that metric.
    NaN when the model records no expert strokes or nothing changed.
    """
    c = problem.constraints
    nan = float("nan")
    if c.expert_quantiles is None:
        return {"share_inside_experts": nan, "share_on_edge": nan, "median_change_iqr": nan}
    q = c.expert_quantiles
    levels = np.linspace(0.0, 1.0, q.shape[0])

    def at(level: float) -> np.ndarray:
        return np.array([np.interp(level, levels, q[:, j]) for j in range(q.shape[1])])

    lo, hi, iqr = at(0.05), at(0.95), at(0.75) - at(0.25)
    changed = changed_mask(problem.X, X_f) & ~c.derived[None, :] & valid[:, None]
    rows, cols = np.nonzero(changed)
    if rows.size == 0:
        return {"share_inside_experts": nan, "share_on_edge": nan, "median_change_iqr": nan}
    values = X_f[rows, cols]
    tol = 1e-9 * np.maximum(1.0, np.abs(values))
    inside = (values >= lo[cols] - tol) & (values <= hi[cols] + tol)
    edge = (np.abs(values - c.lower[cols]) <= tol) | (np.abs(values - c.upper[cols]) <= tol)
    size = np.abs(values - problem.X[rows, cols]) / np.where(iqr[cols] > 0, iqr[cols], np.nan)
    return {
        "share_inside_experts": float(inside.mean()),
        "share_on_edge": float(edge.mean()),
        "median_change_iqr": float(np.nanmedian(size)) if np.isfinite(size).any() else nan,
    }


def _single_stroke_latency(
    method: FeedbackMethod, model: Any, problem: FeedbackProblem, seed: int, k: int
) -> np.ndarray:
    """Wall-clock seconds of searching each of the first ``k`` strokes alone (what a trainee waits in real time)."""
    times: list[float] = []
    rng = method_rng(seed + 1, method.name)
    for i in range(min(k, problem.n_strokes)):
        started = time.perf_counter()
        method.search(model, problem.take(slice(i, i + 1)), rng)
        times.append(time.perf_counter() - started)
    return np.asarray(times)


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
        progress(0, total, f"{len(novices)} fold(s): {', '.join(novices)}")
        done = [0]

        def report(message: str) -> None:
            done[0] += 1
            progress(done[0], total, message)

        folds = [evaluate_fold(table, novice, instances, options, report=report) for novice in novices]
    else:
        progress(0, total, f"{len(novices)} fold(s): {', '.join(novices)}")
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


__all__ = [
    "DEFAULT_CHUNK_STROKES",
    "PLAUSIBILITY_NEIGHBOURS",
    "FoldClassifiers",
    "FoldFacts",
    "FoldModels",
    "FoldOptions",
    "SearchPart",
    "assemble_fold",
    "evaluate_fold",
    "fold_kinds",
    "fold_rows",
    "method_parts",
    "resolve_methods",
    "run_protocol",
    "score_method",
    "score_targets",
    "search_part",
    "train_fold_classifiers",
    "train_fold_models",
]
