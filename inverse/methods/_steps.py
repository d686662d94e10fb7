"""Steps that several methods share: the 28-DoF bogie model driven by nest forces and rails, and
the rigid car body's nest forces with the warp."""
from __future__ import annotations

import numpy as np

from scenarios import channels as ch
from scenarios.errors import ScenarioError
from scenarios.wagon import WagonParameters

from .. import bogie
from ..carbody import rigid_body
from ..inputs import Inputs, accelerations
from ..integration import drift_cutoff_hz
from ..nest import nest_stiffness
from ..options import BogieOptions, DriftOptions, FilterOptions
from ..registry import Estimate
from ..warp import sideframe_from_track

MIN_CUTOFF_CYCLES = 0.1
"""The drift high-pass needs a record of at least this many periods of its cut-off (a record
covering a tenth of the longest wavelength kept has nothing to separate it from)."""

WARP_TEXT = {
    "friction": ("Coulomb-wedge nests (friction history per nest) in series with the bolsters "
                 "rocking on their centre plates"),
    "elastic": "elastic nests in series with the bolsters rocking on their centre plates",
}


def drift_cutoff(inputs: Inputs, wagon: WagonParameters, options: DriftOptions,
                 est: Estimate) -> float | None:
    """The drift-control high-pass cut-off [Hz] (None: integrate from rest), noted in ``est``."""
    cutoff = None
    if options.drift == "highpass":
        # the slowest speed: every wavelength up to the longest kept all through a braking run
        cutoff = drift_cutoff_hz(inputs.slowest_speed_ms, wagon.bounce_frequency,
                                 options.longest_wavelength_m)
        duration = float(inputs.time[-1] - inputs.time[0])
        if cutoff * duration < MIN_CUTOFF_CYCLES:
            covered = inputs.slowest_speed_ms * duration
            raise ScenarioError(
                f"option longest_wavelength_m = {options.longest_wavelength_m:g}: the drift "
                f"high-pass at {cutoff:.3g} Hz cannot act on a {duration:.3g} s record "
                f"({covered:.0f} m), outside its useful range; keep it below "
                f"{covered / MIN_CUTOFF_CYCLES:.0f} m or use drift='none'")
    est.info.update(drift=options.drift, highpass_cutoff_hz=cutoff, scheme=options.scheme)
    return cutoff


def note_filters(est: Estimate, options: FilterOptions, detrend: bool) -> None:
    est.info.update(lowpass_hz=options.lowpass_hz, carbody_detrend=bool(detrend))


def nest_forces(est: Estimate, fss_z: np.ndarray, fss_y: np.ndarray | None) -> None:
    est.put(ch.FORCE_SS_Z, fss_z)
    if fss_y is not None:
        est.put(ch.FORCE_SS_Y, fss_y)


def bogie_28dof(est: Estimate, inputs: Inputs, wagon: WagonParameters, options: BogieOptions,
                fss_z: np.ndarray, fss_y: np.ndarray | None) -> None:
    """PS and WR forces (vertical and lateral) of the 28-DoF model into ``est``."""
    x_in = np.zeros((inputs.n, bogie.N_IN))
    x_in[:, bogie.IN_SS_Z] = fss_z
    if fss_y is not None:
        x_in[:, bogie.IN_SS_Y] = fss_y
    x_in[:, bogie.IN_TRACK_Z] = inputs.block(ch.TRACK_Z)
    rec, binfo = bogie.simulate_bogies(x_in, inputs.dt, wagon, inputs.speed_ms,
                                       options.integrator, options.step_s, bool(options.creep),
                                       bool(options.primary_roll))
    est.info.update({f"bogie_{k}": v for k, v in binfo.items()})
    est.info["bogie_model"] = "28-DoF sideframes + wheelsets, eqs. (1)-(11)"
    est.put(ch.FORCE_PS_Z, rec[:, bogie.REC_PS_Z])
    est.put(ch.FORCE_PS_Y, rec[:, bogie.REC_PS_Y])
    est.put(ch.FORCE_WR_Z, rec[:, bogie.REC_WR_Z])
    est.put(ch.FORCE_WR_Y, rec[:, bogie.REC_WR_Y])


def rigid_body_nests(est: Estimate, inputs: Inputs, wagon: WagonParameters, options,
                     acc_carbody_z: np.ndarray, sideframe_z: np.ndarray, twist_from: str):
    """Nest forces of the rigid car body (:func:`inverse.carbody.rigid_body`), the warp from
    ``sideframe_z``; returns (fss_z, fss_y or None) and notes the model in ``est``."""
    acc_cy = (accelerations(inputs, ch.ACC_CARBODY_Y, options.lowpass_hz, options.detrend)
              if inputs.lateral else None)
    if options.warp == "friction" and wagon.wedge_type != "variable":
        est.warnings.append(f"wedge_type {wagon.wedge_type!r}: the friction warp models "
                            "load-proportional wedges (friction = wedge_friction_ratio x coil "
                            "force); use warp='elastic' or set wedge_friction_ratio to the "
                            "equivalent ratio")
    rb = rigid_body(acc_carbody_z, wagon, inputs.dt, acc_carbody_y=acc_cy,
                    sensor_height_m=inputs.carbody_sensor_height_m,
                    bolster_compliance=bool(options.bolster_compliance),
                    sideframe_z=sideframe_z, warp_model=options.warp,
                    gravity_roll=bool(options.gravity_roll))
    est.info.update(ss_model="rigid_body", ss_stiffness_n_m=nest_stiffness(wagon),
                    ss_warp=f"{WARP_TEXT[options.warp]}, sideframe twist from {twist_from}",
                    sensor_height_m=inputs.carbody_sensor_height_m,
                    bolster_compliance=bool(options.bolster_compliance))
    fss_y = rb["y"] if inputs.lateral else None
    return rb["z"], fss_y


def rails_sideframes(inputs: Inputs) -> np.ndarray:
    """Sideframe heights at the nests from the rail heights [m]."""
    return sideframe_from_track(inputs.block(ch.TRACK_Z))
