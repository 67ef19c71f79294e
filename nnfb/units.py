"""Units read off column names: ``acceleration_mm_s2`` → "acceleration" in mm/s², for tables without a schema.

A name's trailing words that spell units (:data:`_UNIT_WORDS`) are its unit, the first the numerator and the
rest divided by it; every other word is the label. :func:`unit_from_name` is what :class:`nnfb.schema.Schema`
infers a feature's unit and label with.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

# Unit words a column name may end with (``duration_s``, ``acceleration_mm_s2``): the first names the numerator,
# the rest are divided by, and a trailing digit is an exponent. Only these are read as units, so that
# ``drill_speed`` stays "drill speed" and never becomes "drill (speed)".
_UNIT_WORDS = {
    "s": "s",
    "sec": "s",
    "ms": "ms",
    "min": "min",
    "h": "h",
    "mm": "mm",
    "cm": "cm",
    "m": "m",
    "um": "µm",
    "µm": "µm",
    "n": "N",
    "mn": "mN",
    "kn": "kN",
    "g": "g",
    "kg": "kg",
    "ml": "ml",
    "ul": "µl",
    "µl": "µl",
    "pa": "Pa",
    "kpa": "kPa",
    "deg": "°",
    "rad": "rad",
    "hz": "Hz",
    "pct": "%",
    "percent": "%",
    "rpm": "rpm",
    "v": "V",
    "w": "W",
    "j": "J",
    "kj": "kJ",
    "mj": "mJ",
    "nm": "nm",  # nanometres; newton-metres are written Nm (see _unit_word)
    "degc": "°C",
}
# Words whose case decides the unit: "Nm" is newton-metres (torque) where "nm" is nanometres, and a capital "C" is
# degrees Celsius where a lower-case "c" is too often a count or an index to be read as one.
_CASED_UNIT_WORDS = {"Nm": "N·m", "C": "°C"}
# A torque written as two unit words (torque_N_m) is newton-metres, not newtons per metre (a stiffness).
_TORQUE_WORDS = frozenset({"torque", "moment"})
_SUPERSCRIPTS = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")
# A lone ``n`` is newtons only in the name of a force (``drill_force_n``, ``tip_load_N``): elsewhere it is a count
# or an index (``count_n``, ``trial_n``, ``attempts_n``), with no unit. A word counts in singular or plural.
_FORCE_WORDS = frozenset({"force", "load", "tension", "thrust", "weight", "pressure", "grip", "push", "pull"})


def _unit_word(word: str, rest: Iterable[str] = ()) -> str | None:
    """The unit a column name's word spells (``s2`` → ``s²``, ``sec`` → ``s``), or ``None`` when it is no unit.

    ``rest`` are the name's words before it. A lower-case ``n`` (newtons) is ambiguous: it is a unit only when
    one of them is a force word (force, load, tension, thrust, weight, pressure, grip, push, pull, or their
    plurals), so that ``drill_force_n`` is in N while ``count_n``, ``trial_n`` and ``attempts_n`` have no unit. A
    capital ``N``, the unit's own symbol, is always newtons (``contact_N``), and so are ``mN`` and ``kN``.
    """
    if word in _CASED_UNIT_WORDS:
        return _CASED_UNIT_WORDS[word]
    match = re.fullmatch(r"([a-zµ]+?)(\d?)", word.lower())
    if match is None or match.group(1) not in _UNIT_WORDS:
        return None
    if word[0] == "n" and match.group(1) == "n" and not any(w.lower().removesuffix("s") in _FORCE_WORDS for w in rest):
        return None
    return _UNIT_WORDS[match.group(1)] + match.group(2).translate(_SUPERSCRIPTS)


def unit_from_name(name: str) -> tuple[str, str]:
    """``(label, unit)`` read off a column name: ``acceleration_mm_s2`` → ``("acceleration", "mm/s²")``.

    A name without a unit suffix gives ``(name with spaces, "")``. At least one word of the name stays the label.
    A trailing lower-case ``n`` is newtons only in a force's name (``drill_force_n`` → N; ``count_n`` → no unit),
    a capital ``N`` always (see :func:`_unit_word`).
    """
    words = [w for w in re.split(r"[_\s]+", name.strip()) if w]
    units: list[str] = []
    while len(words) > 1:
        if units and len(words) > 2 and words[-1].lower() == "per" and _unit_word(words[-2], words[:-2]) is not None:
            words.pop()  # "mm_per_s" is "mm_s"
            continue
        unit = _unit_word(words[-1], words[:-1])
        if unit is None:
            break
        # "per" words (s in mm_s) divide; keep the order they were written in.
        units.insert(0, unit)
        words.pop()
    if not units:
        return " ".join(words) if words else name, ""
    if units[:2] == ["N", "m"] and any(w.lower().removesuffix("s") in _TORQUE_WORDS for w in words):
        units[:2] = ["N·m"]
    return " ".join(words), "/".join(units)


__all__ = ["unit_from_name"]
