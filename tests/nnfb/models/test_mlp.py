"""The network's trainer (nnfb.models.mlp): it trains in torch and hands numpy the very weights it learned."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from nnfb.errors import InputError, NotFittedError
from nnfb.models.mlp import ExpertNetwork, module_from_network
from nnfb.models.network import NetworkParams, TrainedNetwork
from tests.processes import fresh_python


def test_analytic_input_gradient_matches_autograd(small_bundle, small_table):
    model = small_bundle.model("nn")
    X = small_bundle.scale(small_table.X[:64])
    loss, grad = model.expert_loss_and_gradient(X)
    x = torch.tensor(X, dtype=torch.float64, requires_grad=True)
    module = module_from_network(model)
    torch_loss = torch.nn.functional.cross_entropy(module(x), torch.ones(64, dtype=torch.long), reduction="none")
    (torch_grad,) = torch.autograd.grad(torch_loss.sum(), x)
    np.testing.assert_allclose(loss, torch_loss.detach().numpy(), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(grad, torch_grad.numpy(), rtol=1e-9, atol=1e-12)


def test_single_change_margins_match_full_evaluation(small_bundle, small_table):
    model = small_bundle.model("nn")
    x0 = small_bundle.scale(small_table.X[:40])
    values = np.random.default_rng(0).random((3, 40, 6))
    fast = model.single_change_margins(x0, values)
    for k in range(3):
        for j in range(6):
            changed = x0.copy()
            changed[:, j] = values[k, :, j]
            np.testing.assert_allclose(fast[k, :, j], model.decision_margin(changed), rtol=1e-4, atol=1e-4)


def test_a_trained_bundle_holds_the_numpy_network_with_its_training_parameters(small_bundle) -> None:
    model = small_bundle.model("nn")
    assert isinstance(model, TrainedNetwork)
    assert model.get_params() == {**NetworkParams().get_params(), "hidden_size": 32, "max_epochs": 40}
    assert model.hidden_size == 32 and model.n_features_in_ == 6 and 1 <= model.n_epochs <= 40
    rebuilt = ExpertNetwork(**model.get_params())
    assert rebuilt.get_params() == model.get_params() and not hasattr(rebuilt, "network_")


@pytest.fixture(scope="module")
def fitted(small_table):
    from nnfb.bundle import participant_groups
    from nnfb.scaling import RangeScaler

    X = RangeScaler.fit(small_table.X, small_table.feature_names).transform(small_table.X)
    net = ExpertNetwork(hidden_size=16, max_epochs=8).fit(X, small_table.labels, participant_groups(small_table))
    return net, X


def test_the_trainer_predicts_with_the_weights_of_its_torch_module(fitted) -> None:
    net, X = fitted
    with torch.no_grad():
        logits = net.logits(torch.from_numpy(X.astype(np.float32))).double().numpy()
    np.testing.assert_allclose(net.decision_margin(X), logits[:, 1] - logits[:, 0], rtol=1e-5, atol=1e-5)
    first = net.module_[0].weight.detach().numpy()
    assert np.array_equal(net.network_.W1, first.astype(np.float64))  # float32 weights, exactly, in float64
    for method in ("decision_margin", "expert_probability", "predict_proba"):
        assert np.array_equal(getattr(net, method)(X), getattr(net.network_, method)(X))
    assert net.temperature == net.network_.temperature == net.network_.validation["temperature"]


def test_the_validation_summary_is_that_of_the_held_out_participants(fitted, small_table) -> None:
    net, _ = fitted
    summary = net.network_.validation
    held = set(summary["participants"])
    ids = np.asarray(small_table.column_or_none("participant"))
    assert held and summary["n_strokes"] == int(np.isin(ids, list(held)).sum())
    assert 0.0 <= summary["accuracy"] <= 1.0


def test_an_unfitted_trainer_says_so() -> None:
    with pytest.raises(NotFittedError, match="not fitted yet"):
        ExpertNetwork().decision_margin(np.zeros((1, 6)))


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"hidden_size": -3}, r"hidden_size must be between 1 and 4096, got -3"),
        ({"hidden_size": 100_000_000}, r"hidden_size must be between 1 and 4096, got 100000000"),
        ({"learning_rate": float("nan")}, r"learning_rate must be in \(0, 10\], got nan"),
        ({"validation_fraction": 1.5}, r"validation_fraction must be in \[0, 0.9\]"),
        ({"random_state": -5}, r"random_state must be a whole number from 0 to 2\*\*63 - 1, got -5"),
        ({"max_epochs": 10**9}, r"max_epochs must be between 1 and 10000"),
    ],
)
def test_bad_hyper_parameters_are_refused_before_training(params, message) -> None:
    X = np.random.default_rng(0).random((40, 3))
    y = np.repeat([0, 1], 20)
    with pytest.raises(InputError, match=message):
        ExpertNetwork(**params).fit(X, y)


@pytest.mark.parametrize("weight_decay", [0.0, 1e-4, 0.05])
def test_our_adam_trains_the_same_weights_as_torchs_bit_for_bit(weight_decay) -> None:
    """nnfb.models.mlp.Adam exists only to skip torch.optim's import of torch._dynamo: it must change nothing."""
    from nnfb.models.mlp import Adam, build_module

    rng = np.random.default_rng(3)
    X = torch.from_numpy(rng.random((300, 6)).astype(np.float32))
    y = torch.from_numpy((rng.random(300) < 0.5).astype(np.int64))
    modules = [build_module(6, 16, torch.Generator().manual_seed(7)) for _ in range(2)]
    optimisers = [
        torch.optim.Adam(modules[0].parameters(), lr=0.01, weight_decay=weight_decay),
        Adam(modules[1].parameters(), lr=0.01, weight_decay=weight_decay),
    ]
    loss_fn = torch.nn.CrossEntropyLoss()
    for _step in range(120):
        batch = torch.from_numpy(rng.choice(300, 64, replace=False))
        for module, optimiser in zip(modules, optimisers, strict=True):
            optimiser.zero_grad()
            loss_fn(module(X[batch]), y[batch]).backward()
            optimiser.step()
    theirs, ours = (list(m.parameters()) for m in modules)
    assert all(torch.equal(a, b) for a, b in zip(theirs, ours, strict=True))
    assert not torch.equal(theirs[0], build_module(6, 16, torch.Generator().manual_seed(7))[0].weight)  # it did train


def test_training_does_not_import_torch_dynamo() -> None:
    """The reason for our Adam: a first training must not pay torch._dynamo's import (seconds)."""
    code = """
        import sys, numpy as np
        from nnfb.models.mlp import ExpertNetwork
        rng = np.random.default_rng(0)
        X = rng.random((200, 6)); y = (X[:, 0] > 0.5).astype(int)
        ExpertNetwork(max_epochs=3, random_state=0).fit(X, y)
        print('torch._dynamo' in sys.modules)
    """
    assert fresh_python(code) == "False"
