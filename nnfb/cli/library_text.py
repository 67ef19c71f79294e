"""What the session library's commands (``sessions``, ``accounts``) print: terminal-safe text and JSON, tables.

Ids, names and notes come from users and files; printed as they are, an escape sequence in one would be obeyed by
the terminal. Every line these commands compose goes through :func:`say` (or :func:`terminal_json`), and a table's
cells through :func:`cell_text`.
"""

from __future__ import annotations

import re
from typing import Any

from nnfb.cli.outputs import is_control, terminal_text
from nnfb.export import to_json
from nnfb.text import cut_middle

# Every character that may be a control or format character (C0, DEL, and anything outside ASCII); the
# categories are checked per match, so plain ASCII text passes at the speed of the regular expression.
_SUSPECT = re.compile(r"[^\x20-\x7e]")


def cell_text(value: object) -> str:
    """``value`` as one terminal-safe line (a table cell, a name in a prompt): :func:`~nnfb.cli.outputs.terminal_text`
    with tab and newline escaped too, so that a value cannot break the table's lines."""
    return terminal_text(value, keep_lines=False)


TABLE_CELL = 40  # characters of a listed id or name; a longer one is cut in the middle (the JSON keeps it whole)


def short_cell(value: object) -> str:
    """:func:`cell_text` of ``value``, cut in the middle to :data:`TABLE_CELL` characters: one pasted note as a
    trainee code would otherwise widen every line of a table (ids differ at their ends: '…-S1', '…-S2')."""
    return cut_middle(cell_text(value), TABLE_CELL)


def _json_escape(ch: str) -> str:
    code = ord(ch)
    if code > 0xFFFF:  # as a UTF-16 surrogate pair, the way JSON spells characters beyond the BMP
        code -= 0x10000
        return f"\\u{0xD800 + (code >> 10):04x}\\u{0xDC00 + (code & 0x3FF):04x}"
    return f"\\u{code:04x}"


def terminal_json(value: Any) -> str:
    """Strict JSON with every control or format character inside strings written as a ``\\u`` escape."""
    return _SUSPECT.sub(lambda m: _json_escape(m[0]) if m[0] != "\n" and is_control(m[0]) else m[0], to_json(value))


def say(text: str) -> None:
    """Print lines we composed; any control character left in them is escaped (newlines separate lines)."""
    print("\n".join(cell_text(line) for line in text.split("\n")))


def column_table(rows: list[dict[str, str]], columns: tuple[str, ...]) -> str:
    """``rows`` as left-aligned columns under a header line of ``columns`` (cells already terminal-safe)."""
    widths = {c: max(len(c), *(len(r[c]) for r in rows)) for c in columns}
    lines = ["  ".join(c.ljust(widths[c]) for c in columns)]
    lines += ["  ".join(r[c].ljust(widths[c]) for c in columns) for r in rows]
    return "\n".join(line.rstrip() for line in lines)
