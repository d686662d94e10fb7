"""Chunked inversion of a long recording equals the whole-file inversion (seams included)."""
import json

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import inverse
from scenarios.errors import ScenarioError, SignalError
from scenarios.signals import META_KEY, Signals
from scenarios.wagon import WagonParameters
from validation import streaming

TOLERANCE = 1e-3
"""Largest difference allowed between chunked and whole-file forces, as a fraction of the
static wheel load Q0 (issue 13)."""


@pytest.fixture(scope="module")
def recording(tmp_path_factory, fra_run):
    """24 s at 1 kHz on an FRA class 4 track, written in row groups smaller than the chunks and
    not aligned with them."""
    measured = fra_run(duration_s=24.0)
    path = tmp_path_factory.mktemp("long") / "fra3.parquet"
    table = pa.Table.from_pandas(measured.data, preserve_index=False)
    table = table.replace_schema_metadata({META_KEY: json.dumps(measured.meta).encode()})
    pq.write_table(table, path, row_group_size=2500)
    return path, measured


def _worst_seam_error(recording, tmp_path, method, **options):
    path, measured = recording
    q0 = WagonParameters().static_wheel_load
    whole = inverse.invert(measured, method=method, **options).forces.data
    wr = whole[[c for c in whole.columns if c.startswith("force_wr_z_")]].to_numpy()
    # the largest WR peak away from the record's ends (8 s), and a seam on it: chunk k ends
    # within k rows of the peak
    inner = slice(8000, len(wr) - 8000)
    peak_row = 8000 + int(np.unravel_index(np.argmax(np.abs(wr[inner] - q0)), wr[inner].shape)[0])
    k = peak_row // 4000
    chunk_rows = peak_row // k
    res = streaming.invert_file(path, tmp_path / f"{method}.parquet", method=method,
                                chunk_s=chunk_rows / 1000.0, read_rows=3001, **options)
    chunked = Signals.read(res.path).data
    assert list(chunked.columns) == list(whole.columns)
    assert res.windows >= 3
    # some window touches neither end of the record
    lead, lag = 1000 * res.overlap.lead_s, 1000 * res.overlap.lag_s
    assert any(i * chunk_rows > lead and (i + 1) * chunk_rows + lag < res.rows
               for i in range(res.windows))
    np.testing.assert_array_equal(chunked["time"].to_numpy(), whole["time"].to_numpy())
    diff = np.abs(chunked.to_numpy()[:, 1:] - whole.to_numpy()[:, 1:]) / q0
    seam = k * chunk_rows
    assert abs(seam - peak_row) <= k
    return diff.max(), diff[seam - 20:seam + 20].max()


@pytest.mark.parametrize("method", ["rigidbody", "full2d", "equilibrium", "simplified"])
def test_chunked_inversion_equals_whole_file_with_a_seam_on_the_peak(recording, tmp_path,
                                                                      method):
    worst, at_seam = _worst_seam_error(recording, tmp_path, method)
    assert worst < TOLERANCE
    assert at_seam < TOLERANCE


def test_kalman_chunked_equals_whole_file_with_a_seam_on_the_peak(recording, tmp_path):
    """Forces and bands (noise draws by row of the record, levels fitted once); the heights by
    the drift high-pass (track_prior off) keep the overlaps within this 24 s record."""
    worst, at_seam = _worst_seam_error(recording, tmp_path, "kalman", track_prior="off",
                                       band_draws=2)
    assert worst < TOLERANCE
    assert at_seam < TOLERANCE


@pytest.mark.slow
@pytest.mark.parametrize("prior", ["wheelsets", "both"])
def test_kalman_chunked_with_its_defaults_equals_whole_file(tmp_path, fra_run, prior):
    """The track prior's cross level smoother (13 s of memory each way at 60 km/h) sets the
    overlaps: a 40 s record, forces and bands (``both``: the sideframes' rail band and their
    twist through the prior too)."""
    sig = fra_run(duration_s=40.0)
    path = tmp_path / "fra40.parquet"
    sig.write(path)
    worst, at_seam = _worst_seam_error((path, sig), tmp_path, "kalman", track_prior=prior)
    assert worst < TOLERANCE
    assert at_seam < TOLERANCE


