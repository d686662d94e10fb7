"""The secondary suspension as the paper's inverse sees it: a linear spring and a viscous damper
per spring nest, their values computed from the nominal wagon parameters.

One source for both sides: the inverse (``inverse.nest``) integrates accelerations and
multiplies by these k and c; the truth model's paper-assumption variant
(``ModelDetail(secondary="kelvin_voigt")``) puts exactly these elements in the wagon, so that the
inverse can be checked where its assumptions hold.
"""
from __future__ import annotations

import math

from .errors import ScenarioError
from .wagon import WagonParameters

WEDGE_REFERENCE_AMPLITUDE_M = 0.010
"""Nest deflection amplitude [m] at which the equivalent viscous damping of the friction wedge
dissipates as much energy per cycle as the wedge (a 20 mm dip or a 10 mm cross level at 60 km/h
moves the loaded nests by about this much)."""

WEDGES_PER_NEST = 2
"""Friction wedges, each on its own control spring, per spring nest (Barber S-2)."""


def nest_stiffness(wagon: WagonParameters) -> float:
    """Vertical stiffness of one spring nest with its two wedge control springs in parallel
    [N/m]."""
    return wagon.nest_vertical_stiffness + WEDGES_PER_NEST * wagon.wedge_control_stiffness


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
