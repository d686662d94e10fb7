"""The mismatch and sensor suite: the truth runs with what the inverse cannot know, and the
inverse is given the **nominal** wagon.

A *perturbation* changes the truth (wagon parameters, the forward model's details, its wedge
model form) or the measurement (noise, bias, drift, sampling rate, an accelerometer off its
spot, the speed the inverse is told) or the run (a speed varying during the record: braking).
Runs that share a truth share one simulation: a job is
one case (Case 1, Case 2, a Class 3 track at one speed, loaded or empty, a dipped joint) with
one truth
perturbation, and it inverts every measurement perturbation of that truth with every method.

Outputs (``run_suite``): ``robustness.json`` (metrics the gate reads: ``--thresholds``
``validation/thresholds_robustness.toml``), ``robustness.md`` (one table per method: rows the
perturbations, columns Case 1 WR, Case 2 PS and WR, the dipped joint's WR, Class 3 WU error
per speed, 95 % band coverage) and ``robustness.png`` (error against perturbation size).
"""
from __future__ import annotations

import dataclasses
import json
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from scenarios import channels as ch
from scenarios.errors import InversionError, ScenarioError, SignalError
from scenarios.runs import load_run, load_sweep, parse_run
from scenarios.signals import Signals
from scenarios.atomic import atomic_write_bytes
from scenarios.wagon import Body, WagonParameters

log = logging.getLogger(__name__)

CELL_ERRORS = (ScenarioError, SignalError, InversionError)
"""What ends one cell of a suite (a refused input, a diverged result, a prediction that cannot
be compared), not the suite; anything else is a bug and ends it."""


METHODS = {
    # report name: (inverse method, options)
    "kalman": ("kalman", {"axlebox": False}),
    "kalman_axlebox": ("kalman", {"axlebox": True}),
    "rigidbody": ("rigidbody", {}),
}
"""Methods the suite runs: ``kalman`` from car-body and sideframe accelerations only (no track
geometry, no axleboxes), ``kalman_axlebox`` with the axlebox accelerations too, and
``rigidbody`` (rail heights needed) for reference. Default options everywhere."""

SKIP_S = 0.5


@dataclass(frozen=True)
class Perturbation:
    """One row of the suite.

    Attributes
    ----------
    name : str  row label
    family : str  what is varied (one curve of the figure)
    size : float  signed size on the figure's axis (fraction for parameters, m/s² for noise ...)
    scales : dict  truth wagon parameters multiplied by these factors
    wagon : dict  truth wagon parameters replaced by these values
    carbody_mass : float  truth car-body mass factor (its inertias scale alike: payload)
    detail : dict  forward-model details (``forward.detail.ModelDetail``) replaced
    sensors : dict  ``scenarios.sensors.SensorModel`` fields of the measurement
    speed_factor : float  the inverse is told the speed times this
    offset_m : tuple (dx, dy)  the car-body accelerometer b1l sits this far from its nominal
        spot [m] (its signal is the rigid car body's acceleration there)
    braking : dict  the truth brakes: ``speed_kmh`` at the start, ``final_speed_kmh``,
        ``deceleration_ms2`` and ``irregularity_speed_kmh``, the speed at which the wagon's
        front axle reaches a Case 1/2 irregularity (the irregularity is moved there); the
        Class 3 track is run only at the starting speed (see :meth:`applies`)
    speed_column : bool  False: the inverse is told only the record's mean speed (a braking
        record without its ``speed_kmh`` column)
    told : dict  the inverse's wagon parameters replaced by these values (what it is told,
        right or wrong: e.g. the wedge type)
    speed_source : str  the inverse's ``speed_source`` ("bogies": the told speed scaled to the
        bogies' delay)
    late_s : dict  channel-name prefix → seconds its channels are stamped late (a logger out of
        sync: the reading stamped t is the motion at t − late_s)
    gain : dict  channel → factor its reading is multiplied by (a wrong sensitivity)
    warns : str  a fault row: the words of the input check's warning that must name it; each
        cell records whether the inverse's warnings hold them (``warned``)
    align : str  the inverse's ``align`` ("measured": the channels the sync check finds late
        read that much later); each cell records the delays applied (``aligned_s``)
    """

    name: str
    family: str
    size: float = 0.0
    scales: dict = field(default_factory=dict)
    wagon: dict = field(default_factory=dict)
    carbody_mass: float = 1.0
    detail: dict = field(default_factory=dict)
    sensors: dict = field(default_factory=dict)
    speed_factor: float = 1.0
    offset_m: tuple[float, float] = (0.0, 0.0)
    braking: dict = field(default_factory=dict)
    speed_column: bool = True
    told: dict = field(default_factory=dict)
    speed_source: str = "told"
    late_s: dict = field(default_factory=dict)
    gain: dict = field(default_factory=dict)
    warns: str = ""
    align: str = "none"

    @property
    def truth_key(self) -> str:
        """Perturbations with the same key share one truth simulation."""
        return json.dumps([self.scales, self.wagon, self.carbody_mass, self.detail,
                           self.braking], sort_keys=True)

    def applies(self, case: "Case") -> bool:
        """Whether the row is run on ``case``: all of them, but a braking row only on the
        loaded wagon's Class 3 track at its starting speed (its column in the tables)."""
        return (not self.braking or case.kind != "class3"
                or (case.load == "loaded" and case.speed_kmh == self.braking["speed_kmh"]))

    def truth_run(self, run, case: "Case"):
        """The case's run as this row's truth runs it (a braking row: the speed profile, and a
        Case 1/2 irregularity where the wagon has slowed to ``irregularity_speed_kmh``)."""
        if not self.braking:
            return run
        b = self.braking
        changes = {k: b[k] for k in ("speed_kmh", "final_speed_kmh", "deceleration_ms2")}
        if case.kind in ("case1", "case2", "joint"):
            v0, v = b["speed_kmh"] / 3.6, b["irregularity_speed_kmh"] / 3.6
            changes["track.start_m"] = (v0 * v0 - v * v) / (2.0 * b["deceleration_ms2"])
        return run.with_changes(**changes)


