"""``simulate(run) -> Signals``: static equilibrium, then the run over the track.

Recipe of ``../shared/exudyn-notes.md`` §5: solve the static equilibrium with the rails level
and the friction wedges inactive, copy it to the initial state, initialise the wedges' bristle
data at the current relative position, activate the wedges, then integrate with implicit
generalized-alpha at the fixed step ``run.solver.step_s``. Rail heights under each wheel and the
load-dependent wedge friction are set once per step (the pre-step callback receives the end
time of the step, so the rail input is exact for the implicit solver; the wedge friction level
lags one step, 0.5 ms).
"""
from __future__ import annotations

import logging
import math
import sys
import time as _time

import numpy as np
import pandas as pd

from scenarios import channels
from scenarios.errors import SimulationError
from scenarios.signals import Signals
from scenarios.speedprofile import SpeedProfile
from scenarios.version import code_version

from . import laws
from .detail import ModelDetail
from .model import WagonModel, _body, accelerometers, build_model, wedge_friction_levels

log = logging.getLogger(__name__)



def _settings(detail: ModelDetail, step: float, duration: float, write_period: float):
    import exudyn as exu

    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = write_period
    ss.timeIntegration.endTime = duration
    ss.timeIntegration.numberOfSteps = max(1, int(round(duration / step)))
    # fixed step h; only if Newton fails (a wheel landing after a lift, a primary closing) is
    # the step cut and regrown, so the results stay on the h-grid except around such events
    ss.timeIntegration.adaptiveStep = True
    ss.timeIntegration.minimumStepSize = step * 1e-3
    ss.timeIntegration.verboseMode = 0
    ss.timeIntegration.generalizedAlpha.spectralRadius = detail.spectral_radius
    ss.timeIntegration.newton.absoluteTolerance = detail.newton_absolute_tolerance
    ss.timeIntegration.newton.relativeTolerance = detail.newton_relative_tolerance
    ss.timeIntegration.newton.maxIterations = detail.newton_max_iterations
    ss.timeIntegration.discontinuous.iterationTolerance = detail.discontinuous_tolerance
    ss.timeIntegration.discontinuous.maxIterations = detail.discontinuous_max_iterations
    ss.staticSolver.verboseMode = 0
    ss.show.statistics = False
    ss.show.computationTime = False
    return ss


def static_state(model: WagonModel) -> None:
    """Solve the static equilibrium (rails level, wedges inactive) and make it the initial
    state; then initialise and activate the friction wedges."""
    import exudyn as exu

    mbs = model.mbs
    for var in model.rail_height_vars.values():
        var.SetValue(0.0)
    for pair in model.rail_lateral_vars.values():
        for var in pair:
            var.SetValue(0.0)
    for pos in model.wedge_data_nodes:
        mbs.SetObjectParameter(model.elements[f"friction_wedges_{pos}"], "activeConnector", False)
    if model.wedge_on_var is not None:
        model.wedge_on_var.SetValue(0.0)
    ss = _settings(model.detail, 1e-3, 1.0, 1e-3)
    ss.staticSolver.newton.absoluteTolerance = 1e-6
    ss.staticSolver.newton.relativeTolerance = 1e-10
    try:
        ok = mbs.SolveStatic(ss)
    except Exception as exc:  # exudyn raises its own error types
        raise SimulationError(f"static equilibrium failed: {exc}") from None
    if not ok:
        raise SimulationError("static equilibrium failed: the static solver did not converge")
    st = mbs.systemData.GetSystemState(exu.ConfigurationType.Current)
    mbs.systemData.SetSystemState(st, configuration=exu.ConfigurationType.Initial)
    data = np.array(mbs.systemData.GetDataCoordinates(exu.ConfigurationType.Initial))
    for pos, node in model.wedge_data_nodes.items():
        q0 = mbs.GetMarkerOutput(model.wedge_coordinate_markers[pos],
                                 exu.OutputVariableType.Coordinates,
                                 configuration=exu.ConfigurationType.Current)
        q0 = float(np.atleast_1d(q0)[0])
        ltg = mbs.systemData.GetNodeLTGData(node)
        data[ltg[0]:ltg[0] + 3] = [0.0, q0, 0.0]
        mbs.SetObjectParameter(model.elements[f"friction_wedges_{pos}"], "activeConnector", True)
    mbs.systemData.SetDataCoordinates(data, configuration=exu.ConfigurationType.Initial)
    mbs.systemData.SetDataCoordinates(data, configuration=exu.ConfigurationType.Current)
    for pos, anchor in model.wedge_anchor_vars.items():     # elastoplastic wedges: unloaded
        anchor.SetValue(_nest_displacement(model, pos))
    if model.wedge_on_var is not None:
        model.wedge_on_var.SetValue(1.0)


def _nest_displacement(model: WagonModel, pos: str) -> float:
    """Vertical displacement of the bolster over the sideframe at nest ``pos`` [m], as the
    nest's element sees it (u_z in the sideframe's frame), in the current state."""
    import exudyn as exu

    return float(model.mbs.GetObjectOutput(model.elements[f"spring_nest_{pos}"],
                                           exu.OutputVariableType.DisplacementLocal)[2])


