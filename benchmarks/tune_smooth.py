"""Does a *smoothed* network confidence, or mixup + the forest co-judge, pick targets that transfer better? Tuning folds.

Issue 13's unmet targets: on D2 (tympanotomy) the default NNFB must beat ILP by ≥ 0.05 in the six evaluation
classifiers' mean effectiveness, and no classifier column may be more than 0.1 below ILP's (NB is −0.10). The
oracle ceiling (``benchmarks/advice_ceiling.py``) puts D2's headroom in the *choice of metric*. This script re-ranks
the default NNFB's own candidates (the exact pool :func:`nnfb.advice.select` builds — captured from its
``_decide`` — so the library's target is always among them) by other judges:

(a) **smoothed confidence** (randomised smoothing of the network): each stroke's ``--top`` best candidates in the
    library's own order (those the network calls expert first, then by log H + β·typicality) are rated over
    ``--draws`` fixed-seed Gaussian perturbations δ ~ N(0, (s·IQR_j)²) of the target, s ∈ ``--scales``. Perturbed
    are the metrics a suggestion may set (the problem's changeable ones); derived metrics are recomputed from
    them by the constraints' relations (``with_consequences``, as for every candidate), so a perturbed stroke is
    one a learner could produce; fixed/frozen metrics (settings such as a magnification) stay as they are: the
    learner does not vary them, and the target never moves them (D1 and D2 have none, so the choice does not
    change these figures). The same draws serve every candidate and stroke (common random numbers: differences
    between candidates are not sampling noise). The smoothed scores, each + β·typicality (β = 0.1):
    ``lmH`` log(mean H) (the smoothed classifier of randomised smoothing), ``mlH`` mean log H, ``lmm`` log H of
    the mean margin (mean log-odds), ``q25`` the 25th percentile of log H over draws (a robust, chance-constrained
    variant). Rows also vary the pool (``top 30``), the draws (16), s = 1, and an off-manifold variant (every
    metric, derived ones included, perturbed independently).
(a′) **per metric**: the top 10 in the library's order are mostly one metric's neighbouring values (on D2's fold
    N02, 312 of 363 strokes have a single metric among them), so they re-rank the *value*, while the ceiling puts
    the headroom in the *metric*. ``per metric:`` rows rescore each metric's best candidate instead (the library's
    target and its alternatives: one per metric, 5 on D1/D2) by the smoothed judges, by q + 2·log H_rf, or both.
(b) **mixup α 0.4 + forest co-judge**: the network trained with mixup (``tune_network.py``'s trainer), and
    q + 2·log(H_rf + 1e-3) over the improving candidates (``tune_cojudge.py``'s rule c, w = 2), with the bundle's
    forest; ``top 10``: the forest asked about the top 10 only (the affordable form).
(c) (a) + (b): the smoothed score + 2·log H_rf over the top 10, on the mixup network; and every rule on both
    networks (default and mixup), so each part's share is visible.

No rule looks at the six evaluation classifiers; they only score the chosen targets (the protocol's
``score_targets``). Folds: the tuning novices N02, N05, N11 (never the protocol's test novices N03, N04, N06, N07,
N10 unless ``--novices`` names them — a report after the rule is met, nothing tuned there), each held out in turn
with the protocol's fold code; network seeds ``--seeds`` (``tune_network.py``'s offsets; 0 = the library's).

Adoption rule (fixed before the runs): ≥ +0.02 over the default NNFB in mean-of-6 on D2's tuning folds (mean over
seeds), then no worse than −0.005 on D1's tuning folds, and the latency targets hold (one stroke ≤ 10 ms median,
batch ≥ 5,000 strokes/s): each fold-seed of the library network times the extra cost on ``--cost-strokes``.

The summary gives, per rule, the mean over folds × seeds, NB/KNN/RF, the median change (mean of the folds'
medians, experts' IQRs), the share on an edge of the advice range, the share the rule's network calls expert, the
paired per-fold differences (a fold: the mean over its seeds) to the default NNFB and to ILP, and the classifier
column furthest below ILP's.

Usage (as run for ``benchmarks/results/tune_smooth.json``)::

    nice -n 5 .venv/bin/python benchmarks/tune_smooth.py --data sample_data/tympanotomy.csv --seeds 0,1,2,3,4 \\
        --out /tmp/ts_d2.json
    nice -n 5 .venv/bin/python benchmarks/tune_smooth.py --data sample_data/mastoidectomy.csv --seeds 0,1,2 \\
        --rules <default + the D2 candidates> --out /tmp/ts_d1.json
    .venv/bin/python benchmarks/tune_smooth.py --merge /tmp/ts_d2.json /tmp/ts_d1.json \\
        --out benchmarks/results/tune_smooth.json
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tune_network import network_trainer  # noqa: E402  # benchmarks/, the script's own folder

import nnfb.advice as advice  # noqa: E402
from nnfb import FeedbackSettings, load_strokes  # noqa: E402
from nnfb.advice import AdviceSettings, ExpertProfile, log_confidence  # noqa: E402
from nnfb.constraints import FeedbackProblem, changed_mask  # noqa: E402
from nnfb.evaluation import steps  # noqa: E402  (the protocol's own fold steps)
from nnfb.evaluation.parallel import limited_threads  # noqa: E402
from nnfb.methods import get_method  # noqa: E402
from nnfb.results import NOVICE_THRESHOLD  # noqa: E402

MARGIN_FLOOR = float(np.log(NOVICE_THRESHOLD / (1 - NOVICE_THRESHOLD)))
EPS = 1e-3
BETA = 0.1
DRAW_SEED = 20261224  # the perturbations' seed: fixed, the same draws for every fold, stroke and candidate
NETWORKS = {"default": {}, "mixup 0.4": {"mixup": 0.4}}


def library_pool(network: Any, problem: FeedbackProblem, method: Any) -> tuple[Any, np.ndarray, np.ndarray]:
    """The candidate pool the library's NNFB decides on (its first ``select`` call in ``NNFB.advise``, caught on its
    way into ``advice._decide``), the strokes' own margins, and the library's targets: the library's own call,
    so the pool is the one it decides on."""
    captured: list[tuple[Any, np.ndarray]] = []
    original = advice._decide

    def spy(pool: Any, base_margin: np.ndarray, settings: AdviceSettings, x0: np.ndarray) -> Any:
        captured.append((pool, base_margin))
        return original(pool, base_margin, settings, x0)

    advice._decide = spy
    try:
        targets, _ = method.advise(SimpleNamespace(advice_network=lambda: network), problem)
    finally:
        advice._decide = original
    pool, base = captured[0]
    return pool, base, targets


def fast_margins(network: Any, X: np.ndarray) -> np.ndarray:
    """Calibrated margins of strokes X (..., m) in one float32 matrix product (the network's own arithmetic)."""
    flat = np.asarray(X, dtype=np.float32).reshape(-1, X.shape[-1])
    out = np.empty(len(flat), dtype=np.float64)
    for start in range(0, len(flat), 8192):  # blocks that stay in cache
        hidden = flat[start : start + 8192] @ network.W1T + network.b1
        np.maximum(hidden, 0.0, out=hidden)
        out[start : start + 8192] = (hidden @ network.w + network.c) / network.temperature
    return out.reshape(X.shape[:-1])


def perturbed(
    problem: FeedbackProblem, x0: np.ndarray, targets: np.ndarray, z: np.ndarray, scale: float, manifold: bool
) -> np.ndarray:
    """``targets`` (k, n, m) each perturbed by the draws ``z`` (M, m) × scale × the experts' IQR: (k, M, n, m).

    ``manifold``: only the changeable metrics move and derived ones are recomputed (see the module); else every
    metric moves independently."""
    c = problem.constraints
    profile = ExpertProfile.from_table(c.expert_quantiles)
    m = x0.shape[1]
    which = (
        np.asarray(problem.mutable, dtype=bool) & ~np.asarray(c.derived, dtype=bool) if manifold else np.ones(m, bool)
    )
    step = z * (scale * profile.iqr * which)[None]  # (M, m)
    out = targets[:, None] + step[None, :, None, :]
    if manifold and c.relations is not None and np.asarray(c.derived).any():
        k, M, n, _ = out.shape
        out = c.with_consequences(x0, out.reshape(k * M, n, m)).reshape(k, M, n, m)
    return out


def perturbed_changed(
    problem: FeedbackProblem, x0: np.ndarray, targets: np.ndarray, z: np.ndarray, scale: float
) -> np.ndarray:
    """As :func:`perturbed`, but only the metric each candidate changes moves (the learner's execution noise
    around the advised value; the metrics the advice leaves alone stay as observed): (k, M, n, m)."""
    c = problem.constraints
    profile = ExpertProfile.from_table(c.expert_quantiles)
    settable = np.asarray(problem.mutable, dtype=bool) & ~np.asarray(c.derived, dtype=bool)
    moved = (np.abs(targets - x0[None]) > 1e-9) & settable[None, None, :]  # (k, n, m)
    step = z[None, :, None, :] * (scale * profile.iqr)[None, None, None, :] * moved[:, None]
    out = targets[:, None] + step
    if c.relations is not None and np.asarray(c.derived).any():
        k, M, n, m = out.shape
        out = c.with_consequences(x0, out.reshape(k * M, n, m)).reshape(k, M, n, m)
    return out


def top_order(pool: Any, base_margin: np.ndarray, top: int) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Each stroke's ``top`` candidates in the library's order at λ = 0 (reaching ones first, then by quality;
    ties to the smaller change): indices (top, n), valid (top, n), and the pool's improves/reaches/q/typ."""
    improves = pool.ok & (pool.margin > base_margin[None] + 1e-9)
    reaches = improves & (pool.margin >= MARGIN_FLOOR)
    q = pool.quality - 1e-9 * pool.size
    key = np.where(improves, q + np.where(reaches, 1e6, 0.0), -np.inf)
    order = np.argsort(-key, axis=0, kind="stable")[:top]
    valid = np.isfinite(np.take_along_axis(key, order, axis=0))
    typ = (pool.quality - log_confidence(pool.margin)) / BETA
    return order, valid, {"improves": improves, "reaches": reaches, "q": q, "typ": typ}


def smoothed_scores(margins: np.ndarray) -> dict[str, np.ndarray]:
    """The smoothed judges of margins (k, M, n) over the draws: each (k, n), in nats like log H."""
    log_h = log_confidence(margins)
    return {
        "lmH": np.log(np.mean(np.exp(log_h), axis=1)),
        "mlH": log_h.mean(axis=1),
        "lmm": log_confidence(margins.mean(axis=1)),
        "q25": np.quantile(log_h, 0.25, axis=1),
    }


def rule_targets(
    problem: FeedbackProblem, network: Any, forest: Any, pool: Any, base_margin: np.ndarray, args: Any
) -> dict[str, np.ndarray]:
    """Every rule's raw targets (n, m); see the module."""
    x0 = problem.X
    K, n, m = pool.cands.shape
    rows = np.arange(n)
    z = np.random.default_rng(DRAW_SEED).standard_normal((args.draws, m))
    out: dict[str, np.ndarray] = {}

    def pick_from(order: np.ndarray, valid: np.ndarray, score: np.ndarray) -> np.ndarray:
        best = np.where(valid, score, -np.inf).argmax(axis=0)
        found = valid.any(axis=0)
        return np.where(found[:, None], pool.cands[order[best, rows], rows], x0)

    order, valid, facts = top_order(pool, base_margin, args.top)
    out["nnfb (pool order)"] = pick_from(order[:1], valid[:1], np.zeros((1, n)))  # = the library's target
    improves, q, typ = facts["improves"], facts["q"], facts["typ"]
    # (b) the forest co-judge (cojudge's rule c, w = 2) over every improving candidate, and over the top 10.
    p_rf = forest.expert_probability(pool.cands.reshape(-1, m)).reshape(K, n)
    rf = 2.0 * np.log(p_rf + EPS)
    every = np.broadcast_to(np.arange(K)[:, None], (K, n))
    out["rf2 (all)"] = pick_from(every, improves, q + rf)
    o10, v10 = order[:10], valid[:10]
    out["rf2 (top 10)"] = pick_from(o10, v10, np.take_along_axis(q + rf, o10, axis=0))
    typ_top = np.take_along_axis(typ, order, axis=0)
    size_top = np.take_along_axis(pool.size, order, axis=0)
    rf_top = np.take_along_axis(rf, order, axis=0)
    targets = pool.cands[order, rows[None]]  # (top, n, m)

    def smoothed(scale: float, manifold: bool, draws: int, depth: int) -> dict[str, np.ndarray]:
        cloud = perturbed(problem, x0, targets[:depth], z[:draws], scale, manifold)
        return smoothed_scores(fast_margins(network, cloud))

    # (a) smoothed confidence on the top 10, every scale and judge.
    for s in args.scales:
        judged = smoothed(s, True, args.draws, 10)
        for name, score in judged.items():
            total = score + BETA * typ_top[:10] - 1e-9 * size_top[:10]
            out[f"smooth {name} s={s:g}"] = pick_from(o10, v10, total)
            if name == "lmH":
                out[f"smooth lmH s={s:g} + rf2 (top 10)"] = pick_from(o10, v10, total + rf_top[:10])
    # Per metric: each metric's best candidate in the library's order (the library's target and its alternatives),
    # so that the judges choose the *metric* (the top 10 are mostly one metric's neighbouring values).
    key = np.where(improves, q + np.where(facts["reaches"], 1e6, 0.0), -np.inf)
    per_metric = []
    for bit in np.unique(pool.keys[pool.keys > 0]):
        per_metric.append(np.where(pool.keys == bit, key, -np.inf).argmax(axis=0))
    o_pm = np.stack(per_metric)  # (P, n)
    v_pm = np.isfinite(np.take_along_axis(key, o_pm, axis=0))
    t_pm = pool.cands[o_pm, rows[None]]
    typ_pm = np.take_along_axis(typ, o_pm, axis=0)
    size_pm = np.take_along_axis(pool.size, o_pm, axis=0)
    rf_pm = np.take_along_axis(rf, o_pm, axis=0)
    out["per metric: rf2"] = pick_from(o_pm, v_pm, np.take_along_axis(q, o_pm, axis=0) + rf_pm)
    for s in (*args.scales, 1.0):
        cloud = perturbed(problem, x0, t_pm, z, s, True)
        judged = smoothed_scores(fast_margins(network, cloud))
        for name in ("lmH", "q25"):
            total = judged[name] + BETA * typ_pm - 1e-9 * size_pm
            out[f"per metric: smooth {name} s={s:g}"] = pick_from(o_pm, v_pm, total)
            if name == "lmH":
                out[f"per metric: smooth lmH s={s:g} + rf2"] = pick_from(o_pm, v_pm, total + rf_pm)
    # 1-D: only the advised metric is perturbed (is the advised *value* robust to how precisely it is executed?).
    for s in (0.5, 1.0):
        for label, o, v, t, ty, sz in (
            ("top 10", o10, v10, targets[:10], typ_top[:10], size_top[:10]),
            ("per metric", o_pm, v_pm, t_pm, typ_pm, size_pm),
        ):
            score = smoothed_scores(fast_margins(network, perturbed_changed(problem, x0, t, z, s)))["lmH"]
            out[f"{label}: 1-D smooth lmH s={s:g}"] = pick_from(o, v, score + BETA * ty - 1e-9 * sz)
    judged = smoothed(1.0, True, args.draws, 10)["lmH"]
    out["smooth lmH s=1"] = pick_from(o10, v10, judged + BETA * typ_top[:10] - 1e-9 * size_top[:10])
    # Variants of the pool, the draws and the manifold, at s = 0.25 with log(mean H).
    s = 0.25
    for label, manifold, draws, depth in (
        ("top 30", True, args.draws, args.top),
        ("16 draws", True, 16, 10),
        ("off-manifold", False, args.draws, 10),
    ):
        score = smoothed(s, manifold, draws, depth)["lmH"]
        total = score + BETA * typ_top[:depth] - 1e-9 * size_top[:depth]
        out[f"smooth lmH s={s:g}, {label}"] = pick_from(order[:depth], valid[:depth], total)
    return out


def smoothing_cost(
    problem: FeedbackProblem, network: Any, method: Any, strokes: int, args: Any, forest: Any = None
) -> dict[str, Any]:
    """Seconds for the library's selection and for the extra smoothing step (top 10, ``--draws`` and 16 draws,
    s = 0.25) on ``strokes`` strokes (the fold's repeated) in one batch, and per single stroke (median of 50)."""
    idx = np.arange(strokes) % problem.n_strokes
    big = problem.take(idx)
    t0 = time.perf_counter()
    pool, base, _ = library_pool(network, big, method)
    select_seconds = time.perf_counter() - t0
    z = np.random.default_rng(DRAW_SEED).standard_normal((args.draws, big.X.shape[1]))
    out: dict[str, Any] = {"strokes": strokes, "select_batch_seconds": round(select_seconds, 4)}
    for draws in (args.draws, 16):
        t0 = time.perf_counter()
        order, valid, _ = top_order(pool, base, 10)
        targets = pool.cands[order, np.arange(big.n_strokes)[None]]
        smoothed_scores(fast_margins(network, perturbed(big, big.X, targets, z[:draws], 0.25, True)))
        out[f"smooth_{draws}_batch_seconds"] = round(time.perf_counter() - t0, 4)
        singles = []
        for i in range(min(50, problem.n_strokes)):
            one = problem.take(slice(i, i + 1))
            p1, b1, _ = library_pool(network, one, method)
            t1 = time.perf_counter()
            o1, _, _ = top_order(p1, b1, 10)
            smoothed_scores(fast_margins(network, perturbed(one, one.X, p1.cands[o1, [0]], z[:draws], 0.25, True)))
            singles.append(time.perf_counter() - t1)
        out[f"smooth_{draws}_single_ms_median"] = round(1000 * float(np.median(singles)), 3)
    singles = []
    for i in range(min(50, problem.n_strokes)):
        one = problem.take(slice(i, i + 1))
        t1 = time.perf_counter()
        library_pool(network, one, method)
        singles.append(time.perf_counter() - t1)
    out["select_single_ms_median"] = round(1000 * float(np.median(singles)), 3)
    if forest is not None:  # the forest co-judge: every pool candidate, the top 10, one per metric
        K, n, m = pool.cands.shape
        order, _, _ = top_order(pool, base, 10)
        for label, block in (("all", pool.cands), ("top10", pool.cands[order, np.arange(n)[None]])):
            t0 = time.perf_counter()
            forest.expert_probability(block.reshape(-1, m))
            out[f"rf_{label}_batch_seconds"] = round(time.perf_counter() - t0, 4)
    out["load"] = os.getloadavg()[0]
    return out


def cost_only(table: Any, novice: str, data: str, strokes: int, repeats: int = 5) -> dict[str, Any]:
    """The latency of the library's NNFB and of each rule's extra step on ``strokes`` strokes of one fold (the
    fold's test strokes repeated), median of ``repeats`` runs, and per single stroke (median over 50 strokes)."""
    nnfb, ilp = get_method("nnfb"), get_method("ilp")
    options = steps.FoldOptions(settings=FeedbackSettings(max_changes=1), latency_strokes=0)
    with limited_threads(1):
        models = steps.train_fold_models(table, novice, [nnfb, ilp], options)
        model, forest = models.bundle.model("nn"), models.bundle.model("forest")
        network = model.advice_network()
        problem = models.problem_for(nnfb)
        big = problem.take(np.arange(strokes) % problem.n_strokes)
        z = np.random.default_rng(DRAW_SEED).standard_normal((32, big.X.shape[1]))
        rng = np.random.default_rng(0)

        def steps_of(p: FeedbackProblem) -> dict[str, Any]:
            pool, base, _ = library_pool(network, p, nnfb)
            n, m = p.X.shape
            rows = np.arange(n)
            order, _, facts = top_order(pool, base, 10)
            key = np.where(facts["improves"], facts["q"] + np.where(facts["reaches"], 1e6, 0.0), -np.inf)
            o_pm = np.stack(
                [np.where(pool.keys == b, key, -np.inf).argmax(axis=0) for b in np.unique(pool.keys[pool.keys > 0])]
            )
            return {
                "nnfb search (whole)": lambda: nnfb.search(model, p, rng),
                "+ forest on every candidate (rf2 all)": lambda: forest.expert_probability(pool.cands.reshape(-1, m)),
                "+ forest on each metric's best (per metric rf2)": lambda: forest.expert_probability(
                    pool.cands[o_pm, rows[None]].reshape(-1, m)
                ),
                "+ forest on the top 10": lambda: forest.expert_probability(
                    pool.cands[order, rows[None]].reshape(-1, m)
                ),
                "+ smoothing, top 10 × 32 draws": lambda: smoothed_scores(
                    fast_margins(network, perturbed(p, p.X, pool.cands[order, rows[None]], z, 0.25, True))
                ),
                "+ smoothing, top 10 × 16 draws": lambda: smoothed_scores(
                    fast_margins(network, perturbed(p, p.X, pool.cands[order, rows[None]], z[:16], 0.25, True))
                ),
                "+ smoothing, per metric × 32 draws": lambda: smoothed_scores(
                    fast_margins(network, perturbed(p, p.X, pool.cands[o_pm, rows[None]], z, 0.25, True))
                ),
            }

        def timed(fn: Any) -> float:
            t0 = time.perf_counter()
            fn()
            return time.perf_counter() - t0

        batch = steps_of(big)
        out: dict[str, Any] = {"data": data, "novice": novice, "strokes": strokes, "load_before": os.getloadavg()[0]}
        for name, fn in batch.items():
            out[f"{name}: batch s"] = round(float(np.median([timed(fn) for _ in range(repeats)])), 4)
        singles: dict[str, list[float]] = {name: [] for name in batch}
        for i in range(min(50, problem.n_strokes)):
            for name, fn in steps_of(problem.take(slice(i, i + 1))).items():
                singles[name].append(timed(fn))
        for name, values in singles.items():
            out[f"{name}: single ms"] = round(1000 * float(np.median(values)), 3)
        out["load_after"] = os.getloadavg()[0]
    print(json.dumps(out), flush=True)
    return out


def run_fold(table: Any, novice: str, data: str, args: Any) -> list[dict[str, Any]]:
    """Every rule on both networks, every seed, one fold (the classifiers, the forest and ILP trained once)."""
    nnfb, ilp = get_method("nnfb"), get_method("ilp")
    options = steps.FoldOptions(settings=FeedbackSettings(max_changes=1), latency_strokes=0)
    rows: list[dict[str, Any]] = []
    wanted = set(args.rules.split("|")) if args.rules else None
    with limited_threads(1):
        started = time.perf_counter()
        classifiers = steps.train_fold_classifiers(table, novice, options)
        base_models = steps.train_fold_models(table, novice, [nnfb, ilp], options)
        forest = base_models.bundle.model("forest")
        ilp_part = steps.search_part(base_models, ilp, 0, base_models.n_evaluated)
        print(f"{novice}: classifiers + bundle {time.perf_counter() - started:.1f} s", flush=True)

        def score(models: Any, name: str, X: np.ndarray, net: str, seed: int, method: Any = nnfb) -> dict[str, Any]:
            problem = models.problem_for(method)
            part = steps.SearchPart(0, len(X), X, np.zeros(len(X)))
            scores = steps.score_targets(models, classifiers, method, [part], options)
            final = problem.finalise(X)
            direct = changed_mask(problem.X, final) & ~problem.constraints.derived[None, :]
            return {
                "data": data,
                "novice": novice,
                "network": net,
                "rule": name,
                "seed": seed,
                "n": int(problem.n_strokes),
                "mean": round(scores.mean_effectiveness, 4),
                **{k: round(v, 4) for k, v in scores.effectiveness.items()},
                "nn_expert": round(scores.own_share_expert, 4),
                "edge": round(scores.share_on_edge, 4),
                "size": round(scores.median_change_iqr, 3),
                "plausibility": round(scores.plausibility, 4),
                "violations": scores.violations,
                "metrics": {
                    f: int(direct[:, j].sum())
                    for j, f in enumerate(problem.constraints.feature_names)
                    if direct[:, j].any()
                },
            }

        rows.append(score(base_models, "ilp (reference)", ilp_part.X_f, "forest", 0, ilp))
        for seed in args.seeds:
            for net, training in NETWORKS.items():
                t0 = time.perf_counter()
                if (net, seed) == ("default", 0):
                    models = base_models
                else:
                    with network_trainer(training, seed):
                        models = steps.train_fold_models(table, novice, [nnfb], options)
                problem = models.problem_for(nnfb)
                network = models.bundle.model("nn").advice_network()
                lib = steps.search_part(models, nnfb, 0, models.n_evaluated)
                pool, base, targets = library_pool(network, problem, nnfb)
                if not np.array_equal(targets, lib.X_f):
                    raise SystemExit(f"{novice} {net} {seed}: the captured pool does not give the library's target")
                targets = rule_targets(problem, network, forest, pool, base, args)
                # The top-k order's first is the library's target (up to exact ties of quality at nothing reached).
                differs = int((np.abs(targets.pop("nnfb (pool order)") - lib.X_f).max(axis=1) > 0).sum())
                fold_rows = [score(models, "nnfb (library)", lib.X_f, net, seed)]
                fold_rows[0]["pool_order_differs"] = differs
                fold_rows += [
                    score(models, name, X, net, seed) for name, X in targets.items() if wanted is None or name in wanted
                ]
                if net == "default" and seed == args.seeds[0] and args.cost_strokes:
                    fold_rows[0]["cost"] = smoothing_cost(problem, network, nnfb, args.cost_strokes, args, forest)
                    print("cost:", json.dumps(fold_rows[0]["cost"]), flush=True)
                for r in fold_rows:
                    r["seconds"] = round(time.perf_counter() - t0, 1)
                    print(json.dumps({k: v for k, v in r.items() if k not in ("metrics", "cost")}), flush=True)
                rows += fold_rows
    return rows


def fold_group(novice: str) -> str:
    """Which folds a novice's belong to: the tuning folds, the protocol's test folds (a report only), or others."""
    if novice in ("N02", "N05", "N11"):
        return "tuning"
    return "test (report only)" if novice in ("N03", "N04", "N06", "N07", "N10") else "other non-test"


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else float("nan")


def summary(rows: list[dict[str, Any]]) -> list[str]:
    """Per data set and fold group (the tuning novices; any others): per (network, rule), the mean over folds × seeds, NB/KNN/RF, median change (mean of the
    folds' medians), edge share, and the paired per-fold differences (fold = mean over its seeds) to the default
    NNFB (library network) and to ILP: mean (min … max)."""
    out = []
    for data, group in dict.fromkeys((r["data"], fold_group(r["novice"])) for r in rows):
        at = [r for r in rows if r["data"] == data and fold_group(r["novice"]) == group]
        novices = sorted({r["novice"] for r in at})
        seeds = sorted({r["seed"] for r in at if r["network"] != "forest"})

        def fold_mean(
            net: str, rule: str, key: str = "mean", at: list[dict[str, Any]] = at, novices: list[str] = novices
        ) -> dict[str, float]:
            return {
                nv: _mean([r[key] for r in at if r["novice"] == nv and r["network"] == net and r["rule"] == rule])
                for nv in novices
            }

        base = fold_mean("default", "nnfb (library)")
        ilp = fold_mean("forest", "ilp (reference)")
        out += [
            f"\n{data}, {group} folds {', '.join(novices)}, network seeds {', '.join(map(str, seeds))}",
            "| network | rule | mean of 6 | Δ vs default (min … max over folds) | Δ vs ILP (min … max) | NB | KNN | RF "
            "| median change (IQR) | on edge | nn says expert | worst column − ILP's |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        columns = ("NN", "RF", "LR", "SVM", "NB", "KNN")
        ilp_rows = [r for r in at if r["rule"] == "ilp (reference)"]
        ilp_col = {c: _mean([r[c] for r in ilp_rows]) for c in columns}
        for net, rule in dict.fromkeys((r["network"], r["rule"]) for r in at):
            rr = [r for r in at if r["network"] == net and r["rule"] == rule]
            folds = fold_mean(net, rule)
            d0 = [folds[nv] - base[nv] for nv in novices if np.isfinite(folds[nv]) and np.isfinite(base[nv])]
            d1 = [folds[nv] - ilp[nv] for nv in novices if np.isfinite(folds[nv]) and np.isfinite(ilp[nv])]

            def avg(key: str, rr: list[dict[str, Any]] = rr, digits: int = 3) -> str:
                return f"{_mean([r[key] for r in rr]):.{digits}f}"

            def paired(d: list[float]) -> str:
                return f"{np.mean(d):+.3f} ({min(d):+.3f} … {max(d):+.3f})" if d else "–"

            sizes = fold_mean(net, rule, "size")
            gaps = {c: _mean([r[c] for r in rr]) - ilp_col[c] for c in columns}
            low = min(gaps, key=lambda c: gaps[c])
            worst = f"{low} {gaps[low]:+.3f}"
            out.append(
                f"| {net} | {rule} | {avg('mean')} | {paired(d0)} | {paired(d1)} | {avg('NB')} | {avg('KNN')} "
                f"| {avg('RF')} | {np.mean(list(sizes.values())):.2f} | {avg('edge')} | {avg('nn_expert')} "
                f"| {worst} |"
            )
        costs = [r["cost"] for r in at if r.get("cost")]
        if costs:
            keys = [k for k in costs[0] if k not in ("strokes", "load")]
            out.append(
                f"cost ({costs[0]['strokes']} strokes, median over {len(costs)} folds; load "
                f"{min(c['load'] for c in costs):.1f}–{max(c['load'] for c in costs):.1f}): "
                + ", ".join(f"{k} {np.median([c[k] for c in costs]):.4g}" for k in keys)
            )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", nargs="*", default=["sample_data/tympanotomy.csv"])
    ap.add_argument("--novices", default="N02,N05,N11", help="tuning novices (never the protocol's test novices)")
    ap.add_argument("--seeds", default="0", help="network seed offsets (tune_network.py's); 0: the library's")
    ap.add_argument("--scales", default="0.1,0.25,0.5", help="σ of the perturbations in experts' IQRs")
    ap.add_argument("--draws", type=int, default=32, help="perturbations per candidate")
    ap.add_argument("--top", type=int, default=30, help="the deepest pool a rule rescores (the top-30 variant)")
    ap.add_argument("--rules", default="", help="'|'-separated rule names to score (default: all)")
    ap.add_argument("--cost-strokes", type=int, default=1000)
    ap.add_argument("--cost-only", action="store_true", help="only the latency of each rule's extra step")
    ap.add_argument("--merge", nargs="*", default=[], help="earlier outputs whose rows join this one's")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    args.seeds = [int(v) for v in args.seeds.split(",")]
    args.scales = [float(v) for v in args.scales.split(",")]
    rows: list[dict[str, Any]] = []
    costs: list[dict[str, Any]] = []
    seen: set[tuple[Any, ...]] = set()
    for earlier in args.merge:
        merged = json.loads(Path(earlier).read_text(encoding="utf-8"))
        costs += merged.get("costs", [])
        for r in merged.get("rows", []):
            key = (r["data"], r["novice"], r["network"], r["rule"], r["seed"])
            if key not in seen:  # a fold's library and ILP rows appear in every run of it: keep the first
                seen.add(key)
                rows.append(r)
    for path in args.data if not args.merge else []:
        table = load_strokes(ROOT / path, require_labels=True)
        for novice in args.novices.split(","):
            if args.cost_only:
                costs.append(cost_only(table, novice, Path(path).stem, args.cost_strokes))
            else:
                rows += run_fold(table, novice, Path(path).stem, args)
    if args.cost_only:
        if args.out:
            Path(args.out).write_text(json.dumps({"costs": costs}, indent=1) + "\n", encoding="utf-8")
        return
    for line in summary(rows):
        print(line)
    for cost in costs:
        print("cost:", json.dumps(cost, ensure_ascii=False))
    if args.out:  # one row a line (the file stays small enough to read in a diff)
        lines = [json.dumps(r, ensure_ascii=False, separators=(",", ":")) for r in rows]
        body = ",\n".join(lines)
        cost_text = json.dumps(costs, ensure_ascii=False, indent=1)
        Path(args.out).write_text(f'{{"rows": [\n{body}\n],\n"costs": {cost_text}}}\n', encoding="utf-8")


if __name__ == "__main__":
    with contextlib.suppress(BrokenPipeError):
        main()
