"""The feature schema: names, units, descriptions, ranges, mutability and physical relations, in original units.

One source of truth for what a feature is. A schema comes from a JSON file next to the training CSV
(``<name>.schema.json`` or ``schema.json``) or is inferred from the training table's column names. Format::

    {"version": 2,
     "features": {
        "drill_force": {"unit": "N", "description": "...", "lower": 0.0, "upper": 1.5, "mutable": true},
        "duration":    {"unit": "s", "advice_lower": 0.2, "advice_upper": 0.6},
        "drill_speed": {"unit": "mm/s", "derived": "stroke_length / duration"}}}

Two ranges are kept apart:

* the **valid** range ``lower``/``upper``: what the simulator can produce. Values outside it are flagged when a
  table is loaded. Left open, it is the training data's min/max.
* the **advice** range ``advice_lower``/``advice_upper``: where a suggestion may go. Left open, it is where
  experts are (see :mod:`nnfb.ranges`), unless the educator sets it.

``derived`` declares a metric that physics ties to others (see :mod:`nnfb.relations`): a suggestion never
changes it directly; when it changes an input, the derived value is recomputed as a consequence.
Version 1 files (no advice range, no relations) are read as they are.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from nnfb.errors import InputError
from nnfb.limits import MAX_SCHEMA_BYTES
from nnfb.text import names_text, quote
from nnfb.units import unit_from_name

SCHEMA_VERSION = 2
SUPPORTED_VERSIONS = (1, 2)
_SPEC_KEYS = {"unit", "description", "lower", "upper", "advice_lower", "advice_upper", "mutable", "derived"}


@dataclass(frozen=True)
class FeatureSpec:
    """One feature. Ranges are in original units; ``None`` means "not given" (filled in from data or experts)."""

    name: str
    unit: str = ""
    description: str = ""
    lower: float | None = None
    upper: float | None = None
    mutable: bool = True
    advice_lower: float | None = None
    advice_upper: float | None = None
    derived: str | None = None

    @property
    def label(self) -> str:
        """Human name used in sentences: ``drill_force`` → ``drill force``; a unit suffix is dropped when it is
        the unit (``duration_s`` with unit "s" → ``duration``)."""
        label, unit = unit_from_name(self.name)
        if unit and unit == self.unit:
            return label
        # A suffix that spells the schema's unit in another case or without its signs (``grip_kpa`` with unit
        # "kPa", ``accuracy_percent`` with "%" is above) is the unit too: "grip (kPa)", not "grip kpa (kPa)".
        words = [w for w in re.split(r"[_\s]+", self.name.strip()) if w]
        spelled = re.sub(r"[^0-9a-zµ]", "", self.unit.lower())
        if len(words) > 1 and spelled and words[-1].lower() == spelled:
            return " ".join(words[:-1])
        return self.name.replace("_", " ").strip() or self.name

    @property
    def title(self) -> str:
        """Label with its unit, for axes and table headers: ``acceleration (mm/s²)``."""
        return f"{self.label} ({self.unit})" if self.unit else self.label

    @property
    def is_derived(self) -> bool:
        return self.derived is not None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "unit": self.unit,
            "description": self.description,
            "lower": self.lower,
            "upper": self.upper,
            "mutable": self.mutable,
        }
        if self.advice_lower is not None:
            out["advice_lower"] = self.advice_lower
        if self.advice_upper is not None:
            out["advice_upper"] = self.advice_upper
        if self.derived is not None:
            out["derived"] = self.derived
        return out


@dataclass(frozen=True)
class Schema:
    """An ordered tuple of :class:`FeatureSpec`; the order is the column order models see."""

    features: tuple[FeatureSpec, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        names = [f.name for f in self.features]
        if len(set(names)) != len(names):
            dupes = sorted({n for n in names if names.count(n) > 1})
            raise InputError(f"Schema lists feature(s) {dupes} more than once; give each feature once.")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.features)

    def __len__(self) -> int:
        return len(self.features)

    def __getitem__(self, name: str) -> FeatureSpec:
        for spec in self.features:
            if spec.name == name:
                return spec
        raise InputError(f"Unknown feature {quote(name)}; known features: {names_text(self.names)}.")

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise InputError(f"Unknown feature {quote(name)}; known features: {names_text(self.names)}.") from None

    @classmethod
    def infer(cls, names: Iterable[str]) -> Schema:
        """A schema from column names alone: units read off unit suffixes, every feature mutable, ranges open."""
        return cls(tuple(_inferred(n) for n in names))

    def with_data_bounds(self, minima: Iterable[float], maxima: Iterable[float]) -> Schema:
        """Fill valid ranges the schema leaves open with the training data's min/max (original units)."""
        specs = []
        for spec, lo, hi in zip(self.features, minima, maxima, strict=True):
            specs.append(
                replace(
                    spec,
                    lower=float(lo) if spec.lower is None else spec.lower,
                    upper=float(hi) if spec.upper is None else spec.upper,
                )
            )
        return Schema(tuple(specs))

    def restricted_to(self, names: Iterable[str]) -> Schema:
        """The schema of just ``names``, in that order (features the schema does not know are inferred).

        A relation whose inputs are not all among ``names`` cannot be applied, so it is dropped.
        """
        names = list(names)
        known = {f.name: f for f in self.features}
        specs = [known.get(n, _inferred(n)) for n in names]
        kept = set(names)
        out = []
        for spec in specs:
            if spec.derived is not None and not set(_relation_inputs(spec.derived)) <= kept:
                spec = replace(spec, derived=None)
            out.append(spec)
        return Schema(tuple(out))

    def to_dict(self) -> dict[str, Any]:
        return {"version": SCHEMA_VERSION, "features": {f.name: f.to_dict() for f in self.features}}

    @classmethod
    def from_dict(cls, data: Any, *, source: str = "schema", stored: bool = False) -> Schema:
        """Validate a parsed schema document; every problem names the feature and the key.

        A valid range of one value (``lower == upper``) is refused in a user's document: no other value could be
        recorded without being flagged, and every suggestion would be rated with the metric moved onto it. A
        model's ``stored`` schema keeps it (a metric constant in the training strokes, frozen at training).
        """
        if not isinstance(data, Mapping) or not isinstance(data.get("features"), Mapping):
            raise InputError(
                f"{source}: expected a JSON object with a 'features' object, e.g. "
                '{"version": 2, "features": {"drill_force": {"unit": "N"}}}.'
            )
        version = data.get("version", SCHEMA_VERSION)
        if version not in SUPPORTED_VERSIONS or isinstance(version, bool):
            raise InputError(f"{source}: schema version {quote(version)} is not supported; use version 2 (or 1).")
        specs = []
        for name, raw in data["features"].items():
            where = f"{source}: feature {quote(name)}"
            if not isinstance(raw, Mapping):
                raise InputError(f"{where}: expected an object with unit/description/lower/upper/mutable.")
            unknown = set(raw) - _SPEC_KEYS
            if unknown:
                raise InputError(
                    f"{where}: unknown key(s) {names_text(sorted(unknown))}; allowed: "
                    f"{names_text(sorted(_SPEC_KEYS), last='or')}."
                )
            if version == 1 and set(raw) & {"advice_lower", "advice_upper", "derived"}:
                raise InputError(f"{where}: advice ranges and 'derived' need schema version 2; set \"version\": 2.")
            lower = _optional_number(raw.get("lower"), f"{where}, 'lower'")
            upper = _optional_number(raw.get("upper"), f"{where}, 'upper'")
            if lower is not None and upper is not None and lower > upper:
                raise InputError(f"{where}: lower bound {lower} is above upper bound {upper}; swap them.")
            if lower is not None and lower == upper and not stored:
                raise InputError(
                    f"{where}: lower and upper are both {lower:g}, a valid range of one value (no stroke could record "
                    "another, and no advice could change it); give the range the simulator can produce (lower below "
                    'upper), or leave lower and upper out and set "mutable": false to keep it from being advised.'
                )
            advice_lower = _optional_number(raw.get("advice_lower"), f"{where}, 'advice_lower'")
            advice_upper = _optional_number(raw.get("advice_upper"), f"{where}, 'advice_upper'")
            if advice_lower is not None and advice_upper is not None and advice_lower > advice_upper:
                raise InputError(
                    f"{where}: advice_lower {advice_lower} is above advice_upper {advice_upper}; swap them."
                )
            for key, value in (("advice_lower", advice_lower), ("advice_upper", advice_upper)):
                if value is not None and (
                    (lower is not None and value < lower) or (upper is not None and value > upper)
                ):
                    raise InputError(
                        f"{where}: {key} {value} is outside the valid range [{lower}, {upper}]; advice must be "
                        "something the simulator can produce."
                    )
            mutable = raw.get("mutable", True)
            if not isinstance(mutable, bool):
                raise InputError(f"{where}: 'mutable' must be true or false, got {quote(mutable)}.")
            # Without a "unit" key the column name's suffix gives it, as without a schema ("jerk_m_s3" → m/s³).
            unit = raw["unit"] if "unit" in raw else unit_from_name(str(name))[1]
            description = raw.get("description", "")
            if not isinstance(unit, str) or not isinstance(description, str):
                raise InputError(f"{where}: 'unit' and 'description' must be text.")
            derived = raw.get("derived")
            if derived is not None and (not isinstance(derived, str) or not derived.strip()):
                raise InputError(f"{where}: 'derived' must be an expression such as \"stroke_length / duration\".")
            specs.append(
                FeatureSpec(
                    str(name),
                    unit,
                    description,
                    lower,
                    upper,
                    mutable,
                    advice_lower,
                    advice_upper,
                    derived.strip() if derived else None,
                )
            )
        if not specs:
            raise InputError(f"{source}: the schema lists no features; add at least one.")
        schema = cls(tuple(specs))
        _check_relations(schema, source)
        return schema

    @classmethod
    def load(cls, path: str | Path) -> Schema:
        path = Path(path)
        # A folder, a device (/dev/zero never ends) or a huge file is refused before it is read whole.
        if path.exists() and (not path.is_file() or path.stat().st_size > MAX_SCHEMA_BYTES):
            raise InputError(
                f"Schema file {quote(str(path))} is not a JSON file of at most {MAX_SCHEMA_BYTES // 2**20} MiB "
                "(it is a folder, a device or too big); give the schema's .json file."
            )
        try:
            text = path.read_text(encoding="utf-8-sig")
        except FileNotFoundError:
            raise InputError(f"Schema file {quote(str(path))} does not exist; check the path.") from None
        except (OSError, UnicodeDecodeError) as err:
            raise InputError(f"Schema file {quote(str(path))} cannot be read as UTF-8 text ({err}).") from err
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise InputError(
                f"Schema file {quote(str(path))} is not valid JSON (line {err.lineno}, column {err.colno}: "
                f"{err.msg}); fix the syntax."
            ) from err
        except (RecursionError, ValueError) as err:  # nested thousands deep, or an integer of thousands of digits
            raise InputError(
                f"Schema file {quote(str(path))} is not a usable schema (nested too deeply or a number too long); "
                'write it like {"version": 2, "features": {"drill_force": {"unit": "N"}}}.'
            ) from err
        return cls.from_dict(data, source=f"schema {quote(path.name)}")

    def save(self, path: str | Path) -> None:
        from nnfb.files import write_text_atomic

        write_text_atomic(path, json.dumps(self.to_dict(), indent=2))


