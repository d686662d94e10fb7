"""Tie numba's on-disk caches of this package to its sources as a whole.

numba's ``cache=True`` keys a compiled kernel on its own source file only. A kernel that calls
a kernel of another file (the shared Zhai loop with a method's equations of motion, the warp
recursion with the wedge laws) keeps the old callee's machine code after only the callee's
file was edited: a silently wrong force until someone deletes ``__pycache__``. Here one
fingerprint of every source file of the package (and the numba and Python versions) is kept
beside the cache; when it differs, the package's cache files are removed before any kernel is
loaded. :func:`refresh` runs when :mod:`inverse` is first imported, before its kernels are
defined (kernels with an explicit signature load from the cache at definition)."""
from __future__ import annotations

import hashlib
import sys
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
MARKER = "wagon-inverse-sources.sha1"
CACHE_SUFFIXES = (".nbi", ".nbc")


def sources_fingerprint(package_dir: Path = PACKAGE_DIR) -> str:
    """SHA-1 over the relative paths and bytes of every ``*.py`` under ``package_dir``, and the
    numba and Python versions."""
    import numba

    h = hashlib.sha1(f"numba {numba.__version__} python {sys.version}".encode())
    for path in sorted(package_dir.rglob("*.py")):
        h.update(str(path.relative_to(package_dir)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _probe() -> None:
    """A function of this package's folder, for numba's cache locators."""


def cache_dir() -> Path | None:
    """The folder where numba keeps the cache of this package's kernels (its first locator that
    accepts a function of this folder: ``NUMBA_CACHE_DIR``, ``__pycache__``, the user's cache
    folder), or None if numba's locator interface is not the one known here."""
    from numba.core import caching

    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    for locator in getattr(impl, "_locator_classes", ()):
        try:
            found = locator.from_function(_probe, __file__)
        except Exception:                      # a locator that does not apply here
            continue
        if found is not None:
            return Path(found.get_cache_path())
    return None


def clear_if_stale(directory: Path, fingerprint: str) -> bool:
    """Remove the cache files in ``directory`` unless its marker holds ``fingerprint``; then
    write the marker. True if files were removed. A folder that cannot be written is left alone
    (numba cannot cache there either)."""
    marker = directory / MARKER
    try:
        if marker.read_text() == fingerprint:
            return False
    except OSError:
        pass
    removed = False
    try:
        for path in directory.iterdir():
            if path.suffix in CACHE_SUFFIXES:
                path.unlink(missing_ok=True)
                removed = True
        marker.write_text(fingerprint)
    except OSError:
        return removed
    return removed


def refresh() -> None:
    """Clear this package's numba caches if any of its sources changed since they were made."""
    directory = cache_dir()
    if directory is not None and directory.is_dir():
        clear_if_stale(directory, sources_fingerprint())