def _p(name, family, size, **kw) -> Perturbation:
    return Perturbation(name, family, size, **kw)


NOMINAL = _p("nominal", "nominal", 0.0)

BRAKING = {"speed_kmh": 80.0, "final_speed_kmh": 40.0, "deceleration_ms2": 1.0,
           "irregularity_speed_kmh": 60.0}
"""The braking row: 80 → 40 km/h at 1 m/s² (a freight wagon's emergency braking) from the
start of the record; Case 1 and 2 meet their irregularity at 60 km/h, 108 m into the braking
(the nominal rows run them at 60 km/h throughout); the Class 3 track is run from 80 km/h (its
80 km/h column): 185 m of braking, then 40 km/h."""
BRAKING_ROW = "braking 80 → 40 km/h"
BRAKING_MEAN_ROW = "braking 80 → 40 km/h, mean speed only"
"""The same truth, the inverse told only the record's mean speed: the error of ignoring the
speed per sample."""

FLEXIBLE_TRACK_ROW = "track flexible (truth)"
"""The truth on a flexible track (``detail.track = "flexible"``: rail, sleeper and ballast under
each wheel, 1.57 mm static deflection); the inverse is not told."""

CARBODY_LATE_ROW = "fault: car body 0.1 s late"
AXLEBOX_LATE_ROW = "fault: axleboxes 0.02 s late"
SIDEFRAME_GAIN_ROW = "fault: sideframe b1l gain x2"
BOGIE_LOGGER_LATE_ROW = "fault: bogie 2's logger 0.05 s late"
CARBODY_END_LATE_ROW = "fault: car body's bogie-2 end 0.05 s late"
ALIGNED = ", aligned"
"""The suffix of a sync fault's row inverted with ``align="measured"``: the delays the sync
check measures applied."""
"""Sensor faults (:data:`FAULT_ROWS`): the car-body channels' logger 0.1 s behind the others',
the axleboxes' 0.02 s, one sideframe channel read twice too large, a logger per bogie with
bogie 2's (its car-body corners, sideframes, axleboxes) 0.05 s behind bogie 1's, a logger per
car-body end with the bogie-2 end's (its corners and lateral channel) 0.05 s behind."""

SPEED_FROM_BOGIES_ROW = "speed -2 %, speed from the bogies"
"""Told 2 % slow (an odometer on worn wheels), the inverse takes the speed from the bogies'
delay (``speed_source="bogies"``)."""
SPEED_FROM_AXLES_ROW = "speed -2 %, speed from the axles"
"""The same, the speed from each bogie's two axles' delay (``speed_source="axles"``: the
record's axleboxes)."""

CONSTANT_KNOWN_ROW = "wedge type constant, inverse told"
CONSTANT_SWAP_ROW = "wedge type swapped (truth variable, inverse constant)"
"""The constant-wedge truth with the inverse told its wedge type, and the reverse: the nominal
(variable) truth with the inverse told constant wedges."""

