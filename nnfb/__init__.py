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
from typing import Any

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
    "format_value": "nnfb.text",
    "Rounding": "nnfb.wording",
    "without_confidence_after": "nnfb.wording",
    # errors
    "NNFBError": "nnfb.errors",
    "InputError": "nnfb.errors",
    "BundleError": "nnfb.errors",
    "NotFittedError": "nnfb.errors",
    "SolverError": "nnfb.errors",
    "ConstraintViolation": "nnfb.errors",
}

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
