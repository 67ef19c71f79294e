"""An oracle upper bound for single-change advice, on the protocol's own test folds.

Issue 13's D2 target asks the default NNFB's mean effectiveness over the six evaluation classifiers to be at least
ILP's + 0.05. This script measures how high *any* one-change advice inside the advice range can go on the same
strokes: per held-out novice stroke, an oracle tries every metric the default NNFB may change (the problem's
``mutable`` metrics: derived ones such as drill speed move only as a consequence) and ``--grid`` evenly spaced
target values across that metric's applied advice range (the default: the experts' 5th–95th percentile of the
fold's training table), plus the stroke unchanged and NNFB's and ILP's own targets (so the oracle is never below
either method on any stroke), and keeps the change that the most of the six evaluation classifiers call expert
(ties: the smallest change, L1 in scaled units). It *looks at the evaluation classifiers*: it is a ceiling, never
a method.

Definition and what is reused (nothing of the protocol is re-implemented):

- Folds, novices, seeds, the training of the bundle and of the six classifiers, and the seeded test-stroke
  subsample are the protocol's (:func:`~nnfb.evaluation.folds.choose_test_novices`,
  :func:`~nnfb.evaluation.steps.train_fold_models`, :func:`~nnfb.evaluation.steps.train_fold_classifiers`,
  ``FoldOptions(max_test_strokes=...)``), exactly as ``python -m nnfb benchmark --test-novices 5 --seed 0``.
- NNFB and ILP are run by :func:`~nnfb.evaluation.steps.search_part` and scored by
  :func:`~nnfb.evaluation.steps.score_targets`, as in the protocol.
- Every candidate is applied the protocol's way before a classifier sees it: :meth:`FeedbackProblem.finalise`
  (derived metrics recomputed; a change whose consequence leaves its advice range falls back to the stroke) and
  :func:`~nnfb.constraints.check_targets` (a broken target is never expert). Every oracle's chosen targets are
  then scored by :func:`~nnfb.evaluation.scoring.score_found` — the protocol's effectiveness (Eq. 8), advice
  quality and plausibility — and the script checks that this equals the oracle's own vote count.

Reported per fold and as the mean over folds: (a) ``oracle`` — the six-classifier mean effectiveness of the
most-votes change; (b) ``per_classifier`` — each classifier's own best change (the share of strokes for which
*some* change makes that classifier say expert; its mean over the six is a looser bound); (c) ``nnfb`` and
``ilp`` on the same strokes, and paired per-fold differences. Also: ``oracle on nnfb's metric`` (the best value
of the metric NNFB chose: what a better target value alone could give) and, on a smaller seeded sample
(``--c2-sample`` strokes per fold), a C = 2 ceiling (every pair of metrics on a ``--pair-grid`` × ``--pair-grid``
grid, every single metric on ``--grid``) next to the C = 1 ceiling, NNFB (C = 1), ILP and the library's NNFB with
C = 2 on the same strokes.

Usage (as run for ``benchmarks/results/advice_ceiling.json``; ``--sample 0``: every test stroke. D1's ~13,900
test strokes are sampled, 1,000 per fold by the protocol's own seeded subsample, to stay near ~10 min of CPU)::

    nice -n 5 .venv/bin/python benchmarks/advice_ceiling.py --data sample_data/tympanotomy.csv --sample 0 \\
        --c2-sample 200 --out /tmp/ceiling_d2.json          # 27.5 min wall at load 4-14 (2 cores, shared)
    nice -n 5 .venv/bin/python benchmarks/advice_ceiling.py --data sample_data/mastoidectomy.csv --sample 1000 \\
        --c2-sample 100 --out /tmp/ceiling_d1.json          # 40 min wall, ~10.5 min CPU, at load 11-15
    .venv/bin/python benchmarks/advice_ceiling.py --merge /tmp/ceiling_d2.json /tmp/ceiling_d1.json \\
        --out benchmarks/results/advice_ceiling.json        # joins the runs, prints the summary table

Each run prints one line per fold and its summary; ``--novices N03`` runs one fold, ``--grid`` sets the grid.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from itertools import combinations
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._common import markdown_table  # noqa: E402
from nnfb import FeedbackSettings, load_strokes  # noqa: E402
from nnfb.constraints import FeedbackProblem, changed_mask, check_targets  # noqa: E402
from nnfb.data import EXPERT  # noqa: E402
from nnfb.evaluation import steps  # noqa: E402  (the protocol's own fold steps)
from nnfb.evaluation.classifiers import CLASSIFIERS  # noqa: E402
from nnfb.evaluation.folds import choose_test_novices  # noqa: E402
from nnfb.evaluation.parallel import limited_threads  # noqa: E402
from nnfb.evaluation.scoring import score_found  # noqa: E402
from nnfb.feedback import method_rng  # noqa: E402
from nnfb.methods import get_method  # noqa: E402

CANDIDATE_ROWS = 250_000  # candidate strokes classified at once (memory: ~12 MB per 250K × 6 float64)


@dataclass(frozen=True)
class Named:
    """What :func:`score_found` needs of a method to score targets found elsewhere (no search: latency 0)."""

    name: str
    params: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class OracleTargets:
    """Raw targets (n, m) per oracle: ``votes`` (most classifiers; ``n_votes`` (n,) how many call it expert), one
    per classifier name, ``grid_only`` (the stroke and the grid, without the ``extra`` targets), ``must_change``
    (the stroke itself excluded) and one per restriction of ``allowed``."""

    votes: np.ndarray
    n_votes: np.ndarray
    per_classifier: dict[str, np.ndarray]
    grid_only: np.ndarray
    must_change: np.ndarray
    restricted: dict[str, np.ndarray]


def candidate_groups(
    problem: FeedbackProblem, grid: int, pair_grid: int | None = None
) -> list[tuple[tuple[int, ...], np.ndarray]]:
    """``(columns, grid)`` per group of metrics a change may set: each mutable metric with ``grid`` levels in [0, 1]
    of its advice range; with ``pair_grid``, also every pair of mutable metrics on a ``pair_grid``² grid."""
    mutable = np.flatnonzero(problem.mutable).tolist()
    groups: list[tuple[tuple[int, ...], np.ndarray]] = [((j,), np.linspace(0.0, 1.0, grid)[:, None]) for j in mutable]
    if pair_grid is not None:
        axes = np.linspace(0.0, 1.0, pair_grid)
        levels = np.stack(np.meshgrid(axes, axes, indexing="ij"), axis=-1).reshape(-1, 2)
        groups += [((i, j), levels) for i, j in combinations(mutable, 2)]
    return groups


def candidates_for(
    problem: FeedbackProblem, groups: Sequence[tuple[tuple[int, ...], np.ndarray]], extra: Sequence[np.ndarray]
) -> np.ndarray:
    """Raw candidate targets (n, K, m): the stroke itself, each of ``extra`` (n, m), then every group's grid
    across the per-stroke bounds of :meth:`FeedbackProblem.stroke_bounds` (a mutable metric: its advice range)."""
    X = problem.X
    lower, upper = problem.stroke_bounds()
    parts = [X[:, None, :], *(np.asarray(e, dtype=np.float64)[:, None, :] for e in extra)]
    for cols, levels in groups:
        c = list(cols)
        block = np.repeat(X[:, None, :], len(levels), axis=1)
        lo, hi = lower[:, c], upper[:, c]
        block[:, :, c] = lo[:, None, :] + levels[None, :, :] * (hi - lo)[:, None, :]
        parts.append(block)
    return np.concatenate(parts, axis=1)


def oracle_targets(
    problem: FeedbackProblem,
    classifiers: Mapping[str, Any],
    *,
    grid: int,
    pair_grid: int | None = None,
    extra: Sequence[np.ndarray] = (),
    allowed: Mapping[str, np.ndarray] | None = None,
    candidate_rows: int = CANDIDATE_ROWS,
) -> OracleTargets:
    """The oracles' raw targets for every stroke of ``problem`` (see the module): each candidate is finalised and
    checked as the protocol does, every classifier labels it, and per stroke the candidate with the most expert
    labels wins (ties: the smallest L1 change of the finalised target; the stroke itself has 0). Per classifier,
    the smallest change it labels expert (else the stroke). ``allowed[name]`` (n, m) restricts an oracle to the
    candidates whose direct changes are all allowed metrics of that stroke (the stroke itself always is)."""
    groups = candidate_groups(problem, grid, pair_grid)
    n, m = problem.X.shape
    c = problem.constraints
    names = list(classifiers)
    allowed = dict(allowed or {})
    probe = candidates_for(problem.take(slice(0, 1)), groups, [e[:1] for e in extra])
    k = probe.shape[1]
    step = max(1, candidate_rows // k)
    out = {key: problem.X.copy() for key in ("votes", "grid_only", "must_change", *names, *allowed)}
    n_votes = np.zeros(n, dtype=np.int64)
    for start in range(0, n, step):
        rows = slice(start, min(start + step, n))
        part = problem.take(rows)
        raw = candidates_for(part, groups, [e[rows] for e in extra])  # (r, K, m)
        r = raw.shape[0]
        flat = raw.reshape(r * k, m)
        base = FeedbackProblem(np.repeat(part.X, k, axis=0), c)
        final = base.finalise(flat)
        valid = np.array([reason is None for reason in check_targets(base, final)], dtype=bool)
        safe = np.where(valid[:, None], final, base.X)
        expert = {name: ((classifiers[name].predict(safe) == EXPERT) & valid).reshape(r, k) for name in names}
        votes = np.sum([expert[name] for name in names], axis=0).astype(np.int64)  # (r, K)
        size = np.where(valid, np.abs(final - base.X).sum(axis=1), np.inf).reshape(r, k)
        size[:, 0] = 0.0  # the stroke itself
        direct = (changed_mask(base.X, final) & ~c.derived[None, :]).reshape(r, k, m)
        idx = np.arange(r)
        scores = {"votes": votes, "grid_only": votes.copy()}
        scores["grid_only"][:, 1 : 1 + len(extra)] = -1  # the stroke and the grid only
        scores["must_change"] = np.where(direct.any(axis=2), votes, -1)
        for name in names:
            scores[name] = expert[name].astype(np.int64)
        for name, mask in allowed.items():
            ok = ~(direct & ~mask[rows][:, None, :]).any(axis=2)  # (r, K): every direct change allowed
            ok[:, 0] = True
            scores[name] = np.where(ok, votes, -1)
        for key, score in scores.items():
            chosen = best_of(score, size)
            out[key][rows] = raw[idx, chosen]
            if key == "votes":
                n_votes[rows] = votes[idx, chosen]
    return OracleTargets(
        votes=out["votes"],
        n_votes=n_votes,
        per_classifier={name: out[name] for name in names},
        grid_only=out["grid_only"],
        must_change=out["must_change"],
        restricted={name: out[name] for name in allowed},
    )


def best_of(score: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Per row of (r, K) ``score``, the column with the highest score; ties to the smallest ``size``, then the first."""
    return np.where(score == score.max(axis=1, keepdims=True), size, np.inf).argmin(axis=1)


