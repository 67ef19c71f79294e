"""Writing results out safely: CSV that spreadsheets cannot execute, JSON with no NaN tokens."""

from __future__ import annotations

import io
import json
import math
import unicodedata
from typing import Any

import pandas as pd

# A cell starting with one of these is a formula to Excel/LibreOffice/Sheets (OWASP "CSV injection").
_FORMULA_PREFIXES = ("=", "+", "-", "@", "\t", "\r", "\n")
# A text that already starts with a quote is quoted once more, so that restore_cell can undo safe_cell exactly.
_ESCAPED_PREFIXES = (*_FORMULA_PREFIXES, "'")
# Look-alikes NFKC leaves alone but a spreadsheet may still read as an operator: the minus sign U+2212 and the
# heavy plus/minus signs.
_LOOK_ALIKES = str.maketrans({"\u2212": "-", "\u2795": "+", "\u2796": "-"})


def _starts_escaped(text: str) -> bool:
    # NFKC folds the full-width and small forms (＝ ＋ － ＠ ﹦ ﹢ ﹣ ﹫ ＇) onto the ASCII characters; the cell itself
    # keeps its original text. Eight characters are enough to see the first one after normalisation.
    # The raw text is checked too: NFKC composes "=" + U+0338 into "≠", but a spreadsheet sees the "=".
    if text.startswith(_ESCAPED_PREFIXES):
        return True
    head = unicodedata.normalize("NFKC", text[:8]).translate(_LOOK_ALIKES)
    return head.startswith(_ESCAPED_PREFIXES)


def safe_cell(value: Any) -> Any:
    """Neutralise a text cell a spreadsheet would run as a formula by prefixing a single quote.

    Unicode look-alikes count: ``"＝1+1"`` (a full-width equals sign) becomes ``"'＝1+1"`` too.
    """
    if isinstance(value, str) and _starts_escaped(value):
        return "'" + value
    return value


def restore_cell(value: Any) -> Any:
    """The inverse of :func:`safe_cell` for a cell read back from the CSV: ``restore_cell(safe_cell(s)) == s``."""
    if isinstance(value, str) and value.startswith("'") and _starts_escaped(value[1:]):
        return value[1:]
    return value


def _line_feeds(text: str) -> str:
    # pandas quotes a cell holding "\n" but not one holding a bare "\r", which ends the row for a spreadsheet and
    # for the loader; the loader reads a quoted "\r" or "\r\n" as "\n", so that is what is written.
    return text.replace("\r\n", "\n").replace("\r", "\n") if "\r" in text else text


def frame_to_csv(frame: pd.DataFrame) -> str:
    """CSV text of ``frame`` with every text cell (and header) made safe; numbers are left as numbers."""
    safe = frame.copy()
    safe.columns = [safe_cell(_line_feeds(str(c))) for c in safe.columns]
    for column in safe.columns:
        if safe[column].dtype == object or pd.api.types.is_string_dtype(safe[column]):
            safe[column] = safe[column].map(lambda v: safe_cell(_line_feeds(v) if isinstance(v, str) else v))
    buffer = io.StringIO()
    safe.to_csv(buffer, index=False, lineterminator="\n")
    return buffer.getvalue()


# Significant digits a number keeps in the JSON the library writes. A float64 holds 15-17; the arithmetic of a
# target (a value plus a step, a scaled value unscaled) leaves noise in the last 2-3 (625.48 written
# 625.4800000000012), far below any measurement's precision (the simulator's metrics have 4-6 digits).
JSON_DIGITS = 12


def plain_floats(value: Any) -> Any:
    """``value`` (a number, or dicts/lists/tuples of them) with every finite float rounded to :data:`JSON_DIGITS`
    significant digits, so that JSON shows 625.48 and 0.1275, not 625.4800000000012 and 0.12749999999999995.
    Idempotent: a value read back from that JSON is written again as the same text. Integers, NaN and infinities
    are left as they are (tuples become lists, as JSON writes them).

    >>> plain_floats({"to": 625.4800000000012, "share": [0.12749999999999995, 2, float("nan")]})
    {'to': 625.48, 'share': [0.1275, 2, nan]}
    """
    if isinstance(value, float):
        return float(f"{value:.{JSON_DIGITS}g}") if math.isfinite(value) else value
    if isinstance(value, dict):
        return {k: plain_floats(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain_floats(v) for v in value]
    return value


def to_json(records: Any) -> str:
    """Strict JSON (no NaN/Infinity tokens, which many parsers reject), floats without binary noise
    (:func:`plain_floats`)."""
    return json.dumps(plain_floats(records), indent=2, allow_nan=False, ensure_ascii=False)
