"""Typed, frozen option sets of the inverse methods.

Each method declares its options as a frozen dataclass built from the groups below (a method
takes the groups whose physics it uses). Every field is made with :func:`option`, which records
its type, unit, allowed values or bounds and a one-line description; the dataclass checks them
when it is built, and :meth:`Options.from_kwargs` refuses an option the method does not have,
naming it. The command line builds ``invert``'s flags from the same fields.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from scenarios.errors import ScenarioError

from .integration import LONGEST_WAVELENGTH_M

KINDS = {"float": float, "int": int, "bool": bool, "str": str}


def option(kind: str, default: Any, doc: str, unit: str = "", choices: tuple = (),
           gt: float | None = None, ge: float | None = None, optional: bool = False,
           le: float | None = None, why: str = ""):
    """A dataclass field of an option set.

    Parameters
    ----------
    kind : str  "float" | "int" | "bool" | "str"
    default : the value when the option is not given (None only with ``optional``)
    doc : str  One line: what the option does (the CLI's help text)
    unit : str  SI unit of a number ("" for none), also the suffix of its CLI flag
    choices : tuple  Allowed values of a "str" option
    gt, ge : float or None  Lower bounds (exclusive, inclusive) of a number
    le : float or None  Upper bound (inclusive) of a number; ``doc`` says why
    why : str  Why the bound is where it is (the upper one if given, else the lower): a few
        words, quoted when it is crossed
    optional : bool  None is allowed (it means: the method's own default, named in ``doc``)
    """
    if kind not in KINDS:
        raise ValueError(f"option kind {kind!r}: must be one of {sorted(KINDS)}")
    meta = {"kind": kind, "doc": doc, "unit": unit, "choices": tuple(choices), "gt": gt,
            "ge": ge, "le": le, "why": why, "optional": optional}
    return dataclasses.field(default=default, metadata=meta)


@dataclass(frozen=True)
class Options:
    """Base of every method's option set (no options of its own)."""

    def __post_init__(self):
        for f in dataclasses.fields(self):
            _check(f, getattr(self, f.name))

    @classmethod
    def from_kwargs(cls, method: str, **kwargs) -> "Options":
        """The option set from keyword arguments; an option this method does not take is an
        error naming it and the method's options."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(kwargs) - known)
        if unknown:
            listed = ", ".join(sorted(known)) or "none"
            raise ScenarioError(f"option {unknown[0]!r}: does not apply to method {method!r}; "
                                f"its options: {listed}")
        return cls(**kwargs)

    @classmethod
    def describe(cls) -> list[dict]:
        """One dict per option: name, kind, default, unit, choices, bounds, doc."""
        return [{"name": f.name, "default": f.default, **f.metadata}
                for f in dataclasses.fields(cls)]

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def option_problem(options: type, name: str, value) -> str | None:
    """What is wrong with ``value`` for option ``name`` of the option set ``options`` (a
    dataclass of :func:`option` fields), as the option set says when it is built ("must be
    <= 2.0 (…)"); None where it is right."""
    field = {f.name: f for f in dataclasses.fields(options)}[name]
    try:
        _check(field, value)
    except ScenarioError as exc:
        return str(exc).split(": ", 1)[1]
    return None


def check_value(options: type, name: str, value, where: str) -> None:
    """Check ``value`` of option ``name`` as the option set does when it is built, for a value
    given elsewhere (a wagon file's ``[calibration]`` table): the error names ``where`` (the
    file's key) and the option."""
    problem = option_problem(options, name, value)
    if problem is not None:
        raise ScenarioError(f"{where} = {value!r}: {problem} (it sets option {name})")


def _check(f: dataclasses.Field, value) -> None:
    m = f.metadata
    kind = m["kind"]
    if value is None:
        if m["optional"]:
            return
        raise ScenarioError(f"option {f.name} = None: must be a {kind}")
    if kind == "bool":
        ok = isinstance(value, (bool,)) or (isinstance(value, int) and value in (0, 1))
    elif kind == "str":
        ok = isinstance(value, str)
    elif kind == "int":
        ok = isinstance(value, int) and not isinstance(value, bool)
    else:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not ok:
        raise ScenarioError(f"option {f.name} = {value!r}: must be a {kind}")
    if m["choices"] and value not in m["choices"]:
        raise ScenarioError(f"option {f.name} = {value!r}: must be one of "
                            f"{', '.join(map(repr, m['choices']))}")
    if kind in ("float", "int"):
        unit = f" {m['unit']}" if m["unit"] else ""
        # the reason goes with the bound it explains: the upper one where there is one
        why = f" ({m['why']})" if m.get("why") else ""
        low, high = (unit, unit + why) if m.get("le") is not None else (unit + why, unit)
        if not math.isfinite(value):
            raise ScenarioError(f"option {f.name} = {value!r}: must be a finite number{unit}")
        if m["gt"] is not None and not value > m["gt"]:
            raise ScenarioError(f"option {f.name} = {value!r}: must be > {m['gt']}{low}")
        if m["ge"] is not None and not value >= m["ge"]:
            raise ScenarioError(f"option {f.name} = {value!r}: must be >= {m['ge']}{low}")
        if m.get("le") is not None and not value <= m["le"]:
            raise ScenarioError(f"option {f.name} = {value!r}: must be <= {m['le']}{high}")


# --- option groups, one per piece of physics a method may use ----------------------------------

MIN_LOWPASS_HZ = 20.0
"""The lowest ``lowpass_hz``: twice the highest of the suspension's modes that carry wheel
load (car-body bounce, pitch and roll, the bogies' nest modes: up to about 10 Hz). A
second-order zero-phase low-pass there keeps them: on Case 2 (kalman) the wheel loads' time
history is then as close to the truth as at 40 Hz (9.9 % against 9.8 %), at 10 Hz it is
13 % off and at 5 Hz 20 %, with a narrower band, and no warning could tell."""


@dataclass(frozen=True)
class FilterOptions(Options):
    """Every method: what is done to the accelerations before use."""

    lowpass_hz: float | None = option(
        "float", None, "zero-phase low-pass of every acceleration before use (noisy data; "
        f"at least {MIN_LOWPASS_HZ:g} Hz; default none)", unit="Hz", ge=MIN_LOWPASS_HZ,
        optional=True, why="a lower cut-off takes off the suspension's modes, up to about "
        f"10 Hz, and the forces they carry; {MIN_LOWPASS_HZ:g} Hz keeps them")


@dataclass(frozen=True)
class DetrendOptions(Options):
    """Methods where the car-body accelerations enter a force directly."""

    detrend: bool = option(
        "bool", True, "take the straight line fitted to the record off the car-body "
        "accelerations (accelerometer bias and drift)")


@dataclass(frozen=True)
class DriftOptions(Options):
    """Methods that double-integrate accelerations (:mod:`inverse.integration`)."""

    drift: str = option("str", "highpass", "drift control of the double integration",
                        choices=("highpass", "none"))
    longest_wavelength_m: float = option(
        "float", LONGEST_WAVELENGTH_M, "longest track wavelength kept by the drift high-pass",
        unit="m", gt=0.0)
    scheme: str = option("str", "newmark", "double-integration scheme",
                         choices=("newmark", "zhai"))


@dataclass(frozen=True)
class LateralOptions(Options):
    """Methods that use the lateral accelerations when they are all present."""

    lateral: bool = option("bool", True, "use the lateral accelerations when all of them are "
                                         "present")


@dataclass(frozen=True)
class PrimaryRollOptions(Options):
    """Methods whose bogie model has the primary roll stiffness."""

    primary_roll: bool = option(
        "bool", True, "primary roll stiffness between sideframes and wheelset bearings (False: "
        "the paper's eqs. (1)-(4) exactly)")


@dataclass(frozen=True)
class BogieOptions(PrimaryRollOptions):
    """Methods that time-step the 28-DoF sideframe + wheelset model (:mod:`inverse.bogie`)."""

    integrator: str = option("str", "zhai", "bogie model integrator: zhai (explicit, the "
                                            "paper's), newmark (implicit), rk4 (explicit "
                                            "Runge-Kutta) or auto (rk4 or zhai, whichever "
                                            "takes fewer force evaluations at this speed)",
                             choices=("zhai", "newmark", "rk4", "auto"))
    step_s: float | None = option(
        "float", None, "largest internal step of the bogie model (default 3.5e-5 zhai, "
        "1e-3 newmark, 3.4e-4 rk4 or less where its stability needs; auto: that of the one chosen)", unit="s", gt=0.0,
        optional=True)
    creep: bool = option("bool", True, "include creep forces in the 28-DoF model")


@dataclass(frozen=True)
class RigidBodyOptions(Options):
    """Methods with the rigid car body and bolsters (:mod:`inverse.carbody`)."""

    bolster_compliance: bool = option("bool", True, "bolster motion on the centre bowl")
    warp: str = option("str", "friction", "nest warp with Coulomb wedges (friction) or elastic "
                                          "nests (elastic)", choices=("friction", "elastic"))
    gravity_roll: bool = option("bool", True, "gravitational roll moment of the rolled car "
                                              "body in the roll balance")
