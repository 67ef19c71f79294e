"""The paper's tables from protocol results: Table 1 (method × classifier), Table 2 (seconds per feedback), the
quality table beyond the paper, their Markdown, and the frames Figure 4 is drawn from."""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from nnfb.evaluation.classifiers import CLASSIFIERS
from nnfb.evaluation.results import ProtocolResult
from nnfb.text import count_text, significant


def _std(values: Sequence[float]) -> float:
    """Sample standard deviation over folds (0 for a single fold)."""
    array = np.asarray(values, dtype=float)
    return float(array.std(ddof=1)) if array.size > 1 else 0.0


def long_frame(results: Sequence[ProtocolResult]) -> pd.DataFrame:
    """One row per (data set, fold, method, classifier): effectiveness and the fold's time per feedback."""
    rows = []
    for result in results:
        for fold in result.folds:
            for scores in fold.methods:
                for classifier, value in scores.effectiveness.items():
                    rows.append(
                        {
                            "dataset": result.dataset,
                            "novice": fold.novice,
                            "method": scores.method,
                            "classifier": classifier,
                            "effectiveness": value,
                            "seconds": scores.seconds_mean,
                            "latency": scores.latency_mean,
                        }
                    )
    return pd.DataFrame(
        rows, columns=["dataset", "novice", "method", "classifier", "effectiveness", "seconds", "latency"]
    )


def effectiveness_summary(results: Sequence[ProtocolResult]) -> pd.DataFrame:
    """Per (data set, method, classifier): effectiveness mean/std over folds and time per feedback (Figure 4)."""
    frame = long_frame(results)
    grouped = frame.groupby(["dataset", "method", "classifier"], sort=False)
    summary = grouped.agg(
        effectiveness=("effectiveness", "mean"),
        effectiveness_std=("effectiveness", _std),
        seconds=("seconds", "mean"),
        latency=("latency", "mean"),
    )
    return summary.reset_index()


def table1(results: Sequence[ProtocolResult], digits: int = 2) -> pd.DataFrame:
    """The paper's Table 1: effectiveness "mean ± std" over folds, rows (data set, method), columns classifiers.

    A last column ``mean`` is the mean over the six classifiers (its ± is the std of the per-fold means).
    """
    rows = []
    for result in results:
        for method in result.methods:
            per_fold = [fold.method(method) for fold in result.folds]
            row = {"dataset": result.dataset, "method": method}
            for classifier in CLASSIFIERS:
                values = [s.effectiveness[classifier] for s in per_fold if classifier in s.effectiveness]
                row[classifier] = _pm(values, digits)
            row["mean"] = _pm([s.mean_effectiveness for s in per_fold], digits)
            rows.append(row)
    return pd.DataFrame(rows).set_index(["dataset", "method"]) if rows else pd.DataFrame()


def table2(
    results: Sequence[ProtocolResult], digits: int = 3, latency: bool = False, milliseconds: bool = False
) -> pd.DataFrame:
    """The paper's Table 2: seconds per feedback, rows methods, one column per data set.

    Each cell pools every evaluated stroke of every fold: mean ± std of the per-stroke seconds within the method's
    batch (``latency=True``: of one stroke searched alone, over the first ``latency_strokes`` strokes per fold).
    ``milliseconds=True`` writes milliseconds with ``digits`` significant digits (``0.21 ± 0.04``): the shipped
    methods take well under a millisecond a stroke in a batch, which seconds to three decimals write as 0.000.
    """
    columns: dict[str, dict[str, str]] = {}
    order: list[str] = []
    for result in results:
        column = {}
        for method in result.methods:
            if method not in order:
                order.append(method)
            per_fold = [fold.method(method) for fold in result.folds]
            if latency:
                n = [min(s.n_strokes, int(result.config.get("latency_strokes", 0))) for s in per_fold]
                stats = [(s.latency_mean, s.latency_std) for s in per_fold]
            else:
                n = [s.n_strokes for s in per_fold]
                stats = [(s.seconds_mean, s.seconds_std) for s in per_fold]
            mean, std = _pooled(n, stats)
            if not np.isfinite(mean):
                column[method] = "–"
            elif milliseconds:
                column[method] = f"{significant(mean * 1000, digits)} ± {significant(std * 1000, digits)}"
            else:
                column[method] = f"{mean:.{digits}f} ± {std:.{digits}f}"
        columns[result.dataset] = column
    frame = pd.DataFrame(columns, index=order)
    frame.index.name = "method"
    return frame


