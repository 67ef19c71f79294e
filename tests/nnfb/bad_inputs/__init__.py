"""A catalogue of bad (and hostile) input files, generated on the fly, shared by every entry-point test.

Each :class:`BadInput` is one file a user could hand the library, the command line or the dashboard, with what
must happen: ``error`` is a regular expression the :class:`~nnfb.errors.InputError` message must match (``None``
when the file must load), ``warning`` one that a warning must match. ``role`` says how the file is used:

* ``"session"`` — a session to review against a trained model (``load_strokes(..., features=model features,
  schema=model schema)``; CLI ``feedback --model DIR --session FILE``; the dashboard's session uploader);
* ``"training"`` — a labelled training table (``load_strokes(..., require_labels=True)`` then ``train_bundle``;
  CLI ``train --data FILE``; the dashboard's training uploader).

``stage`` is where a training problem is caught: ``"load"`` (the loader) or ``"train"`` (``train_bundle``).
The data are small and seeded: :func:`training_frame` has 30 expert and 30 novice strokes with the sample data's
six features; :func:`session_frame` takes 12 of those strokes, so every clean session value lies inside the
bounds a model trained on :func:`training_frame` learns.

The bundle catalogue (:data:`BUNDLES`) damages a saved model directory in the ways a user's copy can be damaged
or forged; :func:`make_bundle_variant` applies one.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import pickle
import shutil
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

FEATURES = ("stroke_length", "drill_speed", "acceleration", "duration", "straightness", "drill_force")
COLUMNS = ("participant", "session", "stroke", "time", "label", *FEATURES)
# Where the hostile pickle would leave its mark if anything ever unpickled it.
PICKLE_MARKER = Path(os.environ.get("TMPDIR", "/tmp")) / "nnfb-bad-input-pickle-was-executed"


def training_frame(n_per_class: int = 30, seed: int = 7) -> pd.DataFrame:
    """A small labelled table, experts pressing harder and moving faster, every value rounded like a CSV."""
    rng = np.random.default_rng(seed)
    expert = np.repeat([True, False], n_per_class)
    n = expert.size
    frame = pd.DataFrame(
        {
            "participant": np.where(expert, "E01", "N01"),
            "session": np.where(expert, "E01-S1", "N01-S1"),
            "stroke": np.arange(1, n + 1),
            "time": np.round(np.arange(n) * 0.5, 3),
            "label": np.where(expert, "expert", "novice"),
            "stroke_length": rng.uniform(2, 20, n).round(3),
            "drill_speed": (rng.normal(np.where(expert, 40, 28), 6)).clip(1).round(3),
            "acceleration": rng.uniform(50, 400, n).round(2),
            "duration": rng.uniform(0.1, 1.5, n).round(3),
            "straightness": rng.uniform(0.6, 1.0, n).round(3),
            "drill_force": (rng.normal(np.where(expert, 0.55, 0.35), 0.08)).clip(0.02).round(3),
        }
    )
    return frame.loc[:, list(COLUMNS)]


def session_frame(n: int = 12) -> pd.DataFrame:
    """``n`` strokes of :func:`training_frame` (alternating expert/novice), renumbered as one session."""
    train = training_frame()
    rows = np.r_[np.arange(0, n // 2), np.arange(30, 30 + n - n // 2)]
    frame = train.iloc[rows].reset_index(drop=True)
    frame["participant"] = "N07"
    frame["session"] = "N07-S1"
    frame["stroke"] = np.arange(1, n + 1)
    return frame


def to_csv(frame: pd.DataFrame, sep: str = ",", decimal: str = ".", encoding: str = "utf-8") -> bytes:
    return frame.to_csv(index=False, sep=sep, decimal=decimal, lineterminator="\n").encode(encoding)


def _with_cell(frame: pd.DataFrame, row: int, column: str, value: object) -> pd.DataFrame:
    frame = frame.astype({column: object})
    frame.loc[row, column] = value
    return frame


def _lines(data: bytes) -> list[bytes]:
    return data.split(b"\n")


class _Hostile:
    """Unpickling this would run a shell command that creates PICKLE_MARKER. Nothing may ever unpickle it."""

    def __reduce__(self):
        return (os.system, (f"touch {PICKLE_MARKER}",))


def hostile_pickle() -> bytes:
    return pickle.dumps({"stroke_length": [1.0], "payload": _Hostile()}, protocol=4)


def _zip_of_csv() -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("session.csv", to_csv(session_frame()))
    return buffer.getvalue()


def _png() -> bytes:
    # A valid 1x1 PNG: signature, IHDR, IDAT, IEND.
    return bytes.fromhex(
        "89504e470d0a1a0a0000000d49484452000000010000000108060000001f15c489"
        "0000000d49444154789c6360000002000154a24f5d0000000049454e44ae426082"
    )


def _ragged() -> bytes:
    lines = _lines(to_csv(session_frame()))
    lines[4] += b",42"  # line 5 of the file
    return b"\n".join(lines)


def _unclosed_quote() -> bytes:
    lines = _lines(to_csv(session_frame()))
    lines[3] = b'"' + lines[3]  # line 4 opens a quote that never closes
    return b"\n".join(lines)


def _blank_lines_then_text() -> bytes:
    lines = _lines(to_csv(_with_cell(session_frame(), 2, "drill_speed", "fast")))
    # Blank lines after the header: the bad cell (third stroke) is now on line 6 of the file, not line 4.
    return b"\n".join([lines[0], b"", b"   ", *lines[1:]])


def _latin1() -> bytes:
    frame = session_frame()
    frame.loc[1, "participant"] = "Müller"
    return to_csv(frame, encoding="latin-1")


def _utf8_then_latin1() -> bytes:
    """Line 3 in UTF-8 ("Müller"), line 4 in latin-1 ("Gödel"): no one encoding reads both names."""
    frame = session_frame()
    frame.loc[1, "participant"] = "Müller"
    frame.loc[2, "participant"] = "G_6del"
    return to_csv(frame).replace(b"G_6del", b"G\xf6del")  # the lone byte 0xF6 (latin-1 'o umlaut') in UTF-8 text


def _undefined_in_cp1252() -> bytes:
    frame = session_frame()
    frame.loc[1, "participant"] = "N_81"
    return to_csv(frame).replace(b"N_81", b"N\x81")  # byte 0x81: not UTF-8, and undefined in Windows-1252


def _rename(frame: pd.DataFrame, mapping: dict[str, str]) -> pd.DataFrame:
    return frame.rename(columns=mapping)


def _duplicate_column() -> bytes:
    data = to_csv(session_frame())
    lines = _lines(data)
    lines = [ln + b"," + ln.split(b",")[6] if ln else ln for ln in lines]  # repeat drill_speed as column 12
    return b"\n".join(lines)


def _unnamed_column() -> bytes:
    frame = session_frame()
    frame.insert(len(frame.columns), "", 1)
    return to_csv(frame)


def _out_of_bounds() -> bytes:
    frame = session_frame()
    frame.loc[[1, 4], "drill_force"] = [9.5, -0.5]
    return to_csv(frame)


def _hostile_ids() -> bytes:
    frame = session_frame().astype({"participant": object, "session": object, "stroke": object})
    frame.loc[0, "participant"] = '=HYPERLINK("http://evil.example","x")'
    frame.loc[1, "session"] = "+cmd|' /C calc'!A0"
    frame.loc[2, "stroke"] = "@SUM(1+1)*cmd|' /C calc'!A0"
    frame.loc[3, "participant"] = "<script>alert(1)</script>"
    return to_csv(frame)


def _too_many_columns() -> bytes:
    # 10,011 columns: the 11 of a session and 10,000 more, one over the loader's limit.
    frame = session_frame()
    extra = pd.DataFrame(np.zeros((len(frame), 10_000)), columns=[f"x{i}" for i in range(10_000)])
    return to_csv(pd.concat([frame, extra], axis=1))


def _wide_but_allowed() -> bytes:
    frame = session_frame()
    extra = pd.DataFrame(np.ones((len(frame), 3_000)), columns=[f"extra{i}" for i in range(3_000)])
    return to_csv(pd.concat([frame, extra], axis=1))


def _look_alike_formula_ids() -> bytes:
    frame = session_frame().astype({"participant": object, "session": object, "stroke": object})
    frame.loc[0, "participant"] = "＝1+1"  # full-width equals sign (U+FF1D)
    frame.loc[1, "session"] = "﹢cmd|' /C calc'!A0"  # small plus sign (U+FE62)
    frame.loc[2, "stroke"] = "＠SUM(1+1)"  # full-width commercial at (U+FF20)
    frame.loc[3, "participant"] = "\u22122+3"  # minus sign (U+2212)
    return to_csv(frame)


def _contradictory_labels() -> bytes:
    # Novice strokes 31-33 repeat the feature values of expert strokes 1-3 exactly: three pairs, six strokes.
    frame = training_frame()
    frame.loc[30:32, list(FEATURES)] = frame.loc[0:2, list(FEATURES)].to_numpy()
    return to_csv(frame)


@dataclass(frozen=True)
class BadInput:
    """One catalogued input and the required outcome (see the module docstring)."""

    id: str
    role: str
    what: str
    make: Callable[[], bytes]
    error: str | None = None
    warning: str | None = None
    stage: str = "load"
    outcome: str = ""

    @property
    def loads(self) -> bool:
        return self.error is None


S, T = "session", "training"
_S = session_frame
_T = training_frame


def _session_cell(id: str, what: str, row: int, column: str, text: str, error: str) -> BadInput:
    """A good session but for one cell (``row``, ``column``), which holds ``text``."""
    return BadInput(id, S, what, lambda: to_csv(_with_cell(_S(), row, column, text)), error)


# One cell of a good session holding what the loader must refuse: (id, what, row, column, text, error).
# fmt: off
_SESSION_CELLS: tuple[tuple[str, str, int, str, str, str], ...] = (
    ("text_in_number", "text in a numeric column", 2, "drill_speed", "fast", r"column 'drill_speed' has text 'fast' on line 4 where a number is expected \(1 such cell\)"),
    ("nan", "NaN in a feature", 1, "drill_force", "NaN", r"column 'drill_force' has 1 empty or NaN value, first on line 3; fill them in or remove"),
    ("empty_cell", "an empty cell", 5, "duration", "", r"column 'duration' has 1 empty or NaN value, first on line 7"),
    ("infinite", "an infinite value", 3, "acceleration", "-inf", r"column 'acceleration' has 1 infinite or too large value, first on line 5; replace them with finite numbers"),
    ("beyond_float32", "a value beyond the 32-bit float range (1e300)", 2, "drill_force", "1e300", r"column 'drill_force' has 1 infinite or too large value, first on line 4; replace them with finite numbers within ±3\.4e\+38"),
    ("label_unexpected", "a label spelled unexpectedly ('beginner')", 2, "label", "beginner", r"column 'label' has unexpected value 'beginner' on line 4 \(1 such cell;.*use expert/novice or 1/0"),
    ("label_empty", "an empty label", 6, "label", "", r"column 'label' is empty on line 8 \(1 unlabelled or unreadable cell\); label every stroke"),
)
# fmt: on

CATALOGUE: tuple[BadInput, ...] = (
    BadInput("empty", S, "empty file", lambda: b"", r"'empty\.csv' is empty; upload a CSV file"),
    BadInput("blank", S, "only blank lines", lambda: b"\n  \n\t\n", r"is empty; upload a CSV file"),
    BadInput("header_only", S, "header only", lambda: to_csv(_S().iloc[:0]), r"has a header but no strokes"),
    BadInput("png", S, "an image (PNG)", _png, r"is a PNG image, not CSV text; export the table as a \.csv"),
    BadInput("zip", S, "a zip archive (or .xlsx)", _zip_of_csv, r"is a ZIP archive \(or an Excel \.xlsx"),
    BadInput("pickle", S, "a Python pickle (hostile)", hostile_pickle, r"is a Python pickle, not CSV text"),
    BadInput("binary", S, "random binary bytes", lambda: bytes(range(256)) * 4, r"contains binary data"),
    BadInput(
        "html",
        S,
        "a web page",
        lambda: b"<!DOCTYPE html><html><body>x</body></html>",
        r"is an HTML/XML document, not CSV",
    ),
    BadInput(
        "json", S, "a JSON export", lambda: json.dumps(_S().to_dict("records")).encode(), r"is a JSON document, not CSV"
    ),
    BadInput(
        "semicolon",
        S,
        "semicolon-separated, decimal commas",
        lambda: to_csv(_S(), sep=";", decimal=","),
        outcome="loads (delimiter guessed from the header, decimal commas read)",
    ),
    BadInput("tab", S, "tab-separated", lambda: to_csv(_S(), sep="\t"), outcome="loads"),
    BadInput("pipe", S, "'|'-separated", lambda: to_csv(_S(), sep="|"), outcome="loads"),
    BadInput(
        "utf16",
        S,
        "UTF-16 with BOM (Excel 'Unicode text')",
        lambda: to_csv(_S(), sep="\t", encoding="utf-16"),
        outcome="loads",
    ),
    BadInput(
        "crlf_bom",
        S,
        "Windows line ends and a UTF-8 BOM",
        lambda: b"\xef\xbb\xbf" + to_csv(_S()).replace(b"\n", b"\r\n"),
        outcome="loads",
    ),
    BadInput("old_mac", S, "old-Mac CR line ends", lambda: to_csv(_S()).replace(b"\n", b"\r"), outcome="loads"),
    BadInput(
        "colon",
        S,
        "unknown delimiter ':'",
        lambda: to_csv(_S(), sep=":"),
        r"the header is a single column .*separated by ':', which is not read\. Separate columns with commas",
    ),
    BadInput(
        "latin1",
        S,
        "Windows-1252 / latin-1 text (Excel's plain 'CSV' on Windows)",
        _latin1,
        warning=r"is not UTF-8 text; it was read as Windows-1252 .* save it as 'CSV UTF-8'",
        outcome="loads, read as Windows-1252, with a warning",
    ),
    BadInput(
        "utf8_and_latin1",
        S,
        "UTF-8 and latin-1 mixed in one file",
        _utf8_then_latin1,
        r"is not UTF-8 text \(byte 0xF6 on line 4\); save it as 'CSV UTF-8'",
    ),
    BadInput(
        "not_cp1252",
        S,
        "neither UTF-8 nor Windows-1252 (a byte Windows-1252 does not define)",
        _undefined_in_cp1252,
        r"is not UTF-8 text \(byte 0x81 on line 3\); save it as 'CSV UTF-8'",
    ),
    BadInput(
        "missing_column",
        S,
        "a required feature column missing",
        lambda: to_csv(_S().drop(columns="duration")),
        r"column 'duration' is missing; expected feature columns: 'stroke_length', .* and '[a-z_]+'\. Rename or "
        "add the column",
    ),
    BadInput(
        "features_renamed",
        S,
        "features that do not match the model",
        lambda: to_csv(_rename(_S(), {"drill_force": "Drill Force (N)", "duration": "dur"})),
        r"column 'duration' is missing \(and 1 more\); expected feature columns",
    ),
    BadInput(
        "extra_column",
        S,
        "an extra column the model does not know",
        lambda: to_csv(_S().assign(tremor=0.1)),
        warning=r"Ignored column 'tremor':",
        outcome="loads; the column is ignored with a warning",
    ),
    BadInput(
        "duplicate_column",
        S,
        "duplicate column names",
        _duplicate_column,
        r"column name 'drill_speed' appears twice \(columns 7 and 12\); give every column a unique name",
    ),
    BadInput(
        "duplicate_label_case",
        S,
        "'label' and 'Label'",
        lambda: to_csv(_S().assign(Label="expert")),
        r"column name 'Label' appears twice \(columns 5 and 12\)",
    ),
    BadInput(
        "unnamed_column",
        S,
        "a column without a name",
        _unnamed_column,
        r"column 12 of the header \(line 1\) has no name; name every column",
    ),
    *(_session_cell(*case) for case in _SESSION_CELLS),
    BadInput(
        "text_after_blank_lines",
        S,
        "text in a number, after blank lines",
        _blank_lines_then_text,
        r"column 'drill_speed' has text 'fast' on line 6 ",
    ),
    BadInput(
        "overflow",
        S,
        "a number too large for a float (1e999, or 400 digits)",
        lambda: to_csv(_with_cell(_with_cell(_S(), 0, "stroke_length", "1e999"), 3, "stroke_length", "9" * 400)),
        r"column 'stroke_length' has 2 infinite or too large values, first on line 2",
    ),
    BadInput(
        "too_many_columns",
        S,
        "a header of 10,011 columns (the limit is 10,000)",
        _too_many_columns,
        r"'too_many_columns\.csv' has 10,011 columns, more than the 10,000 nnfb reads; keep the feature, id and "
        r"label columns",
    ),
    BadInput(
        "wide_but_allowed",
        S,
        "3,000 columns the model does not know",
        _wide_but_allowed,
        warning=r"Ignored columns 'extra0', .*'extra9' and 2,990 more: they are not features",
        outcome="loads; the columns are ignored with one short warning",
    ),
    BadInput(
        "ragged_row",
        S,
        "a row with an extra field",
        _ragged,
        r"line 5 has 12 fields but the header has 11; fix that line",
    ),
    BadInput(
        "unclosed_quote",
        S,
        "an unclosed quote",
        _unclosed_quote,
        r"a quoted field opened on line 4 runs over several lines.*close the quote",
    ),
    BadInput(
        "out_of_bounds",
        S,
        "feature values outside the training range",
        _out_of_bounds,
        warning=r"Column 'drill_force' has 2 values outside its range [-\d.e]+(–| to )[-\d.e]+( N)?, first on "
        r"line 3; they are kept as recorded, and feedback searches from the value moved into the range",
        outcome="loads with a warning naming the column and count; the search starts from the stroke "
        "clipped into the bounds",
    ),
    BadInput(
        "labels_any_case",
        S,
        "labels 'Expert', ' NOVICE ', '1', '0'",
        lambda: to_csv(_S().assign(label=["Expert", " NOVICE ", "1", "0"] * 3)),
        outcome="loads",
    ),
    BadInput("no_label", S, "a session without labels", lambda: to_csv(_S().drop(columns="label")), outcome="loads"),
    BadInput(
        "hostile_ids",
        S,
        "formula / script text in id columns",
        _hostile_ids,
        outcome="loads; text is kept as data, CSV exports neutralise formulas, HTML escapes it",
    ),
    BadInput(
        "look_alike_formula_ids",
        S,
        "ids starting with Unicode look-alikes of = + - @ (＝1+1)",
        _look_alike_formula_ids,
        outcome="loads; CSV exports prefix them with ' like ASCII formulas (NFKC-normalised check)",
    ),
    BadInput(
        "train_no_label",
        T,
        "a training table without labels",
        lambda: to_csv(_T().drop(columns="label")),
        r"column 'label' is missing; a training table needs a label column with expert/novice",
    ),
    BadInput(
        "train_one_class",
        T,
        "one class only",
        lambda: to_csv(_T().assign(label="expert")),
        r"every stroke is labelled expert; training needs both expert and novice strokes",
        stage="train",
    ),
    BadInput(
        "train_too_few",
        T,
        "too few strokes (4 + 4)",
        lambda: to_csv(_T().iloc[np.r_[0:4, 30:34]]),
        r"only 4 expert and 4 novice strokes; training needs at least 10 of each class",
        stage="train",
    ),
    BadInput(
        "train_constant_feature",
        T,
        "a constant feature",
        lambda: to_csv(_T().assign(straightness=0.9)),
        warning=r"Feature 'straightness' has the same value in every training stroke; .* so it is frozen",
        stage="train",
        outcome="trains; the feature is frozen with a warning",
    ),
    BadInput(
        "train_all_constant",
        T,
        "every feature constant",
        lambda: to_csv(_T().assign(**{f: 1.0 for f in FEATURES})),
        r"every feature is constant; no model can be learned from it",
        stage="train",
    ),
    BadInput(
        "train_extreme_range",
        T,
        "values beyond a 32-bit float (±1.7e308)",
        lambda: to_csv(_with_cell(_with_cell(_T(), 0, "drill_speed", "1.7e308"), 1, "drill_speed", "-1.7e308")),
        r"column 'drill_speed' has 2 infinite or too large values, first on line 2; replace them with finite "
        r"numbers within ±3\.4e\+38",
    ),
    BadInput(
        "train_contradictory_labels",
        T,
        "the same strokes labelled both expert and novice",
        _contradictory_labels,
        stage="train",
        warning=r"6 strokes \(3 groups of equal feature values\) are labelled both expert and novice, first "
        r"on lines 2 and 32; no model can tell them apart",
        outcome="trains, with a warning saying how many strokes and where",
    ),
    BadInput(
        "train_numeric_labels",
        T,
        "labels written 1/0",
        lambda: to_csv(_T().assign(label=[1] * 30 + [0] * 30)),
        stage="train",
        outcome="trains",
    ),
)

BY_ID = {case.id: case for case in CATALOGUE}
assert len(BY_ID) == len(CATALOGUE), "catalogue ids must be unique"


# -- model bundles -------------------------------------------------------------------------------------------
#
# A saved bundle (format 2) is damaged or forged three ways: by someone without the installation's key (any edit
# breaks a hash or the signature), by someone who can read the key (``resign``: hashes and signature made to
# match, so the consistency checks behind them are what must refuse it), and by another installation (a key of
# its own). Cases marked "(re-signed)" use ``resign``.


def _meta(directory: Path) -> dict:
    return json.loads((directory / "metadata.json").read_text(encoding="utf-8"))


def _write_meta(directory: Path, meta: object, *, resign_after: bool = True) -> None:
    (directory / "metadata.json").write_text(json.dumps(meta), encoding="utf-8")
    if resign_after:
        resign(directory)


def _manifest(directory: Path) -> dict:
    return json.loads((directory / "manifest.json").read_text(encoding="utf-8"))


def rehash(directory: Path) -> None:
    """Make the manifest's hashes match the files, as a forger without the key would: the signature then fails."""
    from nnfb.integrity import manifest_bytes

    manifest = _manifest(directory)
    manifest["files"] = {
        name: hashlib.sha256((directory / name).read_bytes()).hexdigest()
        for name in manifest["files"]
        if (directory / name).is_file()
    }
    (directory / "manifest.json").write_bytes(manifest_bytes(manifest))


