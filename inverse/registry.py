"""The registry of inverse methods.

Every module in :mod:`inverse.methods` declares its method(s) as :class:`Method` entries in a
module-level ``METHODS`` tuple: the name, the channels it needs and those it uses when present,
its option set (a frozen :class:`~inverse.options.Options` dataclass) and one
``estimate(inputs, wagon, options) -> Estimate``. :func:`methods` finds them; nothing outside
``inverse/`` lists method names (the command line, the reproduction, the datasets and the gate
read :data:`inverse.METHODS`).
"""
from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
from scipy import signal as sps

from scenarios import channels as ch
from scenarios.errors import ScenarioError

from .options import Options

FIRST_ROW_KEY = "record_first_row"
"""Metadata key of a window's first row in the record it comes from (a chunked inversion gives
it to every window; a method that draws noise by row of the record reads it)."""

RECORD_DETREND_KEY = "record_detrend"
"""Metadata key of what was taken off the accelerations over the whole record before a method
saw them, where the method was told not to detrend itself (a chunked inversion's windows and
fit pass, channels read late): ``{"rows": N}`` the straight line fitted over the record's N
rows, ``{"bias_rows": k}`` the mean of its first k rows (online). A method whose bands draw
noise by row of the record takes the same off its draws."""

SPEED_FACTOR_KEY = "record_speed_factor"
"""Metadata key of the factor a chunked inversion found for the whole record's speed (the
bogies' delay, ``speed_source="bogies"``), given to every window so that all scale the told
speed alike."""

SPEED_FACTOR_SOURCE_KEY = "record_speed_source"
"""Metadata key of where that factor came from (``speed_source``: "bogies" or "axles")."""

ALIGNMENT_KEY = "record_alignment"
"""Metadata key of the delays [s] a chunked inversion with ``align="measured"`` found for the
whole record's channels (:func:`inverse.checks.measure_alignment`, on its first rows), given to
every window so that all read the same channels late alike."""

RECORD_STEP_KEY = "record_time_step"
"""Metadata key of the whole record's time step [s] (its uniform grid's), for a part of a
record (a chunked inversion's windows, its first rows): its time base was judged whole
(:class:`scenarios.signals.TimeBaseCheck`), and the part is read at that step without judging
its own stamps again; judged on their own grid, jittered stamps lie up to twice as far off it
as off the record's, so a window could refuse what the whole file passed."""

FIT_PASS_KEY = "record_fit_pass"
"""Metadata key (true) of a chunked inversion's first pass (:class:`RecordFit`): only what it
fits and states about its memory (its ``info``) is used, not its forces, so a method may leave
out what only its forces' bands need."""

RECORD_SPEED_KEY = "record_speed"
"""Metadata key of the whole record's speed, for a window of a record whose ``speed_kmh``
column varies (a chunked inversion gives it to every window): ``mean_kmh`` and ``slowest_kmh``
of the whole record, ``distance_m`` run from the record's first row to the window's. A window
then uses the record's figures where the whole-file inversion does (the creepages and the
filters' corners at the mean speed, the drift high-pass at the slowest, the distance from the
record's start), so its forces are the whole file's."""


@dataclass(frozen=True)
class RecordFit:
    """What a method fits to a record as a whole (noise levels, model intensities), which a
    chunked inversion fits once, in a first pass, and gives to every window.

    Attributes
    ----------
    meta_key : str  Metadata key under which a window is given the fit (the ``fit`` entry of
        the first pass's ``info``)
    rows : callable  ``rows(n_rows, dt, options) -> (rows, stitched)``: the record's rows the
        fit is made on (increasing indices; None: all of them) and whether they are blocks
        put end to end (told to the method under ``stitched_key``); ``options`` the method's
        options with their defaults (a dict)
    bias_rows : callable  ``bias_rows(n_rows, dt, options) -> int or None``: where the method
        takes each channel's bias as the mean of the record's first rows (a causal mode), how
        many; None: the whole record's straight line (``detrend``)
    stitched_key : str  Metadata key (bool) of a fit record stitched from blocks
    fit_options : dict  Options of the first pass (e.g. no band draws)
    low_rate : callable or None  ``low_rate(dt, options) -> (columns, m)``: channels the fit
        needs over the whole record at a low rate (a drift's long periods), less the detrend
        line, decimated by m (:class:`Decimator`), which the first pass gathers while it reads
        and gives to the fit's inversion under ``low_rate_key`` (a dict: ``dt`` [s] and
        column -> array); None: none
    low_rate_key : str  Metadata key of that low-rate record
    """

    meta_key: str
    rows: Callable
    bias_rows: Callable
    stitched_key: str
    fit_options: dict = field(default_factory=dict)
    low_rate: Callable | None = None
    low_rate_key: str = ""


def _antialias(m: int) -> np.ndarray:
    """8th-order Butterworth low-pass at 0.4 of the rate reduced by ``m`` (second-order
    sections): −60 dB where what folds onto the lowest frequencies starts."""
    return sps.butter(8, 0.8 / m, output="sos")


