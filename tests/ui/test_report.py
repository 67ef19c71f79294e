"""ui.report: what the dashboard gives the report besides the session (the trainee's history)."""

from __future__ import annotations

from types import SimpleNamespace

from nnfb.data.load import load_strokes
from tests.app.apptest import ROOT
from tests.ui.test_progress import stored
from ui import report as ui_report


def test_the_debrief_s_history_tells_two_sessions_of_one_name_apart(monkeypatch):
    # the debrief's trend listed "N13-S1" twice (a mastoidectomy and a tympanotomy session of the same trainee);
    # the Progress page calls them "N13-S1 (#2)" and "N13-S1 (#6)"
    earlier = [stored(2, "N13-S1"), stored(6, "N13-S1"), stored(3, "N13-S2"), stored(4, "N13-S3")]
    monkeypatch.setattr(ui_report.library, "list_sessions", lambda trainee: earlier)
    monkeypatch.setattr(
        ui_report.library, "model_ratings", lambda sessions, bundle: {s.id: (0.5, 0.4) for s in sessions}
    )
    table = load_strokes(ROOT / "sample_data" / "sessions" / "novice13_session3.csv")
    history, _ = ui_report.trainee_history(SimpleNamespace(bundle=None), table, all_sessions=False)
    assert [p.name for p in history] == ["N13-S1 (#2)", "N13-S1 (#6)", "N13-S2"]


def _stem(*sessions: str) -> str:
    summary = SimpleNamespace(sessions=sessions, participants=(), session_name="")
    return ui_report.file_stem(SimpleNamespace(summary=summary))


def test_a_download_names_a_session_in_any_script_and_never_a_folder():
    """A session named in Arabic, Hebrew or Greek was downloaded as "nnfb_report_.html", every one of them: the name
    kept ASCII letters only. Letters of every script stay; separators, dots at the ends, controls and direction
    marks do not."""
    assert _stem("مريض-S1") == "nnfb_report_مريض-S1"
    assert _stem("שלום") != _stem("Ελένη") and "Ελένη" in _stem("Ελένη")
    assert _stem("N13-S1") == "nnfb_report_N13-S1"
    for hostile in ("../../etc/passwd", "a\\b:c", "x\u202ey\x1b[2J", "<script>alert(1)</script>"):
        stem = _stem(hostile)
        assert not set(stem) & set("/\\:<>\u202e\x1b") and ".." not in stem, stem
    assert len(_stem("Ü" * 300)) <= len("nnfb_report_") + 80


def test_the_progress_bar_warns_that_the_ilp_takes_seconds_a_stroke_from_c_3():
    """A report at C = 5 took 214 s for 42 strokes in the ILP with nothing said (dash's finding)."""
    from ui.report import progress_text

    assert "seconds a stroke" in progress_text("ilp", 3) and "seconds a stroke" in progress_text("ilp", 5)
    assert "seconds" not in progress_text("ilp", 2) and "seconds" not in progress_text("nnfb", 5)
