"""Session reports: every format round-trips the records, shows the summary and every stroke, records its settings,
and stays inert for hostile ids and feature names; the HTML fetches nothing and runs only its own scripts."""

from __future__ import annotations

import base64
import csv
import hashlib
import io
import json
import re
import shutil
from collections import Counter
from datetime import UTC, datetime
from html.parser import HTMLParser

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnfb.bundle import train_bundle
from nnfb.cli import main
from nnfb.constraints import FeedbackSettings
from nnfb.data import StrokeTable, validate_frame
from nnfb.errors import InputError
from nnfb.export import restore_cell, safe_cell, to_json
from nnfb.feedback import generate_feedback
from nnfb.report import (
    REPORT_FORMAT,
    Report,
    build_report,
    feedback_in_chunks,
    format_for_path,
    records_from_csv,
    render_report,
    report_to_csv,
    report_to_html,
    report_to_json,
)
from tests.conftest import make_table

HOSTILE = ['=HYPERLINK("http://x")', "<script>alert(1)</script>", "+1", "@SUM(A1)", "-2+3"]
STAMP = datetime(2025, 1, 2, 3, 4, 5, tzinfo=UTC)
SETTINGS = FeedbackSettings.create(max_changes=1, bounds={"drill_force": (0.1, 0.9)}, frozen=["duration"])


# -- fixtures ---------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def session(small_table: StrokeTable) -> StrokeTable:
    return small_table.subset(np.arange(300, 360), name="session.csv")


@pytest.fixture(scope="module")
def run(small_bundle, session):
    return generate_feedback(
        small_bundle, session, methods=("nnfb", "exhaustive"), settings=SETTINGS,
        method_params={"nnfb": {"lam": 0.07}}, random_state=3,
    )


@pytest.fixture(scope="module")
def report(small_bundle, session, run, small_table) -> Report:
    return build_report(small_bundle, session, run, small_table, generated_at=STAMP)


@pytest.fixture(scope="module")
def html_text(report) -> str:
    return report_to_html(report)


@pytest.fixture(scope="module")
def hostile():
    """A table whose participant ids, session ids, stroke ids and feature names are all spreadsheet/HTML attacks."""
    frame = make_table(n=500, seed=1).frame.copy()
    frame = frame.rename(columns={
        "drill_force": HOSTILE[0], "straightness": HOSTILE[1], "duration": HOSTILE[2], "acceleration": HOSTILE[3],
    })
    frame["participant"] = [HOSTILE[i % len(HOSTILE)] + ("E" if lab == "expert" else "N")
                            for i, lab in enumerate(frame["label"])]
    frame["session"] = "<img src=http://x/a.png onerror=alert(1)>"
    frame["stroke"] = [HOSTILE[i % len(HOSTILE)] + str(i) for i in range(len(frame))]
    table = validate_frame(frame.astype(str), name="<b>evil</b>.csv", content_hash="hostile")
    bundle = train_bundle(table, kinds=("nn",), params={"nn": {"hidden_size": 16, "max_epochs": 20}},
                          random_state=0)
    session = table.subset(np.arange(0, 40), name='=cmd|"/c calc"!A1.csv')
    run = generate_feedback(bundle, session, methods=("nnfb",), settings=FeedbackSettings.create(frozen=[HOSTILE[2]]))
    report = build_report(bundle, session, run, table, title="<script>alert('title')</script>", generated_at=STAMP)
    return report


# -- JSON -------------------------------------------------------------------------------------------------------
def test_json_records_are_the_feedback_cli_records(report, run):
    document = json.loads(report_to_json(report))
    assert document["format"] == REPORT_FORMAT and document["format_version"] == 1
    assert document["records"] == json.loads(to_json(run.to_records()))
    assert len(document["records"]) == 2 * 60
    assert [s["row"] for s in document["strokes"]] == list(range(60))


