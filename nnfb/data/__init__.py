"""Loading and validating stroke tables: the one boundary where user files enter the library.

A stroke table is CSV text, one row per stroke. Columns:

* optional id columns ``participant``, ``session``, ``stroke``, ``time`` (any case);
* ``label`` (``expert``/``novice`` in any case, or ``1``/``0``) — required for training, optional for a session;
* every other column is a numeric feature.

Everything that can be wrong with such a file raises :class:`~nnfb.errors.InputError` with one line saying what,
where (column, line of the file) and how to fix it. Nothing here executes or unpickles anything it reads.

Limits (so that an upload cannot tie up the machine): at most :data:`~nnfb.limits.MAX_COLUMNS` columns (refused
from the header, before any row is read); every number within ±:data:`~nnfb.limits.MAX_VALUE` (the 32-bit float
range the networks compute in); a file of at most ``max_bytes`` (default :data:`~nnfb.limits.DEFAULT_MAX_BYTES`).
Loading takes time linear in the file's size and memory within a small multiple of it: the text is decoded and
parsed as a stream, a chunk of rows at a time, and each chunk's numbers are stored as float64 arrays at once (no
text frame of the whole file is ever built).

The parts, in the order a file goes through them: ``source`` (bytes in: paths, sizes, encodings, files that are not
CSV, lines), ``parse`` (header and rows in chunks), ``cells`` (cells to numbers and labels, and their problems),
``builder`` (the loader's rules, chunks to a table), ``table`` (:class:`StrokeTable`, the label codes, what training
needs) and ``load`` (the entry points). Import from ``nnfb.data``; the parts are its implementation.
"""

from nnfb.data.cells import bounds_warnings
from nnfb.data.load import decode_text, load_strokes, numeric_column, parse_csv, read_bytes, validate_frame
from nnfb.data.parse import canonical_column, check_unique_columns, decimal_comma_text, read_header
from nnfb.data.source import Source, check_table_path
from nnfb.data.table import (
    EXPERT,
    ID_COLUMNS,
    LABEL_COLUMN,
    LABEL_SPELLINGS,
    MIN_STROKES_PER_CLASS,
    NOVICE,
    StrokeTable,
    check_training_table,
)
from nnfb.limits import DEFAULT_MAX_BYTES

# Besides the entry points, the loader's building blocks that nnfb.stream_parser and nnfb.trajectory.log use to read
# with the loader's rules and wording: bounds warnings, canonical column names and unique columns, and the
# whole-text reading of a raw log (read_bytes, decode_text, parse_csv, numeric_column).
__all__ = [
    "DEFAULT_MAX_BYTES",
    "EXPERT",
    "ID_COLUMNS",
    "LABEL_COLUMN",
    "LABEL_SPELLINGS",
    "MIN_STROKES_PER_CLASS",
    "NOVICE",
    "Source",
    "StrokeTable",
    "bounds_warnings",
    "canonical_column",
    "check_table_path",
    "check_training_table",
    "check_unique_columns",
    "decimal_comma_text",
    "decode_text",
    "load_strokes",
    "numeric_column",
    "parse_csv",
    "read_bytes",
    "read_header",
    "validate_frame",
]