def resign(directory: Path, key: bytes | None = None) -> None:
    """Sign the folder's files as they are now, with this installation's key (or ``key``): what an attacker who
    can read the key file, or another installation (``key``), would write."""
    from nnfb.integrity import build_manifest, installation_key

    key = key or installation_key(create=True)
    names = [p.name for p in sorted(directory.iterdir()) if p.name != "manifest.json" and p.is_file()]
    files = {name: (directory / name).read_bytes() for name in names}
    (directory / "manifest.json").write_bytes(build_manifest(files, key))


def _edit_meta(edit: Callable[[dict], None], *, resign_after: bool = True) -> Callable[[Path], None]:
    def damage(directory: Path) -> None:
        meta = _meta(directory)
        edit(meta)
        _write_meta(directory, meta, resign_after=resign_after)

    return damage


def _raw_meta(text: Callable[[str], str]) -> Callable[[Path], None]:
    def damage(directory: Path) -> None:
        (directory / "metadata.json").write_text(text((directory / "metadata.json").read_text()), encoding="utf-8")
        resign(directory)

    return damage


def _npz(**arrays: object) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


def _weights(directory: Path) -> dict[str, np.ndarray]:
    with np.load(directory / "nn.npz", allow_pickle=False) as data:
        return {name: data[name] for name in data.files}


