"""``wagon-inverse track``."""
import pandas as pd
import pytest

from validation.cli import main


@pytest.mark.parametrize("name, depth", [("case1", -0.020), ("case2", -0.010)])
def test_track_command_writes_the_paper_cases(tmp_path, name, depth):
    out, png = tmp_path / "t.csv", tmp_path / "t.png"
    assert main(["track", name, "--out", str(out), "--plot", str(png)]) == 0
    df = pd.read_csv(out)
    assert list(df.columns) == ["distance_m", "left_m", "right_m"]
    assert df.left_m.min() == pytest.approx(depth, abs=1e-4)
    assert png.stat().st_size > 1000


def test_track_command_random_class_is_seeded(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    for p in (a, b):
        assert main(["track", "class3", "--length-m", "200", "--seed", "4", "--out", str(p)]) == 0
    assert a.read_text() == b.read_text()


def test_track_command_reads_a_run_file(tmp_path):
    run = tmp_path / "r.toml"
    run.write_text('[track]\nkind = "case1"\ndepth_mm = 5.0\n')
    out = tmp_path / "t.csv"
    assert main(["track", str(run), "--out", str(out)]) == 0
    assert pd.read_csv(out).left_m.min() == pytest.approx(-0.005, abs=1e-5)


@pytest.mark.parametrize("args", [["class9"], ["nothing.toml"], ["case1", "--dx-m", "0"]])
def test_track_command_bad_input_exits_nonzero_and_writes_nothing(tmp_path, capsys, args):
    out = tmp_path / "t.csv"
    assert main(["track", *args, "--out", str(out)]) == 2
    assert "error" in capsys.readouterr().err
    assert not out.exists()


def test_help_explains_units(capsys):
    with pytest.raises(SystemExit):
        main(["track", "--help"])
    assert "[m" in capsys.readouterr().out
