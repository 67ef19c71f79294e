"""The paper's network trained in torch: a two-layer MLP (one ReLU hidden layer) with cross-entropy.

Follows the scikit-learn estimator contract: the constructor stores hyper-parameters, ``fit`` learns and returns
``self``. Training is reproducible for a given ``random_state`` without touching torch's global RNG.

Torch is needed to train only. ``fit`` hands the trained weights to :class:`nnfb.models.network.TrainedNetwork`
(``network_``), which every prediction below delegates to and which a model bundle saves and loads in numpy.
"""

from __future__ import annotations

import contextlib
import copy
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from nnfb.errors import InputError, NotFittedError
from nnfb.models.base import check_training_data
from nnfb.models.network import NetworkParams, TrainedNetwork, held_out_summary, validation_split


@dataclass(kw_only=True, eq=False)
class ExpertNetwork(NetworkParams):
    """Two-layer ReLU network for expert (1) vs novice (0) on scaled features (hyper-parameters and their limits:
    :class:`~nnfb.models.network.NetworkParams`).

    Training holds out a seeded validation split (:func:`~nnfb.models.network.validation_split`): whole
    participants when ``fit`` is given their ids, else random strokes. The split decides early stopping (the best
    epoch by validation loss), the temperature that calibrates the confidence (H = σ(margin / T), fitted by
    validation log-loss; it never changes which side of 0.5 a stroke is on) and the held-out accuracy reported to
    users. ``fit`` learns ``network_`` (the numpy network: weights, temperature, validation summary), ``module_``
    (the torch module, for autograd), ``n_epochs_``, ``best_epoch_`` (the epoch whose weights were kept; without a
    validation split, the last), ``validation_loss_`` and ``n_features_in_``.
    """

    def fit(
        self,
        X: np.ndarray,
        y: np.ndarray,
        groups: np.ndarray | None = None,
        progress: Callable[[int, int], None] | None = None,
    ) -> ExpertNetwork:
        """Train on scaled strokes ``X`` with labels ``y``; ``groups`` (participant ids) make the validation split
        hold out whole participants, so the held-out accuracy is that of trainees the network never saw."""
        self.validate_params()
        X, y = check_training_data(X, y, np.float32)
        if groups is not None and len(groups) != len(y):
            raise InputError(f"groups has {len(groups)} entries for {len(y)} strokes.")
        with torch_threads(1):
            return self._fit(X, y, groups, progress)

    def _fit(
        self, X: np.ndarray, y: np.ndarray, groups: np.ndarray | None, progress: Callable[[int, int], None] | None
    ) -> ExpertNetwork:
        rng = np.random.default_rng(self.random_state)
        val_idx, train_idx, held = validation_split(y, groups, self.validation_fraction, rng)
        n_val = len(val_idx)
        generator = torch.Generator().manual_seed(int(rng.integers(2**31)))
        module = build_module(X.shape[1], self.hidden_size, generator)
        optimiser = Adam(module.parameters(), lr=self.learning_rate, weight_decay=self.weight_decay)
        X_train, y_train = torch.from_numpy(X[train_idx]), torch.from_numpy(y[train_idx])
        X_val, y_val = torch.from_numpy(X[val_idx]), torch.from_numpy(y[val_idx])
        best_loss, best_state, stale = np.inf, copy.deepcopy(module.state_dict()), 0
        self.n_epochs_ = self.best_epoch_ = 0
        for _epoch in range(self.max_epochs):
            self._train_epoch(module, optimiser, X_train, y_train, generator)
            self.n_epochs_ += 1
            if progress is not None:  # epochs done of at most max_epochs (early stopping may end sooner)
                progress(self.n_epochs_, self.max_epochs)
            if n_val == 0:
                best_state, self.best_epoch_ = copy.deepcopy(module.state_dict()), self.n_epochs_
                continue
            module.eval()
            with torch.no_grad():
                val_loss = float(nn.functional.cross_entropy(module(X_val), y_val))
            if val_loss < best_loss - 1e-5:
                best_loss, best_state, stale = val_loss, copy.deepcopy(module.state_dict()), 0
                self.best_epoch_ = self.n_epochs_
            else:
                stale += 1
                if stale >= self.patience:
                    break
        module.load_state_dict(best_state)
        module.eval()
        for parameter in module.parameters():
            parameter.requires_grad_(False)
        W1, b1, W2, b2 = weights_of(module)
        # The held-out margins are those of the numpy network on the float32 strokes training saw.
        untempered = TrainedNetwork(W1, b1, W2, b2, params=self.get_params(), n_epochs=self.n_epochs_)
        summary = held_out_summary(untempered.decision_margin(X[val_idx]), y[val_idx], held)
        self.network_ = TrainedNetwork(
            W1,
            b1,
            W2,
            b2,
            temperature=summary["temperature"],
            params=self.get_params(),
            n_epochs=self.n_epochs_,
            validation=summary,
        )
        self.module_ = module
        self.n_features_in_ = X.shape[1]
        self.validation_loss_ = float(best_loss) if n_val else None
        return self

    def _train_epoch(
        self, module: nn.Module, optimiser: Adam, X: torch.Tensor, y: torch.Tensor, generator: torch.Generator
    ) -> None:
        """One pass over ``(X, y)`` in batches of ``batch_size``, shuffled by ``generator`` (a research variant may
        change a batch's loss: :meth:`_batch_loss`; ``benchmarks/tune_network.py`` does)."""
        module.train()
        permutation = torch.randperm(len(X), generator=generator)
        for start in range(0, len(X), self.batch_size):
            batch = permutation[start : start + self.batch_size]
            optimiser.zero_grad()
            self._batch_loss(module, X[batch], y[batch]).backward()
            optimiser.step()

    def _batch_loss(self, module: nn.Module, X: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """The training loss of one batch: the cross-entropy of the module's logits."""
        return nn.functional.cross_entropy(module(X), y)

    # -- prediction: the trained weights, in numpy (nnfb.models.network) ------------------------------------
    def _network(self) -> TrainedNetwork:
        if not hasattr(self, "network_"):
            raise NotFittedError("This ExpertNetwork is not fitted yet; call fit(X, y) or load a model bundle.")
        return self.network_

    def logits(self, X: torch.Tensor) -> torch.Tensor:
        """Differentiable torch logits of the trained module (for callers that want autograd)."""
        self._network()
        return self.module_(X)

    @property
    def temperature(self) -> float:
        """The calibration temperature (H = σ(margin / T))."""
        return self._network().temperature

    def decision_margin(self, X: np.ndarray, dtype: type = np.float64) -> np.ndarray:
        return self._network().decision_margin(X, dtype)

    def expert_probability(self, X: np.ndarray) -> np.ndarray:
        return self._network().expert_probability(X)

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        return self._network().predict_proba(X)

    def expert_loss_and_gradient(self, X: np.ndarray, dtype: type = np.float64) -> tuple[np.ndarray, np.ndarray]:
        return self._network().expert_loss_and_gradient(X, dtype)

    def single_change_margins(self, x0: np.ndarray, values: np.ndarray, chunk: int = 256) -> np.ndarray:
        return self._network().single_change_margins(x0, values, chunk)

    def advice_network(self) -> Any:
        return self._network().advice_network()


def module_from_network(network: TrainedNetwork) -> nn.Sequential:
    """A float64 torch module computing ``network``'s logits (for autograd checks of the numpy maths)."""
    module = build_module(network.n_features_in_, network.hidden_size, torch.Generator().manual_seed(0)).double()
    first, second = _layers(module)
    with torch.no_grad():
        for layer, W, b in ((first, network.W1, network.b1), (second, network.W2, network.b2)):
            layer.weight.copy_(torch.from_numpy(np.array(W)))
            layer.bias.copy_(torch.from_numpy(np.array(b)))
    return module.eval()


@contextlib.contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Run a block with ``n`` torch threads, then restore the caller's setting.

    Mini-batches of a few hundred strokes through a net this small are too little work to split: with several
    threads, synchronisation costs more than it saves, and on a busy 2-core machine training became ~8× slower.
    """
    previous = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


class Adam:
    """Adam with L2 weight decay: the update of ``torch.optim.Adam`` on CPU (its single-tensor path), written out.

    Constructing ``torch.optim.Adam`` imports ``torch._dynamo``, 1.3–2.8 s on this project's machines, which every
    first training paid (the dashboard's cold start, ``python -m nnfb train``). The same tensor operations in the
    same order give the same weights bit for bit (``tests/nnfb/models/test_mlp.py`` compares them).
    """

    def __init__(
        self,
        params: Iterable[nn.Parameter],
        lr: float,
        weight_decay: float = 0.0,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-8,
    ) -> None:
        self.params = list(params)
        self.lr, self.weight_decay, self.eps = lr, weight_decay, eps
        self.beta1, self.beta2 = betas
        self.exp_avgs = [torch.zeros_like(p, memory_format=torch.preserve_format) for p in self.params]
        self.exp_avg_sqs = [torch.zeros_like(p, memory_format=torch.preserve_format) for p in self.params]
        self.steps = 0

    def zero_grad(self) -> None:
        for param in self.params:
            param.grad = None

    @torch.no_grad()
    def step(self) -> None:
        self.steps += 1
        step = float(self.steps)  # torch counts steps in a float32 tensor: exact for any count training reaches
        bias_correction1 = 1 - self.beta1**step
        bias_correction2_sqrt = (1 - self.beta2**step) ** 0.5
        step_size = self.lr / bias_correction1
        for param, exp_avg, exp_avg_sq in zip(self.params, self.exp_avgs, self.exp_avg_sqs, strict=True):
            grad = param.grad
            if grad is None:
                continue
            if self.weight_decay != 0:
                grad = grad.add(param, alpha=self.weight_decay)
            exp_avg.lerp_(grad, 1 - self.beta1)
            exp_avg_sq.mul_(self.beta2).addcmul_(grad, grad, value=1 - self.beta2)
            denom = (exp_avg_sq.sqrt() / bias_correction2_sqrt).add_(self.eps)
            param.addcdiv_(exp_avg, denom, value=-step_size)


def build_module(n_features: int, hidden_size: int, generator: torch.Generator) -> nn.Sequential:
    module = nn.Sequential(nn.Linear(n_features, hidden_size), nn.ReLU(), nn.Linear(hidden_size, 2))
    # Initialise from our own generator (PyTorch's default uses the global RNG, which a library must not touch).
    for layer in _layers(module):
        bound = float(1.0 / np.sqrt(layer.in_features))
        with torch.no_grad():
            layer.weight.uniform_(-bound, bound, generator=generator)
            layer.bias.uniform_(-bound, bound, generator=generator)
    return module


def weights_of(module: nn.Module) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``W1, b1, W2, b2`` of a module built by :func:`build_module`, as float64 numpy arrays (a copy)."""
    first, second = _layers(module)
    W1, b1, W2, b2 = (
        t.detach().numpy().astype(np.float64) for t in (first.weight, first.bias, second.weight, second.bias)
    )
    return W1, b1, W2, b2


def _layers(module: nn.Module) -> tuple[nn.Linear, nn.Linear]:
    """The hidden and the output layer of a network built by :func:`build_module`."""
    first, _, second = module.children()
    assert isinstance(first, nn.Linear) and isinstance(second, nn.Linear)
    return first, second
