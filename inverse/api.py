"""``invert(signals, method=...)``: measured accelerations (+ speed, nominal wagon, rail heights)
to predicted SS, PS and WR forces on the input's time base.

Methods (see each module for the physics):

- ``full2d`` (the paper): SS forces by Kelvin–Voigt from the double-integrated car-body and
  sideframe accelerations with an equivalent viscous wedge c_eq (:mod:`inverse.secondary`);
  PS and WR forces from the 28-DoF sideframe + wheelset model, Zhai or Newmark
  (:mod:`inverse.bogie`).
- ``simplified`` (the paper): SS forces by eq. (13) from the car-body accelerations alone; PS
  and WR forces from 3-DoF vertical chains (:mod:`inverse.simplified`).
- ``rigidbody`` (ours): SS forces by Newton–Euler of the rigid car body and bolsters (no
  integration; the warp from the rails' twist through Coulomb-wedge nests and bolsters rocking
  on their centre plates); PS and WR forces from the 28-DoF model (with the primary roll
  stiffness).
- ``equilibrium`` (ours): SS forces as ``rigidbody`` (the warp from the integrated axlebox
  accelerations); PS and WR forces by Newton–Euler of the sideframes and wheelsets with the
  measured sideframe and axlebox accelerations (no time stepping, no track needed,
  :mod:`inverse.equilibrium`).

Everything is checked before any work: the method and options, the speed, the time base and its
rate, every column the method needs (missing or non-finite columns are named).
"""
from __future__ import annotations

import logging
import time as _time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from scipy import signal as sps

from scenarios import channels as ch
from scenarios.errors import ScenarioError, SignalError
from scenarios.signals import Signals
from scenarios.wagon import LOAD_STATES, WagonParameters

from . import bogie, equilibrium, kalman, secondary, simplified
from .integration import LONGEST_WAVELENGTH_M, double_integrate, drift_cutoff_hz, lowpass

log = logging.getLogger(__name__)

METHODS = ("full2d", "simplified", "rigidbody", "equilibrium", "kalman")

MIN_RATE_HZ = 200.0
"""Lowest input sample rate [Hz] accepted: the inputs are interpolated (cubic) to the internal
step, and a 1.5 m rail wavelength (the shortest of the FRA band) at 80 km/h is 15 Hz; the wheel
loads respond up to the sideframe and wheelset modes (tens of Hz)."""

_REQUIRED = {
    "full2d": (ch.ACC_CARBODY_Z, ch.ACC_SIDEFRAME_Z, ch.TRACK_Z),
    "simplified": (ch.ACC_CARBODY_Z, ch.TRACK_Z),
    "rigidbody": (ch.ACC_CARBODY_Z, ch.ACC_SIDEFRAME_Z, ch.TRACK_Z),
    "equilibrium": (ch.ACC_CARBODY_Z, ch.ACC_SIDEFRAME_Z, ch.ACC_AXLEBOX_Z),
    "kalman": (ch.ACC_CARBODY_Z, ch.ACC_SIDEFRAME_Z),
}
_LATERAL = {
    "full2d": (ch.ACC_CARBODY_Y, ch.ACC_SIDEFRAME_Y),
    "simplified": (),
    "rigidbody": (ch.ACC_CARBODY_Y, ch.ACC_SIDEFRAME_Y),
    "equilibrium": (ch.ACC_CARBODY_Y, ch.ACC_SIDEFRAME_Y),
    "kalman": (ch.ACC_CARBODY_Y, ch.ACC_SIDEFRAME_Y),
}

