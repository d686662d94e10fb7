"""The Signals table and its files."""
import numpy as np
import pandas as pd
import pytest

from scenarios.errors import SignalError
from scenarios.signals import Signals


def make(n=100, fs=1000.0, **cols):
    t = np.arange(n) / fs
    data = {"time": t, "acc_carbody_z_b1l": np.sin(t), **cols}
    return Signals(pd.DataFrame(data), {"speed_kmh": 60.0, "scenario": "x"})


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_round_trip_keeps_columns_and_metadata(tmp_path, suffix):
    s = make(force_wr_z_w1l=np.full(100, 1.27e5))
    p = s.write(tmp_path / f"run{suffix}")
    r = Signals.read(p)
    assert r.columns == s.columns and r.meta == s.meta
    np.testing.assert_allclose(r["force_wr_z_w1l"], 1.27e5)
    assert r.sample_rate == pytest.approx(1000.0)


def test_write_leaves_no_temporary_files(tmp_path):
    make().write(tmp_path / "run.parquet")
    assert [p.name for p in tmp_path.iterdir()] == ["run.parquet"]


def test_unknown_column_name_is_an_error():
    with pytest.raises(SignalError, match="acc_body_z"):
        make(acc_body_z=np.zeros(100))


def test_missing_time_is_an_error():
    with pytest.raises(SignalError, match="time"):
        Signals(pd.DataFrame({"acc_carbody_z_b1l": [0.0]}))


def test_require_names_missing_and_non_finite_columns():
    s = make()
    with pytest.raises(SignalError, match="acc_sideframe_z_b1l.*missing"):
        s.require(["acc_sideframe_z_b1l"])
    s.data.loc[5, "acc_carbody_z_b1l"] = np.nan
    with pytest.raises(SignalError, match="acc_carbody_z_b1l.*non-finite.*row 5"):
        s.require(["acc_carbody_z_b1l"])


def test_time_base_checks():
    s = make()
    assert s.check_time_base(min_rate_hz=500) == pytest.approx(1e-3)
    with pytest.raises(SignalError, match="too low"):
        s.check_time_base(min_rate_hz=2000)
    s.data.loc[50, "time"] += 3e-4
    with pytest.raises(SignalError, match="not uniform.*row 50.*0.3 of a step late.*1 %"):
        s.check_time_base()
    s.data.loc[50, "time"] = 0.0
    with pytest.raises(SignalError, match="must increase"):
        s.check_time_base()


def _jittered(n=4000, fs=1000.0, jitter_s=1e-6, seed=0):
    rng = np.random.default_rng(seed)
    return np.arange(n) / fs + rng.uniform(-jitter_s, jitter_s, n)


def _verdict(t, blocks=None):
    """The step or the message of the check fed ``t`` whole (``blocks`` None) or in blocks of
    those sizes."""
    from scenarios.signals import TimeBaseCheck

    check = TimeBaseCheck("rec")
    try:
        for part in (np.split(t, np.cumsum(blocks)[:-1]) if blocks else [t]):
            check.add(part)
        return check.finish()
    except SignalError as exc:
        return str(exc)


@pytest.mark.parametrize("case, expect", [
    ("jitter 1 us", None),             # a logger's stamps at 1 kHz: refused before
    ("jitter 4 us", None),             # within 0.5 % of a step: always passes
    ("jitter 200 us", "0.01 of a step (1 %)"),
    ("gap", "a gap of 0.002 s (2 steps"),
    ("repeated", "does not increase at row 2000 (1.999 s, then 1.999 s)"),
    ("reversed", "does not increase at row 1"),
    ("rate change", "not uniform: row"),
    ("slow drift", "not uniform: row"),  # 1 kHz to 1.01 kHz over the record: a drifting clock
])
def test_jittered_stamps_pass_and_gaps_repeats_and_other_rates_do_not(case, expect):
    n = 4000
    t = {"jitter 1 us": lambda: _jittered(n, jitter_s=1e-6),
         "jitter 4 us": lambda: _jittered(n, jitter_s=4e-6),
         "jitter 200 us": lambda: _jittered(n, jitter_s=2e-4),
         "gap": lambda: np.delete(np.arange(n + 1) / 1e3, 1500),
         "repeated": lambda: np.insert(np.arange(n - 1) / 1e3, 2000, 1.999),
         "reversed": lambda: np.arange(n)[::-1] / 1e3,
         "rate change": lambda: np.concatenate([np.arange(2000) / 1e3,
                                                1.999 + np.arange(1, n - 1999) / 500.0]),
         "slow drift": lambda: np.cumsum(np.linspace(1e-3, 1e-3 / 1.01, n)),
         }[case]()
    whole = _verdict(t)
    blocks = _verdict(t, blocks=[1, 999, 37, 1500, n - 2537])   # block by block, as chunked
    assert whole == blocks                   # the same verdict and message either way
    if expect is None:
        assert whole == pytest.approx(1e-3, rel=1e-5)
        s = Signals(pd.DataFrame({"time": t, "acc_carbody_z_b1l": np.zeros(n)}))
        assert s.check_time_base() == whole
    else:
        assert isinstance(whole, str) and expect in whole, whole
        assert whole.startswith("rec: column 'time'")


