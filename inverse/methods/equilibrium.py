"""``equilibrium`` (ours): SS forces as ``rigidbody``, the twist from the integrated axlebox
accelerations; PS and WR forces by Newton–Euler of the sideframes and wheelsets with the measured
sideframe and axlebox accelerations (no time stepping, no track needed,
:mod:`inverse.equilibrium`)."""
from __future__ import annotations

from dataclasses import dataclass

from scenarios import channels as ch
from scenarios.wagon import WagonParameters

from ..equilibrium import bogie_equilibrium, wheel_motion
from ..inputs import Inputs, accelerations
from ..integration import double_integrate
from ..options import (DetrendOptions, DriftOptions, FilterOptions, LateralOptions,
                       PrimaryRollOptions, RigidBodyOptions)
from ..registry import Estimate, Method, Streaming
from ..warp import sideframe_from_track
from . import _steps


@dataclass(frozen=True)
class EquilibriumOptions(FilterOptions, DetrendOptions, DriftOptions, LateralOptions,
                         RigidBodyOptions, PrimaryRollOptions):
    pass


def estimate(inputs: Inputs, wagon: WagonParameters, options: EquilibriumOptions) -> Estimate:
    est = Estimate()
    cutoff = _steps.drift_cutoff(inputs, wagon, options, est)
    _steps.note_filters(est, options, detrend=options.detrend)
    lp = options.lowpass_hz
    acc_cz = accelerations(inputs, ch.ACC_CARBODY_Z, lp, options.detrend)
    # the sideframes follow their axleboxes (near-rigid primary): integrate those
    acc_ab = accelerations(inputs, ch.ACC_AXLEBOX_Z, lp)
    z_ab = double_integrate(acc_ab, inputs.dt, cutoff, options.scheme)[0]
    fss_z, fss_y = _steps.rigid_body_nests(est, inputs, wagon, options, acc_cz,
                                           sideframe_from_track(z_ab),
                                           "the integrated axlebox accelerations")
    _steps.nest_forces(est, fss_z, fss_y)
    acc_sy = accelerations(inputs, ch.ACC_SIDEFRAME_Y, lp) if inputs.lateral else None
    eq = bogie_equilibrium(fss_z, accelerations(inputs, ch.ACC_SIDEFRAME_Z, lp), acc_ab, wagon,
                           fss_y, acc_sy, z_ab if options.primary_roll else None,
                           **wheel_motion(acc_ab, inputs.dt, inputs.speed_at_samples(), wagon,
                                          lateral=fss_y is not None))
    est.info["bogie_model"] = "Newton-Euler of sideframes and wheelsets (no integration)"
    est.put(ch.FORCE_PS_Z, eq["ps_z"])
    est.put(ch.FORCE_WR_Z, eq["wr_z"])
    if inputs.lateral:
        est.put(ch.FORCE_PS_Y, eq["ps_y"])
        est.put(ch.FORCE_WR_Y, eq["wr_y"])
        # the axleboxes' heights, at ±y_p: the wheelsets' rolls
        _steps.lateral_to_track_plane(est, z_ab, wagon.sideframe_y)
    return est


METHODS = (Method(
    "equilibrium", estimate, EquilibriumOptions,
    required=ch.ACC_CARBODY_Z + ch.ACC_SIDEFRAME_Z + ch.ACC_AXLEBOX_Z,
    optional=ch.ACC_CARBODY_Y + ch.ACC_SIDEFRAME_Y,
    summary="rigid car body + sideframe/wheelset Newton-Euler from sideframe and axlebox "
            "accelerations (no track needed)", order=40, streaming=Streaming()),)
