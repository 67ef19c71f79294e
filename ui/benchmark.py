"""The Benchmark page's parts (research view): the data sets offered and the run of the paper's evaluation
protocol over them, with a progress bar."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import streamlit as st

from nnfb import InputError, StrokeTable, run_protocol, training_subset
from ui.cache import sample_table
from ui.config import SAMPLE_DIR, SAMPLE_TRAINING
from ui.context import AppContext
from ui.widgets import inline_text


def benchmark_tables(ctx: AppContext) -> dict[str, StrokeTable]:
    """The data sets offered, by label: the training data chosen in the sidebar first, then the other samples."""
    tables = {ctx.source_label: ctx.training}
    for filename, label in SAMPLE_TRAINING.items():
        if label != ctx.source_label and (SAMPLE_DIR / filename).is_file():
            tables[label] = sample_table(filename)
    return tables


RUNNING = "benchmark.running"  # set while a run is under way; still set on the next run: it was stopped half-way


def unfinished_run() -> bool:
    """Whether the last evaluation was stopped before it finished (the educator left the page, or pressed Stop:
    Streamlit ends the script where it is); said once."""
    return bool(st.session_state.pop(RUNNING, False))


def say_unfinished(results: bool) -> None:
    """The warning that the last run was stopped half-way: the ``results`` on the page are the run's before it."""
    st.warning(
        "The last run did not finish (it was stopped, or you left the page while it ran)"
        + ("; the results below are from the run before it." if results else "."),  # the box below says what to do
        icon=":material/warning:",
    )


def run_evaluation(
    ctx: AppContext,
    tables: Mapping[str, StrokeTable],
    chosen: Sequence[str],
    methods: Sequence[str],
    *,
    folds: int,
    per_novice: int,
    train_rows: int,
) -> list[Any] | None:
    """The protocol on each chosen data set (a seeded ``train_rows`` sample of it, 0 = all) with the context's
    settings, a progress bar across them; ``None`` when it cannot run (said on the page)."""
    results = []
    st.session_state[RUNNING] = True  # no try/finally: a stopped script must leave it set
    bar = st.progress(0.0, text="Starting…")
    try:
        for i, label in enumerate(chosen):
            # A seeded sample of the table, under the table's own name (Table 2 names its columns by it).
            table = training_subset(tables[label], int(train_rows) or None, ctx.seed, name=tables[label].name)

            def report(done: int, total: int, message: str, i: int = i, label: str = label) -> None:
                share = (i + done / max(total, 1)) / len(chosen)
                bar.progress(min(share, 1.0), text=f"{label}: {message} ({done}/{total})")

            results.append(
                run_protocol(
                    table,
                    test_novices=int(folds),
                    methods=list(methods),
                    settings=ctx.settings,
                    method_params=ctx.method_params,
                    max_test_strokes=int(per_novice),
                    random_state=ctx.seed,
                    progress=report,
                )
            )
    except InputError as err:
        st.session_state.pop(RUNNING, None)
        bar.empty()
        st.error(f"Not run — {inline_text(err)}")
        return None
    st.session_state.pop(RUNNING, None)
    bar.progress(1.0, text=f"Done in {sum(r.seconds for r in results):.0f} s.")
    return results