def scored(name: str, model: Any, problem: FeedbackProblem, X_raw: np.ndarray, classifiers: Any, y_train: Any) -> Any:
    """``score_found`` (the protocol's scoring) of targets found by an oracle."""
    return score_found(
        Named(name),  # type: ignore[arg-type]  # score_found reads name and params only when latency_strokes is 0
        model,
        problem,
        X_raw,
        np.zeros(problem.n_strokes),
        classifiers,
        y_train,
        seed=0,
        latency_strokes=0,
    )


def summary_of(scores: Any) -> dict[str, Any]:
    return {
        "mean": round(float(scores.mean_effectiveness), 4),
        "effectiveness": {k: round(float(v), 4) for k, v in scores.effectiveness.items()},
        "violations": scores.violations,
        "mean_changes": round(float(scores.mean_changes), 3),
        "median_change_iqr": None if not np.isfinite(scores.median_change_iqr) else round(scores.median_change_iqr, 3),
        "share_inside_experts": None
        if not np.isfinite(scores.share_inside_experts)
        else round(scores.share_inside_experts, 3),
        "plausibility": round(float(scores.plausibility), 4),
        "own_share_expert": round(float(scores.own_share_expert), 4),
    }


def changed_metric_counts(problem: FeedbackProblem, X_raw: np.ndarray) -> dict[str, int]:
    """How many targets change each metric directly (after finalising; "none" for no change)."""
    final = problem.finalise(X_raw)
    direct = changed_mask(problem.X, final) & ~problem.constraints.derived[None, :]
    names = problem.constraints.feature_names
    counts = {"none": int((~direct.any(axis=1)).sum())}
    for j, name in enumerate(names):
        if direct[:, j].any():
            counts[name] = int(direct[:, j].sum())
    return counts


