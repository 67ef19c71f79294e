"""nnfb.shift: a model from one procedure warns about another procedure's session, not about held-out sessions of
its own; the fitted distribution is stored in the bundle, checked when loaded, and absent from older bundles."""

from __future__ import annotations

import copy
import json
import re
import subprocess
import sys
import types

import numpy as np
import pytest

from nnfb.bundle import MODEL_KINDS, ModelBundle
from nnfb.bundle.checks import check_metadata
from nnfb.data import load_strokes, validate_frame
from nnfb.errors import BundleError
from nnfb.model_cache import training_subset
from nnfb.report import build_report
from nnfb.shift import MIN_STROKES, _normal_scores, distribution_warning, fit_stroke_distribution, session_groups
from tests.conftest import ROOT, SAMPLE, make_table
from tests.processes import fresh_python

KINDS = {name: kind.filename for name, kind in MODEL_KINDS.items()}
HELD_OUT = ("E01", "N08")


def _ids(table, column):
    return np.asarray(table.column_or_none(column), dtype=object)


@pytest.fixture(scope="module")
def mastoidectomy():
    return load_strokes(SAMPLE / "mastoidectomy.csv")


@pytest.fixture(scope="module")
def tympanotomy():
    return load_strokes(SAMPLE / "tympanotomy.csv")


def _fit_without(table, held_out):
    people = _ids(table, "participant")
    keep = ~np.isin(people, held_out)
    return fit_stroke_distribution(table.X[keep], people[keep], _ids(table, "session")[keep])


def test_a_mastoidectomy_model_warns_on_tympanotomy_sessions_not_on_held_out_mastoidectomy_ones(
    mastoidectomy, tympanotomy
):
    model = _fit_without(mastoidectomy, HELD_OUT)
    assert model.calibration["participants"] == 17 and model.calibration["sessions"] == 78
    held = [
        model.score(mastoidectomy.X[rows]) for label, rows in session_groups(mastoidectomy) if label[:3] in HELD_OUT
    ]
    assert len(held) == 10 and max(held) <= model.threshold  # participants it never saw: no false alarm
    other = np.array([model.score(tympanotomy.X[rows]) for _, rows in session_groups(tympanotomy)])
    assert np.mean(other > model.threshold) >= 0.75  # measured 0.83 (40 of 48)
    for name in ("novice13_session1", "novice13_session4", "expert03_session7"):  # same procedure, unseen sessions
        assert model.score(load_strokes(SAMPLE / "sessions" / f"{name}.csv").X) <= model.threshold


def test_a_tympanotomy_model_warns_on_mastoidectomy_sessions(mastoidectomy, tympanotomy):
    model = _fit_without(tympanotomy, HELD_OUT)
    held = [model.score(tympanotomy.X[rows]) for label, rows in session_groups(tympanotomy) if label[:3] in HELD_OUT]
    # One false alarm of five: N08's third session (measured over every participant held out in turn: 1 of 48).
    assert len(held) == 5 and sum(h > model.threshold for h in held) == 1
    other = np.array([model.score(mastoidectomy.X[rows]) for _, rows in session_groups(mastoidectomy)])
    assert np.mean(other > model.threshold) >= 0.9


def test_it_is_not_fitted_without_participants_or_with_too_few():
    X = np.random.default_rng(0).normal(size=(300, 3))
    assert fit_stroke_distribution(X, None, None) is None
    assert fit_stroke_distribution(X, ["a", "b"] * 150, None) is None
    assert fit_stroke_distribution(X, ["a", "b", "c"] * 100, None) is not None


def _shifted(table, factor: float, name: str, participant: str | None = None):
    """``table`` with slower, lighter strokes (another procedure's look), optionally one participant's only."""
    frame = table.frame.copy()
    if participant is not None:
        frame = frame[frame["participant"] == participant]
    frame["drill_speed"] = frame["drill_speed"] * factor
    frame["drill_force"] = frame["drill_force"] * factor
    return validate_frame(frame.reset_index(drop=True), name=name)


def test_the_bundle_stores_it_and_the_report_warns_once(small_bundle, saved_bundle):
    from nnfb.feedback import generate_feedback

    assert small_bundle.stroke_distribution is not None
    loaded = ModelBundle.load(saved_bundle)
    assert np.array_equal(loaded.stroke_distribution.between, small_bundle.stroke_distribution.between)
    assert loaded.stroke_distribution.threshold == small_bundle.stroke_distribution.threshold
    same = make_table(n=400, seed=7)
    assert distribution_warning(loaded, same) is None
    other = _shifted(same, 0.4, "other.csv")
    message = distribution_warning(loaded, other)
    assert message.startswith("This session's strokes do not look like the ones the model was trained on (")
    assert message.endswith("its advice may not apply — train on this procedure's data.")
    one = _shifted(same, 0.4, "one.csv", participant=same.frame["participant"].iloc[0])
    run = generate_feedback(loaded, one, methods=("nnfb",), rows=[0, 1])
    report = build_report(loaded, one, run)
    assert [w for w in report.warnings if "do not look like" in w] == [distribution_warning(loaded, one)]


