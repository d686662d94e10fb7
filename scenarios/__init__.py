"""What is run: the wagon (paper Appendix 1 + parameter sets), the track (Case 1, Case 2, FRA
spectra, files), speeds, sensors and noise, run and sweep definitions (TOML), and the shared
``Signals`` table and channel names."""
from .errors import ScenarioError, SignalError, SimulationError, WagonInverseError
from .runs import RunConfig, SweepConfig, load_any, load_run, load_sweep
from .sensors import SensorModel
from .signals import Signals
from .track import CrossLevel, TopSurfaceDip, Track, fra_track, read_track_csv
from .wagon import GRAVITY, WagonParameters

__all__ = [
    "ScenarioError", "SignalError", "SimulationError", "WagonInverseError", "RunConfig",
    "SweepConfig", "load_any", "load_run", "load_sweep", "SensorModel", "Signals", "CrossLevel",
    "TopSurfaceDip", "Track", "fra_track", "read_track_csv", "GRAVITY", "WagonParameters",
]
