"""``full2d``, the paper's method: SS forces by Kelvin–Voigt from the double-integrated car-body
and sideframe accelerations with an equivalent viscous wedge c_eq (:mod:`inverse.nest`); PS and
WR forces from the 28-DoF sideframe + wheelset model, Zhai or Newmark (:mod:`inverse.bogie`)."""
from __future__ import annotations

from dataclasses import dataclass

from scenarios import channels as ch
from scenarios.wagon import WagonParameters

from ..inputs import Inputs, accelerations
from ..nest import DAMPING_MODELS, kelvin_voigt
from ..options import BogieOptions, DriftOptions, FilterOptions, LateralOptions, option
from ..registry import Estimate, Method, Streaming
from . import _steps


@dataclass(frozen=True)
class Full2dOptions(FilterOptions, DriftOptions, LateralOptions, BogieOptions):
    ss_damping: str = option("str", "viscous", "wedge model of the nests: equivalent viscous "
                                               "(the paper's) or regularised Coulomb",
                             choices=DAMPING_MODELS)
    c_eq: float | None = option("float", None, "equivalent viscous damping of a nest (default: "
                                               "energy balance at 10 mm)",
                                unit="N s/m", ge=0.0, optional=True)
    drift_anchor: bool = option("bool", True, "below the drift cut-off take the nests' "
                                              "deflection from the track's roll and warp "
                                              "(complementary filter) instead of removing it")


def estimate(inputs: Inputs, wagon: WagonParameters, options: Full2dOptions) -> Estimate:
    est = Estimate()
    cutoff = _steps.drift_cutoff(inputs, wagon, options, est)
    _steps.note_filters(est, options, detrend=False)
    lp = options.lowpass_hz
    anchor = (_steps.drift_anchor(inputs, wagon)
              if cutoff is not None and options.drift_anchor else None)
    est.info["drift_anchor"] = "track roll and warp" if anchor is not None else None
    acc_cy = accelerations(inputs, ch.ACC_CARBODY_Y, lp) if inputs.lateral else None
    acc_sy = accelerations(inputs, ch.ACC_SIDEFRAME_Y, lp) if inputs.lateral else None
    kv = kelvin_voigt(accelerations(inputs, ch.ACC_CARBODY_Z, lp),
                      accelerations(inputs, ch.ACC_SIDEFRAME_Z, lp), inputs.dt, wagon, cutoff,
                      options.ss_damping, options.c_eq, options.scheme, acc_cy, acc_sy,
                      anchor_z=anchor)
    est.info.update(ss_model="kelvin_voigt", ss_damping=options.ss_damping,
                    ss_stiffness_n_m=kv["k"])
    if options.ss_damping == "viscous":
        est.info["wedge_c_eq_n_s_m"] = kv["c_eq"]
    _steps.nest_forces(est, kv["z"], kv["y"])
    _steps.bogie_28dof(est, inputs, wagon, options, kv["z"], kv["y"])
    return est


METHODS = (Method(
    "full2d", estimate, Full2dOptions,
    required=ch.ACC_CARBODY_Z + ch.ACC_SIDEFRAME_Z + ch.TRACK_Z,
    optional=ch.ACC_CARBODY_Y + ch.ACC_SIDEFRAME_Y,
    summary="the paper's 2-D model: Kelvin-Voigt SS forces from double integration + 28-DoF "
            "sideframe/wheelset model",
    origin="paper", order=10, streaming=Streaming()),)
