"""Outputs never destroy inputs, and what reaches a terminal is shown, not obeyed.

Importing this module is cheap on purpose (the standard library only): the CLI's entry point uses it.

* **Outputs never destroy inputs.** :func:`check_outputs` (a file output) and :func:`check_bundle_destination`
  (``train --out``) refuse, before any work, an output that is an input, lies inside a model bundle, is an SQLite
  database (a session library), a folder, or — for a bundle — a device or a folder nnfb did not write.
  :func:`write_output` writes through :mod:`nnfb.files` (temporary file + rename) and turns a full disk or a
  closed standard output into one line; :func:`save_bundle` puts a bundle into place the same way.
* **Terminal text.** :func:`terminal_text` escapes control and format characters (ESC, CR, C1, bidirectional
  overrides...) in text shown on a terminal, so an id such as ``"\\x1b]0;pwned\\x07"`` is printed, not obeyed. It is
  the one such function: the session library's commands use it too (:mod:`nnfb.cli.library_text`).
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
import unicodedata
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from nnfb.errors import InputError

if TYPE_CHECKING:
    from nnfb.bundle import ModelBundle

SQLITE_HEADER = b"SQLite format 3\x00"
_SQLITE_SIDE_FILES = ("-wal", "-shm", "-journal")


def _escape(code: int) -> str:
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}"


def is_control(ch: str) -> bool:
    """Whether ``ch`` must not reach a terminal as it is: a control (Cc: C0, DEL, C1) or format character (Cf: the
    bidirectional overrides of "Trojan source", zero-width joiners, soft hyphens...), which a terminal may obey
    rather than show, or a lone surrogate (Cs: from a file's undecodable bytes), which no terminal encoding prints."""
    return unicodedata.category(ch) in ("Cc", "Cf", "Cs")


class _TerminalEscapes(dict[int, "str | int"]):
    """``str.translate``'s table for :func:`terminal_text`: every control or format character to its escape, every
    other character to itself. Filled as characters are first met (the Unicode tables are not scanned at import)."""

    def __init__(self, kept: str) -> None:
        super().__init__({ord(ch): ord(ch) for ch in kept})

    def __missing__(self, code: int) -> str | int:
        shown: str | int = _escape(code) if is_control(chr(code)) else code
        self[code] = shown
        return shown


_KEEP_LINES = _TerminalEscapes("\t\n")
_ONE_LINE = _TerminalEscapes("")


def check_outputs(
    outputs: Mapping[str, str | None],
    *,
    inputs: Mapping[str, str] | None = None,
    bundles: Mapping[str, str] | None = None,
    databases: Iterable[str | os.PathLike[str]] = (),
) -> None:
    """Refuse (``InputError``, before any work) a file output that would destroy something: an input (the same
    file, also through a link), a file inside a model bundle, a session library (any SQLite file, its ``-wal``/
    ``-shm``/``-journal`` files, or one of ``databases``), an existing folder, or another output of the same run.

    ``outputs`` maps an option (``"--out"``) to its path (None: not given, e.g. standard output).
    """
    given = {option: Path(path) for option, path in outputs.items() if path is not None}
    seen: dict[Path, str] = {}
    for option, path in given.items():
        shown = shown_path(path)
        if path.is_dir():
            raise InputError(
                f"{option} {shown} is a folder; give a file name inside it, e.g. {shown_path(path / 'feedback.json')}."
            )
        for input_option, input_path in (inputs or {}).items():
            if _same_file(path, Path(input_path)):
                raise InputError(
                    f"{option} {shown} is the input {input_option}; writing it would destroy that file. "
                    f"Choose another {option}."
                )
        for bundle_option, bundle_dir in (bundles or {}).items():
            if _inside(path, Path(bundle_dir)):
                raise InputError(
                    f"{option} {shown} is inside the model bundle {bundle_option} "
                    f"{shown_path(bundle_dir)}; writing there would break the model. Choose a file "
                    "outside it."
                )
        if _is_library(path, databases):
            raise InputError(
                f"{option} {shown} is a session library (an SQLite database); nnfb never writes over "
                f"one. Choose another {option}."
            )
        key = _resolved(path)
        if key in seen:
            raise InputError(f"{seen[key]} and {option} are the same file {shown}; give two different files.")
        seen[key] = option


def check_bundle_destination(out: str, *, inputs: Mapping[str, str] | None = None) -> Path:
    """Refuse (``InputError``, before training) a ``train --out`` that is not a new folder or an nnfb bundle to
    replace: a file, a device such as ``/dev/null``, a folder nnfb did not write, a folder inside a bundle, a
    folder that holds an input, or one that cannot be created. Returns the destination."""
    path = Path(out)
    shown = shown_path(path)
    if path.exists() or path.is_symlink():
        if not path.is_dir():
            kind = "a file" if path.is_file() else "not a folder (a device, pipe or broken link)"
            raise InputError(
                f"--out {shown} is {kind}; give a new folder for the model (or an nnfb model bundle to replace)."
            )
        if not is_bundle_dir(path) and any(path.iterdir()):
            raise InputError(
                f"--out {shown} is a folder that is not an nnfb model bundle; nnfb only replaces its own "
                "bundles. Give a new folder for the model."
            )
    for input_option, input_path in (inputs or {}).items():
        if _inside(Path(input_path), path):
            raise InputError(
                f"--out {shown} holds the input {input_option} {shown_path(input_path)}; writing the model "
                "there would destroy it. Give a new folder for the model."
            )
    ancestor = _resolved(path).parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    for folder in (ancestor, *ancestor.parents):
        if is_bundle_dir(folder):
            raise InputError(
                f"--out {shown} is inside the model bundle {shown_path(folder)}; give a folder outside it."
            )
    if not ancestor.is_dir():
        raise InputError(f"--out {shown} cannot be created: {shown_path(ancestor)} is a file, not a folder.")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise InputError(f"--out {shown} cannot be created: no permission to write in {shown_path(ancestor)}.")
    return path


def is_bundle_dir(path: Path) -> bool:
    """Whether ``path`` is a folder nnfb wrote a model bundle to (its ``metadata.json`` carries nnfb's format tag)."""
    meta = path / "metadata.json"
    try:
        if not meta.is_file() or meta.stat().st_size > 64 * 2**20:
            return False
        document = json.loads(meta.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return False
    return isinstance(document, dict) and document.get("format") == "nnfb-model-bundle"


def save_bundle(bundle: ModelBundle, out: str | Path) -> Path:
    """Save ``bundle`` to a temporary folder next to ``out`` and rename it into place (replacing an old bundle
    there), so that a failure (a full disk) leaves the old bundle, or nothing, never half a bundle."""
    destination = Path(out)
    parent = destination.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{destination.name}.", suffix=".tmp", dir=parent))
    except OSError as err:
        raise InputError(f"Cannot write the model to {shown_path(destination)}: {err.strerror or err}.") from err
    old: Path | None = None
    try:
        bundle.save(staging)
        if destination.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{destination.name}.", suffix=".old", dir=parent))
            os.replace(destination, old / "bundle")
        os.replace(staging, destination)
    except OSError as err:
        shutil.rmtree(staging, ignore_errors=True)
        if old is not None and (old / "bundle").exists() and not destination.exists():
            os.replace(old / "bundle", destination)  # put the previous bundle back
        raise InputError(
            f"Cannot write the model to {shown_path(destination)}: {err.strerror or err}; free some "
            "space or choose another --out."
        ) from err
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    finally:
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    return destination


def write_output(text: str, out: str | None) -> None:
    """Write ``text`` to the file ``out``, or to standard output when ``out`` is None, by :func:`output_writer`'s
    rules (a session library is never written over; failures raise one-line :class:`InputError`)."""
    with output_writer(out) as write:
        write(text)


@contextmanager
def output_writer(out: str | None) -> Iterator[Callable[[str], None]]:
    """``write(text)`` for the command's output, chunk by chunk, so that it is never held whole: the bytes
    :func:`write_output` writes for the chunks joined, with its rules — a file is written to a
    temporary name and renamed into place when the last chunk is in (an error before leaves the old file), a device
    or pipe directly, a session library never; standard output gets a final newline, and on a terminal the whole
    text at the end (after the progress bar)."""
    if out is None:
        held: list[str] = []
        try:
            stream = not sys.stdout.isatty()
        except (AttributeError, ValueError, OSError):  # none or closed: write_stdout says so
            stream = True
        last = ""

        def write(text: str) -> None:
            nonlocal last
            if stream:
                write_stdout(text)
            else:
                held.append(text)
            last = text[-1:] or last

        yield write
        write_stdout("".join(held) + ("" if last == "\n" else "\n"))
        return
    from nnfb.files import atomic_text_writer

    path = Path(out)
    if _is_library(path, ()):  # the last line of defence, whatever was checked before
        raise InputError(
            f"{shown_path(path)} is a session library (an SQLite database); nnfb never writes over one. "
            "Choose another --out."
        )
    with ExitStack() as stack:
        try:
            if path.exists() and not path.is_file() and not path.is_dir():  # /dev/stdout, a named pipe
                raw: Callable[[str], Any] = stack.enter_context(path.open("w", encoding="utf-8")).write
            else:
                path.parent.mkdir(parents=True, exist_ok=True)
                raw = stack.enter_context(atomic_text_writer(path))
        except OSError as err:
            raise cannot_write(path, err) from err

        def write_file(text: str) -> None:
            try:
                raw(text)
            except OSError as err:
                raise cannot_write(path, err) from err

        yield write_file
        try:
            stack.close()  # flush, fsync and rename into place
        except OSError as err:
            raise cannot_write(path, err) from err


def cannot_write(path: Path, err: OSError) -> InputError:
    return InputError(
        f"Cannot write {shown_path(path)}: {err.strerror or err}; free some space or choose another --out."
    )


def is_closed(stream: Any) -> bool:
    """Whether a standard stream is closed: closed before Python started (a launcher's '<&-', '>&-'), it is None."""
    return stream is None or bool(getattr(stream, "closed", False))


def require_stdout(command: str) -> None:
    """Refuse before any work when standard output is closed (a launcher's '>&-'): ``command`` says what it did
    there, and Python drops the writes to a closed one silently — an import, a delete or a listing that exits 0
    having said nothing."""
    if is_closed(sys.stdout):
        raise InputError(
            f"Standard output is closed; {command} says there what it did. Run it with standard output open (a "
            "terminal, a pipe or a file)."
        )


def write_stdout(text: str) -> None:
    """Write ``text`` to standard output and flush it (control characters escaped when it is a terminal).

    A reader that hung up (``| head``) ends the output quietly; any other failure (``> /dev/full``, a closed
    standard output) raises one-line :class:`InputError`.
    """
    stream = sys.stdout
    if is_closed(stream):
        raise InputError("Standard output is closed; give --out FILE or let the command write to a terminal or pipe.")
    try:
        stream.write(terminal_text(text) if _isatty(stream) else text)
        stream.flush()
    except BrokenPipeError:
        silence_stdout()
    except OSError as err:
        silence_stdout()
        raise InputError(f"Cannot write to standard output: {err.strerror or err}; give --out FILE instead.") from err


def silence_stdout() -> None:
    """Point standard output at /dev/null, so that Python's final flush at exit cannot fail (and print) again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


def terminal_text(value: object, *, keep_lines: bool = True) -> str:
    r"""``value`` as text a terminal shows rather than obeys: every control or format character (:func:`is_control`)
    escaped; tab and newline are kept unless ``keep_lines`` is false (a table cell, a one-line value).

    >>> terminal_text("N07\x1b[2J\u202e")
    'N07\\x1b[2J\\u202e'
    >>> terminal_text("a\tb\nc", keep_lines=False)
    'a\\x09b\\x0ac'
    """
    return str(value).translate(_KEEP_LINES if keep_lines else _ONE_LINE)


def shown_path(path: str | os.PathLike[str]) -> str:
    """A path quoted for a message, keeping its end (the file name) when it is long; control characters escaped."""
    text = str(path)
    return repr(text) if len(text) <= 60 else repr("…" + text[-59:])


def _isatty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def _resolved(path: Path) -> Path:
    try:
        return path.expanduser().resolve()
    except (OSError, RuntimeError):  # a symlink loop
        return path.expanduser().absolute()


def _same_file(a: Path, b: Path) -> bool:
    if _resolved(a) == _resolved(b):
        return True
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)  # a hard link
    except OSError:
        return False


def _inside(path: Path, folder: Path) -> bool:
    return _resolved(path).is_relative_to(_resolved(folder))


def _is_library(path: Path, databases: Iterable[str | os.PathLike[str]]) -> bool:
    candidates = [path]
    for suffix in _SQLITE_SIDE_FILES:
        if path.name.endswith(suffix):
            candidates.append(path.with_name(path.name[: -len(suffix)]))
    for database in databases:
        database = Path(database)
        if any(_same_file(path, database.with_name(database.name + s)) for s in ("", *_SQLITE_SIDE_FILES)):
            return True
    return any(is_sqlite_file(c) for c in candidates)


def is_sqlite_file(path: Path) -> bool:
    """Whether ``path`` is a regular file that starts with SQLite's header (what a session library is)."""
    try:
        if not path.is_file():
            return False
        with path.open("rb") as handle:
            return handle.read(len(SQLITE_HEADER)) == SQLITE_HEADER
    except OSError:
        return False
