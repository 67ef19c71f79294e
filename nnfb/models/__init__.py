"""Models that rate a stroke's expert probability H(x) on scaled features.

:mod:`nnfb.models.network` (the trained network in numpy: what a bundle loads and NNFB searches on),
:mod:`nnfb.models.mlp` (its trainer, torch) and :mod:`nnfb.models.forest` (the baselines' forest, numpy) are
imported on first use, so that loading and rating a model never pays for torch.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__all__ = ["ExpertNetwork", "RandomForestModel", "TrainedNetwork"]
_EXPORTS = {
    "ExpertNetwork": "nnfb.models.mlp",
    "RandomForestModel": "nnfb.models.forest",
    "TrainedNetwork": "nnfb.models.network",
}


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'nnfb.models' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)


if TYPE_CHECKING:
    from nnfb.models.forest import RandomForestModel
    from nnfb.models.mlp import ExpertNetwork
    from nnfb.models.network import TrainedNetwork
