"""``align="measured"``: the channels the sync check finds late are read that much later, so that
loggers out of sync give the forces of a synchronised record instead of a warning."""
import numpy as np
import pytest

import inverse
from inverse import checks
from scenarios.errors import ScenarioError, SignalError
from scenarios.signals import Signals
from scenarios.wagon import WagonParameters
from validation import metrics
from validation.robustness import faulty

BOGIE2 = ("acc_carbody_z_b2", "acc_carbody_y_b2", "acc_sideframe_z_b2", "acc_sideframe_y_b2",
          "acc_axlebox_z_w3", "acc_axlebox_z_w4")
"""The channels of a logger on bogie 2 (its car-body corners, sideframes and axleboxes)."""

CARBODY_END2 = ("acc_carbody_z_b2", "acc_carbody_y_b2")
"""The car body's channels over bogie 2 (a logger per car-body end)."""

FAST = {"axlebox": False, "band_draws": 0, "band_parameters": False}
"""kalman without axleboxes or bands: the suite's sensor set, quickly."""


def _late(signals, prefixes, delay_s):
    """``signals`` with the channels named ``prefixes…`` stamped ``delay_s`` late (the reading
    stamped t is the motion at t − delay_s), as the robustness suite's faults."""
    return faulty(signals, {p: delay_s for p in prefixes}, {})


def _wr(truth, signals, **kw):
    res = inverse.invert(signals, "kalman", **FAST, **kw)
    return res, metrics.summarise(metrics.compare(truth, res.forces, skip_s=0.5))[
        "wr_peak_error_max"]


SIDEFRAMES2 = ("acc_sideframe_z_b2", "acc_sideframe_y_b2", "acc_axlebox_z_w3", "acc_axlebox_z_w4")
"""Bogie 2's sideframes and axleboxes."""


@pytest.mark.parametrize("run, prefixes, delay_s, moved", [
    ("case2", ("acc_carbody_",), 0.1, ("acc_carbody_",)),
    ("case2", BOGIE2, 0.05, BOGIE2),
    ("case2", CARBODY_END2, 0.05, CARBODY_END2),
    ("case1", CARBODY_END2, 0.05, ("acc_carbody_z_b2",)),
    ("case1", SIDEFRAMES2, -0.05, ("acc_sideframe_z_b2", "acc_axlebox_z_w3", "acc_axlebox_z_w4")),
], ids=["car body's logger 0.1 s late", "bogie 2's logger 0.05 s late",
        "the car body's bogie-2 end 0.05 s late",
        "Case 1: the car body's bogie-2 end 0.05 s late",
        "Case 1: bogie 2's sideframes 0.05 s early"])
def test_a_logger_out_of_sync_is_aligned_to_the_forces_of_a_sound_record(request, run, prefixes,
                                                                         delay_s, moved):
    """Case 2 rolls: the car body's two ends tell a logger per bogie from one per car-body end
    (with the told speed). Case 1 does not (a symmetric dip): the two bogies' car bodies lag
    their sideframes alike on a sound record, and the bogies' delay (the told speed) tells a
    car-body end late from bogie 2's sideframes early. The late group and no other is moved,
    by the delay within the suspension's own phase; the alignment takes at least 80 % of
    what the fault costs the WR peaks off (Case 2: 5-7 % against 1.5 %), or leaves them
    within 0.1 points of the sound record's."""
    truth = request.getfixturevalue(run)
    late = _late(truth, prefixes, delay_s)
    res, wr = _wr(truth, late, align="measured")
    got = res.info["alignment_s"]
    expect = {c for c in late.columns if c.startswith(moved)}
    assert set(got) == expect
    tol = 1e-3 if run == "case2" and prefixes != ("acc_carbody_",) else 0.01
    for d in got.values():
        assert d == pytest.approx(delay_s, abs=tol)
    assert not any("not in sync" in w or "speed looks wrong" in w for w in res.warnings)
    _, sound = _wr(truth, truth)
    _, as_read = _wr(truth, late)
    assert as_read > 1.3 * sound
    assert wr - sound < max(0.2 * (as_read - sound), 0.001)


def test_late_axleboxes_are_read_back_onto_their_sideframes(case1, case2):
    """A sideframe moves with its axleboxes' mean (2-40 Hz): their delay is found within the
    scatter of sound records (4 ms)."""
    for truth in (case1, case2):
        late = _late(truth, ("acc_axlebox_",), 0.02)
        *_, inputs, _, warnings = inverse.prepare(late, "kalman", align="measured")
        assert set(inputs.alignment) == {c for c in late.columns
                                         if c.startswith("acc_axlebox_")}
        for d in inputs.alignment.values():
            assert d == pytest.approx(0.02, abs=0.004)
        assert not any("not in sync" in w for w in warnings)


