"""Checks that the measured input can be what it claims, run by :func:`inverse.invert` for every
method before (:func:`check_inputs`) and after (:func:`check_result`) the estimate.

A check refuses (:class:`~scenarios.errors.SignalError` naming the channel or field and the
figure) what would give silently wrong forces; it warns where the input is suspicious but can
still be right. The thresholds are physical bounds, not fitted to any run:

- gravity left in / not in m/s²: a vertical acceleration of a wagon on track averages to about
  zero (a mean a over T seconds would move the body by a T²/2); a mean beyond
  :data:`MAX_VERTICAL_MEAN_G` × g is gravity or a unit error, not a sensor bias (accelerometer
  biases stay below ~0.1 g); every vertical channel of a group with a mean within
  :data:`G_UNIT_MEAN_TOLERANCE` of ±1 m/s² is gravity in g (a bias is not the same on all);
- magnitude: an RMS beyond :data:`MAX_RMS_G` × g (on the dynamic part) is no wagon's motion;
- units (g instead of m/s²): the sideframes and axleboxes follow the rails (near-rigid primary,
  stiff Hertz contacts), so below :data:`UNIT_CHECK_BAND_HZ` their vertical accelerations match
  the second derivative of the rail heights under them and cannot be much quieter (they may be
  louder: wedge stick-slip, wheelset modes); an RMS ratio below 1/:data:`MAX_RAIL_RATIO` is a
  scale error (1/9.81 = 0.10 for g);
- dead channels: a channel constant to within :data:`DEAD_STD_MS2` while another of the same
  direction (vertical, lateral) moves (:data:`MOVING_STD_MS2`); every channel of a direction
  constant is a warning (a symmetric, purely vertical excitation leaves the lateral ones quiet);
- clipped channels: the extreme value held in :data:`CLIP_MIN_PLATEAUS` or more separate flat
  runs (a continuous signal reaches its maximum once);
- inconsistent channels: a channel whose RMS is below 1/:data:`MAX_SIBLING_RATIO` of the median
  of its group's (the other positions of the same quantity and direction) when that moves;
- wiring faults (an inverted channel, two swapped ones): the four car-body vertical channels
  must fit a rigid car body, each sideframe's with its two axleboxes' a rigid sideframe
  (:mod:`scenarios.wiring`), and a rail-following channel must correlate positively with the
  rails' acceleration (below :data:`MIN_RAIL_CORRELATION` it reads them upside down), a
  bogie's two sideframes' lateral channels with each other;
- channels out of sync (loggers whose clocks differ): a sideframe must move with its
  axleboxes, and a bogie's car-body channels with its sideframes below the bounce, without a
  delay (:func:`channel_delays`; a warning beyond :data:`SYNC_AXLEBOX_MAX_S`,
  :data:`SYNC_CARBODY_MAX_S`);
- speed within (0, :data:`MAX_SPEED_KMH`] km/h and a record of at least :data:`MIN_RECORD_S`;
  the speed against the delay at which the rear bogie's sideframes meet the front bogie's rails
  (:func:`speed_from_bogie_delay`): a warning where that delay says another speed;
- the result: a wheel load beyond :data:`DIVERGED_LOAD_FACTOR` × the static wheel load is a
  diverged solution, an error naming the time and the wheel.
"""
from __future__ import annotations

import dataclasses
import math
from types import MappingProxyType
from typing import Any, Iterable, Mapping

import numpy as np
from numba import njit

from scenarios import channels as ch
from scenarios import wiring
from scenarios.delay import read_late
from scenarios.errors import InversionError, ScenarioError, SignalError
from scenarios.wagon import GRAVITY, WagonParameters

from . import reductions
from .inputs import Inputs
from .integration import zero_phase, zero_phase_band
from .warp import sideframe_from_track

MAX_SPEED_KMH = 200.0
"""Highest speed [km/h] accepted: the nominal wagon's range (freight wagons run at up to
120-140 km/h; the truth model's run files stop at 200)."""

MIN_RECORD_S = 1.0
"""Shortest record [s]: twice the inverse filters' warm-up (0.5 s) that a comparison skips."""

MAX_VERTICAL_MEAN_G = 0.25
"""Largest |mean| of a vertical acceleration, in g, taken as a sensor bias."""

G_UNIT_MEAN_TOLERANCE = 0.1
"""Every vertical channel of a group with a mean within this of ±1 [m/s²] is gravity in g (a
bias is not the same 1.0 on every sensor)."""

MAX_RMS_G = 5.0
"""Largest RMS of an acceleration about its mean, in g."""

DEAD_STD_MS2 = 1e-6
"""A channel whose standard deviation is below this [m/s²] is constant (two orders below any
accelerometer's noise and quantisation, ~1e-4 m/s² and more)."""

MOVING_STD_MS2 = 1e-3
"""A channel with at least this standard deviation [m/s²] carries a real motion."""

CLIP_MIN_PLATEAUS = 3
"""Separate runs of two or more samples at the channel's extreme value that mark it clipped."""

MAX_SIBLING_RATIO = 20.0
"""A channel this many times quieter (RMS) than the median of its group is inconsistent."""

UNIT_CHECK_BAND_HZ = 20.0
"""Low-pass [Hz] of the rail-following units check (well below the sideframe-wheelset modes)."""

MAX_RAIL_RATIO = 3.0
"""A rail-following acceleration may not be this many times quieter (RMS) than the rails'."""

MIN_RAIL_ACC_MS2 = 0.02
"""Below this RMS of the rails' acceleration [m/s²] the units check has nothing to compare."""

MIN_RAIL_CORRELATION = -0.5
"""A rail-following channel whose correlation with the rails' acceleration below
:data:`UNIT_CHECK_BAND_HZ` is below this reads them inverted (a correct one correlates at
about +0.9; wedge kicks and noise lower that towards 0, never to a negative value)."""

RAIL_SYNC_MIN_CORRELATION = 0.8
"""A rail-following channel that fails the sign check but correlates at this or more with the
rails' acceleration at another delay (within ±0.5 s) is out of sync, not inverted (an inverted
channel's best match at another delay is a side lobe, well below)."""

DIVERGED_ADVICE = ("check the record there (units, the load state, the rail heights), or "
                   "invert it with a method that does not time-step a bogie model (kalman, "
                   "equilibrium)")
"""What a user can do about a diverged result (the end of its error message)."""
DIVERGED_HINT = (DIVERGED_ADVICE + "; the Python API's invert(..., diverged='warn') returns the "
                 "forces with a warning")

DIVERGED_LOAD_FACTOR = 10.0
"""A predicted wheel load beyond this many static wheel loads is a diverged solution (impacts of
wheel flats reach 3-5 times)."""


def check_record(duration_s: float, speed_kmh: float) -> None:
    """Record length and speed bounds."""
    if not speed_kmh <= MAX_SPEED_KMH:
        raise SignalError(f"speed_kmh = {speed_kmh:g}: above the {MAX_SPEED_KMH:g} km/h this "
                          "wagon model covers (a unit error? speed is in km/h)")
    if not duration_s >= MIN_RECORD_S:
        raise SignalError(f"column 'time' spans {duration_s:.3g} s: need at least "
                          f"{MIN_RECORD_S:g} s")


def _acc_columns(inputs: Inputs) -> list[str]:
    return [n for n in inputs.columns if n.startswith("acc_")]


def check_inputs(inputs: Inputs, wagon: WagonParameters | None = None) -> list[str]:
    """The acceleration checks above on every acceleration the method uses (and, with the
    nominal ``wagon``, the speed against the bogies' delay: :func:`speed_from_bogie_delay`);
    returns warnings, raises :class:`SignalError` for what cannot be right."""
    warnings: list[str] = []
    names = _acc_columns(inputs)
    if not names:
        return warnings
    g = GRAVITY
    summary = {n: column_summary(inputs.columns[n]) for n in names}
    std = {n: summary[n][1] for n in names}
    alive = [n for n in names if std[n] > DEAD_STD_MS2]
    for n in names:
        mean = summary[n][0]
        if "_z_" in n and abs(mean) > MAX_VERTICAL_MEAN_G * g:
            what = ("gravity left in (subtract it)" if abs(abs(mean) - g) < 0.25 * g
                    else "in g with gravity left in? (give m/s², gravity not included)"
                    if abs(abs(mean) - 1.0) < 0.25 else "not a kinematic acceleration in m/s²")
            raise SignalError(f"column {n!r} has a mean of {mean:.3g} m/s², beyond "
                              f"{MAX_VERTICAL_MEAN_G:g} g: {what}")
        if std[n] > MAX_RMS_G * g:
            raise SignalError(f"column {n!r} has an RMS of {std[n]:.3g} m/s² "
                              f"(> {MAX_RMS_G:g} g): not in m/s²?")
    for group in (ch.ACC_CARBODY_Z, ch.ACC_SIDEFRAME_Z, ch.ACC_AXLEBOX_Z):
        present = [n for n in group if n in inputs.columns]
        means = [summary[n][0] for n in present]
        if present and all(abs(abs(m) - 1.0) < G_UNIT_MEAN_TOLERANCE for m in means):
            raise SignalError(f"column {present[0]!r} has a mean of {means[0]:.3g} m/s², and "
                              f"every {group[0].rsplit('_', 1)[0]}_* channel one of ±1: in g "
                              "with gravity left in? (give m/s², gravity not included)")
    for direction, family in (("vertical", [n for n in names if "_z_" in n]),
                              ("lateral", [n for n in names if "_y_" in n])):
        dead = [n for n in family if std[n] <= DEAD_STD_MS2]
        if not dead:
            continue
        moving = [n for n in family if std[n] >= MOVING_STD_MS2]
        if moving:
            level = summary[dead[0]][0]
            raise SignalError(f"column {dead[0]!r} is constant ({level:.3g} m/s²) while "
                              f"{moving[0]!r} moves (RMS {std[moving[0]]:.3g} m/s²): a dead "
                              "sensor (leave the column out if the method can do without it)")
        if len(dead) == len(family):
            warnings.append(f"every {direction} acceleration is constant: no {direction} "
                            "excitation, or dead sensors")
    for n in alive:
        plateaus = summary[n][2]
        if plateaus >= CLIP_MIN_PLATEAUS:
            warnings.append(f"column {n!r} looks clipped: its extreme value is held flat in "
                            f"{plateaus} separate runs; forces near those peaks are too small")
    for group in (ch.ACC_CARBODY_Z, ch.ACC_CARBODY_Y, ch.ACC_SIDEFRAME_Z, ch.ACC_SIDEFRAME_Y,
                  ch.ACC_AXLEBOX_Z):
        present = [n for n in group if n in inputs.columns and n in alive]
        if len(present) < 2:
            continue
        med = float(np.median([std[n] for n in present]))
        if med < MOVING_STD_MS2:
            continue
        for n in present:
            if std[n] * MAX_SIBLING_RATIO < med:
                raise SignalError(f"column {n!r} has an RMS of {std[n]:.3g} m/s², "
                                  f"{med / std[n]:.0f} times below the other "
                                  f"{group[0].rsplit('_', 1)[0]}_* channels' ({med:.3g} m/s²): "
                                  "a dead, disconnected or mis-scaled sensor")
    warnings += _check_wiring(inputs, alive)
    _check_lateral_sideframes(inputs, alive)
    _check_rail_following(inputs)
    warnings += _carbody_follows_sideframes(inputs, alive)
    warnings += _carbody_lateral_follows(inputs, alive)
    delays = channel_delays(inputs, alive)
    warnings += _sync_warning(inputs, alive, delays)
    if wagon is not None and all(n in alive for n in ch.ACC_SIDEFRAME_Z):
        # one delay search for both checks (where the speed is this record's bogies', it
        # was done; a window of a chunked record has the whole record's factor only)
        found = (dict(inputs.speed_info) if inputs.speed_info is not None
                 and "level_ratio" in inputs.speed_info
                 else speed_from_bogie_delay(inputs, wagon))
        if inputs.speed_info is None:
            axles = (speed_from_axle_delay(inputs, wagon)
                     if all(n in alive for n in ch.ACC_AXLEBOX_Z) else None)
            warnings += (_speed_warning(inputs, wagon, alive, found) if axles is None
                         else _axle_speed_warning(inputs, wagon, found, axles, delays))
        warnings += _sideframe_gain_warning(inputs, found, alive)
        warnings += _sideframe_swap_warning(inputs, wagon, found)
    return warnings


