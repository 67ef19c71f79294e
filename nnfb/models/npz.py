"""Plain numeric arrays as ``.npz`` bytes: written deterministically, read without ever unpickling.

``np.savez`` stamps each member with the current time, so the same arrays saved twice give different bytes; a
bundle's files are content-addressed (hashed, signed, stored by hash in the session library), so here every
member gets a fixed timestamp and is stored uncompressed: the same arrays always give the same bytes.
``np.load(..., allow_pickle=False)`` reads them, as it reads any ``.npz``.
"""

from __future__ import annotations

import io
import pickletools
import zipfile
from collections.abc import Mapping, Sequence

import numpy as np

from nnfb.text import names_text

_EPOCH = (1980, 1, 1, 0, 0, 0)  # the earliest time a zip member can carry
MAX_ARRAY_BYTES = 512 * 2**20  # what a bundle's arrays may unpack to (a 120-tree forest is ~2 MB)


def npz_bytes(arrays: Mapping[str, np.ndarray]) -> bytes:
    """The ``.npz`` archive of ``arrays`` (numeric dtypes only), byte-identical for identical arrays."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_STORED) as archive:
        for name, value in arrays.items():
            array = np.ascontiguousarray(value)
            if array.dtype.hasobject:
                raise TypeError(f"array {name!r} holds Python objects; only numeric arrays are written")
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_EPOCH)
            info.external_attr = 0o644 << 16
            with archive.open(info, "w") as member:
                np.lib.format.write_array(member, array, allow_pickle=False)
    return buffer.getvalue()


class ArrayFileError(ValueError):
    """An ``.npz`` that is not a plain archive of the expected numeric arrays (the message says what)."""


def read_npz(
    data: bytes, names: Sequence[str], *, kinds: str = "biuf", max_bytes: int = MAX_ARRAY_BYTES
) -> dict[str, np.ndarray]:
    """The arrays ``names`` of an ``.npz`` held in ``data``: exactly those members, numeric dtypes (``kinds``,
    numpy's dtype kind letters), at most ``max_bytes`` unpacked, never unpickled. :class:`ArrayFileError` for
    anything else — a pickle, a zip of other members, an object array (numpy refuses to load it without
    ``allow_pickle``), a small archive that unpacks to gigabytes."""
    is_zip = zipfile.is_zipfile(io.BytesIO(data))
    try:
        if is_zip:
            with zipfile.ZipFile(io.BytesIO(data)) as archive:
                unpacked = sum(info.file_size for info in archive.infolist())
            if unpacked > max_bytes:
                raise ArrayFileError(f"it unpacks to {unpacked:,} bytes, over the {max_bytes:,}-byte limit")
        archive = np.load(io.BytesIO(data), allow_pickle=False)
        if not isinstance(archive, np.lib.npyio.NpzFile):
            raise ArrayFileError("it is a single array, not an archive of arrays")
        with archive:
            members = sorted(archive.files)
            if members != sorted(names):
                raise ArrayFileError(
                    f"it holds the arrays {names_text(members, limit=8)}, expected {names_text(sorted(names))}"
                )
            arrays = {name: archive[name] for name in names}
    except ArrayFileError:
        raise
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, KeyError, RuntimeError) as err:
        # numpy takes anything that is neither an .npy nor a zip for a pickle; a file zeroed or cut short is not one.
        if "pickle" in str(err).lower() and (is_zip or _is_pickle(data)):
            raise ArrayFileError("it holds Python objects (pickled data), which nnfb never loads") from err
        raise ArrayFileError(f"it is not a readable array archive ({type(err).__name__})") from err
    for name, array in arrays.items():
        if array.dtype.kind not in kinds:
            raise ArrayFileError(f"array {name!r} has dtype {array.dtype}, not a plain number type")
    return arrays


def _is_pickle(data: bytes) -> bool:
    """Whether ``data`` is a well-formed pickle: its opcodes are read up to STOP, never run."""
    try:
        return any(opcode.name == "STOP" for opcode, _, _ in pickletools.genops(io.BytesIO(data)))
    except Exception:  # noqa: BLE001 (any malformation: not a pickle)
        return False


__all__ = ["MAX_ARRAY_BYTES", "ArrayFileError", "npz_bytes", "read_npz"]