def quality_table(results: Sequence[ProtocolResult]) -> pd.DataFrame:
    """Beyond the paper: changes, L1, violations, plausibility, own-model success, no-feedback baseline."""
    rows = []
    for result in results:
        baseline = np.mean([np.mean(list(f.baseline.values())) for f in result.folds])
        for method in result.methods:
            per_fold = [fold.method(method) for fold in result.folds]
            rows.append(
                {
                    "dataset": result.dataset,
                    "method": method,
                    "strokes": sum(s.n_strokes for s in per_fold),
                    "mean changes": f"{np.mean([s.mean_changes for s in per_fold]):.2f}",
                    "mean L1": f"{np.mean([s.mean_l1 for s in per_fold]):.3f}",
                    "violations": sum(s.violations for s in per_fold),
                    "plausibility": _pm([s.plausibility for s in per_fold], 2),
                    "own model expert": _pm([s.own_share_expert for s in per_fold], 2),
                    "no-feedback baseline": f"{baseline:.2f}",
                }
            )
    return pd.DataFrame(rows).set_index(["dataset", "method"]) if rows else pd.DataFrame()


def tables_markdown(results: Sequence[ProtocolResult]) -> str:
    """Tables 1 and 2 (plus the quality table and the run's configuration) as Markdown."""
    results = list(results)
    parts = [
        "**Table 1.** Effectiveness (share of x_f each evaluation classifier labels expert; mean ± std over the "
        "test novices). Best per column in bold.",
        "",
        frame_to_markdown(_bold_best(table1(results))),
        "",
        "**Table 2.** Milliseconds per feedback (mean ± std over every evaluated stroke; batched methods report "
        "the batch time divided by its strokes).",
        "",
        frame_to_markdown(table2(results, digits=2, milliseconds=True)),
        "",
        "Latency of one stroke searched alone (milliseconds, mean ± std):",
        "",
        frame_to_markdown(table2(results, digits=2, latency=True, milliseconds=True)),
        "",
        "Feedback quality beyond the paper (violations must be 0; plausibility = share of x_f whose 10 nearest "
        "training strokes are mostly expert; no-feedback baseline = share of the unchanged strokes the six "
        "classifiers already label expert):",
        "",
        frame_to_markdown(quality_table(results)),
        "",
    ]
    for result in results:
        c = result.config
        sizes = ", ".join(f"{_text(f.novice)} {f.n_evaluated}/{f.n_test}" for f in result.folds)
        novices = ", ".join(_text(n) for n in c["test_novices"])
        parts.append(
            f"{_code(result.dataset)}: test novices {novices} (strokes evaluated/held out: {sizes}); "
            f"seed {c['random_state']}; C = {c['settings']['max_changes']}; SVM trained on "
            f"{c['svm_train_size']} strokes{_typicality(result)}; {result.seconds:.0f} s {_where(c)}."
        )
    return "\n".join(parts) + "\n"


def _typicality(result: ProtocolResult) -> str:
    """What β (the weight of values typical of experts) the methods that take one applied: the run's, set for
    every fold (``--typicality``), or each fold model's own, chosen at training; "" when no method takes one."""
    config = result.config
    by_beta: dict[str, list[str]] = {}
    for name in config.get("methods", []):
        applied = [fold.method(name).params.get("plausibility") for fold in result.folds]
        if not result.folds or any(beta is None for beta in applied):
            continue
        given = config.get("method_params", {}).get(name, {}).get("plausibility")
        if given is not None:
            text = f"β = {float(given):g} on every fold (set for the run)"
        else:
            folds = ", ".join(f"{_text(f.novice)} {beta:g}" for f, beta in zip(result.folds, applied, strict=True))
            text = f"β chosen at training on each fold ({folds})"
        by_beta.setdefault(text, []).append(name)
    return "".join(f"; typicality weight of {' and '.join(names)}: {text}" for text, names in by_beta.items())


