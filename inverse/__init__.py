"""Inverse wagon models: accelerations (+ speed, nominal wagon, rail heights) -> SS, PS and WR
forces. ``invert(signals, method=...)`` is the entry point (:mod:`inverse.api`); the methods are
registry entries (:mod:`inverse.registry`), one module each in :mod:`inverse.methods`, and
:data:`METHODS` is the one list of their names.

This package never imports ``forward`` (no inverse crime) nor ``validation``: it sees only what
a measurement would give. A test reads the imports of every module here to keep it so.
"""
from ._jitcache import refresh as _refresh_jit_caches

_refresh_jit_caches()       # before any kernel is defined: see inverse._jitcache

from .api import InverseResult, invert, options_of, prepare
from .inputs import Inputs
from .options import Options
from .registry import METHODS, Estimate, Method, get

__all__ = ["invert", "InverseResult", "METHODS", "Method", "Estimate", "Inputs", "Options",
           "get", "options_of", "prepare"]
