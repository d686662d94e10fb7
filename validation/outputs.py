"""Output paths, checked before any work: one checker for every command.

A command lists what it will write (:class:`Output`) and what it reads; :func:`check` refuses,
with one line naming the option and the path, anything that would lose data or fail late:

- a file output whose suffix the writer does not produce (``--out t.parquet`` from a CSV writer);
- a file output that is a folder, or a folder output that is a file;
- a parent that is a file, or a folder that cannot be written;
- an output that is one of the inputs, also through a symbolic or hard link
  (``os.path.samefile``), or two outputs that are the same file;
- a CSV's metadata file (``NAME.json`` beside ``NAME.csv``) counts as written / read too.

A signal file that a command replaces (``invert --out``, ``simulate --out``) must be its own
earlier output (:func:`check_own_file`, by the metadata it writes); any other file a command
replaces (``track --out`` and ``--plot``, ``compare --json``, ``calibrate --out``) likewise, by
its content (:func:`check_own_output`).

Nothing is created by the check. A folder that a command replaces as a whole (``reproduce
--out``) carries a stamp file (:data:`STAMP`); :func:`check_replaceable` refuses a folder without
one unless it is empty.
"""
from __future__ import annotations

import errno
import fcntl
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

from scenarios.errors import WagonInverseError

STAMP = ".wagon-inverse-output"
"""Marks a folder written as a whole by this toolkit (``reproduce --out``): only such a folder
(or an empty one) is replaced by a later run."""

SIGNAL_SUFFIXES = (".parquet", ".csv")
PLOT_SUFFIXES = (".png", ".jpg", ".jpeg", ".pdf", ".svg")   # validation.figures.FORMATS
JSON_SUFFIXES = (".json",)


class OutputError(WagonInverseError, ValueError):
    """An output path cannot be written safely (it is an input, a folder, not writable...)."""


class FolderPath(type(Path())):
    """A path typed with a trailing separator (``out/``): the user named a folder. ``Path``
    drops the separator, so the command line keeps it in the type."""


def path_arg(text: str) -> Path:
    """argparse type for every path option: ``Path``, or :class:`FolderPath` when the text ends
    with a separator, so that ``--out run.parquet/`` is refused rather than written as a file."""
    return FolderPath(text) if text.endswith(("/", os.sep)) and len(text) > 1 else Path(text)


@dataclass(frozen=True)
class Output:
    """One path a command writes.

    Parameters
    ----------
    option : str  The option that names it (``--out``), quoted in errors
    path : path  Where
    suffixes : tuple of str  File types the writer produces (lower case, with the dot); empty
        with ``folder=True``
    folder : bool  The output is a folder (created if missing)
    """

    option: str
    path: Path
    suffixes: tuple[str, ...] = ()
    folder: bool = False

    def files(self) -> list[Path]:
        """Every file written under this name: a CSV signal file also writes ``NAME.json``."""
        p = Path(self.path)
        if not self.folder and p.suffix.lower() == ".csv" and ".json" not in self.suffixes:
            return [p, p.with_suffix(".json")]
        return [p]


def sidecars(path: str | Path) -> list[Path]:
    """An input and the files read with it (a CSV run's metadata ``NAME.json``)."""
    p = Path(path)
    return [p, p.with_suffix(".json")] if p.suffix.lower() == ".csv" else [p]


def check(outputs: Iterable[Output | None], inputs: Iterable[str | Path | None] = ()) -> None:
    """Raise :class:`OutputError` if any output cannot be written safely; create nothing."""
    outputs = [o for o in outputs if o is not None and o.path is not None]
    read = [p for i in inputs if i is not None for p in sidecars(i)]
    seen: list[tuple[Output, Path]] = []
    for out in outputs:
        _check_one(out)
        for f in out.files():
            for i in read:
                if _same(f, i):
                    raise OutputError(f"{out.option} {out.path}: is the input {i} (the same file"
                                      f"{'' if Path(f) == Path(i) else ', through a link'}): "
                                      "choose another output name")
            for other, g in seen:
                if _same(f, g):
                    raise OutputError(f"{out.option} {out.path}: writes {f}, which "
                                      f"{other.option} {other.path} writes too: choose "
                                      "different names")
            seen.append((out, f))


