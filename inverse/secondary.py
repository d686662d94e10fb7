"""Secondary-suspension (spring nest + friction wedge) forces from accelerations.

Three ways, one function each:

- :func:`kelvin_voigt` — the paper's step 1: double integration of the car-body and sideframe
  accelerations at the two ends of each nest, then F = F0 − k Δz − c Δż on top of the static nest
  load F0 (Δz = z_carbody − z_sideframe, so compression is +). The wedge's friction is either an
  equivalent viscous c (``damping="viscous"``, the paper's Kelvin–Voigt) or Coulomb friction
  proportional to the spring force (``damping="coulomb"``, the nominal wedge of ``wagon-data.md``).
- :func:`eq13` — the paper's simplified eq. (13): F = 0.125 (M_c + J_cy / L_c²)(a_m + g).
- :func:`rigid_body` — Newton–Euler of the rigid car body and bolsters: bounce, pitch and roll of
  the four nest forces from the four car-body accelerations (and the lateral ones), without any
  integration; only the warp (twist) combination, which a rigid body cannot sense, is taken from
  :func:`kelvin_voigt`.

All forces in N, nests ordered b1l, b1r, b2l, b2r; lateral forces are those of the nest on the
bolster (+y).
"""
from __future__ import annotations

import math

import numpy as np

from scenarios.errors import ScenarioError
from scenarios.wagon import WagonParameters

from .integration import double_integrate

WEDGE_REFERENCE_AMPLITUDE_M = 0.010
"""Nest deflection amplitude [m] at which the equivalent viscous damping of the friction wedge
dissipates as much energy per cycle as the wedge (a 20 mm dip or a 10 mm cross level at 60 km/h
moves the loaded nests by about this much)."""

COULOMB_VELOCITY_MS = 0.002
"""Regularisation of sign(Δż) for Coulomb friction, tanh(Δż / v_ε) [m/s]."""

DAMPING_MODELS = ("viscous", "coulomb")


def nest_stiffness(wagon: WagonParameters) -> float:
    """Vertical stiffness of one spring nest with its two wedge control springs in parallel
    [N/m]."""
    return wagon.nest_vertical_stiffness + 2.0 * wagon.wedge_control_stiffness


def equivalent_wedge_damping(wagon: WagonParameters,
                             amplitude_m: float = WEDGE_REFERENCE_AMPLITUDE_M) -> float:
    """Equivalent viscous damping of one nest's friction wedges [N s/m].

    Energy balance over one cycle of amplitude X at the car-body bounce frequency ω_b: the wedge
    dissipates 4 F_f X with F_f = μ_w F0 (friction proportional to the static nest load), a
    damper π c ω_b X²; so c = 4 μ_w F0 / (π ω_b X). Nominal values only (μ_w, F0, ω_b from the
    wagon parameters), never fitted to a run.

    Parameters
    ----------
    wagon : WagonParameters
    amplitude_m : float  Reference deflection amplitude X [m]
    """
    if not amplitude_m > 0:
        raise ScenarioError(f"wedge reference amplitude = {amplitude_m!r} m: must be > 0")
    omega = 2 * math.pi * wagon.bounce_frequency
    return 4.0 * wagon.wedge_friction_ratio * wagon.static_nest_load / (math.pi * omega
                                                                       * amplitude_m)


def relative_motion(acc_top: np.ndarray, acc_bottom: np.ndarray, dt: float,
                    cutoff_hz: float | None, scheme: str = "newmark"):
    """Relative displacement and velocity top − bottom [m, m/s] of a suspension element from the
    accelerations of its two ends [m/s²]."""
    return double_integrate(np.asarray(acc_top) - np.asarray(acc_bottom), dt, cutoff_hz, scheme)


