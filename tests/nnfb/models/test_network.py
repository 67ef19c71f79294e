"""The numpy network (nnfb.models.network): checked weights, nn.npz round trips, calibration, the split."""

from __future__ import annotations

import io
import pickle
import zipfile

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnfb.errors import InputError
from nnfb.models.network import TrainedNetwork, fit_temperature, validation_split
from nnfb.models.npz import ArrayFileError, npz_bytes, read_npz
from tests.nnfb.bad_inputs import hostile_pickle


def _network(hidden: int = 5, m: int = 3, seed: int = 0, temperature: float = 1.0) -> TrainedNetwork:
    rng = np.random.default_rng(seed)
    return TrainedNetwork(
        rng.normal(size=(hidden, m)),
        rng.normal(size=hidden),
        rng.normal(size=(2, hidden)),
        rng.normal(size=2),
        temperature=temperature,
        params={"hidden_size": hidden},
    )


def test_weights_are_checked_when_the_network_is_built() -> None:
    good = _network()
    with pytest.raises(InputError, match=r"b1 has shape \(4,\); W1 \(5, 3\) needs \(5,\)"):
        TrainedNetwork(good.W1, good.b1[:4], good.W2, good.b2)
    with pytest.raises(InputError, match="NaN or infinite"):
        TrainedNetwork(good.W1, good.b1, good.W2, np.array([0.0, np.inf]))
    with pytest.raises(InputError, match="temperature must be a positive number"):
        TrainedNetwork(good.W1, good.b1, good.W2, good.b2, temperature=0.0)
    with pytest.raises(ValueError, match="read-only"):
        good.W1[0, 0] = 1.0


def test_nn_npz_round_trips_bit_for_bit_and_is_deterministic() -> None:
    net = _network(seed=3, temperature=0.7)
    data = net.to_npz()
    assert data == _network(seed=3, temperature=0.7).to_npz()
    back = TrainedNetwork.from_npz(data, temperature=0.7)
    for name, array in net.arrays().items():
        assert np.array_equal(getattr(back, name), array) and getattr(back, name).dtype == np.float64
    with np.load(io.BytesIO(data), allow_pickle=False) as archive:  # a plain .npz any numpy reads
        assert sorted(archive.files) == ["W1", "W2", "b1", "b2"]


def test_nn_npz_must_hold_exactly_the_four_float64_arrays() -> None:
    net = _network()
    with pytest.raises(ArrayFileError, match="has dtype float32, not float64"):
        TrainedNetwork.from_npz(npz_bytes({k: v.astype(np.float32) for k, v in net.arrays().items()}))
    with pytest.raises(ArrayFileError, match=r"holds the arrays 'W1', 'W2', 'b1', 'b2' and 'extra', expected 'W1'"):
        TrainedNetwork.from_npz(npz_bytes({**net.arrays(), "extra": np.zeros(1)}))


def test_read_npz_never_unpickles_and_refuses_archives_that_unpack_to_too_much() -> None:
    buffer = io.BytesIO()
    np.savez(buffer, a=np.array([{"x": 1}], dtype=object))
    with pytest.raises(ArrayFileError, match="Python objects"):
        read_npz(buffer.getvalue(), ["a"])
    bomb = io.BytesIO()
    with zipfile.ZipFile(bomb, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("a.npy", b"\0" * 5_000_000)
    assert len(bomb.getvalue()) < 20_000
    with pytest.raises(ArrayFileError, match="unpacks to 5,000,000 bytes, over the 1,000,000-byte limit"):
        read_npz(bomb.getvalue(), ["a"], max_bytes=1_000_000)
    with pytest.raises(ArrayFileError, match="single array"):
        buffer = io.BytesIO()
        np.save(buffer, np.zeros(3))
        read_npz(buffer.getvalue(), ["a"])


@pytest.mark.parametrize(
    "data",
    [b"\0" * 5000, b"", b"<html>404 Not Found</html>", bytes(range(256)) * 20],
    ids=["zeros", "empty", "html", "noise"],
)
def test_a_damaged_file_is_not_said_to_hold_python_objects(data) -> None:
    """A file zeroed by a disk error or cut short by a copy was refused as "it holds Python objects (pickled data)":
    numpy reads whatever is neither an .npy nor a zip as a pickle. Only a pickle is said to be one."""
    with pytest.raises(ArrayFileError, match=r"^it is not a readable array archive") as refused:
        read_npz(data, ["a"])
    assert "pickle" not in str(refused.value) and "Python objects" not in str(refused.value)
    with pytest.raises(ArrayFileError, match=r"it holds Python objects \(pickled data\)"):
        read_npz(hostile_pickle(), ["a"])
    with pytest.raises(ArrayFileError, match=r"it holds Python objects \(pickled data\)"):
        read_npz(pickle.dumps([1.0, 2.0], protocol=0), ["a"])


def test_probabilities_are_the_logistic_of_the_tempered_margin() -> None:
    net = _network(temperature=2.5)
    X = np.random.default_rng(1).random((50, 3))
    margin = net.decision_margin(X)
    np.testing.assert_allclose(net.expert_probability(X), 1 / (1 + np.exp(-margin / 2.5)), rtol=1e-12)
    proba = net.predict_proba(X)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    assert np.array_equal(proba[:, 1], net.expert_probability(X))


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.05, 20.0))
def test_the_temperature_never_changes_a_decision(seed, temperature) -> None:
    X = np.random.default_rng(seed).random((30, 3))
    plain, tempered = _network(seed=seed), _network(seed=seed, temperature=temperature)
    assert np.array_equal(plain.expert_probability(X) >= 0.5, tempered.expert_probability(X) >= 0.5)


def test_fit_temperature_recovers_the_temperature_that_generated_the_labels() -> None:
    rng = np.random.default_rng(0)
    margin = rng.normal(0, 6, 20_000)
    y = (rng.random(20_000) < 1 / (1 + np.exp(-margin / 3.0))).astype(int)
    assert fit_temperature(margin, y) == pytest.approx(3.0, rel=0.05)
    assert fit_temperature(margin, np.ones_like(y)) == 1.0


def test_the_validation_split_holds_out_whole_participants_and_is_seeded() -> None:
    groups = np.array([f"E{i}" for i in range(4)] * 25 + [f"N{i}" for i in range(4)] * 25, dtype=object)
    y = np.array([1] * 100 + [0] * 100)
    val, train, held = validation_split(y, groups, 0.25, np.random.default_rng(7))
    assert len(held) == 2 and {h[0] for h in held} == {"E", "N"}
    assert set(groups[val]) == set(held) and not set(groups[train]) & set(held)
    again = validation_split(y, groups, 0.25, np.random.default_rng(7))
    assert np.array_equal(val, again[0]) and held == again[2]
    val, _, held = validation_split(y, None, 0.25, np.random.default_rng(7))
    assert held == [] and len(val) == 50