def test_feedback_on_the_command_line_warns_in_one_stderr_line_and_exits_0(saved_bundle, tmp_path):
    session = tmp_path / "session.csv"
    source = make_table(n=200, seed=3)
    frame = source.frame.copy()
    frame = frame[frame["participant"] == frame["participant"].iloc[0]]
    assert len(frame) >= MIN_STROKES
    frame["drill_speed"] *= 0.4
    frame["drill_force"] *= 0.4
    frame.to_csv(session, index=False)
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "nnfb",
            "feedback",
            "--model",
            str(saved_bundle),
            "--session",
            str(session),
            "--method",
            "nnfb",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stderr.splitlines() if "do not look like" in line]
    assert len(lines) == 1 and lines[0].startswith("warning: This session's strokes do not look like")


def test_a_bundle_without_it_loads_and_never_warns(small_bundle):
    from dataclasses import replace

    older = replace(small_bundle, stroke_distribution=None)
    older.__dict__.pop("_content_files", None)
    meta = json.loads(older.content_files()["metadata.json"])
    assert "stroke_distribution" not in meta
    assert distribution_warning(older, make_table(n=300, seed=1)) is None


@pytest.fixture(scope="module")
def metadata(small_bundle) -> dict:
    return json.loads(small_bundle.content_files()["metadata.json"])


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.update(threshold=-1.0), r"stroke_distribution\.threshold must be a finite number above 0"),
        (lambda d: d["mean"].pop(), r"stroke_distribution\.mean must be a list of 12 entries"),
        (
            lambda d: d["between"][0].__setitem__(1, d["between"][0][1] + 1.0),
            r"stroke_distribution\.between must be a symmetric",
        ),
        (
            lambda d: d["within"].__setitem__(0, [-1.0] + d["within"][0][1:]) or _symmetric(d["within"]),
            r"positive semi-definite",
        ),
        (lambda d: d["quantiles"].reverse(), r"non-decreasing"),
        (lambda d: d.update(method="gmm"), r"stroke_distribution\.method must be 'session-moments'"),
        (lambda d: d.update(extra=1), r"unknown keys 'extra'"),
        (lambda d: d["calibration"].update(participants=2), r"calibration\.participants must be a whole number from 3"),
    ],
)
def test_an_inconsistent_distribution_is_refused_in_one_line(metadata, edit, message):
    meta = copy.deepcopy(metadata)
    edit(meta["stroke_distribution"])
    with pytest.raises(BundleError, match=message) as info:
        check_metadata(meta, "'m'", KINDS)
    assert "\n" not in str(info.value)


def _symmetric(matrix):
    matrix[0][0] = -1.0
    for i in range(1, len(matrix)):
        matrix[i][0] = matrix[0][i]


def test_a_short_session_is_not_checked(small_bundle):
    short = make_table(n=MIN_STROKES * 3, seed=2)  # 8 participants: no session of MIN_STROKES strokes
    assert all(len(rows) < MIN_STROKES for _, rows in session_groups(short))
    assert distribution_warning(small_bundle, _shifted(short, 0.2, "short.csv")) is None


def test_normal_scores_match_scipy_without_importing_it():
    from scipy.special import ndtri as reference

    from nnfb.shift import ndtri

    p = np.concatenate([np.linspace(1e-3, 1 - 1e-3, 10_001), [0.02425, 0.97575, 0.5]])
    assert np.abs(ndtri(p) - reference(p)).max() < 1e-8


@pytest.mark.parametrize("half_dof", [1, 2, 3, 6, 12, 32])
@pytest.mark.parametrize("p", [0.5, 0.9, 0.999, 0.999999])
def test_the_threshold_floor_is_scipys_chi_square_quantile_without_scipy(half_dof, p):
    from scipy.stats import chi2

    from nnfb.shift import chi2_quantile

    assert chi2_quantile(p, 2 * half_dof) == pytest.approx(chi2.ppf(p, 2 * half_dof), rel=1e-10)


def test_fitting_the_distribution_imports_no_scipy():
    code = """
        import sys, numpy as np
        from nnfb.shift import fit_stroke_distribution
        rng = np.random.default_rng(0)
        X = rng.normal(size=(600, 6)); people = np.repeat(['P1', 'P2', 'P3', 'P4'], 150)
        assert fit_stroke_distribution(X, people, None) is not None
        print(any(name.startswith('scipy') for name in sys.modules))
    """
    assert fresh_python(code) == "False"


