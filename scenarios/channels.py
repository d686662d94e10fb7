"""Channel names (``scenarios/channels.md``): ``<quantity>_<where>_<direction>_<position>``.

One list for forward/ (which writes them), inverse/ (which reads them), validation/ (which
compares them) and users' own measurements.
"""
from __future__ import annotations

import re

BOGIE_SIDES = ("b1l", "b1r", "b2l", "b2r")
WHEELS = tuple(f"w{i}{s}" for i in range(1, 5) for s in "lr")
BOGIES = ("b1", "b2")

NEST_WHEELS = {f"b{i}{s}": (f"w{2 * i - 1}{s}", f"w{2 * i}{s}") for i in (1, 2) for s in "lr"}
"""Spring nest (sideframe centre) -> the (front, rear) wheels of its sideframe, same side."""
NEST_WHEEL_INDEX = tuple((WHEELS.index(f), WHEELS.index(r)) for f, r in NEST_WHEELS.values())
"""The same by position: nest index (in ``BOGIE_SIDES``) -> (front, rear) wheel index (in
``WHEELS``); nest 0 (b1l) sits over wheels 0 (w1l) and 2 (w2l)."""
WHEEL_NEST_INDEX = tuple(next(i for i, fr in enumerate(NEST_WHEEL_INDEX) if w in fr)
                         for w in range(len(WHEELS)))
"""Wheel index -> the index of the nest above its sideframe (the inverse of the map above):
w1l -> b1l, w1r -> b1r, w2l -> b1l, …"""
WHEELSET_WHEELS = tuple((2 * k, 2 * k + 1) for k in range(4))
"""Wheelset k (0-3, front to rear) -> its (left, right) wheel index in ``WHEELS``."""

ACC_CARBODY_Z = tuple(f"acc_carbody_z_{p}" for p in BOGIE_SIDES)
ACC_CARBODY_Y = tuple(f"acc_carbody_y_{b}" for b in BOGIES)
ACC_SIDEFRAME_Z = tuple(f"acc_sideframe_z_{p}" for p in BOGIE_SIDES)
ACC_SIDEFRAME_Y = tuple(f"acc_sideframe_y_{p}" for p in BOGIE_SIDES)
ACC_AXLEBOX_Z = tuple(f"acc_axlebox_z_{w}" for w in WHEELS)
FORCE_SS_Z = tuple(f"force_ss_z_{p}" for p in BOGIE_SIDES)
FORCE_SS_Y = tuple(f"force_ss_y_{p}" for p in BOGIE_SIDES)
FORCE_PS_Z = tuple(f"force_ps_z_{w}" for w in WHEELS)
FORCE_PS_Y = tuple(f"force_ps_y_{w}" for w in WHEELS)
FORCE_WR_Z = tuple(f"force_wr_z_{w}" for w in WHEELS)
FORCE_WR_Y = tuple(f"force_wr_y_{w}" for w in WHEELS)
TRACK_Z = tuple(f"track_z_{w}" for w in WHEELS)

CARBODY_SENSOR_HEIGHT_M = 0.70
"""Height above rail [m] of the car-body accelerometers when a measurement does not say
(metadata ``carbody_sensor_height_m``): centre-bowl level, a typical installation over the
bogie centres and nests. Only the lateral car-body channels depend on it (the car body's roll
moves a point below its mass centre sideways)."""

ACCELERATIONS = ACC_CARBODY_Z + ACC_CARBODY_Y + ACC_SIDEFRAME_Z + ACC_SIDEFRAME_Y + ACC_AXLEBOX_Z
FORCES = FORCE_SS_Z + FORCE_SS_Y + FORCE_PS_Z + FORCE_PS_Y + FORCE_WR_Z + FORCE_WR_Y
ALL = ("time",) + ACCELERATIONS + FORCES + TRACK_Z

_PATTERN = re.compile(
    r"^(acc|force|disp|track)_(carbody|bolster|sideframe|axlebox|ss|ps|wr)?_?(z|y)_"
    r"(b[12][lr]?|w[1-4][lr])$")
# Columns besides channels that a table may carry (speed as a column, per scenarios/channels.md).
EXTRA_COLUMNS = ("time", "speed_kmh", "distance")


STD_PREFIX = "std_"
"""``std_<channel>``: one standard deviation of an estimated channel (its uncertainty band),
in the channel's unit."""


def spelling_hint(name: str) -> str:
    """What a column name not in the scheme was probably meant to be: `` (channel names are
    lower case without spaces: 'acc_carbody_z_b1l')`` where case or spaces are all that is
    wrong, else ``""``."""
    fixed = name.strip().lower().replace(" ", "_")
    if fixed != name and is_channel(fixed):
        return f" (channel names are lower case without spaces: {fixed!r})"
    return ""


def is_channel(name: str) -> bool:
    """True if ``name`` follows the naming scheme (or is ``time``/``speed_kmh``/``distance``,
    or ``std_`` + a channel: the band of an estimate)."""
    if name.startswith(STD_PREFIX):
        name = name[len(STD_PREFIX):]
    return name in EXTRA_COLUMNS or bool(_PATTERN.match(name))
