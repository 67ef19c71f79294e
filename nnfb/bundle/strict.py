"""Reading a bundle's records strictly: the names of its files, a JSON parser that refuses what could choke the
code after it, and :class:`Checker`, the small value checks every record check shares (one wording: the file, the
key, the requirement, what was given, the fix).

JSON is read strictly: NaN/Infinity, numbers too large for a float, integers of more than 18 digits and nesting
beyond a few dozen levels are refused while parsing, before any value reaches Python code that could choke on it.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NoReturn

import numpy as np

from nnfb.errors import BundleError
from nnfb.text import names_text, quote

FORMAT_TAG = "nnfb-model-bundle"
MANIFEST_FILE = "manifest.json"
METADATA_FILE = "metadata.json"
MAX_JSON_BYTES = 64 * 2**20  # metadata of 10,000 features with their quantile table is ~25 MB
MAX_INT_DIGITS = 18
MAX_STROKES = 10**12
MAX_TEXT = 10_000
RETRAIN = "retrain the model"


class _Refused(ValueError):
    """A JSON value the strict parser refuses (its message says which)."""


def _parse_int(text: str) -> int:
    digits = len(text.lstrip("-"))
    if digits > MAX_INT_DIGITS:
        raise _Refused(f"an integer of {digits:,} digits")
    return int(text)


def _parse_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _Refused(f"the number {text[:20]}{'…' if len(text) > 20 else ''}, too large for a float")
    return value


def _parse_constant(text: str) -> NoReturn:
    raise _Refused(f"{text}, which is not a number JSON allows")


def _depth(value: Any, limit: int = 32) -> int:
    stack = [(value, 1)]
    deepest = 0
    while stack:
        item, level = stack.pop()
        deepest = max(deepest, level)
        if level > limit:
            return level
        if isinstance(item, dict):
            stack.extend((v, level + 1) for v in item.values())
        elif isinstance(item, list):
            stack.extend((v, level + 1) for v in item)
    return deepest


def parse_json(data: bytes, name: str, where: str, fix: str = RETRAIN) -> Any:
    """``data`` (the file ``name`` of the bundle at ``where``) as JSON, strictly; one-line BundleError otherwise."""
    if len(data) > MAX_JSON_BYTES:
        raise BundleError(f"{where}: {name} is {len(data):,} bytes, more than a bundle's records can be; {fix}.")
    try:
        text = data.decode("utf-8")
        value = json.loads(text, parse_int=_parse_int, parse_float=_parse_float, parse_constant=_parse_constant)
    except _Refused as err:
        raise BundleError(f"{where}: {name} is corrupt (it holds {err}); {fix}.") from None
    except UnicodeDecodeError as err:
        raise BundleError(f"{where}: {name} is corrupt (not UTF-8 text at byte {err.start}); {fix}.") from None
    except json.JSONDecodeError as err:
        raise BundleError(
            f"{where}: {name} is corrupt (not JSON: {err.msg} at line {err.lineno}, column {err.colno}); {fix}."
        ) from None
    except (RecursionError, ValueError) as err:
        detail = (str(err).strip().splitlines() or [type(err).__name__])[0][:120]
        raise BundleError(f"{where}: {name} is corrupt ({detail}); {fix}.") from None
    if _depth(value) > 32:
        raise BundleError(f"{where}: {name} is corrupt (nested more than 32 levels deep); {fix}.")
    return value


# -- small value checks, one wording ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Checker:
    """Checks the values of one JSON file of one bundle; every failure names ``where``, the file and the key."""

    where: str
    name: str = METADATA_FILE
    fix: str = RETRAIN

    def fail(self, key: str, requirement: str, got: Any = None, *, show: bool = True) -> NoReturn:
        shown = f", got {_short(got)}" if show else ""
        raise BundleError(
            f"{self.where}: {self.name} is not consistent ({key} must be {requirement}{shown}); {self.fix}."
        )

    def obj(self, value: Any, key: str, required: Sequence[str], optional: Sequence[str] = ()) -> dict[str, Any]:
        if not isinstance(value, dict):
            self.fail(key, "an object", value)
        missing = [k for k in required if k not in value]
        if missing:
            self.fail(key, f"an object with {names_text(sorted(missing))}", None, show=False)
        unknown = sorted(set(value) - set(required) - set(optional))
        if unknown:
            self.fail(
                key, f"an object without unknown keys {', '.join(_short(k) for k in unknown[:5])}", None, show=False
            )
        return value

    def integer(self, value: Any, key: str, lo: int, hi: int) -> int:
        if not isinstance(value, int) or isinstance(value, bool) or not lo <= value <= hi:
            self.fail(key, f"a whole number from {lo:,} to {hi:,}", value)
        return value

    def number(
        self, value: Any, key: str, lo: float = -math.inf, hi: float = math.inf, *, lo_open: bool = False
    ) -> float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        if ok:
            ok = (value > lo if lo_open else value >= lo) and value <= hi
        if not ok:
            low = "" if lo == -math.inf else f"{'above' if lo_open else 'at least'} {lo:g}"
            high = "" if hi == math.inf else f"at most {hi:g}"
            bounds = " and ".join(b for b in (low, high) if b)
            self.fail(key, f"a finite number{' ' + bounds if bounds else ''}", value)
        return float(value)

    def text(self, value: Any, key: str, max_len: int = MAX_TEXT, pattern: re.Pattern[str] | None = None) -> str:
        if not isinstance(value, str) or len(value) > max_len or (pattern is not None and not pattern.fullmatch(value)):
            self.fail(
                key,
                f"text{' of the form ' + pattern.pattern if pattern else ''} of at most {max_len:,} characters",
                value,
            )
        return value

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            self.fail(key, "true or false", value)
        return value

    def array(self, value: Any, key: str, columns: int | None = None, max_len: int = MAX_STROKES) -> list[Any]:
        if not isinstance(value, list) or len(value) > max_len:
            self.fail(key, "a list", value)
        if columns is not None and len(value) != columns:
            self.fail(key, f"a list of {columns} entries (one per feature)", f"{len(value)} entries", show=True)
        return value

    def texts(self, value: Any, key: str, max_len: int = MAX_STROKES) -> list[str]:
        items = self.array(value, key, max_len=max_len)
        for i, item in enumerate(items):
            self.text(item, f"{key}[{i}]")
        return items

    def numbers(self, value: Any, key: str, columns: int) -> np.ndarray:
        items = self.array(value, key, columns)
        for i, item in enumerate(items):
            self.number(item, f"{key}[{i}]")
        return np.asarray(items, dtype=np.float64)


def _short(value: Any) -> str:
    if isinstance(value, (dict, list)):
        return f"a {'list' if isinstance(value, list) else 'object'} of {len(value)} entries"
    return quote(value)


__all__ = [
    "FORMAT_TAG",
    "MANIFEST_FILE",
    "METADATA_FILE",
    "RETRAIN",
    "Checker",
    "parse_json",
]
