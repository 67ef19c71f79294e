"""``--typicality B``: NNFB's weight of values typical of experts (β) set on the command line — by ``feedback``,
``report`` and ``stream`` for one run (default: the model's own), by ``train`` for the model (instead of choosing
it); the records say which β was applied, and the report's printed command gives it back."""

from __future__ import annotations

import io
import json
import shlex
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnfb import ModelBundle, generate_feedback, load_strokes
from nnfb.cli import build_parser
from nnfb.cli.inputs import nnfb_params
from nnfb.data import EXPERT
from nnfb.plausibility import DEFAULT_PLAUSIBILITY, MAX_PLAUSIBILITY, model_plausibility
from nnfb.report.command import reproduce_command
from tests.conftest import cli_files, run_cli
from tests.nnfb.cli.helpers import on_session, trained_model

PARSER = build_parser()


@pytest.fixture(scope="module")
def files(tmp_path_factory, small_table):
    """The training table, and one session of one novice (60 strokes, unlabelled): what a report is about."""
    folder = tmp_path_factory.mktemp("typicality")
    train, _ = cli_files(folder, small_table, 60)
    frame = small_table.frame
    novice = frame[frame["label"] != EXPERT]
    session = folder / "session.csv"
    one = novice[novice["participant"] == novice["participant"].iloc[0]].iloc[:60].drop(columns=["label"])
    one.assign(session="S1").to_csv(session, index=False)
    return folder, train, session


@pytest.fixture(scope="module")
def model_dir(files):
    folder, train, _ = files
    return trained_model(folder, train)


def _messages(records):
    return [(r["row"], r["method"], r["message"]) for r in records]


def test_feedback_applies_the_given_beta_as_the_library_does(model_dir, files, capsys):
    _, _, session_path = files
    bundle = ModelBundle.load(model_dir)
    session = load_strokes(session_path, features=bundle.feature_names)
    own = model_plausibility(bundle.advice)
    other = 3.0 if own != 3.0 else 0.0
    code, out, err = run_cli(capsys, *on_session("feedback", model_dir, session_path, "--typicality", other))
    assert code == 0, err
    given_ = json.loads(out)
    expected = generate_feedback(bundle, session, method_params={"nnfb": {"plausibility": other}})
    assert _messages(given_) == _messages(expected.to_records())
    code, out, err = run_cli(capsys, *on_session("feedback", model_dir, session_path))
    assert code == 0, err
    default = generate_feedback(bundle, session)
    assert _messages(json.loads(out)) == _messages(default.to_records())
    assert default.settings["method_params"]["nnfb"]["plausibility"] == own
    assert expected.settings["method_params"]["nnfb"]["plausibility"] == other
    assert _messages(given_) != _messages(default.to_records())  # β matters on this table, so the test can fail


def test_report_records_the_applied_beta_and_prints_it_in_its_command(model_dir, files, tmp_path, capsys):
    _, _, session_path = files
    own = model_plausibility(ModelBundle.load(model_dir).advice)
    other = 3.0 if own != 3.0 else 0.0
    documents = {}
    for name, extra in (("own", ()), ("given", ("--typicality", other))):
        out = tmp_path / f"{name}.json"
        code, _, err = run_cli(capsys, *on_session("report", model_dir, session_path, "--out", out, *extra))
        assert code == 0, err
        documents[name] = json.loads(out.read_text(encoding="utf-8"))
    own_settings, given_settings = documents["own"]["settings"], documents["given"]["settings"]
    assert own_settings["method_params"]["nnfb"]["plausibility"] == own
    assert given_settings["method_params"]["nnfb"]["plausibility"] == other
    assert "--typicality" not in own_settings["command"]
    assert f"--typicality {other!r}" in given_settings["command"]
    # The printed command makes the same records again.
    again = tmp_path / "again.json"
    argv = shlex.split(given_settings["command"])[3:]
    argv[argv.index("--out") + 1] = str(again)
    code, _, err = run_cli(capsys, *argv)
    assert code == 0, err
    rerun = json.loads(again.read_text(encoding="utf-8"))
    assert _messages(rerun["records"]) == _messages(documents["given"]["records"])
    assert _messages(rerun["records"]) != _messages(documents["own"]["records"])


def test_stream_applies_the_given_beta(model_dir, files, capsys, monkeypatch):
    _, _, session_path = files
    bundle = ModelBundle.load(model_dir)
    lines = session_path.read_text(encoding="utf-8").splitlines(keepends=True)[:41]
    expected = generate_feedback(
        bundle,
        load_strokes(session_path, features=bundle.feature_names).subset(range(40)),
        method_params={"nnfb": {"plausibility": 0.0}},
    )
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO("".join(lines).encode())))
    code, out, err = run_cli(capsys, "stream", "--model", model_dir, "--typicality", "0")
    assert code == 0, err
    answers = [json.loads(line) for line in out.splitlines()]
    assert [a["message"] for a in answers] == [r["message"] for r in expected.to_records()]