class StateRecorder:
    """The system's state (ODE2 coordinates, their rates and accelerations) at every sample of
    the run: the first step end at or after each multiple of ``write_period`` [s], as Exudyn's
    sensors sample. Called by the pre-step callback, whose current state is the end of the
    step before (three vector reads per sample instead of a sensor per body and
    accelerometer); the last state after the solve."""

    def __init__(self, write_period: float):
        self.period = write_period
        self.last = -1
        self.t: list[float] = []
        self.q: list[np.ndarray] = []
        self.v: list[np.ndarray] = []
        self.a: list[np.ndarray] = []

    def record(self, sd, t: float) -> None:
        """Store the current state of system data ``sd`` if its time t [s] is a sample's (a
        step retried after a cut starts from a state already stored)."""
        i = math.floor(t / self.period + 1e-6)
        if i > self.last:
            self.last = i
            self.t.append(t)
            self.q.append(sd.GetODE2Coordinates())
            self.v.append(sd.GetODE2Coordinates_t())
            self.a.append(sd.GetODE2Coordinates_tt())

    def stored(self, model: WagonModel) -> dict:
        """``time`` (n,) [s], and per body (wagon and track rails) ``state_q_``, ``state_v_``,
        ``state_a_`` + name: its node's coordinates (displacement [m], Tait-Bryan angles
        [rad]), their rates and accelerations, (n, 6)."""
        Q, V, A = (np.array(x, float) for x in (self.q, self.v, self.a))
        out = {"time": np.array(self.t, float)}
        ltg = model.mbs.systemData.GetObjectLTGODE2
        for name in [b for b in model.bodies if b != "ground"] + list(model.track_bodies):
            if name not in model.nodes:         # sleeper, ballast: no rigid-body node
                continue
            idx = list(ltg(_body(model, name)))
            for kind, X in (("q", Q), ("v", V), ("a", A)):
                out[f"state_{kind}_{name}"] = X[:, idx]
        return out


