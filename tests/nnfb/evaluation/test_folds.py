"""Choosing the folds (nnfb.evaluation.folds): who the novices are, which are held out, seeded."""

from __future__ import annotations

import pytest

from nnfb.data import validate_frame
from nnfb.errors import InputError
from nnfb.evaluation import choose_test_novices, fold_seed, novice_participants, run_protocol


def test_novices_are_the_participants_labelled_novice(table):
    assert novice_participants(table) == ("N04", "N05", "N06", "N07")


def test_choice_of_test_novices_is_seeded(table):
    first = choose_test_novices(table, 2, random_state=1)
    assert first == choose_test_novices(table, 2, random_state=1)
    assert len(set(first)) == 2 and set(first) <= set(novice_participants(table))
    picks = {choose_test_novices(table, 2, random_state=s) for s in range(12)}
    assert len(picks) > 1  # the seed matters


@pytest.mark.parametrize("n", [0, 4, 9])
def test_too_many_or_too_few_test_novices_is_an_input_error(table, n):
    with pytest.raises(InputError, match="test novice|at least 1"):
        choose_test_novices(table, n)


def test_a_table_without_participants_is_an_input_error(table):
    frame = table.frame.drop(columns=["participant"])
    with pytest.raises(InputError, match="no 'participant' column"):
        run_protocol(validate_frame(frame, name="anon.csv"), test_novices=1)


def test_a_folds_seed_depends_on_the_run_seed_and_the_novice_only():
    assert fold_seed(5, "N04") == fold_seed(5, "N04")
    assert len({fold_seed(5, "N04"), fold_seed(6, "N04"), fold_seed(5, "N05")}) == 3
    assert 0 <= fold_seed(5, "N04") < 2**31


def test_too_many_test_novices_says_how_many_can_be_held_out(table):
    """'ask for fewer test novices' did not say how many; with a single novice no number is fewer enough."""
    with pytest.raises(
        InputError,
        match=r"has 4 novice participants, but 9 test novices were asked for.* ask for at most 3 test novices",
    ):
        choose_test_novices(table, 9)
    one = table.subset([i for i, p in enumerate(table.frame["participant"]) if p in ("E01", "E02", "E03", "N04")])
    with pytest.raises(InputError, match=r"has 1 novice participant .*leave-one-novice-out needs at least 2"):
        choose_test_novices(one, 1)
