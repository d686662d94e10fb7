"""``simplified``, the paper's simplified model: SS forces by eq. (13) from the car-body
accelerations alone (:func:`inverse.carbody.eq13`); PS and WR forces from 3-DoF vertical chains
(:mod:`inverse.chains`). ``simplified_nominal`` is the same with eq. (13)'s dynamic part on the
nominal static nest load."""
from __future__ import annotations

from dataclasses import dataclass

from scenarios import channels as ch
from scenarios.wagon import WagonParameters

from ..carbody import EQ13_STATIC, eq13
from ..chains import simulate_chains
from ..inputs import Inputs, accelerations
from ..options import DetrendOptions, FilterOptions, option
from ..registry import Estimate, Method, Streaming
from . import _steps


@dataclass(frozen=True)
class SimplifiedOptions(FilterOptions, DetrendOptions):
    eq13_static: str = option("str", "paper", "static part of eq. (13): as printed (paper) or "
                                              "the nominal static nest load (nominal)",
                              choices=EQ13_STATIC)


@dataclass(frozen=True)
class SimplifiedNominalOptions(SimplifiedOptions):
    eq13_static: str = option("str", "nominal", SimplifiedOptions.__dataclass_fields__[
        "eq13_static"].metadata["doc"], choices=EQ13_STATIC)


def estimate(inputs: Inputs, wagon: WagonParameters, options: SimplifiedOptions) -> Estimate:
    est = Estimate()
    _steps.note_filters(est, options, detrend=options.detrend)
    acc_cz = accelerations(inputs, ch.ACC_CARBODY_Z, options.lowpass_hz, options.detrend)
    fss_z = eq13(acc_cz, wagon, options.eq13_static)
    est.info.update(ss_model=f"eq13 (static: {options.eq13_static})",
                    equivalent_mass_kg=wagon.equivalent_mass)
    if options.eq13_static == "paper":
        f13 = 0.5 * wagon.equivalent_mass * wagon.gravity
        est.warnings.append(f"eq. (13) as printed gives a static nest force {f13 / 1e3:.1f} kN, "
                            f"not the static nest load {wagon.static_nest_load / 1e3:.1f} kN "
                            f"({100 * (f13 / wagon.static_nest_load - 1):+.1f} %)")
    _steps.nest_forces(est, fss_z, None)
    ps, wr, sinfo = simulate_chains(fss_z, inputs.block(ch.TRACK_Z), inputs.dt, wagon)
    est.info.update({f"bogie_{k}": v for k, v in sinfo.items()})
    est.info["bogie_model"] = "3-DoF vertical chains (car body M_e, half sideframe, half wheelset)"
    est.put(ch.FORCE_PS_Z, ps)
    est.put(ch.FORCE_WR_Z, wr)
    return est


_REQUIRED = ch.ACC_CARBODY_Z + ch.TRACK_Z

METHODS = (
    Method("simplified", estimate, SimplifiedOptions, required=_REQUIRED,
           summary="eq. (13) as printed + 3-DoF vertical chains", origin="paper", order=20, streaming=Streaming()),
    # eq. (13) as printed puts the static nest force 33 % low (inverse/README.md); the paper's
    # own Table 1 (9.1 % WU at 10 km/h) cannot have come from that, so this variant runs
    # eq. (13)'s dynamic part on the nominal static nest load.
    Method("simplified_nominal", estimate, SimplifiedNominalOptions, required=_REQUIRED,
           summary="simplified with eq. (13)'s dynamic part on the nominal static nest load",
           origin="paper", order=21, streaming=Streaming()),
)
