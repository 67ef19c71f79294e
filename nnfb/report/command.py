"""The command line that makes a report again: ``python -m nnfb report ...`` from the report's settings, and the
warning when that one command cannot reproduce the run exactly (model and feedback made with different seeds).
"""

from __future__ import annotations

import shlex
from collections.abc import Mapping
from pathlib import PurePath
from typing import Any

from nnfb.ranges import DEFAULT_EXPERT_QUANTILE, DEFAULT_POLICY
from nnfb.report.inputs import PRIMARY_METHOD

# What the command names for a schema file whose name was not recorded (ReportSource.schema_unnamed).
UNNAMED_SCHEMA = "SCHEMA.json"


def reproduce_command(
    settings: Mapping[str, Any], *, out: str = "report.html", model_plausibility: float | None = None
) -> str:
    """The ``python -m nnfb report`` command line that makes this report again (from its settings).

    It names the model as the report got it — the stored bundle (``--model``) or the training table with the same
    subset and seed (``--train T.csv --train-rows N --seed S``) — the session (``--log`` for a raw log; and which
    of the file's sessions), the methods and their options, the advice range as applied (``--expert-range Q`` or
    ``--data-range``, then the educator's ``--bound``\\ s), and the debrief's inputs (``--previous``,
    ``--decisions``, ``--title``, ``--note``, ``--date``). The chunk size is the run's, or one chunk for a run made
    in one call, so the batches (and their float arithmetic) are the same. NNFB's β is given (``--typicality``)
    when it is not the model's own, ``model_plausibility`` (:func:`nnfb.plausibility.model_plausibility`; None:
    always when recorded).
    """
    source = settings.get("source") or {}
    session = settings.get("session") or {}
    parts = ["python", "-m", "nnfb", "report"]
    if source.get("model_dir"):
        parts += ["--model", str(source["model_dir"])]
    else:
        parts += ["--train", str(source.get("training") or settings.get("model_training", {}).get("source", ""))]
        if source.get("train_rows"):
            parts += ["--train-rows", str(source["train_rows"])]
        if source.get("schema"):
            parts += ["--schema", str(source["schema"])]
        elif source.get("schema_unnamed"):
            parts += ["--schema", UNNAMED_SCHEMA]
    parts += ["--log" if source.get("log") else "--session", str(source.get("session") or session.get("name") or "")]
    trainee_scope = settings.get("scope") == "trainee"
    if source.get("picked"):
        if session.get("participant") is not None:
            parts += ["--participant", str(session["participant"])]
        if not trainee_scope and session.get("session_id") is not None:
            parts += ["--session-id", str(session["session_id"])]
    if trainee_scope:
        parts += ["--all-sessions"]
    parts += ["--method", ",".join(settings.get("methods") or [PRIMARY_METHOD])]
    params = settings.get("method_params", {}).get(PRIMARY_METHOD, {})
    if "lam" in params:
        parts += ["--lambda", repr(params["lam"])]
    if "eps" in params:
        parts += ["--epsilon", repr(params["eps"])]
    if "plausibility" in params and params["plausibility"] != model_plausibility:
        parts += ["--typicality", repr(params["plausibility"])]
    parts += ["--max-changes", str(settings.get("max_changes", 1))]
    if settings.get("frozen"):
        parts += ["--freeze", ",".join(settings["frozen"])]
    if settings.get("advice_range", DEFAULT_POLICY) == "data":
        parts += ["--data-range"]
    else:
        parts += ["--expert-range", repr(float(settings.get("expert_quantile", DEFAULT_EXPERT_QUANTILE)))]
    for name, (lo, hi) in sorted(settings.get("bounds", {}).items()):
        parts += ["--bound", f"{name}={'' if lo is None else repr(lo)}:{'' if hi is None else repr(hi)}"]
    reference = (settings.get("reference") or {}).get("name")
    trained_on = source.get("training") or settings.get("model_training", {}).get("source") or ""
    if source.get("reference"):
        parts += ["--reference", str(source["reference"])]
    elif reference and (source.get("model_dir") or reference not in (trained_on, PurePath(trained_on).name)):
        # The reference defaults to the --train table (a table's name is its file name).
        parts += ["--reference", str(reference)]
    for earlier in source.get("previous") or ():
        parts += ["--previous", str(earlier)]
    for option, key in (("--decisions", "decisions"), ("--title", "title"), ("--note", "note"), ("--date", "date")):
        if source.get(key):
            parts += [option, str(source[key])]
    parts += ["--seed", str(_command_seed(settings))]
    parts += ["--chunk-size", str(settings.get("chunk_size") or max(int(session.get("n_strokes") or 1), 1))]
    parts += ["--out", out]
    return shlex.join(parts)


def _command_seed(settings: Mapping[str, Any]) -> int:
    """``--seed`` trains the model and seeds the methods: a trained model's seed matters for every record."""
    source = settings.get("source") or {}
    if not source.get("model_dir") and source.get("model_seed") is not None:
        return int(source["model_seed"])
    return int(settings.get("random_state") or 0)


def source_warnings(settings: Mapping[str, Any]) -> list[str]:
    source = settings.get("source") or {}
    warnings = []
    if not source.get("model_dir") and not source.get("schema") and source.get("schema_unnamed"):
        warnings.append(
            "The training table was read with a schema file whose name the session library did not record (it was "
            f"kept before the library recorded schema names): in the printed command, replace {UNNAMED_SCHEMA} with "
            "that file, or the command trains a model without its units, ranges and frozen metrics. Uploading the "
            "table again with its schema records the name."
        )
    seed, model_seed = settings.get("random_state"), source.get("model_seed")
    if source.get("model_dir") or model_seed is None or seed is None or int(seed) == int(model_seed):
        return warnings
    return [
        *warnings,
        f"The model was trained with seed {model_seed} and the feedback used seed {seed}; the printed command takes "
        "one seed for both, so seeded methods (RR, RI) may differ: save the model ('python -m nnfb train') and "
        "report with --model to reproduce them exactly.",
    ]