class _PreStep:
    """Per-step inputs: rail heights under the 8 wheels, wedge friction levels; the state at
    each sample (``states``); divergence watch; progress. Kept lean: it runs in Python at
    every step."""

    def __init__(self, model: WagonModel, track, step: float, duration: float, bar=None,
                 profile: SpeedProfile | None = None, write_period: float | None = None):
        self.model, self.step, self.bar, self.track = model, step, bar, track
        self.states = StateRecorder(write_period or step)
        self.start_of_step = None
        self.profile = profile = profile or SpeedProfile(model.speed)
        wagon, mbs = model.wagon, model.mbs
        n = int(round(duration / step)) + 3
        t = np.arange(n) * step
        s = profile.distance(t)             # distance run
        self.vars = []
        rows = []
        # rail heights under each wheel on the step grid
        for pos, j, sg in model.wheels:
            left, right = track.heights(s + wagon.axle_x[j])
            rows.append(left if sg > 0 else right)
            self.vars.append(model.rail_height_vars[pos])
        # alignment (lateral rail position, same for both rails) and its rate under each axle
        for j in range(4):
            y = np.asarray(track.alignment(s + wagon.axle_x[j]), float)
            rows += [y, np.gradient(y, step) if n > 1 else 0.0 * y]
            self.vars += list(model.rail_lateral_vars[j])
        if model.speed_var is not None:     # a braking run: the speed in the creepages
            rows.append(profile.speed(t))
            self.vars.append(model.speed_var)
        self.heights = np.asarray(rows, float)
        # the rail inputs that differ from the step before (an isolated dip: a few wheels for
        # a few hundred steps; level track: none), and the steps with any such input
        self.row_changes = np.ones(self.heights.shape, bool)
        self.row_changes[:, 1:] = self.heights[:, 1:] != self.heights[:, :-1]
        self.changes = np.any(self.row_changes, axis=0)
        self.wedge_elements = [model.elements[f"friction_wedges_{p}"] for p, _, _ in model.nests
                               if f"friction_wedges_{p}" in model.elements]
        self.variable = wagon.wedge_type == "variable"
        self.mu_k = wagon.wedge_friction_ratio * wagon.nest_vertical_stiffness
        self.c0 = wagon.static_nest_load / wagon.nest_vertical_stiffness
        self.levels = wedge_friction_levels(wagon, model.detail)
        self.last_level = [math.nan] * len(self.wedge_elements)
        self.anchors = WedgeAnchors.of_model(model) if model.wedge_anchor_vars else None
        self.nest_map = _nest_displacement_map(model)
        # the map's few non-zeros per nest as one generated expression over plain Python
        # floats: cheaper per step than numpy on 4-element arrays or a loop over pairs
        # (summed from 0 in the map's column order)
        rows = ["0" + "".join(f" + {float(row[j])!r} * x[{j}]" for j in np.flatnonzero(row))
                for row in self.nest_map]
        self.nest_values = eval(f"lambda x: [{', '.join(rows)}]")  # noqa: S307 (own numbers)
        self.changes_list = self.changes.tolist()
        self.k_rails = -1
        self.coordinate_names = _coordinate_names(model)
        self.limit = model.detail.divergence_displacement
        self.failed: str | None = None
        self.last_t = 0.0
        self.k_last_bar = 0
        self.k_checked = -1

    def _heights_at(self, t: float) -> np.ndarray:
        """Rail inputs at an off-grid time (a cut step): interpolated in the step table."""
        x = t / self.step
        k = min(max(int(x), 0), self.heights.shape[1] - 2)
        a = x - k
        return (1.0 - a) * self.heights[:, k] + a * self.heights[:, k + 1]

    def _set_wedges(self, mbs, levels) -> None:
        if not self.wedge_elements:        # paper-assumption truth: no wedges
            return
        last = self.last_level
        for i, f in enumerate(levels):
            if not abs(f - last[i]) <= WEDGE_LEVEL_TOLERANCE * abs(last[i]):  # nan: set
                mbs.SetObjectParameter(self.wedge_elements[i], "dynamicFrictionForce", float(f))
                last[i] = f

    def _constant_levels(self, mbs) -> list[float]:
        """Bristle elements of constant (control-spring) wedges: each one's friction level
        [N] from the direction of the force it carries (the column's normal force
        F_c / (tan a -/+ mu_c) follows the friction force, not the motion): F_down while it
        pushes the bolster up, F_up while it pulls it down, the last level at 0 (the
        first step: F_down). A level picked from the sign of the nest's velocity instead let
        a stuck wedge holding more than F_up slide whenever the bolster moved up (Case 1:
        sideframes kicked to 2.8-3.3 m/s² RMS, 40 m/s² peak, against 0.4 with variable
        wedges)."""
        import exudyn as exu

        force = exu.OutputVariableType.Force
        down, up = self.levels
        out = []
        for o, last in zip(self.wedge_elements, self.last_level):
            f = WEDGE_SIGN * float(mbs.GetObjectOutput(o, force))
            out.append(down if f > 0 else up if f < 0 else (down if math.isnan(last) else last))
        return out

    def _nest_values(self, x) -> list[float]:
        """nest_map @ x for a coordinate vector x (positions or velocities), in floats."""
        return self.nest_values(x.tolist())

    def __call__(self, mbs, t):
        sd = mbs.systemData
        if self.start_of_step is None:
            import exudyn as exu

            self.start_of_step = exu.ConfigurationType.StartOfStep
        self.states.record(sd, sd.GetTime(self.start_of_step))
        k = int(t / self.step + 0.5)
        if k >= self.heights.shape[1]:
            k = self.heights.shape[1] - 1
        on_grid = abs(t - k * self.step) < 1e-9 * self.step + 1e-12
        if not on_grid:        # a cut step: off the precomputed grid
            for var, z in zip(self.vars, self._heights_at(t)):
                var.SetValue(float(z))
            self.k_rails = -1
        elif self.k_rails != k - 1:     # after a cut step or a jump: set them all
            for var, z in zip(self.vars, self.heights[:, k].tolist()):
                var.SetValue(z)
            self.k_rails = k
        elif self.changes_list[k]:      # the next step: set those that change
            for var, z, new in zip(self.vars, self.heights[:, k].tolist(),
                                   self.row_changes[:, k].tolist()):
                if new:
                    var.SetValue(z)
            self.k_rails = k
        else:
            self.k_rails = k
        if self.anchors is not None:
            self.anchors.update(mbs, t)
        if not self.wedge_elements:          # elastoplastic or no wedges (paper assumption)
            pass
        elif self.variable:
            c0, mu_k = self.c0, self.mu_k
            self._set_wedges(mbs, [mu_k * (c0 - d) if d < c0 else 0.0
                                   for d in self._nest_values(sd.GetODE2Coordinates())])
        else:
            self._set_wedges(mbs, self._constant_levels(mbs))
        if k % 20 == 0 and k != self.k_checked:
            self.k_checked = k
            q = sd.GetODE2Coordinates()
            big = np.max(np.abs(q)) if len(q) else 0.0
            if not np.isfinite(big) or big > self.limit:
                i = int(np.argmax(np.where(np.isfinite(q), np.abs(q), np.inf)))
                body, coord = self.coordinate_names[i]
                self.failed = (f"the model diverged at t = {self.last_t:.4f} s ({body} "
                               f"{coord} = {q[i]:.3g} from its static position, limit "
                               f"{self.limit:g})")
                return False
            if self.bar is not None and k - self.k_last_bar >= 200:
                self.bar.update(k - self.k_last_bar)
                self.k_last_bar = k
        self.last_t = t
        return True


