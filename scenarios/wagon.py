"""The freight wagon: bodies (paper, Appendix 1), geometry and the suspension and contact
parameters that the paper leaves out (``scenarios/wagon-data.md``).

A parameter set is data: one frozen dataclass, every default with its source. Derived values
(total mass, static wheel load, static nest load, L_c, equivalent mass of equation (12)) are
computed from it, never typed in. Axes: x forward, y to the left, z up; origin at the centre of
the first axle at rail level. All values SI (m, kg, N, s, rad).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import ScenarioError
from .params import ParameterSet
from .tomlio import read_toml, write_toml_atomic

GRAVITY = 9.81
"""Acceleration due to gravity [m/s²] (the value the paper's eq. (13) and Exudyn runs use)."""

LOAD_STATES = ("loaded", "empty")
WEDGE_TYPES = ("variable", "constant")


@dataclass(frozen=True)
class Body:
    """A rigid body of Appendix 1.

    Parameters
    ----------
    mass : float  [kg]
    ixx, iyy, izz : float  Principal moments of inertia about roll, pitch, yaw axes [kg m²]
    z : float  Height of the mass centre above rail level [m]
    """

    mass: float
    ixx: float
    iyy: float
    izz: float
    z: float


@dataclass(frozen=True)
class WagonParameters(ParameterSet):
    """Nominal parameter set of the 11-body three-piece-bogie wagon.

    Sources: ``paper`` = Appendix 1 of the seed paper; ``lit``/``derived``/``assumed`` as in
    ``scenarios/wagon-data.md``. ``load`` selects which car body is used ("loaded" or "empty").
    """

    PREFIX = "wagon"              # names the set in errors (not a field)

    load: str = "loaded"

    # --- bodies (paper, Appendix 1) --------------------------------------------------------
    carbody_loaded: Body = Body(95617.0, 145949.0, 1224438.0, 1216588.0, 1.98)
    carbody_empty: Body = Body(11770.0, 17965.0, 150722.0, 149756.0, 1.00)
    bolster: Body = Body(665.0, 241.05, 24.3, 139.0, 0.44)
    sideframe: Body = Body(481.75, 78.544, 122.9, 108.8, 0.44)
    wheelset: Body = Body(1256.5, 372.9, 98.5, 372.9, 0.4575)

    # --- geometry (paper, Appendix 1; derived) ---------------------------------------------
    axle_x: tuple[float, float, float, float] = (0.0, -1.78, -11.97, -13.75)   # paper [m]
    sideframe_y: float = 0.812            # paper: sideframe / spring-nest lateral position [m]
    wheel_radius: float = 0.4575          # derived: wheelset centre height [m]
    contact_half_distance: float = 0.75   # derived: B_Wlr, 1435 mm gauge + rail head [m]
    side_bearer_y: float = 0.635          # assumed [m]

    # --- secondary suspension: spring nest and friction wedges ----------------------------
    nest_vertical_stiffness: float = 4.36e6     # lit: Barber S-2, 9 x 484 kN/m per side [N/m]
    nest_lateral_stiffness: float = 2.0e6       # assumed: coil shear ~0.45 x vertical [N/m]
    wedge_control_stiffness: float = 240e3      # lit: Barber S-2, each of 2 per side [N/m]
    wedge_type: str = "variable"                # "variable" (load-proportional) | "constant"
    wedge_friction_ratio: float = 0.10          # lit: mu_w, friction = mu_w x nest force
    wedge_angle: float = math.radians(36.3)     # lit: Barber constant damping [rad]
    wedge_column_friction: float = 0.25         # lit: Barber constant damping
    wedge_sticking_stiffness: float = 50e6      # assumed: a stuck nest's wedges, vertical [N/m]:
    #   the column-face contact compliance, break-out (mu_w x static nest load) after ~0.5 mm
    coil_bind_clearance: float = 0.040          # assumed: below loaded static position [m]
    coil_bind_stiffness: float = 50e6           # assumed [N/m]
    gib_clearance: float = 0.015                # assumed: bolster-sideframe lateral [m]
    gib_stiffness: float = 20e6                 # assumed [N/m]
    side_bearer_clearance: float = 0.006        # assumed [m]
    side_bearer_stiffness: float = 25e6         # assumed [N/m]
    centre_bowl_stiffness: float = 1e9          # assumed: one-sided vertical [N/m]
    centre_bowl_radius: float = 0.178           # assumed: a 14-inch (356 mm) centre plate,
    #   a usual freight-bogie size, not in the paper; the bolster tips beyond load x radius [m]
    centre_bowl_height: float = 0.70            # assumed: the centre plate above rail, where
    #   the car body rocks on the bolster (a typical centre-plate height) [m]

    # --- primary suspension (adapter-pedestal), per axlebox --------------------------------
    primary_vertical_stiffness: float = 100e6   # assumed: near rigid [N/m]
    primary_vertical_damping: float = 20e3      # assumed [N s/m]
    primary_lateral_stiffness: float = 10e6     # assumed: after clearance [N/m]
    primary_lateral_clearance: float = 0.005    # assumed [m]
    primary_longitudinal_stiffness: float = 10e6  # assumed: as lateral [N/m]
    primary_roll_stiffness: float = 1.0e6       # assumed: sideframe roll against the axle
    # bearing, per axlebox [N m/rad]: 100 MN/m over a +/-0.1 m wide adapter seat

    # --- wheel-rail contact ----------------------------------------------------------------
    hertz_coefficient: float = 0.86e11          # lit: Zhai, C_H [N/m^1.5]
    creep_longitudinal: float = 14.5e6          # derived: Kalker at Q0 [N]
    creep_lateral: float = 13.0e6               # derived: Kalker at Q0 [N]
    friction_coefficient: float = 0.3           # lit: mu_k, dry rail
    conicity: float = 0.05                      # lit: new 1:20 tread
    flange_clearance: float = 0.0095            # assumed [m]
    flange_stiffness: float = 50e6              # assumed [N/m]

    gravity: float = GRAVITY                    # [m/s²]

    def __post_init__(self) -> None:
        if self.load not in LOAD_STATES:
            raise ScenarioError(f"wagon.load = {self.load!r}: must be one of {LOAD_STATES}")
        if self.wedge_type not in WEDGE_TYPES:
            raise ScenarioError(
                f"wagon.wedge_type = {self.wedge_type!r}: must be one of {WEDGE_TYPES}")
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, Body):
                for g in dataclasses.fields(value):
                    v = getattr(value, g.name)
                    if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                        raise ScenarioError(f"wagon.{f.name}.{g.name} = {v!r}: must be a "
                                            "finite number > 0")
            elif isinstance(value, float) and f.name not in ("wedge_angle",):
                if not math.isfinite(value) or value < 0:
                    raise ScenarioError(f"wagon.{f.name} = {value!r}: must be a finite "
                                        "number >= 0")
        if len(self.axle_x) != 4:
            raise ScenarioError(f"wagon.axle_x = {self.axle_x!r}: needs 4 axle positions")
        _check_axles(self.axle_x)

    # --- load state ------------------------------------------------------------------------
    @property
    def carbody(self) -> Body:
        """The car body of the selected load state."""
        return self.carbody_loaded if self.load == "loaded" else self.carbody_empty

    def with_load(self, load: str) -> "WagonParameters":
        return dataclasses.replace(self, load=load)

    # --- derived geometry --------------------------------------------------------------------
    @property
    def bogie_x(self) -> tuple[float, float]:
        """Bogie centre (bolster, sideframe) positions [m]."""
        a = self.axle_x
        return (0.5 * (a[0] + a[1]), 0.5 * (a[2] + a[3]))

    @property
    def half_wheelbase(self) -> float:
        """Half the bogie wheelbase, the paper's L_w in eqs. (1)-(2) [m]."""
        return 0.5 * (self.axle_x[0] - self.axle_x[1])

    @property
    def bogie_semi_distance(self) -> float:
        """L_c of eq. (12): half the distance between bogie centres [m]."""
        b = self.bogie_x
        return 0.5 * (b[0] - b[1])

    @property
    def carbody_x(self) -> float:
        """Car-body mass-centre position, midway between bogies [m]."""
        return 0.5 * sum(self.bogie_x)

    # --- derived masses and loads ----------------------------------------------------------
    @property
    def total_mass(self) -> float:
        """Car body + 2 bolsters + 4 sideframes + 4 wheelsets [kg]."""
        return (self.carbody.mass + 2 * self.bolster.mass + 4 * self.sideframe.mass
                + 4 * self.wheelset.mass)

    @property
    def static_wheel_load(self) -> float:
        """Q0 = total weight / 8 [N]."""
        return self.total_mass * self.gravity / 8.0

    @property
    def static_nest_load(self) -> float:
        """Vertical force in one spring nest (with its wedges) at rest: a quarter of the car
        body plus half a bolster [N]."""
        return (self.carbody.mass / 4.0 + self.bolster.mass / 2.0) * self.gravity

    @property
    def static_primary_load(self) -> float:
        """Vertical force on one axlebox at rest: nest load plus half a sideframe [N]."""
        return self.static_nest_load / 2.0 + self.sideframe.mass * self.gravity / 2.0

    @property
    def nest_static_deflection(self) -> float:
        """Static compression of one spring nest [m]."""
        return self.static_nest_load / self.nest_vertical_stiffness

    @property
    def equivalent_mass(self) -> float:
        """M_e of eq. (12): (1/4)(M_c + J_cy / L_c²) [kg]."""
        return 0.25 * (self.carbody.mass + self.carbody.iyy / self.bogie_semi_distance ** 2)

    @property
    def hertz_static_compression(self) -> float:
        """Hertz approach at Q0: (Q0 / C_H)^(2/3) [m]."""
        return (self.static_wheel_load / self.hertz_coefficient) ** (2.0 / 3.0)

    @property
    def hertz_static_stiffness(self) -> float:
        """Linearised Hertz stiffness at Q0: 1.5 C_H δ0^(1/2) [N/m]."""
        return 1.5 * self.hertz_coefficient * math.sqrt(self.hertz_static_compression)

    @property
    def bounce_frequency(self) -> float:
        """Undamped car-body bounce on the four nests (bogies rigid) [Hz]."""
        return math.sqrt(4 * self.nest_vertical_stiffness / self.carbody.mass) / (2 * math.pi)

    # --- TOML ------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "wagon") -> "WagonParameters":
        names = {f.name: f for f in dataclasses.fields(cls)}
        kwargs: dict[str, Any] = {}
        for key, value in data.items():
            if key == "calibration":
                # provenance of a self-calibrated wagon (``wagon-inverse calibrate``): estimates,
                # standard errors, records; not a parameter
                if not isinstance(value, dict):
                    raise ScenarioError(f"{where}.calibration = {value!r}: must be a table")
                continue
            if key not in names:
                raise ScenarioError(f"{where}.{key}: unknown parameter")
            if isinstance(getattr(cls(), key), Body):
                if not isinstance(value, dict):
                    raise ScenarioError(f"{where}.{key} = {value!r}: must be a table")
                base = dataclasses.asdict(getattr(cls(), key))
                unknown = set(value) - set(base)
                if unknown:
                    raise ScenarioError(f"{where}.{key}.{sorted(unknown)[0]}: unknown field")
                base.update(value)
                kwargs[key] = Body(**{k: _number(v, f"{where}.{key}.{k}") for k, v in base.items()})
            elif key == "axle_x":
                kwargs[key] = tuple(_number(v, f"{where}.axle_x") for v in value)
            elif key in ("load", "wedge_type"):
                kwargs[key] = str(value)
            else:
                kwargs[key] = _number(value, f"{where}.{key}")
        try:
            wagon = cls(**kwargs)
        except ScenarioError as exc:    # which file's value it was
            raise (ScenarioError(f"{where}: {exc}") if where != "wagon" else exc) from None
        _check_plausible(wagon, data, where)
        return wagon

    @classmethod
    def load_toml(cls, path: str | Path) -> "WagonParameters":
        return cls.from_dict(read_toml(path), where=str(path))

    def save_toml(self, path: str | Path) -> None:
        write_toml_atomic(path, self.to_dict())