PERTURBATIONS = (
    NOMINAL,
    _p("wedge friction -30 %", "wedge friction", -0.3, scales={"wedge_friction_ratio": 0.7}),
    _p("wedge friction +30 %", "wedge friction", 0.3, scales={"wedge_friction_ratio": 1.3}),
    _p("wedge type constant", "wedge form", 1.0, wagon={"wedge_type": "constant"}),
    _p(CONSTANT_KNOWN_ROW, "wedge form, known", 1.0, wagon={"wedge_type": "constant"},
       told={"wedge_type": "constant"}),
    _p(CONSTANT_SWAP_ROW, "wedge form, swapped", -1.0, told={"wedge_type": "constant"}),
    _p("wedge regularised (viscous at small velocity)", "wedge form", 2.0,
       detail={"wedge_law": "bristle", "wedge_regularisation_velocity": 0.01}),
    _p("nest stiffness -10 %", "nest stiffness", -0.1, scales={"nest_vertical_stiffness": 0.9}),
    _p("nest stiffness +10 %", "nest stiffness", 0.1, scales={"nest_vertical_stiffness": 1.1}),
    _p("primary roll x0.3", "primary roll stiffness", -0.7,
       scales={"primary_roll_stiffness": 0.3}),
    _p("primary roll x3", "primary roll stiffness", 2.0, scales={"primary_roll_stiffness": 3.0}),
    _p("primary roll none", "primary roll stiffness", -1.0,
       wagon={"primary_roll_stiffness": 0.0}),
    _p("centre-bowl damping x0.3", "centre bowl", -0.7,
       detail={"centre_bowl_yaw_damping": 1.5e4, "centre_bowl_damping": 6e4}),
    _p("centre-bowl damping x3", "centre bowl", 2.0,
       detail={"centre_bowl_yaw_damping": 1.5e5, "centre_bowl_damping": 6e5}),
    _p("side-bearer clearance 3 mm", "side bearer", -0.5, wagon={"side_bearer_clearance": 0.003}),
    _p("side-bearer clearance 12 mm", "side bearer", 1.0, wagon={"side_bearer_clearance": 0.012}),
    # the centre plate's radius (assumed: a 14-inch plate) sets where the bolster starts to
    # rock on it (half its load times the radius) and how far it rocks before a side bearer
    # closes; the truth's plate bears on four rim points, the inverse's on a ring
    _p("centre-bowl radius 0.15 m", "centre-bowl radius", -0.16,
       detail={"centre_bowl_radius": 0.15}),
    _p("centre-bowl radius 0.21 m", "centre-bowl radius", 0.18,
       detail={"centre_bowl_radius": 0.21}),
    # the truth's rails on Zhai's ballasted track under each wheel (the inverse assumes rigid
    # rails, or, kalman, estimates the rail under the wheel from the accelerations)
    _p(FLEXIBLE_TRACK_ROW, "track", 1.0, detail={"track": "flexible"}),
    _p("car-body mass -5 %", "car-body mass", -0.05, carbody_mass=0.95),
    _p("car-body mass +5 %", "car-body mass", 0.05, carbody_mass=1.05),
    _p("noise 0.02 m/s²", "noise", 0.02, sensors={"noise_rms": 0.02}),
    _p("noise 0.05 m/s²", "noise", 0.05, sensors={"noise_rms": 0.05}),
    _p("noise 0.1 m/s²", "noise", 0.10, sensors={"noise_rms": 0.10}),
    _p("bias 0.05 m/s²", "bias", 0.05, sensors={"bias": 0.05}),
    _p("noise 0.05 + bias 0.05 m/s²", "noise + bias", 0.05,
       sensors={"noise_rms": 0.05, "bias": 0.05}),
    _p("drift 0.02 m/s²", "drift", 0.02, sensors={"drift_rms": 0.02}),
    _p("200 Hz sampling", "sampling", 200.0, sensors={"sample_rate_hz": 200.0}),
    _p("accelerometer 0.2 m off (x)", "sensor position", 0.2, offset_m=(0.2, 0.0)),
    _p("accelerometer 0.2 m off (y)", "sensor position", 0.2, offset_m=(0.0, -0.2)),
    _p("speed -2 %", "speed", -0.02, speed_factor=0.98),
    _p("speed +2 %", "speed", 0.02, speed_factor=1.02),
    _p(SPEED_FROM_BOGIES_ROW, "speed, from the bogies", -0.02, speed_factor=0.98,
       speed_source="bogies"),
    _p(SPEED_FROM_AXLES_ROW, "speed, from the axles", -0.02, speed_factor=0.98,
       speed_source="axles"),
    _p(BRAKING_ROW, "braking", 40.0, braking=BRAKING),
    _p(BRAKING_MEAN_ROW, "braking, mean speed", 40.0, braking=BRAKING, speed_column=False),
    # sensor faults the input checks must name (the forces are off: the row shows by how much,
    # and whether the user was told)
    _p(CARBODY_LATE_ROW, "fault: sync", 0.1, late_s={"acc_carbody_": 0.1},
       warns="channels are not in sync"),
    _p(AXLEBOX_LATE_ROW, "fault: sync", 0.02, late_s={"acc_axlebox_": 0.02},
       warns="channels are not in sync"),
    _p(SIDEFRAME_GAIN_ROW, "fault: gain", 2.0, gain={"acc_sideframe_z_b1l": 2.0},
       warns="gain looks off"),
    _p(BOGIE_LOGGER_LATE_ROW, "fault: sync", 0.05,
       late_s={p: 0.05 for p in ("acc_carbody_z_b2", "acc_carbody_y_b2", "acc_sideframe_z_b2",
                                 "acc_sideframe_y_b2", "acc_axlebox_z_w3",
                                 "acc_axlebox_z_w4")},
       warns="sync"),     # the roll's delay, or the speed check's (a symmetric record)
    _p(CARBODY_END_LATE_ROW, "fault: sync", 0.05,
       late_s={p: 0.05 for p in ("acc_carbody_z_b2", "acc_carbody_y_b2")},
       warns="channels are not in sync"),
)
# each sync fault again with the inverse aligning the channels it finds late
PERTURBATIONS += tuple(dataclasses.replace(p, name=p.name + ALIGNED, family=p.family + ALIGNED,
                                           warns="", align="measured")
                       for p in PERTURBATIONS if p.late_s)
"""The full suite."""

FAULT_ROWS = (CARBODY_LATE_ROW, AXLEBOX_LATE_ROW, SIDEFRAME_GAIN_ROW, BOGIE_LOGGER_LATE_ROW,
              CARBODY_END_LATE_ROW)
ALIGNED_ROWS = tuple(p.name for p in PERTURBATIONS if p.align != "none")

QUICK = ("nominal", "wedge friction +30 %", "wedge regularised (viscous at small velocity)",
         "primary roll x3", "car-body mass +5 %", "noise 0.05 + bias 0.05 m/s²",
         "accelerometer 0.2 m off (x)", "speed +2 %", BRAKING_ROW, BRAKING_MEAN_ROW,
         BOGIE_LOGGER_LATE_ROW, BOGIE_LOGGER_LATE_ROW + ALIGNED)
