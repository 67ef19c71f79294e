"""Feedback and the Tuning page's λ curve on a wide table, one measurement per fresh process (BENCHMARKS.md
"Wide tables").

Usage (from the checkout to measure; the table from ``benchmarks/make_wide_table.py``)::

    .venv/bin/python benchmarks/bench_wide.py feedback MODEL_DIR SESSION.csv C    # generate_feedback, NNFB
    .venv/bin/python benchmarks/bench_wide.py curve MODEL_DIR SESSION.csv C       # advice_curve (8 λ)

Prints wall and CPU seconds, milliseconds per stroke, the peak resident memory and the load average.
"""

from __future__ import annotations

import os
import resource
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path.cwd()))

from nnfb import FeedbackSettings, generate_feedback, load_strokes  # noqa: E402
from nnfb.bundle import ModelBundle  # noqa: E402
from nnfb.evaluation.sweep import advice_curve  # noqa: E402


def main() -> None:
    if len(sys.argv) != 5 or sys.argv[1] not in ("feedback", "curve"):
        sys.exit(__doc__)
    what, model, session, c = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
    bundle = ModelBundle.load(model)
    table = load_strokes(session, require_labels=False, features=bundle.feature_names)
    settings = FeedbackSettings(max_changes=c)
    wall, cpu = time.perf_counter(), time.process_time()
    if what == "feedback":
        n = len(generate_feedback(bundle, table, methods="nnfb", settings=settings).results)
    else:
        n = int(advice_curve(bundle, table, settings)["n_strokes"].iloc[0])
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        f"{what} m={len(bundle.feature_names)} C={c} n={n} wall={wall:.2f}s cpu={cpu:.2f}s "
        f"per_stroke_ms={1000 * wall / max(n, 1):.2f} maxrss_MB={rss:.0f} load={os.getloadavg()[0]:.1f}",
        flush=True,
    )


if __name__ == "__main__":
    main()