class WedgeAnchors:
    """The anchors z of elastoplastic wedges (``forward.laws.wedge_friction``): after every
    step, the return mapping ``laws.wedge_anchor`` on the displacement u_z that each nest's
    element sees, and the new z set as its named symbolic variable for the next step; each
    call's end time and anchors logged (for the forces evaluated after the run).

    ``elements``: the elements whose DisplacementLocal z is u [m]; ``anchor_vars``: their
    anchors' variables; ``levels(u)``: the friction levels (down, up) [N] at u;
    ``stiffness``: the stick stiffness [N/m]; ``on_var``: the variable that switches the
    wedges on (1 in every step, 0 in the static state)."""

    def __init__(self, elements, anchor_vars, levels, stiffness: float, on_var=None):
        self.elements, self.vars, self.levels = list(elements), list(anchor_vars), levels
        self.stiffness, self.on_var = stiffness, on_var
        self.values = [float(var.Evaluate()) for var in self.vars]
        self.initial = list(self.values)
        self.log_t: list[float] = []
        self.log_z: list[list[float]] = []

    @classmethod
    def of_model(cls, model: WagonModel) -> "WedgeAnchors":
        """The wagon's four nests (``ModelDetail.wedge_law = "elastoplastic"``)."""
        wagon, detail = model.wagon, model.detail
        c0 = wagon.static_nest_load / wagon.nest_vertical_stiffness
        if wagon.wedge_type == "variable":
            def levels(u):
                f = laws.variable_wedge_level(u, static_compression=c0, wagon=wagon,
                                              M=laws.FLOAT)
                return f, f
        else:
            constant = wedge_friction_levels(wagon, detail)

            def levels(u):
                return constant
        names = [p for p, _, _ in model.nests if p in model.wedge_anchor_vars]
        return cls([model.elements[f"spring_nest_{p}"] for p in names],
                   [model.wedge_anchor_vars[p] for p in names], levels,
                   detail.wedge_sticking_stiffness, model.wedge_on_var)

    def update(self, mbs, t: float) -> None:
        """Before the step that ends at t [s], from the state that ended the one before: move
        each anchor where its wedge slipped, and log them with t."""
        import exudyn as exu

        disp = exu.OutputVariableType.DisplacementLocal
        get, values, levels, stiffness = mbs.GetObjectOutput, self.values, self.levels, \
            self.stiffness
        for i, (o, var) in enumerate(zip(self.elements, self.vars)):
            u = float(get(o, disp)[2])
            z = laws.wedge_anchor(u, values[i], levels(u), stiffness)
            if z != values[i]:
                var.SetValue(z)
                values[i] = z
        self.log_t.append(t)
        self.log_z.append(values[:])

    def history(self) -> tuple[np.ndarray, np.ndarray]:
        """The steps' end times [s] and anchors (steps, anchors) [m], increasing in time: a
        call superseded by a later one at an earlier or equal time (a step that failed and was
        cut, then retried) is dropped."""
        keep: list[int] = []
        for i, t in enumerate(self.log_t):
            while keep and self.log_t[keep[-1]] >= t:
                keep.pop()
            keep.append(i)
        t = np.array([self.log_t[i] for i in keep], float)
        z = np.array([self.log_z[i] for i in keep], float).reshape(len(keep), len(self.vars))
        return t, z

    def values_at(self, t: np.ndarray, step: float) -> dict:
        """id of each variable -> its value in the steps that ended at the times t [s] (the
        initial anchors before the first step; the switch 1 after it, 0 in the static state at
        t = 0)."""
        times, z = self.history()
        i = np.searchsorted(times, np.asarray(t, float) + 1e-9 * step, side="right") - 1
        z = np.vstack([np.asarray(self.initial, float)[None, :], z])
        out = {id(var): z[i + 1, j] for j, var in enumerate(self.vars)}
        if self.on_var is not None:
            out[id(self.on_var)] = np.where(i >= 0, 1.0, 0.0)
        return out


def _coordinate_names(model: WagonModel) -> list[tuple[str, str]]:
    names = [("?", "?")] * len(model.mbs.systemData.GetODE2Coordinates())
    for body, o in model.bodies.items():
        if body == "ground":
            continue
        for i, c in zip(model.mbs.systemData.GetObjectLTGODE2(o),
                        ("x [m]", "y [m]", "z [m]", "roll [rad]", "pitch [rad]", "yaw [rad]")):
            names[i] = (body, c)
    return names


def _nest_displacement_map(model: WagonModel) -> np.ndarray:
    """Rows a_i with a_i · q = vertical displacement of the bolster over the sideframe at nest i
    (small rotations, Tait-Bryan angles as rotation vector): the wedges' friction level needs it
    at every step, and one matrix product is cheaper than four element outputs."""
    mbs, wagon = model.mbs, model.wagon
    n = len(mbs.systemData.GetODE2Coordinates())
    A = np.zeros((len(model.nests), n))
    for r, (pos, i, sg) in enumerate(model.nests):
        p = np.array([wagon.bogie_x[i], sg * wagon.sideframe_y, wagon.sideframe.z])
        for name, sign in ((f"bolster{i + 1}", 1.0), (f"sideframe{i + 1}{pos[-1]}", -1.0)):
            idx = mbs.systemData.GetObjectLTGODE2(model.bodies[name])
            d = p - np.asarray(mbs.GetNode(model.nodes[name])["referenceCoordinates"][:3])
            A[r, idx[2]] += sign
            A[r, idx[3]] += sign * d[1]       # roll about x lifts +y
            A[r, idx[4]] -= sign * d[0]       # pitch about y lowers +x
    return A