"""The quick suite's rows (CI-sized)."""

QUICK_METHODS = ("kalman", "rigidbody")

CLASS3_SPEEDS_KMH = (10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0)
QUICK_CLASS3_SPEEDS_KMH = (40.0, 80.0)
QUICK_CLASS3_LENGTH_M = 150.0
"""The quick suite's Class 3 track: the first 150 m of Table 1's realisation."""
EMPTY_CLASS3_SPEEDS_KMH = (40.0, 80.0)
"""The empty wagon on that 150 m (full suite only): at 80 km/h the truth lifts a wheel."""


JOINT_TRACK = {"track.length_m": 5.0, "track.depth_mm": 15.0, "track.shape": "triangle"}
"""The suite's dipped joint: Case 1's dip made a triangle, 5 m long and 15 mm deep. Its three
kinks are rail impacts, which ring the wheelsets at ~190 Hz on their Hertz contacts (axleboxes
±150 m/s², sideframes ±30 m/s²): what the smooth Case 1 dip never shows."""

JOINT_SPEED_KMH = 30.0
"""The joint's speed: the slowest of the held-out runs' impacts, where the ring is longest
against the passage."""


@dataclass(frozen=True)
class Case:
    """A truth scenario: ``kind`` "case1" | "case2" | "class3" | "joint" (:data:`JOINT_TRACK`),
    load, speed."""

    kind: str
    load: str = "loaded"
    speed_kmh: float = 60.0
    track_length_m: float | None = None

    @property
    def key(self) -> str:
        base = self.kind if self.kind != "class3" else f"class3_{self.speed_kmh:g}"
        return base if self.load == "loaded" else f"{base}_empty"

    def run(self):
        if self.kind in ("case1", "case2"):
            run = load_run(self.kind)
        elif self.kind == "joint":
            run = load_run("case1").with_changes(**JOINT_TRACK)
        else:
            run = load_sweep("table1").base
            if self.track_length_m:
                run = run.with_changes(**{"track.length_m": self.track_length_m})
        return run.with_changes(**{"speed_kmh": self.speed_kmh, "wagon.load": self.load,
                                   "name": self.key})


CASE_KINDS = ("case1", "case2", "case1_empty", "case2_empty", "class3", "class3_empty",
              "joint")
"""What ``cases`` (and ``robustness --case``) selects from: Case 1 / Case 2 loaded or empty,
the Class 3 track (every speed of the suite), the empty wagon on its first 150 m, the dipped
joint (:data:`JOINT_TRACK`)."""


def cases(quick: bool, kinds=None) -> list[Case]:
    """The suite's truth scenarios (``kinds``: only those of :data:`CASE_KINDS` named)."""
    if kinds is not None:
        unknown = sorted(set(kinds) - set(CASE_KINDS))
        if unknown:
            raise ScenarioError(f"robustness case {unknown[0]!r}: unknown; cases: "
                                + ", ".join(CASE_KINDS))
    if quick:
        out = ([Case("case1"), Case("case2")]
               + [Case("class3", speed_kmh=v, track_length_m=QUICK_CLASS3_LENGTH_M)
                  for v in QUICK_CLASS3_SPEEDS_KMH]
               + [Case("joint", speed_kmh=JOINT_SPEED_KMH)])
    else:
        out = ([Case("case1"), Case("case2"), Case("case1", "empty"), Case("case2", "empty")]
               + [Case("class3", speed_kmh=v) for v in CLASS3_SPEEDS_KMH]
               + [Case("class3", "empty", v, QUICK_CLASS3_LENGTH_M)
                  for v in EMPTY_CLASS3_SPEEDS_KMH]
               + [Case("joint", speed_kmh=JOINT_SPEED_KMH)])
    chosen = [c for c in out if kinds is None
              or (c.kind if c.load == "loaded" else f"{c.kind}_empty") in kinds]
    if not chosen:
        raise ScenarioError(f"robustness case {', '.join(kinds)}: not in the "
                            f"{'quick' if quick else 'full'} suite (the quick one has case1, "
                            "case2 and class3)")
    return chosen


REPORT_ROWS = ("nominal", "noise 0.05 + bias 0.05 m/s²", "accelerometer 0.2 m off (x)",
               "car-body mass +5 %", "primary roll x3", BRAKING_ROW, BOGIE_LOGGER_LATE_ROW,
               BOGIE_LOGGER_LATE_ROW + ALIGNED)
"""The rows of ``reproduce``'s robustness section by default (on the quick suite's cases):
nominal, noise + bias, a sensor off its spot, payload, primary roll, braking, and a sensor
fault the checks must name (a logger per bogie out of sync), also with the inverse aligning
the channels it finds late."""


def perturbations(quick: bool, rows=None) -> list[Perturbation]:
    """The suite's rows (``rows``: only those named, in the suite's order)."""
    if rows is not None:
        unknown = sorted(set(rows) - {p.name for p in PERTURBATIONS})
        if unknown:
            raise ScenarioError(f"robustness row {unknown[0]!r}: unknown; rows: "
                                + ", ".join(p.name for p in PERTURBATIONS))
    return [p for p in PERTURBATIONS if (not quick or p.name in QUICK)
            and (rows is None or p.name in rows)]


# --- one job: one truth, all its measurement perturbations, all methods ---------------------
@dataclass
class SuiteJob:
    case: Case
    truth: list[Perturbation]        # share one truth (same truth_key); first one defines it
    methods: tuple[str, ...]
    nominal: dict | None = None      # WagonParameters.to_dict() the inverse gets (None: nominal)