class Decimator:
    """A record at 1 / m of its rate, fed block by block: each column through a causal
    anti-alias low-pass (:func:`_antialias`, its state carried from block to block), then
    every m-th row from the record's first. A whole record decimated at once (:func:`decimate`)
    gives the same rows."""

    def __init__(self, m: int, width: int):
        self.m = int(m)
        self.width = int(width)
        self.sos = _antialias(self.m) if self.m > 1 else None
        self.zi = (np.zeros((self.sos.shape[0], 2, self.width)) if self.sos is not None
                   else None)
        self.pos = 0
        self._out: list[np.ndarray] = []

    def add(self, x: np.ndarray) -> None:
        x = np.asarray(x, dtype=float).reshape(-1, self.width)
        if self.sos is not None:
            x, self.zi = sps.sosfilt(self.sos, x, axis=0, zi=self.zi)
        first = (-self.pos) % self.m
        # a copy: a view of every m-th row would keep the whole filtered block alive (a
        # 2-hour record's first pass held 0.66 GB of full-rate blocks for 35 MB of rows)
        self._out.append(x[first::self.m].copy())
        self.pos += x.shape[0]

    def result(self) -> np.ndarray:
        return (np.concatenate(self._out) if self._out else np.empty((0, self.width)))


def decimate(x: np.ndarray, m: int) -> np.ndarray:
    """:class:`Decimator` over the whole of ``x`` (n, k)."""
    x = np.asarray(x, dtype=float)
    d = Decimator(m, x.shape[1])
    d.add(x)
    return d.result()


@dataclass(frozen=True)
class Streaming:
    """How a method is inverted chunk by chunk (``validation.streaming``): a method that
    declares one is chunked with overlaps long enough for its memory; one that does not is
    inverted whole (its memory unknown to the chunker).

    Attributes
    ----------
    chunk_s : float or None  Its default chunk [s] (a method whose working memory per row is
        large); None: the chunker's default
    detrended : tuple of channel names  The channels its ``detrend`` option fits a straight line
        to over the whole record (the chunker fits it in a first pass over the file)
    fit : RecordFit or None  What it fits to the whole record; with one, the method also
        states its memory: ``info["memory_rates_per_s"]`` of the first pass (its models' decay
        rates, ``validation.streaming.fitted_overlaps``). Without: its memory is what the
        chunker derives from its options and inputs (a drift high-pass, a low-pass, the
        bogie model stepped on rail heights: ``validation.streaming.overlaps``)
    """

    chunk_s: float | None = None
    detrended: tuple[str, ...] = ch.ACC_CARBODY_Z + ch.ACC_CARBODY_Y
    fit: RecordFit | None = None


@dataclass
class Estimate:
    """What a method's ``estimate`` returns.

    Attributes
    ----------
    forces : dict  channel name (``force_*``) -> array (n,) [N]; the nest forces
        ``force_ss_z_*`` and wheel loads ``force_wr_z_*`` at least
    info : dict  what the method did (models, steps, cut-offs, ...), JSON-able values
    warnings : list of str  things the user should know about the result
    """

    forces: dict[str, np.ndarray] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def put(self, names, block: np.ndarray) -> None:
        """Store the columns of ``block`` (n, len(names)) under ``names``."""
        block = np.asarray(block, dtype=float)
        if block.ndim != 2 or block.shape[1] != len(names):
            raise ValueError(f"block of shape {block.shape} for {len(names)} channels")
        for m, name in enumerate(names):
            self.forces[name] = block[:, m]


@dataclass(frozen=True)
class Method:
    """One inverse method.

    Attributes
    ----------
    name : str  As the user writes it (``invert(..., method=name)``, ``--method``)
    estimate : callable  ``estimate(inputs, wagon, options) -> Estimate``
    options : type  Its frozen option dataclass (a subclass of :class:`Options`)
    required : tuple of channel names  Needed (missing or non-finite: an error)
    optional : tuple of channel names  Used when all of them are present (the lateral ones)
    extra : tuple of channel names  Also used when all of them are present, whatever
        ``lateral`` says (the axleboxes of ``kalman``)
    summary : str  One line for ``--help`` and the README
    origin : str  "paper" or "ours"
    order : int  Place in :data:`inverse.METHODS` (the paper's first)
    streaming : Streaming or None  How it is inverted chunk by chunk (None: whole)
    """

    name: str
    estimate: Callable
    options: type = Options
    required: tuple[str, ...] = ()
    optional: tuple[str, ...] = ()
    extra: tuple[str, ...] = ()
    summary: str = ""
    origin: str = "ours"
    order: int = 100
    streaming: Streaming | None = None

    def __post_init__(self):
        if not (isinstance(self.options, type) and issubclass(self.options, Options)):
            raise TypeError(f"method {self.name!r}: options must be an Options dataclass")

    def make_options(self, **kwargs) -> Options:
        """The method's option set from keyword arguments (unknown or bad ones named)."""
        return self.options.from_kwargs(self.name, **kwargs)


def _discover() -> dict[str, Method]:
    from . import methods as package

    found: dict[str, Method] = {}
    for mod in pkgutil.iter_modules(package.__path__):
        if mod.name.startswith("_"):
            continue
        module = importlib.import_module(f"{package.__name__}.{mod.name}")
        for m in getattr(module, "METHODS", ()):
            if m.name in found:
                raise RuntimeError(f"inverse method {m.name!r} declared twice "
                                   f"({module.__name__})")
            found[m.name] = m
    return dict(sorted(found.items(), key=lambda kv: (kv[1].order, kv[0])))


_REGISTRY = _discover()

METHODS: tuple[str, ...] = tuple(_REGISTRY)
"""Every method's name, the paper's first: the one list of methods."""


def get(name: str) -> Method:
    """The method called ``name``; an unknown name is an error listing the known ones."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ScenarioError(f"method = {name!r}: unknown; choose one of "
                            f"{', '.join(METHODS)}") from None
