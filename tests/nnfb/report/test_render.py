"""The HTML page and the one-page debrief: the debrief comes first, then summary, outcomes, advice, every stroke
(with its outcome, drivers, best alternative and the educator's decision) and the settings; they fetch nothing, run
only their own scripts (CSP by hash; the debrief none), stay inert for hostile ids, feature names and notes, render
in a real browser, and the debrief prints on one A4 or Letter page. Also the format dispatch of render_report."""

from __future__ import annotations

import base64
import hashlib
import html
import re
from collections import Counter
from dataclasses import replace
from html.parser import HTMLParser
from importlib import resources

import numpy as np
import pytest
from markupsafe import escape

from nnfb.errors import InputError
from nnfb.feedback import generate_feedback
from nnfb.methods import METHODS
from nnfb.report import (
    MAX_NOTE,
    SessionPoint,
    StrokeDecision,
    build_report,
    format_for_path,
    render_report,
    report_to_debrief_html,
    report_to_html,
)
from nnfb.report.model import OutcomeCounts
from nnfb.report.page_debrief import _outcome_text
from nnfb.report.page_words import percent, probability
from nnfb.results import Driver
from nnfb.wording import confidence_text
from tests.nnfb.report.conftest import HOSTILE_NOTE, NOTE, SETTINGS, STAMP, make_decisions


def test_html_contains_summary_and_advice(report, html_text):
    s = report.summary
    assert f"<title>{s.title}</title>" in html_text
    assert f"{s.n_novice} ({s.novice_share:.0%})" in html_text
    assert f"<div class='v'>{s.n_strokes}</div>" in html_text
    assert s.advice, "the small model should suggest something"
    top = s.advice[0]
    assert f"<b>{top.text}</b> — {top.share:.0%} of novice strokes ({top.count})" in html_text


def _stroke_rows(text):
    body = text.split("<table class='strokes'>", 1)[1].split("</table>", 1)[0]
    return re.findall(r"<tr class='(novice|expert)'>(.*?)</tr>", body, flags=re.DOTALL)


def test_html_marks_whether_each_suggestion_reaches_expert(report, html_text):
    rows = _stroke_rows(html_text)
    nnfb = {r.row: r for r in report.results if r.method == "nnfb"}
    missed = reached = 0
    for i, (_, cells) in enumerate(rows):
        result = nnfb[i]
        if not result.predicted_novice:
            assert "class='oc" not in cells
        elif result.reached_expert:
            reached += 1
            assert "<td class='oc reached'>✓ reaches expert</td>" in cells
        else:
            missed += 1
            words = {
                "not_reached": "not reached",
                "smaller_preferred": "smaller change preferred",
                "no_change": "no change possible",
            }[result.outcome]
            assert f"<td class='oc missed'>✗ {words}</td>" in cells
    counts = report.summary.outcomes_of("nnfb")
    assert (reached, missed) == (counts.reached, counts.not_reaching) and missed > 0
    table = html_text.split("<table class='outcomes'>", 1)[1].split("</table>", 1)[0]
    assert f"<td>NNFB</td><td>{counts.n_searched}</td><td class='reached'>{counts.reached}</td>" in table


def test_html_shows_top_drivers_and_the_best_alternative(report, html_text):
    rows = _stroke_rows(html_text)
    nnfb = {r.row: r for r in report.results if r.method == "nnfb"}
    shown = 0
    for i, (_, cells) in enumerate(rows):
        result = nnfb[i]
        if not result.predicted_novice:
            continue
        top = result.drivers[0]
        if top.effect >= 0.01:
            label = top.feature.replace("_", " ")
            assert re.search(rf"<td class='drv'>{label}( \(frozen\))? \+{top.effect:.2f}", cells)
        if result.alternatives:
            best = max(result.alternatives, key=lambda a: a.p_expert_after)
            assert f"(confidence {html.escape(confidence_text(best.p_expert_after))})</td>" in cells
            shown += 1
    assert shown > 0