SIDEFRAME_SWAP_MIN_MARGIN = 0.2
"""How far the crossed pairing's correlation must lie above the straight one's (and reach
:data:`SPEED_MIN_CORRELATION`) for :func:`_sideframe_swap_warning` to warn. On 47 truth runs
(Cases 1 and 2, FRA classes 3–5 and Table 1's track at 10–80 km/h, loaded and empty, dips,
joints, a 12 mm cross-level kink, braking, noise) the crossed pairing reads 0.02–0.99 where
the straight one reads 0.50–0.99, never above it (on a symmetric track the two are alike,
and a swap changes no force); with one bogie swapped the two exchange (Case 2:
0.55 straight, 0.95 crossed)."""


def _sideframe_swap_warning(inputs: Inputs, wagon: WagonParameters,
                            found: dict | None) -> list[str]:
    """Warn where one bogie's sideframes have their sides swapped (a cable on the wrong
    connector, a layout with left and right crossed). The rear bogie's sideframes meet the
    rails the front bogie's met, left with left: in the rails' band (2–40 Hz) the two rails
    are not alike, so with one bogie's sides swapped the delay search of
    :func:`speed_from_bogie_delay` finds nothing (Table 1's track at 60 km/h: correlation
    0.09 against 0.97), and pairing left with right finds it. Searched only where the straight
    pairing gave no verdict. Without axleboxes nothing else shows it (with them the wiring
    check does): on Table 1's track at 60 km/h, bogie 2 swapped, ``kalman``'s WR peak error
    went from 3.6 to 9.9 %, its wheel unloading from +2.6 to −7.2 % and its WR time-history
    error from 18 to 53 %, in silence."""
    if found is None or found["correlation"] >= SPEED_MIN_CORRELATION:
        return []
    b1, b2 = ch.ACC_SIDEFRAME_Z[:2], ch.ACC_SIDEFRAME_Z[2:]
    crossed = _delay_speed(inputs, b1, b2[::-1], wagon.bogie_x[0] - wagon.bogie_x[1])
    if crossed is None:
        return []
    corr = float(crossed[3][crossed[2]])
    if corr < max(SPEED_MIN_CORRELATION, found["correlation"] + SIDEFRAME_SWAP_MIN_MARGIN):
        return []
    return [f"one bogie's sideframes look swapped left for right: bogie 2's read bogie 1's "
            f"rails crossed ({b1[0]!r} with {b2[1]!r}, {b1[1]!r} with {b2[0]!r}: correlation "
            f"{corr:.2f} at the bogies' delay, 2–40 Hz, against {found['correlation']:.2f} "
            f"left with left): {b1[0]!r} and {b1[1]!r}, or {b2[0]!r} and {b2[1]!r}, "
            "exchanged? Every left/right force of that bogie is off"]


LATERAL_FOLLOW_MIN_MS2 = 0.02
"""RMS [m/s²] in :data:`FOLLOW_BAND_HZ` above which both the car body's and its bogie's
lateral accelerations must be for :func:`_carbody_lateral_follows` to judge."""

LATERAL_FOLLOW_MIN_CORRELATION = -0.5
"""Correlation below which a car body's lateral channel moves against its bogie's sideframes
(a sound record: +0.80 … +1.00 on the truth runs with lateral motion)."""


def _carbody_lateral_follows(inputs: Inputs, alive: list[str]) -> list[str]:
    """Warn where a car body's lateral acceleration over a bogie moves against that bogie's
    sideframes below 1 Hz: there the lateral suspension passes the bogie's sway on (and in a
    curve both carry the same centripetal acceleration); an inverted car-body lateral
    channel (or both sideframes') reads the opposite. Nothing else sees it without rails."""
    out = []
    if inputs.dt * (inputs.n - 1) < FOLLOW_MIN_S:
        return out
    for b in range(2):
        sf = ch.ACC_SIDEFRAME_Y[2 * b:2 * b + 2]
        cb = ch.ACC_CARBODY_Y[b]
        if not all(n in inputs.columns and n in alive for n in (*sf, cb)):
            continue
        x = _bandpass([inputs.columns[cb], 0.5 * (inputs.columns[sf[0]]
                                                  + inputs.columns[sf[1]])],
                      inputs.dt, FOLLOW_BAND_HZ)
        if x is None:
            continue
        if min(float(np.std(x[:, 0])), float(np.std(x[:, 1]))) < LATERAL_FOLLOW_MIN_MS2:
            continue
        cc = _correlation(x[:, 0] - x[:, 0].mean(), x[:, 1] - x[:, 1].mean())
        if cc < LATERAL_FOLLOW_MIN_CORRELATION:
            out.append(f"bogie {b + 1}: the car body's lateral acceleration moves against its "
                       f"sideframes' below {FOLLOW_BAND_HZ[1]:g} Hz (correlation {cc:.2f}; "
                       f"+0.8 or more on a sound record): {cb!r} or both "
                       f"{sf[0][:-1]}* inverted?")
    return out


SPEED_BAND_HZ = (2.0, 40.0)
"""Band [Hz] of the sideframes' vertical accelerations the bogie-delay speed check correlates:
the rails' short waves, which both bogies meet, above the car body's bounce and pitch."""

SPEED_MIN_CORRELATION = 0.7
"""Normalised correlation of the two bogies' sideframes at the delay found, below which the
speed check gives no verdict (whole truth runs: 0.72–0.99 on dips, cross levels and FRA
tracks at 10–80 km/h, loaded and empty; 2 s stretches of them that cut a passage short reach
0.62 at a wrong delay)."""

SPEED_MAX_LEVEL_RATIO = 3.0
"""Largest ratio of the two bogies' sideframe RMS (in the band) for a verdict: a record in
which one bogie has met an irregularity the other has not yet (a short record's start) shares
no track between them (truth runs: within 1.3 of each other)."""

SPEED_MAX_ERROR = 0.03
"""Relative difference of the speed found from the told one above which the check warns (the
robustness suite's ±2 % speed error stays below, with the estimate's own error, ≤ 0.72 % on
the truth runs; 10 % before, which let a logger per bogie 0.05 s out of sync pass at 60 km/h:
6.5 %, Case 1's WR peaks 7.5 % off)."""

SPEED_CHECK_S = 300.0
"""The speed check reads at most the record's first this many seconds (its FFTs' time and
memory bounded whatever the record's length)."""

SPEED_FAR_FACTOR = 4.0
"""True speed over told beyond which the bogies' delay gives a verdict even where the told
speed's own delay lies beyond the record (told 1-10 km/h on a 60 km/h record: the bogies meet
the same rails 0.7 s apart where the told speed would take 4-43 s). Whole and cut truth runs
told their own speed (173 records, 3 s, 6 s and whole) put their best delay at more than 4
times the told speed's only at correlations up to 0.40, below :data:`SPEED_MIN_CORRELATION`;
the delay search reaches down to :data:`MAX_SPEED_KMH`'s delay for this."""

SPEED_TOLD_FRACTION = 0.8
"""The correlation at the told speed's delay, as a fraction of the best one, above which the
told speed fits as well (a periodic track, jointed rails, has several delays that fit)."""


def _peak_offset(r: np.ndarray, i: int) -> float:
    """Where between samples the peak of ``r`` at its interior sample ``i`` lies (a parabola
    through the three samples about it), in samples from ``i``; 0 where they curve upward."""
    curve = r[i - 1] - 2.0 * r[i] + r[i + 1]
    return 0.5 * (r[i - 1] - r[i + 1]) / curve if curve < 0 else 0.0


