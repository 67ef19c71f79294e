"""Seeded stroke tables unlike ``sample_data/``: other metric names, units, counts, label spellings and shapes.

The library was built on the sample's six temporal-bone metrics and one schema; these tables are what another
simulator might export. Each builder returns an :class:`UnseenTable` (a frame, its schema document or ``None``)
and :func:`write` puts it on disk as ``<name>.csv`` (+ ``<name>.schema.json``) and ``<name>_session.csv`` (one
novice's strokes without labels), the command line's inputs.

* :func:`wide` — 8 metrics: ``path_length_cm``, ``jerk_m_s3``, ``idle_time_s``, ``tool_tilt_deg``, an integer
  ``n_corrections``, ``magnification`` frozen by the schema (``"mutable": false``, integer steps), a unitless
  ``smoothness`` and ``tremor_um``; labels ``Expert``/``NOVICE`` text; extra ``trial_id`` and ``notes`` columns.
* :func:`three` — 3 metrics, labels ``1``/``0``, no id columns but ``participant``.
* :func:`no_schema` — the 8-metric shape with no schema file at all (units from column names only).
* :func:`imbalanced` — 4 participants, about 10 % expert strokes.
* :func:`signed` — a negative-valued metric (``offset_mm``, centred below 0) and a heavy-tailed one
  (``contact_force_N``, lognormal).
* :func:`constant_expert` — a metric every expert records at one value (``clamp_setting``), novices vary.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd


@dataclass(frozen=True)
class UnseenTable:
    name: str
    frame: pd.DataFrame
    schema: dict[str, Any] | None
    label_column: str = "label"

    @property
    def features(self) -> list[str]:
        ids = {"participant", "session", "stroke", "time", self.label_column, "trial_id", "notes"}
        return [c for c in self.frame.columns if c not in ids]

    def session(self, participant: str | None = None) -> pd.DataFrame:
        """One novice participant's strokes (the first novice by default), without labels."""
        frame = self.frame
        labels = frame[self.label_column].astype(str).str.lower()
        novice = frame[labels.isin(["novice", "0"])]
        who = participant or str(novice["participant"].iloc[0]) if "participant" in frame else None
        rows = novice[novice["participant"] == who] if who is not None else novice
        return rows.drop(columns=[self.label_column]).reset_index(drop=True)


def _participants(rng: np.random.Generator, n: int, n_experts: int, n_novices: int, share_expert: float | None):
    """Participant codes and an expert mask: each participant is one class; ``share_expert`` weights strokes."""
    people = [f"E{i + 1}" for i in range(n_experts)] + [f"N{i + 1}" for i in range(n_novices)]
    if share_expert is None:
        weights = np.full(len(people), 1 / len(people))
    else:
        weights = np.array([share_expert / n_experts] * n_experts + [(1 - share_expert) / n_novices] * n_novices)
    who = rng.choice(len(people), size=n, p=weights)
    codes = np.array(people)[who]
    expert = who < n_experts
    return codes, expert


def _ids(codes: np.ndarray, rng: np.random.Generator) -> dict[str, Any]:
    n = len(codes)
    return {
        "participant": codes,
        "session": [f"{c}-S{1 + i % 2}" for i, c in enumerate(codes)],
        "stroke": np.arange(1, n + 1),
        "time": np.round(np.cumsum(rng.uniform(0.5, 2.0, n)), 2),
    }


def _wide_metrics(rng: np.random.Generator, expert: np.ndarray) -> dict[str, np.ndarray]:
    n = len(expert)
    e = expert.astype(float)
    return {
        "path_length_cm": np.clip(rng.normal(2.0 + 1.2 * e, 0.6), 0.2, 8.0).round(2),
        "jerk_m_s3": np.clip(rng.normal(14.0 - 6.0 * e, 3.0), 0.5, 40.0).round(2),
        "idle_time_s": np.clip(rng.gamma(2.0, 0.4 + 0.5 * (1 - e)), 0.0, 10.0).round(2),
        "tool_tilt_deg": np.clip(rng.normal(35 - 12 * e, 6), 0, 90).round(1),
        "n_corrections": rng.poisson(4.0 - 2.5 * e).astype(int),
        "magnification": rng.choice([6, 10, 16], size=n, p=[0.2, 0.4, 0.4]).astype(int),
        "smoothness": np.clip(rng.normal(0.6 + 0.2 * e, 0.08), 0, 1).round(3),
        "tremor_um": np.clip(rng.normal(180 - 70 * e, 40), 5, 600).round(0),
    }


_WIDE_SCHEMA = {
    "version": 2,
    "features": {
        "path_length_cm": {"unit": "cm", "description": "Path of the tool tip.", "lower": 0.0, "upper": 10.0},
        "jerk_m_s3": {"unit": "m/s³", "description": "Mean jerk.", "lower": 0.0, "upper": 50.0},
        "idle_time_s": {"unit": "s", "description": "Time without motion.", "lower": 0.0, "upper": 10.0},
        "tool_tilt_deg": {"unit": "°", "description": "Tilt of the tool.", "lower": 0.0, "upper": 90.0},
        "n_corrections": {"unit": "", "description": "Corrective sub-movements.", "lower": 0, "upper": 30},
        "magnification": {"unit": "×", "description": "Microscope zoom.", "lower": 4, "upper": 25, "mutable": False},
        "smoothness": {"description": "Spectral arc length, 0–1.", "lower": 0.0, "upper": 1.0},
        "tremor_um": {"unit": "µm", "description": "Tremor amplitude.", "lower": 0.0, "upper": 1000.0},
    },
}