def kelvin_voigt(acc_carbody_z: np.ndarray, acc_sideframe_z: np.ndarray, dt: float,
                 wagon: WagonParameters, cutoff_hz: float | None, damping: str = "viscous",
                 c_eq: float | None = None, scheme: str = "newmark",
                 acc_carbody_y: np.ndarray | None = None,
                 acc_sideframe_y: np.ndarray | None = None) -> dict:
    """Nest forces from the double integration of the nest-end accelerations (paper step 1).

    Parameters
    ----------
    acc_carbody_z, acc_sideframe_z : arrays (n, 4)  Vertical accelerations at the car-body and
        sideframe ends of the nests b1l, b1r, b2l, b2r [m/s²]
    dt : float  Sample step [s]
    wagon : WagonParameters  Nominal wagon (F0, k, μ_w)
    cutoff_hz : float or None  Drift-control high-pass [Hz] (None: integrate from rest)
    damping : str  "viscous" (c_eq Δż) or "coulomb" (μ_w |F_spring| tanh(Δż / v_ε))
    c_eq : float or None  Viscous damping [N s/m]; default :func:`equivalent_wedge_damping`
    scheme : str  "newmark" or "zhai" (the paper's)
    acc_carbody_y : array (n, 2) or None  Lateral car-body accelerations over bogies 1, 2 [m/s²]
    acc_sideframe_y : array (n, 4) or None  Lateral sideframe accelerations [m/s²]

    Returns
    -------
    dict with ``z`` (n, 4), ``y`` (n, 4) or None, ``dz`` (n, 4) relative displacement [m],
    ``c_eq`` [N s/m], ``k`` [N/m]
    """
    if damping not in DAMPING_MODELS:
        raise ScenarioError(f"ss damping = {damping!r}: must be one of {DAMPING_MODELS}")
    k = nest_stiffness(wagon)
    f0 = wagon.static_nest_load
    c = equivalent_wedge_damping(wagon) if c_eq is None else float(c_eq)
    n = acc_carbody_z.shape[0]
    fz = np.empty((n, 4))
    dz_all = np.empty((n, 4))
    for m in range(4):
        dz, dv = relative_motion(acc_carbody_z[:, m], acc_sideframe_z[:, m], dt, cutoff_hz,
                                 scheme)
        spring = f0 - k * dz
        if damping == "viscous":
            fz[:, m] = spring - c * dv
        else:
            fz[:, m] = spring - wagon.wedge_friction_ratio * np.abs(spring) * np.tanh(
                dv / COULOMB_VELOCITY_MS)
        dz_all[:, m] = dz
    fy = None
    if acc_carbody_y is not None and acc_sideframe_y is not None:
        ky = wagon.nest_lateral_stiffness
        fy = np.empty((n, 4))
        for m in range(4):
            dy, _ = relative_motion(acc_sideframe_y[:, m], acc_carbody_y[:, m // 2], dt,
                                    cutoff_hz, scheme)
            fy[:, m] = ky * dy        # force of the nest on the bolster, +y
    return {"z": fz, "y": fy, "dz": dz_all, "c_eq": c, "k": k}


def eq13(acc_carbody_z: np.ndarray, wagon: WagonParameters, static: str = "paper") -> np.ndarray:
    """Nest forces of the paper's eq. (13): F_ss = 0.125 (M_c + J_cy / L_c²)(a_m + g) [N].

    Parameters
    ----------
    acc_carbody_z : array (n, 4)  Car-body vertical acceleration a_m above each nest [m/s²]
    wagon : WagonParameters
    static : str  "paper": eq. (13) as printed (its static part 0.125 (M_c + J_cy/L_c²) g is not
        the static nest load); "nominal": the static nest load (M_c/4 + m_b/2) g plus the
        dynamic part 0.125 (M_c + J_cy/L_c²) a_m
    """
    me_half = 0.5 * wagon.equivalent_mass          # = 0.125 (M_c + J_cy / L_c²)
    if static == "paper":
        return me_half * (acc_carbody_z + wagon.gravity)
    if static == "nominal":
        return wagon.static_nest_load + me_half * acc_carbody_z
    raise ScenarioError(f"eq13 static = {static!r}: must be 'paper' or 'nominal'")


def rigid_body(acc_carbody_z: np.ndarray, wagon: WagonParameters,
               warp: np.ndarray | None = None, acc_carbody_y: np.ndarray | None = None,
               nest_height_m: float | None = None) -> dict:
    """Nest forces from the Newton–Euler equations of the rigid car body with its bolsters.

    With a_bs the car-body vertical acceleration above nest (b, s), a_b = (a_bl + a_br)/2 the
    one over bogie b (the bolster moves with it: the centre bowl is near rigid):

    - bounce and pitch, per bogie: S_1 = F_1l + F_1r = (M_c/4)(a_1 + a_2 + 2g)
      + J_cy (a_1 − a_2) / (4 L_c²) + m_b (a_1 + g), and S_2 likewise;
    - roll, summed over the bogies: y_n Σ_b (F_bl − F_br) = J_cx φ̈ − (z_c − z_n) Σ F_y, with
      φ̈ = Σ_b (a_bl − a_br) / (4 y_n) and Σ F_y = M_c ÿ_c from the lateral accelerations
      (taken at the car-body mass centre; dropped if absent);
    - warp W = (F_1l − F_1r) − (F_2l − F_2r): statically indeterminate for a rigid body, taken
      from ``warp`` (the Kelvin–Voigt forces) or zero.

    Parameters
    ----------
    acc_carbody_z : array (n, 4)  [m/s²]
    wagon : WagonParameters
    warp : array (n,) or None  Warp combination of the nest forces [N]
    acc_carbody_y : array (n, 2) or None  Lateral car-body accelerations over bogies 1, 2 [m/s²]
    nest_height_m : float or None  Height of the nests' lateral force above rail [m]; default the
        sideframe centre height

    Returns
    -------
    dict with ``z`` (n, 4) and ``y`` (n, 4) or None: lateral force of each nest on the bolster,
    from the car body's lateral and yaw inertia shared equally by the two nests of a bogie
    """
    cb, bol, g = wagon.carbody, wagon.bolster, wagon.gravity
    lc = wagon.bogie_semi_distance
    yn = wagon.sideframe_y
    zn = wagon.sideframe.z if nest_height_m is None else nest_height_m
    a = np.asarray(acc_carbody_z, dtype=float)
    a1 = 0.5 * (a[:, 0] + a[:, 1])
    a2 = 0.5 * (a[:, 2] + a[:, 3])
    m4 = cb.mass / 4.0
    j4 = cb.iyy / (4.0 * lc * lc)
    s1 = m4 * (a1 + a2 + 2 * g) + j4 * (a1 - a2) + bol.mass * (a1 + g)
    s2 = m4 * (a1 + a2 + 2 * g) + j4 * (a2 - a1) + bol.mass * (a2 + g)
    phi_dd = ((a[:, 0] - a[:, 1]) + (a[:, 2] - a[:, 3])) / (4.0 * yn)
    roll_moment = (cb.ixx + 2 * bol.ixx) * phi_dd
    fy = None
    if acc_carbody_y is not None:
        ay = np.asarray(acc_carbody_y, dtype=float)
        ay_c = 0.5 * (ay[:, 0] + ay[:, 1])
        roll_moment = roll_moment - (cb.z - zn) * cb.mass * ay_c
        # lateral and yaw inertia of the car body shared by the bogies like bounce and pitch
        jz4 = cb.izz / (4.0 * lc * lc)
        y1 = m4 * (ay[:, 0] + ay[:, 1]) + jz4 * (ay[:, 0] - ay[:, 1]) + bol.mass * ay[:, 0]
        y2 = m4 * (ay[:, 0] + ay[:, 1]) + jz4 * (ay[:, 1] - ay[:, 0]) + bol.mass * ay[:, 1]
        # the nests push the bolster: the car body's inertia force is their reaction's sum
        fy = np.column_stack([y1 / 2, y1 / 2, y2 / 2, y2 / 2])
    sum_diff = roll_moment / yn
    w = np.zeros_like(a1) if warp is None else np.asarray(warp, dtype=float)
    d1 = 0.5 * (sum_diff + w)
    d2 = 0.5 * (sum_diff - w)
    fz = np.column_stack([0.5 * (s1 + d1), 0.5 * (s1 - d1), 0.5 * (s2 + d2), 0.5 * (s2 - d2)])
    return {"z": fz, "y": fy}


def warp_of(fz: np.ndarray) -> np.ndarray:
    """Warp combination (F_1l − F_1r) − (F_2l − F_2r) of four nest forces [N]."""
    return (fz[:, 0] - fz[:, 1]) - (fz[:, 2] - fz[:, 3])
