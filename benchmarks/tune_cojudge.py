"""Does the bundle's own random forest, as a co-judge of NNFB's candidates, give advice that transfers better?

Issue 13's unmet target is D2 (tympanotomy): the default NNFB's mean effectiveness over the six evaluation
classifiers must be at least ILP's + 0.05. An oracle ceiling (``benchmarks/advice_ceiling.py``) found the headroom
mostly in the *choice of metric*, and that the bundle's network calls expert only 76 % of the oracle's targets: a
better judge is needed. ILP, which does well on D2, is judged by the bundle's forest. This script rates NNFB's
candidates with both of the bundle's models — the network (calibrated H) and the forest (expert probability; the
bundle's own, trained by :func:`~nnfb.bundle.train_bundle` on the fold's training table) — and compares selection
rules. The six evaluation classifiers only score the rules' targets; no rule looks at them.

Folds: the tuning novices (N02, N05, N11 by default; never the protocol's test novices N03, N04, N06, N07, N10
unless ``--novices`` names them, for a report after the rule below has been met), each held out in turn, with the
protocol's fold code (:func:`~nnfb.evaluation.steps.train_fold_models`, ``train_fold_classifiers``,
``search_part``, ``score_targets`` — the protocol's ``finalise``/``check_targets``/``score_found``).

Candidates, per stroke, as the default NNFB builds them (:func:`nnfb.advice.select` at C = 1): every metric NNFB
may set (the problem's ``mutable`` metrics) at ``--grid`` evenly spaced values across its advice bounds
(:meth:`FeedbackProblem.advice_bounds`), derived metrics recomputed by the constraints' relations
(:meth:`Constraints.with_consequences`), a candidate allowed only if every moved value stays inside its bounds and
no frozen metric moves; plus the library's own NNFB target (so rule (a) is in the set). Each is rated: ``q`` =
log H_nn + β·typicality (β = 0.1, the default), ``H_rf`` = the forest's expert probability, size in experts' IQRs.

Rules (λ = 0 throughout; "improves": the network's margin rises, as the library requires):

- ``nnfb (library)``: the library's default NNFB (``search_part``); ``nnfb (grid)``: the library's decision
  (the best ``q`` among candidates that reach H ≥ 0.5, else the best ``q`` among those that improve) on this
  grid without the library's target — a check that the candidate set reproduces it;
- ``b: rf-veto``: the library's decision among candidates the forest also calls expert (H_rf ≥ 0.5), else (a);
- ``c: +w·log H_rf``: the highest q + w·log(H_rf + 1e-3) among improving candidates, w ∈ {0.5, 1, 2};
- ``c': reach first``: as (c) with w = 1, but the library's preference for candidates the network calls expert
  (the best score among those, else among improving ones); ``c, forest on top 10``: as (c) with w = 1, the
  forest asked only about each stroke's 10 best candidates by q (a tenth of the forest's cost);
- ``d: smallest both``: the smallest change both call expert (ties: highest q), else (a);
- ``e1: soft vote``: the highest log((H_nn + H_rf)/2) + β·typicality (the two models' averaged probability, the
  usual soft-voting ensemble); ``e2: maximin``: the highest min(log H_nn, log H_rf) + β·typicality (a target both
  judges must like: robust when the judges disagree); ``e3: rf alone``: the highest log(H_rf + 1e-3) + β·typ
  among allowed candidates (is the network needed at all?).

Rule for a promising result: ≥ +0.02 over the library's default in mean-of-6 on D2's tuning folds; then D1's
tuning folds (no worse than −0.005); only then D2's test folds (a report, nothing tuned on them).

Usage (as run for ``benchmarks/results/tune_cojudge.json``; ~15–40 s per D2 fold-seed, ~1–2 min per D1 one, at
load 2–7 on 2 shared cores)::

    nice -n 5 .venv/bin/python benchmarks/tune_cojudge.py --data sample_data/tympanotomy.csv --seeds 0,1,2 \
        --out /tmp/cj_d2s.json
    nice -n 5 .venv/bin/python benchmarks/tune_cojudge.py --data sample_data/tympanotomy.csv --seeds 3,4 \
        --out /tmp/cj_d2s34.json
    nice -n 5 .venv/bin/python benchmarks/tune_cojudge.py --data sample_data/tympanotomy.csv \
        --novices N01,N08,N09,N12 --seeds 0,1,2 --out /tmp/cj_d2e.json     # D2's other non-test novices
    nice -n 5 .venv/bin/python benchmarks/tune_cojudge.py --data sample_data/mastoidectomy.csv --seeds 0,1,2 \
        --out /tmp/cj_d1s.json
    .venv/bin/python benchmarks/tune_cojudge.py --merge /tmp/cj_d2s.json /tmp/cj_d2s34.json /tmp/cj_d2e.json \
        /tmp/cj_d1s.json --out benchmarks/results/tune_cojudge.json          # the tables of every merged row

Each fold also times the forest on its candidates (``cost``): a batch of ``--cost-strokes`` strokes' candidates
(the fold's strokes repeated if it has fewer) and single strokes (median over 50).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tune_network import network_trainer  # noqa: E402  # benchmarks/, the script's own folder

from benchmarks._common import markdown_table  # noqa: E402
from nnfb import FeedbackSettings, load_strokes  # noqa: E402
from nnfb.advice import ExpertProfile, log_confidence  # noqa: E402
from nnfb.constraints import FeedbackProblem, changed_mask  # noqa: E402
from nnfb.evaluation import steps  # noqa: E402  (the protocol's own fold steps)
from nnfb.evaluation.parallel import limited_threads  # noqa: E402
from nnfb.methods import get_method  # noqa: E402
from nnfb.results import NOVICE_THRESHOLD  # noqa: E402

MARGIN_FLOOR = float(np.log(NOVICE_THRESHOLD / (1 - NOVICE_THRESHOLD)))
EPS = 1e-3
BETA = 0.1
SCREEN = 10  # candidates per stroke the screened variant of (c) asks the forest about


def rate_candidates(problem: FeedbackProblem, network: Any, grid: int, extra: np.ndarray) -> dict[str, np.ndarray]:
    """The candidates (K, n, m) of every stroke of ``problem`` as the default NNFB builds them at C = 1 (see the
    module), the last one ``extra`` (n, m), and what the network says of each: allowed, margin, typicality, size."""
    c = problem.constraints
    x0 = problem.X
    n, m = x0.shape
    lower, upper = problem.advice_bounds()
    changeable = np.asarray(problem.mutable, dtype=bool)
    dependants = np.zeros((m, m), dtype=bool) if c.dependants is None else np.asarray(c.dependants, dtype=bool)
    derived = dependants.any(axis=0)
    frozen = np.zeros(m, dtype=bool) if c.frozen_derived is None else np.asarray(c.frozen_derived, dtype=bool)
    fixed = ~changeable & ~derived
    profile = ExpertProfile.from_table(c.expert_quantiles)
    apply = c.with_consequences if c.relations is not None else (lambda base, cand: cand)
    fractions = np.linspace(0.0, 1.0, grid)
    out: dict[str, list[np.ndarray]] = {k: [] for k in ("cands", "ok", "margin", "typical", "size", "metric")}

    def evaluate(block: np.ndarray, cols: list[int], metric: np.ndarray) -> None:
        # The library's evaluate() in nnfb/advice.py, for a block that differs from x0 in ``cols`` only.
        moved = sorted(set(cols) | {int(d) for j in cols for d in np.flatnonzero(dependants[j])})
        if derived.any():
            block = apply(x0, block)
        sub, start = block[:, :, moved], x0[None][:, :, moved]
        changed = np.abs(sub - start) > 1e-9
        inside = (sub >= lower[None][:, :, moved] - 1e-9) & (sub <= upper[None][:, :, moved] + 1e-9)
        ok = (~changed | inside).all(axis=2)
        ok &= ~(changed & (frozen | fixed)[moved][None, None, :]).any(axis=2)
        direct = changed & changeable[moved][None, None, :]
        count = direct.sum(axis=2)
        ok &= (count >= 1) & (count <= 1)
        out["cands"].append(block)
        out["ok"].append(ok)
        out["margin"].append(network.margins(x0, block, cols=moved))
        out["typical"].append(np.where(changed, profile.typicality_of(sub, moved), 0.0).sum(axis=2))
        out["size"].append((np.abs(sub - start) * direct / profile.iqr[moved][None, None, :]).sum(axis=2))
        out["metric"].append(np.broadcast_to(metric, ok.shape))

    for j in np.flatnonzero(changeable):
        block = np.repeat(x0[None], grid, axis=0)
        block[:, :, j] = lower[None, :, j] + fractions[:, None] * (upper[:, j] - lower[:, j])[None]
        evaluate(block, [int(j)], np.full(n, int(j)))
    # The library's own target: its metric is the one it changed directly (-1: none).
    direct = changed_mask(x0, extra) & changeable[None, :]
    evaluate(extra[None].astype(np.float64), list(range(m)), np.where(direct.any(axis=1), direct.argmax(axis=1), -1))
    rated = {k: np.concatenate(v) for k, v in out.items()}
    rated["base_margin"] = network.margin(x0)
    return rated


def library_pick(q: np.ndarray, improves: np.ndarray, reaches: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The library's decision at λ = 0 (``_decide``): the best q among reaching candidates, else among improving
    ones. Returns (index (n,), found (n,))."""
    best_reach = np.where(reaches, q, -np.inf).argmax(axis=0)
    best_improve = np.where(improves, q, -np.inf).argmax(axis=0)
    pick = np.where(reaches.any(axis=0), best_reach, best_improve)
    return pick, improves.any(axis=0)


