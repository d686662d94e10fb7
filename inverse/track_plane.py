"""Lateral nest and primary forces in the plane of the track under the bogie.

The accelerations are kinematic (gravity is not in them, ``scenarios/channels.md``), so the
Newton–Euler balances give each force in the inertial frame. The lateral nest and primary
forces are those of the sideframe's frame (``scenarios/channels.md``: the spring nest and the
primary pads sit on the sideframe, which rolls with its wheelsets on the cross level, by
φ = (z_l − z_r) / (2 y)): there each force's vertical part has a lateral share,
F_y' = F_y + F_z φ (small angles; F_z' = F_z − F_y φ differs from F_z by a second-order
amount). A loaded wagon's nest carries 235 kN, so 1 mm of cross level (0.67 mrad over the
1.5 m gauge) is 0.16 kN of lateral nest force, and the cross level of Class 3 track ~1 kN RMS:
as much as the whole error of the lateral nest force before (`(pred − true)` fell on −F_z φ,
correlation −0.98 … −1.00, on the car-body Newton–Euler of all three methods that use it).
The wheel–rail forces are those of the rail, whose frame is the inertial one (the rails'
heights move it up and down, they do not roll it): they stay as they are. A real lateral
accelerometer on a sideframe reads the specific force a_y + g φ; with such channels turned
kinematic by the user (``channels.md``) the same turn is made here, with the method's own
heights (the rails given, or those its estimators make of the accelerations)."""
from __future__ import annotations

import numpy as np
from numba import njit

from scenarios import channels as ch

from .integration import output_array

BOGIE_OF_WHEEL = np.repeat(np.arange(2), 4)
"""The bogie (0, 1) of each wheel w1l … w4r."""

BOGIE_OF_NEST = np.array([0, 0, 1, 1])
"""The bogie (0, 1) of each nest b1l, b1r, b2l, b2r."""


def wheelset_rolls(wheel_z: np.ndarray, half_span: float) -> np.ndarray:
    """Roll angle of each wheelset's track plane [rad] (n, 4), left side up positive, from the
    heights (n, 8) of its two wheels w1l … w4r, ``half_span`` [m] apart from the centre line
    (the rails: the contact half-distance; the axleboxes: their lateral position)."""
    z = np.asarray(wheel_z, dtype=float)
    return (z[:, 0::2] - z[:, 1::2]) / (2.0 * half_span)


def to_track_plane(forces: dict, wheel_z: np.ndarray | None, half_span: float) -> dict:
    """The lateral nest and primary forces of ``forces`` (keyed by channel-name tuples,
    ``ch.FORCE_SS_Y`` …, as the methods build them; each (n, k)) turned into their sideframe's
    frame: each by the sideframe's roll, the mean of its bogie's two wheelsets' (it rests on
    one axlebox of each). A group without its lateral or vertical partner is left as it is;
    the wheel–rail forces stay inertial; ``wheel_z`` None: nothing is turned. Returns a new
    dict (the input arrays are not written); a turned group (n, k) holds each channel
    contiguous.

    Channel by channel on the columns as they lie (a nest's or a wheel's force is a row of the
    balances' (k, n) outputs): the same numbers as the (n, k) products with the rolls spread
    to every channel, a third of the time on 600 s of 1 kHz."""
    out = dict(forces)
    if wheel_z is None:
        return out
    phi_b = output_array((2, np.shape(wheel_z)[0]))
    _bogie_rolls(np.asarray(wheel_z, dtype=float), float(half_span), phi_b)
    for lat, vert, bogie in ((ch.FORCE_SS_Y, ch.FORCE_SS_Z, BOGIE_OF_NEST),
                             (ch.FORCE_PS_Y, ch.FORCE_PS_Z, BOGIE_OF_WHEEL)):
        if out.get(lat) is None or out.get(vert) is None:
            continue
        y, v = np.asarray(out[lat], dtype=float), np.asarray(out[vert])
        turned = np.empty((y.shape[1], y.shape[0])).T
        for j, b in enumerate(bogie):
            np.multiply(v[:, j], phi_b[b], out=turned[:, j])
            np.add(y[:, j], turned[:, j], out=turned[:, j])
        out[lat] = turned
    return out


def turn_channels(forces, wheel_z: np.ndarray, half_span: float) -> dict[str, np.ndarray]:
    """:func:`to_track_plane` on forces kept channel by channel (``forces``: channel name ->
    array (n,), as an estimate holds them): the turned lateral nest and primary channels, each
    a new array, the same numbers, without stacking the groups into (n, k) tables first. A
    group is turned where every channel of it and of its vertical partner is present."""
    out: dict[str, np.ndarray] = {}
    phi_b = None
    for lat, vert, bogie in ((ch.FORCE_SS_Y, ch.FORCE_SS_Z, BOGIE_OF_NEST),
                             (ch.FORCE_PS_Y, ch.FORCE_PS_Z, BOGIE_OF_WHEEL)):
        if not all(c in forces for c in lat + vert):
            continue
        if phi_b is None:
            phi_b = output_array((2, np.shape(wheel_z)[0]))
            _bogie_rolls(np.asarray(wheel_z, dtype=float), float(half_span), phi_b)
        for j, b in enumerate(bogie):
            turned = np.multiply(np.asarray(forces[vert[j]], dtype=float), phi_b[b])
            np.add(np.asarray(forces[lat[j]], dtype=float), turned, out=turned)
            out[lat[j]] = turned
    return out


@njit(cache=True)
def _bogie_rolls(z, half_span, out):
    """Each bogie's sideframe roll [rad] into ``out`` (2, n): the mean of its two wheelsets'
    rolls (z_l − z_r) / (2 ``half_span``), the wheels' heights ``z`` (n, 8) w1l … w4r read in
    one pass (their columns lie 8 apart)."""
    for t in range(z.shape[0]):
        for i in range(2):
            a = (z[t, 4 * i] - z[t, 4 * i + 1]) / (2.0 * half_span)
            b = (z[t, 4 * i + 2] - z[t, 4 * i + 3]) / (2.0 * half_span)
            out[i, t] = 0.5 * (a + b)
