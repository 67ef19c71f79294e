"""AppTest of the Live page: it replays the session stroke by stroke, plays, pauses, restarts, and shows a feedback
card with the measured latency for novice strokes.

AppTest cannot wait for the fragment's ``run_every`` ticks, so the tests drive the same tick through reruns (a run
while playing takes in the strokes due by the wall clock) and the "Next stroke" button.
"""

from __future__ import annotations

import re
import time

import pytest
from streamlit.testing.v1 import AppTest

from tests.app.apptest import open_app


def open_live() -> AppTest:
    return open_app("pages/live.py")


def metrics(at: AppTest) -> dict[str, str]:
    return {m.label: m.value for m in at.metric}


def arrived(at: AppTest) -> int:
    shown = metrics(at)["Strokes arrived"]
    return int(shown.split(" of ")[0].replace(",", ""))


def click(at: AppTest, key: str) -> AppTest:
    at.button(key=key).click().run()
    assert not at.exception, at.exception
    return at


def test_live_page_opens_paused_at_the_first_stroke():
    at = open_live()
    assert at.title[0].value == "Live"
    assert metrics(at)["Strokes arrived"] == "0 of 320"
    assert at.button(key="live.play").label == "Play"
    assert at.select_slider(key="live.speed").value == 15
    assert any("Press **Play**" in i.value for i in at.info)


def test_next_stroke_sends_one_stroke_and_a_novice_stroke_brings_up_its_card():
    at = open_live()
    for expected in range(1, 41):
        click(at, "live.step")
        assert arrived(at) == expected
        if metrics(at)["Rated novice"] != "0":
            break
    else:
        pytest.fail("no novice stroke among the first 40 of a novice's session")
    card = metrics(at)
    # milliseconds with two significant digits: "0.52 ms", "3.1 ms", "27 ms"
    assert "Confidence" in card and re.fullmatch(r"[\d,]+(\.\d+)? ms", card["Latency"]), card
    assert len(re.sub(r"\D", "", card["Latency"]).strip("0")) <= 2, card["Latency"]  # two significant digits
    assert float(card["Latency"].removesuffix(" ms").replace(",", "")) < 1000.0, "the paper's real-time limit"
    sentences = [t.value for t in at.main.text]  # the sentence names metrics from the data: plain text
    assert any(re.search(r"(Increase|Decrease) .+ from .+ to ", s) for s in sentences), sentences
    # The box says in our words whether following it is enough: green only when it makes the stroke expert-like.
    boxes = [(kind, box.value) for kind in ("success", "warning", "info") for box in getattr(at.main, kind)]
    assert any(kind in ("success", "warning") and "expert-like" in text for kind, text in boxes), boxes
    assert any(h.value.startswith("Latest feedback — stroke") for h in at.subheader)


def test_play_takes_in_strokes_at_the_wall_clock_pace_then_pause_holds_still():
    at = open_live()
    at.select_slider(key="live.speed").set_value(60).run()
    click(at, "live.play")
    assert at.button(key="live.play").label == "Pause"
    time.sleep(0.6)
    at.run()  # a tick: the strokes due since Play (about 60 per second, at most 2 s' worth per tick)
    first = arrived(at)
    assert 1 <= first < 320, "some strokes arrive, not the whole session at once"
    time.sleep(0.3)
    at.run()
    assert arrived(at) > first, "playing keeps taking in strokes"
    click(at, "live.play")  # pause
    paused = arrived(at)
    assert at.button(key="live.play").label == "Resume"
    time.sleep(0.3)
    at.run()
    assert arrived(at) == paused, "paused: no stroke arrives"
    assert metrics(at)["Median latency"].endswith(" ms")
    click(at, "live.restart")
    assert arrived(at) == 0 and at.button(key="live.play").label == "Play"


def test_a_replay_runs_to_the_end_of_the_session_and_stops():
    at = open_live()
    at.select_slider(key="live.speed").set_value(60).run()
    # The replay's clock runs ahead of the wall clock by what the test has "waited", so each tick finds half a
    # second's strokes due without sleeping for it (the wall-clock pace itself is the test above's).
    waited = [0.0]
    replay = at.session_state["live.replay"]
    replay.clock.clock = lambda: time.monotonic() + waited[0]
    click(at, "live.play")
    for _ in range(30):
        if at.button(key="live.play").label != "Pause":
            break
        waited[0] += 0.5
        at.run()
        assert not at.exception, at.exception
    assert at.session_state["live.replay"] is replay, "the page replayed with the clock the test drives"
    assert metrics(at)["Strokes arrived"] == "320 of 320"
    assert at.button(key="live.play").label == "Replay"
    assert at.button(key="live.step").disabled


def test_leaving_the_page_mid_replay_pauses_it_where_it_was():
    """An educator who left the Live page while it played came back to a replay that had run on by the wall clock,
    under "281 stroke(s) behind the simulator's pace; lower the speed" (nothing was slow: nobody was watching). It
    is paused where it was left, and says so."""
    at = open_live()
    waited = [0.0]
    replay = at.session_state["live.replay"]
    replay.clock.clock = lambda: time.monotonic() + waited[0]
    click(at, "live.play")
    waited[0] += 0.5
    at.run()
    left = arrived(at)
    assert 1 <= left < 320
    at.switch_page("pages/overview.py").run()
    waited[0] += 60.0
    at.switch_page("pages/live.py").run()
    assert not at.exception, at.exception
    assert arrived(at) == left and at.button(key="live.play").label == "Resume"
    captions = " ".join(c.value for c in at.caption)
    assert "behind the simulator's pace" not in captions
    assert any("Paused when you left the page" in i.value for i in at.info)
    click(at, "live.play")
    waited[0] += 0.5
    at.run()
    assert arrived(at) > left and "behind" not in " ".join(c.value for c in at.caption)


def test_while_the_first_stroke_is_on_its_way_the_page_does_not_ask_to_press_play():
    """Just after Play (or Replay, at the end of a one-stroke session), before the first stroke is due, the page
    said "Press **Play** to replay the session" under a button that reads Pause."""
    at = open_live()
    at.select_slider(key="live.speed").set_value(1).run()
    click(at, "live.play")
    assert at.button(key="live.play").label == "Pause" and arrived(at) == 0
    said = [i.value for i in at.info]
    assert not any("Press **Play**" in s for s in said) and any("first stroke" in s for s in said), said
