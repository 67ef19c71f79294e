"""nnfb: real-time, actionable feedback for simulation-based training (Ma et al., IJCAI 2017).

Typical use::

    from nnfb import load_strokes, train_bundle, generate_feedback, FeedbackSettings
    train = load_strokes("sample_data/mastoidectomy.csv", require_labels=True)
    bundle = train_bundle(train, kinds=("nn",), random_state=0)
    session = load_strokes("sample_data/sessions/novice13_session1.csv", features=bundle.feature_names)
    run = generate_feedback(bundle, session, methods="nnfb", settings=FeedbackSettings(max_changes=1))
    print(run.results[0].message)   # "Increase drill force from 0.22 N to 0.48 N."

This module is the curated public API, and the dashboard uses nothing else of the library (apart from the
``nnfb.plots`` figure builders). Names are imported on first use (PEP 562), so ``import nnfb`` costs nothing:
a command that never trains does not pay for torch, one that writes no report does not pay for plotly.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from nnfb.version import __version__ as __version__

# public name -> the module that defines it
_EXPORTS: dict[str, str] = {
    # data and schema
    "StrokeTable": "nnfb.data",
    "load_strokes": "nnfb.data",
    "validate_frame": "nnfb.data",
    "check_training_table": "nnfb.data",
    "Schema": "nnfb.schema",
    "FeatureSpec": "nnfb.schema",
    # models
    "ModelBundle": "nnfb.bundle",
    "train_bundle": "nnfb.bundle",
    "MODEL_KINDS": "nnfb.bundle",
    "load_or_train": "nnfb.model_cache",
    "model_cache_dir": "nnfb.model_cache",
    "training_subset": "nnfb.model_cache",
    # constraints, methods, feedback
    "FeedbackSettings": "nnfb.constraints",
    "FeedbackProblem": "nnfb.constraints",
    "check_targets": "nnfb.constraints",
    "METHODS": "nnfb.methods",
    "PAPER_METHODS": "nnfb.methods",
    "get_method": "nnfb.methods",
    "LAMBDA_GRID": "nnfb.methods.nnfb",
    "generate_feedback": "nnfb.feedback",
    "session_from_log": "nnfb.trajectory.convert",
    "StrokeExtraction": "nnfb.trajectory.convert",
    "NOVICE_THRESHOLD": "nnfb.results",
    "is_novice": "nnfb.results",
    "MIN_COACHING_GAIN": "nnfb.results",
    "worth_coaching": "nnfb.results",
    "rounds_up_to_threshold": "nnfb.results",
    "Change": "nnfb.results",
    "FeedbackResult": "nnfb.results",
    "FeedbackRun": "nnfb.results",
    # streaming, sessions, reports, evaluation
    "FeedbackStream": "nnfb.stream",
    "Replay": "nnfb.replay",
    "Arrival": "nnfb.replay",
    "ReplayClock": "nnfb.replay",
    "SessionStore": "nnfb.store",
    "StoredSession": "nnfb.store",
    "StoredRun": "nnfb.store",
    "ImportResult": "nnfb.store",
    "resolve_db_path": "nnfb.store",
    "DB_ENV": "nnfb.store",
    "Actor": "nnfb.store",
    "Account": "nnfb.store",
    "AuditEntry": "nnfb.store",
    "Decision": "nnfb.store",
    "ModelNotStoredError": "nnfb.store",
    "SessionModel": "nnfb.store",
    "StoredModel": "nnfb.store",
    "StoredTrainingTable": "nnfb.store",
    "decisions_csv": "nnfb.store",
    "Report": "nnfb.report",
    "build_report": "nnfb.report",
    "render_report": "nnfb.report",
    "report_to_frame": "nnfb.report",
    "report_figures": "nnfb.report",
    "stroke_table": "nnfb.report",
    "select_sessions": "nnfb.report",
    "table_sessions": "nnfb.report",
    "StrokeDecision": "nnfb.report",
    "SessionPoint": "nnfb.report",
    "ReportSource": "nnfb.report",
    "MAX_NOTE": "nnfb.report",
    "lambda_sweep": "nnfb.evaluation",
    "advice_curve": "nnfb.evaluation",
    "run_protocol": "nnfb.evaluation",
    "ProtocolResult": "nnfb.evaluation",
    "effectiveness_summary": "nnfb.evaluation",
    "load_results": "nnfb.evaluation",
    "novice_participants": "nnfb.evaluation",
    "quality_table": "nnfb.evaluation",
    "results_to_json": "nnfb.evaluation",
    "table1": "nnfb.evaluation",
    "table2": "nnfb.evaluation",
    "tables_markdown": "nnfb.evaluation",
    "count_text": "nnfb.text",
    "format_value": "nnfb.text",
    "names_text": "nnfb.text",
    "range_text": "nnfb.text",
    "range_words": "nnfb.text",
    "significant": "nnfb.text",
    "with_unit": "nnfb.text",
    "Rounding": "nnfb.wording",
    "confidence_text": "nnfb.wording",
    "without_confidence_after": "nnfb.wording",
    # errors
    "NNFBError": "nnfb.errors",
    "InputError": "nnfb.errors",
    "BundleError": "nnfb.errors",
    "NotFittedError": "nnfb.errors",
    "SolverError": "nnfb.errors",
    "ConstraintViolation": "nnfb.errors",
}

if TYPE_CHECKING:  # what a type checker reads: each name of _EXPORTS from its module (a test keeps them equal)
    from nnfb.bundle import MODEL_KINDS as MODEL_KINDS
    from nnfb.bundle import ModelBundle as ModelBundle
    from nnfb.bundle import train_bundle as train_bundle
    from nnfb.constraints import FeedbackProblem as FeedbackProblem
    from nnfb.constraints import FeedbackSettings as FeedbackSettings
    from nnfb.constraints import check_targets as check_targets
    from nnfb.data import StrokeTable as StrokeTable
    from nnfb.data import check_training_table as check_training_table
    from nnfb.data import load_strokes as load_strokes
    from nnfb.data import validate_frame as validate_frame
    from nnfb.errors import BundleError as BundleError
    from nnfb.errors import ConstraintViolation as ConstraintViolation
    from nnfb.errors import InputError as InputError
    from nnfb.errors import NNFBError as NNFBError
    from nnfb.errors import NotFittedError as NotFittedError
    from nnfb.errors import SolverError as SolverError
    from nnfb.evaluation import ProtocolResult as ProtocolResult
    from nnfb.evaluation import advice_curve as advice_curve
    from nnfb.evaluation import effectiveness_summary as effectiveness_summary
    from nnfb.evaluation import lambda_sweep as lambda_sweep
    from nnfb.evaluation import load_results as load_results
    from nnfb.evaluation import novice_participants as novice_participants
    from nnfb.evaluation import quality_table as quality_table
    from nnfb.evaluation import results_to_json as results_to_json
    from nnfb.evaluation import run_protocol as run_protocol
    from nnfb.evaluation import table1 as table1
    from nnfb.evaluation import table2 as table2
    from nnfb.evaluation import tables_markdown as tables_markdown
    from nnfb.feedback import generate_feedback as generate_feedback
    from nnfb.methods import METHODS as METHODS
    from nnfb.methods import PAPER_METHODS as PAPER_METHODS
    from nnfb.methods import get_method as get_method
    from nnfb.methods.nnfb import LAMBDA_GRID as LAMBDA_GRID
    from nnfb.model_cache import load_or_train as load_or_train
    from nnfb.model_cache import model_cache_dir as model_cache_dir
    from nnfb.model_cache import training_subset as training_subset
    from nnfb.replay import Arrival as Arrival
    from nnfb.replay import Replay as Replay
    from nnfb.replay import ReplayClock as ReplayClock
    from nnfb.report import MAX_NOTE as MAX_NOTE
    from nnfb.report import Report as Report
    from nnfb.report import ReportSource as ReportSource
    from nnfb.report import SessionPoint as SessionPoint
    from nnfb.report import StrokeDecision as StrokeDecision
    from nnfb.report import build_report as build_report
    from nnfb.report import render_report as render_report
    from nnfb.report import report_figures as report_figures
    from nnfb.report import report_to_frame as report_to_frame
    from nnfb.report import select_sessions as select_sessions
    from nnfb.report import stroke_table as stroke_table
    from nnfb.report import table_sessions as table_sessions
    from nnfb.results import MIN_COACHING_GAIN as MIN_COACHING_GAIN
    from nnfb.results import NOVICE_THRESHOLD as NOVICE_THRESHOLD
    from nnfb.results import Change as Change
    from nnfb.results import FeedbackResult as FeedbackResult
    from nnfb.results import FeedbackRun as FeedbackRun
    from nnfb.results import is_novice as is_novice
    from nnfb.results import rounds_up_to_threshold as rounds_up_to_threshold
    from nnfb.results import worth_coaching as worth_coaching
    from nnfb.schema import FeatureSpec as FeatureSpec
    from nnfb.schema import Schema as Schema
    from nnfb.store import DB_ENV as DB_ENV
    from nnfb.store import Account as Account
    from nnfb.store import Actor as Actor
    from nnfb.store import AuditEntry as AuditEntry
    from nnfb.store import Decision as Decision
    from nnfb.store import ImportResult as ImportResult
    from nnfb.store import ModelNotStoredError as ModelNotStoredError
    from nnfb.store import SessionModel as SessionModel
    from nnfb.store import SessionStore as SessionStore
    from nnfb.store import StoredModel as StoredModel
    from nnfb.store import StoredRun as StoredRun
    from nnfb.store import StoredSession as StoredSession
    from nnfb.store import StoredTrainingTable as StoredTrainingTable
    from nnfb.store import decisions_csv as decisions_csv
    from nnfb.store import resolve_db_path as resolve_db_path
    from nnfb.stream import FeedbackStream as FeedbackStream
    from nnfb.text import count_text as count_text
    from nnfb.text import format_value as format_value
    from nnfb.text import names_text as names_text
    from nnfb.text import range_text as range_text
    from nnfb.text import range_words as range_words
    from nnfb.text import significant as significant
    from nnfb.text import with_unit as with_unit
    from nnfb.trajectory.convert import StrokeExtraction as StrokeExtraction
    from nnfb.trajectory.convert import session_from_log as session_from_log
    from nnfb.wording import Rounding as Rounding
    from nnfb.wording import confidence_text as confidence_text
    from nnfb.wording import without_confidence_after as without_confidence_after

__all__ = sorted([*_EXPORTS, "__version__"])  # every name of the table: one list, no copy to forget


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'nnfb' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return __all__
