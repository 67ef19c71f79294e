"""Overview: what the dashboard is for, how to start, how to read the advice, and a glossary — in plain words."""

from __future__ import annotations

import streamlit as st

from nnfb import NOVICE_THRESHOLD
from ui.cache import novice_rows, session_probabilities
from ui.config import baseline_choices, method_name, plain_method
from ui.context import ReviewContext
from ui.frame import page_context
from ui.nav import go_to
from ui.session import advice_example, calibrated_on, metric_words
from ui.widgets import inline_text, plain_caption

ctx = page_context()
st.title("Feedback for simulator strokes")
st.markdown(
    "This dashboard turns a trainee's strokes into **one clear instruction per novice stroke**, such as "
    f"{advice_example(ctx)} A model learns what expert strokes "
    "look like from labelled strokes; for every stroke it rates as novice, it suggests one change to a value "
    "experts use, and says whether that change is enough to make the stroke expert-like (based on the NNFB method "
    "of Ma et al., IJCAI 2017)."
)

a, b, c = st.columns(3)
if isinstance(ctx, ReviewContext):  # a session to review
    p = session_probabilities(ctx)
    novices = novice_rows(ctx)
    a.metric("Strokes in this session", f"{len(ctx.session):,}")
    b.metric(
        "Rated novice",
        f"{len(novices):,}",
        help=f"Strokes whose confidence of being expert-like is below {NOVICE_THRESHOLD:g}.",
    )
    c.metric(
        "Mean confidence",
        f"{p.mean():.2f}" if len(p) else "–",
        help="Mean confidence that a stroke is expert-like (0–1).",
    )
    plain_caption(f"Session: {ctx.session_label}. Model: {ctx.source_label}.", [ctx.session_label, ctx.source_label])
else:
    st.info(inline_text(ctx.no_session), icon=":material/info:")  # names metrics and files from the data

st.subheader("Quick start")
st.markdown(
    """
1. **Choose the data** in the sidebar: a sample procedure and a sample session are loaded already; pick
   *Upload…* to use your own CSV files (one row per stroke). Uploads are kept in the session library unless you
   switch that off; a file with several trainees or sessions is reviewed one session at a time.
2. **Session** page: every stroke's confidence over time; novice strokes are marked. The table shows NNFB's
   suggestion for each novice stroke and whether it makes the stroke expert-like. Click a row to open that stroke.
3. **Stroke** page: NNFB's suggestion and whether it is enough, why the stroke is novice-like, other changes you
   could coach instead, the other methods side by side, your decision (accept, reject or write your own change,
   with a note), the stroke against experts and novices, and a *what-if* editor to try changes by hand.
4. **Tuning** page: the range every metric may take in a suggestion (freeze the ones a trainee cannot change),
   and what the preference for small changes (λ) does to this session's suggestions.
5. **Report** page: the one-page debrief for the trainee and the downloads. **Sessions** and **Progress**: the
   session library, a trainee's sessions over time, two sessions side by side, and every trainee at a glance.
6. **Live** page: the session replayed as the simulator would send it, with each novice stroke's feedback as it
   arrives. **Raw log** page: a simulator's raw log of the drill tip (time and position), cut into strokes and
   rated like a session.

Settings in the sidebar (C, λ, the other methods, the ranges set on *Tuning*) apply to every page. The
*Research view* switch at the bottom of the sidebar adds what the paper's evaluation needs (the Benchmark page).
"""
)
if st.button("Open the session", type="primary", key="overview.open_session", disabled=ctx.session is None):
    go_to("pages/session.py")

st.subheader("How to read the advice")
st.markdown(
    f"""
- **Confidence** (0–1): how sure the network is that a stroke is expert-like. {calibrated_on(ctx)} Below
  {NOVICE_THRESHOLD:g} a stroke counts as novice and gets a suggestion.
- **The suggestion** changes one metric (at most *C*) to a value experts use. It stays in the **experts' range** —
  where 90 % of the expert strokes in the training data are (their 5th–95th percentile) — unless you set other
  bounds on the Tuning page or switch *Keep suggestions where experts are* off. The sentence gives the experts'
  range alongside, and what else changes with it where metrics are tied (in the sample data, a longer duration at
  the same stroke length means a slower drill speed).
- **Makes it expert-like** means that with the suggested change the network's confidence is at least
  {NOVICE_THRESHOLD:g}. The Stroke page shows that in a green box. When no single allowed change is enough, it says
  so in a yellow box and gives the closest change, and what one more change would do; when the preference for small
  changes (λ) chose a change that is not enough, it says that too, and what would be.
- **Why this stroke is novice-like** lists every metric by how much moving it alone to the experts' median would
  add to the confidence: the top ones are what hold the stroke back. A frozen metric is never changed by a
  suggestion, so a stroke held back mainly by one cannot be fixed without it.
- **Other changes to coach** are NNFB's best changes of other metrics, each with the confidence it would give,
  so you can pick the one that suits the trainee.
"""
)

st.subheader("Glossary")
methods = "\n".join(
    f"  - **{plain_method(m)}** — {method_name(m)} in the paper." for m in ("nnfb", *baseline_choices(False))
)
st.markdown(
    f"""
- **Stroke**: one continuous motion, one row of the table; its **metrics** (here {metric_words(ctx)}) are the
  numbers the simulator measures.
- **Expert-like / novice**: how the model rates a stroke — expert-like from a confidence of {NOVICE_THRESHOLD:g}
  on, novice below it.
- **Confidence**: the model's confidence that a stroke is expert-like, from 0 to 1 (the *confidence after* a
  suggestion rates the stroke with the change made).
- **Second opinion**: a different model (a random forest) rating the same suggestion, so that one model's quirks
  show.
- **Experts' range**: where 90 % of the expert strokes of the training data lie for a metric (their 5th–95th
  percentile); suggestions stay inside it by default.
- **Valid range**: what the simulator can produce at all; **allowed range**: where a suggestion may go, the
  experts' range unless you set your own on the Tuning page.
- **Frozen metric**: one no suggestion may change (e.g. one the trainee cannot control).
- **C**: the most metrics one suggestion may change. One change is easiest to act on.
- **λ, the preference for small changes**: larger λ keeps the suggested value closer to what the trainee did,
  even when that is no longer enough (the Tuning page shows how much it matters on this session).
- **Session**: one trainee's strokes in one sitting — one (participant, session) pair of a file.
- **Session library**: the file on this computer that keeps stored sessions, the models and training tables they
  were reviewed with, and your decisions (the Sessions page).
- **Decision**: your verdict on a suggestion — accepted, rejected, or replaced by your own change (marked as
  yours in the report) — with an optional note.
- **The methods** compared with NNFB (the paper's short name after each):
{methods}
"""
)
