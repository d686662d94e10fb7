"""The paper's simplified vertical inverse model (Figure 8, eqs. (12)–(13)).

Three vertical DoFs per wheel, a chain from the car body to the rail:

1. the car body at the nest, the equivalent mass M_e of eq. (12) — its equation of motion *is*
   eq. (13), M_e (a_m + g) = F_ss, with a_m measured, so this DoF is prescribed by the
   accelerometer and gives the SS force without integration;
2. half a sideframe (m_sf / 2) over the wheel, on the primary Kelvin–Voigt spring;
3. half a wheelset (m_w / 2) on the Hertz contact (5), with the rail height μ(x) under the wheel.

Why these three: they are the masses a vertical force passes through between the accelerometer
and the rail, each carrying its own spring (nest, primary, contact); the wheel and the sideframe
are needed because their inertia (about 1.7 t per axle) enters the wheel load directly, and the
Hertz spring because the rail height under the wheel drives the wheelset. Pitch of the sideframe
and roll of the wheelset are dropped: the two halves of a sideframe move independently (each
nest's force splits equally between its two axleboxes) and each wheel sees only its own rail.
DoFs 2 and 3 are integrated with Zhai's explicit method (ψ = φ = ½).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from scenarios import channels as ch_names
from scenarios.wagon import WagonParameters

from .integration import ZHAI_PHI, ZHAI_PSI, substeps, zhai_substeps

SIMPLIFIED_STEP = 2.5e-4
"""Internal step [s]: h ω_max ≈ 0.4 for the half wheelset on the Hertz and primary springs."""

# parameter vector slots of the chains
(C_MSF2, C_MW2, C_KP, C_CP, C_FP0, C_CH, C_D0, C_G) = range(8)
N_CHAIN_PAR = 8
N_CHAIN_REC = 16   # records: PS force (8 wheels), WR force (8 wheels)

_NEST_OF_WHEEL = ch_names.WHEEL_NEST_INDEX   # wheel -> the nest over its sideframe half


@njit(cache=True)
def _chain_acc(q, v, u, p, acc, rec):
    """Accelerations (16) and forces (16) of the 8 chains: q, v = sideframe halves (0-7) and
    half wheelsets (8-15); u = F_ss (4 nests), rail heights (8); rec[0:8] PS, rec[8:16] WR."""
    msf2 = p[C_MSF2]; mw2 = p[C_MW2]; kp = p[C_KP]; cp = p[C_CP]; fp0 = p[C_FP0]
    ch = p[C_CH]; d0 = p[C_D0]; g = p[C_G]
    for w in range(8):
        fp = fp0 - kp * (q[w] - q[8 + w]) - cp * (v[w] - v[8 + w])
        delta = d0 + u[4 + w] - q[8 + w]
        qn = ch * delta * math.sqrt(delta) if delta > 0.0 else 0.0
        acc[w] = (-0.5 * u[_NEST_OF_WHEEL[w]] + fp) / msf2 - g
        acc[8 + w] = (qn - fp) / mw2 - g
        rec[w] = fp
        rec[8 + w] = qn


def simulate_chains(fss_z: np.ndarray, rail: np.ndarray, dt_in: float, wagon: WagonParameters,
                    step: float = SIMPLIFIED_STEP) -> tuple[np.ndarray, np.ndarray, dict]:
    """PS and WR forces of the simplified model.

    Parameters
    ----------
    fss_z : array (n, 4)  Nest forces b1l … b2r [N, compression +]
    rail : array (n, 8)  Rail heights under w1l … w4r [m]
    dt_in : float  [s]
    wagon : WagonParameters

    Returns
    -------
    (ps, wr, info) : arrays (n, 8) [N] and a dict with the step
    """
    nsub = substeps(dt_in, step)
    p = np.empty(N_CHAIN_PAR)
    p[C_MSF2], p[C_MW2] = wagon.sideframe.mass / 2, wagon.wheelset.mass / 2
    p[C_KP], p[C_CP] = wagon.primary_vertical_stiffness, wagon.primary_vertical_damping
    p[C_FP0], p[C_CH] = wagon.static_primary_load, wagon.hertz_coefficient
    p[C_D0], p[C_G] = wagon.hertz_static_compression, wagon.gravity
    x = np.ascontiguousarray(np.column_stack([fss_z, rail]), dtype=float)
    # start at rest in the static equilibrium of the first samples (no start-up transient)
    g = wagon.gravity
    fp = 0.5 * x[0, list(_NEST_OF_WHEEL)] + p[C_MSF2] * g
    qn = np.maximum(fp + p[C_MW2] * g, 0.0)
    zw = p[C_D0] + x[0, 4:] - (qn / p[C_CH]) ** (2.0 / 3.0)
    zs = zw + (p[C_FP0] - fp) / p[C_KP]
    out, _, _ = zhai_substeps(_chain_acc, x, nsub, dt_in, p, np.concatenate([zs, zw]), ZHAI_PSI,
                              ZHAI_PHI, N_CHAIN_REC, True)
    return out[:, :8], out[:, 8:], {"step_s": dt_in / nsub, "substeps": nsub,
                                    "integrator": "zhai"}