WHEELBASE_TOLERANCE_M = 1e-3
"""How far apart [m] the two bogies' wheelbases (``axle_x``) may be: the inverse models take
one wheelbase for both bogies (:attr:`WagonParameters.half_wheelbase`, the first bogie's),
the truth places every axle where it is given."""


def _check_axles(axle_x) -> None:
    """Refuse axle positions no wagon has: not finite, not from the front axle to the rear one
    (x forward, so decreasing), a wheelbase of zero, the two bogies overlapping, or bogies of
    different wheelbases (the inverse takes the first one's for both: the rear bogie's forces
    came out silently wrong; a zero wheelbase ended in a division by zero)."""
    a = [float(v) for v in axle_x]
    where = f"wagon.axle_x = {list(a)}"
    if not all(math.isfinite(v) for v in a):
        raise ScenarioError(f"{where}: must be finite numbers [m]")
    if not (a[0] > a[1] > a[2] > a[3]):
        raise ScenarioError(f"{where}: must decrease from the front axle to the rear one (x "
                            "forward, in metres: the nominal wagon's are 0, -1.78, -11.97, "
                            "-13.75), the first bogie's two axles before the second's")
    front, rear = a[0] - a[1], a[2] - a[3]
    if abs(front - rear) > WHEELBASE_TOLERANCE_M:
        raise ScenarioError(f"{where}: the bogies' wheelbases differ ({front:g} m and {rear:g} "
                            "m): the inverse models take one wheelbase for both bogies")