def truth_wagon(run, p: Perturbation) -> WagonParameters:
    w = run.build_wagon()
    changes = dict(p.wagon)
    changes.update({k: getattr(w, k) * f for k, f in p.scales.items()})
    if p.carbody_mass != 1.0:
        name = "carbody_loaded" if w.load == "loaded" else "carbody_empty"
        b = getattr(w, name)
        f = p.carbody_mass
        changes[name] = Body(b.mass * f, b.ixx * f, b.iyy * f, b.izz * f, b.z)
    return w.replace(**changes) if changes else w


def _simulate(run, wagon: WagonParameters, detail_changes: dict) -> Signals:
    """The truth with a wagon that differs from the run file's (the run's wagon builder is
    bypassed, nothing else changes)."""
    import forward
    from forward.detail import ModelDetail

    class _Run:
        def __init__(self, run, wagon):
            self._run, self._wagon = run, wagon

        def __getattr__(self, name):
            return getattr(self._run, name)

        def build_wagon(self):
            return self._wagon

        def resolved_duration(self, wagon=None, track=None):
            return self._run.resolved_duration(self._wagon, track)

    import contextlib
    import io

    # the regularised wedge makes Exudyn note on stdout that the wedges' data nodes go unused
    with contextlib.redirect_stdout(io.StringIO()):
        return forward.simulate(_Run(run, wagon),
                                detail=ModelDetail().replace(**detail_changes))


def told_wagon(nominal: WagonParameters, p: Perturbation) -> WagonParameters:
    """The wagon the inverse is given for row ``p``: the nominal (or calibrated) one with the
    row's ``told`` values."""
    return nominal.replace(**p.told) if p.told else nominal


def moved_sensors(signals: Signals, wagon: WagonParameters,
                  offsets: dict[str, tuple[float, float]]) -> Signals:
    """Car-body vertical accelerometers moved off their spots: ``offsets`` maps a sensor
    (b1l … b2r) to its (dx, dy) [m]; its signal becomes the rigid car body's vertical
    acceleration there, interpolated linearly along x towards the other bogie's sensor on its
    side and along y towards the other side's sensor on its bogie (exact for a rigid body,
    whose vertical acceleration is affine in x and y)."""
    d = signals.data.copy()
    a = {p: d[f"acc_carbody_z_{p}"].to_numpy(float) for p in ch.BOGIE_SIDES}
    for p, (dx, dy) in offsets.items():
        b, side = int(p[1]) - 1, p[2]
        along_x = f"b{2 - b}{side}"                          # the other bogie, same side
        along_y = f"b{b + 1}{'r' if side == 'l' else 'l'}"   # the same bogie, other side
        span_x = wagon.bogie_x[1 - b] - wagon.bogie_x[b]
        span_y = 2 * wagon.sideframe_y * (-1.0 if side == "l" else 1.0)
        d[f"acc_carbody_z_{p}"] = (a[p] + dx / span_x * (a[along_x] - a[p])
                                   + dy / span_y * (a[along_y] - a[p]))
    return Signals(d, dict(signals.meta))


def offset_sensor(signals: Signals, wagon: WagonParameters, dx: float, dy: float) -> Signals:
    """The car-body accelerometer b1l moved by (dx, dy) [m] (:func:`moved_sensors`)."""
    return moved_sensors(signals, wagon, {"b1l": (dx, dy)})


def faulty(signals: Signals, late_s: dict, gain: dict) -> Signals:
    """``signals`` with the channels of each prefix in ``late_s`` stamped that many seconds
    late (read at t − late_s, :func:`scenarios.delay.read_late`; the first value held) and each
    channel in ``gain`` multiplied."""
    from scenarios.delay import read_late

    d = signals.data.copy()
    for prefix, delay in late_s.items():
        for c in d.columns:
            if c.startswith(prefix):
                d[c] = read_late(d[c].to_numpy(), -delay / signals.dt)
    for c, factor in gain.items():
        if c in d.columns:
            d[c] = d[c] * factor
    return Signals(d, dict(signals.meta))


