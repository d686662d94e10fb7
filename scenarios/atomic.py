"""Atomic file writing: a reader never sees half a file, a failed write leaves the old one."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path


def atomic_write_bytes(path: str | Path, data: bytes, fsync: bool = False) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder, then rename, so a
    reader never sees half a file. ``fsync`` flushes the data to disk before the rename (for an
    index that must survive a power loss). An :class:`OSError` names ``path``, not the
    temporary file."""
    atomic_write_files([(path, data)], fsync=fsync)


def atomic_write_files(files, fsync: bool = False) -> None:
    """Write several ``(path, bytes)`` at once: every temporary file first, then the renames,
    so that a full disk or an interrupt leaves the old files (all of them) in place."""
    temps: list[tuple[str, Path]] = []
    try:
        for path, data in files:
            path = Path(path)
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                                           suffix=".tmp")
                temps.append((tmp, path))
                with os.fdopen(fd, "wb") as fh:
                    fh.write(data)
                    if fsync:
                        fh.flush()
                        os.fsync(fh.fileno())
                os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600: give normal rights
            except OSError as exc:
                # name the file the user asked for, not the temporary one
                raise OSError(exc.errno, exc.strerror, str(path)) from None
        for tmp, path in temps:
            try:
                os.replace(tmp, path)
            except OSError as exc:
                raise OSError(exc.errno, exc.strerror, str(path)) from None
    except BaseException:
        for tmp, _ in temps:
            Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def make_dir_like_mkdir(path: str | Path) -> None:
    """Give a folder made by ``tempfile.mkdtemp`` (0700) the rights ``mkdir`` would give."""
    os.chmod(path, 0o777 & ~_umask())
