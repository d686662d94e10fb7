"""Channel names (``scenarios/channels.md``): ``<quantity>_<where>_<direction>_<position>``.

One list for forward/ (which writes them), inverse/ (which reads them), validation/ (which
compares them) and users' own measurements.
"""
from __future__ import annotations

import re

BOGIE_SIDES = ("b1l", "b1r", "b2l", "b2r")
WHEELS = tuple(f"w{i}{s}" for i in range(1, 5) for s in "lr")
BOGIES = ("b1", "b2")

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

ACCELERATIONS = ACC_CARBODY_Z + ACC_CARBODY_Y + ACC_SIDEFRAME_Z + ACC_SIDEFRAME_Y + ACC_AXLEBOX_Z
FORCES = FORCE_SS_Z + FORCE_SS_Y + FORCE_PS_Z + FORCE_PS_Y + FORCE_WR_Z + FORCE_WR_Y
ALL = ("time",) + ACCELERATIONS + FORCES + TRACK_Z

_PATTERN = re.compile(
    r"^(acc|force|disp|track)_(carbody|bolster|sideframe|axlebox|ss|ps|wr)?_?(z|y)_"
    r"(b[12][lr]?|w[1-4][lr])$")
# Columns besides channels that a table may carry (speed as a column, per scenarios/channels.md).
EXTRA_COLUMNS = ("time", "speed_kmh", "distance")


def is_channel(name: str) -> bool:
    """True if ``name`` follows the naming scheme (or is ``time``/``speed_kmh``/``distance``)."""
    return name in EXTRA_COLUMNS or bool(_PATTERN.match(name))


def position_of(name: str) -> str:
    """The position part (``b1l``, ``w3r`` ...) of a channel name."""
    return name.rsplit("_", 1)[-1]
