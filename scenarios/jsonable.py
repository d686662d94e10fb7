"""The one JSON coercer: numpy scalars and arrays, paths and tuples to plain JSON values."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def jsonable(x: Any, max_array: int | None = None, strict: bool = False) -> Any:
    """``x`` with every value JSON can hold as such (dict keys as strings).

    Parameters
    ----------
    max_array : int or None  Arrays larger than this become ``"array(shape)"`` (None: listed)
    strict : bool  An object of another type is a ``TypeError`` (else its ``str``)
    """
    if isinstance(x, dict):
        return {str(k): jsonable(v, max_array, strict) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v, max_array, strict) for v in x]
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    if isinstance(x, np.ndarray):
        if max_array is not None and x.size > max_array:
            return f"array{x.shape}"
        return x.tolist()
    if isinstance(x, (str, int, float, bool)) or x is None:
        return x
    if isinstance(x, Path):
        return str(x)
    if strict:
        raise TypeError(f"not JSON serialisable: {type(x)}")
    return str(x)