def run_fold(table: Any, novice: str, args: argparse.Namespace) -> dict[str, Any]:
    started = time.perf_counter()
    nnfb, ilp = get_method("nnfb"), get_method("ilp")
    options = steps.FoldOptions(
        settings=FeedbackSettings(max_changes=1), max_test_strokes=args.sample or None, latency_strokes=0
    )
    with limited_threads(1):
        models = steps.train_fold_models(table, novice, [nnfb, ilp], options)
        classifiers = steps.train_fold_classifiers(table, novice, options)
        trained = time.perf_counter() - started
        model = models.bundle.model("nn")
        problem = models.problem_for(nnfb)
        assert problem is models.problem_for(ilp)
        found, methods = {}, {}
        for method in (nnfb, ilp):
            part = steps.search_part(models, method, 0, models.n_evaluated)
            found[method.name] = part.X_f
            methods[method.name] = steps.score_targets(models, classifiers, method, [part], options)
        searched = time.perf_counter() - started
        final_nnfb = problem.finalise(found["nnfb"])
        on_nnfb = changed_mask(problem.X, final_nnfb) & ~problem.constraints.derived[None, :]
        clf, y_train = classifiers.classifiers, classifiers.y_train
        oracle = oracle_targets(
            problem,
            clf,
            grid=args.grid,
            extra=[found["nnfb"], found["ilp"]],
            allowed={"nnfb_metric": on_nnfb},
        )
        ceiling = scored("oracle", model, problem, oracle.votes, clf, y_train)
        if abs(ceiling.mean_effectiveness - oracle.n_votes.mean() / len(clf)) > 1e-9:
            raise SystemExit(f"{novice}: score_found disagrees with the oracle's votes")
        per = {
            name: scored(f"oracle-{name}", model, problem, X, clf, y_train) for name, X in oracle.per_classifier.items()
        }
        per_classifier = {name: round(float(s.effectiveness[name]), 4) for name, s in per.items()}
        on_metric = scored("oracle-nnfb-metric", model, problem, oracle.restricted["nnfb_metric"], clf, y_train)
        grid_score = scored("oracle-grid-only", model, problem, oracle.grid_only, clf, y_train)
        must = scored("oracle-must-change", model, problem, oracle.must_change, clf, y_train)
        oracled = time.perf_counter() - started
        fold: dict[str, Any] = {
            "novice": novice,
            "n_test": models.facts.n_test,
            "n_evaluated": models.n_evaluated,
            "unchanged": round(float(np.mean(list((classifiers.facts.baseline or {}).values()))), 4),
            "nnfb": summary_of(methods["nnfb"]),
            "ilp": summary_of(methods["ilp"]),
            "oracle": summary_of(ceiling),
            "oracle_votes": {str(v): int((oracle.n_votes == v).sum()) for v in range(len(clf) + 1)},
            "oracle_metric": changed_metric_counts(problem, oracle.votes),
            "nnfb_metric": changed_metric_counts(problem, found["nnfb"]),
            "per_classifier": {**per_classifier, "mean": round(float(np.mean(list(per_classifier.values()))), 4)},
            "oracle_on_nnfb_metric": summary_of(on_metric),
            "oracle_grid_only": round(float(grid_score.mean_effectiveness), 4),
            "oracle_must_change": summary_of(must),
            "seconds": {"train": round(trained, 1), "search": round(searched - trained, 1)},
        }
        if args.c2_sample:
            fold["c2"] = c2_fold(models, problem, clf, y_train, found, args)
        fold["seconds"]["oracle"] = round(oracled - searched, 1)
        fold["seconds"]["total"] = round(time.perf_counter() - started, 1)
    return fold