def test_json_strokes_keep_values_and_ids(report, session):
    document = json.loads(report_to_json(report))
    first = document["strokes"][0]
    assert first["stroke"] == session.stroke_ids()[0]
    assert first["participant"] == session.column_or_none("participant")[0]
    assert list(first["values"].values()) == session.X[0].tolist()
    assert first["time"] == pytest.approx(float(session.frame["time"][0]))


def test_json_summary_matches_report(report):
    summary = json.loads(report_to_json(report))["summary"]
    assert summary == json.loads(json.dumps(report.summary.to_dict()))
    assert summary["generated_at"] == "2025-01-02T03:04:05Z"


def test_json_without_time_column_stays_strict(small_bundle, session):
    no_time = StrokeTable(session.frame.drop(columns=["time"]), session.feature_names, session.labels, "nt.csv")
    run = generate_feedback(small_bundle, no_time)
    text = report_to_json(build_report(small_bundle, no_time, run))
    assert "NaN" not in text and json.loads(text)["strokes"][0]["time"] is None


# -- CSV --------------------------------------------------------------------------------------------------------
def test_csv_round_trips_the_records(report):
    assert records_from_csv(report_to_csv(report)) == report.records


def test_csv_one_row_per_stroke_and_method_with_values_and_targets(report, session):
    rows = list(csv.DictReader(io.StringIO(report_to_csv(report))))
    assert len(rows) == len(report.results) == 120
    assert Counter(r["method"] for r in rows) == {"nnfb": 60, "exhaustive": 60}
    for raw, result in zip(rows, report.results, strict=True):
        assert int(raw["row"]) == result.row and raw["method"] == result.method
        values = [float(raw[f"value:{n}"]) for n in session.feature_names]
        targets = [float(raw[f"target:{n}"]) for n in session.feature_names]
        assert values == session.X[result.row].tolist()
        assert targets == list(result.target)
        assert float(raw["p_expert_after"]) == result.p_expert_after


def test_csv_records_settings_per_row(report):
    raw = next(csv.DictReader(io.StringIO(report_to_csv(report))))
    assert raw["model_id"] == report.settings["model_id"]
    assert json.loads(raw["params"])["lam"] == 0.07
    assert json.loads(raw["frozen"]) == ["duration"]
    assert json.loads(raw["bounds"]) == {"drill_force": [0.1, 0.9]}
    assert raw["random_state"] == "3" and raw["max_changes"] == "1"


# -- HTML -------------------------------------------------------------------------------------------------------
def test_html_contains_summary_and_advice(report, html_text):
    s = report.summary
    assert f"<title>{s.title}</title>" in html_text
    assert f"{s.n_novice} ({s.novice_share:.0%})" in html_text
    assert f"<div class='v'>{s.n_strokes}</div>" in html_text
    assert s.advice, "the small model should suggest something"
    top = s.advice[0]
    assert f"<b>{top.text}</b> — {top.share:.0%} of novice strokes ({top.count})" in html_text


def test_html_lists_every_stroke_with_suggestions(report, html_text, session):
    body = html_text.split("<table class='strokes'>", 1)[1].split("</table>", 1)[0]
    rows = re.findall(r"<tr class='(novice|expert)'>(.*?)</tr>", body, flags=re.DOTALL)
    assert len(rows) == len(session)
    ids = [re.findall(r"<td>(.*?)</td>", cells)[1] for _, cells in rows]
    assert ids == session.stroke_ids()
    novice = [r for r in report.results if r.method == "nnfb" and r.predicted_novice]
    assert sum(kind == "novice" for kind, _ in rows) == len(novice)
    for result in novice:
        assert result.message in body
        assert f"{result.p_expert_before:.2f} → {result.p_expert_after:.2f}" in body


def test_html_has_both_charts_and_inlines_plotly_once(html_text):
    assert html_text.count("id=\"nnfb-timeline\"") == 1 and html_text.count("id=\"nnfb-ranges\"") == 1
    assert html_text.count("Plotly.newPlot") >= 2
    # plotly.js's own banner appears exactly once: the library is inlined a single time.
    assert len(re.findall(r"plotly\.js v\d", html_text)) == 1


