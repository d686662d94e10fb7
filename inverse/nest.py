"""Spring-nest (load coils + friction wedges) forces from the relative motion of its two ends:
the paper's step 1 (:func:`kelvin_voigt`), and the nominal nest properties the other models use.

F = F0 − k Δz − c Δż on top of the static nest load F0 (Δz = z_carbody − z_sideframe, so
compression is +). The wedge's friction is either an equivalent viscous c (``damping="viscous"``,
the paper's Kelvin–Voigt) or Coulomb friction proportional to the spring force
(``damping="coulomb"``, the nominal wedge of the wagon data). All forces in N, nests ordered
b1l, b1r, b2l, b2r; lateral forces are those of the nest on the bolster (+y).
"""
from __future__ import annotations


import numpy as np

from scenarios.errors import ScenarioError
# k and c of the Kelvin-Voigt nest live in scenarios/, so that the truth's paper-assumption
# variant uses the very same values
from scenarios.suspension import (WEDGE_REFERENCE_AMPLITUDE_M,  # noqa: F401
                                  equivalent_wedge_damping, nest_stiffness)
from scenarios.wagon import WagonParameters

from .integration import double_integrate

COULOMB_VELOCITY_MS = 0.002
"""Regularisation of sign(Δż) for Coulomb friction, tanh(Δż / v_ε) [m/s]."""

DAMPING_MODELS = ("viscous", "coulomb")


def relative_motion(acc_top: np.ndarray, acc_bottom: np.ndarray, dt: float,
                    cutoff_hz: float | None, scheme: str = "newmark", anchor=None):
    """Relative displacement and velocity top − bottom [m, m/s] of a suspension element from the
    accelerations of its two ends [m/s²]; ``anchor``: its low-frequency part, if known [m]
    (:func:`inverse.integration.double_integrate`)."""
    return double_integrate(np.asarray(acc_top) - np.asarray(acc_bottom), dt, cutoff_hz, scheme,
                            anchor)


def kelvin_voigt(acc_carbody_z: np.ndarray, acc_sideframe_z: np.ndarray, dt: float,
                 wagon: WagonParameters, cutoff_hz: float | None, damping: str = "viscous",
                 c_eq: float | None = None, scheme: str = "newmark",
                 acc_carbody_y: np.ndarray | None = None,
                 acc_sideframe_y: np.ndarray | None = None,
                 anchor_z: np.ndarray | None = None) -> dict:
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
    anchor_z : array (n, 4) or None  Low-frequency vertical relative displacement of each nest
        [m] that the drift control keeps (None: the part below the cut-off is removed)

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
    # the four nests' drift filters in one pass over their columns (each column on its own)
    dz, dv = relative_motion(acc_carbody_z, acc_sideframe_z, dt, cutoff_hz, scheme, anchor_z)
    spring = f0 - k * dz
    if damping == "viscous":
        fz = spring - c * dv
    else:
        fz = spring - wagon.wedge_friction_ratio * np.abs(spring) * np.tanh(
            dv / COULOMB_VELOCITY_MS)
    fy = None
    if acc_carbody_y is not None and acc_sideframe_y is not None:
        # nests b1l, b1r under the car body's bogie-1 sensor, b2l, b2r under bogie 2's
        dy, _ = relative_motion(acc_sideframe_y, np.asarray(acc_carbody_y)[:, [0, 0, 1, 1]],
                                dt, cutoff_hz, scheme)
        fy = wagon.nest_lateral_stiffness * dy     # force of the nest on the bolster, +y
    return {"z": fz, "y": fy, "dz": dz, "c_eq": c, "k": k}