def stated_load(path: str | Path) -> str | None:
    """The load state a wagon parameter file states (its ``load`` key), or None where it gives
    parameters alone: then the load state is the record's (or ``--load``), not the dataclass's
    default "loaded" (an empty wagon's record inverted as loaded is 4x off)."""
    load = read_toml(path).get("load")
    return None if load is None else str(load)


PLAUSIBLE_FACTOR = 10.0
"""A parameter given in a wagon file within this factor of the nominal wagon's, either way, for
the quantities whose units are easily slipped (:data:`_UNIT_SLIPS`): a wagon other than the
nominal one stays well inside it, a value in tonnes, millimetres or kN/m falls far outside."""

_UNIT_SLIPS = {"mass": "kg (a value in tonnes is 1000 times too small)",
               "ixx": "kg m²", "iyy": "kg m²", "izz": "kg m²",
               "z": "m (a value in mm is 1000 times too large)",
               "wheel_radius": "m", "sideframe_y": "m", "contact_half_distance": "m",
               "side_bearer_y": "m", "centre_bowl_radius": "m",
               "nest_vertical_stiffness": "N/m (a value in kN/m is 1000 times too small)",
               "hertz_coefficient": "N/m^1.5"}


MAX_CLEARANCE_M = 0.2
"""Largest clearance (``*_clearance``: side bearers, gibs, coil bind, primary, flange) [m] a
wagon file may give: the nominal ones are 5-40 mm, and one in millimetres (6 for 0.006 m) is
metres of play; a zero (constant-contact side bearers) is allowed, so no factor of the nominal
is asked for. Unchecked, side_bearer_clearance = 6 took kalman's wheel loads on the empty
wagon's Case 2 up to 198 % off, two wheels at zero, without a word."""