def check_own_file(out: Output, marker: str, what: str, absent: str | None = None) -> None:
    """A file that a command replaces (``invert --out`` and ``--info``, ``simulate --out``) must
    be missing or an earlier output of that command: its metadata (Parquet key-value metadata,
    ``NAME.json`` beside a CSV, which is replaced with it, or a JSON output's own keys) holds
    ``marker`` and not ``absent``.
    Anything else there (a user's recording, another command's output) is refused, naming the
    option: it would be lost."""
    from scenarios.errors import SignalError
    from scenarios.signals import read_meta

    p = Path(out.path)
    files = [f for f in out.files() if f.is_file()]
    if not files:
        return
    held = p if p.is_file() else files[0]      # a CSV's metadata file left without its table
    try:
        if held == p:
            meta = read_meta(p)
        else:
            import json

            meta = json.loads(held.read_text())
    except (SignalError, OSError, ValueError):
        meta = None
    ours = isinstance(meta, dict) and marker in meta and (absent is None or absent not in meta)
    if not ours:
        has = "it has no key" if p.suffix.lower() == ".json" else "its metadata has no"
        raise OutputError(f"{out.option} {held}: exists and is not an earlier output of "
                          f"wagon-inverse {what} ({has} {marker}): it would be replaced; "
                          "choose another name or remove it yourself")


def check_own_output(out: Output, ours, what: str, how: str) -> None:
    """A file that a command replaces and whose own kind is known by its content, not by run-file
    metadata (``track --out`` and ``--plot``, ``compare --json``, ``calibrate --out``), must be
    missing or one that ``ours(path)`` recognises as that command's earlier output; ``how``
    says what it lacks. Anything else there (a user's wagon file, notes, a figure of their own)
    is refused, naming the option: it would be lost."""
    p = Path(out.path)
    if not p.is_file():
        return
    try:
        mine = bool(ours(p))
    except (WagonInverseError, OSError, ValueError, UnicodeError):
        mine = False
    if not mine:
        raise OutputError(f"{out.option} {p}: exists and is not an earlier output of "
                          f"wagon-inverse {what} ({how}): it would be replaced; choose another "
                          "name or remove it yourself")


def is_json_of_kind(path: Path, kind: str) -> bool:
    """``path`` is a JSON object whose ``kind`` is ``kind`` (``compare --json`` writes
    ``"kind": "compare"``)."""
    import json

    data = json.loads(path.read_text(encoding="utf-8"))
    return isinstance(data, dict) and data.get("kind") == kind


def _check_one(out: Output) -> None:
    p = Path(out.path)
    where = f"{out.option} {p}"
    if str(out.path) == "":
        raise OutputError(f"{out.option}: empty path")
    if not out.folder and isinstance(out.path, FolderPath):
        raise OutputError(f"{where}/: ends with '/', so it names a folder; {out.option} takes a "
                          "file name")
    if out.folder:
        if p.exists() and not p.is_dir():
            raise OutputError(f"{where}: exists and is not a folder")
        if p.is_dir() and not os.access(p, os.W_OK | os.X_OK):
            raise OutputError(f"{where}: folder is not writable")
        _writable_parent(where, p)
        return
    suffix = p.suffix.lower()
    if p.is_dir():
        raise OutputError(f"{where}: is a folder; {out.option} takes a file name ("
                          + " or ".join(out.suffixes or ("a file",)) + ")")
    if out.suffixes and suffix not in out.suffixes:
        raise OutputError(f"{where}: unknown file type {suffix or '(none)'!r}: use "
                          + " or ".join(out.suffixes))
    for f in out.files():
        if f.is_dir():
            raise OutputError(f"{out.option} {f}: is a folder, not a file")
        if f.exists() and not f.is_file():
            raise OutputError(f"{out.option} {f}: exists and is not a regular file")
    _writable_parent(where, p)


def _writable_parent(where: str, p: Path) -> None:
    """The nearest existing ancestor must be a folder this process may create files in."""
    parent = Path(os.path.abspath(p)).parent
    while not parent.exists():
        if parent.is_symlink():
            raise OutputError(f"{where}: {parent} is a broken link")
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{where}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{where}: folder {parent} is not writable")


def _same(a: Path, b: Path) -> bool:
    try:
        if os.path.exists(a) and os.path.exists(b):
            return os.path.samefile(a, b)
    except OSError:
        return False
    return os.path.realpath(a) == os.path.realpath(b)


def check_free_space(option: str, path: str | Path, need_bytes: float) -> None:
    """Refuse before any work when the disk that will hold ``path`` has less than
    ``need_bytes`` free (an estimate of what the command writes)."""
    import shutil

    p = Path(os.path.abspath(path))
    while not p.exists():
        p = p.parent
    try:
        free = shutil.disk_usage(p).free
    except OSError:  # pragma: no cover - cannot tell: the write itself will say
        return
    if free < need_bytes:
        raise OutputError(f"{option} {path}: about {need_bytes / 1e6:.3g} MB needed, "
                          f"{free / 1e6:.3g} MB free on its disk")


def check_replaceable(option: str, folder: str | Path) -> None:
    """A folder that will be replaced as a whole must be missing, empty or stamped by us, and
    not the current folder or one holding it."""
    p = Path(folder)
    if not p.exists():
        return
    if not p.is_dir():
        raise OutputError(f"{option} {p}: exists and is not a folder")
    here = Path.cwd().resolve()
    if p.resolve() == here or p.resolve() in here.parents:
        raise OutputError(f"{option} {p}: is the current folder or holds it: give a new "
                          "folder name (e.g. results)")
    if (p / STAMP).is_file() or not any(p.iterdir()):
        return
    raise OutputError(f"{option} {p}: exists and was not written by wagon-inverse (no {STAMP} "
                      "stamp): it would be replaced; choose a new folder or remove it yourself")


