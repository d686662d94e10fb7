"""The wagon's twist response: wheel unloading per mm of track twist, quasi-static.

The form of the standard twist test (EN 14363 §6.1, AAR M-1001 Chapter XI): the wagon stands
on track twisted over a base, and the drop of the most unloaded wheel's load, ΔQ/Q0, is read
per mm of twist. Two bases, separately:

- **bogie-centre twist**: the rails under one bogie are cross-levelled by h (left +h/2, right
  −h/2), those under the other bogie are level: the car body must warp or the wheels unload;
- **wheelbase twist**: one wheelset of one bogie cross-levelled by h, everything else level:
  the sideframes and the bogie's frame-warp stiffness take it.

Each case is a static equilibrium of the full 11-body model (``SolveStatic``, rails as given),
with the friction wedges either free (inactive: the elastic response of coils, centre bowl,
side bearers, primary and contacts) or locked (a linear spring of the sticking stiffness, no
friction limit). A real test's hysteresis loop lies between the two: the wedges stick until
the nest force changes by their friction force (about 24 kN loaded, 3 kN empty), then slip.
"""
from __future__ import annotations

import numpy as np

from scenarios.errors import SimulationError
from scenarios.wagon import WagonParameters

from .detail import ModelDetail
from .model import build_model

TWIST_BASES = ("bogie_centres", "wheelbase")
WEDGE_STATES = ("free", "locked")
RAIL_STEP_M = 0.00005
"""Largest change of a rail height between two static solves [m]."""


def wheel_loads(wagon: WagonParameters, rail_heights: dict[str, float],
                detail: ModelDetail | None = None, wedges: str = "free") -> dict[str, float]:
    """Static wheel loads [N] of the wagon standing on rails at the given heights.

    rail_heights : {wheel position "w1l" … "w4r": rail height [m, up +]}, missing ones level.
    wedges : "free" (wedges inactive: coils alone) or "locked" (each nest's wedges a linear
        spring of the sticking stiffness from the level equilibrium on: stiction without a
        friction limit, the upper bound of a real test's hysteresis loop)
    """
    if wedges not in WEDGE_STATES:
        raise ValueError(f"wedges = {wedges!r}: must be one of {WEDGE_STATES}")
    # free or locked, a wedge is the same in both wedge laws (inactive, or a spring of the
    # sticking stiffness): the bristle element is the one that is locked here
    detail = (detail or ModelDetail()).replace(wedge_law="bristle")
    model = build_model(wagon, 1.0, detail)
    try:
        return _static_wheel_loads(model, wagon, rail_heights, wedges, detail)
    finally:
        model.close()   # an unclosed Exudyn model is never freed


def _static_wheel_loads(model, wagon, rail_heights, wedges, detail) -> dict[str, float]:
    import exudyn as exu

    from .simulation import _settings

    mbs = model.mbs
    ss = _settings(detail, 1e-3, 1.0, 1e-3)
    ss.staticSolver.newton.absoluteTolerance = 1e-6
    ss.staticSolver.newton.relativeTolerance = 1e-10
    # the rails are raised in steps of at most 0.05 mm or a quarter of the static Hertz
    # approach from the level equilibrium, each solve starting from the last: a whole twist at
    # once would start with wheels lifted or pressed millimetres into the rail, where Newton
    # does not converge
    biggest = max([abs(v) for v in rail_heights.values()] + [0.0])
    n = 1 + int(np.ceil(biggest / min(RAIL_STEP_M, wagon.hertz_static_compression / 4)))
    console = exu.config.printToConsole
    exu.config.printToConsole = False
    try:
        for k in range(n):
            f = k / (n - 1) if n > 1 else 1.0
            for pos, var in model.rail_height_vars.items():
                var.SetValue(f * float(rail_heights.get(pos, 0.0)))
            try:
                ok = mbs.SolveStatic(ss)
            except Exception as exc:  # exudyn raises its own error types
                raise SimulationError(f"twist: static equilibrium failed at {f:.0%} of the "
                                      f"twist: {exc}") from None
            if not ok:
                raise SimulationError(f"twist: static equilibrium did not converge at {f:.0%} "
                                      "of the twist")
            st = mbs.systemData.GetSystemState(exu.ConfigurationType.Current)
            mbs.systemData.SetSystemState(st, configuration=exu.ConfigurationType.Initial)
            if k == 0 and wedges == "locked":
                _lock_wedges(model)
    finally:
        exu.config.printToConsole = console
    OV = exu.OutputVariableType
    return {pos: -float(np.asarray(model.mbs.GetObjectOutput(
        model.elements[f"wheel_rail_{pos}"], OV.ForceLocal))[2]) for pos, _, _ in model.wheels}


def _lock_wedges(model) -> None:
    """Turn each nest's wedge element into a plain spring of the sticking stiffness, unloaded
    at the current (level, static) relative position."""
    import exudyn as exu

    mbs = model.mbs
    for pos in model.wedge_data_nodes:
        q0 = float(np.atleast_1d(mbs.GetMarkerOutput(
            model.wedge_coordinate_markers[pos], exu.OutputVariableType.Coordinates,
            configuration=exu.ConfigurationType.Current))[0])
        o = model.elements[f"friction_wedges_{pos}"]
        mbs.SetObjectParameter(o, "stiffness", model.detail.wedge_sticking_stiffness)
        mbs.SetObjectParameter(o, "offset", q0)
        mbs.SetObjectParameter(o, "stickingStiffness", 0.0)
        mbs.SetObjectParameter(o, "dynamicFrictionForce", 0.0)
        mbs.SetObjectParameter(o, "activeConnector", True)


def twist_rails(base: str, twist: float) -> dict[str, float]:
    """Rail heights [m] of a twist of ``twist`` [m] over ``base`` (see the module text): the
    cross level h = twist under the first bogie's wheelsets (bogie centres) or under the first
    wheelset only (wheelbase), left rail +h/2, right rail −h/2."""
    if base not in TWIST_BASES:
        raise ValueError(f"twist base = {base!r}: must be one of {TWIST_BASES}")
    axles = (1, 2) if base == "bogie_centres" else (1,)
    out = {}
    for j in axles:
        out[f"w{j}l"], out[f"w{j}r"] = +twist / 2, -twist / 2
    return out


def twist_response(wagon: WagonParameters, base: str, twist_m: float = 0.010,
                   detail: ModelDetail | None = None, wedges: str = "free") -> dict:
    """Wheel unloading of a quasi-static twist.

    Returns
    -------
    dict: ``twist_mm``, ``wheel_loads_N`` (per wheel), ``max_unloading`` (max over wheels of
    (Q0 − Q)/Q0), ``unloading_per_mm`` [1/mm] (that divided by the twist in mm), ``wheel``
    (the most unloaded one), ``q0_N``.
    """
    q = wheel_loads(wagon, twist_rails(base, twist_m), detail, wedges)
    q0 = wagon.static_wheel_load
    wu = {pos: (q0 - f) / q0 for pos, f in q.items()}
    worst = max(wu, key=wu.get)
    return {"base": base, "wedges": wedges, "twist_mm": twist_m * 1e3, "wheel_loads_N": q,
            "max_unloading": wu[worst], "unloading_per_mm": wu[worst] / (twist_m * 1e3),
            "wheel": worst, "q0_N": q0}