def test_kalman_online_runs_block_by_block_with_a_fixed_latency(recording, tmp_path):
    """The causal filter: chunked = whole (seam on the peak); its look-ahead is only the
    zero-phase rail band and the bands' window, and the latency (chunk + look-ahead) is in
    the output's metadata."""
    worst, at_seam = _worst_seam_error(recording, tmp_path, "kalman", online=True,
                                       track_prior="off")
    assert worst < TOLERANCE and at_seam < TOLERANCE
    meta = Signals.read(tmp_path / "kalman.parquet").meta["inverse_info"]
    lag_s = meta["lag_rows"] * meta["input_step_s"]
    assert lag_s < 0.5
    assert meta["latency_s"] == pytest.approx(meta["chunk_s"] + lag_s)


def test_kalman_overlaps_come_from_its_models(recording, tmp_path):
    """The lead and lag are the sum over the estimator's stages of each one's slowest memory
    to SETTLING (the heights' cross level smoother dominates with the track prior, the drift
    high-pass without), the levels fitted once are in the output's metadata."""
    path, measured = recording
    info = inverse.invert(measured, method="kalman", band_draws=0).info
    ov = streaming.fitted_overlaps(info, {})
    rates = info["memory_rates_per_s"]
    cross = min(r[0] for k, r in rates.items() if k.startswith("heights/wheelsets/crosslevel"))
    assert ov.sources["heights (past)"] == pytest.approx(np.log(1e4) / cross)
    # the causal-only stages, the sideframes' pitch on their pads and the wheelsets' lateral
    # motion on their rails, in the lead alone
    causal = 0.0
    for stage in ("sideframe_pitch", "wheelset_lateral"):
        past = ov.sources[f"{stage} (past)"]
        assert 0 < past < 0.2 and f"{stage} (future)" not in ov.sources
        causal += past
    assert ov.lead_s >= ov.sources["heights (past)"]
    assert ov.lag_s == pytest.approx(ov.lead_s - causal)
    # the noise-only modes (a rigid car body has no a_1l - a_1r - a_2l + a_2r) forget nothing
    assert ov.sources["acceleration (past)"] < 0.1
    off = streaming.fitted_overlaps(inverse.invert(measured, method="kalman", band_draws=0,
                                                   track_prior="off").info, {})
    fc = inverse.integration.drift_cutoff_hz(60 / 3.6, WagonParameters().bounce_frequency)
    assert off.sources["drift_highpass/wheelsets"] == pytest.approx(3.0 / fc)
    res = streaming.invert_file(path, tmp_path / "k.parquet", method="kalman", chunk_s=30.0,
                                band_draws=0)
    meta = Signals.read(res.path).meta
    assert "record_first_row" not in meta and meta["kalman_fit"].keys() == info["fit"].keys()
    for name, value in info["fit"].items():   # the same up to the detrend line's rounding
        got = meta["kalman_fit"][name]
        if isinstance(value, dict):
            got, value = [got[c] for c in value], list(value.values())
        np.testing.assert_allclose(got, value, rtol=1e-9)


def test_a_fit_pass_fits_and_states_what_a_pass_with_bands_does(recording):
    """A first pass (its forces unused) leaves out the bands' forces, but fits the levels and
    states the memories a pass with bands does (the speed band term's rail model included):
    the windows are given the same levels and the same overlaps."""
    from inverse.registry import FIT_PASS_KEY

    _, measured = recording
    full = inverse.invert(measured, method="kalman")
    fit = inverse.invert(Signals(measured.data, {**measured.meta, FIT_PASS_KEY: True}),
                         method="kalman")
    for key in ("fit", "memory_rates_per_s", "drift_cutoff_hz", "band_window_s"):
        assert fit.info.get(key) == full.info.get(key), key
    # the heights' models at the told speed and at the speed band term's
    assert len({k.rsplit("/", 1)[1] for k in fit.info["memory_rates_per_s"]
                if k.startswith("heights/")}) == 2
    bare = inverse.invert(measured, method="kalman", band_draws=0, band_parameters=False)
    forces = [c for c in bare.forces.data.columns if not c.startswith("std_")]
    pd.testing.assert_frame_equal(fit.forces.data[forces], bare.forces.data[forces])
    stds = fit.forces.data[[c for c in fit.forces.data.columns if c.startswith("std_")]]
    assert full.info["band"]["parameters"] and not fit.info["band"]["parameters"]
    assert float(stds.abs().to_numpy().max()) < 1e-9 * WagonParameters().static_wheel_load


