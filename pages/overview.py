"""Overview: what the dashboard is for and how to start, in plain words."""

from __future__ import annotations

import streamlit as st

from nnfb import NOVICE_THRESHOLD
from ui.cache import novice_rows, session_probabilities
from ui.frame import page_context
from ui.nav import go_to
from ui.widgets import plain_caption

ctx = page_context()
st.title("Feedback for simulator strokes")
st.markdown(
    "This dashboard turns a trainee's drilling strokes into **one clear instruction per novice stroke**, such as "
    "*“Increase drill force from 0.22 N to 0.48 N (experts: 0.25–0.86 N).”* A model learns what expert strokes "
    "look like from labelled strokes; for every stroke it rates as novice, it suggests one change to a value "
    "experts use, and says whether that change is enough to make the stroke expert-like (based on the NNFB method "
    "of Ma et al., IJCAI 2017)."
)

p = session_probabilities(ctx)
novices = novice_rows(ctx)
a, b, c = st.columns(3)
a.metric("Strokes in this session", f"{len(ctx.session):,}")
b.metric(f"Rated novice (expert probability < {NOVICE_THRESHOLD:g})", f"{len(novices):,}")
c.metric("Mean expert probability", f"{p.mean():.2f}" if len(p) else "–")
plain_caption(f"Session: {ctx.session_label}. Model: {ctx.source_label}.", [ctx.session_label, ctx.source_label])

st.subheader("Quick start")
st.markdown(
    """
1. **Choose the data** in the sidebar: a sample procedure and a sample session are loaded already; pick
   *Upload…* to use your own CSV files (one row per stroke).
2. **Session** page: every stroke's rating over time; novice strokes are marked. The table shows NNFB's
   suggestion for each novice stroke and whether it makes the stroke expert-like. Click a row to open that stroke.
3. **Stroke** page: NNFB's suggestion and whether it is enough, why the stroke is novice-like, other changes you
   could coach instead, the other methods side by side, the stroke against experts and novices, and a *what-if*
   editor to try changes by hand.
4. **Tuning** page: the range every metric may take in a suggestion (freeze the ones a trainee cannot change),
   and what the preference for small changes (λ) does to this session's suggestions.
5. **Benchmark** page: re-run the paper's evaluation on the loaded data.

Settings in the sidebar (C, λ, the baselines, the ranges set on *Tuning*) apply to every page.
"""
)
if st.button("Open the session", type="primary", key="overview.open_session"):
    go_to("pages/session.py")

st.subheader("How to read the advice")
st.markdown(
    f"""
- **Confidence** (0–1): how sure the network is that a stroke is expert-like. It is calibrated on trainees it
  never saw in training, so a confidence of 0.7 means that about 7 in 10 such strokes are expert strokes. Below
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

with st.expander("What the settings and other numbers mean"):
    st.markdown(
        """
- **C**: the most metrics one suggestion may change. One change is easiest to act on.
- **λ** (lambda): how strongly NNFB prefers small changes. Larger λ → the suggested value stays closer to what the
  trainee did, even when that is no longer enough (the Tuning page shows how much it matters on this session).
- **Expert probability**: the same number as the confidence, on the Session page and in the tables.
- **Second opinion**: a different model (a random forest) rates the same suggestion, so one model's quirks show.
"""
    )
