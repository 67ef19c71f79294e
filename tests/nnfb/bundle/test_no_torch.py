"""Inference never imports torch: loading a bundle, generate_feedback, FeedbackStream and nnfb.advice run in numpy.

Checked in a fresh interpreter (sys.modules of this test process already holds torch, which training imported).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from nnfb.bundle import train_bundle
from tests.conftest import make_table

ROOT = Path(__file__).resolve().parents[3]

SCRIPT = r"""
import json, sys
import numpy as np
from nnfb.bundle import ModelBundle
from nnfb.constraints import FeedbackSettings
from nnfb.data import load_strokes
from nnfb.feedback import generate_feedback
from nnfb.stream import FeedbackStream
import nnfb.advice

bundle = ModelBundle.load(sys.argv[1])
session = load_strokes(sys.argv[2], features=bundle.feature_names, schema=bundle.schema)
run = generate_feedback(bundle, session, methods=("nnfb",), settings=FeedbackSettings.create())
stream = FeedbackStream(bundle, methods=("nnfb",))
stream.warm_up()
lines = open(sys.argv[2], encoding="utf-8").read().splitlines()
answers = list(stream.run(lines[:6]))
heavy = sorted(m for m in ("torch", "sklearn", "streamlit", "plotly") if m in sys.modules)
print(json.dumps({"records": len(run.to_records()), "answers": len(answers), "heavy": heavy}))
"""


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    table = make_table(n=500, seed=3)
    bundle = train_bundle(
        table, kinds=("nn", "forest"), params={"nn": {"hidden_size": 8, "max_epochs": 3}, "forest": {"n_estimators": 3}}
    )
    root = tmp_path_factory.mktemp("no-torch")
    session = root / "session.csv"
    table.subset(range(30)).frame.drop(columns="label").to_csv(session, index=False)
    return bundle.save(root / "model"), session


def test_loading_rating_streaming_and_advice_never_import_torch(saved):
    directory, session = saved
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(directory), str(session)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=180,
    )
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["heavy"] == [], f"inference imported {result['heavy']}"
    assert result["records"] > 0 and result["answers"] > 0
