"""Re-run the paper's protocol on both sample procedures and write benchmarks/results/ (BENCHMARKS.md, issue 4).

    .venv/bin/python benchmarks/run_protocol.py                      # both procedures, 3 test novices, seed 0
    .venv/bin/python benchmarks/run_protocol.py --data sample_data/tympanotomy.csv --jobs 2

Beyond ``python -m nnfb benchmark`` it adds three NNFB variants whose post-selection takes the *smallest* change
that reaches a target confidence τ on NNFB's network (τ = 0.5, 0.7, 0.9) instead of the highest confidence, to
measure how much the depth of x_f inside the expert region matters for transfer to the six other classifiers; it
also writes Figure 4 (HTML) and, with ``--lambda-curve``, Figure 3's data and figure.

Outputs: ``protocol_<data>.json`` (every fold, as ``--out`` of the CLI), ``tables.md`` (Tables 1-2 and the quality
table for all data sets), ``figure4.html`` and ``lambda_<data>.csv`` / ``figure3_<data>.html``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from nnfb.bundle import train_bundle  # noqa: E402
from nnfb.cli.benchmark import protocol_options  # noqa: E402
from nnfb.constraints import FeedbackProblem, FeedbackSettings  # noqa: E402
from nnfb.data import load_strokes  # noqa: E402
from nnfb.evaluation import (  # noqa: E402
    CLASSIFIERS,
    ProtocolResult,
    choose_test_novices,
    effectiveness_summary,
    lambda_sweep,
    load_results,
    participants_of,
    results_to_json,
    run_protocol,
    tables_markdown,
)
from nnfb.methods import PAPER_METHODS  # noqa: E402
from nnfb.methods.nnfb import NNFB  # noqa: E402
from nnfb.models.mlp import ExpertNetwork  # noqa: E402
from nnfb.plots.evaluation import effectiveness_vs_time, lambda_curve  # noqa: E402


@dataclass(kw_only=True, eq=False)
class TargetConfidenceNNFB(NNFB):
    """NNFB whose post-selection keeps the smallest change (L1) with H(x_f) ≥ ``target``, else the highest H.

    The search path and the candidates (≤ C features, values from the path's checkpoints) are NNFB's; only the
    choice among them differs. With ``target`` = 1 this is NNFB itself (no candidate reaches H ≥ 1).
    """

    target: float = 0.9

    @property  # type: ignore[override]  # one registry name per target
    def name(self) -> str:
        return f"nnfb@{self.target:g}"

    def post_select(self, model: ExpertNetwork, problem: FeedbackProblem, path: np.ndarray) -> np.ndarray:
        x0 = problem.X
        n, m = x0.shape
        if path.shape[0] == 1 or n == 0:
            return x0.copy()
        picks = self.path_picks(path)
        subsets = self.subset_candidates(problem, path[picks])
        if subsets is None:
            return x0.copy()
        masks, valid, candidates = subsets
        scores = model.expert_probability(candidates.reshape(-1, m)).reshape(valid.shape)
        scores = np.where(valid, scores, -np.inf)
        l1 = np.abs(candidates - x0[None, :, None, :]).sum(axis=3)
        flat_scores = scores.transpose(1, 0, 2).reshape(n, -1)
        flat_l1 = l1.transpose(1, 0, 2).reshape(n, -1)
        reach = flat_scores >= self.target
        choice = np.where(
            reach.any(axis=1), np.where(reach, flat_l1, np.inf).argmin(axis=1), flat_scores.argmax(axis=1)
        )
        k, s = np.unravel_index(choice, (len(picks), len(masks)))
        chosen = candidates[k, np.arange(n), s]
        improve = flat_scores[np.arange(n), choice] > model.expert_probability(x0) + 1e-9
        return np.where(improve[:, None], chosen, x0)


# The paper's Tables 1 and 2 (Ma et al. 2017), for the side-by-side comparison in BENCHMARKS.md: published
# numbers, so they are data (benchmarks/paper_tables.json), not code.
_PAPER = json.loads((ROOT / "benchmarks" / "paper_tables.json").read_text(encoding="utf-8"))
PAPER_TABLE1: dict[str, dict[str, list[float]]] = _PAPER["table1"]
PAPER_TABLE2: dict[str, dict[str, float]] = _PAPER["table2"]


def paper_comparison(results: list[ProtocolResult]) -> str:
    """Per data set (D1, D2, ... in order): each classifier's effectiveness and the time, ours next to the paper's."""
    lines = []
    for label, result in zip(("D1", "D2"), results, strict=False):
        lines += [
            f"{label} = `{result.dataset}` — ours / paper",
            "",
            "| method | " + " | ".join(CLASSIFIERS) + " | mean | s per feedback | s alone |",
            "|---" * (len(CLASSIFIERS) + 4) + "|",
        ]
        for method in result.methods:
            folds = [f.method(method) for f in result.folds]
            ours = [np.mean([s.effectiveness[c] for s in folds]) for c in CLASSIFIERS]
            paper = PAPER_TABLE1[label].get(method)
            cells = [f"{o:.2f} / {p:.2f}" if paper else f"{o:.2f}" for o, p in zip(ours, paper or ours, strict=True)]
            mean = f"{np.mean(ours):.2f}" + (f" / {np.mean(paper):.2f}" if paper else "")
            seconds = np.average([s.seconds_mean for s in folds], weights=[s.n_strokes for s in folds])
            alone = np.mean([s.latency_mean for s in folds])
            t_paper = PAPER_TABLE2[label].get(method)
            time_cell = f"{seconds:.3f}" + (f" / {t_paper:g}" if t_paper else "")
            lines.append(f"| {method} | " + " | ".join(cells) + f" | {mean} | {time_cell} | {alone:.3f} |")
        lines.append("")
    return "\n".join(lines)


def progress_bar(name: str):
    from tqdm import tqdm

    bar = tqdm(total=1, desc=name, unit="step", file=sys.stderr)

    def update(done: int, total: int, message: str) -> None:
        bar.total = total
        bar.set_postfix_str(message, refresh=False)
        bar.update(done - bar.n)

    return bar, update


def expert_bounds(table, q: float) -> FeedbackSettings:
    """Bounds = the [q, 1 - q] quantiles of the expert strokes. Every expert stroke is in every fold's training
    set (the held-out participant is a novice), so these bounds use training data only."""
    experts = table.X[table.labels == 1]
    low, high = np.quantile(experts, q, axis=0), np.quantile(experts, 1 - q, axis=0)
    return FeedbackSettings.create(
        bounds={f: (float(lo), float(hi)) for f, lo, hi in zip(table.feature_names, low, high, strict=True)}
    )


def figure3(path: Path, out_dir: Path, seed: int) -> None:
    """λ curve on novice strokes held out from the network (the first test novice of the protocol's folds)."""
    table = load_strokes(path, require_labels=True)
    novice = choose_test_novices(table, 1, seed)[0]
    participants = participants_of(table)
    train = table.subset(np.flatnonzero(participants != novice))
    started = time.perf_counter()
    bundle = train_bundle(train, kinds=("nn",), random_state=seed)
    trained = time.perf_counter() - started
    held_out = table.subset(np.flatnonzero(participants == novice)[:400])
    started = time.perf_counter()
    sweep = lambda_sweep(bundle, held_out)
    swept = time.perf_counter() - started
    stem = path.stem
    sweep.to_csv(out_dir / f"lambda_{stem}.csv", index=False)
    lambda_curve(sweep).write_html(out_dir / f"figure3_{stem}.html", include_plotlyjs="cdn")
    print(
        f"λ sweep on {stem} ({novice}, {int(sweep['n_strokes'].iloc[0])} novice strokes): training {trained:.0f} s, "
        f"sweep {swept:.2f} s\n{sweep.to_string(index=False)}",
        file=sys.stderr,
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--data",
        nargs="+",
        default=[str(ROOT / "sample_data" / "mastoidectomy.csv"), str(ROOT / "sample_data" / "tympanotomy.csv")],
    )
    parser.add_argument("--test-novices", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=3)
    parser.add_argument("--max-test-strokes", type=int, default=None)
    parser.add_argument(
        "--targets",
        type=float,
        nargs="*",
        default=[0.5, 0.7, 0.9],
        help="target confidences of the NNFB variants (none: paper methods only)",
    )
    parser.add_argument("--lambda-curve", action="store_true", help="also compute Figure 3 for each data set")
    parser.add_argument("--methods", nargs="*", default=list(PAPER_METHODS), help="registered methods to run")
    parser.add_argument(
        "--expert-bounds",
        type=float,
        default=None,
        metavar="Q",
        help="bound every feature to the [Q, 1-Q] quantiles of the expert strokes (all methods)",
    )
    parser.add_argument("--out-dir", default=str(ROOT / "benchmarks" / "results"))
    parser.add_argument(
        "--tables-from",
        nargs="+",
        metavar="RESULTS.json",
        help="no run: rebuild tables.md and figure4.html from saved results (in this order)",
    )
    args = parser.parse_args()
    out_dir = Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if args.tables_from:
        saved = [r for path in args.tables_from for r in load_results(path)]
        (out_dir / "tables.md").write_text(tables_markdown(saved), encoding="utf-8")
        (out_dir / "paper_comparison.md").write_text(paper_comparison(saved), encoding="utf-8")
        print(paper_comparison(saved))
        effectiveness_vs_time(effectiveness_summary(saved)).write_html(out_dir / "figure4.html", include_plotlyjs="cdn")
        print(tables_markdown(saved))
        return 0
    methods = [*args.methods, *(TargetConfidenceNNFB(target=t) for t in args.targets)]
    suffix = "" if args.expert_bounds is None else f"_expertbounds{args.expert_bounds:g}"
    results: list[ProtocolResult] = []
    for path in map(Path, args.data):
        table = load_strokes(path, require_labels=True)
        bar, update = progress_bar(path.stem)
        settings = None if args.expert_bounds is None else expert_bounds(table, args.expert_bounds)
        result = run_protocol(table, methods=methods, settings=settings, progress=update, **protocol_options(args))
        bar.close()
        (out_dir / f"protocol_{path.stem}{suffix}.json").write_text(results_to_json([result]), encoding="utf-8")
        print(
            f"{path.stem}: {len(table)} strokes, folds {', '.join(result.config['test_novices'])}, "
            f"{result.seconds:.0f} s with {args.jobs} jobs",
            file=sys.stderr,
        )
        results.append(result)
    (out_dir / f"tables{suffix}.md").write_text(tables_markdown(results), encoding="utf-8")
    effectiveness_vs_time(effectiveness_summary(results)).write_html(
        out_dir / f"figure4{suffix}.html", include_plotlyjs="cdn"
    )
    if args.lambda_curve:
        for path in map(Path, args.data):
            figure3(path, out_dir, args.seed)
    print(tables_markdown(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