OPTIONS = {
    # name: (default, what)
    "integrator": ("zhai", "bogie model integrator: 'zhai' (explicit) or 'newmark' (implicit)"),
    "step": (None, "largest internal step [s] (default 3.5e-5 zhai, 1e-3 newmark)"),
    "drift": ("highpass", "drift control of the double integration: 'highpass' or 'none'"),
    "longest_wavelength_m": (LONGEST_WAVELENGTH_M, "longest track wavelength kept [m]"),
    "ss_damping": (None, "wedge model: 'viscous' (default full2d) or 'coulomb' (default ours)"),
    "c_eq": (None, "equivalent viscous damping of a nest [N s/m] (default: energy balance)"),
    "scheme": ("newmark", "double-integration scheme: 'newmark' or 'zhai'"),
    "eq13_static": ("paper", "simplified: static part of eq. (13), 'paper' or 'nominal'"),
    "creep": (True, "include creep forces in the 28-DoF model"),
    "primary_roll": (True, "28-DoF model: primary roll stiffness between sideframes and wheelset "
                           "bearings (False: the paper's eqs. (1)-(4) exactly)"),
    "detrend": (True, "rigidbody/equilibrium/simplified: take the straight line fitted to the "
                      "record off the car-body accelerations (accelerometer bias and drift)"),
    "lowpass_hz": (None, "zero-phase low-pass of every acceleration before use [Hz] (noisy data)"),
    "lateral": (True, "use the lateral accelerations when all of them are present"),
    "sensor_height_m": (secondary.CARBODY_SENSOR_HEIGHT_M,
                        "rigidbody/equilibrium: car-body accelerometer height above rail [m]"),
    "bolster_compliance": (True, "rigidbody/equilibrium: bolster motion on the centre bowl"),
    "warp": ("friction", "rigidbody/equilibrium: nest warp with Coulomb wedges ('friction') or "
                         "elastic nests ('elastic')"),
    "gravity_roll": (True, "rigidbody/equilibrium: gravitational roll moment of the rolled car "
                           "body in the roll balance"),
    "centre_bowl_radius_m": (secondary.CENTRE_BOWL_RADIUS_M,
                             "rigidbody/equilibrium: centre bowl radius for the warp [m]"),
    "noise_rms": (None, "kalman: accelerometer noise RMS [m/s²] (default: from the data, or the "
                        "sensor layout)"),
    "online": (False, "kalman: causal filter only (online mode) instead of the RTS smoother"),
    "axlebox": (True, "kalman: use the axlebox accelerations when all are present"),
    "wheelsets": ("estimated", "kalman without axleboxes: wheelset motion from the rail "
                               "delay-line estimator ('estimated') or that of their sideframe "
                               "('sideframe')"),
    "band_draws": (4, "kalman: sensor-noise draws for the uncertainty bands (0: none)"),
    "band_parameters": (True, "kalman: bands include the stated parameter uncertainty"),
}


_WARP_TEXT = {
    "friction": ("Coulomb-wedge nests (friction history per nest) in series with the bolsters "
                 "rocking on their centre plates"),
    "elastic": "elastic nests in series with the bolsters rocking on their centre plates",
}


@dataclass
class InverseResult:
    """Predicted forces and what the method did.

    Attributes
    ----------
    forces : Signals  ``time`` + ``force_ss_z_*``, ``force_ps_z_*``, ``force_wr_z_*`` (and
        lateral ones where the method gives them) [N], on the input's time base
    info : dict  method, load, speed, steps, filters and cut-offs, wedge damping, warnings,
        wall time
    """

    forces: Signals
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def method(self) -> str:
        return self.info["method"]

    @property
    def warnings(self) -> list[str]:
        return self.info.get("warnings", [])


def _resolve_wagon(signals: Signals, wagon: WagonParameters | None, warnings: list[str]):
    meta_load = signals.meta.get("load")
    if meta_load is not None and meta_load not in LOAD_STATES:
        raise ScenarioError(f"metadata load = {meta_load!r}: must be one of {LOAD_STATES}")
    if wagon is None:
        return WagonParameters(load=meta_load or "loaded")
    if not isinstance(wagon, WagonParameters):
        raise ScenarioError(f"wagon = {wagon!r}: must be a WagonParameters")
    if meta_load is not None and meta_load != wagon.load:
        warnings.append(f"metadata load {meta_load!r} differs from wagon.load {wagon.load!r}: "
                        "using the wagon's")
    return wagon


