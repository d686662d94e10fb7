"""Which compiled Exudyn module the truth model runs on.

Exudyn ships two builds of its core: the regular one and ``exudynCPPfast`` (no index range
checks, AVX2 vector extensions), which runs this wagon about 10 % faster
(``benchmarks/forward_speed.py`` prints both). The choice is made once per process, at the
first ``import exudyn``. :func:`load` asks for the fast build unless the caller has already
decided (``sys.exudynFast`` set, or the environment variable ``EXUDYN_MODULE``, e.g.
``EXUDYN_MODULE=regular``); Exudyn falls back to the regular build by itself where the CPU
lacks AVX2.
"""
from __future__ import annotations

import contextlib
import io
import os
import sys


def load():
    """Import and return ``exudyn``, preferring the fast build (see the module docstring)."""
    if "exudyn" in sys.modules:
        return sys.modules["exudyn"]
    if not hasattr(sys, "exudynFast") and "EXUDYN_MODULE" not in os.environ:
        sys.exudynFast = True
    with contextlib.redirect_stdout(io.StringIO()):   # its import banner, not our output
        import exudyn
    return exudyn


def is_fast() -> bool:
    """True if this process runs the fast build."""
    return "exudyn.exudynCPPfast" in sys.modules
