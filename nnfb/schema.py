"""The feature schema: names, units, descriptions, allowed ranges and mutability, in original units.

One source of truth for what a feature is. A schema comes from a JSON file next to the training CSV
(``<name>.schema.json`` or ``schema.json``) or is inferred from the training table (bounds = training min/max,
every feature mutable). Format::

    {"version": 1,
     "features": {"drill_force": {"unit": "N", "description": "...", "lower": 0.0, "upper": 1.5,
                                  "mutable": true}, ...}}
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from nnfb.errors import InputError
from nnfb.text import quote

SCHEMA_VERSION = 1
_SPEC_KEYS = {"unit", "description", "lower", "upper", "mutable"}


@dataclass(frozen=True)
class FeatureSpec:
    """One feature: ``lower``/``upper`` are its allowed range in original units (``None`` = from data)."""

    name: str
    unit: str = ""
    description: str = ""
    lower: float | None = None
    upper: float | None = None
    mutable: bool = True

    @property
    def label(self) -> str:
        """Human name used in sentences: ``drill_force`` -> ``drill force``."""
        return self.name.replace("_", " ").strip()

    def to_dict(self) -> dict[str, Any]:
        return {
            "unit": self.unit,
            "description": self.description,
            "lower": self.lower,
            "upper": self.upper,
            "mutable": self.mutable,
        }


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
        raise InputError(f"Unknown feature {quote(name)}; known features: {list(self.names)}.")

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise InputError(f"Unknown feature {quote(name)}; known features: {list(self.names)}.") from None

    @classmethod
    def infer(cls, names: Iterable[str]) -> Schema:
        """A schema with no units and every feature mutable, bounds to be taken from training data."""
        return cls(tuple(FeatureSpec(name=n) for n in names))

    def with_data_bounds(self, minima: Iterable[float], maxima: Iterable[float]) -> Schema:
        """Fill bounds the schema leaves open with the training data's min/max (original units)."""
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
        """The schema of just ``names``, in that order (features the schema does not know are inferred)."""
        known = {f.name: f for f in self.features}
        return Schema(tuple(known.get(n, FeatureSpec(name=n)) for n in names))

    def to_dict(self) -> dict[str, Any]:
        return {"version": SCHEMA_VERSION, "features": {f.name: f.to_dict() for f in self.features}}

    @classmethod
    def from_dict(cls, data: Any, *, source: str = "schema") -> Schema:
        """Validate a parsed schema document; every problem names the feature and the key."""
        if not isinstance(data, Mapping) or not isinstance(data.get("features"), Mapping):
            raise InputError(
                f"{source}: expected a JSON object with a 'features' object, e.g. "
                '{"version": 1, "features": {"drill_force": {"unit": "N"}}}.'
            )
        version = data.get("version", SCHEMA_VERSION)
        if version != SCHEMA_VERSION:
            raise InputError(f"{source}: schema version {quote(version)} is not supported; use version 1.")
        specs = []
        for name, raw in data["features"].items():
            where = f"{source}: feature {quote(name)}"
            if not isinstance(raw, Mapping):
                raise InputError(f"{where}: expected an object with unit/description/lower/upper/mutable.")
            unknown = set(raw) - _SPEC_KEYS
            if unknown:
                raise InputError(f"{where}: unknown key(s) {sorted(unknown)}; allowed: {sorted(_SPEC_KEYS)}.")
            lower = _optional_number(raw.get("lower"), f"{where}, 'lower'")
            upper = _optional_number(raw.get("upper"), f"{where}, 'upper'")
            if lower is not None and upper is not None and lower > upper:
                raise InputError(f"{where}: lower bound {lower} is above upper bound {upper}; swap them.")
            mutable = raw.get("mutable", True)
            if not isinstance(mutable, bool):
                raise InputError(f"{where}: 'mutable' must be true or false, got {quote(mutable)}.")
            unit, description = raw.get("unit", ""), raw.get("description", "")
            if not isinstance(unit, str) or not isinstance(description, str):
                raise InputError(f"{where}: 'unit' and 'description' must be text.")
            specs.append(FeatureSpec(str(name), unit, description, lower, upper, mutable))
        if not specs:
            raise InputError(f"{source}: the schema lists no features; add at least one.")
        return cls(tuple(specs))

    @classmethod
    def load(cls, path: str | Path) -> Schema:
        path = Path(path)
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
                'write it like {"version": 1, "features": {"drill_force": {"unit": "N"}}}.'
            ) from err
        return cls.from_dict(data, source=f"schema {quote(path.name)}")

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=2), encoding="utf-8")


def find_schema_file(csv_path: str | Path) -> Path | None:
    """The schema next to a CSV: ``<stem>.schema.json`` first, then ``schema.json`` in the same folder."""
    csv_path = Path(csv_path)
    for candidate in (csv_path.with_suffix(".schema.json"), csv_path.parent / "schema.json"):
        if candidate.is_file():
            return candidate
    return None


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