def speed_from_bogie_delay(inputs: Inputs, wagon: WagonParameters) -> dict | None:
    """The wagon's speed from its accelerations alone: the rear bogie's sideframes meet the
    rails the front bogie's met a bogie spacing (11.97 m nominal) later, so the delay at which
    their vertical accelerations (:data:`SPEED_BAND_HZ`, left with left, right with right)
    correlate best gives the speed. Searched over the told distance run (the ``speed_kmh``
    column integrated where the speed varies) for speeds from 1/4 to 4 times the told one (up
    to :data:`MAX_SPEED_KMH` where that is more: a told speed far too low), on
    the record's first :data:`SPEED_CHECK_S` at most.

    Returns ``factor`` (true speed / told speed), ``correlation`` at that delay and at the told
    one (``told_correlation``, NaN beyond the record), ``speed_kmh`` (the told mean times the
    factor), and per side (left, right) the rear sideframe's RMS over the front one's where
    both met the same rail (``side_ratio``) and their correlation (``side_correlation``); None
    where the record has no sideframe channels or is too short for a delay."""
    found = _delay_speed(inputs, ch.ACC_SIDEFRAME_Z[:2], ch.ACC_SIDEFRAME_Z[2:],
                         wagon.bogie_x[0] - wagon.bogie_x[1])
    if found is None:
        return None
    front, rear, best, r, told, factor = found
    n = front.shape[0]
    levels = np.sqrt(np.mean(front ** 2)), np.sqrt(np.mean(rear ** 2))
    # each side's rear sideframe against its front one where both met the same rail
    met_f, met_r = front[:n - best], rear[best:]
    e_f, e_r, e_fr = reductions.column_energies(met_f, met_r)    # numpy's sums, one pass
    side_level = np.sqrt(e_f / met_f.shape[0]), np.sqrt(e_r / met_r.shape[0])  # np.mean's
    side_corr = e_fr / np.maximum(np.sqrt(e_f * e_r), 1e-300)
    return {"factor": factor, "correlation": float(r[best]),
            "side_ratio": tuple(float(v) for v in side_level[1]
                                / np.maximum(side_level[0], 1e-300)),
            "side_correlation": tuple(float(v) for v in side_corr),
            "level_ratio": float(max(levels) / max(min(levels), 1e-12)),
            # the told delay weighed on a shorter overlap too (a fifth of the record)
            "told_correlation": float(r[told]) if told < int(0.8 * n) else float("nan"),
            "speed_kmh": inputs.speed_ms * 3.6 * factor}