def check_resumable(option: str, folder: str | Path, marks: Iterable[str]) -> None:
    """A folder that a command writes into and resumes (``dataset --out``) must be missing,
    empty or hold one of ``marks`` (files only that command writes): it would otherwise write
    its own README.md or sweep.toml over a user's files."""
    p = Path(folder)
    if not p.is_dir() or not any(p.iterdir()):
        return
    marks = list(marks)
    if any((p / m).exists() for m in marks):
        return
    raise OutputError(f"{option} {p}: exists, is not empty and holds none of "
                      f"{', '.join(marks)}: not a folder this command wrote; choose a new "
                      "folder")


def stamp(folder: str | Path, what: str) -> None:
    """Mark ``folder`` as written by ``what`` (a command), so that a later run may replace it."""
    from scenarios.tomlio import atomic_write_bytes

    atomic_write_bytes(Path(folder) / STAMP,
                       f"written by wagon-inverse {what}; replaced by the next run into this "
                       "folder\n".encode())


_ERRNO_WORDS = {
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
    errno.EROFS: "read-only file system",
    errno.ENOSPC: "no space left on the device",
    errno.EDQUOT: "disk quota exceeded",
    errno.EISDIR: "is a folder, not a file",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
    errno.ENOENT: "no such file or folder",
    errno.EEXIST: "already exists",
    errno.ENAMETOOLONG: "name too long",
    errno.EMFILE: "too many open files",
    errno.EIO: "input/output error",
    errno.EXDEV: "on another file system",
}


def describe_os_error(exc: OSError) -> str:
    """One line for an :class:`OSError`: the path(s) and the problem in words."""
    words = _ERRNO_WORDS.get(exc.errno) or (exc.strerror or str(exc)).lower()
    paths = [p for p in (exc.filename, getattr(exc, "filename2", None)) if p]
    return f"{' -> '.join(str(p) for p in paths)}: {words}" if paths else words


class FolderLock:
    """An exclusive lock on a folder that a command writes into and resumes (``dataset --out``,
    a batch ``invert --out``): a second command on the same folder is refused at once instead
    of writing over the first one's manifest. Held through a lock file, :data:`LOCK_NAME`.

    The folder is made here where it is missing. When the block ends, however it ends (done,
    an error, Ctrl-C), the lock file is removed, and so is the folder (and any parents made
    with it) where this lock made it and the block left it empty: a batch whose scheduler
    could not be reached, or one stopped before its first file, left an empty folder holding
    only a stale ``.lock`` before. A folder that existed, or that holds anything else, is left
    as it is.

    The lock file is removed while it is still held, and a command that took it checks that
    the file it holds is still the one of that name (else it opens the new one): a second
    command that opened the old file just before it went cannot then hold a lock that nobody
    else sees.
    """

    def __init__(self, folder: str | Path, what: str, error: type[Exception] | None = None):
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self.what = what
        self.error = error or OutputError
        self.made: list[Path] = []

    def __enter__(self):
        self.made = [p for p in (self.folder, *self.folder.parents) if not p.exists()][::-1]
        self.folder.mkdir(parents=True, exist_ok=True)
        try:
            self.fh = self._take()
        except BaseException:
            self._remove_made()
            raise
        self.fh.seek(0)
        self.fh.truncate()
        self.fh.write(f"{os.getpid()}\n")
        self.fh.flush()
        return self

    def _take(self):
        """The open lock file, locked; refused where another command holds it."""
        while True:
            fh = open(self.path, "a+")
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.close()
                raise self.error(f"{self.folder}: another {self.what} is working on this "
                                 f"folder (lock file {LOCK_NAME} is held)") from None
            try:
                same = os.path.samestat(os.fstat(fh.fileno()), os.stat(self.path))
            except FileNotFoundError:
                same = False
            if same:
                return fh
            fh.close()         # its holder removed it as we opened it: take the new one

    def __exit__(self, *exc):
        try:
            self.path.unlink(missing_ok=True)
        except OSError:        # pragma: no cover - a folder made read-only meanwhile
            pass
        fcntl.flock(self.fh.fileno(), fcntl.LOCK_UN)
        self.fh.close()
        self._remove_made()
        return False

    def _remove_made(self) -> None:
        """Remove the folders this lock made, innermost first, as far as they are empty."""
        for p in reversed(self.made):
            try:
                p.rmdir()
            except OSError:    # not empty (the command's output), or gone: leave it
                return
        self.made = []


LOCK_NAME = ".lock"
