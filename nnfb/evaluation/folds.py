"""Choosing the folds: who the participants and novices are, which novices are held out, each fold's seed."""

from __future__ import annotations

import hashlib

import numpy as np
import pandas as pd

from nnfb.data import NOVICE, StrokeTable
from nnfb.errors import InputError
from nnfb.params import check_param
from nnfb.text import count_text, quote

MAJORITY = 0.5  # "most of" a participant's strokes (not the model threshold nnfb.results.NOVICE_THRESHOLD)


def participants_of(table: StrokeTable) -> np.ndarray:
    """The ``participant`` column as strings; :class:`InputError` if the table has none."""
    if "participant" not in table.frame.columns:
        raise InputError(
            f"{quote(table.name)} has no 'participant' column; leave-one-novice-out needs to know who made each "
            "stroke. Add a participant id column."
        )
    return table.frame["participant"].astype(str).to_numpy()


def novice_participants(table: StrokeTable) -> tuple[str, ...]:
    """Participants (sorted) most of whose strokes are labelled novice."""
    if table.labels is None:
        raise InputError(f"{quote(table.name)}: column 'label' is missing; the protocol needs expert/novice labels.")
    frame = pd.DataFrame({"participant": participants_of(table), "novice": table.labels == NOVICE})
    share = frame.groupby("participant")["novice"].mean()
    return tuple(sorted(share.index[share > MAJORITY]))


def choose_test_novices(table: StrokeTable, n: int, random_state: int = 0) -> tuple[str, ...]:
    """``n`` novices drawn without replacement with a generator seeded by ``random_state`` (sorted order)."""
    check_param(n >= 1, "test_novices", "at least 1", n)
    novices = novice_participants(table)
    if len(novices) < 2:
        raise InputError(
            f"{quote(table.name)} has {count_text(len(novices), 'novice participant')} (most of whose strokes are labelled "
            "novice); leave-one-novice-out needs at least 2, one to hold out and one to train on."
        )
    if len(novices) <= n:
        raise InputError(
            f"{quote(table.name)} has {count_text(len(novices), 'novice participant')}, but {count_text(n, 'test novice')} "
            f"{'was' if n == 1 else 'were'} asked for "
            f"and at least one novice must stay in training; ask for at most {len(novices) - 1} test novices."
        )
    rng = np.random.default_rng(random_state)
    picked = rng.choice(len(novices), size=n, replace=False)
    return tuple(sorted(novices[i] for i in picked))


def fold_seed(random_state: int, novice: str) -> int:
    """The seed of one fold: a function of the run's seed and the novice's id only (not of the other folds)."""
    digest = hashlib.sha256(f"{int(random_state)}:{novice}".encode()).digest()
    return int.from_bytes(digest[:4], "little") & 0x7FFFFFFF


__all__ = ["MAJORITY", "choose_test_novices", "fold_seed", "novice_participants", "participants_of"]