def check_inputs(signals: Signals, method: str, options: dict) -> tuple[dict, float, float, bool]:
    """Validate everything before any work; return (options, dt [s], speed [m/s], lateral)."""
    if not isinstance(signals, Signals):
        raise SignalError(f"signals = {type(signals).__name__}: must be a Signals table")
    if method not in METHODS:
        raise ScenarioError(f"method = {method!r}: unknown; choose one of {', '.join(METHODS)}")
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise ScenarioError(f"option {unknown[0]!r}: unknown; known options: "
                            f"{', '.join(sorted(OPTIONS))}")
    opts = {k: v for k, (v, _) in OPTIONS.items()}
    opts.update(options)
    if opts["integrator"] not in bogie.INTEGRATORS:
        raise ScenarioError(f"integrator = {opts['integrator']!r}: must be one of "
                            f"{bogie.INTEGRATORS}")
    if opts["drift"] not in ("highpass", "none"):
        raise ScenarioError(f"drift = {opts['drift']!r}: must be 'highpass' or 'none'")
    if opts["ss_damping"] not in (None,) + secondary.DAMPING_MODELS:
        raise ScenarioError(f"ss_damping = {opts['ss_damping']!r}: must be one of "
                            f"{secondary.DAMPING_MODELS}")
    if opts["warp"] not in secondary.WARP_MODELS:
        raise ScenarioError(f"warp = {opts['warp']!r}: must be one of {secondary.WARP_MODELS}")
    if opts["step"] is not None and not (isinstance(opts["step"], (int, float))
                                         and opts["step"] > 0):
        raise ScenarioError(f"step = {opts['step']!r}: must be a number > 0 [s]")
    if not (isinstance(opts["longest_wavelength_m"], (int, float))
            and opts["longest_wavelength_m"] > 0):
        raise ScenarioError(f"longest_wavelength_m = {opts['longest_wavelength_m']!r}: "
                            "must be > 0")
    if opts["lowpass_hz"] is not None and not (isinstance(opts["lowpass_hz"], (int, float))
                                               and opts["lowpass_hz"] > 0):
        raise ScenarioError(f"lowpass_hz = {opts['lowpass_hz']!r}: must be a number > 0 [Hz]")
    if opts["noise_rms"] is not None and not (isinstance(opts["noise_rms"], (int, float))
                                              and opts["noise_rms"] >= 0):
        raise ScenarioError(f"noise_rms = {opts['noise_rms']!r}: must be a number >= 0 [m/s²]")
    if opts["wheelsets"] not in ("estimated", "sideframe"):
        raise ScenarioError(f"wheelsets = {opts['wheelsets']!r}: must be 'estimated' or "
                            "'sideframe'")
    if not (isinstance(opts["band_draws"], int) and 0 <= opts["band_draws"] <= 100):
        raise ScenarioError(f"band_draws = {opts['band_draws']!r}: must be an integer 0-100")
    if opts["c_eq"] is not None and not (isinstance(opts["c_eq"], (int, float))
                                         and opts["c_eq"] >= 0):
        raise ScenarioError(f"c_eq = {opts['c_eq']!r}: must be a number >= 0 [N s/m]")
    speed_ms = signals.speed_kmh / 3.6
    dt = signals.check_time_base(min_rate_hz=MIN_RATE_HZ)
    for group in _REQUIRED[method]:
        _require(signals, group)
    lateral = False
    if opts["lateral"] and _LATERAL[method]:
        names = [n for g in _LATERAL[method] for n in g]
        if all(n in signals for n in names):
            _require(signals, names)
            lateral = True
    return opts, dt, speed_ms, lateral


def _require(signals: Signals, names) -> None:
    """``Signals.require`` (which names the first missing or non-finite column), with a fast path
    for the common case where everything is there and finite."""
    names = list(names)
    if all(n in signals for n in names) and all(np.isfinite(_column(signals, n)).all()
                                                for n in names):
        return
    signals.require(names)


_VALUES: dict[int, tuple] = {}
"""Numeric copy of the table being inverted, for the duration of one ``invert`` call only
(pandas column access costs more than the simplified model itself)."""


def _column(signals: Signals, name: str) -> np.ndarray:
    cache = _VALUES.get(id(signals))
    if cache is None or cache[0] is not signals.data or name not in cache[2]:
        return signals.data[name].to_numpy(dtype=float)
    return cache[1][:, cache[2][name]]


def _matrix(signals: Signals, names) -> np.ndarray:
    return np.column_stack([_column(signals, n) for n in names])


def invert(signals: Signals, method: str = "full2d", wagon: WagonParameters | None = None,
           **options) -> InverseResult:
    """Predict the SS, PS and WR forces of a run from its accelerations.

    Parameters
    ----------
    signals : Signals  ``time`` [s, uniform, ≥ 200 Hz], accelerations [m/s², gravity not
        included], ``track_z_w*`` [m] for the methods that use the rail heights, ``speed_kmh``
        (metadata or column) [km/h, > 0]; optional ``load`` metadata ("loaded" | "empty")
    method : str  "full2d" | "simplified" | "rigidbody" | "equilibrium"
    wagon : WagonParameters or None  Nominal wagon; default from ``signals.meta["load"]``
        (loaded if absent)
    **options : see ``OPTIONS`` (integrator, step [s], drift, longest_wavelength_m, ss_damping,
        c_eq [N s/m], scheme, eq13_static, creep, primary_roll, warp, lateral, …)

    Returns
    -------
    InverseResult
    """
    if isinstance(signals, Signals):
        numeric = signals.data.select_dtypes("number")
        _VALUES[id(signals)] = (signals.data, numeric.to_numpy(dtype=float),
                                {c: i for i, c in enumerate(numeric.columns)})
    try:
        return _invert(signals, method, wagon, options)
    finally:
        _VALUES.pop(id(signals), None)