def simulate(run, *, progress: bool = False, detail: ModelDetail | None = None) -> Signals:
    """Simulate one run with the 11-body Exudyn wagon; return true, noise-free signals.

    Parameters
    ----------
    run : scenarios.runs.RunConfig  Wagon, load, track, speed [km/h], duration, output rate
        [Hz], solver step [s]
    progress : bool or bar  True: show a tqdm bar of time steps on stderr; or an object with
        ``update(n)`` (a tqdm bar the caller made) that receives the number of steps done
    detail : ModelDetail, optional  Forward-model details beyond the wagon parameter set
        (default: the run's ``detail`` table over the defaults)

    Returns
    -------
    Signals  ``time`` [s] at ``run.output_rate_hz`` and every channel of ``channels.md``
        (accelerations without gravity [m/s²], forces [N] compression / wheel load positive,
        rail heights [m]); metadata (see ``forward/README.md``): scenario, speed_kmh, load, seed,
        sample_rate_hz, step_s, duration_s, wagon, config, config_hash, code_version,
        track_kind, static_wheel_load_N, model_detail, wall_time_s, forward_model,
        exudyn_version.

    Raises
    ------
    SimulationError  If the static solve or the time integration fails or diverges; the
        message names the simulated time.
    """
    model, signals = simulate_model(run, progress=progress, detail=detail,
                                    element_sensors=False)
    model.close()   # a process that simulates run after run must not keep the models
    return signals


def simulate_model(run, *, progress: bool = False, detail: ModelDetail | None = None,
                   element_sensors: bool = True) -> tuple[WagonModel, Signals]:
    """As :func:`simulate`, and also return the solved :class:`WagonModel` (its sensors hold
    element outputs such as the wedge friction force, for checks of single elements;
    ``element_sensors=False`` leaves them out: each costs a force-law evaluation per sample,
    and no output channel needs them). The caller owns
    the model: ``model.close()`` frees it (see :meth:`WagonModel.close`); on an error it is
    freed here."""
    if detail is None:
        detail = ModelDetail().replace(**dict(getattr(run, "detail", None) or {}))
    wagon = run.build_wagon()
    track = run.build_track()  # heights(s), alignment(s): tables through a C2 spline
    step = float(run.solver.step_s)
    duration = float(run.resolved_duration(wagon, track))
    period = 1.0 / run.output_rate_hz
    ratio = period / step
    exact = abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1
    write_period = round(ratio) * step if exact else step
    t0 = _time.perf_counter()
    profile = run.speed_profile()
    model = build_model(wagon, run.speed, detail, element_sensors=element_sensors,
                        varying_speed=not profile.constant)
    try:
        return model, _solve(model, run, track, step, duration, write_period, exact, t0,
                             progress, profile)
    except BaseException:
        model.close()
        raise