def argmax_where(score: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.where(mask, score, -np.inf).argmax(axis=0), mask.any(axis=0)


def rule_targets(rated: dict[str, np.ndarray], p_rf: np.ndarray, x0: np.ndarray) -> dict[str, np.ndarray]:
    """Every rule's raw targets (n, m) from the rated candidates (K, n) and the forest's probabilities (K, n)."""
    K, n = rated["ok"].shape
    rows = np.arange(n)
    grid_only = np.ones((K, 1), dtype=bool)
    grid_only[-1] = False  # the last candidate is the library's own target
    ok = rated["ok"]
    margin = rated["margin"]
    typ = BETA * rated["typical"]
    improves = ok & (margin > rated["base_margin"][None] + 1e-9)
    reaches = improves & (margin >= MARGIN_FLOOR)
    q = log_confidence(margin) + typ
    h_nn = np.exp(log_confidence(margin))
    rf_ok = p_rf >= NOVICE_THRESHOLD
    size = rated["size"]
    cands = rated["cands"]
    a_pick, a_found = library_pick(q, improves, reaches)  # the library's target is in the pool: (a) exactly

    def target(pick: np.ndarray, found: np.ndarray, fallback: bool = True) -> np.ndarray:
        chosen = cands[pick, rows]
        if fallback:
            chosen = np.where(found[:, None], chosen, cands[a_pick, rows])
            found = found | a_found
        return np.where(found[:, None], chosen, x0)

    out: dict[str, np.ndarray] = {}
    pick, found = library_pick(q, improves & grid_only, reaches & grid_only)
    out["nnfb (grid)"] = target(pick, found, fallback=False)
    out["nnfb (pool)"] = target(a_pick, a_found, fallback=False)
    pick, found = library_pick(q, improves & rf_ok, reaches & rf_ok)
    out["b: rf-veto"] = target(pick, found)
    for w in (0.5, 1.0, 2.0):
        pick, found = argmax_where(q + w * np.log(p_rf + EPS), improves)
        out[f"c: +{w:g}·log H_rf"] = target(pick, found)
    pick, found = library_pick(q + np.log(p_rf + EPS), improves, reaches)
    out["c': reach first, +1·log H_rf"] = target(pick, found)
    # (c) with w = 1 where the forest rates only each stroke's SCREEN best candidates by q (the cheap version).
    order = np.argsort(-np.where(improves, q, -np.inf), axis=0, kind="stable")[:SCREEN]  # (S, n)
    screened = np.zeros_like(improves)
    screened[order, rows[None]] = True
    pick, found = argmax_where(q + np.log(p_rf + EPS), improves & screened)
    out[f"c: +1·log H_rf, forest on top {SCREEN} by q"] = target(pick, found)
    both = reaches & rf_ok
    pick, found = argmax_where(-size + 1e-6 * q, both)
    out["d: smallest both"] = target(pick, found)
    pick, found = argmax_where(np.log((h_nn + p_rf) / 2) + typ, improves)
    out["e1: soft vote"] = target(pick, found)
    pick, found = argmax_where(np.minimum(log_confidence(margin), np.log(p_rf + EPS)) + typ, improves)
    out["e2: maximin"] = target(pick, found)
    pick, found = argmax_where(np.log(p_rf + EPS) + typ, ok)
    out["e3: rf alone"] = target(pick, found, fallback=False)
    return out


def forest_cost(forest: Any, rated: dict[str, np.ndarray], strokes: int) -> dict[str, Any]:
    """Seconds for the forest's probabilities of the candidates of ``strokes`` strokes (one batch) and of single
    strokes' candidates (median of 50), beside the network's margins of the same candidates."""
    cands = rated["cands"]
    K, n, m = cands.shape
    idx = np.arange(strokes) % n
    batch = cands[:, idx].reshape(-1, m)
    started = time.perf_counter()
    forest.expert_probability(batch)
    batch_seconds = time.perf_counter() - started
    screened = cands[:SCREEN, idx].reshape(-1, m)  # as many rows as the screened rule asks about
    started = time.perf_counter()
    forest.expert_probability(screened)
    screened_seconds = time.perf_counter() - started
    singles = []
    for i in range(min(50, n)):
        one = cands[:, i]
        t0 = time.perf_counter()
        forest.expert_probability(one)
        singles.append(time.perf_counter() - t0)
    return {
        "strokes": strokes,
        "candidates_per_stroke": K,
        "batch_seconds": round(batch_seconds, 3),
        "strokes_per_second": round(strokes / batch_seconds, 1),
        "single_ms_median": round(1000 * float(np.median(singles)), 3),
        f"top_{SCREEN}_batch_seconds": round(screened_seconds, 3),
        f"top_{SCREEN}_strokes_per_second": round(strokes / screened_seconds, 1),
        "load": os.getloadavg()[0],
    }


def run_fold(table: Any, novice: str, data: str, grid: int, cost_strokes: int, seed: int = 0) -> list[dict[str, Any]]:
    """Every rule on one fold; ``seed`` ≠ 0 trains the network with another seed (``tune_network``'s offset: another
    initialisation, split and batch order), the forest and the classifiers as always."""
    nnfb, ilp = get_method("nnfb"), get_method("ilp")
    options = steps.FoldOptions(settings=FeedbackSettings(max_changes=1), latency_strokes=0)
    started = time.perf_counter()
    with limited_threads(1), network_trainer({}, seed) if seed else contextlib.nullcontext():
        models = steps.train_fold_models(table, novice, [nnfb, ilp], options)
        classifiers = steps.train_fold_classifiers(table, novice, options)
        trained = time.perf_counter() - started
        problem = models.problem_for(nnfb)
        assert problem is models.problem_for(ilp)
        network, forest = models.bundle.model("nn"), models.bundle.model("forest")
        t0 = time.perf_counter()
        parts = {m.name: steps.search_part(models, m, 0, models.n_evaluated) for m in (nnfb, ilp)}
        nnfb_seconds = (time.perf_counter() - t0) / max(problem.n_strokes, 1)  # both methods; an upper bound
        rated = rate_candidates(problem, network.advice_network(), grid, parts["nnfb"].X_f)
        K, n, m = rated["cands"].shape
        t0 = time.perf_counter()
        p_rf = forest.expert_probability(rated["cands"].reshape(-1, m)).reshape(K, n)
        rf_seconds = time.perf_counter() - t0
        targets = rule_targets(rated, p_rf, problem.X)
        cost = forest_cost(forest, rated, cost_strokes)
        cost["fold_rf_seconds"] = round(rf_seconds, 3)
        cost["fold_nnfb_ilp_search_ms_per_stroke"] = round(1000 * nnfb_seconds, 3)

        def row(name: str, part: steps.SearchPart, method: Any = nnfb) -> dict[str, Any]:
            scores = steps.score_targets(models, classifiers, method, [part], options)
            final = problem.finalise(part.X_f)
            direct = changed_mask(problem.X, final) & ~problem.constraints.derived[None, :]
            lib_final = problem.finalise(parts["nnfb"].X_f)
            metrics = {"none": int((~direct.any(axis=1)).sum())}
            for j, feature in enumerate(problem.constraints.feature_names):
                if direct[:, j].any():
                    metrics[feature] = int(direct[:, j].sum())
            return {
                "data": data,
                "novice": novice,
                "rule": name,
                "seed": seed,
                "n": int(problem.n_strokes),
                "mean": round(scores.mean_effectiveness, 4),
                **{k: round(v, 4) for k, v in scores.effectiveness.items()},
                "nn_expert": round(scores.own_share_expert, 4),
                "rf_expert": round(float(np.mean(forest.expert_probability(final) >= NOVICE_THRESHOLD)), 4),
                "edge": round(scores.share_on_edge, 4),
                "size": round(scores.median_change_iqr, 3),
                "plausibility": round(scores.plausibility, 4),
                "violations": scores.violations,
                "differs_from_nnfb": round(float(np.mean(np.abs(final - lib_final).max(axis=1) > 1e-9)), 4),
                "metrics": metrics,
            }

        rows = [row("nnfb (library)", parts["nnfb"]), row("ilp (reference)", parts["ilp"], ilp)]
        zeros = np.zeros(n)
        rows += [row(name, steps.SearchPart(0, n, X, zeros)) for name, X in targets.items()]
    for r in rows:
        r["cost"] = cost if r["rule"] == "nnfb (library)" else None
        r["seconds"] = {"train": round(trained, 1), "total": round(time.perf_counter() - started, 1)}
        print(json.dumps({k: v for k, v in r.items() if k not in ("metrics", "cost")}), flush=True)
    print("cost:", json.dumps(cost), flush=True)
    return rows


SUMMARY_HEADER = (
    "rule",
    "mean of 6",
    "Δ vs NNFB",
    "per fold",
    "NB",
    "KNN",
    "RF",
    "nn says expert",
    "rf says expert",
    "median change (IQR)",
    "on edge",
    "differs from NNFB",
)


def summary(rows: list[dict[str, Any]]) -> list[str]:
    """Per data set and fold group (the tuning novices N02, N05, N11; any others), per rule: the mean over folds ×
    seeds and its difference from the library's NNFB (``size``: the mean over folds of each fold's median)."""
    out = []
    tuning = {"N02", "N05", "N11"}
    groups = dict.fromkeys((r["data"], r["novice"] in tuning) for r in rows)
    for data, is_tuning in groups:
        at = [r for r in rows if r["data"] == data and (r["novice"] in tuning) == is_tuning]
        novices = sorted({r["novice"] for r in at})
        seeds = sorted({r.get("seed", 0) for r in at})
        base = np.mean([r["mean"] for r in at if r["rule"] == "nnfb (library)"])
        lines = []
        for rule in dict.fromkeys(r["rule"] for r in at):
            rr = sorted((r for r in at if r["rule"] == rule), key=lambda r: r["novice"])
            folds = {nv: [r["mean"] for r in rr if r["novice"] == nv] for nv in novices}

            def avg(key: str, rr: list[dict[str, Any]] = rr, digits: int = 3) -> str:
                return f"{np.mean([r[key] for r in rr]):.{digits}f}"

            per_fold = " / ".join(f"{np.mean(v):.3f}" for v in folds.values() if v)
            delta = np.mean([r["mean"] for r in rr]) - base
            cells = [rule, avg("mean"), f"{delta:+.3f}", per_fold]
            cells += [avg(key) for key in ("NB", "KNN", "RF", "nn_expert", "rf_expert")]
            lines.append([*cells, avg("size", digits=2), avg("edge"), avg("differs_from_nnfb")])
        title = f"\n{data}, folds {', '.join(novices)}, network seeds {', '.join(map(str, seeds))} (per fold: mean over seeds)"
        out += [title, *markdown_table(SUMMARY_HEADER, lines)]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", nargs="*", default=["sample_data/tympanotomy.csv"])
    ap.add_argument("--novices", default="N02,N05,N11", help="tuning novices (never the protocol's test novices)")
    ap.add_argument("--grid", type=int, default=20, help="values per metric across its advice range")
    ap.add_argument("--cost-strokes", type=int, default=1000)
    ap.add_argument("--seeds", default="0", help="network seed offsets (tune_network.py's); 0: the library's")
    ap.add_argument("--merge", nargs="*", default=[], help="earlier outputs whose rows join this one's")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    rows: list[dict[str, Any]] = []
    for earlier in args.merge:
        rows += json.loads(Path(earlier).read_text(encoding="utf-8"))["rows"]
    for path in args.data if not args.merge else []:
        table = load_strokes(ROOT / path, require_labels=True)
        for novice in args.novices.split(","):
            for seed in (int(v) for v in args.seeds.split(",")):
                rows += run_fold(table, novice, Path(path).stem, args.grid, args.cost_strokes, seed)
    for line in summary(rows):
        print(line)
    if args.out:
        Path(args.out).write_text(json.dumps({"rows": rows}, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
