"""The trained network for inference, in numpy only: what a saved bundle loads and what NNFB searches on.

:class:`TrainedNetwork` holds the weights of the paper's two-layer ReLU network (``W1`` (H, m), ``b1`` (H,),
``W2`` (2, H), ``b2`` (2,), float64), its calibration temperature and the hyper-parameters it was trained with.
It rates strokes, gives NNFB its input gradients and fast single-change margins, and never imports torch:
:class:`nnfb.models.mlp.ExpertNetwork` trains with torch and hands its weights to this class, so a trained
network and the same network loaded from ``nn.npz`` compute with the same arrays and give the same numbers.

The helpers at the end (the validation split and the temperature fit) are numpy too: the trainer uses them, and
``convert-model`` reproduces a format-1 network's split with them without training anything.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from nnfb.data import EXPERT as EXPERT_CLASS  # the one definition of "expert = 1"
from nnfb.errors import InputError
from nnfb.models.base import check_strokes
from nnfb.models.npz import ArrayFileError, npz_bytes, read_npz
from nnfb.params import HasParams, check_param

# Beyond this the network stops being "small": NNFB's single-change screening holds (256 × m × H) floats per
# candidate value, and a 24 GB allocation is not an error message. The paper used 250 and 120.
MAX_HIDDEN_SIZE = 4096
MAX_EPOCHS = 10_000
MAX_SEED = 2**63 - 1
WEIGHT_NAMES = ("W1", "b1", "W2", "b2")
ROWS_PER_BLOCK = 512  # strokes rated per matrix product (see TrainedNetwork.decision_margin)


@dataclass(kw_only=True, eq=False)
class NetworkParams(HasParams):
    """The network's training hyper-parameters and their limits (torch-free, so a loaded bundle's record of them
    is checked without the trainer; :class:`nnfb.models.mlp.ExpertNetwork` is this plus ``fit``).

    ``weight_decay`` = 1e-4 was chosen by the documented procedure of benchmarks/tune_advice.py (tuning folds
    only; BENCHMARKS.md, "Advice quality"): of 1e-5, 1e-4, 1e-3 and 3e-3 it gave the advice that other models
    trained on the same data agree with most, over both sample procedures. Less regularised networks extrapolate
    steeply along one metric; more regularised ones become nearly linear, and forests disagree with them.
    """

    hidden_size: int = 120
    max_epochs: int = 60
    batch_size: int = 256
    learning_rate: float = 3e-3
    weight_decay: float = 1e-4
    validation_fraction: float = 0.15
    patience: int = 6
    random_state: int = 0

    def validate_params(self) -> None:
        super().validate_params()
        p: Mapping[str, Any] = self.params  # typed per field by HasParams; the checks below read them as such
        check_param(
            1 <= p["hidden_size"] <= MAX_HIDDEN_SIZE,
            "hidden_size",
            f"between 1 and {MAX_HIDDEN_SIZE}",
            p["hidden_size"],
        )
        check_param(1 <= p["max_epochs"] <= MAX_EPOCHS, "max_epochs", f"between 1 and {MAX_EPOCHS}", p["max_epochs"])
        check_param(1 <= p["batch_size"] <= 1_000_000, "batch_size", "between 1 and 1,000,000", p["batch_size"])
        check_param(0 < p["learning_rate"] <= 10, "learning_rate", "in (0, 10]", p["learning_rate"])
        check_param(0 <= p["weight_decay"] <= 10, "weight_decay", "in [0, 10]", p["weight_decay"])
        check_param(
            0 <= p["validation_fraction"] <= 0.9, "validation_fraction", "in [0, 0.9]", p["validation_fraction"]
        )
        check_param(1 <= p["patience"] <= MAX_EPOCHS, "patience", f"between 1 and {MAX_EPOCHS}", p["patience"])
        check_param(
            0 <= p["random_state"] <= MAX_SEED, "random_state", "a whole number from 0 to 2**63 - 1", p["random_state"]
        )


@dataclass(frozen=True, eq=False)
class TrainedNetwork:
    """A trained expert-vs-novice network: ``H(x) = σ(margin(x) / temperature)`` on scaled strokes ``x``.

    ``params`` are the hyper-parameters it was trained with (what ``get_params`` reports, for records),
    ``n_epochs`` the epochs it trained for and ``validation`` what its held-out split said when it was trained
    (``None`` when unknown). Construction checks the shapes and that every weight is a finite number.
    """

    W1: np.ndarray
    b1: np.ndarray
    W2: np.ndarray
    b2: np.ndarray
    temperature: float = 1.0
    params: Mapping[str, Any] = field(default_factory=dict)
    n_epochs: int | None = None
    validation: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        arrays = {}
        for name in WEIGHT_NAMES:
            array = np.array(getattr(self, name), dtype=np.float64)  # a private, read-only copy
            array.flags.writeable = False
            arrays[name] = array
            object.__setattr__(self, name, array)
        W1, b1, W2, b2 = (arrays[n] for n in WEIGHT_NAMES)
        if W1.ndim != 2 or W1.shape[0] < 1 or W1.shape[1] < 1:
            raise InputError(f"the network's W1 must have shape (hidden, features), got {W1.shape}.")
        hidden = W1.shape[0]
        for name, array, shape in (("b1", b1, (hidden,)), ("W2", W2, (2, hidden)), ("b2", b2, (2,))):
            if array.shape != shape:
                raise InputError(f"the network's {name} has shape {array.shape}; W1 {W1.shape} needs {shape}.")
        if not all(np.isfinite(a).all() for a in arrays.values()):
            raise InputError("the network's weights hold NaN or infinite values.")
        temperature = float(self.temperature)
        if not (np.isfinite(temperature) and temperature > 0):
            raise InputError(f"the network's calibration temperature must be a positive number, got {temperature!r}.")
        object.__setattr__(self, "temperature", temperature)
        object.__setattr__(self, "params", dict(self.params))

    # -- what callers read -------------------------------------------------------------------------------------
    @property
    def n_features_in_(self) -> int:
        return int(self.W1.shape[1])

    @property
    def hidden_size(self) -> int:
        return int(self.W1.shape[0])

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The hyper-parameters the network was trained with (``deep`` accepted for scikit-learn's contract)."""
        return dict(self.params)

    def arrays(self) -> dict[str, np.ndarray]:
        """The weights by name (what ``nn.npz`` holds)."""
        return {name: getattr(self, name) for name in WEIGHT_NAMES}

    # -- inference (the maths of the paper's network) ---------------------------------------------------------
    @cached_property
    def _float32(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return tuple(a.astype(np.float32) for a in (self.W1, self.b1, self.W2, self.b2))  # type: ignore[return-value]

    def _weights(self, dtype: type = np.float64) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        # float64 by default keeps comparisons stable; float32 is for bulk screening.
        if np.dtype(dtype) == np.float32:
            return self._float32
        if np.dtype(dtype) != np.float64:
            raise InputError(f"dtype must be float32 or float64, got {np.dtype(dtype)}.")
        return self.W1, self.b1, self.W2, self.b2

    def _check_X(self, X: np.ndarray) -> np.ndarray:
        return check_strokes(X, self.n_features_in_)

    def decision_margin(self, X: np.ndarray, dtype: type = np.float64) -> np.ndarray:
        """logit(expert) − logit(novice), shape (n,); ``dtype=np.float32`` halves the cost of big batches."""
        W1, b1, W2, b2 = self._weights(dtype)
        X = self._check_X(X).astype(dtype, copy=False)
        # Only the difference of the two logits matters: one matrix-vector product instead of two columns.
        w = W2[EXPERT_CLASS] - W2[1 - EXPERT_CLASS]
        bias = b2[EXPERT_CLASS] - b2[1 - EXPERT_CLASS]
        out = np.empty(len(X), dtype=np.float64)
        # Blocks of rows: a block this size stays in cache and on one BLAS thread (30,000 strokes at once cost 5×
        # the CPU on the shared 2-core machine). A short tail joins the block before it: BLAS may round a very
        # small product's last digit differently, and every block then has at least half the size.
        edges = list(range(0, len(X), ROWS_PER_BLOCK)) + [len(X)]
        if len(edges) > 2 and edges[-1] - edges[-2] < ROWS_PER_BLOCK // 2:
            del edges[-2]
        for start, stop in zip(edges[:-1], edges[1:], strict=True):
            hidden = X[start:stop] @ W1.T
            hidden += b1
            np.maximum(hidden, 0.0, out=hidden)
            out[start:stop] = hidden @ w + bias
        return out

    def expert_probability(self, X: np.ndarray) -> np.ndarray:
        """H(x): the calibrated probability of the expert class, shape (n,)."""
        margin = self.decision_margin(X) / self.temperature
        return 0.5 * (1.0 + np.tanh(0.5 * margin))  # the logistic function, overflow-free

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        p_expert = self.expert_probability(X)
        out = np.empty((len(p_expert), 2))
        out[:, EXPERT_CLASS], out[:, 1 - EXPERT_CLASS] = p_expert, 1.0 - p_expert
        return out

    def expert_loss_and_gradient(self, X: np.ndarray, dtype: type = np.float64) -> tuple[np.ndarray, np.ndarray]:
        """Cross-entropy towards the expert class per stroke (n,) and its gradient with respect to X (n, m)."""
        W1, b1, W2, b2 = self._weights(dtype)
        X = self._check_X(X).astype(dtype, copy=False)
        pre = X @ W1.T
        pre += b1
        w = W2[EXPERT_CLASS] - W2[1 - EXPERT_CLASS]
        margin = np.maximum(pre, 0.0) @ w + (b2[EXPERT_CLASS] - b2[1 - EXPERT_CLASS])
        loss = np.logaddexp(0.0, -margin)  # −log σ(margin)
        # d loss / d margin = σ(margin) − 1; back through the margin's weights and the ReLU.
        d_margin = 0.5 * (1.0 + np.tanh(0.5 * margin)) - 1.0
        d_hidden = (pre > 0) * (d_margin[:, None] * w[None, :])
        return loss.astype(np.float64), (d_hidden @ W1).astype(np.float64)

    def single_change_margins(self, x0: np.ndarray, values: np.ndarray, chunk: int = 256) -> np.ndarray:
        """Margins of ``x0`` with feature j alone set to ``values[k, i, j]``: shape (K, n, m), float32 arithmetic.

        A one-feature change moves the hidden pre-activation along one column of W1, so each candidate costs H
        multiply-adds instead of m·H: the bulk of NNFB's post-selection for C = 1.
        """
        W1, b1, W2, b2 = self._weights(np.float32)
        w = W2[EXPERT_CLASS] - W2[1 - EXPERT_CLASS]
        bias = b2[EXPERT_CLASS] - b2[1 - EXPERT_CLASS]
        x0 = self._check_X(x0).astype(np.float32)
        values = np.asarray(values, dtype=np.float32)
        out = np.empty(values.shape, dtype=np.float32)
        for start in range(0, len(x0), chunk):
            rows = slice(start, start + chunk)
            base = x0[rows] @ W1.T + b1  # (r, H)
            delta = values[:, rows, :] - x0[None, rows, :]  # (K, r, m)
            pre = delta[..., None] * W1.T[None, None, :, :]  # (K, r, m, H), one temporary only
            pre += base[None, :, None, :]
            np.maximum(pre, 0.0, out=pre)
            out[:, rows, :] = pre @ w + bias
        return out.astype(np.float64)

    def advice_network(self) -> Any:
        """The numpy view :mod:`nnfb.advice` rates candidates with (weights, logit difference, temperature)."""
        from nnfb.advice import Network

        W1, b1, W2, b2 = self._weights(np.float64)
        return Network(
            W1,
            b1,
            W2[EXPERT_CLASS] - W2[1 - EXPERT_CLASS],
            float(b2[EXPERT_CLASS] - b2[1 - EXPERT_CLASS]),
            self.temperature,
        )

    # -- the weights as a file (nn.npz) -----------------------------------------------------------------------
    def to_npz(self) -> bytes:
        """``nn.npz``: the four float64 weight arrays, byte-identical for identical weights."""
        return npz_bytes(self.arrays())

    @classmethod
    def from_npz(cls, data: bytes, **fields: Any) -> TrainedNetwork:
        """The network whose weights ``data`` (an ``nn.npz``) holds; ``fields`` are the other constructor fields.
        Raises :class:`nnfb.models.npz.ArrayFileError` for anything but the four float64 arrays."""
        arrays = read_npz(data, WEIGHT_NAMES, kinds="f")
        for name, array in arrays.items():
            if array.dtype != np.float64:
                raise ArrayFileError(f"array {name!r} has dtype {array.dtype}, not float64")
        return cls(arrays["W1"], arrays["b1"], arrays["W2"], arrays["b2"], **fields)


# -- training helpers shared by the trainer and convert-model (numpy only) ---------------------------------------


def validation_split(
    y: np.ndarray, groups: np.ndarray | None, fraction: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(validation rows, training rows, held-out participants) of a seeded split — whole participants when
    ``groups`` (participant ids) allows it: at least one of each class held out, and only if each class keeps two
    or more for training; else a random ``fraction`` of the strokes (none below 50 strokes)."""
    if groups is not None:
        groups = np.asarray(groups, dtype=object)
        held: list[str] = []
        for label in (EXPERT_CLASS, 1 - EXPERT_CLASS):
            members = sorted({str(g) for g in groups[y == label] if g is not None})
            if len(members) < 3:
                held = []
                break
            k = min(len(members) - 2, max(1, int(round(fraction * len(members)))))
            held += [str(g) for g in rng.choice(members, size=k, replace=False)]
        if held:
            mask = np.isin(groups.astype(str), held)
            return np.flatnonzero(mask), np.flatnonzero(~mask), sorted(held)
    order = rng.permutation(len(y))
    n_val = int(round(len(y) * fraction)) if len(y) >= 50 else 0
    return order[:n_val], order[n_val:], []


def fit_temperature(margin: np.ndarray, y: np.ndarray) -> float:
    """The temperature T > 0 minimising the log-loss of σ(margin / T) on labels ``y`` (temperature scaling).

    A log-spaced grid over [0.05, 20] then a finer one around its best point: smooth and 1-D, so this is exact
    to well under 1 % without an optimiser; a validation set of one class only gives T = 1.
    """
    margin = np.asarray(margin, dtype=np.float64)
    sign = np.where(np.asarray(y) == EXPERT_CLASS, 1.0, -1.0)
    if len(np.unique(sign)) < 2:
        return 1.0

    def loss(T: np.ndarray) -> np.ndarray:
        return np.logaddexp(0.0, -(sign[None, :] * margin[None, :]) / T[:, None]).mean(axis=1)

    grid = np.geomspace(0.05, 20.0, 121)
    best = grid[int(np.argmin(loss(grid)))]
    fine = np.geomspace(best / 1.06, best * 1.06, 61)
    return float(fine[int(np.argmin(loss(fine)))])


def held_out_summary(margin: np.ndarray, y: np.ndarray, participants: list[str]) -> dict[str, Any]:
    """What a held-out split says of a network whose margins on it are ``margin``: the temperature fitted on it,
    the accuracy, its size and the participants held out (``accuracy`` None and T = 1 for an empty split)."""
    margin = np.asarray(margin, dtype=np.float64)
    if len(margin) == 0:
        return {"accuracy": None, "n_strokes": 0, "participants": list(participants), "temperature": 1.0}
    return {
        "accuracy": float(np.mean((margin >= 0) == (np.asarray(y) == EXPERT_CLASS))),
        "n_strokes": int(len(margin)),
        "participants": list(participants),
        "temperature": fit_temperature(margin, y),
    }


__all__ = [
    "MAX_EPOCHS",
    "MAX_HIDDEN_SIZE",
    "MAX_SEED",
    "NetworkParams",
    "TrainedNetwork",
    "fit_temperature",
    "held_out_summary",
    "validation_split",
]