def _where(config: dict[str, Any]) -> str:
    """How a run was executed, as recorded in its configuration (files before Dask say only ``n_jobs``)."""
    if config.get("executor") == "dask":
        workers = config.get("workers")
        return f"on a Dask cluster of {count_text(workers, 'worker') if isinstance(workers, int) else '? workers'}"
    jobs = config.get("n_jobs", 1)
    return f"with {count_text(jobs, 'job') if isinstance(jobs, int) else f'{jobs} jobs'}"


def frame_to_markdown(frame: pd.DataFrame) -> str:
    """A pipe table of ``frame`` with its index as the leading column(s)."""
    if frame.empty:
        return "_no results_"
    flat = frame.reset_index()
    names = frame.index.nlevels  # the leading columns: data set and method names, as the header's
    header = [_text(c) for c in flat.columns]  # a dataset's name (a file's) heads a column of Table 2
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for row in flat.itertuples(index=False):
        lines.append("| " + " | ".join(_text(v) if i < names else _cell(v) for i, v in enumerate(row)) + " |")
    return "\n".join(lines)


# What would make Markdown of a name more than its text: HTML, links, emphasis, code spans, a table's pipes.
_MARKDOWN = re.compile(r"([\\`*\[\]<>|])")


def _text(value: Any) -> str:
    """A name from the data (a data set's, a participant's) as Markdown text: its special characters escaped."""
    return _MARKDOWN.sub(r"\\\1", str(value))


def _code(name: str) -> str:
    """``name`` as a Markdown code span (shown as written), fenced so that a backtick in it cannot end the span."""
    if "`" not in name:
        return f"`{name}`"
    fence = "`" * (max(len(run) for run in re.findall(r"`+", name)) + 1)
    return f"{fence} {name} {fence}"


def _cell(value: Any) -> str:
    return str(value).replace("|", "\\|")


def _pm(values: Sequence[float], digits: int) -> str:
    values = [v for v in values if v is not None and np.isfinite(v)]
    if not values:
        return "–"
    return f"{np.mean(values):.{digits}f} ± {_std(values):.{digits}f}"


def _pooled(n: Sequence[int], stats: Sequence[tuple[float, float]]) -> tuple[float, float]:
    """Mean and (population) std of the union of groups given each group's size, mean and std."""
    sizes = np.asarray(n, dtype=float)
    means = np.array([m for m, _ in stats], dtype=float)
    stds = np.array([s for _, s in stats], dtype=float)
    keep = (sizes > 0) & np.isfinite(means) & np.isfinite(stds)
    if not keep.any():
        return float("nan"), float("nan")
    sizes, means, stds = sizes[keep], means[keep], stds[keep]
    mean = float((sizes * means).sum() / sizes.sum())
    variance = float((sizes * (stds**2 + (means - mean) ** 2)).sum() / sizes.sum())
    return mean, float(np.sqrt(max(variance, 0.0)))


def _bold_best(frame: pd.DataFrame) -> pd.DataFrame:
    """Bold the best mean of each classifier column within each data set, as in the paper."""
    if frame.empty:
        return frame
    out = frame.copy()
    for dataset in frame.index.get_level_values(0).unique():
        block = frame.loc[dataset]
        for column in frame.columns:
            means = block[column].map(lambda cell: float(cell.split(" ± ")[0]) if cell != "–" else -np.inf)
            best = means.max()
            for method in block.index[means == best]:
                out.loc[(dataset, method), column] = f"**{frame.loc[(dataset, method), column]}**"
    return out


__all__ = [
    "effectiveness_summary",
    "frame_to_markdown",
    "long_frame",
    "quality_table",
    "table1",
    "table2",
    "tables_markdown",
]