def _replace(name: str, make: Callable[[Path], bytes]) -> Callable[[Path], None]:
    def damage(directory: Path) -> None:
        (directory / name).write_bytes(make(directory))
        resign(directory)

    return damage


def _flip_byte(name: str) -> Callable[[Path], None]:
    def damage(directory: Path) -> None:
        data = bytearray((directory / name).read_bytes())
        data[len(data) // 2] ^= 0xFF
        (directory / name).write_bytes(bytes(data))

    return damage


def _symlink_to_passwd(directory: Path) -> None:
    # The probe's case: nn.npz a link to /etc/passwd with a "forged" hash (here even properly signed).
    from nnfb.integrity import build_manifest, installation_key

    files = {n: (directory / n).read_bytes() for n in _manifest(directory)["files"]}
    files["nn.npz"] = Path("/etc/passwd").read_bytes()
    (directory / "manifest.json").write_bytes(build_manifest(files, installation_key(create=True)))
    (directory / "nn.npz").unlink()
    (directory / "nn.npz").symlink_to("/etc/passwd")


def _symlink_manifest(directory: Path) -> None:
    target = directory.parent / f"{directory.name}-manifest.json"
    shutil.move(directory / "manifest.json", target)
    (directory / "manifest.json").symlink_to(target)


def _not_ours(directory: Path) -> None:
    shutil.rmtree(directory)
    directory.mkdir()
    (directory / "model.pkl").write_bytes(hostile_pickle())
    (directory / "notes.txt").write_text("some other tool's model", encoding="utf-8")


def _unsigned_foreign_metadata(directory: Path) -> None:
    (directory / "manifest.json").unlink()
    _write_meta(directory, {"format": "sklearn-pipeline", "version": 3}, resign_after=False)


def _other_installation(directory: Path) -> None:
    resign(directory, key=b"k" * 32)


def _forged_signature(directory: Path) -> None:
    from nnfb.integrity import manifest_bytes

    manifest = _manifest(directory)
    value = manifest["signature"]["value"]
    manifest["signature"]["value"] = ("0" if value[0] != "0" else "1") + value[1:]
    (directory / "manifest.json").write_bytes(manifest_bytes(manifest))


def _manifest_reformatted(directory: Path) -> None:
    (directory / "manifest.json").write_text(json.dumps(_manifest(directory)), encoding="utf-8")


def _manifest_huge_integer(directory: Path) -> None:
    text = (directory / "manifest.json").read_text()
    (directory / "manifest.json").write_text(text.replace('"format_version": 2', '"format_version": ' + "9" * 5000))


def _manifest_other_version(directory: Path) -> None:
    from nnfb.integrity import manifest_bytes

    manifest = _manifest(directory)
    manifest["format_version"] = 99
    (directory / "manifest.json").write_bytes(manifest_bytes(manifest))


def _swap_weights(directory: Path) -> None:
    shutil.copyfile(directory.parent / OTHER / "nn.npz", directory / "nn.npz")


def _overflowing_weights(directory: Path) -> bytes:
    W1 = _weights(directory)["W1"]
    hidden = len(W1)
    # Finite weights whose hidden units overflow to inf on any stroke, times an output weight of 0: NaN.
    return _npz(W1=np.full_like(W1, 1e308), b1=np.zeros(hidden), W2=np.zeros((2, hidden)), b2=np.zeros(2))


def _forest_with_object_array(directory: Path) -> bytes:
    with np.load(directory / "forest.npz", allow_pickle=False) as data:
        arrays = {name: data[name] for name in data.files}
    arrays["threshold"] = np.array([_Hostile()], dtype=object)
    return _npz(**arrays)


def _extra_file(directory: Path) -> None:
    (directory / "notes.txt").write_text("an extra file", encoding="utf-8")


def _subfolder(directory: Path) -> None:
    (directory / "cache").mkdir()


def _format1(directory: Path) -> None:
    write_format1(directory, directory)


def _set(path: str, value: object) -> Callable[[dict], None]:
    keys = path.split(".")

    def edit(meta: dict) -> None:
        node = meta
        for key in keys[:-1]:
            node = node[int(key)] if isinstance(node, list) else node[key]
        last = keys[-1]
        node[int(last) if isinstance(node, list) else last] = value

    return edit


def _scaler_min_above_max(meta: dict) -> None:
    meta["scaler"]["minimum"][5] = meta["scaler"]["maximum"][5] + 1.0


def _decreasing_quantiles(meta: dict) -> None:
    values = meta["expert_quantiles"]["values"]
    values[10][2], values[90][2] = values[90][2], values[10][2]


@dataclass(frozen=True)
class BadBundle:
    id: str
    what: str
    damage: Callable[[Path], None]
    error: str


def _resigned_value(id: str, what: str, path: str, value: object, error: str) -> BadBundle:
    """A case that sets the metadata value at ``path`` (dotted, as :func:`_set` takes it) and re-signs the bundle."""
    return BadBundle(id, f"{what} (re-signed)", _edit_meta(_set(path, value)), error)


# One metadata value set to what the consistency checks must refuse, re-signed: (id, what, path, value, error).
# fmt: off
_RESIGNED_VALUES: tuple[tuple[str, str, str, object, str], ...] = (
    ("unknown_key", "an unknown metadata key", "expert_range", [0, 1], r"metadata\.json is not consistent \(the metadata must be an object without unknown keys 'expert_range'\)"),
    ("models_not_object", "metadata 'models' is not an object", "models", ["nn"], r"not consistent \(models must be an object"),
    ("training_not_object", "metadata 'training' is not an object", "training", [1, 2], r"not consistent \(training must be an object"),
    ("counts_inconsistent", "n_expert + n_novice != n_strokes", "training.n_expert", 1, r"not consistent \(training\.n_expert \+ n_novice must be n_strokes"),
    ("hidden_size_absurd", "hidden_size 100,000,000", "models.nn.params.hidden_size", 100_000_000, r"models\.nn\.params: hidden_size must be between 1 and 4096, got 100000000"),
    ("wrong_shapes", "weights that do not fit the recorded network", "models.nn.params.hidden_size", 9, r"nn\.npz is corrupt \(weights for 8 hidden units and 6 features; the metadata records 9 and 6\)"),
    ("temperature_zero", "a calibration temperature of 0", "models.nn.temperature", 0, r"models\.nn\.temperature must be a finite number above 0 and at most 1000, got '0'"),
    ("temperature_disagrees", "validation and network temperatures differ", "models.nn.temperature", 3.5, r"training\.validation\.temperature must be the network's temperature \(3\.5\)"),
    ("forest_counts", "a forest's recorded tree count edited", "models.forest.n_leaves", 3, r"forest\.npz is corrupt \(\d+ trees with \d+ leaves; the metadata records \d+ and 3\)"),
)
# fmt: on


BUNDLES: tuple[BadBundle, ...] = (
    # the folder itself
    BadBundle("missing", "a folder that does not exist", lambda d: shutil.rmtree(d), r"does not exist; train one"),
    BadBundle(
        "not_ours", "another tool's model folder", _not_ours, r"is not an nnfb model bundle \(no manifest\.json\)"
    ),
    BadBundle(
        "foreign_metadata",
        "an unsigned metadata.json of another tool",
        _unsigned_foreign_metadata,
        r"is not an nnfb model bundle \(wrong format tag\)",
    ),
    BadBundle(
        "format1",
        "a bundle saved by nnfb format 1 (nn.pt)",
        _format1,
        r"in bundle format 1, which this nnfb no longer loads; convert it with 'python -m nnfb convert-model "
        r".+ --data TRAIN\.csv --out NEW_DIR'",
    ),
    BadBundle(
        "extra_file",
        "a file the manifest does not list",
        _extra_file,
        r"holds 'notes\.txt', which is not one of its files",
    ),
    BadBundle("subfolder", "a folder inside the bundle", _subfolder, r"'cache' is not a plain file"),
    BadBundle(
        "weights_symlink",
        "nn.npz a link to /etc/passwd, hash forged and signed",
        _symlink_to_passwd,
        r"'nn\.npz' is a symbolic link; a model bundle holds plain files only",
    ),
    BadBundle(
        "manifest_symlink",
        "manifest.json a link to a file outside",
        _symlink_manifest,
        r"'manifest\.json' is a symbolic link",
    ),
    # the integrity record
    BadBundle(
        "manifest_missing",
        "manifest.json deleted",
        lambda d: (d / "manifest.json").unlink(),
        r"manifest\.json is missing; restore",
    ),
    BadBundle(
        "other_installation",
        "signed by another installation's key",
        _other_installation,
        r"was saved by another nnfb installation \(key [0-9a-f]{16}\); if you trust it, run "
        r"'python -m nnfb trust-model ",
    ),
    BadBundle(
        "signature_forged",
        "a signature value changed",
        _forged_signature,
        r"manifest\.json does not match its signature \(the bundle was edited after it was saved, or forged\)",
    ),
    BadBundle(
        "manifest_reformatted",
        "manifest.json rewritten on one line",
        _manifest_reformatted,
        r"manifest\.json is not laid out as nnfb writes it",
    ),
    BadBundle(
        "manifest_huge_integer",
        "a 5,000-digit integer in manifest.json",
        _manifest_huge_integer,
        r"manifest\.json is corrupt \(it holds an integer of 5,000 digits\)",
    ),
    BadBundle(
        "manifest_other_version",
        "a manifest of another format version",
        _manifest_other_version,
        r"manifest\.json is of format version '99'; this nnfb reads format 2",
    ),
    # edits by someone without the key
    BadBundle(
        "metadata_edited",
        "a scaler maximum edited",
        _edit_meta(_set("scaler.maximum.5", 99.0), resign_after=False),
        r"metadata\.json does not match its hash in manifest\.json \(corrupt or modified after it was saved\)",
    ),
    BadBundle(
        "expert_range_edited",
        "the experts' quantiles edited",
        _edit_meta(_set("expert_quantiles.values.5.0", 0.0), resign_after=False),
        r"metadata\.json does not match its hash in manifest\.json",
    ),
    BadBundle(
        "metadata_rehashed",
        "metadata edited and its hash in the manifest updated",
        lambda d: (_edit_meta(_set("advice.quantile", 0.3), resign_after=False)(d), rehash(d)),
        r"manifest\.json does not match its signature",
    ),
    BadBundle(
        "weights_tampered",
        "nn.npz modified after saving",
        _flip_byte("nn.npz"),
        r"nn\.npz does not match its hash in manifest\.json",
    ),
    BadBundle(
        "weights_missing",
        "nn.npz deleted",
        lambda d: (d / "nn.npz").unlink(),
        r"nn\.npz is missing \(manifest\.json lists it\)",
    ),
    BadBundle(
        "forest_tampered",
        "forest.npz modified after saving",
        lambda d: (d / "forest.npz").write_bytes((d / "forest.npz").read_bytes() + b"x"),
        r"forest\.npz does not match its hash in manifest\.json",
    ),
    BadBundle(
        "weights_swapped",
        "nn.npz copied from another bundle",
        _swap_weights,
        r"nn\.npz does not match its hash in manifest\.json",
    ),
    # forged with the key (re-signed): the consistency checks must refuse
    BadBundle(
        "metadata_corrupt",
        "a truncated metadata.json (re-signed)",
        _raw_meta(lambda t: t[: len(t) // 2]),
        r"metadata\.json is corrupt \(not JSON: .*retrain the model",
    ),
    BadBundle(
        "metadata_binary",
        "binary bytes as metadata.json (re-signed)",
        _replace("metadata.json", lambda d: _png()),
        r"metadata\.json is corrupt \(not UTF-8 text",
    ),
    BadBundle(
        "huge_integer",
        "a 5,000-digit integer in metadata (re-signed)",
        _raw_meta(lambda t: t.replace('"format_version": 2', '"format_version": ' + "9" * 5000)),
        r"metadata\.json is corrupt \(it holds an integer of 5,000 digits\)",
    ),
    BadBundle(
        "nan_in_metadata",
        "NaN in metadata (re-signed)",
        _raw_meta(lambda t: t.replace('"temperature": ', '"temperature": NaN, "x": ', 1)),
        r"metadata\.json is corrupt \(it holds NaN, which is not a number JSON allows\)",
    ),
    BadBundle(
        "overflow_in_metadata",
        "1e999 in metadata (re-signed)",
        _raw_meta(lambda t: t.replace('"seconds": ', '"seconds": 1e999, "x": ', 1)),
        r"metadata\.json is corrupt \(it holds the number 1e999, too large for a float\)",
    ),
    BadBundle(
        "foreign_metadata_signed",
        "another tool's metadata.json (re-signed)",
        lambda d: _write_meta(d, {"format": "sklearn-pipeline", "version": 3}),
        r"is not an nnfb model bundle \(metadata\.json has the wrong format tag\)",
    ),
    BadBundle(
        "scaler_min_above_max",
        "a scaler minimum above its maximum (re-signed)",
        _edit_meta(_scaler_min_above_max),
        r"not consistent \(scaler\.minimum\['drill_force'\] must be at most its maximum",
    ),
    BadBundle(
        "scaler_mismatch",
        "scaler and schema disagree (re-signed)",
        _edit_meta(lambda m: m["scaler"].update(minimum=m["scaler"]["minimum"][:2])),
        r"not consistent \(scaler\.minimum must be a list of 6 entries \(one per feature\)",
    ),
    *(_resigned_value(*case) for case in _RESIGNED_VALUES),
    BadBundle(
        "quantiles_decreasing",
        "an expert quantile table that decreases (re-signed)",
        _edit_meta(_decreasing_quantiles),
        r"expert_quantiles of 'acceleration' must be non-decreasing",
    ),
    BadBundle(
        "quantiles_shape",
        "an expert quantile table of 100 rows (re-signed)",
        _edit_meta(lambda m: m["expert_quantiles"]["values"].pop()),
        r"expert_quantiles\.values must be 101 rows \(one per level\), got '100 rows'",
    ),
    BadBundle(
        "weights_truncated",
        "nn.npz truncated (re-signed)",
        _replace("nn.npz", lambda d: (d / "nn.npz").read_bytes()[:300]),
        r"nn\.npz is not a plain data file \(corrupt, or it holds Python objects\); nnfb refused",
    ),
    BadBundle(
        "weights_pickle",
        "a hostile pickle as nn.npz (re-signed)",
        _replace("nn.npz", lambda d: hostile_pickle()),
        r"nn\.npz is not a plain data file \(corrupt, or it holds Python objects\); nnfb refused to load it",
    ),
    BadBundle(
        "weights_object_array",
        "an nn.npz holding a pickled object (re-signed)",
        _replace("nn.npz", lambda d: _npz(**{**_weights(d), "W1": np.array([_Hostile()], dtype=object)})),
        r"nn\.npz is not a plain data file .*it holds Python objects",
    ),
    BadBundle(
        "weights_float32",
        "float32 weights (re-signed)",
        _replace("nn.npz", lambda d: _npz(**{k: v.astype(np.float32) for k, v in _weights(d).items()})),
        r"nn\.npz is not a plain data file .*array 'W1' has dtype float32, not float64",
    ),
    BadBundle(
        "weights_nan",
        "well-formed weights that are NaN (re-signed)",
        _replace("nn.npz", lambda d: _npz(**{k: np.full_like(v, np.nan) for k, v in _weights(d).items()})),
        r"nn\.npz is corrupt \(the network's weights hold NaN or infinite values\); retrain the model",
    ),
    BadBundle(
        "weights_huge",
        "finite weights that overflow on a stroke (re-signed)",
        _replace("nn.npz", _overflowing_weights),
        r"its nn model rates strokes as NaN \(corrupt weights\); retrain the model",
    ),
    BadBundle(
        "forest_object_array",
        "a forest.npz holding a pickled object (re-signed)",
        _replace("forest.npz", _forest_with_object_array),
        r"forest\.npz is not a plain data file \(corrupt, or it holds Python objects\); nnfb refused",
    ),
    BadBundle(
        "forest_pickle",
        "a hostile pickle as forest.npz (re-signed)",
        _replace("forest.npz", lambda d: hostile_pickle()),
        r"forest\.npz is not a plain data file.*nnfb refused to load it",
    ),
)


OTHER = "other-bundle"


def make_bundle_variant(saved: Path, case: BadBundle, target: Path, other: Path | None = None) -> Path:
    """Copy the saved bundle ``saved`` to ``target`` and damage it as ``case`` says. ``other`` (another saved
    bundle with the same features) is copied next to it as ``other-bundle``, for the cases that swap files between
    bundles; without it, a differently seeded copy of ``saved`` is trained there."""
    shutil.copytree(saved, target)
    sibling = target.parent / OTHER
    if not sibling.exists():
        if other is None:
            other = _retrained(saved, sibling.parent / f".{OTHER}-source")
        shutil.copytree(other, sibling)
    case.damage(target)
    return target


def _retrained(saved: Path, where: Path) -> Path:
    from nnfb.bundle import ModelBundle, train_bundle
    from nnfb.data import validate_frame

    if not where.exists():
        bundle = ModelBundle.load(saved)
        params = {kind: bundle.models[kind].get_params() for kind in bundle.models}
        table = validate_frame(training_frame(), name="train.csv", content_hash="other-bundle")
        train_bundle(table, kinds=tuple(params), params=params, random_state=1).save(where)
    return where


def write_format1(saved: Path, target: Path, *, vintage: str = "calibrated") -> Path:
    """Rewrite the format-2 bundle ``saved`` as format 1 laid it out, in ``target``: ``nn.pt`` (``torch.save`` of
    the state dict), ``forest.npz``, and the hashes in ``metadata.json``.

    ``vintage="calibrated"`` is the last format-1 trainer's record (temperature, validation, expert quantiles,
    valid_from_data); ``"early"`` an earlier one with none of those (random-stroke validation split).
    """
    import torch

    meta = _meta(saved)
    files = {n: (saved / n).read_bytes() for n in _manifest(saved)["files"]}
    if target.exists() and target != saved:
        raise FileExistsError(target)
    target.mkdir(exist_ok=True)
    for name in ("manifest.json", "nn.npz"):
        (target / name).unlink(missing_ok=True)
    models = {}
    if "nn" in meta["models"]:
        with np.load(io.BytesIO(files["nn.npz"]), allow_pickle=False) as data:
            state = {
                key: torch.from_numpy(data[name].astype(np.float32))
                for key, name in (("0.weight", "W1"), ("0.bias", "b1"), ("2.weight", "W2"), ("2.bias", "b2"))
            }
        torch.save(state, target / "nn.pt")
        entry = {k: v for k, v in meta["models"]["nn"].items() if k != "file"}
        entry["validation"] = meta["training"]["validation"]
        if vintage == "early":
            entry = {"params": entry["params"], "n_epochs": entry["n_epochs"]}
        entry["sha256"] = hashlib.sha256((target / "nn.pt").read_bytes()).hexdigest()
        models["nn"] = entry
    if "forest" in meta["models"]:
        (target / "forest.npz").write_bytes(files["forest.npz"])
        entry = {k: v for k, v in meta["models"]["forest"].items() if k != "file"}
        entry["sha256"] = hashlib.sha256(files["forest.npz"]).hexdigest()
        models["forest"] = entry
    t = meta["training"]
    training = {
        k: t[k]
        for k in (
            "source",
            "data_sha256",
            "n_strokes",
            "n_expert",
            "n_novice",
            "participants",
            "random_state",
            "seconds",
            "model_id",
        )
    }
    if vintage == "calibrated":
        training.update(expert_quantiles=meta["expert_quantiles"]["values"], valid_from_data=t["valid_from_data"])
        if "validation" in t:
            training["validation"] = t["validation"]
    else:
        training["expert_range"] = {"quantile": 0.01, "lower": [0.0] * 6, "upper": [1.0] * 6}
    old = {
        "format": "nnfb-model-bundle",
        "format_version": 1,
        "nnfb_version": meta["nnfb_version"],
        "schema": meta["schema"],
        "scaler": meta["scaler"],
        "models": models,
        "training": training,
        "warnings": meta["warnings"],
    }
    (target / "metadata.json").write_text(json.dumps(old, indent=2), encoding="utf-8")
    return target


# -- schema files (uploaded next to a training table, or given with --schema) ---------------------------------------


@dataclass(frozen=True)
class BadSchema:
    id: str
    what: str
    text: bytes
    error: str


SCHEMAS: tuple[BadSchema, ...] = (
    BadSchema("not_json", "not JSON", b"units: N", r"is not valid JSON \(line 1, column 1"),
    BadSchema("binary", "an image", _png(), r"(cannot be read as UTF-8 text|is not valid JSON)"),
    BadSchema(
        "deep", "JSON nested 100,000 deep", b"[" * 100_000 + b"]" * 100_000, r"(nested too deeply|is not valid JSON)"
    ),
    BadSchema(
        "huge_number",
        "a 5,000-digit bound",
        b'{"features": {"drill_force": {"lower": ' + b"9" * 5000 + b"}}}",
        r"(number too long|must be a finite number|is not valid JSON)",
    ),
    BadSchema("not_object", "a list", b"[1, 2]", r"expected a JSON object with a 'features' object"),
    BadSchema(
        "other_version",
        "version 3",
        b'{"version": 3, "features": {"drill_force": {}}}',
        r"schema version '3' is not supported; use version 2 \(or 1\)",
    ),
    BadSchema(
        "unknown_key",
        "a misspelt key",
        b'{"features": {"drill_force": {"min": 0}}}',
        r"feature 'drill_force': unknown key\(s\) 'min'; allowed: ",
    ),
    BadSchema(
        "text_bound",
        "a bound written as text",
        b'{"features": {"drill_force": {"lower": "0"}}}',
        r"feature 'drill_force', 'lower' must be a finite number or null, got '0'",
    ),
    BadSchema(
        "infinite_bound",
        "an infinite bound",
        b'{"features": {"drill_force": {"upper": 1e999}}}',
        r"'upper' must be a finite number or null, got 'inf'",
    ),
    BadSchema(
        "swapped_bounds",
        "lower above upper",
        b'{"features": {"drill_force": {"lower": 2, "upper": 1}}}',
        r"lower bound 2\.0 is above upper bound 1\.0; swap them",
    ),
    BadSchema(
        "one_value_range",
        "lower equal to upper (a valid range of one value)",
        b'{"features": {"drill_force": {"lower": 0.5, "upper": 0.5}}}',
        r"feature 'drill_force': lower and upper are both 0\.5, a valid range of one value",
    ),
    BadSchema(
        "mutable_text",
        'mutable: "yes"',
        b'{"features": {"drill_force": {"mutable": "yes"}}}',
        r"'mutable' must be true or false, got 'yes'",
    ),
)