def test_html_lists_every_stroke_with_suggestions(report, html_text, session):
    body = html_text.split("<table class='strokes'>", 1)[1].split("</table>", 1)[0]
    rows = re.findall(r"<tr class='(novice|expert)'>(.*?)</tr>", body, flags=re.DOTALL)
    assert len(rows) == len(session)
    ids = [re.findall(r"<td>(.*?)</td>", cells)[1] for _, cells in rows]
    assert ids == session.stroke_ids()
    novice = [r for r in report.results if r.method == "nnfb" and r.predicted_novice]
    assert sum(kind == "novice" for kind, _ in rows) == len(novice)
    for result in novice:
        assert html.escape(result.message, quote=False) in body  # "confidence < 0.0001" is "&lt; 0.0001" in HTML
        assert (
            html.escape(f"{confidence_text(result.p_expert_before)} → {confidence_text(result.p_expert_after)}") in body
        )


def test_html_has_both_charts_and_inlines_plotly_once(html_text):
    assert html_text.count('id="nnfb-timeline"') == 1 and html_text.count('id="nnfb-ranges"') == 1
    assert html_text.count("Plotly.newPlot") >= 2
    # plotly.js's own banner appears exactly once: the library is inlined a single time.
    assert len(re.findall(r"plotly\.js v\d", html_text)) == 1


def test_html_records_settings(report, html_text):
    assert "Preference for small changes (λ)</th><td>0.07</td>" in html_text
    assert (
        "Suggestions kept within</th><td>the experts&#39; 5th–95th percentile — except where the educator" in html_text
    )
    assert "Frozen features</th><td>duration</td>" in html_text
    assert f"Model id</th><td>{report.settings['model_id']}</td>" in html_text
    assert "Seed</th><td>3</td>" in html_text
    command = report.settings["command"]
    assert "--lambda 0.07" in command and "--freeze duration" in command and "--bound drill_force=0.1:0.9" in command
    # The model was trained with seed 0 and the methods used 3: the command trains the model again, so it says 0
    # (the report warns that seeded methods may then differ).
    assert "--seed 0" in command and "--method nnfb,exhaustive" in command and "--expert-range 0.05" in command
    assert any("trained with seed 0 and the feedback used seed 3" in w for w in report.warnings)
    ranges = html_text.split("<table class='bounds'>", 1)[1].split("</table>", 1)[0]
    assert (
        "<td>drill_force</td><td></td><td>0.01–0.90</td><td>0.36–0.74</td><td>0.10–0.90</td><td>set by the educator"
        in ranges
    )
    assert ranges.count("experts&#39; 5th–95th percentile") == 5 and "no (frozen)" in ranges


def test_template_and_stylesheet_are_package_data_and_the_stylesheet_is_inlined_unchanged(html_text):
    templates = resources.files("nnfb.report") / "templates"
    assert (templates / "report.html.j2").is_file()
    css = (templates / "report.css").read_text(encoding="utf-8")
    debrief = (templates / "debrief.css").read_text(encoding="utf-8")
    assert "@media print" in css and "@page wide" in css and "break-after: page" in debrief
    style = html_text.split("<style>", 1)[1].split("</style>", 1)[0]
    assert style.strip() == (css.strip() + "\n" + debrief.strip())
    for name in ("_debrief.html.j2", "debrief.html.j2"):
        assert (templates / name).is_file()


