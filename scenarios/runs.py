"""Run and sweep files (TOML), validated with errors that name the field and the allowed range.

A *run* is wagon + load state + track + speed + duration + sensors + output rate. A *sweep* is a
base run plus axes: dotted field names with lists of values, expanded as a Cartesian product.
Keys carry their units (``speed_kmh``, ``depth_mm``, ``length_m``); a key without its unit is
rejected with a hint, so 60 cannot be read as m/s by mistake.
"""
from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from pathlib import Path
from typing import Annotated, Any, Literal, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from . import fra as fra_mod
from . import track as track_mod
from .errors import ScenarioError
from .sensors import SensorModel
from .speedprofile import SpeedProfile
from .tomlio import read_toml
from .wagon import PLAUSIBLE_FACTOR, WagonParameters, check_overrides, stated_load

DATA_DIR = Path(__file__).parent / "data"

# keys people write without units -> the key we expect
_UNITLESS_HINTS = {
    "speed": "speed_kmh (km/h)", "velocity": "speed_kmh (km/h)", "speed_ms": "speed_kmh (km/h)",
    "depth": "depth_mm (mm)", "depth_m": "depth_mm (mm)", "length": "length_m (m)",
    "start": "start_m (m)", "duration": "duration_s (s)", "rate": "output_rate_hz (Hz)",
    "output_rate": "output_rate_hz (Hz)", "noise": "noise_rms (m/s²)", "step": "step_s (s)",
    "final_speed": "final_speed_kmh (km/h)", "deceleration": "deceleration_ms2 (m/s²)",
    "braking_start": "braking_start_m (m)",
}


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class DefectTrackSpec(_Strict):
    kind: Literal["case1", "case2"]
    length_m: float = Field(default=None, gt=0, le=100)
    depth_mm: float = Field(default=None, gt=0, le=100)
    start_m: float = Field(default=30.0, ge=0)
    shape: Literal["cosine", "half_sine", "triangle"] = "cosine"

    def model_post_init(self, _):
        # paper defaults per case
        if self.length_m is None:
            object.__setattr__(self, "length_m", 7.0 if self.kind == "case1" else 6.0)
        if self.depth_mm is None:
            object.__setattr__(self, "depth_mm", 20.0 if self.kind == "case1" else 10.0)

    def build(self) -> track_mod.Track:
        cls = track_mod.TopSurfaceDip if self.kind == "case1" else track_mod.CrossLevel
        return cls(length=self.length_m, depth=self.depth_mm * 1e-3, start=self.start_m,
                   shape=self.shape)


class FraTrackSpec(_Strict):
    kind: Literal["fra"]
    fra_class: int = Field(default=3, ge=1, le=6)
    length_m: float = Field(default=500.0, gt=0, le=100_000)
    seed: Optional[int] = Field(default=None, ge=0)
    start_m: float = Field(default=30.0, ge=0)
    wavelength_min_m: float = Field(default=fra_mod.WAVELENGTH_VALID[0], gt=0)
    wavelength_max_m: float = Field(default=fra_mod.WAVELENGTH_VALID[1], gt=0)
    dx_m: float = Field(default=0.25, gt=0)
    taper_m: float = Field(default=10.0, ge=0)
    include_alignment: bool = False
    crosslevel_scale: float = Field(default=1.0, ge=0, le=10,
                                    description="cross level x this (0: off)")

    def build(self) -> track_mod.Track:
        return track_mod.fra_track(self.fra_class, self.length_m, self.seed or 0, self.start_m,
                                   self.wavelength_min_m, self.wavelength_max_m, self.dx_m,
                                   self.include_alignment, self.taper_m, self.crosslevel_scale)


class FileTrackSpec(_Strict):
    kind: Literal["file"]
    path: str
    max_gap_m: float = Field(default=1.0, gt=0)

    def build(self, base: Path | None = None) -> track_mod.Track:
        p = Path(self.path)
        if not p.is_absolute() and base is not None:
            p = base / p
        return track_mod.read_track_csv(p, self.max_gap_m)


TrackSpec = Annotated[Union[DefectTrackSpec, FraTrackSpec, FileTrackSpec],
                      Field(discriminator="kind")]


