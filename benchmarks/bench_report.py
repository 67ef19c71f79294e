"""Time to build a session feedback report (issues 6, 13, 14), stage by stage, on a saved model.

    python benchmarks/bench_report.py --model MODEL_DIR --reference sample_data/mastoidectomy.csv \
        --session sample_data/sessions/novice13_session2.csv --previous sample_data/sessions/novice13_session1.csv \
        --method all --repeats 3

Stages: loading (bundle, session, reference table), feedback per method (``feedback_in_chunks``, as the CLI runs
it), ``build_report`` (summary, outcome counts, debrief with the trend against ``--previous`` and three educator
decisions, settings, applied ranges), and each writer (HTML, the one-page debrief, CSV, JSON) with the size of its
output. Medians over ``--repeats`` runs; the feedback is timed once per method (it dominates and is what the
progress bar tracks).
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from nnfb.bundle import ModelBundle  # noqa: E402
from nnfb.data import load_strokes  # noqa: E402
from nnfb.methods import expand_method_names  # noqa: E402
from nnfb.report import (  # noqa: E402
    Report,
    SessionPoint,
    StrokeDecision,
    build_report,
    feedback_in_chunks,
    report_to_csv,
    report_to_debrief_html,
    report_to_html,
    report_to_json,
)
from nnfb.results import NOVICE_THRESHOLD, FeedbackResult, FeedbackRun  # noqa: E402

T = TypeVar("T")


def _timed(fn: Callable[[], T], repeats: int) -> tuple[T, float]:
    times: list[float] = []
    value: T | None = None
    for _ in range(repeats):
        start = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - start)
    assert value is not None, "repeats must be at least 1"
    return value, statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True)
    parser.add_argument("--reference", required=True, help="labelled table for the expert ranges")
    parser.add_argument("--session", required=True)
    parser.add_argument("--previous", action="append", default=[], help="earlier sessions, for the trend")
    parser.add_argument("--method", default="all")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", help="write the figures as JSON here")
    args = parser.parse_args()
    torch.set_num_threads(int(os.environ.get("NNFB_TORCH_THREADS", "1")))

    figures: dict[str, Any] = {"load_average_1min": os.getloadavg()[0], "cores": os.cpu_count()}
    start = time.perf_counter()
    bundle = ModelBundle.load(args.model)
    session = load_strokes(args.session, features=bundle.feature_names, schema=bundle.schema)
    reference = load_strokes(args.reference, features=bundle.feature_names, schema=bundle.schema, require_labels=True)
    figures["load_s"] = time.perf_counter() - start
    figures["n_strokes"] = len(session)

    methods = expand_method_names(args.method)
    per_method: dict[str, float] = {}
    results: list[FeedbackResult] = []
    settings: dict[str, Any] = {}
    for name in methods:
        start = time.perf_counter()
        run = feedback_in_chunks(bundle, session, methods=[name])
        per_method[name] = time.perf_counter() - start
        results.extend(run.results)
        settings = {**run.settings, **settings} if settings else dict(run.settings)
        settings.setdefault("method_params", {}).update(run.settings["method_params"])
    settings["methods"] = list(methods)
    run = FeedbackRun(tuple(results), settings)
    figures["feedback_s"] = per_method
    figures["feedback_total_s"] = sum(per_method.values())

    history = []
    for path in args.previous:
        earlier = load_strokes(path, features=bundle.feature_names, schema=bundle.schema)
        share = float((bundle.expert_probability(earlier.X) < NOVICE_THRESHOLD).mean())
        history.append(SessionPoint(Path(path).stem, None, share))
    novice = [r for r in run.results if r.method == "nnfb" and r.predicted_novice][:3]
    decisions = [
        StrokeDecision(r.row, action, note="benchmark")
        for r, action in zip(novice, ("accept", "reject", "accept"), strict=False)
    ]

    def build() -> Report:
        return build_report(
            bundle,
            session,
            run,
            reference,
            history=history,
            decisions=decisions,
            note="Steadier force near the facial nerve.",
        )

    report, figures["build_report_s"] = _timed(build, args.repeats)
    writers: tuple[tuple[str, Callable[[Report], str]], ...] = (
        ("html", report_to_html),
        ("debrief", report_to_debrief_html),
        ("csv", report_to_csv),
        ("json", report_to_json),
    )
    for name, writer in writers:
        text, seconds = _timed(functools.partial(writer, report), args.repeats)
        figures[f"{name}_s"] = seconds
        figures[f"{name}_bytes"] = len(text.encode("utf-8"))
    figures["report_only_s"] = figures["build_report_s"] + figures["html_s"]
    figures["load_average_1min_after"] = os.getloadavg()[0]
    text = json.dumps(figures, indent=2)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
