"""What the dashboard offers and starts with: the sample data, the choices and defaults of the settings, and the
environment variables it reads (``NNFB_APP_TRAIN_ROWS``; the model cache's ``NNFB_MODEL_CACHE`` is read by
:func:`nnfb.model_cache.model_cache_dir`)."""

from __future__ import annotations

import os
from pathlib import Path

from nnfb import LAMBDA_GRID, METHODS, MODEL_KINDS, PAPER_METHODS, get_method

ROOT = Path(__file__).resolve().parents[1]
SAMPLE_DIR = ROOT / "sample_data"
SESSIONS_DIR = SAMPLE_DIR / "sessions"
# Choices of the data selectboxes besides the sample files.
UPLOAD = "upload"
OPENED = "opened"
PINNED = "stored-model"  # the training choice of a stored model opened with a session (see ui.state.pin_model)
TABLE = "table:"  # prefix of the training choice of a training table kept in the session library
# The sample procedures, by file name, with the words shown in the sidebar.
SAMPLE_TRAINING = {
    "mastoidectomy.csv": "Mastoidectomy (sample)",
    "tympanotomy.csv": "Tympanotomy (sample)",
}
DEFAULT_TRAINING = "mastoidectomy.csv"
DEFAULT_SESSION = "novice13_session1.csv"
# Cold start must stay under 20 s on a busy 2-core machine: by default the models learn from a seeded random
# subset of a large training table (the sidebar offers "all strokes"). NNFB_APP_TRAIN_ROWS overrides the size
# (tests use a small one; "all" or 0 means every stroke).
DEFAULT_TRAIN_ROWS = 10_000
LAMBDA_CHOICES = LAMBDA_GRID  # the library's grid: what each step does is measured (BENCHMARKS.md)
EPS_CHOICES = (0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5)
# The Tuning page's β choices besides numbers: the model's own (the default; not None, which a selectbox shows as
# "nothing chosen") and "another value…", typed into Keys.TYPICALITY_TYPED.
TYPICALITY_OWN = "model"
TYPICALITY_TYPED = "other"
# The library's defaults, chosen by measurement on training data (BENCHMARKS.md, issue 2).
_NNFB_DEFAULTS = get_method("nnfb").get_params()
DEFAULT_LAMBDA = float(_NNFB_DEFAULTS["lam"])
DEFAULT_EPS = float(_NNFB_DEFAULTS["eps"])
MODEL_LABELS = {"nn": "neural network", "forest": "random forest"}
# What each method does, in an educator's words (the paper's short name and the library's label go in the help).
PLAIN_METHODS = {
    "nnfb": "NNFB: neural network, a value experts use",
    "nnfb-paper": "NNFB as published: network's highest confidence",
    "rr": "random change (for comparison)",
    "ri": "random forest: one random metric",
    "sv": "random forest: the trees' vote",
    "ilp": "random forest: best single split",
    "exhaustive": "neural network: every value tried",
}
RESEARCH_METHODS = ("nnfb-paper", "exhaustive")  # offered in the research view only


def train_rows_limit() -> int | None:
    """How many training strokes the models learn from by default (``None`` = all)."""
    text = os.environ.get("NNFB_APP_TRAIN_ROWS", "").strip().lower()
    if not text:
        return DEFAULT_TRAIN_ROWS
    if text in ("all", "0"):
        return None
    try:
        value = int(text)
    except ValueError:
        return DEFAULT_TRAIN_ROWS
    return value if value > 0 else None


def model_kinds() -> tuple[str, ...]:
    """The model kinds the dashboard trains: the network, and the forest when the library provides it."""
    return tuple(k for k in ("nn", "forest") if k in MODEL_KINDS)


def baseline_choices(research: bool = True) -> list[str]:
    """Methods other than NNFB the user may compare with (the paper's baselines first); the research-only ones
    (the paper's NNFB, the exhaustive reference) only with ``research``."""
    paper = [m for m in PAPER_METHODS if m != "nnfb"]
    others = [m for m in METHODS if m != "nnfb" and m not in paper]
    return paper + [m for m in others if research or m not in RESEARCH_METHODS]


def method_label(name: str) -> str:
    """The method's name with a few words on what it does: ``RR — random feature, random value``."""
    return METHODS[name].label if name in METHODS else name


def method_name(name: str) -> str:
    """The method's short name for tables and tags: ``NNFB``, ``RR``, ..."""
    return METHODS[name].short_name if name in METHODS else name


def plain_method(name: str) -> str:
    """What the method does, in an educator's words: ``random forest: best single split`` (for ILP)."""
    return PLAIN_METHODS.get(name, method_label(name))


def method_help(names: list[str] | tuple[str, ...]) -> str:
    """One line per method: its plain name, then the paper's short name and the library's description."""
    return "\n".join(f"- {plain_method(m)} — {method_name(m)} in the paper: {method_label(m)}" for m in names)


def sample_sessions() -> list[str]:
    """The file names of the sample sessions, sorted."""
    return sorted(p.name for p in SESSIONS_DIR.glob("*.csv"))