class SensorSpec(_Strict):
    noise_rms: float = Field(default=0.0, ge=0, le=100, description="m/s²")
    bias: float = Field(default=0.0, ge=-100, le=100, description="m/s²")
    drift_rms: float = Field(default=0.0, ge=0, le=100, description="m/s²")
    drift_cutoff_hz: float = Field(default=0.05, gt=0)
    quantisation: float = Field(default=0.0, ge=0, le=10, description="m/s²")
    sample_rate_hz: Optional[float] = Field(default=None, gt=0, le=100_000)
    anti_alias: bool = True
    seed: Optional[int] = Field(default=None, ge=0)

    def build(self) -> SensorModel:
        return SensorModel(**self.model_dump())


class SolverSpec(_Strict):
    step_s: float = Field(default=5e-4, gt=0, le=5e-3)
    settle_s: float = Field(default=1.0, ge=0, le=600,
                            description="time after the last axle leaves the irregularity")
    max_duration_s: float = Field(default=600.0, gt=0)


MAX_SCALE = PLAUSIBLE_FACTOR
"""The largest factor (and the inverse of the smallest) a run file's ``[wagon] scales`` may
give: the wagon file's plausibility window (:data:`scenarios.wagon.PLAUSIBLE_FACTOR`); a scale
in per cent (110 for +10 %) falls far outside it."""


class WagonSpec(_Strict):
    load: Literal["loaded", "empty"] = "loaded"
    parameters: Optional[str] = None  # path of a parameter TOML (relative to the run file)
    overrides: dict[str, float] = Field(default_factory=dict)
    scales: dict[str, float] = Field(default_factory=dict,
                                     description="multiply nominal parameters, e.g. 1.1 = +10 %")

    def build(self, base: Path | None = None) -> WagonParameters:
        if self.parameters:
            p = Path(self.parameters)
            if not p.is_absolute() and base is not None:
                p = base / p
            w = WagonParameters.load_toml(p)
            stated = stated_load(p)
            if "load" not in self.model_fields_set and stated not in (None, self.load):
                # the default "loaded" replaced the file's load state without a word
                raise ScenarioError(f"wagon.parameters = {self.parameters!r} states load = "
                                    f"{stated!r}, the run's wagon.load is {self.load!r} (its "
                                    "default, not given): give wagon.load in the run file")
        else:
            w = WagonParameters()
        w = w.with_load(self.load)
        if self.overrides:
            for k in self.overrides:
                # a table (carbody_loaded), the axle list or a name: an overrides' number
                # replaced it whole and broke the wagon in the truth model (an internal error)
                if hasattr(w, k) and not isinstance(getattr(w, k), float):
                    raise ScenarioError(f"wagon.overrides.{k}: not a scalar wagon parameter "
                                        "(give tables, axle_x and names in a parameter file, "
                                        "wagon.parameters, or the load as wagon.load)")
            w = w.replace(**self.overrides)
            check_overrides(w, self.overrides, "wagon.overrides")
        if self.scales:
            for k, f in self.scales.items():
                if not (f > 0):
                    raise ScenarioError(f"wagon.scales.{k} = {f!r}: must be > 0")
                if not isinstance(getattr(w, k, None), float):
                    raise ScenarioError(f"wagon.scales.{k}: not a scalar wagon parameter")
                if not 1.0 / MAX_SCALE <= f <= MAX_SCALE:
                    raise ScenarioError(
                        f"wagon.scales.{k} = {f:g}: a factor outside {1.0 / MAX_SCALE:g} … "
                        f"{MAX_SCALE:g} (1.1 is +10 %: a value in per cent?); give another "
                        "wagon's value as wagon.overrides or in a parameter file")
            scaled = {k: getattr(w, k) * f for k, f in self.scales.items()}
            w = w.replace(**scaled)
            # the scaled value held to a wagon file's checks (a fraction above 1, a wedge
            # angle beyond 90°), as overrides are
            check_overrides(w, scaled, "wagon.scales")
        return w


