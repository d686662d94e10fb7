"""Parameters the forward (truth) model needs beyond ``scenarios.wagon.WagonParameters``.

``wagon-data.md`` gives stiffnesses, clearances and contact constants; a 3-D multibody model
also needs a few geometric and numerical details that the data sheet leaves out (where the
centre bowl sits, how wide a spring nest is, small structural damping, the stiffness of a
sticking friction wedge). They live here, one frozen dataclass, each marked **assumed
(forward model)** with the reasoning, so that none is a constant hidden in the model code.
None of them was tuned to match the paper's VAMPIRE figures.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from scenarios.errors import ScenarioError
from scenarios.params import ParameterSet

SECONDARY_MODELS = ("wedges", "kelvin_voigt")
TRACK_MODELS = ("rigid", "flexible")
WEDGE_LAWS = ("bristle", "elastoplastic")
_CHOICES = {"secondary": SECONDARY_MODELS, "track": TRACK_MODELS, "wedge_law": WEDGE_LAWS}


@dataclass(frozen=True)
class ModelDetail(ParameterSet):
    """Geometry, small damping and solver details of the Exudyn wagon model. SI units."""

    PREFIX = "detail"             # names the set in errors (not a field)

    # --- car body / bolster interface ------------------------------------------------------
    centre_bowl_height: float = 0.70
    """Height of the centre bowl (car-body / bolster contact) above rail [m]; assumed, typical
    centre-plate height of a three-piece bogie."""
    centre_bowl_radius: float = 0.178
    """Rim radius of the centre bowl [m]; assumed, 14 in (356 mm) bowl. The vertical contact is
    four one-sided points on this rim, so the body can rock on the rim and lift off."""
    centre_bowl_damping: float = 2.0e5
    """Contact damping of the whole centre bowl [N s/m] (acts only while in contact); assumed,
    about 2 % of critical for the bolster on the bowl stiffness."""
    centre_bowl_horizontal_stiffness: float = 1.0e8
    """Centre pin / bowl rim, longitudinal and lateral [N/m]; assumed near rigid."""
    centre_bowl_yaw_stiffness: float = 1.0e5
    """Bogie yaw against the car body [N m/rad]; assumed small (bowl friction is not modelled)."""
    centre_bowl_yaw_damping: float = 5.0e4
    """Bogie yaw damping against the car body [N m s/rad]; assumed, stands for bowl and side
    bearer friction in yaw."""
    side_bearer_damping: float = 5.0e4
    """Contact damping of one side bearer while closed [N s/m]; assumed."""

    coupler_stiffness: float = 5.0e6
    """Longitudinal restraint of the car body by the train (draft gear) [N/m]; assumed. In the
    moving-irregularity formulation the wagon's rolling motion in x is otherwise neutral and
    drifts."""
    coupler_damping: float = 2.0e5
    """Longitudinal damping of the car body by the train [N s/m]; assumed."""

    # --- spring nest ---------------------------------------------------------------------
    nest_half_spread: float = 0.15
    """Half width (x and y) of the 3 x 3 coil group of one nest [m]; assumed. Gives the nest
    its rotational stiffness (2/3) k a²."""
    nest_vertical_damping: float = 5.0e3
    """Coil internal damping per nest, vertical [N s/m]; assumed (< 1 % critical)."""
    nest_lateral_damping: float = 5.0e3
    """Coil internal damping per nest, lateral and longitudinal [N s/m]; assumed."""
    gib_damping: float = 2.0e4
    """Damping of a closed bolster gib [N s/m]; assumed."""

    # --- friction wedges -------------------------------------------------------------------
    wedge_sticking_stiffness: float = 5.0e7
    """Tangential stiffness of a sticking wedge (its column contact) [N/m]; assumed: 24 kN
    break-out after about 0.5 mm, the order of the column-face contact compliance."""
    wedge_sticking_damping_ratio: float = 0.02
    """Damping of the sticking wedge as a fraction of critical for the sprung mass of one
    nest (a quarter car body and half a bolster) on the stick stiffness; assumed. Gives
    4.4e4 N s/m loaded, 1.6e4 N s/m empty. A fixed value cannot suit both loads: the empty
    wedges' friction is only 3.2 kN, and 5e4 N s/m at a few cm/s of bristle motion would
    rival it. Loaded (bristle law), 1 % let the locked car body ring at 10 Hz for seconds after
    the dip; 4 % made the damping force, which vanishes when the wedge breaks away, kick a
    sideframe by 90 m/s² for one sample in Case 2. Wheel-load peaks moved by under 0.6 kN over
    that range."""

    wedge_regularisation_velocity: float = 0.0
    """Model form of the bristle wedges (``wedge_law = "bristle"`` only). 0: the bristle
    stick/slip model. > 0: regularised Coulomb friction, proportional to the relative velocity
    below this value [m/s] (no stick state: the wedge acts as a stiff viscous damper at small
    velocities, the paper's own assumption); the robustness suite uses it as a model-form
    mismatch."""

    wedge_law: str = "elastoplastic"
    """How the stick/slip of the wedges is computed. ``"elastoplastic"`` (default): an
    elasto-plastic (Dahl-like, rate-independent) law in the spring nest's own element: force
    clamp(k (u - z) + d u', -F_down, F_up) with the anchor z updated by return mapping at
    every step (``forward.laws.wedge_friction``, ``wedge_anchor``); the level is implicit in
    the step (load-proportional wedges: mu_w times the coil force of the same step; constant
    wedges: the stick range [-F_up, F_down] that the control spring's force and the direction
    of the friction force set). It cannot reverse at a stop: the force leaves the friction
    level along the stick stiffness. Its WR, PS and SS peaks at h = 5e-4 s are within 0.1 % of
    a quarter-step run on Case 1, Case 2, Table 1 at 60 km/h and the empty Case 2
    (``benchmarks/truth_convergence.py``). ``"bristle"``: Exudyn's bristle element
    (``CoordinateSpringDamperExt``, a stick/slip switch in its post-Newton step; the friction
    level set per step from the nest force, one step late), the truth before; it applies the
    friction reversed for one step where a slipping wedge comes to rest, and its peaks move by
    up to 16 % with the step (the empty Case 2)."""

    def wedge_sticking_damping(self, wagon) -> float:
        """Bristle damping [N s/m] for this wagon's load state."""
        m = wagon.carbody.mass / 4.0 + wagon.bolster.mass / 2.0
        return 2.0 * self.wedge_sticking_damping_ratio * math.sqrt(
            self.wedge_sticking_stiffness * m)

    wedges_per_side: int = 2
    """Friction wedges per spring nest (Barber S-2: 2)."""

    secondary: str = "wedges"
    """Model of the vertical secondary suspension. ``"wedges"``: load coils (compression only,
    coil bind) with stick/slip friction wedges, the wagon as built. ``"kelvin_voigt"``: the
    paper-assumption truth, exactly what the paper's inverse assumes: per nest a linear spring
    of the inverse's stiffness (coils + wedge control springs) and a viscous damper of the
    inverse's equivalent wedge damping, both from the nominal parameters
    (``scenarios.suspension``), no friction, no coil bind; and the bolster held to the car
    body (it does not rock on the centre bowl), because the paper's nests sit between the car
    body and the sideframes, where its accelerometers are. Everything else unchanged."""

    # --- track -------------------------------------------------------------------------------
    track: str = "rigid"
    """``"rigid"``: the wheels run on rigid rails (the rail heights are the track geometry).
    ``"flexible"``: under each wheel a vertical track moving with the wagon, three masses in
    series (rail, sleeper, ballast) on rail pad, ballast and subgrade springs and dampers
    (Zhai's ballasted track); the geometry is then the unloaded rail height."""
    track_pad_stiffness: float = 65e6
    """Rail pad (fastening) stiffness per rail seat [N/m]; lit: Zhai's ballasted track."""
    track_pad_damping: float = 75e3
    """Rail pad damping per rail seat [N s/m]; lit: Zhai's ballasted track."""
    track_ballast_stiffness: float = 137.75e6
    """Ballast stiffness under one rail seat [N/m]; lit: Zhai."""
    track_ballast_damping: float = 58.8e3
    """Ballast damping under one rail seat [N s/m]; lit: Zhai."""
    track_ballast_mass: float = 531.0
    """Vibrating ballast mass under one rail seat [kg]; lit: Zhai."""
    track_subgrade_stiffness: float = 77.5e6
    """Subgrade stiffness under one rail seat [N/m]; lit: Zhai."""
    track_subgrade_damping: float = 31.15e3
    """Subgrade damping under one rail seat [N s/m]; lit: Zhai."""
    track_sleeper_mass: float = 125.0
    """Half a concrete sleeper (one rail seat) [kg]; assumed (a 250 kg mono-block sleeper)."""
    track_sleeper_spacing: float = 0.6
    """Sleeper spacing [m]; lit: Zhai."""
    track_rail_bending_stiffness: float = 6.625e6
    """E I of one rail [N m²]; lit: UIC 60 rail (I = 3217 cm⁴, E = 206 GPa)."""
    track_rail_mass_per_m: float = 60.64
    """Mass of one rail per metre [kg/m]; lit: UIC 60 rail."""

    def track_support_count(self) -> float:
        """Number of rail seats that carry one wheel statically [-].

        Winkler beam: rail E I on a foundation of modulus u = k_s / a (k_s the series stiffness
        of pad, ballast and subgrade of one seat, a the sleeper spacing) deflects under a wheel
        load Q by Q β / (2 u), β = (u / (4 E I))^(1/4); so the wheel sees k = 2 u / β, which is
        k_s times this number (2.9 with Zhai's values: 81 MN/m per wheel)."""
        ks = 1.0 / (1.0 / self.track_pad_stiffness + 1.0 / self.track_ballast_stiffness
                    + 1.0 / self.track_subgrade_stiffness)
        u = ks / self.track_sleeper_spacing
        beta = (u / (4.0 * self.track_rail_bending_stiffness)) ** 0.25
        return 2.0 * u / beta / ks

    def track_wheel_stiffness(self) -> float:
        """Static vertical track stiffness under one wheel [N/m]: the seats' series stiffness
        times :meth:`track_support_count`."""
        ks = 1.0 / (1.0 / self.track_pad_stiffness + 1.0 / self.track_ballast_stiffness
                    + 1.0 / self.track_subgrade_stiffness)
        return ks * self.track_support_count()

    # --- primary (adapter / pedestal) -----------------------------------------------------
    primary_lateral_shear_stiffness: float = 1.0e6
    """Lateral stiffness inside the ±5 mm pedestal clearance [N/m]; assumed: stands for the
    adapter friction and the pendulum action of the sideframe, keeps the sideframe centred."""
    primary_lateral_damping: float = 2.0e4
    """Lateral and longitudinal damping per axlebox [N s/m]; assumed."""
    primary_yaw_stiffness: float = 1.0e4
    """Adapter yaw in the pedestal jaws [N m/rad]; assumed small (the wheelset's yaw against the
    bogie comes from the longitudinal springs of the two axleboxes)."""
    primary_spin_stiffness: float = 1.0e3
    """Pitch of the sideframe against the axle bearing [N m/rad]; tiny (the bearing turns
    freely; the wheelset's own spin perturbation is constrained, it rolls at V/r0)."""
    primary_rotational_damping: float = 1.0e3
    """Rotational damping per axlebox [N m s/rad]; assumed."""

    # --- wheel-rail ------------------------------------------------------------------------
    creep_force_floor: float = 1e-6
    """Added to mu_k N when forming the Johnson-Vermeulen ratio [N], so that an unloaded wheel
    (N = 0) gives creep force 0 and never 0/0."""
    include_normal_force_tilt: bool = True
    """Add the lateral component -/+ lambda N of the normal force on the coned tread to the
    lateral wheel-rail force."""

    # --- solver ------------------------------------------------------------------------------
    spectral_radius: float = 0.8
    """Generalized-alpha spectral radius at infinite frequency; damps the contact's numerical
    high-frequency response."""
    newton_absolute_tolerance: float = 1e-1
    """Newton residual tolerance [N]. Exudyn-notes §5: 1e-10 stagnates at the noise floor. With
    this value and ``newton_relative_tolerance`` = 1e-4, Case 1 takes 1.08 Newton iterations per
    step, and wheel loads differ by at most 31 N (0.02 % of Q0) from a 1e-5 / 1e-10 run, which
    takes 3.1 iterations per step and 50 % more time."""
    newton_relative_tolerance: float = 1e-4
    newton_max_iterations: int = 25
    discontinuous_tolerance: float = 1e-3
    """Tolerance of the post-Newton (stick/slip switching) iteration of the friction wedges.
    Exudyn's default (1) accepts steps with an unresolved switch, which showed as single-sample
    sideframe acceleration spikes of 90 m/s²; at 1e-2 and below the results no longer change."""
    discontinuous_max_iterations: int = 10
    divergence_displacement: float = 0.5
    """A body displaced more than this from its static position means the run diverged [m]."""

    def __post_init__(self) -> None:
        for name, allowed in _CHOICES.items():
            if getattr(self, name) not in allowed:
                raise ScenarioError(f"detail.{name} = {getattr(self, name)!r}: must be one of "
                                    f"{allowed}")
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or f.name in _CHOICES:
                continue
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ScenarioError(f"detail.{f.name} = {v!r}: must be a finite number >= 0")
        if self.wedge_law != "bristle" and self.wedge_regularisation_velocity > 0:
            raise ScenarioError("detail.wedge_regularisation_velocity: the regularised wedge is "
                                "a form of the bristle element; it needs detail.wedge_law = "
                                "'bristle'")
        if not 0.0 <= self.spectral_radius <= 1.0:
            raise ScenarioError(f"detail.spectral_radius = {self.spectral_radius!r}: must be "
                                "in [0, 1]")

