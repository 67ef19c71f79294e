"""The sizes nnfb accepts, in one place (no imports: the command line reads them to check options at once).

* :data:`MAX_COLUMNS` — the most columns a stroke table may have (ids, label, features and ignored columns
  together). A wider file is refused before its rows are read; a stroke has a few dozen metrics at most, and every
  step that is per column (validation, scaling, the search over features) stays fast up to this width.
* :data:`MAX_VALUE` — the largest magnitude of a number in a table: the largest 32-bit float. The networks compute
  in 32-bit floats, where a larger value becomes infinite and turns every probability into nonsense.
* :data:`MAX_HIDDEN_SIZE` — the widest hidden layer nnfb trains (the paper used 250 and 120 units).
* :data:`DEFAULT_MAX_BYTES` — the largest stroke table :func:`nnfb.data.load_strokes` reads unless told otherwise
  (read at call time, so a test or a deployment may lower it here).
* :data:`MAX_SCHEMA_BYTES` — the largest schema (or decisions) JSON file read: a schema is a few kilobytes, and a
  folder, a device such as /dev/zero or a larger file is refused before it is read whole.
"""

from __future__ import annotations

MAX_COLUMNS = 10_000
MAX_VALUE = 3.4028234663852886e38  # float(numpy.finfo(numpy.float32).max), without importing numpy
MAX_HIDDEN_SIZE = 4096
DEFAULT_MAX_BYTES = 200 * 1024 * 1024
MAX_SCHEMA_BYTES = 16 * 2**20

__all__ = ["DEFAULT_MAX_BYTES", "MAX_COLUMNS", "MAX_HIDDEN_SIZE", "MAX_SCHEMA_BYTES", "MAX_VALUE"]
