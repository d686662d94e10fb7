"""Inverse wagon models: accelerations (+ speed, nominal wagon, rail heights) -> SS, PS and WR
forces. ``invert(signals, method=...)`` is the entry point; see :mod:`inverse.api`.

This package never imports ``forward`` (no inverse crime): it sees only what a measurement would
give. A test reads the imports of every module here to keep it so.
"""
from .api import METHODS, OPTIONS, InverseResult, check_inputs, invert

__all__ = ["invert", "InverseResult", "METHODS", "OPTIONS", "check_inputs"]