def test_speed_from_metadata_or_column():
    s = make()
    assert s.speed_kmh == 60.0
    s2 = Signals(s.data.assign(speed_kmh=40.0), {})
    assert s2.speed_kmh == 40.0
    with pytest.raises(SignalError, match="speed_kmh is missing"):
        _ = Signals(s.data, {}).speed_kmh
    with pytest.raises(SignalError, match="speed_kmh = -3"):
        _ = Signals(s.data, {"speed_kmh": -3}).speed_kmh


def test_unreadable_file_is_an_error(tmp_path):
    p = tmp_path / "run.parquet"
    p.write_bytes(b"not parquet")
    with pytest.raises(SignalError, match="cannot read"):
        Signals.read(p)
    with pytest.raises(SignalError, match="unknown file type"):
        make().write(tmp_path / "run.xlsx")


def _time_as(kind: str, t: np.ndarray):
    if kind == "datetime":
        return pd.Timestamp("2026-01-01") + pd.to_timedelta(t, unit="s")
    return pd.to_timedelta(t, unit="s")


@pytest.mark.parametrize("kind, word", [("datetime", "date-time"), ("duration", "duration")])
def test_a_date_time_or_duration_time_column_is_named_so_whole_and_chunked(tmp_path, kind,
                                                                          word):
    """A Parquet ``timestamp``/``duration`` time column (and a CSV of date text) said "has 2
    samples: need at least 3" on a 4486-row file; read whole and read block by block it is
    the same one line naming the column and what it must be."""
    from validation import streaming

    s = make(n=400)
    s.data["time"] = _time_as(kind, s.data["time"].to_numpy())
    p = tmp_path / "run.parquet"
    s.data.to_parquet(p)
    messages = []
    for read in (lambda: Signals.read(p),
                 lambda: list(streaming.iter_blocks(p, ["time", "acc_carbody_z_b1l"], rows=64)),
                 lambda: Signals.time_extent(p)):
        with pytest.raises(SignalError) as err:
            read()
        messages.append(str(err.value))
    assert len(set(messages)) == 1, messages
    assert "column 'time'" in messages[0] and word in messages[0]
    assert "seconds as numbers" in messages[0] and "samples" not in messages[0]
    with pytest.raises(SignalError, match=f"column 'time' is a {word} column"):
        Signals(s.data, s.meta).check_time_base()         # a table made in code
    if kind == "datetime":          # the same in a CSV: date text in its time column
        c = tmp_path / "run.csv"
        s.data.to_csv(c, index=False)
        for read in (lambda: Signals.read(c),
                     lambda: list(streaming.iter_blocks(c, ["time", "acc_carbody_z_b1l"]))):
            with pytest.raises(SignalError, match=r"column 'time', row 0: '2026-01-01 "
                                                  r"00:00:00.000'.* seconds as numbers"):
                read()


def test_a_layout_file_with_a_date_time_column_is_named_so(tmp_path):
    from scenarios.layout import SensorLayout

    layout = SensorLayout.from_dict({"accelerometer": [
        {"body": "carbody", "position_m": [0.0, 0.0, 0.7],
         "axes": [{"column": "a1", "direction": "+z"}]}]})
    t = np.arange(200) / 1000.0
    df = pd.DataFrame({"time": _time_as("datetime", t), "a1": np.sin(t)})
    with pytest.raises(SignalError, match="rec: column 'time' is a date-time column"):
        layout.apply(df, where="rec")
    df = pd.DataFrame({"time": t, "a1": ["x"] * 200})
    with pytest.raises(SignalError, match="rec: column 'a1', row 0: 'x' is not a number"):
        layout.apply(df, where="rec")


def test_a_boolean_column_is_refused_naming_it_whole_chunked_and_in_code(tmp_path):
    """A channel of true/false was read as 0 and 1 (a car-body lateral channel of booleans
    passed, warned of as "clipped" at most)."""
    from inverse.api import _require
    from validation import streaming

    s = make(n=400)
    s.data["acc_carbody_y_b1"] = s.data["acc_carbody_z_b1l"] > 0.1
    p = tmp_path / "run.parquet"
    s.data.to_parquet(p)
    c = tmp_path / "run.csv"
    s.data.to_csv(c, index=False)                    # True/False, read back as booleans
    for path in (p, c):
        for read in (lambda: Signals.read(path),
                     lambda: list(streaming.iter_blocks(path, list(s.data.columns)))):
            with pytest.raises(SignalError, match=f"{path}: column 'acc_carbody_y_b1' holds "
                                                  "booleans .*numbers in m/s², not booleans"):
                read()
    with pytest.raises(SignalError, match="^column 'acc_carbody_y_b1' holds booleans"):
        _require(s, ["acc_carbody_z_b1l", "acc_carbody_y_b1"])    # a table made in code