class _Resources(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.urls: list[str] = []
        self.tags: Counter[str] = Counter()
        self.csp: str | None = None

    def handle_starttag(self, tag, attrs):
        self.tags[tag] += 1
        values = dict(attrs)
        for name in ("src", "href", "action", "data", "poster", "srcset"):
            if values.get(name):
                self.urls.append(values[name])
        if tag == "meta" and values.get("http-equiv", "").lower() == "content-security-policy":
            self.csp = values["content"]


def test_html_fetches_nothing_and_allows_only_its_own_scripts(html_text):
    parser = _Resources()
    parser.feed(html_text)
    assert parser.urls == []
    # Outside the scripts (plotly.js's code holds URL strings for map tiles it never loads here: CSP blocks them).
    markup = re.sub(r"<script[^>]*>.*?</script>", "", html_text, flags=re.DOTALL)
    assert not re.search(r"(src|href)\s*=\s*['\"]?\s*(https?:)?//", markup, flags=re.IGNORECASE)
    assert "@import" not in markup and "url(" not in markup
    assert parser.csp and "default-src 'none'" in parser.csp and "connect-src 'none'" in parser.csp
    assert "'unsafe-inline'" not in parser.csp.split("script-src", 1)[1].split(";", 1)[0]
    scripts = re.findall(r"<script[^>]*>(.*?)</script>", html_text, flags=re.DOTALL)
    for code in scripts:
        digest = base64.b64encode(hashlib.sha256(code.encode()).digest()).decode()
        assert f"'sha256-{digest}'" in parser.csp


def test_html_without_plotlyjs_is_small(report):
    assert len(report_to_html(report, include_plotlyjs=False)) < 1_000_000


def test_hostile_html_is_inert(hostile):
    text = report_to_html(hostile)
    assert "<script>alert" not in text and "<img" not in text and "<b>evil" not in text and "<b>Dr" not in text
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in text
    scripts = re.findall(r"<script", text)
    assert len(scripts) == 4  # plotly.js, the print helper, two figures: nothing from the data
    parser = _Resources()
    parser.feed(text)
    assert parser.urls == [] and parser.tags["img"] == 0 and parser.tags["textarea"] == 1


@pytest.mark.parametrize("render", [report_to_html, report_to_debrief_html])
def test_hostile_note_and_ids_stay_text_on_both_pages(hostile, render):
    text = render(hostile)
    escaped = HOSTILE_NOTE.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace("'", "&#39;")
    # The note is the textarea's content, escaped: it cannot close the textarea or start a tag.
    assert f"placeholder='Type a note for the trainee here; it prints with the page.'>{escaped}</textarea>" in text
    assert (
        text.count("</textarea>") == 1
        and "<img" not in text
        and "onerror=alert" not in text.replace("onerror=alert(2)&gt;", "").replace("onerror=alert(1)&gt;", "")
    )
    debrief = text.split("<section class='debrief'", 1)[1].split("</section>", 1)[0]
    assert "&lt;b&gt;Dr. X&lt;/b&gt;" in debrief and "<script" not in debrief
    assert "Trainee</dt><dd>=HYPERLINK(&#34;http://x&#34;)N</dd>" in debrief
    parser = _Resources()
    parser.feed(text)
    assert parser.urls == [] and parser.tags["img"] == 0 and parser.tags["a"] == 0


# -- the debrief -------------------------------------------------------------------------------------------------
def test_report_starts_with_the_debrief(decided):
    text = report_to_html(decided, include_plotlyjs=False)
    assert text.index("<section class='debrief'") < text.index("<header>") < text.index("<table class='strokes'>")
    assert text.count("<section class='debrief'") == 1


def test_debrief_page_has_who_when_trend_coaching_decisions_and_note(decided):
    text = report_to_debrief_html(decided)
    d = decided.debrief
    assert "<title>Debrief: N05, session S3</title>" in text
    assert "<dt>Trainee</dt><dd>N05</dd>" in text and "<dt>Date</dt><dd>2025-01-02</dd>" in text
    assert "<dt>Reviewed by</dt><dd>Dr. A, Dr. B</dd>" in text
    assert f"{d.novice_share:.0%} of strokes rated novice ({d.n_novice} of 60)" in text
    change = round(abs(d.change_from_previous) * 100)
    assert (
        f"points {'fewer' if d.change_from_previous < 0 else 'more'} novice strokes than the previous session (S2, 2024-12-15: 80%)"
        in text
    )
    assert f"{change} points" in text
    assert text.count("<div class='bar-row") == 3 and "<div class='bar-row current'>" in text
    units = {"acceleration": "", "straightness": "", "drill_force": ""}
    assert len(units) and text.count("<li><h3><span class='num'>") == 3
    for c in d.coaching:
        assert f"Advised for {c.count} of {decided.summary.n_searched} novice strokes ({c.share:.0%})." in text
        assert f"Example: stroke {c.example_stroke}," in text and c.example_message in text
    lo, hi = d.coaching[0].range.lower, d.coaching[0].range.upper
    assert "Experts: " in text and "(5th–95th percentile)" in text and lo < hi
    assert "Educator&#39;s decisions on 3 strokes: 1 accepted, 1 rejected, 1 changed by the educator." in text
    assert "educator&#39;s change — Increase drill force from" in text and "Note: Press harder." in text
    assert f">{NOTE}</textarea>" in text
    assert "<script" not in text
    parser = _Resources()
    parser.feed(text)
    assert parser.urls == [] and parser.csp.startswith("default-src 'none'") and "script-src" not in parser.csp


def test_debrief_of_a_one_stroke_session_says_one_stroke(small_bundle, session, small_table):
    """It said "1 strokes over 0 s"."""
    one = session.subset([0], name="one.csv")
    run = generate_feedback(small_bundle, one, methods="nnfb", settings=SETTINGS)
    text = report_to_debrief_html(build_report(small_bundle, one, run, small_table, generated_at=STAMP))
    assert "<dt>Strokes</dt><dd>1 stroke</dd>" in text
    two = session.subset([0, 1], name="two.csv")
    run = generate_feedback(small_bundle, two, methods="nnfb", settings=SETTINGS)
    text = report_to_debrief_html(build_report(small_bundle, two, run, small_table, generated_at=STAMP))
    assert re.search(r"<dt>Strokes</dt><dd>2 strokes over \d+ s</dd>", text), text


def test_edited_suggestion_is_marked_as_the_educators(decided):
    text = report_to_html(decided, include_plotlyjs=False)
    edit = next(d for d in decided.decisions if d.action == "edit")
    _, cells = _stroke_rows(text)[edit.row]
    assert "<td class='dec edit'>Educator&#39;s change (not a method&#39;s): Increase drill force from" in cells
    method_cell = re.search(r"<td class='msg'>(.*?)</td>", cells).group(1)
    nnfb = next(r for r in decided.results if r.row == edit.row and r.method == "nnfb")
    assert method_cell == nnfb.message.replace("'", "&#39;") and "0.55" not in method_cell
    accept = next(d for d in decided.decisions if d.action == "accept")
    assert "<td class='dec accept'>Accepted NNFB&#39;s suggestion." in _stroke_rows(text)[accept.row][1]
    reject = next(d for d in decided.decisions if d.action == "reject")
    assert "<td class='dec reject'>Rejected Exhaustive&#39;s suggestion." in _stroke_rows(text)[reject.row][1]


def test_no_earlier_session_says_so(report):
    assert "No earlier session of this trainee was given, so there is no trend yet." in report_to_debrief_html(report)


@pytest.mark.parametrize(
    ("path", "fmt"), [("r.html", "html"), ("dir.x/R.HTM", "html"), ("a.csv", "csv"), ("out/b.JSON", "json")]
)
def test_format_from_extension(path, fmt):
    assert format_for_path(path) == fmt


@pytest.mark.parametrize("path", ["report.txt", "report", "dir.html/report"])
def test_unknown_extension_is_refused(path):
    with pytest.raises(InputError, match=r"end the file name with \.html, \.csv or \.json"):
        format_for_path(path)


def test_render_report_dispatches(report):
    assert render_report(report, "json").startswith("{")
    assert render_report(report, "debrief") == report_to_debrief_html(report)
    with pytest.raises(InputError, match="Unknown report format"):
        render_report(report, "pdf")


# -- a real browser ---------------------------------------------------------------------------------------------
@pytest.mark.browser
def test_report_renders_in_chromium_without_csp_errors(html_text, tmp_path, browser):
    path = tmp_path / "report.html"  # pytest's temporary folder: the test writes nothing into the repository
    path.write_text(html_text, encoding="utf-8")
    page = browser.new_page()  # a context of its own, closed with the page
    try:
        problems: list[str] = []
        requests: list[str] = []
        page.on("console", lambda m: problems.append(m.text) if m.type in ("error", "warning") else None)
        page.on("pageerror", lambda e: problems.append(str(e)))
        page.on("request", lambda r: requests.append(r.url))
        page.goto(path.as_uri(), timeout=120_000)  # a loaded machine is slow to start the page
        page.wait_for_selector("#nnfb-ranges .main-svg", timeout=20_000)
        assert page.eval_on_selector_all(".js-plotly-plot", "els => els.length") == 2
        page.emulate_media(media="print")
        pdf = page.pdf(format="A4")
    finally:
        page.close()
    assert problems == []
    assert [u for u in requests if not u.startswith("file://")] == []
    assert pdf.startswith(b"%PDF")


def _pages(pdf: bytes) -> int:
    return len(re.findall(rb"/Type\s*/Page(?!s)", pdf))


@pytest.fixture(scope="module")
def crowded(small_bundle, session, run, small_table):
    """The fullest debrief there can be: three coaching points, the longest note, many earlier sessions, long
    decision notes, a long reviewer list."""
    decisions = tuple(
        StrokeDecision(
            d.row, d.action, d.method, d.changes, note="A long note. " * 40, educator=f"Dr. {'Very-Long-Name-' * 3}{i}"
        )
        for i, d in enumerate(make_decisions(run))
    )
    history = [SessionPoint(f"session-with-a-long-name-{i}", f"2024-0{1 + i % 9}-01", (20 - i) / 25) for i in range(9)]
    return build_report(
        small_bundle,
        session,
        run,
        small_table,
        history=history,
        decisions=decisions,
        note=("Steadier force near the facial nerve; slow down in the deep cavity. " * 30)[:MAX_NOTE],
        session_date="2025-01-02",
    )


@pytest.mark.browser
def test_debrief_prints_on_one_page_and_first_in_the_report(crowded, tmp_path, browser):
    """Chromium's print: the debrief alone is one A4 page and one Letter page; in the report and alone nothing of it
    is cut off (its print box holds all of it), and a note typed into the page is printed whole."""
    (tmp_path / "debrief.html").write_text(report_to_debrief_html(crowded), encoding="utf-8")
    (tmp_path / "report.html").write_text(report_to_html(crowded), encoding="utf-8")
    fits = (
        "() => [...document.querySelectorAll('.debrief, .debrief .note-box, .debrief textarea')]"
        ".map(e => e.scrollHeight <= e.clientHeight)"
    )
    page = browser.new_page(viewport={"width": 703, "height": 1000})  # 186 mm: the width A4 and Letter leave
    try:
        page.goto((tmp_path / "debrief.html").as_uri(), timeout=120_000)
        page.emulate_media(media="print")
        pages = {fmt: _pages(page.pdf(format=fmt)) for fmt in ("A4", "Letter")}
        assert page.evaluate(fits) == [True, True, True]
        page.fill("textarea", "Typed by the educator. " * 40)
        assert page.evaluate(fits) == [True, True, True]
        typed = _pages(page.pdf(format="Letter"))
        page.goto((tmp_path / "report.html").as_uri(), timeout=120_000)
        page.emulate_media(media="print")
        assert page.evaluate(fits) == [True, True, True]
        top = page.evaluate("() => document.querySelector('.debrief').getBoundingClientRect().top")
        whole = _pages(page.pdf(format="A4"))
    finally:
        page.close()
    assert pages == {"A4": 1, "Letter": 1} and typed == 1
    assert top < 5 and whole > 2


def test_a_stroke_far_from_expert_still_names_what_holds_it_back(report):
    """No metric adds 0.01 of confidence alone, but the log-odds still rank them: named, without a number."""
    from nnfb.report.page import _drivers

    result = next(r for r in report.results if r.method == "nnfb" and r.predicted_novice)
    far = replace(
        result,
        drivers=(
            Driver("magnification", 0.002, 6.0, 16.0, frozen=True, log_odds=6.7),
            Driver("duration", 0.0001, 0.8, 0.35, log_odds=3.1),
            Driver("drill_force", 0.00001, 0.3, 0.5, log_odds=0.4),
        ),
    )
    assert _drivers(far, {}, frozenset()) == "magnification (frozen), duration"
    weak = replace(far, drivers=(Driver("duration", 0.0001, 0.8, 0.35, log_odds=0.4),))
    assert _drivers(weak, {}, frozenset()) == "none stands out"
    stored = replace(far, drivers=(Driver("duration", 0.2, 0.8, 0.35),))  # a record stored before log_odds
    assert _drivers(stored, {}, frozenset()) == "duration +0.20"


@pytest.mark.parametrize(
    ("share", "shown"),
    [
        (0, "0%"),
        (1, "100%"),
        (0.42, "42%"),
        (1 / 220, "0.5%"),
        (219 / 220, "99.5%"),
        (1 / 5000, "<0.1%"),
        (4999 / 5000, ">99.9%"),
    ],
)
def test_a_share_that_is_neither_none_nor_all_never_reads_0_or_100_percent(share, shown):
    # "Reach expert: 219 of 220 (100%)" next to "1 does not", "Increase straightness — 0% of novice strokes (1)"
    assert percent(share) == shown


@pytest.mark.parametrize(
    ("missed", "said"), [(1, "219 of 220 novice strokes reach expert; 1 does not"), (2, "; 2 do not")]
)
def test_the_debrief_counts_the_suggestions_that_do_not_reach_expert_in_good_english(report, missed, said):
    outcomes = OutcomeCounts("nnfb", 220, 220 - missed, 0, missed, 0)
    debrief = replace(report.debrief, outcomes=outcomes)
    assert said in _outcome_text(debrief, "nnfb")


def test_a_novice_stroke_just_under_the_threshold_never_reads_as_the_threshold(report):
    # the sample session's stroke 12 read "confidence 0.50", rated novice ("novice below 0.5")
    assert (probability(0.4996), probability(0.496), probability(0.5), probability(0.21)) == (
        "0.499",
        "0.496",
        "0.50",
        "0.21",
    )
    strokes = report.strokes.copy()
    strokes.loc[strokes.index[0], "p_expert"] = 0.4996
    html = report_to_html(replace(report, strokes=strokes))
    first = html[html.index("<tbody>", html.index("class='strokes'")) :].split("</tr>")[0]
    assert "<td>0.499</td>" in first, first


def test_the_strokes_table_says_how_novice_rows_are_marked_as_they_are(html_text):
    # it said "Rows marked red" of rows marked by a magenta bar on screen and a black one in print
    assert "marked red" not in html_text and "bar at their left edge" in html_text
    css = resources.files("nnfb.report").joinpath("templates/report.css").read_text()
    assert "tr.novice td:first-child { border-left:" in css


def test_the_report_says_what_each_method_of_its_tables_is(report, html_text):
    # the outcomes and strokes tables named the methods RR, RI, SV, ILP and the page never said what they are
    outcomes = html_text[html_text.index("<section class='outcomes'>") :].split("</section>")[0]
    assert report.summary.outcomes
    for o in report.summary.outcomes:
        assert str(escape(METHODS[o.method].label)) in outcomes, METHODS[o.method].label


def test_stroke_table_headers_of_short_columns_stand_upright(report, html_text):
    """So that a long metric name does not widen its column (the table fits a laptop's width): the stroke, time and
    confidence columns, one per metric, and the confidence before → after have upright headers; no cell of the
    table is kept on one line."""
    head = html_text.split("<table class='strokes'><thead><tr>", 1)[1].split("</tr>", 1)[0]
    upright = re.findall(r"<th class='up'><span>(.*?)</span></th>", head)
    assert upright[:3] == ["stroke", "time (s)", "confidence"] and upright[-1] == "confidence before → after"
    assert len(upright) == 3 + len(report.feature_names) + 1, upright
    assert "<th>NNFB suggestion</th>" in head and "<th>#</th>" in head
    css = (resources.files("nnfb.report") / "templates" / "report.css").read_text(encoding="utf-8")
    assert "nowrap" not in css


@pytest.fixture(scope="module")
def wide_html():
    """The report of an 8-metric session with times, NNFB and every baseline: the widest stroke table there is."""
    from nnfb.bundle import train_bundle
    from nnfb.data import validate_frame
    from nnfb.feedback import generate_feedback
    from nnfb.schema import Schema
    from tests.nnfb import unseen_tables

    unseen = unseen_tables.wide(n=900)
    frame = unseen.frame.drop(columns=["trial_id", "notes"]).astype(str)
    train = validate_frame(frame, name="wide.csv", schema=Schema.from_dict(unseen.schema), require_labels=True)
    params = {"nn": {"hidden_size": 16, "max_epochs": 20}, "forest": {"n_estimators": 20, "max_depth": 5}}
    bundle = train_bundle(train, kinds=("nn", "forest"), params=params, random_state=0)
    first = np.flatnonzero(train.labels == 0)[0]
    one = np.asarray(train.column_or_none("session")) == train.column_or_none("session")[first]
    session = train.subset(np.flatnonzero(one)[:40], name="wide_session.csv")
    run = generate_feedback(bundle, session, methods=("nnfb", "rr", "ri", "sv", "ilp"), random_state=0)
    return report_to_html(build_report(bundle, session, run, train))


@pytest.mark.browser
@pytest.mark.parametrize("width", [1024, 1366])
def test_the_stroke_table_of_8_metrics_and_every_method_fits_a_laptop_without_scrolling(
    wide_html, tmp_path, browser, width
):
    """At 1024 px (a small laptop, a tablet) the table of every stroke scrolled sideways (1,204 px in a 976 px
    section), and at 1366 px it stuck out of its section: every column fits its section, none dropped. (Printed, the
    table is on landscape pages and Chromium shrinks a page that is too wide: checked by eye on A4 and Letter.)"""
    path = tmp_path / "report.html"
    path.write_text(wide_html, encoding="utf-8")
    measure = (
        "() => { const t = document.querySelector('table.strokes'); return [t.getBoundingClientRect().width, "
        "t.closest('section').clientWidth, document.documentElement.scrollWidth, t.querySelectorAll('thead th').length] }"
    )
    page = browser.new_page(viewport={"width": width, "height": 800})
    try:
        page.goto(path.as_uri(), timeout=120_000)
        table, section, document, columns = page.evaluate(measure)
    finally:
        page.close()
    assert columns == 1 + 3 + 8 + 5 + 4, columns  # #, stroke, time, confidence, the metrics, NNFB's five, 4 baselines
    assert table <= section + 0.5 and document <= width, (table, section, document)


def test_the_shading_note_names_a_metric_set_otherwise_as_the_charts_do(html_text):
    """The note under the metric charts named a range the educator or the schema set by its column
    ('… except where it was set otherwise (drill_force: your bound)'), beside charts titled 'drill force (N)'."""
    note = re.search(r"Shaded: the allowed range[^<]*", html_text)
    assert note is not None
    assert "(drill force: " in note.group(0) and "drill_force" not in note.group(0), note.group(0)


def test_debrief_with_every_metric_frozen_says_so(small_bundle, session, small_table):
    """Every metric frozen: the debrief said "No change within the allowed ranges helps …; see the drivers", as if
    the search had found nothing, where the records say every metric is frozen."""
    from nnfb.constraints import FeedbackSettings

    frozen = FeedbackSettings.create(frozen=small_bundle.feature_names)
    run = generate_feedback(small_bundle, session, methods="nnfb", settings=frozen)
    report = build_report(small_bundle, session, run, small_table, generated_at=STAMP)
    for text in (report_to_debrief_html(report), report_to_html(report)):
        assert "Every metric is frozen" in text and "No change within the allowed ranges" not in text
