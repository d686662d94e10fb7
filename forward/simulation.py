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

import importlib.metadata
import logging
import math
import sys
import time as _time

import numpy as np
import pandas as pd

from scenarios import channels
from scenarios.errors import SimulationError
from scenarios.signals import Signals

from .detail import ModelDetail
from .model import WagonModel, build_model, wedge_friction_levels

log = logging.getLogger(__name__)


def _code_version() -> str:
    try:
        return importlib.metadata.version("wagon-inverse")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - not installed
        return "0.1.0"


def _settings(detail: ModelDetail, step: float, duration: float, write_period: float):
    import exudyn as exu

    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = write_period
    ss.timeIntegration.endTime = duration
    ss.timeIntegration.numberOfSteps = max(1, int(round(duration / step)))
    ss.timeIntegration.adaptiveStep = False
    ss.timeIntegration.verboseMode = 0
    ss.timeIntegration.generalizedAlpha.spectralRadius = detail.spectral_radius
    ss.timeIntegration.newton.absoluteTolerance = detail.newton_absolute_tolerance
    ss.timeIntegration.newton.relativeTolerance = detail.newton_relative_tolerance
    ss.timeIntegration.newton.maxIterations = detail.newton_max_iterations
    ss.staticSolver.verboseMode = 0
    ss.displayStatistics = False
    ss.displayComputationTime = False
    return ss


def static_state(model: WagonModel) -> None:
    """Solve the static equilibrium (rails level, wedges inactive) and make it the initial
    state; then initialise and activate the friction wedges."""
    import exudyn as exu

    mbs = model.mbs
    for var in model.rail_height_vars.values():
        var.SetValue(0.0)
    for pos in model.wedge_data_nodes:
        mbs.SetObjectParameter(model.elements[f"friction_wedges_{pos}"], "activeConnector", False)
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


class _PreStep:
    """Per-step inputs: rail heights under the 8 wheels, wedge friction levels; divergence
    watch; progress."""

    def __init__(self, model: WagonModel, track, step: float, duration: float, bar=None):
        import exudyn as exu

        self.model, self.step, self.bar = model, step, bar
        wagon = model.wagon
        n = int(round(duration / step)) + 3
        t = np.arange(n) * step
        self.vars = []
        rows = []
        for pos, j, sg in model.wheels:
            left, right = track.heights(model.speed * t + wagon.axle_x[j])
            rows.append(left if sg > 0 else right)
            self.vars.append(model.rail_height_vars[pos])
        self.heights = np.asarray(rows, float)
        self.nest_elements = [model.elements[f"spring_nest_{p}"] for p, _, _ in model.nests]
        self.wedge_elements = [model.elements[f"friction_wedges_{p}"] for p, _, _ in model.nests]
        self.variable = wagon.wedge_type == "variable"
        self.mu_k = wagon.wedge_friction_ratio * wagon.nest_vertical_stiffness
        self.c0 = wagon.static_nest_load / wagon.nest_vertical_stiffness
        self.levels = wedge_friction_levels(wagon, model.detail)
        self.OV_d = exu.OutputVariableType.DisplacementLocal
        self.OV_v = exu.OutputVariableType.VelocityLocal
        self.limit = model.detail.divergence_displacement
        self.failed: str | None = None
        self.last_t = 0.0
        self.k_last_bar = 0

    def __call__(self, mbs, t):
        k = int(t / self.step + 0.5)
        if k >= self.heights.shape[1]:
            k = self.heights.shape[1] - 1
        col = self.heights[:, k]
        for var, z in zip(self.vars, col):
            var.SetValue(float(z))
        if self.variable:
            for nest, wedge in zip(self.nest_elements, self.wedge_elements):
                c = self.c0 - mbs.GetObjectOutput(nest, self.OV_d)[2]
                mbs.SetObjectParameter(wedge, "dynamicFrictionForce", self.mu_k * max(c, 0.0))
        else:
            for nest, wedge in zip(self.nest_elements, self.wedge_elements):
                vz = mbs.GetObjectOutput(nest, self.OV_v)[2]
                if vz < -1e-4:
                    mbs.SetObjectParameter(wedge, "dynamicFrictionForce", self.levels[0])
                elif vz > 1e-4:
                    mbs.SetObjectParameter(wedge, "dynamicFrictionForce", self.levels[1])
        if k % 20 == 0:
            q = mbs.systemData.GetODE2Coordinates()
            big = np.max(np.abs(q)) if len(q) else 0.0
            if not np.isfinite(big) or big > self.limit:
                self.failed = (f"the model diverged at t = {self.last_t:.4f} s (a body moved "
                               f"{big:.3g} m from its static position)")
                return False
            if self.bar is not None and k - self.k_last_bar >= 200:
                self.bar.update(k - self.k_last_bar)
                self.k_last_bar = k
        self.last_t = t
        return True