def _solve(model: WagonModel, run, track, step: float, duration: float, write_period: float,
           exact: bool, t0: float, progress, profile: SpeedProfile) -> Signals:
    """Static equilibrium, time integration and output of a built model."""
    import exudyn as exu

    detail, wagon, rails = model.detail, model.wagon, track
    static_state(model)
    bar, own_bar = None, False
    if hasattr(progress, "update"):
        bar = progress                      # a bar made by the caller (the CLI)
    elif progress:
        from tqdm import tqdm

        bar, own_bar = tqdm(total=int(round(duration / step)), desc=f"simulate {run.name}",
                            unit="step", dynamic_ncols=True, file=sys.stderr), True
    pre = _PreStep(model, rails, step, duration, bar, profile, write_period)
    model.pre_step = pre
    model.mbs.SetPreStepUserFunction(pre)
    ss = _settings(detail, step, duration, write_period)
    error = None
    # Exudyn prints notes (memory allocations, solver-failure banners) to stdout; keep the
    # console of a CLI or a sweep clean unless debugging. Failures are raised below instead.
    quiet = not log.isEnabledFor(logging.DEBUG)
    console = exu.config.printToConsole
    if quiet:
        exu.config.printToConsole = False
    try:
        ok = model.mbs.SolveDynamic(ss, solverType=exu.DynamicSolverType.GeneralizedAlpha)
        if not ok:
            error = "the solver did not converge"
    except Exception as exc:
        error = f"{type(exc).__name__}: {str(exc).strip().splitlines()[-1] if str(exc) else ''}"
    finally:
        if quiet:
            exu.config.printToConsole = console
        if own_bar:
            bar.close()
    t_end = model.mbs.systemData.GetTime()
    pre.states.record(model.mbs.systemData, t_end)
    if pre.failed:
        raise SimulationError(f"{run.name}: {pre.failed}")
    if error is not None or t_end < duration - 0.5 * step:
        raise SimulationError(f"{run.name}: time integration failed at t = {t_end:.4f} s "
                              f"of {duration:.4f} s ({error or 'stopped early'})")
    wall = _time.perf_counter() - t0
    data = _collect(model, rails, run.output_rate_hz, duration, exact, pre)
    bad = [c for c in data.columns if not np.all(np.isfinite(data[c].to_numpy()))]
    if bad:
        i = int(np.flatnonzero(~np.isfinite(data[bad[0]].to_numpy()))[0])
        raise SimulationError(f"{run.name}: non-finite {bad[0]} at t = {data.time.iloc[i]:.4f} s")
    seed = getattr(track, "seed", None)
    meta = {
        "scenario": run.name, "speed_kmh": float(
            run.speed_kmh if profile.constant else data["speed_kmh"].mean()), "load": wagon.load,
        "seed": seed, "sample_rate_hz": float(run.output_rate_hz), "step_s": step,
        "duration_s": duration, "wagon": wagon.to_dict(), "config": run.resolved(),
        "config_hash": run.config_hash(), "code_version": code_version(),
        "track_kind": run.track.kind, "static_wheel_load_N": wagon.static_wheel_load,
        "model_detail": detail.to_dict(), "wall_time_s": wall,
        "forward_model": "exudyn 11-body three-piece-bogie wagon, generalized-alpha",
        "exudyn_version": exu.__version__,
    }
    if not profile.constant:
        meta["speed_profile"] = profile.to_dict()
    log.info("%s: %.2f s simulated in %.2f s", run.name, duration, wall)
    return Signals(data, meta)


def _collect(model: WagonModel, track, rate: float, duration: float, exact: bool,
             pre: _PreStep) -> pd.DataFrame:
    wagon = model.wagon
    S = pre.states.stored(model)
    t = S["time"]
    rotations: dict = {}
    S.update(point_accelerations(model, S, rotations))
    S.update(connector_forces(model, [f"{e}_{pos}" for e in ("primary", "wheel_rail")
                                      for pos, _, _ in model.wheels]
                              + [f"spring_nest_{pos}" for pos, _, _ in model.nests],
                              S, pre, rotations))
    cols: dict[str, np.ndarray] = {}
    for pos, i, sg in model.nests:
        cols[f"acc_carbody_z_{pos}"] = S[f"acc_carbody_{pos}"][:, 2]
        cols[f"acc_sideframe_z_{pos}"] = S[f"acc_sideframe_{pos}"][:, 2]
        cols[f"acc_sideframe_y_{pos}"] = S[f"acc_sideframe_{pos}"][:, 1]
    for i in range(2):
        cols[f"acc_carbody_y_b{i + 1}"] = S[f"acc_carbody_b{i + 1}"][:, 1]
    for pos, j, sg in model.wheels:
        cols[f"acc_axlebox_z_{pos}"] = S[f"acc_axlebox_{pos}"][:, 2]
    m_sf = wagon.sideframe.mass
    for pos, i, sg in model.nests:
        # The nest's total vertical force (coils + wedges) is the sideframe's vertical balance:
        # PS front + PS rear - m (g + a). The element sum -r_z(nest) - F(wedges) gives the same
        # (tests/test_forward_runs.py), except that at some slip reversals Exudyn records the
        # wedge force already switched for the next step, which showed as one-sample errors of
        # twice the friction force; the balance has no such glitch.
        front, rear = channels.NEST_WHEELS[pos]
        cols[f"force_ss_z_{pos}"] = (S[f"primary_{front}"][:, 3] + S[f"primary_{rear}"][:, 3]
                                     - m_sf * (wagon.gravity + S[f"acc_sideframe_{pos}"][:, 2]))
    for pos, i, sg in model.nests:
        cols[f"force_ss_y_{pos}"] = -S[f"spring_nest_{pos}"][:, 2]
    for pos, j, sg in model.wheels:
        cols[f"force_ps_z_{pos}"] = S[f"primary_{pos}"][:, 3]
    for pos, j, sg in model.wheels:
        cols[f"force_ps_y_{pos}"] = S[f"primary_{pos}"][:, 2]
    for pos, j, sg in model.wheels:
        cols[f"force_wr_z_{pos}"] = -S[f"wheel_rail_{pos}"][:, 3]
    for pos, j, sg in model.wheels:
        cols[f"force_wr_y_{pos}"] = -S[f"wheel_rail_{pos}"][:, 2]
    n_out = int(math.floor(duration * rate + 1e-9)) + 1
    grid = np.arange(n_out) / rate
    if exact and len(t) >= n_out and np.max(np.abs(t[:n_out] - grid)) < 1e-9 + 1e-6 / rate:
        out = {k: v[:n_out] for k, v in cols.items()}
    else:
        out = {k: np.interp(grid, t, v) for k, v in cols.items()}
    s = pre.profile.distance(grid)
    for pos, j, sg in model.wheels:
        left, right = track.heights(s + wagon.axle_x[j])
        out[f"track_z_{pos}"] = left if sg > 0 else right
    df = pd.DataFrame({"time": grid, **out})
    order = [c for c in channels.ALL if c in df.columns]
    if not pre.profile.constant:        # a braking run: its speed and distance per sample
        df["speed_kmh"] = pre.profile.speed(grid) * 3.6
        df["distance"] = s
        order += ["speed_kmh", "distance"]
    return df[order]