def c2_fold(
    models: Any, problem: FeedbackProblem, clf: Any, y_train: Any, found: dict, args: argparse.Namespace
) -> dict:
    """C = 1 and C = 2 ceilings, NNFB (C = 1 and 2) and ILP on a seeded sample of the fold's evaluated strokes."""
    started = time.perf_counter()
    n = problem.n_strokes
    rows = np.arange(n)
    if n > args.c2_sample:
        rows = np.sort(np.random.default_rng([models.facts.seed, 2]).choice(n, size=args.c2_sample, replace=False))
    model = models.bundle.model("nn")
    one = problem.take(rows)
    two = FeedbackProblem(one.X, models.bundle.constraints(FeedbackSettings(max_changes=2)))
    extra = [found["nnfb"][rows], found["ilp"][rows]]
    nnfb2 = get_method("nnfb")
    X_nnfb2 = nnfb2.search(model, two, method_rng(models.facts.seed, nnfb2.name)).X_f
    c1 = oracle_targets(one, clf, grid=args.grid, pair_grid=None, extra=extra)
    c2 = oracle_targets(two, clf, grid=args.grid, pair_grid=args.pair_grid, extra=[*extra, X_nnfb2])
    out = {
        "n_strokes": int(len(rows)),
        "nnfb": summary_of(scored("nnfb", model, one, found["nnfb"][rows], clf, y_train)),
        "ilp": summary_of(scored("ilp", model, one, found["ilp"][rows], clf, y_train)),
        "nnfb_c2": summary_of(scored("nnfb-c2", model, two, X_nnfb2, clf, y_train)),
        "oracle_c1": summary_of(scored("oracle", model, one, c1.votes, clf, y_train)),
        "oracle_c2": summary_of(scored("oracle-c2", model, two, c2.votes, clf, y_train)),
        "oracle_c2_metric": changed_metric_counts(two, c2.votes),
    }
    per2 = {
        name: float(scored(name, model, two, X, clf, y_train).effectiveness[name])
        for name, X in c2.per_classifier.items()
    }
    out["per_classifier_c2"] = {
        **{k: round(v, 4) for k, v in per2.items()},
        "mean": round(float(np.mean(list(per2.values()))), 4),
    }
    out["seconds"] = round(time.perf_counter() - started, 1)
    return out


