"""One exception family for the whole toolkit.

Every error is raised where the bad value enters and names the field, the value and what was
expected, so that a user sees ``ScenarioError: track.depth_mm = -5.0: must be > 0`` and not a
traceback from inside numpy.
"""


class WagonInverseError(Exception):
    """Base class of every error this toolkit raises on purpose."""


class ScenarioError(WagonInverseError, ValueError):
    """A wagon, track, run or sweep definition is invalid."""


class SignalError(WagonInverseError, ValueError):
    """A signal table (measured or simulated) is unusable: a missing or non-finite column,
    a non-uniform or too coarse time base, an unknown channel name."""


class SimulationError(WagonInverseError, RuntimeError):
    """The forward model failed (diverged, solver error)."""


class InversionError(WagonInverseError, RuntimeError):
    """An inverse method's solution is unusable (diverged)."""


def not_a_file(path) -> str:
    """Why ``path``, which is not a regular file, cannot be read as one: a few words."""
    from pathlib import Path

    p = Path(path)
    if p.is_dir():
        return "is a folder, not a file"
    if p.is_symlink() and not p.exists():
        return "is a broken link"
    return "not a regular file" if p.exists() else "no such file"
