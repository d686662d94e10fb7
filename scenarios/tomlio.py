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


def read_toml(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: {not_a_file(path)}")
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None


def write_toml_atomic(path: str | Path, data: dict[str, Any]) -> None:
    import tomli_w

    atomic_write_bytes(path, tomli_w.dumps(data).encode())
