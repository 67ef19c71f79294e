"""Stroke tables unlike the sample data, made from a seed: what an educator with their own simulator uploads.

Other metric names and units (a column name's suffix gives the unit when there is no schema), 3 or 8 metrics, an
integer count, a ``magnification`` to freeze, imbalanced classes, few participants, a session file with its
columns in another order or with an extra column, a session of expert-like strokes only, a Windows-1252 file with
accented participant names. ``python -m tests.app.unseen FOLDER`` writes every table to ``FOLDER``.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd


@dataclass(frozen=True)
class Metric:
    """A metric drawn from a normal distribution: experts at ``expert`` ± ``spread``, novices at ``novice``."""

    name: str
    expert: float
    novice: float
    spread: float
    lower: float = 0.0
    integer: bool = False
    levels: tuple[float, ...] = ()  # a setting chosen per stroke (magnification): experts favour the last ones


SIX = (
    Metric("path_length_cm", 1.2, 2.6, 0.5, lower=0.05),
    Metric("jerk_m_s3", 40.0, 140.0, 30.0),
    Metric("idle_time_s", 0.3, 1.4, 0.35),
    Metric("tool_tilt_deg", 12.0, 31.0, 7.0),
    Metric("n_corrections", 1.0, 4.0, 1.2, integer=True),
    Metric("magnification", 0.0, 0.0, 0.0, levels=(6.0, 10.0, 16.0)),
)
THREE = (
    Metric("path_length_cm", 1.2, 2.6, 0.5, lower=0.05),
    Metric("idle_time_s", 0.3, 1.4, 0.35),
    Metric("tool_tilt_deg", 12.0, 31.0, 7.0),
)
EIGHT = (
    *SIX[:5],
    Metric("mean_irrigation_flow_rate_ml_min", 18.0, 9.0, 4.0),
    Metric("bone_removal_volume_mm3", 3.0, 1.2, 0.8),
    Metric("suction_contact_fraction", 0.7, 0.4, 0.12),
)

# Other scales: micrometres in the tens of thousands, metres in the ten-thousandths.
SCALES = (
    Metric("tip_travel_um", 15000.0, 32000.0, 5000.0),
    Metric("tremor_amplitude_m", 0.00004, 0.00011, 0.00002),
    Metric("idle_time_s", 0.3, 1.4, 0.35),
)


def strokes(
    metrics: tuple[Metric, ...],
    participants: dict[str, str],
    sessions: int = 2,
    per_session: int = 120,
    seed: int = 0,
    novice_share_of_novices: float = 0.7,
) -> pd.DataFrame:
    """``participants`` (id → "expert" or "novice") each with ``sessions`` sessions of ``per_session`` strokes; a
    novice's strokes are novice-like with probability ``novice_share_of_novices`` (labels are the participant's)."""
    rng = np.random.default_rng(seed)
    rows = []
    for participant, label in participants.items():
        for s in range(1, sessions + 1):
            t = 0.0
            for k in range(1, per_session + 1):
                novice_like = label == "novice" and rng.random() < novice_share_of_novices
                t += rng.uniform(0.3, 1.5)
                row: dict[str, object] = {
                    "participant": participant,
                    "session": f"{participant}-S{s}",
                    "stroke": k,
                    "time": round(t, 3),
                    "label": label,
                }
                for m in metrics:
                    if m.levels:
                        weights = np.arange(1, len(m.levels) + 1, dtype=float)
                        weights = weights[::-1] if novice_like else weights
                        row[m.name] = float(rng.choice(m.levels, p=weights / weights.sum()))
                        continue
                    centre = m.novice if novice_like else m.expert
                    value = max(m.lower, rng.normal(centre, m.spread))
                    row[m.name] = int(round(value)) if m.integer else float(f"{value:.4g}")
                rows.append(row)
    return pd.DataFrame(rows)


def cohort(experts: int = 5, novices: int = 5) -> dict[str, str]:
    out = {f"E{i:02d}": "expert" for i in range(1, experts + 1)}
    out.update({f"N{i:02d}": "novice" for i in range(1, novices + 1)})
    return out


def csv(frame: pd.DataFrame, encoding: str = "utf-8") -> bytes:
    return frame.to_csv(index=False).encode(encoding)


# -- the tables ------------------------------------------------------------------------------------------------


def training_six(seed: int = 0) -> pd.DataFrame:
    """Ten participants (5 expert, 5 novice), 6 metrics with other names and units, an integer count and a
    magnification."""
    return strokes(SIX, cohort(), seed=seed)


def training_three(seed: int = 1) -> pd.DataFrame:
    return strokes(THREE, cohort(), seed=seed)


def training_eight(seed: int = 2) -> pd.DataFrame:
    return strokes(EIGHT, cohort(), seed=seed)


def training_scales(seed: int = 4) -> pd.DataFrame:
    return strokes(SCALES, cohort(), seed=seed)


def training_imbalanced(seed: int = 3) -> pd.DataFrame:
    """Few participants (2 experts, 4 novices) and few expert strokes (about 1 in 8)."""
    return strokes(SIX, cohort(2, 4), sessions=2, per_session=60, seed=seed).pipe(
        lambda f: pd.concat([f[f.label == "novice"], f[f.label == "expert"].iloc[::3]], ignore_index=True)
    )


def session_for(metrics: tuple[Metric, ...], participant: str = "T01", seed: int = 10, **kwargs) -> pd.DataFrame:
    """One trainee's session (no label column: a session to review)."""
    frame = strokes(metrics, {participant: "novice"}, sessions=1, per_session=80, seed=seed, **kwargs)
    return frame.drop(columns=["label"])


def session_reordered(seed: int = 11) -> pd.DataFrame:
    """A session with its columns in another order and an extra column the model does not know."""
    frame = session_for(SIX, seed=seed)
    frame["operator_note"] = np.where(np.arange(len(frame)) % 7 == 0, "re-positioned", "")
    return frame[list(reversed(frame.columns))]


def session_all_expert(seed: int = 12) -> pd.DataFrame:
    """A session whose every stroke is expert-like."""
    return session_for(SIX, participant="T02", seed=seed, novice_share_of_novices=0.0)


def session_accented(seed: int = 13) -> bytes:
    """A session file in Windows-1252 with accented participant names (and session names)."""
    frame = session_for(SIX, participant="T03", seed=seed)
    frame["participant"] = "Zoë Müller-Çelik"
    frame["session"] = "Séance 1 – Zoë"
    return csv(frame, encoding="cp1252")


TABLES = {
    "train_six.csv": lambda: csv(training_six()),
    "train_three.csv": lambda: csv(training_three()),
    "train_eight.csv": lambda: csv(training_eight()),
    "train_imbalanced.csv": lambda: csv(training_imbalanced()),
    "train_scales.csv": lambda: csv(training_scales()),
    "session_scales.csv": lambda: csv(session_for(SCALES, seed=16)),
    "session_six.csv": lambda: csv(session_for(SIX)),
    "session_three.csv": lambda: csv(session_for(THREE, seed=14)),
    "session_eight.csv": lambda: csv(session_for(EIGHT, seed=15)),
    "session_reordered.csv": lambda: csv(session_reordered()),
    "session_all_expert.csv": lambda: csv(session_all_expert()),
    "session_accented_cp1252.csv": session_accented,
}


def write_all(folder: Path) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for name, make in TABLES.items():
        path = folder / name
        path.write_bytes(make())
        out.append(path)
    return out


if __name__ == "__main__":
    for written in write_all(Path(sys.argv[1] if len(sys.argv) > 1 else "unseen_data")):
        print(written)