def _invert(signals: Signals, method: str, wagon: WagonParameters | None,
            options: dict) -> InverseResult:
    warnings: list[str] = []
    opts, dt, speed_ms, lateral = check_inputs(signals, method, options)
    wagon = _resolve_wagon(signals, wagon, warnings)
    if method == "kalman":
        return _invert_kalman(signals, wagon, opts, dt, speed_ms, lateral, warnings)
    t0 = _time.perf_counter()
    info: dict[str, Any] = {"method": method, "load": wagon.load, "speed_kmh": speed_ms * 3.6,
                            "input_step_s": dt, "lateral": lateral}
    if _LATERAL[method] and not lateral:
        warnings.append("lateral accelerations absent (or lateral=False): lateral SS forces "
                        "taken as zero")
    cutoff = None
    if opts["drift"] == "highpass":
        cutoff = drift_cutoff_hz(speed_ms, wagon.bounce_frequency, opts["longest_wavelength_m"])
    info["drift"] = opts["drift"]
    info["highpass_cutoff_hz"] = cutoff
    lp = opts["lowpass_hz"]
    info["lowpass_hz"] = lp
    info["carbody_detrend"] = bool(opts["detrend"]) and method != "full2d"

    def acc(names, carbody=False):
        """Accelerations as the method uses them: low-passed if asked; the car body's also
        detrended (straight line fitted to the record taken off) where they enter a force
        directly (rigid body, eq. (13)) and drift control is on, so that an accelerometer bias or
        slow drift does not become a force error: a kinematic acceleration averages to zero over
        a record that starts and ends at the same speed, and the static part of the forces comes
        from gravity."""
        a = _matrix(signals, names)
        if lp is not None:
            a = lowpass(a, dt, lp)
        if carbody and opts["detrend"] and method != "full2d":
            a = sps.detrend(a, axis=0, type="linear")
        return a

    acc_cz = acc(ch.ACC_CARBODY_Z, carbody=True)
    acc_cy = acc(ch.ACC_CARBODY_Y, carbody=True) if lateral else None
    acc_sy = acc(ch.ACC_SIDEFRAME_Y) if lateral else None
    cols: dict[str, np.ndarray] = {}

    # --- step 1: the nest forces --------------------------------------------------------------
    if method == "simplified":
        fss_z = secondary.eq13(acc_cz, wagon, opts["eq13_static"])
        fss_y = None
        info["ss_model"] = f"eq13 (static: {opts['eq13_static']})"
        info["equivalent_mass_kg"] = wagon.equivalent_mass
        if opts["eq13_static"] == "paper":
            f13 = 0.5 * wagon.equivalent_mass * wagon.gravity
            warnings.append(f"eq. (13) as printed gives a static nest force {f13 / 1e3:.1f} kN, "
                            f"not the static nest load {wagon.static_nest_load / 1e3:.1f} kN "
                            f"({100 * (f13 / wagon.static_nest_load - 1):+.1f} %)")
    elif method == "full2d":
        damping = opts["ss_damping"] or "viscous"
        kv = secondary.kelvin_voigt(acc_cz, acc(ch.ACC_SIDEFRAME_Z), dt, wagon,
                                    cutoff, damping, opts["c_eq"], opts["scheme"], acc_cy, acc_sy)
        info.update(ss_model="kelvin_voigt", ss_damping=damping, ss_stiffness_n_m=kv["k"],
                    scheme=opts["scheme"])
        if damping == "viscous":
            info["wedge_c_eq_n_s_m"] = kv["c_eq"]
        fss_z, fss_y = kv["z"], kv["y"]
    else:
        if method == "rigidbody":
            zsf = secondary.sideframe_from_track(_matrix(signals, ch.TRACK_Z))
            info["ss_warp"] = (_WARP_TEXT[opts["warp"]] + ", sideframe twist from the rail "
                               "heights")
        else:
            # the sideframes follow their axleboxes (near-rigid primary): integrate those
            acc_ab = acc(ch.ACC_AXLEBOX_Z)
            z_ab = np.column_stack([double_integrate(acc_ab[:, m], dt, cutoff, opts["scheme"])[0]
                                    for m in range(8)])
            zsf = secondary.sideframe_from_track(z_ab)
            info["ss_warp"] = (_WARP_TEXT[opts["warp"]] + ", sideframe twist from the "
                               "integrated axlebox accelerations")
        if opts["warp"] == "friction" and wagon.wedge_type != "variable":
            warnings.append(f"wedge_type {wagon.wedge_type!r}: the friction warp models "
                            "load-proportional wedges (friction = wedge_friction_ratio x coil "
                            "force); use warp='elastic' or set wedge_friction_ratio to the "
                            "equivalent ratio")
        rb = secondary.rigid_body(acc_cz, wagon, dt, acc_carbody_y=acc_cy,
                                  sensor_height_m=opts["sensor_height_m"],
                                  bolster_compliance=bool(opts["bolster_compliance"]),
                                  sideframe_z=zsf,
                                  centre_bowl_radius_m=opts["centre_bowl_radius_m"],
                                  warp_model=opts["warp"],
                                  gravity_roll=bool(opts["gravity_roll"]))
        fss_z = rb["z"]
        fss_y = rb["y"] if lateral else None
        info.update(ss_model="rigid_body", ss_stiffness_n_m=secondary.nest_stiffness(wagon),
                    sensor_height_m=opts["sensor_height_m"],
                    bolster_compliance=bool(opts["bolster_compliance"]))
    for m, name in enumerate(ch.FORCE_SS_Z):
        cols[name] = fss_z[:, m]
    if fss_y is not None:
        for m, name in enumerate(ch.FORCE_SS_Y):
            cols[name] = fss_y[:, m]

    # --- steps 2-3: the bogies ------------------------------------------------------------------
    if method == "simplified":
        ps, wr, sinfo = simplified.simulate_chains(fss_z, _matrix(signals, ch.TRACK_Z), dt, wagon)
        info.update({f"bogie_{k}": v for k, v in sinfo.items()})
        info["bogie_model"] = "3-DoF vertical chains (car body M_e, half sideframe, half wheelset)"
        groups = {ch.FORCE_PS_Z: ps, ch.FORCE_WR_Z: wr}
    elif method == "equilibrium":
        eq = equilibrium.bogie_equilibrium(fss_z, acc(ch.ACC_SIDEFRAME_Z),
                                           acc(ch.ACC_AXLEBOX_Z), wagon, fss_y,
                                           acc_sy, z_ab if opts["primary_roll"] else None)
        info["bogie_model"] = "Newton-Euler of sideframes and wheelsets (no integration)"
        groups = {ch.FORCE_PS_Z: eq["ps_z"], ch.FORCE_WR_Z: eq["wr_z"]}
        if lateral:
            groups.update({ch.FORCE_PS_Y: eq["ps_y"], ch.FORCE_WR_Y: eq["wr_y"]})
    else:
        n = fss_z.shape[0]
        x_in = np.zeros((n, bogie.N_IN))
        x_in[:, :4] = fss_z
        if fss_y is not None:
            x_in[:, 4:8] = fss_y
        x_in[:, 8:] = _matrix(signals, ch.TRACK_Z)
        rec, binfo = bogie.simulate_bogies(x_in, dt, wagon, speed_ms, opts["integrator"],
                                           opts["step"], bool(opts["creep"]),
                                           bool(opts["primary_roll"]))
        info.update({f"bogie_{k}": v for k, v in binfo.items()})
        info["bogie_model"] = "28-DoF sideframes + wheelsets, eqs. (1)-(11)"
        groups = {ch.FORCE_PS_Z: rec[:, 0:8], ch.FORCE_PS_Y: rec[:, 8:16],
                  ch.FORCE_WR_Z: rec[:, 16:24], ch.FORCE_WR_Y: rec[:, 24:32]}
    for names, arr in groups.items():
        for m, name in enumerate(names):
            cols[name] = arr[:, m]
    wr_min = min(float(cols[n].min()) for n in ch.FORCE_WR_Z)
    if wr_min <= 0:
        warnings.append(f"a wheel unloads completely (minimum predicted wheel load "
                        f"{wr_min:.0f} N)")
    info["warnings"] = warnings
    info["wall_s"] = _time.perf_counter() - t0
    for w in warnings:
        log.warning(w)
    names = list(cols)
    data = pd.DataFrame(np.column_stack([signals.time] + [cols[n] for n in names]),
                        columns=["time"] + names)
    meta = {k: v for k, v in signals.meta.items()}
    meta.update({"inverse_method": method, "load": wagon.load,
                 "speed_kmh": speed_ms * 3.6,
                 "inverse_info": {k: v for k, v in info.items() if k != "warnings"}})
    return InverseResult(Signals(data, meta), info)


