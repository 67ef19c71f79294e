"""Benchmark (research view): the paper's evaluation protocol on the loaded data, with a progress bar; Tables 1–2
(times in milliseconds) and Figure 4. The run: :mod:`ui.benchmark`."""

from __future__ import annotations

from typing import Final

import streamlit as st

from nnfb import PAPER_METHODS, effectiveness_summary, quality_table, results_to_json, table1, table2
from nnfb.plots.evaluation import effectiveness_vs_time
from ui.benchmark import benchmark_tables, run_evaluation, say_unfinished, unfinished_run
from ui.config import method_label
from ui.figures import means_only, ms_table, readable_figure4, readable_methods, show_figure
from ui.frame import page_context
from ui.widgets import show_table

RESULTS = "benchmark.results"  # list of ProtocolResult, kept for the whole browser session
KEPT: Final = "session"  # the form's choices are kept too: they are what the results below were asked for with

ctx = page_context()
st.title("Benchmark")
st.markdown(
    "Re-run the paper's evaluation (Ma et al. 2017, section 5) on your data: the strokes of a randomly chosen novice "
    "are held out, every method suggests a change for each of them, and six independent classifiers judge whether "
    "the changed strokes look expert (**effectiveness**: the share of suggested strokes a classifier calls expert, "
    "Table 1). Table 2 gives the **time per suggestion**. "
    "Each held-out novice retrains every model, so start small."
)

tables = benchmark_tables(ctx)
unfinished = unfinished_run()  # before this run's form: a run started now marks itself again
with st.form("benchmark.form"):
    chosen = st.multiselect(
        "Data sets",
        list(tables),
        default=[ctx.source_label],
        key="benchmark.datasets",
        persist_state=KEPT,
        help="Table 2 has one column per data set. The first entry is the training data chosen in the sidebar.",
    )
    left, middle, right = st.columns(3)
    folds = left.number_input(
        "Held-out novices per data set",
        1,
        5,
        1,
        key="benchmark.folds",
        persist_state=KEPT,
        help="The paper averages over several; each one retrains every model.",
    )
    per_novice = middle.number_input(
        "Strokes scored per held-out novice",
        10,
        5000,
        60,
        step=10,
        key="benchmark.strokes",
        persist_state=KEPT,
        help="A random sample of the held-out novice's strokes (the paper scores all of them).",
    )
    train_rows = right.number_input(
        "Training strokes per data set (0 = all)",
        0,
        1_000_000,
        8000,
        step=1000,
        key="benchmark.rows",
        persist_state=KEPT,
        help="A random sample of the table keeps a run to a few minutes; 0 uses every stroke, as the paper does.",
    )
    methods = st.multiselect(
        "Methods",
        list(PAPER_METHODS),
        default=list(PAPER_METHODS),
        format_func=method_label,
        key="benchmark.methods",
        persist_state=KEPT,
    )
    st.caption(
        f"Uses the sidebar's C = {ctx.settings.max_changes} (the paper uses 1), λ = "
        f"{ctx.method_params['nnfb']['lam']:g}, ε = {ctx.method_params['nnfb']['eps']:g}, seed {ctx.seed}, and the "
        "ranges set on the Tuning page."
    )
    submitted = st.form_submit_button("Run the evaluation", type="primary")


if submitted:
    if not chosen or not methods:
        st.error("Choose at least one data set and one method.")
    else:
        done = run_evaluation(
            ctx, tables, chosen, methods, folds=int(folds), per_novice=int(per_novice), train_rows=int(train_rows)
        )
        if done is not None:
            st.session_state[RESULTS] = done

results = st.session_state.get(RESULTS)
if unfinished and not submitted:
    say_unfinished(bool(results))
if not results:
    st.info("Set the options above and press **Run the evaluation**; with these defaults a run takes 10–20 s.")
    st.stop()

st.subheader("Table 1 · Effectiveness")
effectiveness = readable_methods(table1(results))
if all(len(r.folds) == 1 for r in results):
    st.caption(
        "Share of the suggested strokes each evaluation classifier labels expert, on one held-out novice (with "
        "more held-out novices the table gives mean ± std over them)."
    )
    effectiveness = means_only(effectiveness)
else:
    st.caption(
        "Share of the suggested strokes each evaluation classifier labels expert (mean ± std over held-out novices)."
    )
show_table(effectiveness, key="benchmark.table1", hide_index=False)
st.subheader("Table 2 · Time per suggestion")
st.caption(
    "Milliseconds, mean ± std over every scored stroke (two significant digits); batched methods report the "
    "batch time divided by its strokes."
)
show_table(readable_methods(ms_table(table2(results, digits=12))), key="benchmark.table2", hide_index=False)
with st.expander("Latency of one stroke searched alone, and quality beyond the paper"):
    show_table(
        readable_methods(ms_table(table2(results, digits=12, latency=True))), key="benchmark.latency", hide_index=False
    )
    st.caption(
        "Violations must be 0; plausibility = share of suggested strokes whose 10 nearest training strokes are "
        "mostly expert."
    )
    show_table(readable_methods(quality_table(results)), key="benchmark.quality", hide_index=False)
st.subheader("Figure 4 · Effectiveness against time per suggestion")
show_figure(readable_figure4(effectiveness_vs_time(effectiveness_summary(results))), key="benchmark.figure4")
st.download_button(
    "Download the results (JSON)",
    results_to_json(results),
    file_name="nnfb-benchmark.json",
    mime="application/json",
    key="benchmark.download",
    help="The same format as 'python -m nnfb benchmark --out'.",
)
