"""TOML reading with clear errors and writing (atomic, through :mod:`scenarios.atomic`)."""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from .atomic import (atomic_write_bytes, atomic_write_files,  # noqa: F401  (old import path)
                     make_dir_like_mkdir)
from .errors import ScenarioError, not_a_file

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


UTF8_BOM = b"\xef\xbb\xbf"


def read_toml(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: {not_a_file(path)}")
    raw = path.read_bytes()
    if raw.startswith(UTF8_BOM):
        raw = raw[len(UTF8_BOM):]   # an editor's byte-order mark (CSV files are read with one too)
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: not UTF-8 text ({exc.reason} at byte "
                            f"{exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None


def write_toml_atomic(path: str | Path, data: dict[str, Any]) -> None:
    import tomli_w

    atomic_write_bytes(path, tomli_w.dumps(data).encode())