def test_html_records_settings(report, html_text):
    assert "λ (NNFB L1 weight)</th><td>0.07</td>" in html_text
    assert "Frozen features</th><td>duration</td>" in html_text
    assert f"Model id</th><td>{report.settings['model_id']}</td>" in html_text
    assert "Seed</th><td>3</td>" in html_text
    command = report.settings["command"]
    assert "--lambda 0.07" in command and "--freeze duration" in command and "--bound drill_force=0.1:0.9" in command
    assert "--seed 3" in command and "--method nnfb,exhaustive" in command


def test_report_settings_are_complete(report, small_bundle):
    st = report.settings
    assert st["methods"] == ["nnfb", "exhaustive"] and st["primary_method"] == "nnfb"
    assert st["lambda"] == 0.07 and st["epsilon"] == small_bundle_default_eps()
    assert st["max_changes"] == 1 and st["frozen"] == ["duration"] and st["bounds"] == {"drill_force": [0.1, 0.9]}
    assert st["model_id"] == small_bundle.model_id and st["random_state"] == 3
    assert st["effective_bounds"]["drill_force"]["lower"] == pytest.approx(0.1)
    assert st["effective_bounds"]["duration"]["mutable"] is False
    assert st["session"]["name"] == "session.csv" and st["reference"]["n_strokes"] == 1200


def small_bundle_default_eps() -> float:
    from nnfb.methods.nnfb import NNFB

    return NNFB().eps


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


# -- hostile input ----------------------------------------------------------------------------------------------
def test_hostile_html_is_inert(hostile):
    text = report_to_html(hostile)
    assert "<script>alert" not in text and "<img" not in text and "<b>evil" not in text
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in text
    scripts = re.findall(r"<script", text)
    assert len(scripts) == 4  # plotly.js, the print helper, two figures: nothing from the data
    parser = _Resources()
    parser.feed(text)
    assert parser.urls == [] and parser.tags["img"] == 0


def _formula_like(cell: str) -> bool:
    if not cell or cell[0] not in "=+-@\t\r\n":
        return False
    try:
        float(cell)
    except ValueError:
        return True
    return False


def test_hostile_csv_cells_are_neutralised_and_round_trip(hostile):
    text = report_to_csv(hostile)
    rows = list(csv.reader(io.StringIO(text)))
    bad = [cell for row in rows for cell in row if _formula_like(cell)]
    assert bad == []
    assert "'=HYPERLINK(\"http://x\")E" in {cell for row in rows for cell in row} or any(
        cell.startswith("'=HYPERLINK") for row in rows for cell in row
    )
    assert records_from_csv(text) == hostile.records


def test_hostile_json_keeps_text_exactly(hostile):
    document = json.loads(report_to_json(hostile))
    assert document["records"] == hostile.records
    assert {s["participant"][:-1] for s in document["strokes"]} <= set(HOSTILE)
    assert HOSTILE[0] in document["settings"]["effective_bounds"]
    assert document["settings"]["frozen"] == [HOSTILE[2]]


@settings(max_examples=200, derandomize=True, deadline=None)
@given(st.text(max_size=20))
def test_safe_cell_is_inert_and_restore_cell_undoes_it(text):
    cell = safe_cell(text)
    assert not cell.startswith(("=", "+", "-", "@", "\t", "\r", "\n"))
    assert restore_cell(cell) == text


# -- building ---------------------------------------------------------------------------------------------------
def test_advice_counts_match_brute_force(report):
    searched = [r for r in report.results if r.method == "nnfb" and r.predicted_novice]
    expected = Counter((c.feature, c.direction) for r in searched for c in r.changes)
    got = {(a.feature, a.direction): a.count for a in report.summary.advice}
    assert got == dict(expected)
    assert [a.count for a in report.summary.advice] == sorted(got.values(), reverse=True)
    for a in report.summary.advice:
        assert a.share == pytest.approx(a.count / len(searched))
        assert a.sentence() == f"{a.text} — {a.share:.0%} of novice strokes"