def run_suite_job(job: SuiteJob) -> dict[str, Any]:
    """Simulate one truth; measure, invert and compare every perturbation of it."""
    import inverse
    from validation import metrics, pipeline

    logging.getLogger("inverse").setLevel(logging.ERROR)
    p0 = job.truth[0]
    run = p0.truth_run(job.case.run(), job.case)
    wagon = truth_wagon(run, p0)
    nominal = (WagonParameters.from_dict(job.nominal) if job.nominal
               else WagonParameters().with_load(run.wagon.load))
    t0 = time.perf_counter()
    truth = _simulate(run, wagon, p0.detail)
    out: dict[str, Any] = {"case": job.case.key, "forward_s": time.perf_counter() - t0,
                           "rows": {}}
    q0 = wagon.static_wheel_load
    wu_true = max(metrics.wheel_unloading(truth[c], q0) for c in ch.FORCE_WR_Z)
    for p in job.truth:
        sensors = run.build_sensors()
        sensors = dataclasses.replace(sensors, seed=1, **p.sensors)
        measured = pipeline.measured_inputs(sensors.apply(truth))
        if p.offset_m != (0.0, 0.0):
            measured = offset_sensor(measured, wagon, *p.offset_m)
        if p.speed_factor != 1.0:
            measured.meta["speed_kmh"] = measured.meta["speed_kmh"] * p.speed_factor
        if p.late_s or p.gain:
            measured = faulty(measured, p.late_s, p.gain)
        if not p.speed_column and "speed_kmh" in measured.columns:
            measured = Signals(measured.data.drop(columns=["speed_kmh"]),
                               {**measured.meta, "speed_kmh": measured.speed_kmh})
        row: dict[str, Any] = {}
        told = told_wagon(nominal, p)
        for name in job.methods:
            method, options = METHODS[name]
            t1 = time.perf_counter()
            try:
                res = inverse.invert(measured, method=method, wagon=told,
                                     speed_source=p.speed_source, align=p.align, **options)
                rows = metrics.compare(truth, res.forces, skip_s=SKIP_S, q0=q0)
            except CELL_ERRORS as exc:
                # a refused input, a diverged result or a prediction that cannot be compared:
                # that method's cell, not the suite
                row[name] = {"error": str(exc)}
                continue
            s = metrics.summarise(rows)
            wu_pred = max(r["wu_pred"] for r in rows.values() if "wu_pred" in r)
            row[name] = {"wr_peak_error_max": s["wr_peak_error_max"],
                         "ps_peak_error_max": s["ps_peak_error_max"],
                         "ss_peak_error_max": s["ss_peak_error_max"],
                         "wu_true": wu_true, "wu_pred": wu_pred,
                         "wu_error": (wu_true - wu_pred) / wu_true if wu_true else math.nan,
                         "coverage95": s.get("wr_coverage95_min"),
                         "wall_s": time.perf_counter() - t1}
            if p.warns:
                row[name]["warned"] = any(p.warns in w for w in res.warnings)
            if p.align != "none":
                row[name]["aligned_s"] = res.info.get("alignment_s", {})
        out["rows"][p.name] = row
    return out


# --- the suite -------------------------------------------------------------------------------
def jobs(quick: bool, methods=tuple(METHODS), nominal: WagonParameters | None = None,
         rows=None, kinds=None) -> list[SuiteJob]:
    out = []
    groups: dict[str, list[Perturbation]] = {}
    for p in perturbations(quick, rows):
        groups.setdefault(p.truth_key, []).append(p)
    for case in cases(quick, kinds):
        for ps in groups.values():
            if not ps[0].applies(case):
                continue
            nom = nominal.with_load(case.load).to_dict() if nominal is not None else None
            out.append(SuiteJob(case, ps, tuple(methods), nom))
    # longest first (Class 3 at low speed), so that the pool ends together
    out.sort(key=lambda j: -(1.0 / j.case.speed_kmh if j.case.kind == "class3" else 0.0))
    return out


def collect(results: list[dict], quick: bool, methods, names=None) -> dict[str, Any]:
    """metrics: methods → perturbation → {case1_wr, case2_ps, case2_wr, class3_wu{speed},
    coverage95, …}, plus the worst of each over the perturbations."""
    by_case: dict[str, dict] = {r["case"]: {} for r in results}
    for r in results:
        by_case[r["case"]].update(r["rows"])
    m: dict[str, Any] = {"quick": quick, "methods": {}}
    for name in methods:
        rows: dict[str, dict] = {}
        for p in perturbations(quick, names):
            row: dict[str, Any] = {"family": p.family, "size": p.size}
            wu: dict[str, float] = {}
            empty_wu: dict[str, float] = {}
            cover = []
            for case, per in by_case.items():
                res = per.get(p.name, {}).get(name)
                if res and "error" in res:
                    row.setdefault("errors", {})[case] = res["error"]
                if not res or "error" in res:
                    continue
                if "warned" in res:
                    row.setdefault("warned_cases", {})[case] = bool(res["warned"])
                if res.get("coverage95") is not None:
                    if case == "joint":   # its own figure: the impacts' ring, unseen
                        row["joint_coverage95"] = res["coverage95"]  # without axleboxes
                    else:
                        cover.append(res["coverage95"])
                    if case in ("case1", "case2"):
                        row[f"{case}_coverage95"] = res["coverage95"]
                if case.startswith("class3_"):
                    speed = case.split("_")[1]
                    if case.endswith("_empty"):
                        empty_wu[speed] = res["wu_error"]
                        row[f"class3_{speed}_empty_wr"] = res["wr_peak_error_max"]
                    else:
                        wu[speed] = res["wu_error"]
                    continue
                row[f"{case}_wr"] = res["wr_peak_error_max"]
                row[f"{case}_ps"] = res["ps_peak_error_max"]
            row["class3_wu"] = wu
            if "warned_cases" in row:
                row["warned"] = (sum(row["warned_cases"].values())
                                 / len(row["warned_cases"]))
            if empty_wu:
                row["class3_empty_wu"] = empty_wu
            if cover:
                row["coverage95_min"] = min(cover)
                row["coverage95_max"] = max(cover)
            rows[p.name] = row
        worst: dict[str, float] = {}
        warned = [r["warned"] for r in rows.values() if "warned" in r]
        if warned:
            worst["fault_warned_min"] = min(warned)
        # the worst over what a method should survive: a sensor fault is for the checks
        all_rows = rows
        rows = {k: r for k, r in rows.items() if not r["family"].startswith("fault")}
        for key in ("case1_wr", "case2_ps", "case2_wr", "case1_empty_wr", "case2_empty_wr",
                    "joint_wr"):
            vals = [r[key] for r in rows.values() if key in r]
            if vals:
                worst[key] = max(vals)
        joint_cover = [r["joint_coverage95"] for r in rows.values() if "joint_coverage95" in r]
        if joint_cover:
            worst["joint_coverage95_min"] = min(joint_cover)
        for key in ("class3_wu", "class3_empty_wu"):
            wus = [v for r in rows.values() for v in r.get(key, {}).values()]
            if wus:
                worst[f"{key}_abs"] = max(abs(v) for v in wus)
        covs = [r["coverage95_min"] for r in rows.values() if "coverage95_min" in r]
        if covs:
            worst["coverage95_min"] = min(covs)
            worst["coverage95_max"] = max(r["coverage95_max"] for r in rows.values()
                                          if "coverage95_max" in r)
        nom = rows.get("nominal", {})
        nb = rows.get("noise 0.05 + bias 0.05 m/s²", {})
        for case in ("case1", "case2"):
            k = f"{case}_wr"
            if k in nom and k in nb and nom[k] > 0:
                worst[f"{case}_noise_bias_ratio"] = nb[k] / nom[k]
        m["methods"][name] = {"rows": all_rows, "worst": worst}
    return m