def _invert_kalman(signals: Signals, wagon: WagonParameters, opts: dict, dt: float,
                   speed_ms: float, lateral: bool, warnings: list[str]) -> InverseResult:
    """The ``kalman`` method (:mod:`inverse.kalman`): forces and their bands (``std_force_*``)."""
    t0 = _time.perf_counter()
    info: dict[str, Any] = {"method": "kalman", "load": wagon.load, "speed_kmh": speed_ms * 3.6,
                            "input_step_s": dt, "lateral": lateral,
                            "smoother": "causal filter (online)" if opts["online"] else "RTS"}
    groups = {"carbody_z": ch.ACC_CARBODY_Z, "sideframe_z": ch.ACC_SIDEFRAME_Z}
    if lateral:
        groups.update(carbody_y=ch.ACC_CARBODY_Y, sideframe_y=ch.ACC_SIDEFRAME_Y)
    if opts["axlebox"] and all(n in signals for n in ch.ACC_AXLEBOX_Z):
        _require(signals, ch.ACC_AXLEBOX_Z)
        groups["axlebox_z"] = ch.ACC_AXLEBOX_Z
    acc, noise = {}, {}
    for key, names in groups.items():
        a = _matrix(signals, names)
        if opts["lowpass_hz"] is not None:
            a = lowpass(a, dt, opts["lowpass_hz"])
        calib = slice(0, max(2, int(kalman.ONLINE_CALIBRATION_S / dt))) if opts["online"] \
            else slice(None)
        if opts["detrend"]:
            # a kinematic acceleration averages to zero over a record that starts and ends at
            # rest: bias and slow drift are taken off with the fitted straight line (online:
            # the bias, the mean over the first seconds)
            a = (a - a[calib].mean(axis=0) if opts["online"]
                 else sps.detrend(a, axis=0, type="linear"))
        acc[key] = a
        if opts["noise_rms"] is not None:
            noise[key] = np.full(a.shape[1], max(float(opts["noise_rms"]), kalman.NOISE_FLOOR))
        else:
            # a sensor layout's stated noise where it gives one (> 0), else from the data
            stated = signals.meta.get("channel_noise_rms") or {}
            est = kalman.estimate_noise(a[calib])
            noise[key] = np.array([max(float(stated[n]), kalman.NOISE_FLOOR)
                                   if stated.get(n, 0) > 0 else est[j]
                                   for j, n in enumerate(names)])
    if opts["warp"] == "friction" and wagon.wedge_type != "variable":
        warnings.append(f"wedge_type {wagon.wedge_type!r}: the friction warp models "
                        "load-proportional wedges")
    forces, std = kalman.estimate_forces(acc, dt, speed_ms, wagon, opts, noise, info)
    cols: dict[str, np.ndarray] = {}
    for names, arr in forces.items():
        for m, name in enumerate(names):
            cols[name] = arr[:, m]
    for names, arr in std.items():
        for m, name in enumerate(names):
            cols[f"std_{name}"] = arr[:, m]
    wr_min = min(float(cols[n].min()) for n in ch.FORCE_WR_Z)
    if wr_min <= 0:
        warnings.append(f"a wheel unloads completely (minimum predicted wheel load "
                        f"{wr_min:.0f} N)")
    info["warnings"] = warnings
    info["wall_s"] = _time.perf_counter() - t0
    for w in warnings:
        log.warning(w)
    names = list(cols)
    data = pd.DataFrame(np.column_stack([signals.time] + [cols[n] for n in names]),
                        columns=["time"] + names)
    meta = dict(signals.meta)
    meta.update({"inverse_method": "kalman", "load": wagon.load, "speed_kmh": speed_ms * 3.6,
                 "inverse_info": {k: v for k, v in info.items() if k != "warnings"}})
    return InverseResult(Signals(data, meta), info)
