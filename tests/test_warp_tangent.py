"""The warp's tangent (inverse/warp_tangent.py) against the warp solved afresh, and kalman's
bands by it against the bands by re-running the warp per band term."""
import math

import numpy as np
import pytest

import inverse
from inverse import warp, warp_tangent
from scenarios.signals import Signals
from scenarios.wagon import WagonParameters
from validation import pipeline


def _history(wagon, n=3000, dt=1e-3, twist_m=0.006):
    """A twist that breaks the wedges away and brings them back to stick, under a bouncing and
    rolling car body (every branch of the nests is taken)."""
    t = np.arange(n) * dt
    f0 = wagon.static_nest_load
    tw = twist_m * np.sin(2 * math.pi * 1.3 * t) * np.minimum(t, 1.0)
    z = np.column_stack([tw / 4, -tw / 4, -tw / 4, tw / 4])
    roll = 2e4 * np.sin(2 * math.pi * 0.7 * t)
    s = 2 * f0 + 3e4 * np.sin(2 * math.pi * 2.1 * t)
    bowl = s - wagon.bolster.mass * wagon.gravity
    return dict(sideframe_z=z, roll_moment=roll, nest_sum_1=s, nest_sum_2=s[::-1].copy(),
                bowl_load_1=bowl, bowl_load_2=bowl[::-1].copy())


def _kwargs(wagon, inputs):
    return dict(inputs, wagon=wagon, wedges=warp.wedge_law(wagon),
                gravity_roll_stiffness=wagon.carbody.mass * wagon.gravity
                * (wagon.carbody.z - wagon.bolster.z))


def _moved(inputs, eps):
    """The inputs moved by ``eps`` times a smooth change of each (as a band term moves them)."""
    n = len(inputs["roll_moment"])
    slow = np.sin(np.linspace(0.0, 7.0, n))
    out = dict(inputs)
    out["sideframe_z"] = inputs["sideframe_z"] + eps * 1e-3 * np.outer(slow, [1, -1, 0.5, 0.2])
    out["roll_moment"] = inputs["roll_moment"] + eps * 1e4 * slow
    for key in ("nest_sum_1", "nest_sum_2", "bowl_load_1", "bowl_load_2"):
        out[key] = inputs[key] + eps * 1e4 * slow[::-1]
    return out


@pytest.mark.parametrize("wedge_type, stiffness", [("variable", True), ("constant", False)])
def test_tangent_matches_the_warp_solved_afresh_to_first_order(wedge_type, stiffness):
    """The inputs (and for load-proportional wedges the nest stiffness: with constant ones it
    moves their friction level, which the tangent does not carry) moved together along a
    history that takes every branch: the tangent's error is second order in a small change,
    and a small fraction of the change for one that moves some stick/slip switches by a
    sample."""
    wagon = WagonParameters().replace(wedge_type=wedge_type)
    nominal = _history(wagon)
    path = warp_tangent.warp_path(**_kwargs(wagon, nominal))
    np.testing.assert_array_equal(
        path.warp, warp.nest_warp(**_kwargs(wagon, nominal))[0])     # the same solution
    branches = set(np.unique(path.branch))
    assert {warp_tangent.STICK, warp_tangent.SLIDE_DOWN, warp_tangent.SLIDE_UP} <= branches
    ratios = []
    for eps in (1e-2, 1e-4):
        moved = wagon.replace(nest_vertical_stiffness=wagon.nest_vertical_stiffness
                              * (1 + eps * stiffness))
        kw = _kwargs(moved, _moved(nominal, eps))
        afresh, d_afresh = warp.nest_warp(**kw)
        lin, d_lin = warp_tangent.linearised_warp(path, **kw)
        change = np.sqrt(np.mean((afresh - path.warp) ** 2))
        assert change > 1e3 * eps                                # the change is not nothing
        ratios.append(np.sqrt(np.mean((lin - afresh) ** 2)) / change)
        np.testing.assert_allclose(d_lin, d_afresh, rtol=0, atol=ratios[-1] * np.ptp(d_afresh))
    assert ratios[0] < 0.1
    assert ratios[1] < 1e-3 and ratios[1] < ratios[0] / 50      # the error is second order


def test_elastic_nests_tangent_is_exact_where_the_plate_is_linear():
    """No wedges, a twist small enough to keep the centre plate's whole rim bearing: the warp
    is linear in its inputs, so the tangent is the warp solved afresh to round-off."""
    wagon = WagonParameters()
    nominal = _history(wagon, n=800, twist_m=0.0005)
    kw = dict(nominal, wagon=wagon, wedges=warp.ELASTIC_NEST)
    path = warp_tangent.warp_path(**kw)
    assert set(np.unique(path.branch)) == {warp_tangent.ELASTIC}
    moved = dict(_moved(nominal, 0.1), wagon=wagon, wedges=warp.ELASTIC_NEST)
    lin = warp_tangent.linearised_warp(path, **moved)[0]
    afresh = warp.nest_warp(**moved)[0]
    np.testing.assert_allclose(lin, afresh, rtol=0, atol=1e-6 * np.max(np.abs(afresh)))


@pytest.mark.parametrize("change", [{"wedge_sticking_stiffness": 100e6},
                                    {"wedge_friction_ratio": 0.1001}])
def test_a_change_the_tangent_does_not_carry_takes_the_warp_solved_afresh(change):
    """A stuck wedges' stiffness or a wedge friction other than the nominal's is not
    differentiated: the warp is solved afresh (the same numbers as nest_warp's)."""
    wagon = WagonParameters()
    nominal = _history(wagon, n=500)
    path = warp_tangent.warp_path(**_kwargs(wagon, nominal))
    kw = _kwargs(wagon.replace(**change), nominal)
    np.testing.assert_array_equal(warp_tangent.linearised_warp(path, **kw)[0],
                                  warp.nest_warp(**kw)[0])


@pytest.mark.parametrize("name, sensors", [("case1", "acc_carbody acc_sideframe"),
                                           ("case2", "acc_")])
def test_kalman_bands_by_the_tangent_agree_with_the_warp_rerun(name, sensors, request):
    """kalman's bands with the band terms' warp by the tangent (default) against each term's
    warp solved afresh, with car-body and sideframe sensors only (the rail and height
    estimators) and with the axleboxes: the forces are the same, the bands within 2 % of
    their peak."""
    s = pipeline.measured_inputs(request.getfixturevalue(name))
    keep = ["time"] + [c for c in s.columns if c.startswith(tuple(sensors.split()))]
    sig = Signals(s.data[keep].copy(), s.meta)
    lin = inverse.invert(sig, "kalman")
    afresh = inverse.invert(sig, "kalman", band_warp="nonlinear")
    cols = [c for c in lin.forces.columns if c != "time"]
    std = [c for c in cols if c.startswith("std_")]
    np.testing.assert_array_equal(lin.forces.data[sorted(set(cols) - set(std))].to_numpy(),
                                  afresh.forces.data[sorted(set(cols) - set(std))].to_numpy())
    for c in std:
        a, b = lin.forces.data[c].to_numpy(), afresh.forces.data[c].to_numpy()
        assert np.max(np.abs(a - b)) <= 0.02 * np.max(b), c
