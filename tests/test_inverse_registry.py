"""The registry of inverse methods, their typed options, the Inputs object and the CLI flags built
from the options."""
import dataclasses
import threading

import numpy as np
import pytest

import inverse
from inverse import registry
from inverse.options import Options
from scenarios import channels as ch
from scenarios.errors import ScenarioError
from scenarios.wagon import WagonParameters
from validation.cli import main


def test_one_list_of_methods_in_the_paper_s_order():
    assert inverse.METHODS[:3] == ("full2d", "simplified", "simplified_nominal")
    assert set(inverse.METHODS) == {"full2d", "simplified", "simplified_nominal", "rigidbody", "kalman",
                                    "equilibrium"}
    for name in inverse.METHODS:
        m = inverse.get(name)
        assert m.name == name and m.summary and m.required
        assert issubclass(m.options, Options)


def test_every_option_is_typed_documented_and_frozen():
    for name in inverse.METHODS:
        cls = inverse.options_of(name)
        opts = cls()
        with pytest.raises(dataclasses.FrozenInstanceError):
            opts.lowpass_hz = 5.0
        for d in cls.describe():
            assert d["kind"] in ("float", "int", "bool", "str") and d["doc"], d
            if d["kind"] == "str":
                assert d["default"] in d["choices"]


@pytest.mark.parametrize("method, option", [
    ("simplified", "integrator"), ("simplified", "warp"), ("full2d", "detrend"),
    ("equilibrium", "step_s"), ("rigidbody", "eq13_static"), ("full2d", "bolster_compliance"),
])
def test_an_option_that_does_not_apply_is_named(method, option, quiet_run):
    default = {d["name"]: d["default"] for n in inverse.METHODS
               for d in inverse.options_of(n).describe()}[option]
    with pytest.raises(ScenarioError, match=f"option '{option}': does not apply to method "
                                            f"'{method}'"):
        inverse.invert(quiet_run(), method, **{option: default})


def test_variant_is_the_base_method_with_other_defaults(quiet_run):
    sig = quiet_run()
    nominal = inverse.invert(sig, "simplified_nominal")
    explicit = inverse.invert(sig, "simplified", eq13_static="nominal")
    for c in ch.FORCE_WR_Z:
        np.testing.assert_array_equal(nominal.forces[c], explicit.forces[c])
    # at rest the nominal static part gives the static wheel load (an independent number)
    np.testing.assert_allclose(nominal.forces["force_wr_z_w1l"][-1],
                               WagonParameters().static_wheel_load, rtol=1e-3)


def test_registry_refuses_a_name_declared_twice(monkeypatch):
    import types

    from inverse import methods

    dup = types.ModuleType("inverse.methods.zz_dup")
    dup.METHODS = (inverse.get("simplified"),)
    monkeypatch.setitem(__import__("sys").modules, "inverse.methods.zz_dup", dup)
    real = __import__("pkgutil").iter_modules

    def fake(path):
        yield from real(path)
        yield types.SimpleNamespace(name="zz_dup")

    monkeypatch.setattr(registry.pkgutil, "iter_modules", fake)
    with pytest.raises(RuntimeError, match="'simplified' declared twice"):
        registry._discover()
    assert methods  # the package itself is untouched


def test_no_hidden_state_two_threads_give_the_sequential_results(quiet_run):
    """Inputs are extracted per call (no module-level cache keyed by id()): two tables inverted
    at the same time in two threads give what each gives alone."""
    rng = np.random.default_rng(1)
    tables = []
    for k in range(2):
        sig = quiet_run()
        for c in ch.ACC_CARBODY_Z:
            sig.data[c] = 0.2 * (k + 1) * np.sin(np.arange(len(sig.data)) * 0.01 * (k + 1)) + \
                0.01 * rng.standard_normal(len(sig.data))
        tables.append(sig)
    alone = [inverse.invert(s, "simplified").forces["force_wr_z_w1l"] for s in tables]
    out = [None, None]

    def work(i):
        for _ in range(3):
            out[i] = inverse.invert(tables[i], "simplified").forces["force_wr_z_w1l"]

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(alone, out):
        np.testing.assert_array_equal(a, b)
    assert not np.allclose(alone[0], alone[1])
    assert not any(isinstance(v, dict) and v and all(isinstance(k, int) for k in v)
                   for v in vars(inverse.api).values())