def test_a_session_of_a_training_participant_is_said_to_be_seen_by_the_model(
    small_bundle, saved_bundle, small_table, tmp_path, capsys
):
    """Reviewing a trainee whose strokes trained the model gives the training data's confidence, not a new
    trainee's: the CLI's feedback and report and the library's report say so once, naming the participant; a
    session of a participant the model never saw gets no such warning."""
    from nnfb.feedback import generate_feedback
    from nnfb.report import build_report
    from nnfb.shift import trained_participants_warning
    from tests.conftest import run_cli

    trained = set(small_bundle.training["participants"])
    ids = np.asarray(small_table.column_or_none("participant"), dtype=object)
    seen = small_table.subset(np.flatnonzero(ids == sorted(trained)[0]))
    message = trained_participants_warning(small_bundle, seen)
    assert message is not None and f"'{sorted(trained)[0]}'" in message and "optimistic" in message
    unseen = validate_frame(seen.frame.assign(participant="NEW01"))
    assert trained_participants_warning(small_bundle, unseen) is None
    two = small_table.subset(np.flatnonzero(np.isin(ids, sorted(trained)[:2])))
    assert "optimistic for them (the model has seen their strokes)" in trained_participants_warning(small_bundle, two)
    assert "this trainee's strokes" in message

    report = build_report(small_bundle, seen, generate_feedback(small_bundle, seen))
    assert [w for w in report.warnings if "optimistic" in w] == [message]
    report = build_report(small_bundle, unseen, generate_feedback(small_bundle, unseen))
    assert not [w for w in report.warnings if "optimistic" in w]

    for table, said in ((seen, 1), (unseen, 0)):
        session = tmp_path / "session.csv"
        table.frame.drop(columns=["label"]).to_csv(session, index=False)
        code, _, err = run_cli(capsys, "feedback", "--model", saved_bundle, "--session", session)
        assert code == 0 and err.count("optimistic for this trainee") == said, err


def _as_bundle(model, table):
    return types.SimpleNamespace(stroke_distribution=model, feature_names=table.feature_names)


def test_a_session_of_textbook_expert_strokes_does_not_warn(mastoidectomy):
    """The 20 expert strokes furthest on the experts' side (their normal scores along the experts' mean minus the
    novices'), each inside the region of the training strokes: as a session they are further from the training
    sessions than any held-out one (a level beyond every expert session's, which the second moments read as an
    odd spread), but no stroke of theirs is where no training stroke is, so they are not another procedure. The
    dashboard's model (10,000 seeded strokes) warned: 'distance 302 …; … reach at most 118'."""
    train = training_subset(mastoidectomy, 10_000, 0)
    model = fit_stroke_distribution(train.X, _ids(train, "participant"), _ids(train, "session"))
    experts = np.flatnonzero(mastoidectomy.labels == 1)
    z = _normal_scores(model.quantiles, mastoidectomy.X)
    axis = z[mastoidectomy.labels == 1].mean(axis=0) - z[mastoidectomy.labels == 0].mean(axis=0)
    inside = np.array([model.strokes_outside(mastoidectomy.X[[i]]) == 0 for i in experts])
    order = experts[inside][np.argsort(-(z[experts[inside]] @ axis))]
    textbook = mastoidectomy.subset(order[:20], name="textbook.csv")
    assert model.score(textbook.X) > model.threshold  # far as a session ...
    assert model.strokes_outside(textbook.X) == 0  # ... of strokes where the training strokes are
    assert distribution_warning(_as_bundle(model, textbook), textbook) is None


def test_another_procedures_sessions_still_warn(mastoidectomy, tympanotomy):
    model = _fit_without(mastoidectomy, HELD_OUT)
    sessions = [tympanotomy.subset(rows) for _, rows in session_groups(tympanotomy)]
    warned = [distribution_warning(_as_bundle(model, s), s) is not None for s in sessions]
    assert np.mean(warned) >= 0.8  # measured 0.854 (41 of 48), as the distance alone
    held = [mastoidectomy.subset(r) for label, r in session_groups(mastoidectomy) if label[:3] in HELD_OUT]
    assert not any(distribution_warning(_as_bundle(model, s), s) for s in held)
    message = distribution_warning(_as_bundle(model, sessions[0]), sessions[0])
    assert re.search(
        r"distance \d+ from the training sessions, with \d+ of its \d+ strokes where no training "
        r"stroke is",
        message,
    ), message


@pytest.mark.parametrize("dof", [1, 3, 5, 7, 13, 31])
@pytest.mark.parametrize("p", [0.5, 0.9, 0.999, 0.999999])
def test_the_odd_degrees_chi_square_quantile_is_scipys_too(dof, p):
    """The unfamiliar strokes' region has m degrees of freedom, odd with 5 metrics."""
    from scipy.stats import chi2

    from nnfb.shift import chi2_quantile

    assert chi2_quantile(p, dof) == pytest.approx(chi2.ppf(p, dof), rel=1e-10)


def test_a_file_of_several_sessions_says_which_have_unfamiliar_strokes(mastoidectomy, tympanotomy):
    model = _fit_without(mastoidectomy, HELD_OUT)
    rows = np.concatenate([rows for _, rows in session_groups(tympanotomy)[:3]])
    table = tympanotomy.subset(rows, name="three.csv")
    message = distribution_warning(_as_bundle(model, table), table)
    assert re.search(
        r"\(\d of its 3 sessions, .* lie further from the training sessions, with strokes where no "
        r"training stroke is, than the training participants' own sessions",
        message,
    ), message
