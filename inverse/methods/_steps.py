"""Steps that several methods share: the 28-DoF bogie model driven by nest forces and rails, and
the rigid car body's nest forces with the warp."""
from __future__ import annotations

import numpy as np

from scenarios import channels as ch
from scenarios.errors import ScenarioError
from scenarios.wagon import GRAVITY, WagonParameters

from .. import bogie
from ..carbody import rigid_body
from ..inputs import Inputs, accelerations
from ..integration import drift_cutoff_hz
from ..nest import nest_stiffness
from ..options import BogieOptions, DriftOptions, FilterOptions
from ..registry import Estimate
from ..track_plane import turn_channels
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


WARP_SIGNS = np.array([1.0, -1.0, -1.0, 1.0])
"""The track's warp in the four nests b1l, b1r, b2l, b2r: the sideframe heights less the plane
through them that a rigid car body takes, (z_1l − z_1r − z_2l + z_2r) / 4 times these signs."""
ROLL_SIGNS = np.array([1.0, -1.0, 1.0, -1.0])
"""Left (+) and right (−) nests of both bogies: the car body's roll relative to that plane."""


def drift_anchor(inputs: Inputs, wagon: WagonParameters) -> np.ndarray:
    """Quasi-static nest deflections z_carbody − z_sideframe [m] (n, 4) the given track imposes
    on the paper's model, the anchor of the drift control below its cut-off
    (:func:`inverse.integration.double_integrate`).

    The sideframes follow the rails (:func:`inverse.warp.sideframe_from_track`). A rigid car body
    on four equal nests settles on the plane that fits the four sideframe heights best, so that
    the track's bounce and pitch leave the nests as they are, and deflects them by

    - the track's warp w = (z_1l − z_1r − z_2l + z_2r) / 4: −w, +w, +w, −w;
    - its gravitational roll: the plane's roll φ_p = (z_1l − z_1r + z_2l − z_2r) / (4 y_n) moves
      the mass centre, (z_c − z_n) above the nests, sideways; its moment K_g φ (K_g = M_c g
      (z_c − z_n), as in :func:`inverse.carbody.rigid_body`) rolls the car body further on the
      nests' roll stiffness K_r = 4 k y_n², by δφ = K_g φ_p / (K_r − K_g): ±y_n δφ.

    Each sideframe's own support (two primary springs in series with their Hertz contacts,
    k_s) takes the share k / (k + k_s) of the deflection. Inertia and damping, which matter only
    above the cut-off, are left to the measured accelerations."""
    z = rails_sideframes(inputs)
    k = nest_stiffness(wagon)
    k_wheel = 1.0 / (1.0 / wagon.primary_vertical_stiffness + 1.0 / wagon.hertz_static_stiffness)
    share = 2.0 * k_wheel / (k + 2.0 * k_wheel)
    yn = wagon.sideframe_y
    k_roll = 4.0 * share * k * yn ** 2
    k_grav = wagon.carbody.mass * GRAVITY * (wagon.carbody.z - wagon.bolster.z)
    if not k_grav < k_roll:
        raise ScenarioError(f"wagon: the car body's gravitational roll stiffness {k_grav:.3g} "
                            f"N m/rad reaches the nests' roll stiffness {k_roll:.3g} N m/rad "
                            "(carbody.z, carbody.mass, sideframe_y): it would capsize")
    warp = 0.25 * ((z[:, 0] - z[:, 1]) - (z[:, 2] - z[:, 3]))
    phi_p = ((z[:, 0] - z[:, 1]) + (z[:, 2] - z[:, 3])) / (4.0 * yn)
    roll = yn * k_grav / (k_roll - k_grav) * phi_p
    return share * (np.outer(roll, ROLL_SIGNS) - np.outer(warp, WARP_SIGNS))


def note_filters(est: Estimate, options: FilterOptions, detrend: bool) -> None:
    est.info.update(lowpass_hz=options.lowpass_hz, carbody_detrend=bool(detrend))


def nest_forces(est: Estimate, fss_z: np.ndarray, fss_y: np.ndarray | None) -> None:
    est.put(ch.FORCE_SS_Z, fss_z)
    if fss_y is not None:
        est.put(ch.FORCE_SS_Y, fss_y)


def bogie_28dof(est: Estimate, inputs: Inputs, wagon: WagonParameters, options: BogieOptions,
                fss_z: np.ndarray, fss_y: np.ndarray | None, unilateral: bool = False) -> None:
    """PS and WR forces (vertical and lateral) of the 28-DoF model into ``est``; ``unilateral``:
    compression-only primary pads and nests (:func:`inverse.bogie.simulate_bogies`)."""
    x_in = np.zeros((inputs.n, bogie.N_IN))
    x_in[:, bogie.IN_SS_Z] = fss_z
    if fss_y is not None:
        x_in[:, bogie.IN_SS_Y] = fss_y
    x_in[:, bogie.IN_TRACK_Z] = inputs.block(ch.TRACK_Z)
    rec, binfo = bogie.simulate_bogies(x_in, inputs.dt, wagon, inputs.speed_ms,
                                       options.integrator, options.step_s, bool(options.creep),
                                       bool(options.primary_roll), unilateral)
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


def lateral_to_track_plane(est: Estimate, wheel_z: np.ndarray, half_span: float) -> None:
    """The lateral nest and primary forces in ``est`` turned from the balances' inertial frame
    into their sideframe's (:func:`inverse.track_plane.to_track_plane`), by the rolls of the
    wheelsets whose heights ``wheel_z`` (n, 8) are, ``half_span`` [m] off the centre line."""
    # channel by channel (turn_channels: to_track_plane's numbers without stacking the groups)
    est.forces.update(turn_channels(est.forces, wheel_z, half_span))
    est.info["lateral_frame"] = "sideframe (track plane under the bogie)"


def rails_sideframes(inputs: Inputs) -> np.ndarray:
    """Sideframe heights at the nests from the rail heights [m]."""
    return sideframe_from_track(inputs.block(ch.TRACK_Z))