def _rot_xyz(a):
    """Rotation matrices A = Ax Ay Az of Tait-Bryan angles a (n, 3) -> (n, 3, 3), and the
    matrices G with omega = G da/dt in global coordinates (Exudyn's Rxyz node)."""
    c0, s0 = np.cos(a[:, 0]), np.sin(a[:, 0])
    c1, s1 = np.cos(a[:, 1]), np.sin(a[:, 1])
    c2, s2 = np.cos(a[:, 2]), np.sin(a[:, 2])
    A = np.array([[c1 * c2, -c1 * s2, s1],
                  [s0 * s1 * c2 + c0 * s2, -s0 * s1 * s2 + c0 * c2, -s0 * c1],
                  [-c0 * s1 * c2 + s0 * s2, c0 * s1 * s2 + s0 * c2, c0 * c1]])
    one, zero = np.ones_like(c0), np.zeros_like(c0)
    G = np.array([[one, zero, s1], [zero, c0, -c1 * s0], [zero, s0, c0 * c1]])
    return np.moveaxis(A, (0, 1), (1, 2)), np.moveaxis(G, (0, 1), (1, 2))


def _body_rotation(body: str, S: dict, cache: dict):
    """Orientation A, the matrix G of ω = G θ̇ and the angular velocity ω (global) of
    ``body`` at the stored samples, computed once per body (``cache``)."""
    if body not in cache:
        A, G = _rot_xyz(S[f"state_q_{body}"][:, 3:])
        cache[body] = A, G, np.einsum("nij,nj->ni", G, S[f"state_v_{body}"][:, 3:])
    return cache[body]


def _marker_kinematics(model: WagonModel, body: str, local, S: dict, n: int, cache: dict):
    """Position, velocity, orientation and angular velocity (global) of a rigid marker at
    ``local`` on ``body`` at the n stored samples, from the node's stored coordinates
    (``cache``: each body's orientation and angular velocity, computed once)."""
    local = np.asarray(local, float)
    if body == "ground":
        eye = np.broadcast_to(np.eye(3), (n, 3, 3))
        return np.broadcast_to(local, (n, 3)), np.zeros((n, 3)), eye, np.zeros((n, 3))
    q, v = S[f"state_q_{body}"], S[f"state_v_{body}"]
    A, _, omega = _body_rotation(body, S, cache)
    ref = np.asarray(model.mbs.GetNode(model.nodes[body])["referenceCoordinates"][:3], float)
    r = A @ local
    return ref + q[:, :3] + r, v[:, :3] + np.cross(omega, r), A, omega


def point_accelerations(model: WagonModel, S: dict, cache: dict | None = None) -> dict:
    """The accelerometers' kinematic accelerations [m/s²] (global x, y, z; gravity not
    included) at the stored samples, from their bodies' stored states: a_P = a + α × r
    + ω × (ω × r), r = A ρ the point's offset, ω = G θ̇ and α = G θ̈ + Ġ θ̇ of the Tait-Bryan
    angles θ; what Exudyn's ``SensorBody`` ``Acceleration`` gives, to round-off
    (``tests/test_forward_runs.py``). ``cache``: the bodies' rotations, shared with
    :func:`connector_forces`. Returns name -> (n, 3)."""
    cache = {} if cache is None else cache
    out, alphas = {}, {}
    for name, (body, local) in accelerometers(model).items():
        A, G, omega = _body_rotation(body, S, cache)
        if body not in alphas:
            th, dth, ddth = (S[f"state_{k}_{body}"][:, 3:] for k in "qva")
            c0, s0 = np.cos(th[:, 0]), np.sin(th[:, 0])
            c1, s1 = np.cos(th[:, 1]), np.sin(th[:, 1])
            d0, d1, d2 = dth[:, 0], dth[:, 1], dth[:, 2]
            gdot = np.stack([c1 * d1 * d2,
                             -s0 * d0 * d1 + (s1 * s0 * d1 - c1 * c0 * d0) * d2,
                             c0 * d0 * d1 - (s0 * c1 * d0 + c0 * s1 * d1) * d2], axis=1)
            alphas[body] = np.einsum("nij,nj->ni", G, ddth) + gdot
        alpha = alphas[body]
        r = A @ np.asarray(local, float)
        out[name] = (S[f"state_a_{body}"][:, :3] + np.cross(alpha, r)
                     + np.cross(omega, np.cross(omega, r)))
    return out