class RunConfig(_Strict):
    """One simulated run."""

    name: str = "run"
    speed_kmh: float = Field(default=60.0, gt=0, le=200, description="speed at the start")
    final_speed_kmh: Optional[float] = Field(
        default=None, gt=0, le=200, description="speed after braking (with deceleration_ms2)")
    deceleration_ms2: Optional[float] = Field(
        default=None, gt=0, le=5, description="braking deceleration (about 1 m/s²: a freight "
        "wagon's emergency brake)")
    braking_start_m: Optional[float] = Field(
        default=None, ge=0, description="distance run at speed_kmh before braking (default 0)")
    duration_s: Optional[float] = Field(default=None, gt=0, le=3600)
    output_rate_hz: float = Field(default=1000.0, ge=50, le=20_000)
    wagon: WagonSpec = Field(default_factory=WagonSpec)
    track: TrackSpec = Field(default_factory=lambda: DefectTrackSpec(kind="case1"))
    sensors: SensorSpec = Field(default_factory=SensorSpec)
    solver: SolverSpec = Field(default_factory=SolverSpec)
    detail: dict[str, Union[float, int, bool, str]] = Field(
        default_factory=dict, description="truth-model details (forward.ModelDetail fields), "
        "e.g. secondary = 'kelvin_voigt', track = 'flexible'")
    base_dir: Optional[str] = Field(default=None, exclude=True)

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if not v or any(c in v for c in "/\\\0"):
            raise ValueError("must be a non-empty name without path separators")
        return v

    # --- building the objects --------------------------------------------------------------
    @property
    def speed(self) -> float:
        """Speed at the start [m/s]."""
        return self.speed_kmh / 3.6

    def speed_profile(self) -> SpeedProfile:
        """The speed along the run (constant unless it brakes)."""
        if self.final_speed_kmh is None or self.final_speed_kmh == self.speed_kmh:
            return SpeedProfile(self.speed)
        return SpeedProfile(self.speed, self.final_speed_kmh / 3.6, float(self.deceleration_ms2),
                            float(self.braking_start_m or 0.0))

    def check_speed_profile(self) -> None:
        """The braking keys go together and brake (one-line errors naming the key)."""
        braking = self.final_speed_kmh is not None and self.final_speed_kmh != self.speed_kmh
        if braking and self.final_speed_kmh > self.speed_kmh:
            raise ScenarioError(f"final_speed_kmh = {self.final_speed_kmh!r}: above speed_kmh = "
                                f"{self.speed_kmh!r} (a run keeps its speed or brakes)")
        if braking and self.deceleration_ms2 is None:
            raise ScenarioError(f"deceleration_ms2: missing key (final_speed_kmh = "
                                f"{self.final_speed_kmh!r} differs from speed_kmh = "
                                f"{self.speed_kmh!r})")
        for key in ("deceleration_ms2", "braking_start_m"):
            if self.final_speed_kmh is None and getattr(self, key) is not None:
                raise ScenarioError(f"{key} = {getattr(self, key)!r}: only with "
                                    "final_speed_kmh (a braking run)")

    def build_wagon(self) -> WagonParameters:
        return self.wagon.build(self._base())

    def build_track(self) -> track_mod.Track:
        track = (self.track.build(self._base()) if isinstance(self.track, FileTrackSpec)
                 else self.track.build())
        track.check_followable(self.build_wagon().wheel_radius)
        return track

    def build_sensors(self) -> SensorModel:
        return self.sensors.build()

    def _base(self) -> Path | None:
        return Path(self.base_dir) if self.base_dir else None

    def resolved_duration(self, wagon: WagonParameters | None = None,
                          track: track_mod.Track | None = None) -> float:
        """Duration [s]: given, or until the last axle is ``settle_s`` past the irregularity."""
        if self.duration_s is not None:
            return self.duration_s
        wagon = wagon or self.build_wagon()
        track = track or self.build_track()
        end = track.extent[1] - min(wagon.axle_x)
        d = self.speed_profile().time_at(end) + self.solver.settle_s
        if d > self.solver.max_duration_s:
            raise ScenarioError(f"duration_s = {d:.1f} (from track length and speed): more than "
                                f"solver.max_duration_s = {self.solver.max_duration_s}")
        return d

    # --- identity --------------------------------------------------------------------------
    def resolved(self) -> dict[str, Any]:
        """The full configuration with every default filled in (JSON-serialisable). An empty
        ``detail`` table and unset braking keys are left out, so that runs without them keep
        their hash."""
        d = self.model_dump(mode="json")
        if not d.get("detail"):
            d.pop("detail", None)
        for key in ("final_speed_kmh", "deceleration_ms2", "braking_start_m"):
            if d.get(key) is None:      # constant-speed runs keep their hash
                d.pop(key, None)
        if d.get("track", {}).get("crosslevel_scale") == 1.0:
            d["track"].pop("crosslevel_scale")
        return d

    def config_hash(self) -> str:
        blob = json.dumps(self.resolved(), sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]

    def with_changes(self, **dotted: Any) -> "RunConfig":
        """A copy with dotted fields changed, e.g. ``{"track.seed": 3, "speed_kmh": 40}``."""
        d = self.resolved()
        for key, value in dotted.items():
            _set_dotted(d, key, copy.deepcopy(value))  # never share a sweep's axis tables
        d["base_dir"] = self.base_dir
        return parse_run(d, where=self.name)


