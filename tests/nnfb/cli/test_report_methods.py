"""``python -m nnfb report --train`` trains the whole bundle (the network and the forest, as the dashboard and
``nnfb train`` do) whatever ``--method`` asks for, so that a report of a subset of methods names the model the
dashboard would review with, and its printed command (run again) gives the same model id and the same records.
``feedback`` and ``stream`` print no command: they still train only the kinds their methods need."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import numpy as np
import pytest

from nnfb.bundle import train_bundle
from nnfb.bundle.kinds import MODEL_KINDS
from nnfb.cli import main
from nnfb.cli.inputs import REPORT_KINDS, model_kinds_for
from nnfb.data import StrokeTable, load_strokes
from nnfb.model_cache import load_or_train

ROWS, SEED = 700, 3


@pytest.fixture(scope="module")
def files(small_table: StrokeTable, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("report_methods")
    participants = np.asarray(small_table.column_or_none("participant"))
    small_table.frame.to_csv(folder / "train.csv", index=False)
    session = small_table.subset(np.flatnonzero(participants == "N05")[:40], name="session.csv")
    session.frame.to_csv(folder / "session.csv", index=False)
    return {"train": folder / "train.csv", "session": folder / "session.csv"}


@pytest.fixture(scope="module")
def full_model_id(files: dict[str, Path]) -> str:
    """The id of the dashboard's model of this table: both kinds, the same subset and seed."""
    table = load_strokes(files["train"], require_labels=True)
    return load_or_train(table, None, limit=ROWS, random_state=SEED, kinds=("nn", "forest")).model_id


def records_of(document: dict) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "seconds"} for r in document["records"]]


def report(argv: list[str], out: Path, capsys) -> dict:
    assert main([*argv, "--out", str(out), "--quiet"]) == 0, capsys.readouterr().err
    return json.loads(out.read_text(encoding="utf-8"))


@pytest.mark.parametrize("methods", ["nnfb", "ilp", "nnfb,ilp"])
def test_a_report_trained_from_a_table_is_the_whole_bundle_and_its_command_reproduces_it(
    methods, files, full_model_id, tmp_path, capsys
):
    trained = ["--train", str(files["train"]), "--train-rows", str(ROWS), "--seed", str(SEED)]
    first = report(
        ["report", *trained, "--session", str(files["session"]), "--method", methods], tmp_path / "a.json", capsys
    )
    assert first["settings"]["model_id"] == full_model_id  # not a network-only (or forest-only) model
    assert first["settings"]["methods"] == methods.split(",") and records_of(first)
    command = shlex.split(first["settings"]["command"])
    assert command[command.index("--method") + 1] == methods
    again = report(command[3 : command.index("--out")], tmp_path / "again.json", capsys)
    assert again["settings"]["model_id"] == first["settings"]["model_id"]
    assert records_of(again) == records_of(first)


def test_the_report_trains_the_kinds_of_nnfb_train_and_feedback_only_what_its_methods_need():
    from nnfb.methods import METHODS

    assert REPORT_KINDS == tuple(MODEL_KINDS) == ("nn", "forest")
    assert model_kinds_for(("nnfb",)) == ("nn",) and model_kinds_for(("rr",)) == ("forest",)
    # In the registry's order whatever order the methods are named in: the same kinds make the same bundle.
    assert model_kinds_for(("ilp", "nnfb")) == model_kinds_for(("nnfb", "ilp")) == ("nn", "forest")
    assert model_kinds_for(tuple(METHODS)) == REPORT_KINDS


def test_the_dashboard_trains_the_report_s_kinds():
    from ui.config import model_kinds

    assert model_kinds() == REPORT_KINDS


def test_the_order_of_the_kinds_does_not_change_the_model(small_table):
    params = {"nn": {"hidden_size": 8, "max_epochs": 3}, "forest": {"n_estimators": 3}}
    a = train_bundle(small_table, kinds=("nn", "forest"), params=params, random_state=1)
    b = train_bundle(small_table, kinds=("forest", "nn", "forest"), params=params, random_state=1)
    assert a.model_id == b.model_id and list(a.models) == list(b.models) == ["nn", "forest"]
    # A bundle without a kind is another model, with another id: a cache or library look-up by model id never
    # hands a network-only bundle to a caller that needs the forest.
    alone = train_bundle(small_table, kinds=("nn",), params=params, random_state=1)
    assert alone.model_id != a.model_id