def mean_over(folds: list[dict], *path: str) -> float:
    values = []
    for fold in folds:
        value: Any = fold
        for key in path:
            value = value[key]
        values.append(float(value))
    return round(float(np.mean(values)), 4)


def paired(folds: list[dict], a: Sequence[str], b: Sequence[str]) -> dict[str, float]:
    def get(fold: dict, path: Sequence[str]) -> float:
        value: Any = fold
        for key in path:
            value = value[key]
        return float(value)

    diffs = [get(f, a) - get(f, b) for f in folds]
    return {"mean": round(float(np.mean(diffs)), 4), "min": round(min(diffs), 4), "max": round(max(diffs), 4)}


def summarise(folds: list[dict]) -> dict[str, Any]:
    """Means over folds and paired per-fold differences."""
    out: dict[str, Any] = {
        "unchanged": mean_over(folds, "unchanged"),
        "nnfb": mean_over(folds, "nnfb", "mean"),
        "ilp": mean_over(folds, "ilp", "mean"),
        "ilp_plus_0.05": round(mean_over(folds, "ilp", "mean") + 0.05, 4),
        "oracle": mean_over(folds, "oracle", "mean"),
        "oracle_grid_only": mean_over(folds, "oracle_grid_only"),
        "per_classifier": {k: mean_over(folds, "per_classifier", k) for k in [*CLASSIFIERS, "mean"]},
        "oracle_by_classifier": {k: mean_over(folds, "oracle", "effectiveness", k) for k in CLASSIFIERS},
        "nnfb_by_classifier": {k: mean_over(folds, "nnfb", "effectiveness", k) for k in CLASSIFIERS},
        "ilp_by_classifier": {k: mean_over(folds, "ilp", "effectiveness", k) for k in CLASSIFIERS},
        "oracle_on_nnfb_metric": mean_over(folds, "oracle_on_nnfb_metric", "mean"),
        "oracle_must_change": mean_over(folds, "oracle_must_change", "mean"),
        "nnfb_minus_ilp": paired(folds, ("nnfb", "mean"), ("ilp", "mean")),
        "oracle_minus_ilp": paired(folds, ("oracle", "mean"), ("ilp", "mean")),
        "oracle_minus_nnfb": paired(folds, ("oracle", "mean"), ("nnfb", "mean")),
        "oracle_median_change_iqr": mean_over(folds, "oracle", "median_change_iqr"),
        "n_evaluated": int(sum(f["n_evaluated"] for f in folds)),
        "n_test": int(sum(f["n_test"] for f in folds)),
    }
    if all("c2" in f for f in folds):
        out["c2"] = {
            key: mean_over(folds, "c2", key, "mean") for key in ("nnfb", "ilp", "nnfb_c2", "oracle_c1", "oracle_c2")
        }
        out["c2"]["per_classifier_c2"] = mean_over(folds, "c2", "per_classifier_c2", "mean")
        out["c2"]["n_strokes"] = int(sum(f["c2"]["n_strokes"] for f in folds))
        out["c2"]["oracle_c2_minus_c1"] = paired(folds, ("c2", "oracle_c2", "mean"), ("c2", "oracle_c1", "mean"))
    return out


TABLE_HEADER = (
    "procedure",
    "strokes",
    "ILP",
    "NNFB",
    "ILP + 0.05",
    "ceiling (most of 6)",
    "− ILP (min … max)",
    "per-classifier ceiling",
    "best value of NNFB's metric",
    "C = 2 sample: C = 1 / C = 2 ceiling, NNFB C = 2",
)