FRACTIONS = {"wedge_friction_ratio": "0.10", "wedge_column_friction": "0.25",
             "friction_coefficient": "0.3", "conicity": "0.05"}
"""Dimensionless coefficients [-] a wagon file gives as fractions (at most 1, with the nominal
as the example): a value in per cent (10 for 0.10) is refused."""

GRAVITY_RANGE = (9.7, 9.9)
"""The gravity [m/s²] a wagon file may state: the Earth's at its surface (9.78-9.83); 1.0 is
a value in g, and every static load scales with it."""


def _check_plausible(wagon: "WagonParameters", data: dict[str, Any], where: str) -> None:
    """Refuse a value a wagon file gives far from the nominal wagon's (:data:`PLAUSIBLE_FACTOR`),
    a clearance beyond :data:`MAX_CLEARANCE_M`, a wedge angle not in (0, 90°) radians, a
    fraction (:data:`FRACTIONS`) above 1 or a gravity outside :data:`GRAVITY_RANGE`: almost
    always a unit slip, which would scale every force silently."""
    _check_units(wagon, data, where)
    nominal = WagonParameters()

    def check(name: str, field: str, got: float, ref: float) -> None:
        if ref > 0 and not ref / PLAUSIBLE_FACTOR <= got <= ref * PLAUSIBLE_FACTOR:
            raise ScenarioError(
                f"{where}.{name} = {got:g}: outside {ref / PLAUSIBLE_FACTOR:.4g} … "
                f"{ref * PLAUSIBLE_FACTOR:.4g}, {PLAUSIBLE_FACTOR:g} times the nominal wagon's "
                f"{ref:g} either way; the units are {_UNIT_SLIPS[field]}")

    for key, value in data.items():
        if isinstance(value, dict) and isinstance(getattr(nominal, key, None), Body):
            for g in value:
                check(f"{key}.{g}", g, getattr(getattr(wagon, key), g),
                      getattr(getattr(nominal, key), g))
        elif key in _UNIT_SLIPS:
            check(key, key, getattr(wagon, key), getattr(nominal, key))
    span = abs(wagon.axle_x[0] - wagon.axle_x[-1])
    ref = abs(nominal.axle_x[0] - nominal.axle_x[-1])
    if "axle_x" in data and not ref / PLAUSIBLE_FACTOR <= span <= ref * PLAUSIBLE_FACTOR:
        raise ScenarioError(f"{where}.axle_x = {list(wagon.axle_x)}: the axles span {span:g}, "
                            f"against the nominal wagon's {ref:g}; the units are m")