def test_kalman_noise_draws_are_drawn_by_row():
    from inverse import kalman

    whole = kalman.row_normals((1, 2), 0, 20_000, 3)
    np.testing.assert_array_equal(kalman.row_normals((1, 2), 5_000, 9_000, 3),
                                  whole[5_000:14_000])
    assert abs(whole.std() - 1.0) < 0.02


def test_kalman_noise_draws_are_detrended_as_the_record_is():
    """The data lose the record's straight line (online: its first rows' mean) before the
    estimate; each noise draw loses its own, fitted to the whole record's draws, and a window
    of the record draws on its rows what the whole record draws there."""
    from inverse import kalman
    from inverse.inputs import detrend_linear

    n, seed = 20_000, (1, 2)
    whole = kalman.detrended_normals(seed, 0, n, 3, ("rows", n))
    np.testing.assert_allclose(whole, detrend_linear(kalman.row_normals(seed, 0, n, 3)),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(kalman.detrended_normals(seed, 5_000, 9_000, 3, ("rows", n)),
                               whole[5_000:14_000], rtol=0, atol=1e-12)
    bias = kalman.detrended_normals(seed, 0, n, 3, ("bias_rows", 3_000))
    np.testing.assert_allclose(bias[:3_000].mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(bias - kalman.row_normals(seed, 0, n, 3),
                               -np.broadcast_to(kalman.row_normals(seed, 0, 3_000, 3)
                                                .mean(axis=0), (n, 3)), atol=1e-12)
    assert kalman.detrended_normals(seed, 0, 10, 3, None).tolist() == \
        kalman.row_normals(seed, 0, 10, 3).tolist()
    # what was taken off: here (the method detrends), or told by the metadata (a window)
    assert kalman.record_trend({}, True, False, 500, 100) == ("rows", 500)
    assert kalman.record_trend({}, True, True, 500, 100) == ("bias_rows", 100)
    assert kalman.record_trend({}, False, False, 500, 100) is None
    told = {kalman.RECORD_DETREND_KEY: {"rows": 9000}}
    assert kalman.record_trend(told, False, False, 500, 100) == ("rows", 9000)
    for bad in ({"days": 3}, {"rows": 0}, {"rows": "many"}, {"rows": 9, "bias_rows": 3}, [1]):
        with pytest.raises(ScenarioError, match="record_detrend"):
            kalman.record_trend({kalman.RECORD_DETREND_KEY: bad}, False, False, 500, 100)


@pytest.mark.parametrize("online", [False, True])
def test_chunked_windows_are_told_what_the_record_lost(recording, tmp_path, monkeypatch,
                                                       online):
    """Every window of a chunked ``kalman`` (and its fit pass) is told the whole record's
    detrend (its rows, or online the rows of its bias), which its noise draws take off; the
    output's metadata does not keep it."""
    from inverse.registry import RECORD_DETREND_KEY

    path, measured = recording
    told = []
    real = streaming._invert

    def spy(signals, *args, **kwargs):
        told.append(signals.meta.get(RECORD_DETREND_KEY))
        return real(signals, *args, **kwargs)

    monkeypatch.setattr(streaming, "_invert", spy)
    res = streaming.invert_file(path, tmp_path / "k.parquet", method="kalman", chunk_s=6.0,
                                read_rows=3001, online=online, track_prior="off",
                                band_draws=1, band_parameters=False)
    assert res.windows >= 3 and len(told) > res.windows
    expect = ({"bias_rows": int(inverse.kalman.ONLINE_CALIBRATION_S * 1000)} if online
              else {"rows": len(measured.data)})
    assert all(t == expect for t in told)
    assert RECORD_DETREND_KEY not in Signals.read(res.path).meta


def test_a_long_record_fits_its_levels_on_the_search_blocks():
    """Over 65.5 s at 1 kHz the levels come from the likelihood search's 8 blocks, laid end
    to end in the calibration record with their own warm-ups."""
    from inverse import kalman

    n = 500_000
    rows = kalman.calibration_rows(n)
    segs = kalman.search_segments(n)
    assert rows.size == kalman.SEARCH_SAMPLES and rows[0] == 0 and rows[-1] == n - 1
    np.testing.assert_array_equal(rows[:8192], np.arange(segs[0][0].start, segs[0][0].stop))
    stitched = kalman.calibration_segments(rows.size, stitched=True)
    assert [s for _, s in stitched] == [s for _, s in segs]
    assert kalman.calibration_rows(kalman.SEARCH_SAMPLES) is None


@pytest.mark.parametrize("chunk_s", [0.0, -1.0, float("nan"), "60"])
def test_bad_chunk_sizes_are_refused_for_kalman(recording, tmp_path, chunk_s):
    path, _ = recording
    with pytest.raises(SignalError, match="chunk_s"):
        streaming.invert_file(path, tmp_path / "k.parquet", method="kalman", chunk_s=chunk_s)
    assert not (tmp_path / "k.parquet").exists()


def test_csv_in_blocks_equals_parquet(recording, tmp_path):
    path, measured = recording
    csv = tmp_path / "fra3.csv"
    measured.write(csv)
    a = streaming.invert_file(csv, tmp_path / "a.csv", method="simplified", chunk_s=3.0,
                              read_rows=1777)
    b = streaming.invert_file(path, tmp_path / "b.parquet", method="simplified", chunk_s=3.0)
    da, db = Signals.read(a.path), Signals.read(b.path)
    np.testing.assert_allclose(da.data.to_numpy(), db.data.to_numpy(), rtol=0, atol=1e-6 * 1e5)
    assert da.meta["inverse_method"] == "simplified"


def test_streaming_detrend_line_is_the_least_squares_line(tmp_path):
    """The first pass's running sums give the line scipy fits to the whole record."""
    from scipy import signal as sps

    rng = np.random.default_rng(3)
    n = 10_007
    a = 0.3 + 2e-5 * np.arange(n) + rng.standard_normal(n)
    df = pd.DataFrame({"time": np.arange(n) * 1e-3, "acc_carbody_z_b1l": a})
    path = tmp_path / "line.parquet"
    Signals(df, {"speed_kmh": 60.0}).write(path)
    fp = streaming.first_pass(path, ["acc_carbody_z_b1l"])
    a0, slope = fp.trend["acc_carbody_z_b1l"]
    np.testing.assert_allclose(a - (a0 + slope * np.arange(n)), sps.detrend(a), atol=1e-12)
    assert fp.rows == n and fp.dt == pytest.approx(1e-3)


def test_bogie_memory_decays_in_proportion_to_speed():
    """The slowest mode of the bogie model is the wheelsets' lateral creep mode: the creep
    damping is f / V and its decay rate k / c grows in proportion to V."""
    w = WagonParameters()
    s30, s60, s120 = (streaming.bogie_decay_rate(w, v / 3.6) for v in (30, 60, 120))
    assert s60 / s30 == pytest.approx(2.0, rel=0.05)
    assert s120 / s60 == pytest.approx(2.0, rel=0.05)


def test_overlap_covers_the_drift_highpass_settling(wagon):
    ov = streaming.overlaps("full2d", wagon, 60 / 3.6, {})
    fc = inverse.integration.drift_cutoff_hz(60 / 3.6, wagon.bounce_frequency)
    # exp(-zeta * 2 pi fc * t) = 1e-4 with zeta = 1/sqrt(2) at t = 2.07 / fc, less than the
    # end padding 3 / fc
    assert np.log(1e4) / (2 * np.pi * fc / np.sqrt(2)) == pytest.approx(2.07 / fc, rel=2e-3)
    assert ov.lag_s == pytest.approx(3.0 / fc)
    assert ov.lead_s >= ov.lag_s
    assert streaming.overlaps("full2d", wagon, 60 / 3.6, {"drift": "none"}).lag_s < 0.1


def test_a_bad_block_leaves_no_file(tmp_path, fra_run):
    sig = fra_run(duration_s=6.0)
    sig.data.loc[5000, "acc_carbody_z_b1l"] = np.nan
    src = tmp_path / "bad.parquet"
    sig.write(src)
    dst = tmp_path / "out.parquet"
    with pytest.raises(SignalError, match="acc_carbody_z_b1l"):
        streaming.invert_file(src, dst, method="rigidbody", chunk_s=1.0, read_rows=500)
    assert list(tmp_path.iterdir()) == [src]


def test_a_method_without_derived_overlaps_is_inverted_whole(tmp_path, fra_run, monkeypatch):
    sig = fra_run(duration_s=4.0)
    src = tmp_path / "k.parquet"
    sig.write(src)
    monkeypatch.setattr(streaming, "chunked", lambda method: method == "rigidbody")
    res = streaming.invert_file(src, tmp_path / "out.parquet", method="kalman", chunk_s=1.0)
    assert res.windows == 1 and any("inverted whole" in w for w in res.warnings)
    whole = inverse.invert(sig, method="kalman").forces.data
    np.testing.assert_allclose(Signals.read(res.path).data.to_numpy(), whole.to_numpy(),
                               rtol=0, atol=1e-6 * WagonParameters().static_wheel_load)


def test_a_record_held_whole_that_would_exhaust_memory_is_refused_first(tmp_path, fra_run,
                                                                        monkeypatch, capsys):
    """A method inverted whole (no derived overlap), or a file read with --layout: the record's
    working memory is checked against the machine's before anything is read or written."""
    from validation import resources
    from validation.cli import main

    sig = fra_run(duration_s=4.0)
    src = tmp_path / "k.parquet"
    sig.write(src)
    monkeypatch.setattr(resources, "available_memory", lambda: 3e8)
    monkeypatch.setattr(streaming, "chunked", lambda method: method == "equilibrium")
    with pytest.raises(resources.ResourceError, match=r"rows inverted whole .* method "
                                                       r"rigidbody: above the limit"):
        streaming.invert_file(src, tmp_path / "out.parquet", method="rigidbody")
    code = main(["invert", str(src), "--layout", "layout_paper", "--method", "rigidbody",
                 "--out", str(tmp_path / "lay.parquet")])
    err = capsys.readouterr().err
    assert code == 2 and "a file read with --layout" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == [src]


def test_a_chunk_that_would_exhaust_memory_is_refused_first(tmp_path, fra_run, monkeypatch,
                                                            capsys):
    """--chunk-s sets the rows a window holds whole: a chunk far beyond the default (an hour,
    to invert a long record "at once") asked for many times the memory there is, unchecked.
    Refused before any pass, naming chunk_s and the longest chunk that fits; the default chunk
    of the same record runs."""
    from validation import resources
    from validation.cli import main

    sig = fra_run(duration_s=120.0)
    src = tmp_path / "k.parquet"
    sig.write(src)
    per_row = resources.INVERSE_BYTES_PER_ROW["kalman"]
    # room for 60 s at 1 kHz: the default chunk and its overlaps fit, 120 s does not
    avail = (resources.BASE_BYTES + 60_000 * per_row) / resources.MEMORY_FRACTION
    monkeypatch.setattr(resources, "available_memory", lambda: avail)
    code = main(["invert", str(src), "--method", "kalman", "--chunk-s", "120",
                 "--out", str(tmp_path / "p.parquet")])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err, err
    assert "chunk_s = 120 s" in err and "above the limit" in err, err
    assert "chunk_s of at most 60 s" in err, err
    assert list(tmp_path.iterdir()) == [src]
    res = streaming.invert_file(src, tmp_path / "d.parquet", method="kalman", band_draws=0,
                                band_parameters=False)
    assert res.rows == len(sig.data)


@pytest.mark.slow
def test_kalman_chunked_equals_whole_file_on_a_class_3_truth_run(tmp_path):
    """The truth model (elasto-plastic wedges) on 600 m of an FRA class 3 track at 60 km/h:
    stick-slip wedges, every sensor; windows inside the record, a seam on the largest peak."""
    import forward
    from scenarios.runs import parse_run
    from validation.pipeline import measured_inputs

    run = parse_run({"name": "c3", "speed_kmh": 60.0, "output_rate_hz": 1000.0,
                     "track": {"kind": "fra", "fra_class": 3, "length_m": 600.0, "seed": 7},
                     "detail": {"wedge_law": "elastoplastic"}}, where="test")
    sig = measured_inputs(run.build_sensors().apply(forward.simulate(run)))
    path = tmp_path / "c3.parquet"
    sig.write(path)
    worst, at_seam = _worst_seam_error((path, sig), tmp_path, "kalman")
    assert worst < TOLERANCE
    assert at_seam < TOLERANCE


def test_decimator_fed_in_blocks_equals_the_whole_record():
    from inverse.registry import Decimator, decimate

    x = np.random.default_rng(3).standard_normal((10_007, 3))
    d = Decimator(20, 3)
    for lo in range(0, len(x), 3001):
        d.add(x[lo:lo + 3001])
    np.testing.assert_allclose(d.result(), decimate(x, 20), rtol=0, atol=1e-12)
    assert decimate(x, 20).shape == (501, 3)              # rows 0, 20, … 10 000
    np.testing.assert_array_equal(decimate(x, 1), x)


@pytest.mark.parametrize("m", [1, 20])
def test_decimator_holds_its_rows_not_the_blocks_it_was_fed(m):
    """What the decimator keeps is 1 / m of what it is fed, whatever the record's length: a
    view of every m-th row kept the whole filtered block alive (a 2-hour record's first pass
    held 0.66 GB of blocks for 35 MB of rows)."""
    from inverse.registry import Decimator

    d = Decimator(m, 3)
    blocks = [np.random.default_rng(i).standard_normal((6000, 3)) for i in range(4)]
    for b in blocks:
        d.add(b)
    held = [a for a in d._out]
    assert all(a.base is None for a in held)              # each owns its rows only
    assert sum(a.nbytes for a in held) == 4 * 6000 // m * 3 * 8
    blocks[0][:] = 0.0                                    # the caller's block reused
    assert np.any(d.result()[0] != 0.0)


def test_kalman_chunked_fits_the_drift_the_whole_file_fits(recording, tmp_path):
    """A 0.02 m/s² drift on every accelerometer: the whole-file inversion fits it on the
    record at 50 Hz, a chunked one on the same 50 Hz record gathered by its first pass while it
    reads; both find it, and the same."""
    from scenarios.sensors import SensorModel

    path, measured = recording
    drifting = SensorModel(drift_rms=0.02, seed=5).apply(measured)
    drifting = Signals(drifting.data, {k: v for k, v in drifting.meta.items()
                                       if k != "sensors"})
    src = tmp_path / "drift.parquet"
    drifting.write(src)
    whole = inverse.invert(drifting, method="kalman", band_draws=0, band_parameters=False)
    assert whole.info["drift_rms_m_s2"] == pytest.approx(0.02)
    assert sum("the accelerometers drift: 0.02 m/s²" in w for w in whole.info["warnings"]) == 1
    res = streaming.invert_file(src, tmp_path / "k.parquet", method="kalman", chunk_s=30.0,
                                band_draws=0, band_parameters=False)
    assert Signals.read(res.path).meta["kalman_fit"]["drift_rms"] == whole.info[
        "drift_rms_m_s2"]


@pytest.fixture(scope="module")
def braking_recording(tmp_path_factory, fra_run):
    """The 24 s record with a ``speed_kmh`` column falling from 66 to 54 km/h (the equality
    of chunked and whole needs no consistent physics)."""
    measured = fra_run(duration_s=24.0)
    data = measured.data.copy()
    data["speed_kmh"] = np.linspace(66.0, 54.0, len(data))
    sig = Signals(data, dict(measured.meta))
    path = tmp_path_factory.mktemp("braking") / "braking.parquet"
    sig.write(path)
    return path, sig


@pytest.mark.parametrize("method, options", [("rigidbody", {}), ("equilibrium", {}),
                                             ("kalman", {"track_prior": "off"})])
def test_a_varying_speed_is_read_per_sample_window_by_window(braking_recording, tmp_path,
                                                             method, options):
    """A braking record chunked equals it whole: each window reads the speed per sample
    and the record's mean and slowest speed (not its own). It was inverted at the mean speed,
    which for equilibrium is another force (its drift high-pass is set by the slowest speed);
    rigidbody (the creepages at the mean speed) and kalman with axleboxes (the rail band at
    the mean speed) do not read the speed per sample; kalman's delay line without axleboxes:
    ``test_kalman_delay_line_window_on_the_record_grid``."""
    worst, at_seam = _worst_seam_error(braking_recording, tmp_path, method, **options)
    assert worst < TOLERANCE
    assert at_seam < TOLERANCE
    assert "record_speed" not in Signals.read(tmp_path / f"{method}.parquet").meta
    if method != "equilibrium":
        return
    path, sig = braking_recording
    whole = inverse.invert(sig, method=method, **options)
    mean_only = Signals(sig.data.drop(columns="speed_kmh"),
                        {**sig.meta, "speed_kmh": float(sig["speed_kmh"].mean())})
    other = inverse.invert(mean_only, method=method, **options).forces.data
    q0 = WagonParameters().static_wheel_load
    differs = np.abs(other.to_numpy()[:, 1:] - whole.forces.data.to_numpy()[:, 1:]).max() / q0
    assert differs > 10 * TOLERANCE        # the speed per sample matters to this method


@pytest.mark.slow
def test_kalman_delay_line_window_on_the_record_grid(tmp_path, fra_run):
    """Without axleboxes kalman carries the leading wheelset's rail to the trailing one on the
    distance run: a window of a braking record is resampled at the whole record's instants
    (from the distance at its first row), so chunked equals whole. The delay line's memory
    (the rails at the frequencies the sideframe's mean of two wheelsets cannot see) sets
    overlaps of ~80 s: a 200 s record."""
    measured = fra_run(duration_s=200.0)
    data = measured.data.drop(columns=[c for c in measured.data if c.startswith("acc_axlebox")])
    data["speed_kmh"] = np.linspace(66.0, 54.0, len(data))
    sig = Signals(data, dict(measured.meta))
    path = tmp_path / "braking200.parquet"
    sig.write(path)
    q0 = WagonParameters().static_wheel_load
    whole = inverse.invert(sig, method="kalman", track_prior="off").forces.data
    res = streaming.invert_file(path, tmp_path / "out.parquet", method="kalman",
                                chunk_s=13.0, track_prior="off")
    assert res.windows >= 3 and res.overlap.lead_s > 30.0
    chunked = Signals.read(res.path).data
    diff = np.abs(chunked.to_numpy()[:, 1:] - whole.to_numpy()[:, 1:]) / q0
    assert diff.max() < TOLERANCE


def test_a_warning_of_every_window_is_given_once_with_its_count(recording, tmp_path):
    """The synthetic record's car body does not follow its sideframes (a check judged again in
    every window, with its own percentage): one warning per bogie, saying how many more
    windows had it; bogie 1 and bogie 2 stay apart."""
    path, _ = recording
    res = streaming.invert_file(path, tmp_path / "w.parquet", method="rigidbody", chunk_s=4.0)
    assert res.windows >= 5
    for b in (1, 2):
        found = [w for w in res.warnings if w.startswith(f"bogie {b}: the car body does not")]
        assert len(found) == 1, res.warnings
        assert "more)" in found[0]


@pytest.mark.parametrize("command", ["compare", "calibrate"])
def test_commands_that_read_whole_refuse_what_would_exhaust_memory(tmp_path, fra_run,
                                                                   monkeypatch, capsys,
                                                                   command):
    """compare and calibrate hold their files whole: checked before anything is read."""
    from validation import resources
    from validation.cli import main

    sig = fra_run(duration_s=4.0)
    src = tmp_path / "k.parquet"
    sig.write(src)
    monkeypatch.setattr(resources, "available_memory", lambda: 3.3e8)
    args = ([command, str(src), str(src)] if command == "compare" else
            [command, str(src), "--out", str(tmp_path / "w.toml")])
    code = main(args)
    err = capsys.readouterr().err
    assert code == 2 and "above the limit" in err and "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == [src]


def test_wheel_lifts_are_summed_over_the_whole_record():
    """A chunked record's lift warning is the record's (its first lift, its total time in the
    air, over every window's kept rows), not the first window's alone."""
    from scenarios import channels as ch

    s = streaming._Summary(1e5)
    t = np.arange(10) * 1e-3
    for k, lifted in enumerate(([2, 3], [], [5])):
        q = np.full(10, 5e4)
        q[lifted] = 0.0
        df = pd.DataFrame({"time": t + 0.01 * k, **{c: np.full(10, 5e4) for c in ch.FORCE_WR_Z}})
        df["force_wr_z_w2r"] = q
        s.add(df)
    (w,) = s.lift_warnings()
    assert w == ("a wheel unloads completely (predicted wheel load 0: the wheel lifts): w2r from "
                 "0.002 s, 0.003 s in all")


def test_jittered_stamps_are_read_on_the_record_grid_whole_and_chunked(tmp_path, fra_run):
    """Stamps jittered within 0.9 % of a step (the record's ends exact) pass the whole-file
    check; a window judged on its own grid (through its own first and last stamps, here both
    0.9 % late) saw its other stamps 1.8 % off and refused them. Chunked, the windows are read
    at the whole record's step: the forces equal the whole file's, on the input's own stamps."""
    sig = fra_run(duration_s=12.0)
    t = sig.data["time"].to_numpy()
    dt = float(t[1] - t[0])
    jitter = 0.009 * dt * np.where(np.arange(t.size) % 2 == 0, 1.0, -1.0)
    jitter[[0, -1]] = 0.0
    sig.data["time"] = t + jitter
    path = tmp_path / "jittered.parquet"
    sig.write(path)
    whole = inverse.invert(Signals.read(path), method="rigidbody").forces.data
    res = streaming.invert_file(path, tmp_path / "out.parquet", method="rigidbody",
                                chunk_s=2.0, read_rows=1501)
    assert res.windows >= 3
    chunked = Signals.read(res.path).data
    np.testing.assert_array_equal(chunked["time"].to_numpy(), sig.data["time"].to_numpy())
    np.testing.assert_array_equal(whole["time"].to_numpy(), sig.data["time"].to_numpy())
    q0 = WagonParameters().static_wheel_load
    assert np.abs(chunked.to_numpy()[:, 1:] - whole.to_numpy()[:, 1:]).max() / q0 < TOLERANCE
    # 1.1 % of a step: refused, by both, with the same message
    sig.data["time"] = t + jitter * 1.1 / 0.9
    sig.write(path)
    with pytest.raises(SignalError) as by_whole:
        inverse.invert(Signals.read(path), method="rigidbody")
    with pytest.raises(SignalError) as by_chunks:
        streaming.invert_file(path, tmp_path / "out2.parquet", method="rigidbody", chunk_s=2.0,
                              read_rows=1501)
    assert str(by_chunks.value) == f"{path}: {by_whole.value}"
    assert "0.011 of a step" in str(by_whole.value) and not (tmp_path / "out2.parquet").exists()


def test_a_metadata_sample_rate_the_time_column_contradicts_is_warned_of_once(tmp_path,
                                                                             fra_run):
    """``sample_rate_hz = 500`` on a 1 kHz time column was ignored in silence (nothing reads
    it): warned of once, whole and chunked alike, and the forces' file states its own rate."""
    sig = fra_run(duration_s=8.0)
    for stated, warned in ((500.0, True), (1000.0, False), (1000.5, False)):
        sig.meta["sample_rate_hz"] = stated
        path = tmp_path / "in.parquet"
        sig.write(path)
        whole = inverse.invert(Signals.read(path), method="rigidbody")
        res = streaming.invert_file(path, tmp_path / "out.parquet", method="rigidbody",
                                    chunk_s=2.0)
        assert res.windows >= 3
        for warnings in (whole.warnings, res.warnings):
            said = [w for w in warnings if "sample_rate_hz" in w]
            assert len(said) == (1 if warned else 0), warnings
        if warned:
            assert [w for w in whole.warnings if "sample_rate_hz" in w] == \
                [w for w in res.warnings if "sample_rate_hz" in w]
            assert "sample_rate_hz = 500 disagrees with the time column's 1000 Hz" in said[0]
        assert whole.forces.meta["sample_rate_hz"] == pytest.approx(1000.0)
        assert Signals.read(res.path).meta["sample_rate_hz"] == pytest.approx(1000.0)