def find_schema_file(csv_path: str | Path) -> Path | None:
    """The schema next to a CSV: ``<stem>.schema.json`` first, then ``schema.json`` in the same folder."""
    csv_path = Path(csv_path)
    for candidate in (csv_path.with_suffix(".schema.json"), csv_path.parent / "schema.json"):
        if candidate.is_file():
            return candidate
    return None


def _inferred(name: str) -> FeatureSpec:
    _label, unit = unit_from_name(name)
    return FeatureSpec(name=name, unit=unit)


def _relation_inputs(expression: str) -> list[str]:
    from nnfb.relations import parse_relation

    try:
        return list(parse_relation(expression).inputs)
    except InputError:
        return []


def _check_relations(schema: Schema, source: str) -> None:
    """Every relation parses, names known, non-derived features, and does not name itself."""
    from nnfb.relations import parse_relation

    derived = {s.name for s in schema.features if s.derived is not None}
    for spec in schema.features:
        if spec.derived is None:
            continue
        where = f"{source}: feature {quote(spec.name)}, 'derived'"
        relation = parse_relation(spec.derived, where=where)
        for name in relation.inputs:
            if name == spec.name:
                raise InputError(f"{where}: a metric cannot be derived from itself.")
            if name not in schema.names:
                raise InputError(
                    f"{where}: {quote(name)} is not a feature of this schema; known: {names_text(schema.names)}."
                )
            if name in derived:
                raise InputError(f"{where}: {quote(name)} is itself derived; derive from measured metrics only.")


def _optional_number(value: Any, where: str) -> float | None:
    if value is None:
        return None
    try:
        number = float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else math.nan
    except OverflowError:  # an integer beyond the float range
        number = math.inf
    if not math.isfinite(number):
        raise InputError(f"{where} must be a finite number or null, got {quote(value)}.")
    return number