def test_summary_counts(report, small_bundle, session):
    p = small_bundle.expert_probability(session.X)
    s = report.summary
    assert s.n_strokes == 60 and s.n_novice == int((p < 0.5).sum())
    assert s.participants == tuple(dict.fromkeys(session.column_or_none("participant")))
    assert s.time_start == pytest.approx(session.frame["time"].min())
    assert s.n_labelled_novice == int((session.labels == 0).sum())
    assert "E" in s.title or "N" in s.title


def test_partial_run_still_lists_every_stroke(small_bundle, session):
    run = generate_feedback(small_bundle, session, rows=[0, 1, 2])
    report = build_report(small_bundle, session, run)
    text = report_to_html(report, include_plotlyjs=False)
    assert len(re.findall(r"<tr class='(novice|expert)'>", text)) == len(session)
    assert "No labelled reference table was given" in text


def test_expert_only_session_says_no_feedback_needed(small_bundle, small_table):
    p = small_bundle.expert_probability(small_table.X)
    rows = np.flatnonzero(p > 0.9)[:10]
    session = small_table.subset(rows)
    report = build_report(small_bundle, session, generate_feedback(small_bundle, session))
    assert report.summary.n_novice == 0 and report.summary.advice == ()
    assert "no feedback needed" in report_to_html(report, include_plotlyjs=False)


def test_build_report_rejects_a_run_of_another_model(small_bundle, session, run):
    other = train_bundle(make_table(n=300, seed=5), kinds=("nn",), params={"nn": {"hidden_size": 8, "max_epochs": 5}})
    with pytest.raises(InputError, match="made with model"):
        build_report(other, session, run)


def test_build_report_rejects_rows_outside_the_session(small_bundle, session, run):
    with pytest.raises(InputError, match="refers to row"):
        build_report(small_bundle, session.subset(np.arange(10)), run)


def test_build_report_rejects_a_run_of_another_session(small_bundle, small_table, run):
    other = small_table.subset(np.arange(0, 60), name="other.csv")
    with pytest.raises(InputError, match="generate the feedback for this session"):
        build_report(small_bundle, other, run)


def test_build_report_rejects_an_unlabelled_reference(small_bundle, session, run):
    unlabelled = StrokeTable(session.frame.drop(columns=["label"]), session.feature_names, None, "u.csv")
    with pytest.raises(InputError, match="no 'label' column"):
        build_report(small_bundle, session, run, unlabelled)


def test_chunked_feedback_equals_one_call(small_bundle, session):
    done: list[int] = []
    chunked = feedback_in_chunks(small_bundle, session, methods=("nnfb",), chunk_size=7, on_progress=done.append)
    whole = generate_feedback(small_bundle, session, methods=("nnfb",))
    assert sum(done) == len(session) and len(done) == 9
    # Batched float32 arithmetic may differ in the last bits between batch sizes: same suggestions, same sentences.
    for got, want in zip(chunked.to_records(), whole.to_records(), strict=True):
        assert (got["row"], got["stroke"], got["message"]) == (want["row"], want["stroke"], want["message"])
        assert [c["feature"] for c in got["changes"]] == [c["feature"] for c in want["changes"]]
        assert got["p_expert_before"] == pytest.approx(want["p_expert_before"], abs=1e-6)
        assert got["p_expert_after"] == pytest.approx(want["p_expert_after"], abs=1e-4)
    assert chunked.settings["chunk_size"] == 7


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
    with pytest.raises(InputError, match="Unknown report format"):
        render_report(report, "pdf")


# -- command line -----------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def session_csv(session, tmp_path_factory):
    path = tmp_path_factory.mktemp("report") / "session.csv"
    session.frame.to_csv(path, index=False)
    return path