def _law_inputs(pre: _PreStep, t: np.ndarray) -> dict:
    """id of each symbolic input -> the values the pre-step callback gave it at the sample
    times t: its table at on-grid times, interpolated in it after a cut step; at t = 0 (the
    static state, before the first step) the rails are level; the elastoplastic wedges'
    anchors as logged per step. Computed once for all elements."""
    x = t / pre.step
    k = np.minimum((x + 0.5).astype(int), pre.heights.shape[1] - 1)
    on = np.abs(t - k * pre.step) < 1e-9 * pre.step + 1e-12
    kk = np.clip(x.astype(int), 0, pre.heights.shape[1] - 2)
    a = x - kk
    out = {}
    for var, row in zip(pre.vars, pre.heights):
        val = np.where(on, row[k], (1.0 - a) * row[kk] + a * row[np.minimum(kk + 1, len(row) - 1)])
        # (a braking run's speed is the table's at t = 0 too)
        out[id(var)] = val if var is pre.model.speed_var else np.where(t < 0.5 * pre.step, 0.0,
                                                                         val)
    if pre.anchors is not None:             # elastoplastic wedges: logged per step
        out.update(pre.anchors.values_at(t, pre.step))
    return out


def connector_forces(model: WagonModel, names, S: dict, pre: _PreStep,
                     cache: dict | None = None) -> dict:
    """The 6 generalised forces (Exudyn's ForceLocal, TorqueLocal) of the RigidBodySpringDamper
    elements ``names`` at the stored samples, evaluated after the run with the numpy form of
    the element's law (``forward.laws.NUMPY``) from the bodies' stored states: the kinematics
    of Exudyn's element (relative displacement and velocity in marker 0's frame, relative
    Tait-Bryan angles, relative angular velocity) and the rail inputs of the pre-step
    callback. Equal to the element's own output to round-off (``tests/test_forward_runs.py``).
    ``cache``: the bodies' rotations, shared with :func:`point_accelerations`. Returns name ->
    array (n, 7): time, then the 6 forces."""
    t = S["time"]
    n = len(t)
    out = {}
    cache = {} if cache is None else cache
    inputs = _law_inputs(pre, t)
    for name in names:
        con = model.connectors[name]
        p0, v0, A0, w0 = _marker_kinematics(model, con.body0, con.local0, S, n, cache)
        p1, v1, A1, w1 = _marker_kinematics(model, con.body1, con.local1, S, n, cache)
        A0T = np.swapaxes(A0, 1, 2)
        u = np.einsum("nij,nj->ni", A0T, p1 - p0)
        v = np.einsum("nij,nj->ni", A0T, v1 - v0)
        R = A0T @ A1
        rot = np.stack([np.arctan2(-R[:, 1, 2], R[:, 2, 2]),
                        np.arctan2(R[:, 0, 2], np.hypot(R[:, 1, 2], R[:, 2, 2])),
                        np.arctan2(-R[:, 0, 1], R[:, 0, 0])], axis=1)
        w = np.einsum("nij,nj->ni", A0T, w1 - w0)
        r = con.law(u.T, rot.T, v.T, w.T, *[inputs[id(var)] for var in con.inputs],
                    M=laws.NUMPY)
        out[name] = np.column_stack([t] + [np.broadcast_to(np.asarray(x, float), (n,))
                                           for x in r])
    return out


WEDGE_SIGN = -1.0
"""Sign that turns the wedge connector's ``Force`` output into the upward force on the bolster:
the output has the sign of the relative velocity (bolster up = +), and the bolster receives its
negative (checked by ``tests/test_forward_runs.py``)."""


def nest_force_from_elements(model: WagonModel) -> dict[str, np.ndarray]:
    """Each nest's vertical force as the sum of its elements, -r_z(coils) + wedge force on the
    bolster, at the stored sensor times (a check of ``force_ss_z``)."""
    out = {}
    for pos, _, _ in model.nests:
        nest = np.asarray(model.mbs.GetSensorStoredData(model.sensors[f"nest_{pos}"]))
        out[pos] = -nest[:, 3]          # elastoplastic wedges: in the nest's element
        if f"wedge_{pos}" in model.sensors:
            wedge = np.asarray(model.mbs.GetSensorStoredData(model.sensors[f"wedge_{pos}"]))
            out[pos] = out[pos] + WEDGE_SIGN * wedge[:, 1]
    return out

WEDGE_LEVEL_TOLERANCE = 5e-3
"""Relative change of a wedge's friction level below which the element is not updated.

Every ``SetObjectParameter`` during the run perturbs the integration a little (measured on Case
1: updating all four wedges at every step moved wheel loads by up to 1.3 kN and raised the RMS
difference to a run at h/4 from 1.5 % to 4.1 %; at h/4 the update rate hardly matters). So the
level is set only when it has moved by 0.5 % (about 120 N of a 24 kN friction force)."""