def _check_units(wagon: "WagonParameters", data: dict[str, Any], where: str) -> None:
    """The unit slips no factor of the nominal catches (:func:`_check_plausible`), of the keys
    ``data`` gives."""
    for key in data:
        value = getattr(wagon, key, None)
        if not isinstance(value, float):
            continue
        if key.endswith("_clearance") and value > MAX_CLEARANCE_M:
            raise ScenarioError(f"{where}.{key} = {value:g}: a clearance of more than "
                                f"{MAX_CLEARANCE_M:g} m; the units are m (a value in mm is "
                                "1000 times too large)")
        if key == "wedge_angle" and not 0.0 < value < math.pi / 2:
            raise ScenarioError(f"{where}.wedge_angle = {value:g}: must be in (0, "
                                f"{math.pi / 2:.4g}) rad; the units are radians "
                                f"({math.degrees(WagonParameters().wedge_angle):.1f}° is "
                                f"{WagonParameters().wedge_angle:.4g}): a value in degrees?")
        if key in FRACTIONS and value > 1.0:
            raise ScenarioError(f"{where}.{key} = {value:g}: above 1; it is a fraction "
                                f"(the nominal {FRACTIONS[key]}), not a value in per cent")
        if key == "gravity" and not GRAVITY_RANGE[0] <= value <= GRAVITY_RANGE[1]:
            raise ScenarioError(f"{where}.gravity = {value:g}: outside {GRAVITY_RANGE[0]:g} … "
                                f"{GRAVITY_RANGE[1]:g} m/s² (the Earth's at its surface); the "
                                "units are m/s², not g")


def check_overrides(wagon: "WagonParameters", overrides: dict[str, Any], where: str) -> None:
    """A run file's ``[wagon] overrides`` held to a wagon file's plausibility
    (:func:`_check_plausible`)."""
    _check_plausible(wagon, overrides, where)


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where} = {value!r}: must be a number")
    return float(value)