@pytest.mark.parametrize("ext", ["html", "csv", "json"])
def test_cli_writes_each_format(saved_bundle, session_csv, tmp_path, capsys, ext):
    out = tmp_path / f"report.{ext}"
    code = main(["report", "--model", str(saved_bundle), "--session", str(session_csv), "--out", str(out),
                 "--lambda", "0.07", "--freeze", "duration", "--chunk-size", "25"])
    assert code == 0, capsys.readouterr().err
    text = out.read_text(encoding="utf-8")
    if ext == "json":
        document = json.loads(text)
        assert len(document["records"]) == 60 and document["settings"]["lambda"] == 0.07
        assert document["settings"]["chunk_size"] == 25 and document["settings"]["reference"] is None
    elif ext == "csv":
        assert len(records_from_csv(text)) == 60
    else:
        assert text.startswith("<!DOCTYPE html>") and "Every stroke" in text


def test_cli_report_records_equal_feedback_json(saved_bundle, session_csv, tmp_path, capsys):
    options = ["--model", str(saved_bundle), "--session", str(session_csv), "--method", "nnfb,exhaustive",
               "--lambda", "0.07", "--bound", "drill_force=0.1:0.9", "--seed", "4"]
    assert main(["feedback", *options, "--format", "json", "--out", str(tmp_path / "f.json")]) == 0
    # One chunk covers the session, so the batch is the same as feedback's and the numbers match exactly.
    assert main(["report", *options, "--chunk-size", "1000", "--out", str(tmp_path / "r.json")]) == 0
    feedback = json.loads((tmp_path / "f.json").read_text())
    records = json.loads((tmp_path / "r.json").read_text())["records"]

    def strip(rows):
        return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]

    assert strip(records) == strip(feedback)


def test_cli_reference_table_gives_expert_ranges(saved_bundle, session_csv, small_table, tmp_path):
    reference = tmp_path / "train.csv"
    small_table.frame.to_csv(reference, index=False)
    out = tmp_path / "r.json"
    assert main(["report", "--model", str(saved_bundle), "--session", str(session_csv), "--reference",
                 str(reference), "--out", str(out), "--quiet"]) == 0
    document = json.loads(out.read_text())
    assert len(document["expert_ranges"]) == 6 and document["settings"]["reference"]["n_strokes"] == 1200


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--out", "r.txt"], "end the file name with .html, .csv or .json"),
        (["--out", "r.html", "--chunk-size", "0"], "--chunk-size must be at least 1"),
        (["--out", "r.html", "--method", "nope"], "Unknown method 'nope'"),
        (["--out", "r.html", "--freeze", "nosuch"], "Unknown feature 'nosuch'"),
    ],
)
def test_cli_bad_input_exits_2_with_one_line(saved_bundle, session_csv, tmp_path, capsys, extra, message, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code = main(["report", "--model", str(saved_bundle), "--session", str(session_csv), *extra])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error: ") and err.count("\n") == 1 and message in err


def test_cli_missing_session_exits_2(saved_bundle, tmp_path, capsys):
    code = main(["report", "--model", str(saved_bundle), "--session", str(tmp_path / "none.csv"), "--out",
                 str(tmp_path / "r.html")])
    assert code == 2 and "does not exist" in capsys.readouterr().err


# -- a real browser ---------------------------------------------------------------------------------------------
@pytest.mark.browser
def test_report_renders_in_chromium_without_csp_errors(html_text, tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api")
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("no Chromium on this machine")
    path = tmp_path / "report.html"
    path.write_text(html_text, encoding="utf-8")
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
        page = browser.new_page()
        problems: list[str] = []
        requests: list[str] = []
        page.on("console", lambda m: problems.append(m.text) if m.type in ("error", "warning") else None)
        page.on("pageerror", lambda e: problems.append(str(e)))
        page.on("request", lambda r: requests.append(r.url))
        page.goto(path.as_uri())
        page.wait_for_selector("#nnfb-ranges .main-svg", timeout=20_000)
        assert page.eval_on_selector_all(".js-plotly-plot", "els => els.length") == 2
        page.emulate_media(media="print")
        pdf = page.pdf(format="A4")
        browser.close()
    assert problems == []
    assert [u for u in requests if not u.startswith("file://")] == []
    assert pdf.startswith(b"%PDF")
