"""Live: replay the session under review at the simulator's pace, as a trainee would have been told, stroke by stroke.

The replay (:class:`nnfb.Replay`) sends each stroke, when its turn comes, through the same engine as
``python -m nnfb stream`` (its CSV line is parsed and NNFB runs on that one stroke with the cached model), so the
latency shown is measured, not replayed. Nothing is computed ahead of time. The view is a fragment that reruns
every half second while playing and takes in the strokes due by the wall clock since then (about 7–8 at 15 strokes
per second); AppTest, which cannot wait for those ticks, drives the same tick through ordinary reruns and the
"Next stroke" button.
"""

from __future__ import annotations

import json

import numpy as np
import streamlit as st

from nnfb import Replay
from ui.frame import review_context
from ui.live import REAL_TIME_LIMIT_MS, card, timeline
from ui.state import arrived_on_page
from ui.widgets import inline_text, literal, markdown_safe, ms_text, session_picker, strokes_text

TICK_SECONDS = 0.5
SPEEDS = (1, 2, 5, 10, 15, 30, 60)  # strokes per second; the simulator of the paper makes about 15
DEFAULT_SPEED = 15
RECENT_CARDS = 4
SPEED = "live.speed"
REPLAY = "live.replay"  # the Replay of the session under review
REPLAY_KEY = "live.replay_key"  # what is being replayed: session, model and settings

ctx = review_context()
session = ctx.session
replay_key = json.dumps(
    [ctx.session_key, ctx.bundle.cache_key, ctx.settings.to_dict(), ctx.method_params, ctx.seed],
    sort_keys=True,
    default=str,
)
if SPEED not in st.session_state:
    st.session_state[SPEED] = DEFAULT_SPEED
if st.session_state.get(REPLAY_KEY) != replay_key or REPLAY not in st.session_state:
    st.session_state[REPLAY] = Replay(
        ctx.bundle,
        session,
        settings=ctx.settings,
        method_params=ctx.method_params,
        random_state=ctx.seed,
        name=ctx.session_label or "session",
        speed=st.session_state[SPEED],
    )
    st.session_state[REPLAY_KEY] = replay_key
replay: Replay = st.session_state[REPLAY]
# Nothing replays while the page is not shown: coming back, the replay is paused where it was left (else the wall
# clock's strokes of the time away came due at once, said as "… behind the simulator's pace; lower the speed").
left_playing = arrived_on_page() and replay.playing
if left_playing:
    replay.toggle()

# -- header and controls --------------------------------------------------------------------------------------
st.title("Live")
session_picker(ctx)
st.caption(
    f"Replays {inline_text(ctx.session_label)} ({strokes_text(len(session))}) as a simulator would send it. Each stroke's NNFB "
    "feedback is computed when the stroke arrives, and its latency is measured (the paper asks for under 1 s)."
)
playing, at_end = replay.playing, replay.at_end
if left_playing:
    st.info(
        f"Paused when you left the page, after {strokes_text(replay.position)}: press Resume to go on.",
        icon=":material/pause:",
    )
play, step, again, pace = st.columns([1, 1, 1, 3], vertical_alignment="bottom")
play.button(
    "Pause" if playing else ("Replay" if at_end else ("Resume" if replay.position else "Play")),
    key="live.play",
    type="primary",
    icon=":material/pause:" if playing else ":material/play_arrow:",
    on_click=replay.toggle,
    use_container_width=True,
)
step.button(
    "Next stroke",
    key="live.step",
    icon=":material/skip_next:",
    disabled=playing or at_end,
    on_click=replay.step,
    args=(1,),
    use_container_width=True,
    help="While paused: send the next stroke only.",
)
again.button("Restart", key="live.restart", icon=":material/replay:", on_click=replay.restart, use_container_width=True)
pace.select_slider(
    "Strokes per second",
    SPEEDS,
    key=SPEED,
    on_change=lambda: replay.clock.set_speed(st.session_state[SPEED]),
    help="The paper's simulator records about 15 strokes per second.",
)


# -- the running view -----------------------------------------------------------------------------------------
@st.fragment(run_every=TICK_SECONDS if playing else None)
def live_view() -> None:
    if replay.tick():
        st.rerun()  # the end of the session: the whole page, as the Play button and the tick rate change
    feed = replay.arrivals
    strokes = [f for f in feed if f.error is None]
    novices = [f for f in strokes if f.novice]
    latencies = np.asarray([f.latency_ms for f in feed], dtype=float)
    a, b, c, d = st.columns(4)
    a.metric("Strokes arrived", f"{len(feed):,} of {len(session):,}")
    b.metric("Rated novice", f"{len(novices):,}")
    c.metric(
        "Median latency",
        ms_text(float(np.median(latencies)) / 1000.0) if latencies.size else "–",
        help="From the stroke's CSV line arriving to its feedback being ready: parsing, NNFB on the network, "
        "verification and the sentence.",
    )
    c_worst = ms_text(float(latencies.max()) / 1000.0) if latencies.size else "–"
    d.metric("Slowest stroke", c_worst, help=f"The paper's real-time limit is {REAL_TIME_LIMIT_MS:.0f} ms.")
    n, ms = replay.batch
    if replay.playing and n:
        behind = replay.clock.behind
        st.caption(
            f"Latest tick: {strokes_text(n)} in {ms:.0f} ms of a {TICK_SECONDS * 1000:.0f} ms tick"
            + (f" — {strokes_text(behind)} behind the simulator's pace; lower the speed." if behind else ".")
        )

    timeline(strokes, session)
    if not feed:
        if replay.playing:
            st.info("Playing: the first stroke arrives in a moment.", icon=":material/play_arrow:")
        else:
            st.info("Press **Play** to replay the session, or **Next stroke** to send one stroke at a time.")
        return
    if not novices:
        st.success("No novice stroke so far: nothing to correct yet.")
    else:
        latest = novices[-1]
        # The card names the stroke as text; the heading only when Markdown cannot change its id.
        st.subheader(
            f"Latest feedback — stroke {literal(latest.stroke)}" if markdown_safe(latest.stroke) else "Latest feedback"
        )
        card(latest, big=True)
        earlier = novices[-RECENT_CARDS - 1 : -1][::-1]
        if earlier:
            st.markdown("**Earlier novice strokes**")
            for column, item in zip(st.columns(len(earlier)), earlier, strict=True):
                with column:
                    card(item, big=False)
    for item in [f for f in feed if f.error is not None][-3:]:
        st.error(f"Stroke at row {item.row + 1} could not be read: {inline_text(item.error)}")


live_view()
