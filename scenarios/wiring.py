"""Wiring faults (an inverted or two swapped accelerometers) found from rigid-body redundancy.

An accelerometer mounted upside down, or wired with its polarity reversed, reads −a where a is
the motion; two channels swapped at the logger read each other's motion. Every force computed
from them is wrong, and no single-channel check (mean, RMS, clipping) can tell. Where a body
carries more readings than its rigid motion has degrees of freedom, the readings must agree with
one rigid motion: readings Y = S q (rows of S: what each axis measures of the motion q), so the
residual Y (I − S S⁺)ᵀ is zero up to noise and flexure (a :class:`Relation`). A fault breaks
that, and undoing it brings the residual back down to noise, while "undoing" a fault that is not
there makes the residual larger. So each candidate (one channel's sign reversed, two channels
swapped) is tried on the readings, and one is called when it fits the relations it touches
:data:`FIX_GAIN` times better than the readings as given, and their misfit as given is at least
:data:`MIN_RESIDUAL_FRACTION` of their readings: the data compared with themselves, not a
threshold fitted to any run.

The test runs below :data:`BAND_HZ` (block means over :data:`BLOCK_S`, a cheap low-pass), where a
freight car body is rigid (its first flexural and torsional modes lie above about 8 Hz and are
lightly excited), and a sideframe moves with its two axleboxes (the primary pads and Hertz
contacts put the wheelset–sideframe modes near 100 Hz). Candidates that explain the readings
equally well (a symmetric excitation: Case 1's left and right readings are equal) are named
together.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from typing import Mapping, Sequence

import numpy as np

BLOCK_S = 0.02
"""Length of the block means the test runs on [s]: a boxcar low-pass, −3 dB near 22 Hz, first
null at 50 Hz."""

BAND_HZ = 0.443 / BLOCK_S
"""The boxcar's −3 dB frequency [Hz], quoted in messages."""

FIX_GAIN = 4.0
"""A candidate fault is called when undoing it divides the relations' residual (RMS) by at least
this (undoing a fault that is not there multiplies it instead)."""

MIN_RESIDUAL_FRACTION = 0.25
"""... and the residual as given is at least this fraction of the readings' RMS (below, the
readings agree with rigid motions well enough; noise alone never reaches it in this band)."""

MIN_REDUNDANCY = 0.05
"""A reading whose residual-space weight (I − S S⁺)_jj is below this is not checked by the
others (the body's other readings do not determine what it should read)."""

INVERTED_HINT = ("a sensor mounted upside down or wired with reversed polarity: correct the "
                 "column, or give its direction as '-z' in a sensor layout")
"""What to do about an inverted channel (here and in the rail-following sign check)."""

AMBIGUITY = 1.5
"""Candidates whose residuals are within this factor of the best are named together."""


@dataclass(frozen=True)
class Relation:
    """Readings of one rigid motion: ``columns`` (m names), ``design`` (m, k): what each reading
    measures of the motion; ``body`` names it in messages."""

    body: str
    columns: tuple[str, ...]
    design: np.ndarray

    def projector(self) -> np.ndarray:
        """I − S S⁺: the part of the readings no rigid motion explains."""
        S = np.asarray(self.design, dtype=float)
        return np.eye(S.shape[0]) - S @ np.linalg.pinv(S, rcond=1e-9)


@dataclass(frozen=True)
class Fault:
    """The wiring fault(s) that explain the readings, and the figures that show it."""

    candidates: tuple[tuple[str, ...], ...]   # ("a",): a reversed; ("a", "b"): a, b swapped
    bodies: tuple[str, ...]                   # the relations the readings break
    residual_as_given: float      # RMS of the residual / RMS of the readings of the relations
    residual_fixed: float         # the best candidate touches, as given and with it undone

    def describe(self) -> str:
        def what(c):
            return (f"{c[0]!r} reads inverted" if len(c) == 1 else
                    f"{c[0]!r} and {c[1]!r} look swapped")

        which = (what(self.candidates[0]) if len(self.candidates) == 1 else
                 "one of: " + "; ".join(what(c) for c in self.candidates))
        hint = (INVERTED_HINT if any(len(c) == 1 for c in self.candidates) else
                "two channels exchanged at the logger: correct the column names")
        return (f"{which}: below {BAND_HZ:.0f} Hz the readings of {' and '.join(self.bodies)} "
                f"fit rigid motions within {100 * self.residual_fixed:.1f} % so corrected, "
                f"against {100 * self.residual_as_given:.1f} % as given ({hint})")


