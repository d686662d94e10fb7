"""``rigidbody`` (ours): SS forces by Newton–Euler of the rigid car body and bolsters (no
integration; the warp from the rails' twist through Coulomb-wedge nests and bolsters rocking on
their centre plates, :mod:`inverse.carbody`, :mod:`inverse.warp`); PS and WR forces from the
28-DoF model with the primary roll stiffness (:mod:`inverse.bogie`), integrated by default with
the classical Runge–Kutta method or Zhai's, whichever is the cheaper at the record's speed."""
from __future__ import annotations

from dataclasses import dataclass

from scenarios import channels as ch
from scenarios.wagon import WagonParameters

from ..inputs import Inputs, accelerations
from ..options import (BogieOptions, DetrendOptions, FilterOptions, LateralOptions,
                       RigidBodyOptions, option)
from ..registry import Estimate, Method, Streaming
from . import _steps


@dataclass(frozen=True)
class RigidbodyOptions(FilterOptions, DetrendOptions, LateralOptions, RigidBodyOptions,
                       BogieOptions):
    # Zhai's answer at its 3.5e-5 s to a fraction of 0.2 % of Q0 with fewer force evaluations:
    # rk4 12 instead of 29 per 1 ms sample at 60 km/h; below about 13 km/h the creep damping
    # has shrunk rk4's step so far that Zhai's method is the cheaper
    # (benchmarks/bogie_integrators.py)
    integrator: str = option("str", "auto", "bogie model integrator: auto (the default: rk4 "
                                            "or zhai, whichever takes fewer force evaluations "
                                            "at this speed), rk4 (explicit Runge-Kutta), zhai "
                                            "(explicit, the paper's) or newmark (implicit)",
                             choices=("zhai", "newmark", "rk4", "auto"))
    unilateral: bool = option("bool", True, "compression-only primary pads and nests in the "
                                            "28-DoF model (a lifted axlebox hangs free, as on "
                                            "the wagon); off: the paper's linear primary, "
                                            "which pulls")


def estimate(inputs: Inputs, wagon: WagonParameters, options: RigidbodyOptions) -> Estimate:
    est = Estimate()
    _steps.note_filters(est, options, detrend=options.detrend)
    acc_cz = accelerations(inputs, ch.ACC_CARBODY_Z, options.lowpass_hz, options.detrend)
    fss_z, fss_y = _steps.rigid_body_nests(est, inputs, wagon, options, acc_cz,
                                           _steps.rails_sideframes(inputs), "the rail heights")
    _steps.nest_forces(est, fss_z, fss_y)
    _steps.bogie_28dof(est, inputs, wagon, options, fss_z, fss_y, bool(options.unilateral))
    if inputs.lateral:
        _steps.lateral_to_track_plane(est, inputs.block(ch.TRACK_Z),
                                      wagon.contact_half_distance)
    return est


METHODS = (Method(
    "rigidbody", estimate, RigidbodyOptions,
    required=ch.ACC_CARBODY_Z + ch.ACC_SIDEFRAME_Z + ch.TRACK_Z,
    optional=ch.ACC_CARBODY_Y + ch.ACC_SIDEFRAME_Y,
    summary="rigid car-body Newton-Euler SS forces + the 28-DoF model", order=30, streaming=Streaming()),)