def wide(n: int = 1500, seed: int = 1) -> UnseenTable:
    rng = np.random.default_rng(seed)
    codes, expert = _participants(rng, n, 4, 6, None)
    frame = pd.DataFrame(
        {
            "trial_id": [f"T{i:05d}" for i in range(n)],
            **_ids(codes, rng),
            "label": np.where(expert, "Expert", "NOVICE"),
            **_wide_metrics(rng, expert),
            "notes": rng.choice(["", "steady", "tired, second try"], size=n),
        }
    )
    return UnseenTable("wide", frame, _WIDE_SCHEMA)


Metrics = Callable[[np.random.Generator, np.ndarray], dict[str, np.ndarray]]


def _plain(n: int, seed: int, experts: int, novices: int, expert_share: float | None, metrics: Metrics) -> pd.DataFrame:
    """``metrics(rng, expert)`` with plain ids and labels ``expert``/``novice`` (no id or notes columns)."""
    rng = np.random.default_rng(seed)
    codes, expert = _participants(rng, n, experts, novices, expert_share)
    return pd.DataFrame({**_ids(codes, rng), "label": np.where(expert, "expert", "novice"), **metrics(rng, expert)})


def no_schema(n: int = 1500, seed: int = 2) -> UnseenTable:
    return UnseenTable("noschema", _plain(n, seed, 4, 6, None, _wide_metrics), None)


def three(n: int = 900, seed: int = 3) -> UnseenTable:
    rng = np.random.default_rng(seed)
    codes, expert = _participants(rng, n, 3, 4, None)
    e = expert.astype(float)
    frame = pd.DataFrame(
        {
            "participant": codes,
            "label": expert.astype(int),
            "grip_kpa": np.clip(rng.normal(40 + 15 * e, 8), 5, 120).round(1),
            "reaction_ms": np.clip(rng.normal(420 - 120 * e, 70), 120, 1500).round(0),
            "accuracy_pct": np.clip(rng.normal(70 + 15 * e, 9), 0, 100).round(1),
        }
    )
    schema = {
        "version": 2,
        "features": {
            "grip_kpa": {"unit": "kPa", "lower": 0, "upper": 200},
            "reaction_ms": {"unit": "ms", "lower": 50, "upper": 3000},
            "accuracy_pct": {"unit": "%", "lower": 0, "upper": 100},
        },
    }
    return UnseenTable("three", frame, schema)


def imbalanced(n: int = 1200, seed: int = 4) -> UnseenTable:
    return UnseenTable("imbalanced", _plain(n, seed, 1, 3, 0.1, _wide_metrics), _WIDE_SCHEMA)


def _signed_metrics(rng: np.random.Generator, expert: np.ndarray) -> dict[str, np.ndarray]:
    e = expert.astype(float)
    return {
        "offset_mm": rng.normal(-4.0 + 3.0 * e, 1.5).round(2),
        "contact_force_N": rng.lognormal(np.log(0.3) + 0.6 * (1 - e), 0.9).round(3),
        "depth_error_mm": rng.normal(-0.8 * (1 - e), 0.5).round(2),
        "duration_s": np.clip(rng.lognormal(np.log(1.2) - 0.3 * e, 0.4), 0.05, 20).round(2),
    }


def signed(n: int = 1200, seed: int = 5) -> UnseenTable:
    return UnseenTable("signed", _plain(n, seed, 3, 5, None, _signed_metrics), None)


def _constant_expert_metrics(rng: np.random.Generator, expert: np.ndarray) -> dict[str, np.ndarray]:
    e = expert.astype(float)
    return {
        "clamp_setting": np.where(expert, 3, rng.integers(1, 6, len(expert))).astype(int),
        "speed_mm_s": np.clip(rng.normal(20 + 8 * e, 5), 1, 80).round(1),
        "force_N": np.clip(rng.normal(0.6 - 0.2 * e, 0.12), 0.01, 2).round(3),
    }


def constant_expert(n: int = 1200, seed: int = 6) -> UnseenTable:
    return UnseenTable("constexpert", _plain(n, seed, 3, 5, None, _constant_expert_metrics), None)


ALL = {f.__name__: f for f in (wide, three, no_schema, imbalanced, signed, constant_expert)}


def write(table: UnseenTable, folder: Path) -> tuple[Path, Path]:
    """``folder/<name>.csv`` (+ its schema) and ``folder/<name>_session.csv``; returns (training, session) paths."""
    folder.mkdir(parents=True, exist_ok=True)
    train = folder / f"{table.name}.csv"
    table.frame.to_csv(train, index=False)
    if table.schema is not None:
        (folder / f"{table.name}.schema.json").write_text(json.dumps(table.schema, indent=2), encoding="utf-8")
    session = folder / f"{table.name}_session.csv"
    table.session().to_csv(session, index=False)
    return train, session


if __name__ == "__main__":  # write every table to a folder, for trying the command line by hand
    import sys

    out = Path(sys.argv[1] if len(sys.argv) > 1 else "unseen")
    for build in ALL.values():
        print(*write(build(), out))
