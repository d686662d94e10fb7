"""The sideframe's pitch on its primary pads (inverse.equilibrium.sideframe_pitch): the filter
against its transfer function, the dipped joint's wheel loads it mends, and the pads' stiffness
calibrated from the sideframes' bounce (inverse.calibration, criterion "primary")."""
import math

import numpy as np
import pytest
from scipy import signal as sps

import inverse
from inverse import calibration
from inverse.equilibrium import follower_filter, sideframe_pitch
from scenarios import channels as ch
from scenarios.wagon import WagonParameters
from validation.metrics import compare, summarise
from validation.pipeline import measured_inputs


@pytest.mark.parametrize("f_hz", [5.0, 60.0, 181.0, 250.0])
def test_the_follower_filter_is_the_pads_transfer_function(f_hz):
    """A sampled sine's steady response through the discrete filter against (ω² + 2ζω s) /
    (s² + 2ζω s + ω²) at s = iΩ times sinc²(f dt), the first-order hold's linear
    interpolation of the samples (exact for a piecewise-linear input): within 0.5 % in
    amplitude and 0.01 rad in phase up to a quarter of the sample rate."""
    w = WagonParameters()
    arm = 2.0 * w.half_wheelbase ** 2 / w.sideframe.iyy
    om2, c = w.primary_vertical_stiffness * arm, w.primary_vertical_damping * arm
    dt = 1e-3
    b, a = follower_filter(om2, c, dt)
    t = np.arange(int(2.0 / dt)) * dt
    y = sps.lfilter(b, a, np.sin(2 * math.pi * f_hz * t))
    s = 2j * math.pi * f_hz
    h = (om2 + c * s) / (s * s + c * s + om2) * np.sinc(f_hz * dt) ** 2
    late = t > 1.0           # the transient gone (ζω = 128 /s)
    fit = np.linalg.lstsq(np.column_stack([np.sin(2 * math.pi * f_hz * t[late]),
                                           np.cos(2 * math.pi * f_hz * t[late])]),
                          y[late], rcond=None)[0]
    got = complex(fit[0], fit[1])
    assert abs(got) == pytest.approx(abs(h), rel=5e-3)
    assert abs(np.angle(got / h)) < 0.01
    if f_hz == 5.0:     # far below the pitch mode (181 Hz nominal) the sideframe follows
        assert abs(got) == pytest.approx(1.0, abs=2e-3)


def test_the_sideframe_pitch_is_the_axleboxes_below_its_mode():
    rng = np.random.default_rng(0)
    slow = np.cumsum(rng.normal(size=(4000, 8)), axis=0) * 1e-3   # a random walk: low freq.
    slow = sps.sosfiltfilt(sps.butter(4, 10.0, fs=1000.0, output="sos"), slow, axis=0)
    got = sideframe_pitch(slow, 1e-3, WagonParameters())
    rigid = np.column_stack([slow[:, f] - slow[:, r] for f, r in ch.NEST_WHEEL_INDEX])
    assert np.max(np.abs(got - rigid)[500:]) < 0.01 * np.max(np.abs(rigid))


def _wr_error(truth, method, wagon=None):
    res = inverse.invert(measured_inputs(truth), method, wagon=wagon)
    q0 = WagonParameters().static_wheel_load
    return summarise(compare(truth, res.forces, q0=q0))["wr_peak_error_max"]


@pytest.mark.parametrize("method", ["equilibrium", "kalman"])
def test_the_dipped_joint_s_wheel_loads_take_the_sideframe_s_own_pitch(joint, method):
    """A 15 mm triangular joint at 30 km/h rings the wheelsets at ~250 Hz, above the
    sideframes' pitch mode on their pads: their pitch taken as the axleboxes' shared the
    primary forces the wrong way (WR peaks 11.2 % off, by either method with axleboxes); the
    sideframe's own pitch gives 1.3 %."""
    assert _wr_error(joint, method) < 0.02


def test_the_pads_stiffness_is_calibrated_from_the_sideframes_bounce(joint_stiff_pads):
    """Pads twice the nominal wagon's: the bounce on them gives x1.86, and the joint's WR
    peaks with it 0.8 %, against 5.3 % with the nominal wagon's pads (3.9 % with the
    sideframes pitching as their axleboxes)."""
    res = calibration.calibrate([measured_inputs(joint_stiff_pads)], WagonParameters(),
                                names=("primary_vertical_stiffness",), criteria=("primary",))
    e = res.estimates["primary_vertical_stiffness"]
    assert e.identified and e.criterion == "primary"
    assert 1.6 < e.factor < 2.2
    assert _wr_error(joint_stiff_pads, "equilibrium", res.wagon) < 0.015
    assert _wr_error(joint_stiff_pads, "equilibrium") > 0.04


def test_a_record_without_axleboxes_leaves_the_pads_nominal(case1):
    sig = measured_inputs(case1)
    sig = type(sig)(sig.data.drop(columns=list(ch.ACC_AXLEBOX_Z)), sig.meta)
    res = calibration.calibrate([sig], WagonParameters(), names=("primary_vertical_stiffness",))
    e = res.estimates["primary_vertical_stiffness"]
    assert not e.identified and "needs the axleboxes" in e.note
