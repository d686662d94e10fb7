"""``wagon-inverse simulate``: writes a readable run file, rejects bad input with exit code 2
and writes nothing when it fails."""
import numpy as np
import pytest

import forward.simulation
from scenarios import channels
from scenarios.signals import Signals
from validation.cli import main


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_cli_simulate_writes_a_readable_run_file(tmp_path, suffix, capsys):
    out = tmp_path / f"run{suffix}"
    rc = main(["simulate", "case1", "--duration-s", "0.3", "--speed-kmh", "40", "--out",
               str(out)])
    assert rc == 0 and out.is_file()
    sig = Signals.read(out)
    assert list(sig.columns) == list(channels.ALL)
    assert sig.check_time_base() == pytest.approx(1e-3)
    assert sig.meta["speed_kmh"] == 40.0 and sig.meta["scenario"] == "case1"
    assert np.all(np.isfinite(sig.data.to_numpy()))
    assert "wrote" in capsys.readouterr().out


def test_cli_simulate_empty_wagon_and_step(tmp_path):
    out = tmp_path / "empty.parquet"
    assert main(["simulate", "case2", "--load", "empty", "--step-s", "1e-3", "--duration-s",
                 "0.2", "--out", str(out)]) == 0
    sig = Signals.read(out)
    assert sig.meta["load"] == "empty" and sig.meta["step_s"] == 1e-3
    assert sig["force_wr_z_w1l"][0] == pytest.approx(sig.meta["static_wheel_load_N"], rel=1e-3)


@pytest.mark.parametrize("args", [
    ["case1", "--speed-kmh", "-5"],
    ["case1", "--speed-kmh", "500"],
    ["case1", "--step-s", "0"],
    ["no_such_case"],
])
def test_cli_simulate_rejects_bad_input(tmp_path, args, capsys):
    out = tmp_path / "bad.parquet"
    assert main(["simulate", *args, "--out", str(out)]) == 2
    assert "error" in capsys.readouterr().err
    assert not out.exists()


def test_cli_simulate_rejects_an_unknown_file_type(tmp_path):
    out = tmp_path / "run.txt"
    assert main(["simulate", "case1", "--duration-s", "0.1", "--out", str(out)]) == 2
    assert not out.exists()


def test_cli_simulate_rejects_an_unknown_load_state(tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "case1", "--load", "heavy", "--out", str(tmp_path / "x.parquet")])
    assert exc.value.code != 0


def test_diverging_run_writes_nothing(tmp_path, monkeypatch, capsys):
    # a watchdog of 2 mm: the wheels follow the 20 mm dip, so the run "diverges" on entering it
    detail = forward.simulation.ModelDetail
    monkeypatch.setattr(forward.simulation, "ModelDetail",
                        lambda: detail(divergence_displacement=0.002))
    out = tmp_path / "run.parquet"
    assert main(["simulate", "case1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "SimulationError" in err and "diverged at t =" in err
    assert not out.exists() and not list(tmp_path.iterdir())