def simulate(run, *, progress: bool = False, detail: ModelDetail | None = None) -> Signals:
    """Simulate one run with the 11-body Exudyn wagon; return true, noise-free signals.

    Parameters
    ----------
    run : scenarios.runs.RunConfig  Wagon, load, track, speed [km/h], duration, output rate
        [Hz], solver step [s]
    progress : bool  Show a tqdm bar of simulated time (for terminals)
    detail : ModelDetail, optional  Forward-model details beyond the wagon parameter set

    Returns
    -------
    Signals  ``time`` [s] at ``run.output_rate_hz`` and every channel of ``channels.md``
        (accelerations without gravity [m/s²], forces [N] compression / wheel load positive,
        rail heights [m]); metadata as listed in ``forward/README`` (scenario, speed_kmh, load,
        seed, sample_rate_hz, step_s, wagon, config, config_hash, code_version, track_kind,
        static_wheel_load_N).

    Raises
    ------
    SimulationError  If the static solve or the time integration fails or diverges; the
        message names the simulated time.
    """
    import exudyn as exu

    detail = detail or ModelDetail()
    wagon = run.build_wagon()
    track = run.build_track()
    step = float(run.solver.step_s)
    duration = float(run.resolved_duration(wagon, track))
    period = 1.0 / run.output_rate_hz
    ratio = period / step
    exact = abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1
    write_period = round(ratio) * step if exact else step
    t0 = _time.perf_counter()
    model = build_model(wagon, run.speed, detail, write_period)
    static_state(model)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=int(round(duration / step)), desc=f"simulate {run.name}", unit="step",
                   dynamic_ncols=True, file=sys.stderr)
    pre = _PreStep(model, track, step, duration, bar)
    model.mbs.SetPreStepUserFunction(pre)
    ss = _settings(detail, step, duration, write_period)
    error = None
    try:
        ok = model.mbs.SolveDynamic(ss, solverType=exu.DynamicSolverType.GeneralizedAlpha)
        if not ok:
            error = "the solver did not converge"
    except Exception as exc:
        error = f"{type(exc).__name__}: {str(exc).strip().splitlines()[-1] if str(exc) else ''}"
    finally:
        if bar is not None:
            bar.close()
    t_end = model.mbs.systemData.GetTime()
    if pre.failed:
        raise SimulationError(f"{run.name}: {pre.failed}")
    if error is not None or t_end < duration - 0.5 * step:
        raise SimulationError(f"{run.name}: time integration failed at t = {t_end:.4f} s "
                              f"of {duration:.4f} s ({error or 'stopped early'})")
    wall = _time.perf_counter() - t0
    data = _collect(model, track, run.output_rate_hz, duration, exact)
    bad = [c for c in data.columns if not np.all(np.isfinite(data[c].to_numpy()))]
    if bad:
        i = int(np.flatnonzero(~np.isfinite(data[bad[0]].to_numpy()))[0])
        raise SimulationError(f"{run.name}: non-finite {bad[0]} at t = {data.time.iloc[i]:.4f} s")
    seed = getattr(track, "seed", None)
    meta = {
        "scenario": run.name, "speed_kmh": float(run.speed_kmh), "load": wagon.load,
        "seed": seed, "sample_rate_hz": float(run.output_rate_hz), "step_s": step,
        "duration_s": duration, "wagon": wagon.to_dict(), "config": run.resolved(),
        "config_hash": run.config_hash(), "code_version": _code_version(),
        "track_kind": run.track.kind, "static_wheel_load_N": wagon.static_wheel_load,
        "model_detail": detail.to_dict(), "wall_time_s": wall,
        "forward_model": "exudyn 11-body three-piece-bogie wagon, generalized-alpha",
        "exudyn_version": exu.__version__,
    }
    log.info("%s: %.2f s simulated in %.2f s", run.name, duration, wall)
    return Signals(data, meta)


def _collect(model: WagonModel, track, rate: float, duration: float, exact: bool
             ) -> pd.DataFrame:
    mbs, wagon = model.mbs, model.wagon
    S = {k: np.asarray(mbs.GetSensorStoredData(v)) for k, v in model.sensors.items()}
    t = S["acc_carbody_b1"][:, 0]
    cols: dict[str, np.ndarray] = {}
    for pos, i, sg in model.nests:
        cols[f"acc_carbody_z_{pos}"] = S[f"acc_carbody_{pos}"][:, 3]
        cols[f"acc_sideframe_z_{pos}"] = S[f"acc_sideframe_{pos}"][:, 3]
        cols[f"acc_sideframe_y_{pos}"] = S[f"acc_sideframe_{pos}"][:, 2]
    for i in range(2):
        cols[f"acc_carbody_y_b{i + 1}"] = S[f"acc_carbody_b{i + 1}"][:, 2]
    for pos, j, sg in model.wheels:
        cols[f"acc_axlebox_z_{pos}"] = S[f"acc_axlebox_{pos}"][:, 3]
    for pos, i, sg in model.nests:
        # the bolster receives -r from the nest and +F from the wedges' coordinate connector
        cols[f"force_ss_z_{pos}"] = -S[f"nest_{pos}"][:, 3] + WEDGE_SIGN * S[f"wedge_{pos}"][:, 1]
    for pos, i, sg in model.nests:
        cols[f"force_ss_y_{pos}"] = -S[f"nest_{pos}"][:, 2]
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
    for pos, j, sg in model.wheels:
        left, right = track.heights(model.speed * grid + wagon.axle_x[j])
        out[f"track_z_{pos}"] = left if sg > 0 else right
    df = pd.DataFrame({"time": grid, **out})
    order = [c for c in channels.ALL if c in df.columns]
    return df[order]


WEDGE_SIGN = 1.0
"""Sign that turns the wedge connector's ``Force`` output into the upward force on the bolster
(checked by ``tests/test_forward_elements.py``)."""
