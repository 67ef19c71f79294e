"""One terminal-safe text for every command: what reaches a terminal is shown, never obeyed."""

from __future__ import annotations

import unicodedata

from hypothesis import given
from hypothesis import strategies as st

from nnfb.cli.library_text import cell_text, terminal_json
from nnfb.cli.outputs import is_control, terminal_text

OBEYED = ("Cc", "Cf", "Cs")  # control, format and lone-surrogate characters


def obeyed(text: str) -> list[str]:
    return [ch for ch in text if unicodedata.category(ch) in OBEYED]


@given(st.text(alphabet=st.characters(codec=None)))
def test_no_control_format_or_surrogate_character_survives(text):
    assert obeyed(terminal_text(text)) == [ch for ch in obeyed(text) if ch in "\t\n"]
    assert obeyed(cell_text(text)) == []
    terminal_text(text).encode("utf-8")  # printable in any UTF-8 terminal: a lone surrogate is escaped too


@given(st.text(alphabet=st.characters(exclude_categories=OBEYED)))
def test_text_without_such_characters_is_unchanged(text):
    assert terminal_text(text) == text
    assert cell_text(text) == text


def test_the_escapes_name_the_character():
    hostile = "N07\x1b]0;owned\x07\r\u202egnp\u200b\u00ad\udcff\U000e0001\tx\ny"
    assert terminal_text(hostile) == "N07\\x1b]0;owned\\x07\\x0d\\u202egnp\\u200b\\xad\\udcff\\U000e0001\tx\ny"
    assert cell_text("a\tb\nc") == "a\\x09b\\x0ac"
    assert terminal_text(42) == "42"


def test_the_library_commands_json_escapes_the_same_characters():
    shown = terminal_json({"name": "P\u202e01\u200b\x1b"})
    assert set(obeyed(shown)) <= {"\n"}  # only the pretty-printer's own line breaks
    assert "\\u202e" in shown and "\\u200b" in shown and "\\u001b" in shown


def test_is_control_is_the_category_check():
    assert is_control("\x1b") and is_control("\u2066") and is_control("\udc80")
    assert not is_control("λ") and not is_control("²") and not is_control(" ")