def _delay_speed(inputs: Inputs, front_names, rear_names, spacing: float):
    """The delay at which the channels ``rear_names`` read what ``front_names`` (pair by pair)
    read ``spacing`` [m] earlier on the track, in :data:`SPEED_BAND_HZ`, searched over the told
    distance for 1/4 to 4 times the told speed (up to :data:`MAX_SPEED_KMH` where that is
    more) on the record's first :data:`SPEED_CHECK_S`:
    (front, rear) band-passed on the distance grid, the best lag [grid rows], the
    normalised correlation per lag (0 up to the largest these read), the told speed's lag, and
    the factor (true speed / told);
    None where a channel is missing or the record is too short."""
    need = tuple(front_names) + tuple(rear_names)
    if not all(n in inputs.columns for n in need):
        return None
    dt = inputs.dt
    rows = min(inputs.n, int(SPEED_CHECK_S / dt))      # bounded time and memory
    x = _bandpass([inputs.columns[n][:rows] for n in need], dt, SPEED_BAND_HZ)
    if x is None:
        return None
    distance = inputs.distance_m()
    distance = None if distance is None else distance[:rows]
    ds = inputs.slowest_speed_ms * dt
    if distance is not None:       # the told distance on a uniform grid
        grid = distance[0] + np.arange(int((distance[-1] - distance[0]) / ds) + 1) * ds
        x = np.column_stack([np.interp(grid, distance, c) for c in x.T])
    n = x.shape[0]
    # delays up to half the record: at least as long an overlap of the two sets of signals;
    # down to the shortest a wagon's speed allows (MAX_SPEED_KMH) where that is below a
    # quarter of the told delay (a told speed far too low: its own delay beyond the record)
    k_fast = int(spacing / (MAX_SPEED_KMH / 3.6) * inputs.speed_ms / ds)  # told distance rows
    k_lo = max(1, min(int(0.25 * spacing / ds), k_fast))
    k_hi = min(int(4.0 * spacing / ds), n // 2)
    if k_hi <= k_lo + 1:
        return None
    m = len(front_names)
    front, rear = x[:, :m], x[:, m:]
    told = int(round(spacing / ds))
    # the lags the search and the told delay's correlation read (the latter weighed where
    # the overlap is a fifth of the record or more: speed_from_bogie_delay)
    k_top = min(n - 1, max(k_hi, told if told < int(0.8 * n) else 0))
    c = lagged_products(front, rear, 0, k_top)       # c[k] = Σ front[t] rear[t + k]
    e_front = reductions.cumulative_row_energy(front)
    e_rear = reductions.cumulative_row_energy(rear)
    k = np.arange(k_top + 1)
    energy = e_front[n - k] * (e_rear[n] - e_rear[k])       # over the overlap of the two
    r = np.where(energy > 0, c / np.sqrt(np.maximum(energy, 1e-300)), 0.0)
    best = k_lo + int(np.argmax(r[k_lo:k_hi]))
    lag = float(best)
    if k_lo < best < k_hi - 1:      # the peak between samples
        lag += _peak_offset(r, best)
    return front, rear, best, r, told, spacing / (lag * ds)


AXLE_SPEED_MIN_CORRELATION = 0.9
"""Correlation at the delay found below which :func:`speed_from_axle_delay` gives no verdict
(truth runs: 0.955-1.000)."""


def speed_from_axle_delay(inputs: Inputs, wagon: WagonParameters) -> dict | None:
    """The wagon's speed from its axleboxes: within each bogie the rear wheelset meets the
    rails its front one met an axle spacing (1.78 m) later, so the delay at which their
    vertical accelerations correlate best (every wheel against the one behind it on the same
    rail, as :func:`speed_from_bogie_delay`) gives the speed, whatever the clocks of the two
    bogies' loggers (each bogie's axleboxes on one). Within 0.05 % on 16 truth runs (Cases 1
    and 2, loaded and empty, Class 3 at 10-80 km/h, dipped joints), against up to 0.34 % for
    the bogies' delay. Returns ``factor`` (true speed / told) and ``correlation``; None where
    the record has no axlebox channels, is too short, or their correlation is below
    :data:`AXLE_SPEED_MIN_CORRELATION`."""
    ab = ch.ACC_AXLEBOX_Z
    front = [ab[f] for f, _ in ch.NEST_WHEEL_INDEX]
    rear = [ab[r] for _, r in ch.NEST_WHEEL_INDEX]
    found = _delay_speed(inputs, front, rear, wagon.axle_x[0] - wagon.axle_x[1])
    if found is None:
        return None
    *_, best, r, _, factor = found
    if r[best] < AXLE_SPEED_MIN_CORRELATION:
        return None
    return {"factor": factor, "correlation": float(r[best])}


def no_speed_verdict(found: dict | None) -> str | None:
    """Why :func:`speed_from_bogie_delay`'s result gives no verdict on the speed (None: it
    does): nothing to correlate, a correlation below :data:`SPEED_MIN_CORRELATION`, or one
    bogie's level :data:`SPEED_MAX_LEVEL_RATIO` times the other's."""
    if found is None:
        return "nothing to correlate"
    if found["correlation"] < SPEED_MIN_CORRELATION:
        return (f"best correlation {found['correlation']:.2f}, at least "
                f"{SPEED_MIN_CORRELATION:g} needed")
    if found["level_ratio"] > SPEED_MAX_LEVEL_RATIO:
        return f"one bogie {found['level_ratio']:.2g} times the other's level"
    return None


def _speed_warning(inputs: Inputs, wagon: WagonParameters, alive: list[str],
                   found: dict | None = None) -> list[str]:
    """Warn where the bogies' delay says another speed than the one told
    (:func:`speed_from_bogie_delay`, or its result ``found``): a speed in m/s given as km/h,
    a wrong odometer."""
    if not all(n in alive for n in ch.ACC_SIDEFRAME_Z):
        return []
    found = found if found is not None else speed_from_bogie_delay(inputs, wagon)
    if no_speed_verdict(found) is not None:
        return []
    if math.isnan(found["told_correlation"]) and found["factor"] <= SPEED_FAR_FACTOR:
        # the told speed's delay beyond what the record can show (a short record, a slow
        # speed): nothing to weigh the best delay against, no verdict; unless the bogies meet
        # the same rails more than SPEED_FAR_FACTOR times sooner than the told speed allows
        return []
    told_fits = found["told_correlation"] >= SPEED_TOLD_FRACTION * found["correlation"]
    if abs(found["factor"] - 1.0) <= SPEED_MAX_ERROR or told_fits:
        return []
    f = found["factor"]
    hint = _speed_hint(f)
    if not hint and not 1.0 / SPEED_FAR_FACTOR <= f <= SPEED_FAR_FACTOR:
        hint = " (far more than an odometer's error: a unit or typing error in speed_kmh?)"
    if not hint:
        # the same delay comes of the rear bogie's channels stamped late (or early)
        spacing = wagon.bogie_x[0] - wagon.bogie_x[1]
        shift = spacing / inputs.speed_ms * (1.0 / f - 1.0)
        hint = (f" (a wrong odometer, or the two bogies' channels out of sync: bogie 2's "
                f"{abs(shift):.3f} s {'late' if shift > 0 else 'early'}, a logger per bogie?)")
    return [f"the speed looks wrong: the rear bogie's sideframes meet the front bogie's rails "
            f"where the wagon would run at {f:.3g} times the told speed_kmh "
            f"(~{found['speed_kmh']:.0f} km/h){hint}: every force that depends on the speed "
            "(the delay between wheelsets, the filters' corners) is off"]


SPEED_AXLE_MAX_ERROR = 0.015
"""Error of the told speed against the axles' (:func:`speed_from_axle_delay`, within 0.05 % on
truth runs) beyond which the speed check warns."""


def _speed_hint(f: float) -> str:
    """What a speed factor (true / told) of 3.6 or 1/3.6 says."""
    return (" (a speed in m/s given as km/h?)" if abs(f - 3.6) < 0.36 else
            " (a speed in km/h given as m/s?)" if abs(f - 1 / 3.6) < 0.028 else "")


def _axle_speed_warning(inputs: Inputs, wagon: WagonParameters, bogies: dict | None,
                        axles: dict, delays: list[dict]) -> list[str]:
    """With axleboxes: warn where the axles' delay within each bogie says another speed than
    the one told (an odometer), and where the bogies' delay disagrees with the axles' speed
    (bogie 2's channels late: a logger per bogie), unless the sync check's ``delays``
    (:func:`channel_delays`) name bogie 2's channels already (:func:`_bogie2_named`)."""
    out = []
    f = axles["factor"]
    if abs(f - 1.0) > SPEED_AXLE_MAX_ERROR:
        out.append(f"the speed looks wrong: within each bogie the rear wheelset meets the rails "
                   f"its front one met where the wagon would run at {f:.3g} times the told "
                   f"speed_kmh (~{inputs.speed_ms * 3.6 * f:.0f} km/h; within 0.1 % on a "
                   f"sound record){_speed_hint(f) or ' (a wrong odometer, worn wheels?)'}: "
                   "every force that depends on the speed (the delay between wheelsets, the "
                   "filters' corners) is off; invert --speed-source axles takes it out")
    d = bogie2_shift(inputs, wagon, trust_told=False, bogies=bogies)
    if d is not None and abs(d) > SYNC_BOGIE2_MAX_S and not _bogie2_named(delays):
        out.append(f"the channels are not in sync: bogie 2's sideframes read {abs(d):.3f} s "
                   f"{'late' if d > 0 else 'early'} against bogie 1's (the bogies' delay less "
                   "a bogie spacing at the speed the axles' delay within each bogie gives; "
                   f"within {SYNC_BOGIE2_MAX_S:g} s on a sound record): a logger per bogie? "
                   "Every force that combines the two bogies is off: invert --align measured "
                   "reads them back in step")
    return out


FOLLOW_BAND_HZ = (0.1, 1.0)
"""The band below every load state's bounce frequency (loaded 2.2 Hz, empty 6.1 Hz) where a
car body moves with its sideframes (:func:`_carbody_follows_sideframes`)."""

FOLLOW_MIN_LEVEL_MS2 = 0.04
"""The bogie's sideframe (or car-body) motion in that band, RMS [m/s²], above which the check
judges (a track whose bounce input is this small leaves the two to noise and roll)."""

FOLLOW_MIN_S = 2.0
"""Shortest record the check judges [s] (a dip's passage, about one bounce period)."""

FOLLOW_MAX_MISMATCH = 0.4
"""Largest RMS of (car body − sideframes) in that band over the larger of the two. A gain g on
the car body's channels (or 1/g on the sideframes') leaves |g − 1| / max(g, 1): ×2 or ×½ 50 %,
×1.67 40 %; 168 sound bogie-records (every truth run at hand, clean and with 0.1 m/s² noise,
0.02 m/s² drift or 0.05 m/s² noise + bias) stay within 25 %. At 50 % before, a car body read
×½ or ×2 (a wrong sensitivity on its logger) sat at the limit, and Case 1's ×½ passed. A record
of cross level alone (Case 2) has too little bounce below 1 Hz to be judged at all."""


def _bandpass(x, dt: float, band: tuple[float, float]) -> np.ndarray | None:
    """``x`` (n, k), or a list of its k columns, band-passed to ``band`` [Hz] (zero phase, a
    low-pass then a high-pass); None where the record is too short for the filters (nothing
    to judge)."""
    try:
        return zero_phase_band(x, dt, band)
    except ScenarioError:
        return None


def _carbody_follows_sideframes(inputs: Inputs, alive: list[str]) -> list[str]:
    """Warn where the car body does not move with its sideframes below its bounce frequency.

    There the suspension passes the sideframes' motion on whole: each bogie's mean car-body
    vertical acceleration (over its two nests) equals its sideframes' mean within 7–19 % RMS
    on Case 1 and the Table 1 track, loaded and empty (roll and noise taken out by the mean).
    A sideframe wired inverted, or car-body channels in g beside sideframes in m/s², leave
    90–126 % — faults no rail heights or axleboxes need to be present to see, which the
    methods without track geometry would otherwise take as motion. A cross-level record
    (Case 2) has almost no bounce input (below the level judged)."""
    need = ch.ACC_CARBODY_Z + ch.ACC_SIDEFRAME_Z
    if not all(n in inputs.columns and n in alive for n in need):
        return []
    if inputs.dt * (inputs.n - 1) < FOLLOW_MIN_S:
        return []
    x = _bandpass([inputs.columns[n] for n in need], inputs.dt, FOLLOW_BAND_HZ)
    if x is None:
        return []
    out = []
    for b in range(2):
        cb = 0.5 * (x[:, 2 * b] + x[:, 2 * b + 1])
        sf = 0.5 * (x[:, 4 + 2 * b] + x[:, 5 + 2 * b])
        level = max(float(np.std(cb)), float(np.std(sf)))
        if level < FOLLOW_MIN_LEVEL_MS2:
            continue
        mismatch = float(np.std(cb - sf)) / level
        if mismatch > FOLLOW_MAX_MISMATCH:
            out.append(f"bogie {b + 1}: the car body does not move with its sideframes below "
                       f"its bounce frequency ({FOLLOW_BAND_HZ[0]:g}–{FOLLOW_BAND_HZ[1]:g} Hz: "
                       f"{100 * mismatch:.0f} % apart, RMS; within 20 % on a sound record): a "
                       f"channel of {need[2 * b][:-1]}*, {need[4 + 2 * b][:-1]}* inverted, "
                       "mis-scaled, in other units (g) or out of sync?")
    return out


SIDEFRAME_GAIN_MAX_RATIO = 1.25
"""Largest ratio of a rear sideframe's vertical RMS (2–40 Hz) to the front one's on the same
side, where both met the same rail, before the gain check warns (truth runs: 0.97–1.07 on
Cases 1 and 2, FRA classes 3–5 at 10–80 km/h, loaded and empty, noise, a flexible track)."""

SIDEFRAME_GAIN_MIN_CORRELATION = 0.7
"""Correlation of the two sideframes of a side at the bogies' delay below which that side gives
no verdict (truth runs: 0.68–0.99)."""


def _sideframe_gain_warning(inputs: Inputs, found: dict | None, alive: list[str]) -> list[str]:
    """Warn where a sideframe vertical channel's gain is off: the rear bogie's sideframe meets
    the rail its front one met a bogie spacing earlier, so in the rails' band the two read the
    same motion at the delay of :func:`speed_from_bogie_delay`, at the same level. A gain error
    in one of them (×2, or one channel in g) shows as their ratio, with or without axleboxes
    or rails (a ×2 on one sideframe took `kalman`'s Case 1 wheel unloading 18 % off, silently).
    Which of the two it is: the one whose car-body corner below the bounce disagrees with it
    where the other agrees (:func:`_corner_gains`); else both are named."""
    if no_speed_verdict(found) is not None or "side_ratio" not in found:
        return []
    out = []
    corners = None
    for side, (ratio, corr) in enumerate(zip(found["side_ratio"], found["side_correlation"])):
        if corr < SIDEFRAME_GAIN_MIN_CORRELATION or (
                1.0 / SIDEFRAME_GAIN_MAX_RATIO <= ratio <= SIDEFRAME_GAIN_MAX_RATIO):
            continue
        if corners is None:     # only for a side that is off (a band-pass of 8 columns)
            corners = _corner_gains(inputs, alive) or ()
        front, rear = ch.ACC_SIDEFRAME_Z[side], ch.ACC_SIDEFRAME_Z[2 + side]
        which = f"{front!r} or {rear!r}"
        if corners:
            # the other side's corners as the reference: the suspect reads the car body's
            # motion off by about the ratio, the other one about right
            ref = float(np.median([corners[k] for k in range(4) if k % 2 != side]))
            off = [abs(math.log(max(corners[k], 1e-9) / ref)) if corners[k] > 0 else math.inf
                   for k in (side, 2 + side)]
            if min(off) < 0.5 * abs(math.log(ratio)) < max(off):
                which = repr(rear if off[1] > off[0] else front)
        out.append(f"a sideframe channel's gain looks off: {rear!r} reads {ratio:.2f} times "
                   f"{front!r} where the two met the same rail (2–40 Hz, correlation "
                   f"{corr:.2f}; within {1 / SIDEFRAME_GAIN_MAX_RATIO:.2f}–"
                   f"{SIDEFRAME_GAIN_MAX_RATIO:g} on a sound record): {which} mis-scaled "
                   "(a wrong sensitivity, or in g among m/s²)? Every force from it is off")
    return out


def _corner_gains(inputs: Inputs, alive: list[str]) -> list[float] | None:
    """Each car-body corner's vertical acceleration regressed on its sideframe's below the
    bounce (:data:`FOLLOW_BAND_HZ`: the car body follows its sideframes there; about 1 on Case
    1 and the FRA tracks, 0.7–1.1); None where the record has too little motion there."""
    need = ch.ACC_CARBODY_Z + ch.ACC_SIDEFRAME_Z
    if not all(n in alive for n in need) or inputs.dt * (inputs.n - 1) < FOLLOW_MIN_S:
        return None
    rows = min(inputs.n, int(SYNC_CHECK_S / inputs.dt))
    x = _bandpass([inputs.columns[n][:rows] for n in need], inputs.dt, FOLLOW_BAND_HZ)
    if x is None or float(np.min(np.std(x[:, 4:], axis=0))) < FOLLOW_MIN_LEVEL_MS2:
        return None
    return [float(np.dot(x[:, k], x[:, 4 + k]) / np.dot(x[:, 4 + k], x[:, 4 + k]))
            for k in range(4)]


SYNC_MAX_LAG_S = 0.5
"""Largest delay [s] between two groups of channels the sync check searches (a half period of
the band's top, 1 Hz, for the car body against its sideframes)."""

SYNC_AXLEBOX_BAND_HZ = (2.0, 40.0)
"""Band [Hz] in which a sideframe moves with the mean of its two axleboxes (a near-rigid
primary: the wheelset–sideframe modes lie near 100 Hz)."""

SYNC_AXLEBOX_MAX_S = 0.01
"""Delay [s] between a sideframe and its axleboxes above which the sync check warns (truth
runs, loaded and empty, Cases 1 and 2, FRA classes 3–5 at 10–80 km/h: −3.8 … +0.4 ms)."""

SYNC_CARBODY_MAX_S = 0.08
"""Delay [s] between a bogie's car-body channels and its sideframes' in
:data:`FOLLOW_BAND_HZ` above which the sync check warns: the suspension's own phase below its
bounce (the same truth runs: bounce −1 … +17 ms, lateral −27 … +29 ms; a car body bouncing at
2 Hz, 20 % damped, driven through its spring alone, which lags more than one whose damper acts
beside the spring: 58 ms at 80 km/h, the test fixture ``fra_run``)."""

SYNC_MIN_CORRELATION = {"car body vertical": 0.9, "car body lateral": 0.8, "axleboxes": 0.7,
                        "car body ends": 0.9}
"""Correlation at the delay found below which that pair gives no verdict (truth runs with
motion in the band: the car body vertical 0.98–1.00, lateral 0.82–0.99, Case 2's bounce too
small; a sideframe and its axleboxes 0.81–1.00: the wedges kick the sideframe alone)."""

SYNC_MIN_LEVEL_MS2 = {"car body vertical": 0.01, "car body lateral": 0.01, "axleboxes": 0.003,
                      "car body ends": 0.01}
"""RMS [m/s²] in the band that both signals of a pair need for a verdict (the correlation
bound keeps noise out; the sideframes and axleboxes of the Class 3 track at 10 km/h move by
0.010–0.012 m/s² in theirs)."""

SYNC_ENDS_BAND_HZ = (0.5, 5.0)
"""Band [Hz] in which the car body rolls as one body at both ends (its first torsion lies above
8 Hz): the roll over bogie 1 (left − right vertical) against that over bogie 2."""

SYNC_ENDS_MAX_S = 0.01
"""Delay [s] between the car body's roll at its two ends above which the sync check warns (a
logger per bogie; truth runs with roll: 0.0 ms, correlation 1.00)."""

SYNC_BOGIES_MAX_S = 0.025
"""Largest difference [s] between the two bogies' delays of the car body's vertical channels to
their sideframes' (:data:`FOLLOW_BAND_HZ`): the same suspension at both ends (truth runs: within
6.4 ms, 1.0-17.0 ms each). A car body's end out of sync with the other shows here where the
record has no roll (Case 1's symmetric dip)."""

SYNC_CHECK_S = 300.0
"""The sync check reads at most the record's first this many seconds."""


LAG_BLOCK_ROWS = 1 << 14
"""Smallest FFT length [rows] of :func:`lagged_products`' blocks: one FFT of a whole 300 s
record at 1 kHz (2^20 points) runs out of the processor's caches, blocks of 2^14 do not."""


def lagged_products(a: np.ndarray, b: np.ndarray, k_lo: int, k_hi: int) -> np.ndarray:
    """c[j] = Σ_t a[t]·b[t + k_lo + j] for j = 0 … k_hi − k_lo (b zero beyond its ends), summed
    over the columns of ``a`` and ``b`` ((n,) or (n, m), the same shape): the lags a search
    needs, not all 2n of them. Overlap-save blocks of ``a``, each against the stretch of ``b``
    its lags reach, with FFTs of at least :data:`LAG_BLOCK_ROWS` (the same numbers as one FFT
    of the whole, to rounding: within 1e-15 of the largest; ±0.5 s of lags on 300 s of 1 kHz
    in a tenth of the time)."""
    a = a.reshape(a.shape[0], -1)
    b = b.reshape(b.shape[0], -1)
    if a.shape[1] <= 2:
        return _lagged_products_by_column(a, b, k_lo, k_hi)
    return _lagged_products_blocks(a, b, k_lo, k_hi)


def _lagged_products_blocks(a: np.ndarray, b: np.ndarray, k_lo: int, k_hi: int) -> np.ndarray:
    """:func:`lagged_products` of (n, m) arrays, the columns' transforms in one call each."""
    n, span, size, rows = _lag_blocks(a.shape[0], k_lo, k_hi)
    out = np.zeros(span + 1)
    stretch = np.zeros((rows + span, b.shape[1]))
    for s in range(0, n, rows):
        block = a[s:s + rows]
        lo, hi = s + k_lo, s + k_lo + rows + span        # b's rows these lags reach
        stretch[:] = 0.0
        stretch[max(0, -lo):min(rows + span, n - lo)] = b[max(0, lo):min(hi, n)]
        c = np.fft.irfft((np.conj(np.fft.rfft(block, size, axis=0))
                          * np.fft.rfft(stretch, size, axis=0)).sum(axis=1), size)
        out += c[:span + 1]
    return out


def _lag_blocks(n: int, k_lo: int, k_hi: int) -> tuple[int, int, int, int]:
    """(n, span, FFT size, a's rows per block) of :func:`lagged_products`' blocks."""
    span = k_hi - k_lo
    size = max(LAG_BLOCK_ROWS, 1 << int(np.ceil(np.log2(2 * (span + 1)))))
    rows = min(n, size - span)               # a's rows per block
    size = 1 << int(np.ceil(np.log2(rows + span)))
    return n, span, size, rows


def _lagged_products_by_column(a: np.ndarray, b: np.ndarray, k_lo: int,
                               k_hi: int) -> np.ndarray:
    """:func:`lagged_products` of (n, 1) or (n, 2) arrays, the same numbers: each column's
    transforms one-dimensional (numpy's transform of a column of a 2-D array is the same as of
    the column alone, at two thirds of the time), the two columns' products added as the sum
    over them adds them."""
    n, span, size, rows = _lag_blocks(a.shape[0], k_lo, k_hi)
    out = np.zeros(span + 1)
    stretch = np.zeros(rows + span)
    for s in range(0, n, rows):
        lo, hi = s + k_lo, s + k_lo + rows + span        # b's rows these lags reach
        spectrum = None
        for j in range(a.shape[1]):
            stretch[:] = 0.0
            stretch[max(0, -lo):min(rows + span, n - lo)] = b[max(0, lo):min(hi, n), j]
            p = np.conj(np.fft.rfft(a[s:s + rows, j], size)) * np.fft.rfft(stretch, size)
            spectrum = p if spectrum is None else spectrum + p
        out += np.fft.irfft(spectrum, size)[:span + 1]
    return out


def delay_between(a: np.ndarray, b: np.ndarray, dt: float,
                  max_lag_s: float = SYNC_MAX_LAG_S) -> tuple[float, float]:
    """Delay [s] of ``b`` behind ``a`` (``b(t) ≈ a(t − delay)``) at their best normalised
    correlation within ±``max_lag_s`` (a parabola through the peak's three samples), and that
    correlation. Both zero-mean, the same length."""
    n = a.size
    k_max = min(int(max_lag_s / dt), n - 2)
    lags = np.arange(-k_max, k_max + 1)
    norm = math.sqrt(float(np.sum(a * a)) * float(np.sum(b * b)))
    r = (lagged_products(a, b, -k_max, k_max) / norm if norm > 0 else np.zeros(lags.size))
    i = int(np.argmax(r))
    lag = float(lags[i])
    if 0 < i < r.size - 1:
        lag += _peak_offset(r, i)
    return lag * dt, float(r[i])


def channel_delays(inputs: Inputs, alive: list[str]) -> list[dict]:
    """The delays between groups of channels that physics says move together: each sideframe
    and the mean of its two axleboxes (:data:`SYNC_AXLEBOX_BAND_HZ`), each bogie's car body
    and its sideframes below the bounce (:data:`FOLLOW_BAND_HZ`: the mean of its two vertical
    channels against its sideframes' mean, and its lateral channel against theirs), and the
    car body's roll over its two bogies (:data:`SYNC_ENDS_BAND_HZ`). One row
    per pair with a verdict: ``early`` and ``late`` (the channel groups), ``delay_s`` (how
    much ``late`` lags ``early``), ``correlation``, ``limit_s``."""
    dt = inputs.dt
    rows = min(inputs.n, int(SYNC_CHECK_S / dt))
    if dt * (rows - 1) < FOLLOW_MIN_S:
        return []
    col = {n: inputs.columns[n][:rows] for n in alive if n in inputs.columns}
    pairs = []        # (a, b, band, direction, early name, late name, limit, kind)
    for k, (front, rear) in enumerate(ch.NEST_WHEEL_INDEX):
        sf, ab = ch.ACC_SIDEFRAME_Z[k], (ch.ACC_AXLEBOX_Z[front], ch.ACC_AXLEBOX_Z[rear])
        if all(n in col for n in (sf, *ab)):
            pairs.append((col[sf], 0.5 * (col[ab[0]] + col[ab[1]]), SYNC_AXLEBOX_BAND_HZ,
                          "vertical", sf, f"{ab[0]}, {ab[1]}", SYNC_AXLEBOX_MAX_S,
                          "axleboxes"))
    for b in range(2):
        sf, cb = ch.ACC_SIDEFRAME_Z[2 * b:2 * b + 2], ch.ACC_CARBODY_Z[2 * b:2 * b + 2]
        if all(n in col for n in (*sf, *cb)):
            pairs.append((0.5 * (col[sf[0]] + col[sf[1]]), 0.5 * (col[cb[0]] + col[cb[1]]),
                          FOLLOW_BAND_HZ, "vertical", f"{sf[0]}, {sf[1]}",
                          f"{cb[0]}, {cb[1]}", SYNC_CARBODY_MAX_S, "car body vertical"))
        sy, cy = ch.ACC_SIDEFRAME_Y[2 * b:2 * b + 2], ch.ACC_CARBODY_Y[b]
        if all(n in col for n in (*sy, cy)):
            pairs.append((0.5 * (col[sy[0]] + col[sy[1]]), col[cy], FOLLOW_BAND_HZ, "lateral",
                          f"{sy[0]}, {sy[1]}", cy, SYNC_CARBODY_MAX_S, "car body lateral"))
    cz = ch.ACC_CARBODY_Z
    if all(n in col for n in cz):
        pairs.append((col[cz[0]] - col[cz[1]], col[cz[2]] - col[cz[3]], SYNC_ENDS_BAND_HZ,
                      "vertical", f"{cz[0]}, {cz[1]}", f"{cz[2]}, {cz[3]}", SYNC_ENDS_MAX_S,
                      "car body ends"))
    # the pairs of one band filtered together, every column on its own (the same numbers as
    # pair by pair, in one pass of the filter), centred with numpy's numbers
    centred: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for band in dict.fromkeys(p[2] for p in pairs):
        group = [j for j, p in enumerate(pairs) if p[2] == band]
        x = _bandpass([c for j in group for c in pairs[j][:2]], dt, band)
        if x is None:
            continue
        for i, j in enumerate(group):
            centred[j] = reductions.centred_std(x[:, 2 * i:2 * i + 2])   # as on a copy
    out = []
    for j, (a, b, band, direction, early, late, limit, kind) in enumerate(pairs):
        if j not in centred:
            continue
        x, std = centred[j]
        if float(np.min(std)) < SYNC_MIN_LEVEL_MS2[kind]:
            continue
        delay, corr = delay_between(x[:, 0], x[:, 1], dt)
        if corr < SYNC_MIN_CORRELATION[kind]:
            continue
        out.append({"early": early, "late": late, "delay_s": delay, "correlation": corr,
                    "limit_s": limit, "direction": direction})
    return out


def _pairs_of(found: list[dict], first: str, second: str) -> list[dict]:
    """The pairs of ``found`` (:func:`channel_delays`) between the group named ``first…`` and
    the group named ``second…``."""
    return [r for r in found if r["early"].startswith(first) and r["late"].startswith(second)]


def _group_delay(rows: list[dict]) -> float | None:
    """How late [s] a group reads over its judged pairs ``rows`` (their median: one pair beyond
    the limit and one within it are both the same shift, each with its own phase) where any
    pair is beyond its limit; None where every one is within."""
    if not any(abs(r["delay_s"]) > r["limit_s"] for r in rows):
        return None
    return float(np.median([r["delay_s"] for r in rows]))


ENDS = ("acc_carbody_z_b1", "acc_carbody_z_b2")
"""The car body's roll over bogie 1 and over bogie 2 (the names of the two groups)."""


def _bogies_apart(found: list[dict]) -> float | None:
    """How much later [s] bogie 2's car body lags its sideframes than bogie 1's does
    (:func:`_vertical_bogie_delays`) where beyond :data:`SYNC_BOGIES_MAX_S`; else None."""
    both = _vertical_bogie_delays(found)
    if both is None or abs(both[1] - both[0]) <= SYNC_BOGIES_MAX_S:
        return None
    return float(both[1] - both[0])


def _carbody_end2_named(found: list[dict]) -> bool:
    """Whether the sync warnings of the pairs ``found`` name the car body's bogie-2 end: its
    roll out of step with bogie 1's, or its vertical channels beyond their limit against their
    sideframes."""
    return _group_delay(_pairs_of(found, *ENDS)) is not None or any(
        abs(r["delay_s"]) > r["limit_s"]
        for r in _pairs_of(found, "acc_sideframe_", "acc_carbody_z_b2"))


def _bogie2_named(found: list[dict]) -> bool:
    """Whether the sync check's pairs ``found`` already name bogie 2's end of the car body
    (:func:`_carbody_end2_named`, or its lag to its sideframes apart from bogie 1's)."""
    return _carbody_end2_named(found) or _bogies_apart(found) is not None


def _sync_warning(inputs: Inputs, alive: list[str], found: list[dict] | None = None
                  ) -> list[str]:
    """Warn where two groups of channels that move together are shifted in time: loggers (or a
    logger's channels) not synchronised. A delay of 0.1 s between the car body and its
    sideframes took the truth's Case 2 WR peaks from 1.5 to 5.2 %, between the sideframes and
    the car body and axleboxes to 9.3 % (``kalman`` without axleboxes), without a word. One
    warning per kind of pair (car body and sideframes, sideframes and axleboxes) that has a
    pair beyond its limit, with the median delay over the pairs of that kind judged
    (``found``: :func:`channel_delays` of the inputs, if done)."""
    out = []
    found = channel_delays(inputs, alive) if found is None else found
    for kind, (first, second) in SYNC_KINDS.items():
        judged = _pairs_of(found, first, second)
        d = _group_delay(judged)
        if d is None:
            continue
        rows = [r for r in judged if abs(r["delay_s"]) > r["limit_s"]]
        late, early = (second, first) if d > 0 else (first, second)
        pairs = "; ".join(f"{r['late']} against {r['early']} {r['delay_s']:+.3f} s "
                          f"(correlation {r['correlation']:.2f})" for r in rows[:2])
        more = f"; {len(rows) - 2} more" if len(rows) > 2 else ""
        out.append(f"the channels are not in sync: the {late}* channels lag the {early}* "
                   f"ones by {abs(d):.3f} s ({kind}: {pairs}{more}; within "
                   f"{rows[0]['limit_s']:g} s on a sound record): loggers not synchronised? "
                   "Every force that combines them is off: invert --align measured reads "
                   "the late channels back in step (or a copy of the shipped "
                   f"layout_paper.toml with delay_s = {abs(d):.3f} for those accelerometers, "
                   "and invert --layout it)")
    out += _bogies_sync_warning(found)
    return out


def _vertical_bogie_delays(found: list[dict]) -> tuple[float, float] | None:
    """Each bogie's delay [s] of its car body's vertical channels to its sideframes' (both
    judged), else None."""
    d = {_bogie_of(r["early"]): r["delay_s"] for r in found
         if r["direction"] == "vertical" and r["early"].startswith("acc_sideframe_z")
         and r["late"].startswith("acc_carbody_")}
    return (d[0], d[1]) if 0 in d and 1 in d else None


def _bogies_sync_warning(found: list[dict]) -> list[str]:
    """Warn where the two bogies' car bodies lag their sideframes by delays more than
    :data:`SYNC_BOGIES_MAX_S` apart (:func:`_bogies_apart`), unless a sync warning names the
    car body's bogie-2 end already (:func:`_carbody_end2_named`)."""
    if _bogies_apart(found) is None or _carbody_end2_named(found):
        return []
    d1, d2 = _vertical_bogie_delays(found)
    return [f"the channels are not in sync: over bogie 2 the car body's vertical channels lag "
            f"their sideframes by {d2:+.3f} s, over bogie 1 by {d1:+.3f} s (within "
            f"{SYNC_BOGIES_MAX_S:g} s of each other on a sound record: the same suspension): "
            f"the car body's bogie-2 end {abs(d2 - d1):.3f} s "
            f"{'late' if d2 > d1 else 'early'} (a logger per car-body end?), or bogie 2's "
            f"sideframes as much {'early' if d2 > d1 else 'late'}. Every force that combines "
            "them is off: invert --align measured, or a layout's delay_s for the late ones"]


SYNC_KINDS = {"car body against sideframes": ("acc_sideframe_", "acc_carbody_"),
              "axleboxes against sideframes": ("acc_sideframe_", "acc_axlebox_"),
              "the car body's roll over bogie 2 against bogie 1 (a logger per bogie?)": ENDS}
"""The kinds of pair :func:`_sync_warning` reports on, by the names of the two groups."""


ALIGN_MODES = ("none", "measured")
"""What the inverse does with the channels' clocks: "none", take each reading at its stamped time
(the sync check warns of a delay beyond its limit); "measured", read each group of channels the
sync check finds late beyond its limit at its stamped time plus the delay it measures
(:func:`measure_alignment`)."""

ALIGN_ROUNDS = 6
"""Most corrections :func:`measure_alignment` makes, one kind at a time (the car body's two
ends, the two bogies' car bodies, bogie 2 against the axles' speed, the car body against the
sideframes, the axleboxes against the sideframes), each measured again on the channels
shifted by the ones before."""


def _bogie_of(name: str) -> int | None:
    """The bogie (0, 1) an acceleration channel is mounted over (None: the axleboxes' wheelset
    decides, see :data:`BOGIE2_CHANNELS`)."""
    for b, tag in enumerate(("_b1", "_b2")):
        if tag in name:
            return b
    return None


BOGIE2_CORNERS = ch.ACC_CARBODY_Z[2:] + ch.ACC_CARBODY_Y[1:]
"""The car body's channels over bogie 2: its corners and its lateral channel."""

BOGIE2_SIDEFRAMES = (ch.ACC_SIDEFRAME_Z[2:] + ch.ACC_SIDEFRAME_Y[2:]
                     + tuple(ch.ACC_AXLEBOX_Z[w] for k in (2, 3) for w in ch.NEST_WHEEL_INDEX[k]))
"""Bogie 2's sideframes and its wheelsets' axleboxes."""

BOGIE2_CHANNELS = BOGIE2_CORNERS + BOGIE2_SIDEFRAMES
"""The channels a logger per bogie records at bogie 2."""


def bogie2_shift(inputs: Inputs, wagon: WagonParameters, trust_told: bool = True,
                 bogies: dict | None = None) -> float | None:
    """How late [s] bogie 2's sideframes read against bogie 1's: the bogies' delay
    (:func:`speed_from_bogie_delay`, or its result ``bogies``) less a bogie spacing at the
    speed the axles' delay within each bogie gives (:func:`speed_from_axle_delay`: whatever
    the bogies' clocks), else at the told speed (``trust_told``). None where neither gives a
    verdict."""
    bogies = bogies if bogies is not None else speed_from_bogie_delay(inputs, wagon)
    if no_speed_verdict(bogies) is not None:
        return None
    axles = speed_from_axle_delay(inputs, wagon)
    if axles is None and not trust_told:
        return None
    ref = axles["factor"] if axles is not None else 1.0
    spacing = wagon.bogie_x[0] - wagon.bogie_x[1]
    return spacing / inputs.speed_ms * (1.0 / bogies["factor"] - 1.0 / ref)


SYNC_BOGIE2_MAX_S = 0.01
"""Shift [s] of bogie 2's sideframes against bogie 1's (:func:`bogie2_shift` at the axles'
speed) beyond which :func:`measure_alignment` reads bogie 2 late (the bogies' delay less a
spacing at the axles' speed: within 2.4 ms on 17 truth runs)."""


def _bogie2_sideframes_late(inputs: Inputs, wagon: WagonParameters | None, trust_told: bool,
                            d: float, found: list[dict]) -> bool:
    """Whether bogie 2's sideframes are ``d`` [s] late (with its car-body corners: a logger per
    bogie) rather than in time (the corners alone late: a logger per car-body end): the
    sideframes' own shift (:func:`bogie2_shift`) nearer ``d`` than zero. Where it gives no
    verdict: bogie 2's car body against its sideframes (``found``), in sync for a logger per
    bogie, within the suspension's phase (±0.03 s)."""
    if wagon is not None:
        shift = bogie2_shift(inputs, wagon, trust_told)
        if shift is not None:
            return abs(shift - d) < abs(shift)
    bogie2 = [r["delay_s"] for r in found if r["early"].startswith("acc_sideframe_")
              and r["late"].startswith("acc_carbody_") and _bogie_of(r["early"]) == 1]
    return bool(bogie2) and abs(float(np.median(bogie2))) < 0.5 * abs(d)


def _alignment_step(inputs: Inputs, wagon: WagonParameters | None, trust_told: bool,
                    found: list[dict], present: set[str]) -> dict[str, float]:
    """One correction from the sync check's pairs (:func:`channel_delays`) on ``inputs``: the
    delay [s] to add to each channel of the group found late, or {} where every kind is within
    its limit. In this order: the car body's two ends (exact: a rigid body below its torsion),
    the two bogies' car-body delays to their sideframes (a record without roll), bogie 2
    against the axles' speed (:func:`bogie2_shift`), the car body against the sideframes
    (within the suspension's own phase, ±0.03 s), the axleboxes against the sideframes."""
    def group(names, d):
        return {n: d for n in names if n in present}

    ends = _pairs_of(found, *ENDS)
    d = _group_delay(ends)
    if d is not None:
        late = _bogie2_sideframes_late(inputs, wagon, trust_told, d, found)
        return group(BOGIE2_CHANNELS if late else BOGIE2_CORNERS, d)
    d = _bogies_apart(found)
    if d is not None:
        # the car body's bogie-2 end d late, or bogie 2's sideframes d early: the car body's
        # ends in sync with each other (its roll) say the sideframes, as does the bogies'
        # delay where the told speed is trusted
        if ends or _bogie2_sideframes_late(inputs, wagon, trust_told, -d, []):
            return group(BOGIE2_SIDEFRAMES, -d)
        return group(BOGIE2_CORNERS, d)
    if wagon is not None:
        # a logger per bogie on a record without roll: the bogies' delay against the axles'
        # speed (not the told one, which an odometer's error would move alike)
        d = bogie2_shift(inputs, wagon, trust_told=False)
        if d is not None and abs(d) > SYNC_BOGIE2_MAX_S:
            return group(BOGIE2_CHANNELS, d)
    for (first, second), family in ((SYNC_KINDS["car body against sideframes"],
                                     ch.ACC_CARBODY_Z + ch.ACC_CARBODY_Y),
                                    (SYNC_KINDS["axleboxes against sideframes"],
                                     ch.ACC_AXLEBOX_Z)):
        # one logger for the group: its delay as the warning gives it
        d = _group_delay(_pairs_of(found, first, second))
        if d is not None:
            return group(family, d)
    return {}


def alive_channels(inputs: Inputs) -> list[str]:
    """The acceleration channels the checks judge: those that move (RMS above the dead level)."""
    return [n for n in _acc_columns(inputs) if float(np.std(inputs.columns[n])) > DEAD_STD_MS2]


def measure_alignment(inputs: Inputs, wagon: WagonParameters | None = None,
                      trust_told: bool = True) -> dict[str, float]:
    """The delay [s] of each channel the sync check (:func:`channel_delays`) finds late beyond
    its limit: the reading stamped t is the motion at t − delay, so it is read at t + delay
    (:func:`aligned`). Empty where the channels are in sync (or no pair gives a verdict). The car
    body's delay to its sideframes is measured within the suspension's own phase below its
    bounce (±0.03 s on truth runs); its two ends', a sideframe's to its axleboxes', within
    0.004 s. With the nominal ``wagon``, the bogies' delay against the axles' speed (or the
    told one, if ``trust_told``) tells whether bogie 2's sideframes are late with its end of
    the car body (:func:`_bogie2_sideframes_late`), and, with axleboxes, finds a logger per
    bogie on a record without roll (:func:`bogie2_shift`)."""
    rows = min(inputs.n, int((SYNC_CHECK_S + SYNC_MAX_LAG_S) / inputs.dt))
    if rows < inputs.n:       # what the sync check reads
        inputs = dataclasses.replace(inputs, time=inputs.time[:rows], columns=MappingProxyType(
            {n: v[:rows] for n, v in inputs.columns.items()}),
            speed_series_ms=(None if inputs.speed_series_ms is None
                             else inputs.speed_series_ms[:rows]))
    alive = alive_channels(inputs)
    present = set(alive)
    total: dict[str, float] = {}
    for _ in range(ALIGN_ROUNDS):
        now = aligned(inputs, total)
        step = _alignment_step(now, wagon, trust_told, channel_delays(now, alive), present)
        if not step:
            break
        for n, d in step.items():
            total[n] = total.get(n, 0.0) + d
    return {n: float(d) for n, d in total.items() if abs(d) > 1e-6}


def check_alignment(delays: Any, key: str) -> dict[str, float]:
    """``delays`` (channel -> delay [s]) as given under the metadata ``key``, checked: acceleration
    channel names, finite numbers within ±:data:`SYNC_MAX_LAG_S` (a logger's offset, as the sync
    check measures it)."""
    if not isinstance(delays, Mapping):
        raise SignalError(f"metadata {key} = {delays!r}: must be a mapping of channel to delay [s]")
    out = {}
    for n, d in delays.items():
        if n not in ch.ACCELERATIONS:
            raise SignalError(f"metadata {key}: {n!r} is not an acceleration channel")
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not math.isfinite(d) \
                or abs(d) > SYNC_MAX_LAG_S:
            raise SignalError(f"metadata {key}[{n!r}] = {d!r}: must be a number of seconds "
                              f"within ±{SYNC_MAX_LAG_S:g}")
        out[n] = float(d)
    return out


def aligned(inputs: Inputs, delays: Mapping[str, float]) -> Inputs:
    """``inputs`` with each channel of ``delays`` read at t + delay [s]
    (:func:`scenarios.delay.read_late`: a windowed-sinc interpolator between samples; the
    record's last value held beyond its end, its first before its start); the others as they
    are (not copied)."""
    moved = {n: read_late(inputs.columns[n], d / inputs.dt)
             for n, d in delays.items() if d and n in inputs.columns}
    if not moved:
        return inputs
    return dataclasses.replace(inputs, columns=MappingProxyType({**inputs.columns, **moved}))


def _check_wiring(inputs: Inputs, alive: list[str]) -> list[str]:
    """Refuse an inverted or two swapped vertical channels where the rigid-body redundancy of
    the car body and of each sideframe with its axleboxes shows it; warn of a channel whose
    gain is off (:func:`scenarios.wiring.find_scaling`: the same redundancy, a warning since a
    gain error, unlike a sign, has no exact undoing to check)."""
    relations = [wiring.Relation("the car body", ch.ACC_CARBODY_Z, wiring.rectangle_design()),
                 *_sideframe_relations()]
    given = {n: inputs.columns[n] for n in alive if n in inputs.columns}
    found = wiring.find_fault(given, relations, inputs.dt)
    if found is not None:
        raise SignalError(found.describe())
    scaled = wiring.find_scaling(given, relations, inputs.dt)
    return [] if scaled is None else [scaled.describe()]


def _sideframe_relations() -> list[wiring.Relation]:
    """Each sideframe with its two axleboxes: one rigid motion (:mod:`scenarios.wiring`)."""
    return [wiring.Relation(f"sideframe {ch.BOGIE_SIDES[k]} and its axleboxes",
                            (ch.ACC_SIDEFRAME_Z[k], ch.ACC_AXLEBOX_Z[front],
                             ch.ACC_AXLEBOX_Z[rear]), wiring.sideframe_axlebox_design())
            for k, (front, rear) in enumerate(ch.NEST_WHEEL_INDEX)]


def unread_wiring_warning(inputs: Inputs, read: Iterable[str], method: str) -> list[str]:
    """Warn of a wiring fault the axleboxes show in a record whose method does not read them.

    ``inputs`` holds the sideframes' and the axleboxes' vertical channels; ``read``: the
    channels the method reads. Each sideframe with its two axleboxes is one rigid motion below
    :data:`scenarios.wiring.BAND_HZ` (:func:`_check_wiring`), so a swap or an inversion among
    them shows there: bogie 1's sideframes labelled bogie 2's gave ``full2d`` 12.5 % and
    ``rigidbody`` 3.1 % of Q0 off, in silence. A warning, not a refusal: the fault may lie in
    an axlebox channel, which leaves this method's forces as they are."""
    read = set(read)
    alive = alive_channels(inputs)
    found = wiring.find_fault({n: inputs.columns[n] for n in alive}, _sideframe_relations(),
                              inputs.dt)
    if found is None:
        return []
    named = {c for cand in found.candidates for c in cand}
    if named <= read:
        what = (f"the axlebox channels, which {method} does not read, show a wiring fault in "
                "channels it reads (its forces are wrong)")
    elif named.isdisjoint(read):
        what = (f"a wiring fault in the axlebox channels, which {method} does not read (its "
                "forces are unaffected)")
    else:
        what = (f"the axlebox channels, which {method} does not read, show a wiring fault in "
                "them or in channels it reads (if the latter, its forces are wrong)")
    return [f"{what}: {found.describe()}"]


def runs_at(x: np.ndarray, level: float) -> int:
    """Number of separate runs (≥ 2 samples) of ``x`` at exactly ``level``."""
    at = np.concatenate([[False], x == level, [False]])
    starts = np.flatnonzero(at[1:-1] & ~at[:-2])
    ends = np.flatnonzero(at[1:-1] & ~at[2:])
    return int(np.count_nonzero(ends - starts >= 1))


def column_summary(x: np.ndarray) -> tuple[float, float, int]:
    """A channel's mean, standard deviation and the largest number of separate runs (≥ 2
    samples) at its top or its bottom value (a clipped channel's plateaus), in two passes
    over it, not one per figure (the numbers of ``np.mean``, ``np.std`` and :func:`runs_at`,
    to the summation's rounding)."""
    mean, std, top, bottom = _summary(np.ascontiguousarray(x, dtype=float))
    return float(mean), float(std), int(max(top, bottom))


@njit(cache=True)
def _summary(x):
    """(mean, std, runs at the top, runs at the bottom) of ``x`` (n ≥ 1,)."""
    n = x.shape[0]
    total, hi, lo = 0.0, x[0], x[0]
    for v in x:
        total += v
        hi = max(hi, v)
        lo = min(lo, v)
    mean = total / n
    sq = 0.0
    top = bottom = 0
    for t in range(n):
        d = x[t] - mean
        sq += d * d
        if t > 0:       # a run counted at its second sample
            top += x[t] == hi and x[t - 1] == hi and (t < 2 or x[t - 2] != hi)
            bottom += x[t] == lo and x[t - 1] == lo and (t < 2 or x[t - 2] != lo)
    return mean, math.sqrt(sq / n), top, bottom


def _rail_acceleration(z: np.ndarray, dt: float) -> np.ndarray:
    return np.gradient(np.gradient(z, dt, axis=0), dt, axis=0)


def _band(x: np.ndarray, dt: float) -> np.ndarray:
    nyq = 0.5 / dt
    cut = min(UNIT_CHECK_BAND_HZ, 0.4 * nyq)
    # scipy's sosfiltfilt(butter(4, cut), padtype="even"), the sections designed once
    y = zero_phase(x, dt, cut, order=4)
    return y - y.mean(axis=0)


def _correlation(a: np.ndarray, b: np.ndarray) -> float:
    """Correlation coefficient of two zero-mean series (0 if either is constant)."""
    d = float(np.sqrt(np.sum(a * a) * np.sum(b * b)))
    return float(np.sum(a * b)) / d if d > 0 else 0.0


LATERAL_PAIR_BAND_HZ = (0.5, UNIT_CHECK_BAND_HZ)
"""Band [Hz] of the lateral sideframe pair's check: above a sensor drift's (0.05 Hz), whose few
independent waves over a short record correlate at random (Case 1, whose sideframes do not
move sideways, with a 0.02 m/s² drift: −0.69 over 0–20 Hz, a false refusal before)."""

LATERAL_PAIR_MIN_MS2 = 0.03
"""RMS [m/s²] in that band both sideframes need for the check to judge: above what sensor
noise leaves there (0.1 m/s² white noise at 1 kHz: 0.017; the truth runs with lateral motion
0.07 at 10 km/h, 0.2–0.4 from 30 km/h)."""


def _check_lateral_sideframes(inputs: Inputs, alive: list[str]) -> None:
    """Refuse a bogie whose two sideframes' lateral accelerations correlate below
    :data:`MIN_RAIL_CORRELATION` in :data:`LATERAL_PAIR_BAND_HZ`, where both move by
    :data:`LATERAL_PAIR_MIN_MS2` or more: the bolster and the wheelsets tie them, so they move
    sideways together (+1.00 on every truth run, +0.94 with 0.1 m/s² of noise at 10 km/h);
    one of them reads inverted. Which one, nothing lateral tells: both are named."""
    for b in range(2):
        pair = ch.ACC_SIDEFRAME_Y[2 * b:2 * b + 2]
        if not all(n in inputs.columns and n in alive for n in pair) or inputs.n < 16:
            continue
        y = _bandpass(inputs.block(pair), inputs.dt, LATERAL_PAIR_BAND_HZ)
        if y is None:
            continue
        y = y - y.mean(axis=0)
        if min(float(np.std(y[:, 0])), float(np.std(y[:, 1]))) < LATERAL_PAIR_MIN_MS2:
            continue
        cc = _correlation(y[:, 0], y[:, 1])
        if cc < MIN_RAIL_CORRELATION:
            raise SignalError(
                f"one of {pair[0]!r}, {pair[1]!r} reads inverted: below "
                f"{UNIT_CHECK_BAND_HZ:g} Hz the two sideframes of bogie {b + 1} correlate at "
                f"{cc:.2f} sideways, where they move together ({wiring.INVERTED_HINT})")


def _check_rail_following(inputs: Inputs) -> None:
    """Units and sign check of the sideframe and axlebox vertical channels against the rail
    heights."""
    if not all(n in inputs.columns for n in ch.TRACK_Z):
        return
    rails = inputs.block(ch.TRACK_Z)
    pairs = []
    if all(n in inputs.columns for n in ch.ACC_SIDEFRAME_Z):
        pairs.append((ch.ACC_SIDEFRAME_Z, sideframe_from_track(rails)))
    if all(n in inputs.columns for n in ch.ACC_AXLEBOX_Z):
        pairs.append((ch.ACC_AXLEBOX_Z, rails))
    if not pairs or inputs.n < 16:
        return
    for names, z in pairs:
        ref = _band(_rail_acceleration(z, inputs.dt), inputs.dt)
        meas = _band(inputs.block(names), inputs.dt)
        r_ref = float(np.sqrt(np.mean(ref ** 2)))
        if r_ref < MIN_RAIL_ACC_MS2:
            continue
        for j, name in enumerate(names):
            cc = _correlation(meas[:, j], ref[:, j])
            if cc < MIN_RAIL_CORRELATION:
                # the rails a moment earlier or later: the channel (or the rail recording) is
                # out of sync, which at speed turns the rails' short waves against it
                delay, best = delay_between(ref[:, j], meas[:, j], inputs.dt)
                if best >= RAIL_SYNC_MIN_CORRELATION:
                    raise SignalError(
                        f"column {name!r} is not in sync with the rail heights: it follows "
                        f"them {abs(delay):.3f} s {'late' if delay > 0 else 'early'} "
                        f"(correlation {best:.2f} there, {cc:.2f} at no delay, below "
                        f"{UNIT_CHECK_BAND_HZ:g} Hz): the rail recording and the "
                        "accelerations (or two loggers) are not aligned in time; shift the "
                        "late ones back (two loggers: invert --align measured; the rail "
                        "recording: a sensor layout's delay_s for accelerometers)")
                raise SignalError(
                    f"column {name!r} reads inverted: below {UNIT_CHECK_BAND_HZ:g} Hz it "
                    f"correlates at {cc:.2f} with the acceleration of the rails it follows "
                    f"({wiring.INVERTED_HINT})")
        r_meas = float(np.sqrt(np.mean(meas ** 2)))
        ratio = r_meas / r_ref
        if ratio < 1.0 / MAX_RAIL_RATIO:
            hint = " (1/9.81: in g, not m/s²?)" if 0.06 < ratio < 0.16 else ""
            raise SignalError(
                f"columns {names[0].rsplit('_', 1)[0]}_*: RMS {r_meas:.3g} m/s² below "
                f"{UNIT_CHECK_BAND_HZ:g} Hz against {r_ref:.3g} m/s² of the rail heights they "
                f"follow, ratio {ratio:.3g}{hint}: the accelerations must be in m/s²")


def check_result(forces: dict, time: np.ndarray, wagon: WagonParameters, method: str) -> list[str]:
    """Refuse a diverged solution (naming the time and the wheel, :class:`InversionError`);
    return the warnings on the result (:func:`unloading_warnings`)."""
    q0 = wagon.static_wheel_load
    limit = DIVERGED_LOAD_FACTOR * q0
    for name, f in forces.items():
        f = np.asarray(f, dtype=float)
        if np.isfinite(np.sum(f)):      # every value finite (a NaN or ±inf makes the sum one)
            continue
        bad = ~np.isfinite(f)           # or finite values whose sum overflows: read them
        if bad.any():
            i = int(np.argmax(bad))
            raise InversionError(f"method {method!r} diverged: {name} is not finite from time "
                                 f"{time[i]:.4g} s ({int(bad.sum())} samples); "
                                 f"{DIVERGED_HINT}; nothing written")
    worst_name, worst_i, worst = None, 0, 0.0
    first_name, first_i = None, len(time)
    for name in ch.FORCE_WR_Z:
        f = np.abs(forces[name])
        i = int(np.argmax(f))
        if f[i] > worst:
            worst_name, worst_i, worst = name, i, float(f[i])
        if f[i] > limit:                # f[i] the largest: some value beyond the limit
            over = int(np.argmax(f > limit))
            if over < first_i:
                first_name, first_i = name, over
    if worst > limit:
        wheel = worst_name.rsplit('_', 1)[-1]
        onset = (f" (first beyond it: {first_name.rsplit('_', 1)[-1]} at {time[first_i]:.4g} s)"
                 if first_i < worst_i else "")
        raise InversionError(f"method {method!r} diverged: wheel load {worst / 1e3:.4g} kN at "
                             f"{wheel}, time {time[worst_i]:.4g} s, beyond "
                             f"{DIVERGED_LOAD_FACTOR:g} x the static {q0 / 1e3:.1f} kN{onset}; "
                             f"{DIVERGED_HINT}; nothing written")
    return unloading_warnings(forces, time)


LIFT_WARNING = "a wheel unloads completely (predicted wheel load 0: the wheel lifts): "
"""The start of :func:`unloading_warnings`' text."""


def unloading_warnings(forces: dict, time: np.ndarray | None = None) -> list[str]:
    """A warning if a predicted wheel load reaches zero: which wheels, from when, for how
    long (a wheel in the air carries no load; Newton–Euler methods report 0 there)."""
    dt = float(time[1] - time[0]) if time is not None and len(time) > 1 else None
    return lift_warning(lifted_wheels(forces, time if dt else None), dt)


def lifted_wheels(forces, time: np.ndarray | None) -> list[tuple[str, float | None, int, float]]:
    """(wheel-load channel, first time at zero [s] or None without ``time``, samples at zero,
    minimum [N]) of each wheel load in ``forces`` (a mapping or a table) that reaches zero."""
    out = []
    for n in ch.FORCE_WR_Z:
        if n not in forces:
            continue
        q = np.asarray(forces[n], dtype=float)
        off = q <= 0
        if off.any():
            first = int(np.argmax(off))
            out.append((n, None if time is None else float(time[first]),
                        int(np.count_nonzero(off)), float(q.min())))
    return out


def lift_warning(lifted: list[tuple[str, float | None, int, float]],
                 dt: float | None) -> list[str]:
    """:func:`unloading_warnings`' text from (wheel-load channel, first time [s] or None,
    samples at zero, minimum [N]) per lifted wheel (a chunked inversion's, over the record)."""
    if not lifted:
        return []
    parts = []
    for n, first_s, count, q_min in lifted:
        wheel = n.rsplit("_", 1)[1]
        when = (f" from {first_s:.3f} s, {count * dt:.3g} s in all" if dt and first_s is not None
                else f" at {count} samples")
        parts.append(f"{wheel}{when}" + (f" (minimum {q_min:.0f} N)" if q_min < 0 else ""))
    return [LIFT_WARNING + "; ".join(parts)]