def block_means(columns: Sequence[np.ndarray], dt: float) -> np.ndarray:
    """Means of consecutive blocks of :data:`BLOCK_S` of each series, about their mean (nb, m):
    each series reduced on its own, so no full-length copy of them all is made."""
    m = max(1, int(round(BLOCK_S / dt)))
    w = np.full(m, 1.0 / m)
    out = []
    for y in columns:
        y = np.ascontiguousarray(y, dtype=float)
        n = (y.shape[0] // m) * m
        out.append(y[:n].reshape(n // m, m) @ w)     # a matrix-vector product: one pass
    b = np.column_stack(out)
    return b - b.mean(axis=0)


def _prepared(readings: Mapping[str, np.ndarray], relations: Sequence[Relation], dt: float):
    """The relations the readings cover, their channels, each relation's (columns, projector),
    the channels the others check, and the Gram matrix of the block means; None if nothing
    can be judged."""
    relations = [r for r in relations if all(c in readings for c in r.columns)]
    names = list(dict.fromkeys(c for r in relations for c in r.columns))
    if not relations:
        return None
    B = block_means([readings[c] for c in names], dt)
    if B.shape[0] < 8:
        return None
    index = {c: i for i, c in enumerate(names)}
    parts = [([index[c] for c in r.columns], r.projector()) for r in relations]
    checked = [c for r, (_, P) in zip(relations, parts)
               for c, w in zip(r.columns, np.diag(P)) if w > MIN_REDUNDANCY]
    if not checked:
        return None
    # every energy is a quadratic form in the block means: one Gram matrix serves all
    # candidates (a candidate maps column k to sign[k] × column src[k])
    return relations, names, index, parts, checked, B.T @ B


def find_fault(readings: Mapping[str, np.ndarray], relations: Sequence[Relation],
               dt: float) -> Fault | None:
    """The inverted channel or swapped pair among ``readings`` (name -> (n,) [m/s²]) that breaks
    the ``relations``; None if they hold, or if the test cannot tell."""
    prepared = _prepared(readings, relations, dt)
    if prepared is None:
        return None
    relations, names, index, parts, checked, G = prepared

    def energy(k: int, src: np.ndarray, sign: np.ndarray) -> tuple[float, float]:
        """Relation k's (residual energy, readings energy) of the readings so mapped."""
        cols, P = parts[k]
        idx = src[cols]
        M = G[np.ix_(idx, idx)] * np.outer(sign[cols], sign[cols])
        return float(np.sum(P * M)), float(np.trace(M))

    identity, plus = np.arange(len(names)), np.ones(len(names))
    given = [energy(k, identity, plus) for k in range(len(parts))]
    broken = {k for k, (res, tot) in enumerate(given)
              if tot > 0 and res >= MIN_RESIDUAL_FRACTION ** 2 * tot}
    if not broken:      # every relation holds: no candidate's relations can misfit enough
        return None
    # a candidate is judged on the relations it touches: (their misfit as given, corrected)
    judged: dict[tuple[str, ...], tuple[float, float, tuple[int, ...]]] = {}

    def judge(fault: tuple[str, ...], src: np.ndarray, sign: np.ndarray) -> None:
        touched = tuple(k for k, r in enumerate(relations) if any(c in r.columns for c in fault))
        if broken.isdisjoint(touched):
            return
        g = np.sum([given[k] for k in touched], axis=0)
        x = np.sum([energy(k, src, sign) for k in touched], axis=0)
        if g[1] > 0 and x[1] > 0:
            judged[fault] = (float(np.sqrt(max(g[0], 0.0) / g[1])),
                             float(np.sqrt(max(x[0], 0.0) / x[1])), touched)

    for c in dict.fromkeys(checked):
        sign = plus.copy()
        sign[index[c]] = -1.0
        judge((c,), identity, sign)
    for a, b in combinations(names, 2):
        src = identity.copy()
        src[[index[a], index[b]]] = index[b], index[a]
        judge((a, b), src, plus)
    called = {f: v for f, v in judged.items()
              if v[0] >= MIN_RESIDUAL_FRACTION and v[1] * FIX_GAIN <= v[0]}
    if not called:
        return None
    found, first, bodies = _best(called, relations, lambda v: v[2])
    return Fault(tuple(found), bodies, found[first][0], found[first][1])


def _best(called: dict, relations: Sequence[Relation], touched):
    """The candidates that explain the readings as well as the best (within
    :data:`AMBIGUITY`; a misfit below 1e-3 of the given one counts as that), the best one and
    the bodies they touch. ``called``: candidate -> (misfit as given, corrected, ...);
    ``touched(v)``: the relations' indices of a candidate's value."""
    best = min(v[1] for v in called.values())
    floor = max(best, 1e-3 * min(v[0] for v in called.values()))
    found = {f: v for f, v in called.items() if v[1] <= AMBIGUITY * floor}
    first = min(found, key=lambda f: found[f][1])
    bodies = tuple(relations[k].body for k in sorted({k for v in found.values()
                                                      for k in touched(v)}))
    return found, first, bodies


def rectangle_design() -> np.ndarray:
    """Vertical readings at the four corners b1l, b1r, b2l, b2r of a rectangle of a rigid body:
    bounce, pitch, roll (corner (±1, ±1); the residual space, (1, −1, −1, 1), is the same for
    any rectangle)."""
    return np.array([[1.0, 1.0, 1.0], [1.0, 1.0, -1.0], [1.0, -1.0, 1.0], [1.0, -1.0, -1.0]])


def sideframe_axlebox_design() -> np.ndarray:
    """Vertical readings of a sideframe at its centre and of its two axleboxes, one axle spacing
    apart: heave and pitch of the sideframe with its axleboxes (residual space (2, −1, −1),
    whatever the spacing)."""
    return np.array([[1.0, 0.0], [1.0, 1.0], [1.0, -1.0]])


SCALE_MIN_RESIDUAL_FRACTION = 0.1
"""The misfit as given above which :func:`find_scaling` judges a relation (one channel of the
car body's four read twice its motion leaves 19 %: below the sign test's
:data:`MIN_RESIDUAL_FRACTION`; a gain, unlike a sign or a swap, is fitted, and the fit must
still bring the misfit :data:`FIX_GAIN` times down)."""

MIN_SCALE_ERROR = 1.4
"""A channel is called mis-scaled when the gain that makes it fit is this far from 1 (or its
inverse): smaller gain errors leave the relations within what they hold anyway."""


@dataclass(frozen=True)
class Scaling:
    """A channel that reads ``factor`` times its motion (the readings fit rigid motions once it
    is divided by it)."""

    candidates: tuple[tuple[str, float], ...]   # (column, factor) that explain it equally well
    bodies: tuple[str, ...]
    residual_as_given: float
    residual_fixed: float

    def describe(self) -> str:
        which = "; ".join(f"{c!r} reads {f:.2g} times its motion" for c, f in self.candidates)
        if len(self.candidates) > 1:
            which = "one of: " + which
        return (f"{which}: below {BAND_HZ:.0f} Hz the readings of {' and '.join(self.bodies)} "
                f"fit rigid motions within {100 * self.residual_fixed:.1f} % so corrected, "
                f"against {100 * self.residual_as_given:.1f} % as given (a gain, a sensitivity "
                "or a units error on that channel: its forces are off in proportion)")


def find_scaling(readings: Mapping[str, np.ndarray], relations: Sequence[Relation],
                 dt: float) -> Scaling | None:
    """The channel among ``readings`` whose gain is off (it reads a factor times its motion),
    found as :func:`find_fault` finds a sign: the one gain that, undone, brings the relations
    it touches :data:`FIX_GAIN` times closer to rigid motions (the gain that does best is a
    least-squares fit, closed form), off by at least :data:`MIN_SCALE_ERROR`; None if the
    relations hold, or no single gain explains them."""
    prepared = _prepared(readings, relations, dt)
    if prepared is None:
        return None
    relations, names, index, parts, checked, G = prepared
    judged: dict[str, tuple[float, float, float, tuple[int, ...]]] = {}
    for c in dict.fromkeys(checked):
        j = index[c]
        touched = tuple(k for k, r in enumerate(relations) if c in r.columns)
        # residual energy of the touched relations with column j times g: a g² + 2 b g + e0
        a = b = e0 = tot_other = tot_j = 0.0
        for k in touched:
            cols, P = parts[k]
            q = cols.index(j)
            M = G[np.ix_(cols, cols)]
            a += P[q, q] * M[q, q]
            b += float(P[q] @ M[q]) - P[q, q] * M[q, q]
            e0 += float(np.sum(P * M)) - 2 * (float(P[q] @ M[q]) - P[q, q] * M[q, q]) \
                - P[q, q] * M[q, q]
            tot_j += M[q, q]
            tot_other += float(np.trace(M)) - M[q, q]
        if a <= 0 or tot_j <= 0:
            continue
        g = -b / a
        res_given = a + 2 * b + e0
        res_fixed = max(a * g * g + 2 * b * g + e0, 0.0)
        tot_given, tot_fixed = tot_other + tot_j, tot_other + g * g * tot_j
        if not (g > 0 and tot_fixed > 0):
            continue
        judged[c] = (float(np.sqrt(max(res_given, 0.0) / tot_given)),
                     float(np.sqrt(res_fixed / tot_fixed)), 1.0 / g, touched)
    called = {c: v for c, v in judged.items()
              if v[0] >= SCALE_MIN_RESIDUAL_FRACTION and v[1] * FIX_GAIN <= v[0]
              and max(v[2], 1.0 / v[2]) >= MIN_SCALE_ERROR}
    if not called:
        return None
    found, first, bodies = _best(called, relations, lambda v: v[3])
    return Scaling(tuple((c, v[2]) for c, v in found.items()), bodies, found[first][0],
                   found[first][1])
