"""Train a ridge regression from windows of measured accelerations to the eight wheel loads, and
compare it on the test runs with the paper's full2d inverse model.

    python examples/train_ridge.py [--data data/ml_small] [--workers 2]

1. Builds (or completes) the ``ml_small`` dataset: 48 short runs, loaded and empty wagon, nominal
   and varied suspension, Case 1 dip and FRA class 3 / 5 track, two accelerometer chains.
2. Windows of the 8 vertical car-body and sideframe accelerations (0.1 s, centred on the target
   sample) from the **train** runs; one ridge model per load state (the load state is known to
   whoever runs the wagon, and the full2d inverse is told it too), predicting the dynamic wheel
   load Q - Q0. The ridge penalty is chosen on the **val** runs.
3. On every **test** run: RMSE of the wheel loads of the ridge model and of ``inverse.invert(...,
   method="full2d")``, on the same samples. The inverse also reads the rail heights
   (``track_z_*``), as in the paper; the ridge model sees accelerations only.

Numpy only (a closed-form ridge: no new dependency).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from scenarios import channels  # noqa: E402
from scenarios.signals import Signals  # noqa: E402
from validation import datasets  # noqa: E402

TARGETS = channels.FORCE_WR_Z


def features(w: datasets.Windows) -> np.ndarray:
    """Flattened acceleration window plus the speed [100 km/h]."""
    x = w.inputs.reshape(len(w), -1).astype(np.float64)
    return np.hstack([x, (w.speed_kmh[:, None] / 100.0)])


class Ridge:
    """Standardised inputs, centred targets, closed-form ridge solution."""

    def fit(self, x: np.ndarray, y: np.ndarray, alpha: float) -> "Ridge":
        self.mx, self.sx = x.mean(0), x.std(0) + 1e-12
        self.my = y.mean(0)
        z = (x - self.mx) / self.sx
        a = z.T @ z + alpha * len(z) * np.eye(z.shape[1])
        self.coef = np.linalg.solve(a, z.T @ (y - self.my))
        return self

    def predict(self, x: np.ndarray) -> np.ndarray:
        return ((x - self.mx) / self.sx) @ self.coef + self.my


def load_of(manifest, run_ids) -> np.ndarray:
    lookup = manifest.set_index("run_id")["load"]
    return np.array([lookup[r] for r in run_ids])


def q0_of(manifest, run_ids) -> np.ndarray:
    lookup = manifest.set_index("run_id")["q0_kn"] * 1e3
    return np.array([lookup[r] for r in run_ids])


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path("data/ml_small"), help="dataset folder")
    ap.add_argument("--sweep", default="ml_small", help="sweep to build it from")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--window-s", type=float, default=0.1, help="window length [s]")
    ap.add_argument("--no-inverse", action="store_true", help="skip the full2d comparison")
    args = ap.parse_args(argv)

    summary = datasets.build(args.sweep, args.data, workers=args.workers)
    print(summary.line(f"dataset {args.sweep}"))
    manifest = datasets.read_manifest(args.data)
    rate = float(manifest.loc[manifest.status == "ok", "sample_rate_hz"].iloc[0])
    length = max(1, int(round(args.window_s * rate)))
    counts = manifest[manifest.status == "ok"]["split"].value_counts().to_dict()
    print(f"split by run: {counts}; windows of {length} samples ({length / rate:.3f} s)")

    def xy(split, step):
        w = datasets.windows(args.data, split, length=length, step=step, targets=TARGETS)
        return w, features(w), w.targets - q0_of(manifest, w.run_ids)[:, None]

    w_tr, x_tr, y_tr = xy("train", 4)
    w_va, x_va, y_va = xy("val", 4)
    load_tr, load_va = load_of(manifest, w_tr.run_ids), load_of(manifest, w_va.run_ids)
    models = {}
    t0 = time.perf_counter()
    for load in ("loaded", "empty"):
        best = None
        for alpha in (1e-4, 1e-3, 1e-2, 1e-1, 1.0):
            m = Ridge().fit(x_tr[load_tr == load], y_tr[load_tr == load], alpha)
            err = rmse(m.predict(x_va[load_va == load]), y_va[load_va == load])
            if best is None or err < best[0]:
                best = (err, alpha, m)
        models[load] = best[2]
        print(f"ridge ({load}): {int((load_tr == load).sum())} train windows, "
              f"{x_tr.shape[1]} features, alpha = {best[1]:g} (val RMSE {best[0] / 1e3:.2f} kN)")
    print(f"training took {time.perf_counter() - t0:.1f} s")

    try:
        import inverse
    except ImportError:      # the comparison needs the inverse package of this toolkit
        inverse = None
    if inverse is None or args.no_inverse:
        print("full2d comparison skipped" + (" (package inverse not importable)"
                                             if inverse is None else ""))

    test = datasets.load(args.data, "test")
    print(f"\n{'test run':<78} {'Q0 kN':>6} {'ridge kN':>9} {'full2d kN':>10}")
    tot = {"ridge": [], "full2d": []}
    half = length // 2
    for rid, frame in test.items():
        run = frame.attrs["run"]
        w = datasets.windows({rid: frame}, length=length, step=1, targets=TARGETS)
        q0 = run["q0_kn"] * 1e3
        pred = models[run["load"]].predict(features(w)) + q0
        truth = w.targets.astype(np.float64)
        sl = slice(half, half + len(w))          # the samples the ridge model predicts
        e_r = rmse(pred, truth)
        tot["ridge"].append(((pred - truth) ** 2).ravel())
        e_i = float("nan")
        if inverse is not None and not args.no_inverse:
            sig = Signals(frame, frame.attrs["meta"])
            res = inverse.invert(sig, method="full2d")
            est = np.column_stack([res.forces[c] for c in TARGETS])[sl]
            e_i = rmse(est, truth)
            tot["full2d"].append(((est - truth) ** 2).ravel())
        print(f"{rid:<78} {q0 / 1e3:6.1f} {e_r / 1e3:9.2f} {e_i / 1e3:10.2f}")
    for name, parts in tot.items():
        if parts:
            print(f"test RMSE of the wheel loads, {name}: "
                  f"{np.sqrt(np.mean(np.concatenate(parts))) / 1e3:.2f} kN over {len(parts)} runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