def _pct(x) -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:.2f} %"


def render(m: dict) -> str:
    lines = ["# Robustness suite" + (" (quick)" if m["quick"] else ""), "",
             "Truth with the perturbation, inverse with the nominal wagon and default options. "
             "Case columns: worst peak error over all wheels (min and max); Class 3: wheel "
             "unloading error (true − predicted)/true per speed (the empty wagon on its first "
             "150 m: also the worst WR peak error); coverage: fraction of true "
             "wheel loads inside the 95 % band (worst wheel; min–max over the cases; then Case 1 "
             "and Case 2 alone).", ""]
    for name, mm in m["methods"].items():
        rows = mm["rows"]
        speeds = sorted({s for r in rows.values() for s in r["class3_wu"]}, key=float)
        empty = sorted({s for r in rows.values() for s in r.get("class3_empty_wu", {})},
                       key=float)
        cols = [c for c in ("case1_wr", "case2_ps", "case2_wr", "case1_empty_wr",
                            "case2_empty_wr", "joint_wr") if any(c in r for r in rows.values())]
        covs = [c for c in ("case1_coverage95", "case2_coverage95", "joint_coverage95")
                if any(c in r for r in rows.values())]
        head = ["perturbation"] + [c.replace("_", " ") for c in cols] + \
            [f"WU {s} km/h" for s in speeds] + \
            [h for s in empty for h in (f"empty WU {s} km/h", f"empty WR {s} km/h")] + \
            ["coverage 95 %"] + \
            [f"{c[:5]} coverage" for c in covs] + \
            (["warned"] if any("warned" in r for r in rows.values()) else [])
        lines += [f"## {name}", "", "| " + " | ".join(head) + " |",
                  "|" + "---|" * len(head)]
        for pname, r in rows.items():
            cov = (f"{100 * r['coverage95_min']:.0f}–{100 * r['coverage95_max']:.0f} %"
                   if "coverage95_min" in r else "–")
            cells = [pname] + [_pct(r.get(c)) for c in cols] + \
                [_pct(r["class3_wu"].get(s)) for s in speeds] + \
                [c for s in empty for c in (_pct(r.get("class3_empty_wu", {}).get(s)),
                                            _pct(r.get(f"class3_{s}_empty_wr")))] + [cov] + \
                [f"{100 * r[c]:.1f} %" if c in r else "–" for c in covs]
            if "warned" in head:
                cells.append(f"{sum(r['warned_cases'].values())} of {len(r['warned_cases'])}"
                             if "warned_cases" in r else "–")
            lines.append("| " + " | ".join(cells) + " |")
        failed = [f"- failed: {pname}, {case}: {err}" for pname, r in rows.items()
                  for case, err in r.get("errors", {}).items()]
        lines += [""] + failed if failed else []
        w = mm["worst"]
        lines += ["", "Worst over the rows: " + ", ".join(
            f"{k} {v:.3f}" if "ratio" in k or "coverage" in k else f"{k} {_pct(v)}"
            for k, v in w.items()), ""]
    if any(n in mm["rows"] for mm in m["methods"].values() for n in FAULT_ROWS):
        lines += ["Rows 'fault: …': a sensor fault the inverse is not told of; \"warned\": "
                  "the cases in which the inverse's input checks named it (the forces are "
                  "computed all the same: the row shows what an unnoticed fault costs).", ""]
    if any(n in mm["rows"] for mm in m["methods"].values() for n in ALIGNED_ROWS):
        lines += [f"Rows 'fault: …{ALIGNED}': the same fault, the inverse run with "
                  "align='measured' (the channels its sync check finds late read that much "
                  "later; `invert --align measured`).", ""]
    lines += [f"Row {BRAKING_ROW!r}: the truth brakes at {BRAKING['deceleration_ms2']:g} m/s² "
              "from the start of the record (Case 1 and 2 meet their irregularity at "
              f"{BRAKING['irregularity_speed_kmh']:g} km/h; Class 3 in the "
              f"{BRAKING['speed_kmh']:g} km/h column); the inverse reads the speed per sample.",
              ""]
    if "calibration" in m:
        from validation import calibration_suite

        lines += [calibration_suite.render(m["calibration"])]
    if "ensemble" in m:
        from validation import ensemble

        lines += [ensemble.render(m["ensemble"])]
    return "\n".join(lines)