def _set_dotted(d: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    cur = d
    for p in parts[:-1]:
        if not isinstance(cur.get(p), dict):
            cur[p] = {}
        cur = cur[p]
    cur[parts[-1]] = value


def format_validation(exc: ValidationError, where: str) -> ScenarioError:
    lines = []
    for err in exc.errors():
        loc = [str(x) for x in err["loc"] if not (isinstance(x, str) and x in
                                                  ("case1", "case2", "fra", "file"))]
        field = ".".join(loc) or "(top)"
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            leaf = loc[-1] if loc else ""
            hint = _UNITLESS_HINTS.get(leaf)
            msg = f"unknown key{'; did you mean ' + hint + '?' if hint else ''}"
        elif err["type"] == "union_tag_invalid":
            msg = ("unknown track kind: expected one of 'case1', 'case2', 'fra', 'file'")
        elif err["type"] == "missing":
            msg = "missing key"
        value = err.get("input")
        shown = "" if err["type"] in ("missing", "extra_forbidden") or isinstance(value, dict) \
            else f" = {value!r}"
        lines.append(f"{field}{shown}: {msg}")
    return ScenarioError(f"{where}: " + "; ".join(lines))


def parse_run(data: dict[str, Any], where: str = "run") -> RunConfig:
    try:
        run = RunConfig.model_validate(data)
    except ValidationError as exc:
        raise format_validation(exc, where) from None
    try:
        run.check_speed_profile()
        run.build_wagon()  # parameter names, overrides and scales are checked here
    except ScenarioError as exc:
        raise ScenarioError(f"{where}: {exc}") from None
    return run


def load_run(path: str | Path) -> RunConfig:
    """Read a run TOML (a path, or the name of a shipped run: ``case1``, ``case2``)."""
    path = resolve_path(path)
    data = read_toml(path)
    if "sweep" in data or "axes" in data:
        raise ScenarioError(f"{path}: this is a sweep file, not a run")
    data.setdefault("base_dir", str(path.parent))
    return parse_run(data, where=str(path))


def resolve_path(name: str | Path) -> Path:
    """A file path, or the name of a file shipped in ``scenarios/data`` (``case1``,
    ``table1.toml`` ...)."""
    p = Path(name)
    if p.is_file():
        return p
    for cand in (DATA_DIR / p.name, DATA_DIR / f"{p.name}.toml"):
        if cand.is_file():
            return cand
    if p.exists():
        raise ScenarioError(f"{name}: {'is a folder' if p.is_dir() else 'not a regular file'}"
                            ", not a run or sweep TOML file")
    raise ScenarioError(f"{name}: no such file ({shipped_files()})")


def shipped_files() -> str:
    """The files shipped in ``scenarios/data`` by kind: runs, sweeps (``dataset``) and sensor
    layouts (``invert --layout``)."""
    import tomllib

    kinds: dict[str, list[str]] = {"runs": [], "sweeps": [], "sensor layouts": []}
    for x in sorted(DATA_DIR.glob("*.toml")):
        try:
            data = tomllib.loads(x.read_text())
        except (OSError, ValueError):
            continue
        kind = ("sensor layouts" if "accelerometer" in data else
                "sweeps" if "sweep" in data or "axes" in data else "runs")
        kinds[kind].append(x.stem)
    return "; ".join(f"shipped {k}: {', '.join(v)}" for k, v in kinds.items() if v)


# --- sweeps ----------------------------------------------------------------------------------
class SweepHeader(_Strict):
    name: str = "sweep"
    seed: int = Field(default=0, ge=0)


MAX_SWEEP_POINTS = 100_000
"""The most runs one sweep file may expand to, since all are built and checked before the
first starts; a hard limit, above the one that ``dataset --yes`` lifts
(``validation.resources.MAX_SWEEP_RUNS``)."""


class SweepConfig:
    """A base run and axes. ``runs()`` expands them; per-run seeds (track seed if the base does
    not fix one, sensor seed) come from ``numpy.random.SeedSequence(seed)``."""

    def __init__(self, header: SweepHeader, base: RunConfig, axes: dict[str, list[Any]],
                 where: str = "sweep"):
        self.header, self.base, self.axes, self.where = header, base, axes, where

    @property
    def name(self) -> str:
        return self.header.name

    @property
    def seed(self) -> int:
        return self.header.seed

    def __len__(self) -> int:
        return math.prod(len(v) for v in self.axes.values())   # Python ints: no overflow

    def points(self) -> list[dict[str, Any]]:
        keys = list(self.axes)
        return [dict(zip(keys, combo)) for combo in itertools.product(*self.axes.values())]

    def runs(self) -> list[tuple[dict[str, Any], RunConfig]]:
        pts = self.points()
        children = np.random.SeedSequence(self.seed).spawn(len(pts))
        out = []
        for i, (pt, child) in enumerate(zip(pts, children)):
            s_track, s_sens = (int(x) for x in child.generate_state(2))
            changes = dict(pt)
            label = "_".join(f"{k.split('.')[-1]}-{_short(v)}" for k, v in pt.items())
            changes["name"] = f"{self.name}_{i:04d}" + (f"_{label}" if label else "")
            try:
                run = self.base.with_changes(**changes)
                # seeds the run still lacks, also when an axis replaced the whole track or
                # sensors table (track = [{kind="case1"}, {kind="fra"}])
                late = {}
                if isinstance(run.track, FraTrackSpec) and run.track.seed is None:
                    late["track.seed"] = s_track
                if run.sensors.seed is None:
                    late["sensors.seed"] = s_sens
                if late:
                    run = run.with_changes(**late)
            except ScenarioError as exc:
                raise ScenarioError(f"{self.where}: run {i} ({pt}): {exc}") from None
            out.append((pt, run))
        return out


def _short(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, dict):
        return "-".join(f"{_short(x)}" for x in v.values())
    return str(v).replace("/", "-").replace(" ", "")


def parse_sweep(data: dict[str, Any], where: str = "sweep", base_dir: str | None = None
                ) -> SweepConfig:
    unknown = set(data) - {"sweep", "base", "axes"}
    if unknown:
        raise ScenarioError(f"{where}: {sorted(unknown)[0]}: unknown key (a sweep has [sweep], "
                            "[base] and [axes])")
    try:
        header = SweepHeader.model_validate(data.get("sweep", {}))
    except ValidationError as exc:
        raise format_validation(exc, f"{where}: sweep") from None
    base_data = dict(data.get("base", {}))
    base_data.setdefault("base_dir", base_dir)
    base = parse_run(base_data, where=f"{where}: base")
    axes = data.get("axes", {})
    if not isinstance(axes, dict):
        raise ScenarioError(f"{where}: axes must be a table of lists")
    flat: dict[str, list[Any]] = {}
    _flatten_axes(axes, "", flat, where)
    sweep = SweepConfig(header, base, flat, where)
    if len(sweep) > MAX_SWEEP_POINTS:
        sizes = " x ".join(str(len(v)) for v in flat.values())
        raise ScenarioError(f"{where}: axes: {sizes} = {len(sweep):.4g} runs, above the "
                            f"limit of {MAX_SWEEP_POINTS} runs in one sweep file (every run "
                            "is checked in memory before any starts): split it into several "
                            "files")
    sweep.runs()  # validate every run before any is started
    return sweep


def _flatten_axes(d: dict, prefix: str, out: dict, where: str) -> None:
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            _flatten_axes(v, key + ".", out, where)
        elif isinstance(v, list):
            if not v:
                raise ScenarioError(f"{where}: axes.{key}: empty list")
            kinds = {"number" if isinstance(x, (int, float)) and not isinstance(x, bool)
                     else type(x).__name__ for x in v}
            if len(kinds) > 1:
                # a run would take "40" as 40 km/h, but the dataset's table of axis values
                # cannot hold text beside numbers (it failed after the folder was started)
                raise ScenarioError(f"{where}: axes.{key} = {v!r}: values of one axis must be "
                                    f"of one type (here {', '.join(sorted(kinds))})")
            out[key] = v
        else:
            raise ScenarioError(f"{where}: axes.{key} = {v!r}: must be a list of values")


def load_sweep(path: str | Path) -> SweepConfig:
    path = resolve_path(path)
    data = read_toml(path)
    return parse_sweep(data, where=str(path), base_dir=str(path.parent))


def load_any(path: str | Path) -> RunConfig | SweepConfig:
    """A run or a sweep, by content."""
    p = resolve_path(path)
    data = read_toml(p)
    if "axes" in data or "sweep" in data:
        return parse_sweep(data, where=str(p), base_dir=str(p.parent))
    data.setdefault("base_dir", str(p.parent))
    return parse_run(data, where=str(p))
