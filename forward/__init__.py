"""forward/: the truth model. Scenario (wagon, track, speed) -> Exudyn 11-body wagon ->
noise-free signals (accelerations and true forces) as a :class:`scenarios.signals.Signals`.

The inverse models never import this package (no inverse crime).
"""
from .detail import ModelDetail
from .simulation import simulate, static_state

__all__ = ["simulate", "static_state", "ModelDetail"]