def test_inputs_hold_only_the_method_s_columns(quiet_run):
    spec, opts, inputs, wagon, _ = inverse.prepare(quiet_run(), "simplified")
    assert set(inputs.columns) == set(ch.ACC_CARBODY_Z + ch.TRACK_Z)
    assert inputs.block(ch.TRACK_Z).shape == (inputs.n, 8)
    with pytest.raises(TypeError):
        inputs.columns["acc_carbody_z_b1l"] = np.zeros(inputs.n)


def test_sensor_height_comes_from_the_argument_the_metadata_or_the_default(quiet_run):
    sig = quiet_run()
    assert inverse.prepare(sig, "rigidbody")[2].carbody_sensor_height_m == \
        ch.CARBODY_SENSOR_HEIGHT_M
    sig.meta["carbody_sensor_height_m"] = 1.1
    assert inverse.prepare(sig, "rigidbody")[2].carbody_sensor_height_m == 1.1
    assert inverse.prepare(sig, "rigidbody", carbody_sensor_height_m=0.4)[
        2].carbody_sensor_height_m == 0.4
    sig.meta["carbody_sensor_height_m"] = -3
    with pytest.raises(ScenarioError, match="metadata carbody_sensor_height_m = -3"):
        inverse.prepare(sig, "rigidbody")


def test_cli_has_a_flag_for_every_option_of_every_method(capsys):
    from validation.commands.invert import method_flags

    flags = method_flags()
    names = {d["name"] for m in inverse.METHODS for d in inverse.options_of(m).describe()}
    assert set(flags) == names
    with pytest.raises(SystemExit):
        main(["invert", "--help"])
    text = capsys.readouterr().out
    for spec in flags.values():
        assert spec["flag"] in text
    assert "--lowpass-hz" in text and "--eq13-static" in text and "--no-creep" in text


def test_cli_option_reaches_the_method(tmp_path, quiet_run, capsys):
    import json

    run = tmp_path / "run.csv"
    quiet_run().write(run)
    out, info = tmp_path / "pred.csv", tmp_path / "info.json"
    assert main(["invert", str(run), "--method", "simplified", "--eq13-static", "nominal",
                 "--lowpass-hz", "40", "--no-detrend", "--out", str(out),
                 "--info", str(info)]) == 0
    opts = json.loads(info.read_text())["options"]
    assert opts == {"eq13_static": "nominal", "lowpass_hz": 40.0, "detrend": False}


def test_cli_flag_of_another_method_is_refused(tmp_path, quiet_run, capsys):
    run = tmp_path / "run.csv"
    quiet_run().write(run)
    out = tmp_path / "pred.csv"
    assert main(["invert", str(run), "--method", "simplified", "--integrator", "newmark",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--integrator: does not apply to method 'simplified'" in err
    assert "Traceback" not in err and not out.exists()


def test_the_chunker_reads_each_method_s_streaming_from_its_entry():
    """No method name in validation/streaming.py: the default chunk, the chunked methods and
    the rows of a record fit come from the registry (a method without a declaration is
    inverted whole: tests/test_streaming.py)."""
    import inspect

    from inverse.methods import kalman as kalman_method
    from inverse.registry import Streaming
    from validation import streaming

    for m in inverse.METHODS:
        spec = inverse.get(m).streaming
        assert spec is None or isinstance(spec, Streaming)
        assert streaming.chunked(m) == (spec is not None)
        own = spec.chunk_s if spec is not None and spec.chunk_s is not None else None
        assert streaming.default_chunk_s(m) == (own or streaming.CHUNK_S)
    assert streaming.method_chunks_s() == {"kalman": 30.0}
    # (invert_file's default method, as the command line's, is the one name it may hold)
    code = inspect.getsource(streaming).replace('method: str = "full2d"', "")
    assert not any(f'"{m}"' in code or f"'{m}'" in code for m in inverse.METHODS)
    fit = inverse.get("kalman").streaming.fit
    opts = {"online": True}
    rows, stitched = fit.rows(10_000, 1e-3, opts)
    calib = fit.bias_rows(10_000, 1e-3, opts)
    assert calib == 2000 and not stitched and np.array_equal(rows, np.arange(4000))
    assert fit.bias_rows(10_000, 1e-3, {"online": False}) is None
    assert fit.rows(10_000, 1e-3, {"online": False}) == (None, False)
    assert kalman_method.STREAMING.fit is fit