def table_lines(runs: list[dict]) -> list[str]:
    """A markdown table of the runs' means over folds (six-classifier mean effectiveness)."""
    rows = []
    for run in runs:
        s = run["summary"]
        d = s["oracle_minus_ilp"]
        c2 = s.get("c2")
        c2_text = (
            f"{c2['oracle_c1']:.3f} / {c2['oracle_c2']:.3f}, {c2['nnfb_c2']:.3f} ({c2['n_strokes']} strokes)"
            if c2
            else "–"
        )
        cells = [run["dataset"], f"{s['n_evaluated']} of {s['n_test']}"]
        cells += [f"{s[key]:.3f}" for key in ("ilp", "nnfb", "ilp_plus_0.05", "oracle")]
        cells.append(f"{d['mean']:+.3f} ({d['min']:+.3f} … {d['max']:+.3f})")
        cells += [f"{v:.3f}" for v in (s["per_classifier"]["mean"], s["oracle_on_nnfb_metric"])]
        rows.append([*cells, c2_text])
    return markdown_table(TABLE_HEADER, rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default="sample_data/tympanotomy.csv")
    ap.add_argument("--test-novices", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--novices", default=None, help="comma-separated subset of the protocol's test novices (a quick run)"
    )
    ap.add_argument(
        "--sample", type=int, default=0, help="test strokes per fold (the protocol's seeded subsample); 0: all"
    )
    ap.add_argument("--grid", type=int, default=101, help="target values per metric across its advice range")
    ap.add_argument("--pair-grid", type=int, default=15, help="values per metric of a pair for the C = 2 ceiling")
    ap.add_argument("--c2-sample", type=int, default=0, help="strokes per fold for the C = 2 ceiling (0: not measured)")
    ap.add_argument("--merge", nargs="*", default=[], help="earlier outputs to join into --out (no new run)")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    if args.merge:
        merged = {"format": "nnfb-advice-ceiling", "runs": []}
        for path in args.merge:
            merged["runs"] += json.loads(Path(path).read_text(encoding="utf-8"))["runs"]
        text = json.dumps(merged, indent=1) + "\n"
        if args.out:
            Path(args.out).write_text(text, encoding="utf-8")
        for line in table_lines(merged["runs"]):
            print(line)
        return
    started, cpu_started = time.perf_counter(), time.process_time()
    load_before = os.getloadavg()
    table = load_strokes(ROOT / args.data, require_labels=True)
    novices = choose_test_novices(table, args.test_novices, args.seed)
    if args.novices:
        wanted = args.novices.split(",")
        if not set(wanted) <= set(novices):
            ap.error(f"--novices must be among the protocol's test novices {list(novices)}")
        novices = tuple(n for n in novices if n in wanted)
    folds = []
    for novice in novices:
        fold = run_fold(table, novice, args)
        folds.append(fold)
        short = {k: fold[k]["mean"] for k in ("nnfb", "ilp", "oracle")}
        print(
            json.dumps(
                {
                    "novice": novice,
                    **short,
                    "per_classifier": fold["per_classifier"]["mean"],
                    "c2": {k: v["mean"] for k, v in fold.get("c2", {}).items() if isinstance(v, dict) and "mean" in v},
                    "seconds": fold["seconds"],
                }
            ),
            flush=True,
        )
    run = {
        "dataset": Path(args.data).stem,
        "command": " ".join(["benchmarks/advice_ceiling.py", *sys.argv[1:]]),
        "config": {
            "test_novices": list(novices),
            "seed": args.seed,
            "sample": args.sample or None,
            "grid": args.grid,
            "pair_grid": args.pair_grid,
            "c2_sample": args.c2_sample or None,
            "settings": FeedbackSettings(max_changes=1).to_dict(),
        },
        "folds": folds,
        "summary": summarise(folds),
        "seconds": round(time.perf_counter() - started, 1),
        "cpu_seconds": round(time.process_time() - cpu_started, 1),
        "load_average": {"start": [round(v, 2) for v in load_before], "end": [round(v, 2) for v in os.getloadavg()]},
    }
    print(json.dumps(run["summary"], indent=1))
    if args.out:
        Path(args.out).write_text(
            json.dumps({"format": "nnfb-advice-ceiling", "runs": [run]}, indent=1) + "\n", encoding="utf-8"
        )


if __name__ == "__main__":
    main()
