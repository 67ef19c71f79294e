"""Feedback methods, chosen by name from one explicit registry."""

from __future__ import annotations

from typing import Any

from nnfb.errors import InputError
from nnfb.methods.base import FeedbackMethod, SearchOutput
from nnfb.methods.exhaustive import Exhaustive
from nnfb.methods.ilp import ILP
from nnfb.methods.nnfb import NNFB, NNFBPaper
from nnfb.methods.ri import RandomIterative
from nnfb.methods.rr import RandomRandom
from nnfb.methods.sv import SplitVoting
from nnfb.text import names_text, quote

METHODS: dict[str, type[FeedbackMethod]] = {
    NNFB.name: NNFB,
    NNFBPaper.name: NNFBPaper,
    Exhaustive.name: Exhaustive,
    RandomRandom.name: RandomRandom,
    RandomIterative.name: RandomIterative,
    SplitVoting.name: SplitVoting,
    ILP.name: ILP,
}
# What ``--method all`` runs: the paper's comparison (the exhaustive yardstick is asked for by name).
PAPER_METHODS: tuple[str, ...] = tuple(m for m in ("nnfb", "rr", "ri", "sv", "ilp") if m in METHODS)
# What the evaluation protocol runs by default: the comparison plus NNFB exactly as published, for its own row.
PROTOCOL_METHODS: tuple[str, ...] = ("nnfb", "nnfb-paper", "rr", "ri", "sv", "ilp")


def get_method(name: str, **params: Any) -> FeedbackMethod:
    """A method instance by registry name, e.g. ``get_method("nnfb", lam=0.1)``."""
    try:
        cls = METHODS[name]
    except KeyError:
        raise InputError(
            f"Unknown method {quote(name)}; available: {names_text([*sorted(METHODS), 'all'], last='or')}."
        ) from None
    try:
        return cls(**params)
    except TypeError as err:
        raise InputError(f"Method {quote(name)}: {err}.") from err


def expand_method_names(names: str | list[str] | tuple[str, ...]) -> tuple[str, ...]:
    """``"all"`` → the paper's methods; a comma-separated string or list → validated names, in order."""
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",") if n.strip()]
    out: list[str] = []
    for name in names:
        for expanded in PAPER_METHODS if name == "all" else (name,):
            if expanded not in METHODS:
                raise InputError(
                    f"Unknown method {quote(expanded)}; available: {names_text([*sorted(METHODS), 'all'], last='or')}."
                )
            if expanded not in out:
                out.append(expanded)
    if not out:
        raise InputError("No method given; choose from " + ", ".join(sorted(METHODS)) + " or 'all'.")
    return tuple(out)


__all__ = [
    "METHODS",
    "PAPER_METHODS",
    "PROTOCOL_METHODS",
    "FeedbackMethod",
    "SearchOutput",
    "expand_method_names",
    "get_method",
]