def test_train_fixes_beta_records_it_as_the_users_and_says_so(files, model_dir, tmp_path, capsys):
    _, train, session_path = files
    out_dir = tmp_path / "fixed"
    code, out, err = run_cli(
        capsys, "train", "--data", train, "--out", out_dir, "--hidden-size", "32", "--typicality", "2.5"
    )
    assert code == 0, err
    fixed = ModelBundle.load(out_dir)
    chosen = ModelBundle.load(model_dir)  # the same table and seed, β chosen
    assert {k: v for k, v in fixed.advice.items() if k.startswith("plausibility")} == {
        "plausibility": 2.5,
        "plausibility_chosen_by": "user",
    }
    assert "plausibility_trials" in chosen.advice and "plausibility_chosen_by" not in chosen.advice
    line = next(line for line in out.splitlines() if line.startswith("Advice weight of typical expert values"))
    assert (
        line
        == "Advice weight of typical expert values β = 2.5: set with --typicality (not chosen on the training strokes)"
    )
    # Another β is another model: the id says so; everything else is the same model.
    assert fixed.model_id != chosen.model_id
    assert {k: v for k, v in fixed.training.items() if k not in ("model_id", "seconds")} == {
        k: v for k, v in chosen.training.items() if k not in ("model_id", "seconds")
    }
    code, out, err = run_cli(capsys, *on_session("report", out_dir, session_path, "--out", tmp_path / "r.json"))
    assert code == 0, err
    settings_ = json.loads((tmp_path / "r.json").read_text(encoding="utf-8"))["settings"]
    assert settings_["method_params"]["nnfb"]["plausibility"] == 2.5 and "--typicality" not in settings_["command"]


def test_train_prints_that_a_chosen_beta_was_chosen(files, tmp_path, capsys):
    _, train, _ = files
    code, out, err = run_cli(capsys, "train", "--data", train, "--out", tmp_path / "m", "--hidden-size", "32")
    assert code == 0, err
    line = next(line for line in out.splitlines() if line.startswith("Advice weight of typical expert values"))
    assert ": chosen at training, " in line


@pytest.mark.parametrize("command", ["feedback", "report", "stream", "train", "benchmark"])
@pytest.mark.parametrize("value", ["-1", "nan", "inf", "1e7", "lots", ""])
def test_a_bad_beta_is_a_one_line_error_before_any_work(command, value, capsys):
    code, out, err = run_cli(capsys, command, "--typicality", value)
    assert code == 2 and out == ""
    assert err.strip() == (
        f"error: python -m nnfb {command}: --typicality must be a number in [0, 1e+06], got {value!r} "
        f"(see 'python -m nnfb {command} --help')"
    )


@pytest.mark.parametrize("command", ["feedback", "report", "stream", "train", "benchmark"])
def test_the_help_says_what_beta_is_and_its_default(command):
    sub = next(a for a in PARSER._actions if a.dest == "command").choices[command]
    text = " ".join(next(a for a in sub._actions if "--typicality" in a.option_strings).help.split())
    assert "values typical of experts" in text and "0 = none" in text
    assert ("the model's own, chosen at training" if command != "train" else "instead of choosing it") in text


@settings(max_examples=60, deadline=None)
@given(
    beta=st.floats(0, MAX_PLAUSIBILITY, allow_nan=False) | st.sampled_from([0.0, 0.1, 1.0, 3.0]),
    own=st.sampled_from([DEFAULT_PLAUSIBILITY, 0.3, 1.0, 3.0]),
)
def test_the_printed_command_gives_back_the_beta_applied(beta, own):
    """Whatever β was applied: the command names it exactly when it is not the model's own, and the command line
    it prints parses back to that β (the model's own when it names none)."""
    settings_ = {"source": {"model_dir": "m"}, "session": {"name": "s.csv"}, "method_params": {"nnfb": {"lam": 0.0}}}
    settings_["method_params"]["nnfb"]["plausibility"] = beta
    command = reproduce_command(settings_, model_plausibility=own)
    assert ("--typicality" in command) == (beta != own)
    args = PARSER.parse_args(shlex.split(command)[3:])
    assert nnfb_params(args)["nnfb"].get("plausibility", own) == beta


@pytest.mark.parametrize(
    ("option", "methods", "named"),
    [("--typicality", ["rr", "ilp"], "nnfb and nnfb-paper"), ("--lambda", ["nnfb-paper", "sv"], "nnfb")],
)
def test_benchmark_refuses_an_option_no_method_of_the_run_takes(option, methods, named, files, tmp_path, capsys):
    """`benchmark --typicality 2 --methods rr ilp` ran the whole protocol and changed nothing, silently."""
    _, train, _ = files
    code, out, err = run_cli(
        capsys, "benchmark", "--data", train, "--methods", *methods, option, "2", "--out", tmp_path / "r.json"
    )
    assert code == 2 and out == "" and not (tmp_path / "r.json").exists()
    assert f"{option} applies to {named}; add" in err and "\n" not in err.strip()
