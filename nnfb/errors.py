"""The exceptions nnfb raises, and nothing else.

Hierarchy (short on purpose)::

    NNFBError                      base of every error the library raises on purpose
    ├── InputError(ValueError)     a file, table, schema, option or model bundle that is not usable as given;
    │   └── BundleError            a model bundle that is missing, corrupt, from another version or not ours
    ├── NotFittedError(RuntimeError)  a model or method used before ``fit``
    └── SolverError(RuntimeError)  an optimisation back-end failed in a way the caller cannot fix by input

Every message says what is wrong, where (column, row, file) and how to fix it, in one line, so that the
command line can print it as is and the dashboard can show it next to the uploader.
"""

from __future__ import annotations


class NNFBError(Exception):
    """Base class of every error nnfb raises deliberately."""


class InputError(NNFBError, ValueError):
    """Input that cannot be used as given: the message says what, where, and how to fix it."""


class BundleError(InputError):
    """A model bundle that cannot be loaded (missing, corrupt, other version, or not an nnfb bundle)."""


class NotFittedError(NNFBError, RuntimeError):
    """A model or method was used before it was fitted."""


class SolverError(NNFBError, RuntimeError):
    """An optimisation back-end failed for a reason that is not the caller's input."""


class ConstraintViolation(NNFBError, AssertionError):
    """A method produced a target stroke that breaks C, a bound or a frozen feature: a bug, never shown."""