def test_a_sound_record_is_left_as_it_is(case1, case2, case2_empty):
    for truth in (case1, case2, case2_empty):
        res = inverse.invert(truth, "kalman", **FAST, align="measured")
        assert res.info["alignment_s"] == {}
        plain = inverse.invert(truth, "kalman", **FAST)
        assert "alignment_s" not in plain.info
        np.testing.assert_array_equal(res.forces.data.to_numpy(), plain.forces.data.to_numpy())


def test_a_chunked_record_is_aligned_as_the_whole_one(fra_run, tmp_path):
    """One set of delays from the record's first rows for every window, the windows' overlaps
    grown by the delay: the chunks' forces are the whole record's."""
    from validation.streaming import invert_file

    late = _late(fra_run(), ("acc_carbody_",), 0.1)
    src = tmp_path / "late.parquet"
    late.write(src)
    whole = inverse.invert(late, "rigidbody", align="measured")
    assert set(whole.info["alignment_s"]) == {c for c in late.columns
                                              if c.startswith("acc_carbody_")}
    out = invert_file(src, tmp_path / "forces.parquet", "rigidbody", chunk_s=5.0,
                      align="measured")
    assert out.windows > 2
    assert out.info["alignment_s"] == whole.info["alignment_s"]
    got = Signals.read(out.path)
    q0 = WagonParameters().static_wheel_load
    for c in whole.forces.columns:
        if c.startswith("force_"):
            assert np.max(np.abs(got[c] - whole.forces[c])) < 1e-3 * q0, c
    assert "record_alignment" not in got.meta


def test_a_bad_alignment_is_refused_naming_it(case1):
    with pytest.raises(ScenarioError, match="align = 'yes': must be one of none, measured"):
        inverse.invert(case1, "kalman", align="yes")
    for given, field in ([0.1, "must be a mapping"],
                         [{"acc_carbody_z_b9": 0.1}, "not an acceleration channel"],
                         [{"acc_carbody_z_b1l": float("nan")}, "must be a number"],
                         [{"acc_carbody_z_b1l": 2.0}, "within"]):
        sig = Signals(case1.data, {**case1.meta, "record_alignment": given})
        with pytest.raises(SignalError, match=f"record_alignment.*{field}"):
            inverse.prepare(sig, "kalman")


def test_the_command_says_what_it_moved(case2, tmp_path, capsys):
    from validation.cli import main

    src = tmp_path / "late.parquet"
    _late(case2, ("acc_carbody_",), 0.1).write(src)
    assert main(["invert", str(src), "--method", "kalman", "--no-axlebox", "--band-draws", "0",
                 "--no-band-parameters", "--align", "measured",
                 "--out", str(tmp_path / "f.parquet")]) == 0
    out = capsys.readouterr().out
    assert "not in sync" not in out
    assert "aligned: acc_carbody_z_b1l, " in out and " s later" in out
    assert checks.ALIGN_MODES == ("none", "measured")


def test_a_batch_records_what_it_aligned(fra_run, tmp_path):
    from validation import batch

    folder = tmp_path / "in"
    folder.mkdir()
    run = fra_run(duration_s=12.0)
    run.write(folder / "sound.parquet")
    _late(run, ("acc_carbody_",), 0.1).write(folder / "late.parquet")
    m = batch.invert_batch(folder / "*.parquet", tmp_path / "out", method="rigidbody",
                           options={"align": "measured"}, workers=1, progress=False)
    entries = {e["input"].rsplit("/", 1)[-1]: e for e in m["entries"]}
    assert entries["sound.parquet"]["alignment_s"] == {}
    late = entries["late.parquet"]["alignment_s"]
    assert set(late) == {c for c in run.columns if c.startswith("acc_carbody_")}
    assert not any("not in sync" in w for w in entries["late.parquet"]["warnings"])


def test_the_record_s_other_channels_help_a_method_that_does_not_read_them(case1):
    """rigidbody reads no axleboxes, but the record's give the axles' speed: a logger per
    bogie on Case 1 (no roll) is found from the bogies' delay against it, and only the
    channels rigidbody reads are moved."""
    late = _late(case1, BOGIE2, 0.05)
    res = inverse.invert(late, "rigidbody", align="measured")
    got = res.info["alignment_s"]
    assert got and all(not c.startswith("acc_axlebox_") for c in got)
    assert {c for c in got} == {c for c in got if c.startswith(BOGIE2)}
    for d in got.values():
        assert d == pytest.approx(0.05, abs=1e-3)
    wr = metrics.summarise(metrics.compare(case1, res.forces, skip_s=0.5))["wr_peak_error_max"]
    assert wr < 0.006            # as read 7.2 %, sound 0.37 %
