"""Names in messages as words (nnfb.text.names_text), never a Python list."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from nnfb import InputError, names_text
from nnfb.methods import METHODS, get_method
from nnfb.schema import Schema
from nnfb.text import count_text, quote, significant

# Names as users type them (column headers, feature names), with hostile characters but no '[' of their own.
_NAMES = st.lists(st.text(st.characters(blacklist_characters="[]"), max_size=60), max_size=12)


@given(_NAMES, st.sampled_from(["and", "or"]))
def test_every_name_appears_quoted_and_no_list_brackets(names: list[str], last: str) -> None:
    text = names_text(names, last=last)
    for name in names:
        assert quote(name) in text
    assert "[" not in text and "]" not in text
    if len(names) >= 2:
        assert text.endswith(f" {last} {quote(names[-1])}")


@given(_NAMES, st.integers(1, 5))
def test_a_long_list_is_cut_with_a_count(names: list[str], limit: int) -> None:
    text = names_text(names, limit=limit)
    for name in names[:limit]:
        assert quote(name) in text
    if len(names) > limit:
        assert text.endswith(f" and {len(names) - limit} more")
    else:
        assert text == names_text(names)


def test_words_of_a_few_names() -> None:
    assert names_text([]) == "none"
    assert names_text(["nn"]) == "'nn'"
    assert names_text(["forest", "nn"]) == "'forest' and 'nn'"
    assert names_text(("ilp", "nnfb", "rr"), last="or") == "'ilp', 'nnfb' or 'rr'"
    assert names_text(["a\nb"]) == "'a\\nb'"  # a control character stays escaped, as quote writes it


def test_messages_that_list_names_write_words() -> None:
    """A refusal names every choice, quoted, and shows no Python list."""
    with pytest.raises(InputError) as method:
        get_method("nope")
    with pytest.raises(InputError) as feature:
        Schema.infer(["grip (kPa)", "stroke_length"]).index("grip")
    for err, names in ((method, [*METHODS, "all"]), (feature, ["grip (kPa)", "stroke_length"])):
        text = str(err.value)
        assert "[" not in text and all(quote(n) in text for n in names), text
    assert str(method.value).endswith(f" or {quote('all')}.")


@given(st.text(min_size=41, max_size=200))
def test_a_long_value_keeps_its_start_and_its_end(value: str) -> None:
    """File names and session ids differ at their ends ('…/session2.csv', '…-S2'): a cut keeps both ends."""
    shown = quote(value)
    assert shown == repr(value[:20] + "…" + value[-19:])
    assert len(value[:20] + "…" + value[-19:]) == 40


@pytest.mark.parametrize(
    ("value", "digits", "text"),
    [
        (0.0123, 2, "0.012"),
        (1234, 2, "1,200"),
        (2.5, 2, "2.5"),
        (0, 2, "0"),
        # From a million on, ",g" wrote an exponent: a typed β of 10⁶ read "β = 1e+06" on the Stroke page.
        (1e6, 6, "1,000,000"),
        (1234567, 2, "1,200,000"),
        (-1200, 2, "-1,200"),
        (float("nan"), 2, "–"),
    ],
)
def test_significant_digits_without_an_exponent(value, digits, text):
    assert significant(value, digits) == text


@pytest.mark.parametrize(
    ("n", "noun", "text"),
    [(0, "decision", "0 decisions"), (1, "decision", "1 decision"), (2400, "stored session", "2,400 stored sessions")],
)
def test_a_count_is_said_as_a_sentence_says_it_not_as_name_s(n, noun, text):
    assert count_text(n, noun) == text
