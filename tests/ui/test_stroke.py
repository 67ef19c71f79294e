"""The Stroke page's words for NNFB's weight of typical expert values (chosen per model, nnfb.plausibility)."""

from __future__ import annotations

from ui.stroke import _typicality_words


def _advice(beta: float, shares: list[list[float]]) -> dict:
    return {"plausibility": beta, "plausibility_trials": {"strokes": 500, "on_edge": shares}}


def test_a_beta_that_met_the_limit_is_called_the_smallest_that_keeps_suggestions_off_the_edge():
    words = _typicality_words(0.3, _advice(0.3, [[0.1, 0.13], [0.2, 0.06], [0.3, 0.04]]))
    assert "β = 0.3, chosen for this model: the smallest that keeps suggestions off the edge" in words


def test_a_beta_that_met_no_limit_is_not_called_the_smallest():
    words = _typicality_words(2.0, _advice(2.0, [[0.1, 0.61], [1.0, 0.12], [2.0, 0.099], [3.0, 0.10]]))
    assert "the one that puts the fewest suggestions on the edge" in words and "smallest" not in words


def test_an_explicit_or_default_beta_claims_no_choice():
    assert _typicality_words(0.1, _advice(0.5, [[0.5, 0.02]])) == " Weight of typical expert values β = 0.1."
    assert (
        _typicality_words(0.1, {"policy": "experts", "quantile": 0.05}) == " Weight of typical expert values β = 0.1."
    )
    assert _typicality_words(None, _advice(0.5, [])) == ""
