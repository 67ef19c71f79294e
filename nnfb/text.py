"""Small text helpers shared by error messages and feedback sentences."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

_MAX_ECHO = 40


def quote(value: Any) -> str:
    """Echo a user-supplied value safely in a message: repr-quoted, control characters escaped, cut in the middle
    when long (ids and paths differ at their ends: '…-S1' and '…-S2', '…/session2.csv')."""
    # str() also turns numpy's np.str_ into plain text, so repr shows 'x', not np.str_('x')
    return repr(cut_middle(str(value), _MAX_ECHO))


def cut_middle(text: str, limit: int) -> str:
    """``text`` of at most ``limit`` characters: a longer one keeps its first ``limit // 2`` and its last characters
    around '…' (ids and paths differ at their ends)."""
    if len(text) <= limit:
        return text
    head = limit // 2
    return text[:head] + "…" + text[len(text) - (limit - head - 1) :]


def names_text(names: Iterable[Any], *, last: str = "and", limit: int | None = None) -> str:
    """Names in a message as words, each one ``quote``-d: ``'a', 'b' and 'c'``; ``last="or"`` where the message
    lists choices (``'a', 'b' or 'c'``). ``limit`` keeps a long list one readable line: the first ``limit`` names,
    then ``and 7 more``. No names: ``none``.

    >>> names_text(["ilp", "nnfb", "rr"], last="or")
    "'ilp', 'nnfb' or 'rr'"
    >>> names_text(["a", "b", "c", "d"], limit=2)
    "'a', 'b' and 2 more"
    """
    shown = [quote(name) for name in names]
    if not shown:
        return "none"
    if limit is not None and len(shown) > max(limit, 1):
        kept = max(limit, 1)
        return f"{', '.join(shown[:kept])} and {len(shown) - kept:,} more"
    if len(shown) == 1:
        return shown[0]
    return f"{', '.join(shown[:-1])} {last} {shown[-1]}"


def format_value(value: float, span: float) -> str:
    """Format a value with a precision that suits the feature's range (about 1/100 of ``span``).

    >>> format_value(0.2234, 1.5)
    '0.22'
    >>> format_value(123.4, 400.0)
    '123'
    """
    if not math.isfinite(value):
        return str(value)
    decimals = 2 if span <= 0 or not math.isfinite(span) else max(0, 2 - math.floor(math.log10(span)))
    text = f"{value:.{min(decimals, 6)}f}"
    # A value a hair below zero rounds to "-0.00"; nobody should be told to reach minus zero.
    return text[1:] if text.startswith("-") and float(text) == 0 else text


# Units written right after the number ("25°", "40%"); every other unit after a space ("0.48 N").
_TIGHT_UNITS = ("%", "°")


def significant(value: float, digits: int = 2) -> str:
    """``value`` with ``digits`` significant digits and no exponent: 0.0123 → ``0.012``, 1234 → ``1,200``."""
    if not math.isfinite(value):
        return "–"
    if value == 0:
        return "0"
    rounded = float(f"{value:.{digits}g}")
    if abs(rounded) >= 1e15:
        return f"{value:.{digits}g}"
    # A whole number is written out ("1,200,000"): ",g" switches to an exponent from a million on ("1.2e+06").
    return f"{int(rounded):,}" if rounded == int(rounded) else f"{rounded:,g}"


def count_text(n: int, noun: str, plural: str | None = None) -> str:
    """``1 session``, ``6 sessions``, ``2,400 strokes``: a count as a sentence says it (not "session(s)")."""
    return f"{n:,} {noun if n == 1 else plural or noun + 's'}"


def range_words(first: str, last: str) -> str:
    """``0.23–0.53``: a range of two written numbers; one value when both are written alike (``3``); ``-3.3 to 1.5``
    when an end is negative, where a dash would read as a minus sign. The sentences and the pages write ranges so."""
    if first == last:
        return first
    if first.startswith("-") or last.startswith("-"):
        return f"{first} to {last}"
    return f"{first}–{last}"


def range_text(low: float, high: float, span: float, unit: str = "") -> str:
    """``1.0–89.3 mm``, ``-90 to 90°``: a range's ends to the precision ``span`` calls for (:func:`format_value`),
    joined as the sentences join them (:func:`range_words`), with the unit."""
    return with_unit(range_words(format_value(low, span), format_value(high, span)), unit)


def with_unit(number: str, unit: str) -> str:
    """``0.48 N``, ``25°``, ``0.93`` (no unit): a formatted number (or range) and its unit, as every sentence,
    table and page writes them."""
    if not unit:
        return number
    return f"{number}{unit}" if unit in _TIGHT_UNITS else f"{number} {unit}"