def figure(m: dict, path: Path) -> Path:
    """Error against perturbation size: one panel per family, one line per method."""
    from validation.figures import save, subplots

    fams = [f for f in dict.fromkeys(r["family"] for mm in m["methods"].values()
                                     for r in mm["rows"].values()) if f != "nominal"]
    n = max(1, len(fams))
    ncol = min(4, n)
    nrow = math.ceil(n / ncol)
    fig, axes = subplots(nrow, ncol, figsize=(3.2 * ncol, 2.6 * nrow), squeeze=False)
    for ax, fam in zip(axes.flat, fams):
        for name, mm in m["methods"].items():
            pts = [(0.0, mm["rows"]["nominal"])] if "nominal" in mm["rows"] else []
            pts += [(r["size"], r) for r in mm["rows"].values() if r["family"] == fam]
            pts.sort(key=lambda t: t[0])
            xs = [x for x, _ in pts]
            ys = [100 * max(r.get("case1_wr", 0.0), r.get("case2_wr", 0.0)) for _, r in pts]
            ax.plot(xs, ys, "o-", label=name)
        ax.set_title(fam, fontsize=9)
        ax.set_ylabel("worst WR peak error [%]", fontsize=8)
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(fams):]:
        ax.axis("off")
    if fams:            # a suite of the nominal row alone has no curve to name
        axes.flat[0].legend(fontsize=7)
    return save(fig, path)


def run_suite(out: Path, quick: bool = False, workers: int | None = None,
              methods=None, nominal: WagonParameters | None = None,
              progress: bool | None = None, rows=None,
              calibrate: bool = False, kinds=None, ensemble: int | None = None,
              ensemble_seed: int | None = None) -> dict[str, Any]:
    """Run the suite into ``out``; returns the metrics. ``methods``: default all of
    :data:`METHODS` (quick: :data:`QUICK_METHODS`); ``rows``: the perturbations named only
    (default all; e.g. :data:`REPORT_ROWS`); ``kinds``: the cases of :data:`CASE_KINDS` named
    only (default all); ``calibrate``: also the self-calibration before/after
    (:mod:`validation.calibration_suite`, metrics ``calibration``); ``ensemble``: also the
    band calibration over that many wagons drawn from the bands' stated uncertainties
    (:mod:`validation.ensemble`, metrics ``ensemble``; on the loaded cases of ``kinds``)."""
    from validation.engine import map_unordered

    methods = tuple(methods or (QUICK_METHODS if quick else METHODS))
    for name in methods:
        if name not in METHODS:
            raise ScenarioError(f"method {name!r}: unknown in the suite; choose from "
                                f"{', '.join(METHODS)}")
    todo = jobs(quick, methods, nominal, rows, kinds)
    if calibrate:
        from validation import calibration_suite

        calibration_suite.selected(rows)        # refused before the minutes of work
    if ensemble is not None:
        from validation import ensemble as ensemble_mod

        ens_cases = ensemble_mod.cases_of(kinds)
        ensemble_mod.check_members(ensemble)                              # refused first
        ensemble_mod.draw_members(ensemble, ensemble_mod.DEFAULT_SEED)
    t0 = time.perf_counter()
    results = [None] * len(todo)
    for i, res in map_unordered(run_suite_job, todo, workers=workers, desc="robustness",
                                progress=progress, preload=("inverse", "forward")):
        results[i] = res
    m = collect(results, quick, methods, rows)
    m["forward_runs"] = len(todo)
    m["calibrated"] = nominal is not None
    if calibrate:
        from validation import calibration_suite

        m["calibration"] = calibration_suite.run(workers=workers, progress=progress,
                                                 names=rows)
    if ensemble is not None:
        m["ensemble"] = ensemble_mod.run(
            ensemble, ensemble_mod.DEFAULT_SEED if ensemble_seed is None else ensemble_seed,
            workers=workers, progress=progress, nominal=nominal, cases=ens_cases)
    m["wall_s"] = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(out / "robustness.json", json.dumps(m, indent=2).encode())
    atomic_write_bytes(out / "robustness.md", render(m).encode())
    figure(m, out / "robustness.png")
    return m


SUITE_FILES = ("robustness.json", "robustness.md", "robustness.png")


def read_suite(folder: Path, where: str = "--robustness-from") -> dict[str, Any]:
    """The metrics of an earlier ``robustness --out FOLDER`` (its ``robustness.json``), checked:
    a one-line error naming the path if it is not one."""
    path = Path(folder) / "robustness.json"
    if not Path(folder).is_dir():
        raise ScenarioError(f"{where} {folder}: not a folder (give the --out folder of a "
                            "robustness run)")
    try:
        m = json.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"{where} {folder}: no robustness.json in it (give the --out "
                            "folder of a robustness run)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ScenarioError(f"{where} {path}: unreadable ({type(exc).__name__}: "
                            f"{str(exc).splitlines()[0] if str(exc) else ''})") from None
    if not (isinstance(m, dict) and isinstance(m.get("methods"), dict) and m["methods"]
            and all(isinstance(v, dict) and isinstance(v.get("rows"), dict)
                    for v in m["methods"].values())):
        raise ScenarioError(f"{where} {path}: not the metrics of a robustness run (no "
                            "methods with rows)")
    return m
