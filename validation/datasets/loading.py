"""Reading a dataset: the manifest with its split, runs as pandas frames, stacked windows for ML.

The split is by run, never by sample, and reproducible without any stored state: a run's split is
a function of its id (or of a grouping column) and the fractions alone.
"""
from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path
from typing import Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from scenarios import channels
from scenarios.errors import WagonInverseError
from scenarios.signals import Signals

from . import manifest as mf

SPLITS = ("train", "val", "test")
DEFAULT_FRACTIONS = (0.7, 0.15, 0.15)
# the accelerometers of the paper's set-up (car body and sideframes, vertical)
DEFAULT_INPUTS = channels.ACC_CARBODY_Z + channels.ACC_SIDEFRAME_Z
DEFAULT_TARGETS = channels.FORCE_WR_Z


def split_of(key: str, fractions: Sequence[float] = DEFAULT_FRACTIONS) -> str:
    """Split (``train``, ``val`` or ``test``) of a run id or group key.

    Parameters
    ----------
    key : str  Run id (or the value of the grouping column, as text)
    fractions : (float, float, float)  Train, validation and test fractions, summing to 1
    """
    fr = _fractions(fractions)
    u = int.from_bytes(hashlib.sha256(str(key).encode()).digest()[:8], "big") / 2.0 ** 64
    if u < fr[0]:
        return "train"
    if u < fr[0] + fr[1]:
        return "val"
    return "test"


def _fractions(fractions) -> tuple[float, float, float]:
    fr = tuple(float(f) for f in fractions)
    if len(fr) != 3 or any(not (f >= 0) for f in fr) or abs(sum(fr) - 1) > 1e-9:
        raise WagonInverseError(f"fractions = {fractions!r}: need three numbers >= 0 (train, "
                                "val, test) that sum to 1")
    return fr


def read_manifest(folder: str | Path, fractions: Sequence[float] = DEFAULT_FRACTIONS,
                  group_by: str | None = None) -> pd.DataFrame:
    """The manifest of a dataset folder, with a ``split`` column.

    Parameters
    ----------
    folder : path  Dataset folder (holding ``manifest.parquet``)
    fractions : (float, float, float)  Train, validation and test fractions
    group_by : str, optional  A manifest column (e.g. ``track_seed``): runs sharing its value land
        in the same split; runs where it is empty (e.g. ``track_seed`` of the Case 1 and 2
        tracks) form one group. Default: each run on its own (by ``run_id``).
    """
    path = Path(folder) / mf.MANIFEST
    if not path.is_file():
        raise WagonInverseError(f"{folder}: not a dataset folder (no {mf.MANIFEST})")
    df, _ = mf.read(path)
    if group_by is not None and group_by not in df.columns:
        raise WagonInverseError(f"group_by = {group_by!r}: not a manifest column "
                                f"(columns: {', '.join(df.columns)})")
    keys = df["run_id"] if group_by is None else df[group_by].astype(str)
    df["split"] = [split_of(k, fractions) for k in keys]
    return df


def _select(df: pd.DataFrame, split: str | None) -> pd.DataFrame:
    if split is not None and split not in SPLITS:
        raise WagonInverseError(f"split = {split!r}: must be one of {SPLITS} or None")
    sel = df[df["status"] == "ok"]
    if split is not None:
        sel = sel[sel["split"] == split]
    return sel


def load(folder: str | Path, split: str | None = None, *, columns: Iterable[str] | None = None,
         fractions: Sequence[float] = DEFAULT_FRACTIONS, group_by: str | None = None,
         clean: bool = False) -> dict[str, pd.DataFrame]:
    """Finished runs of a dataset as pandas frames, in sweep order.

    Parameters
    ----------
    folder : path  Dataset folder
    split : ``"train"``, ``"val"``, ``"test"`` or None (all finished runs)
    columns : names, optional  Channels to keep (``time`` is always kept)
    fractions, group_by : as in :func:`read_manifest`
    clean : bool  Read the clean signals (truth model, no sensor model) instead of the measured
        ones; needs a dataset built with ``keep_clean``

    Returns
    -------
    dict  run_id -> DataFrame; ``frame.attrs["meta"]`` is the file's metadata (resolved config,
    seeds, sensors ...), ``frame.attrs["run"]`` its manifest row (with ``split``)
    """
    folder = Path(folder)
    df = _select(read_manifest(folder, fractions, group_by), split)
    out: dict[str, pd.DataFrame] = {}
    for row in df.to_dict("records"):
        if clean and not (isinstance(row.get("clean_file"), str) and row["clean_file"]):
            raise WagonInverseError(f"{row['run_id']}: no clean file (build the dataset with "
                                    "--keep-clean)")
        sig = Signals.read(folder / row["clean_file" if clean else "file"])
        if columns is not None:
            sig = sig.select(columns)
        frame = sig.data
        frame.attrs["meta"] = sig.meta
        frame.attrs["run"] = row
        out[row["run_id"]] = frame
    return out


@dataclasses.dataclass
class Windows:
    """Stacked windows of many runs.

    Attributes
    ----------
    inputs : ndarray (n, length, n_inputs)  Measured accelerations [m/s²], float32
    targets : ndarray (n, n_targets) or (n, length, n_targets)  True forces [N], float32
    run_ids : ndarray (n,)  Run each window comes from (for grouping, never split windows of one
        run between train and test)
    start : ndarray (n,)  Index of the window's first sample in its run
    speed_kmh : ndarray (n,)  Speed at the window's target sample [km/h] (a feature many
        estimators want; the window's mean speed for ``target_at="window"``)
    input_names, target_names : tuple of str  Channel order of the last axis
    sample_rate_hz : float
    """

    inputs: np.ndarray
    targets: np.ndarray
    run_ids: np.ndarray
    start: np.ndarray
    speed_kmh: np.ndarray
    input_names: tuple[str, ...]
    target_names: tuple[str, ...]
    sample_rate_hz: float

    def __len__(self) -> int:
        return len(self.inputs)


def _window_speeds(frame: pd.DataFrame, sig: Signals, starts: np.ndarray, length: int,
                   target_at: str) -> np.ndarray:
    """Speed of each window [km/h]: where the run carries a per-sample ``speed_kmh`` column (a
    run whose speed varies, e.g. braking), its value at the target sample (``centre``/``end``)
    or its mean over the window (``window``); else the run's constant speed (metadata), NaN if
    neither is given."""
    if "speed_kmh" in frame.columns:
        v = frame["speed_kmh"].to_numpy(float)
        if target_at == "window":
            c = np.concatenate(([0.0], np.cumsum(v)))
            return (c[starts + length] - c[starts]) / length
        return v[starts + (length // 2 if target_at == "centre" else length - 1)]
    return np.full(len(starts), sig.speed_kmh if "speed_kmh" in sig.meta else np.nan)


def windows(source: str | Path | Mapping[str, pd.DataFrame], split: str | None = None, *,
            length: int = 64, step: int | None = None,
            inputs: Sequence[str] = DEFAULT_INPUTS, targets: Sequence[str] = DEFAULT_TARGETS,
            target_at: str = "centre", fractions: Sequence[float] = DEFAULT_FRACTIONS,
            group_by: str | None = None) -> Windows:
    """Sliding windows of accelerations and the forces they should predict, stacked over runs.

    Parameters
    ----------
    source : dataset folder, or the frames returned by :func:`load`
    split : as in :func:`load` (ignored when frames are given)
    length : int  Window length [samples]
    step : int  Hop between windows [samples] (default: ``length``, no overlap)
    inputs, targets : channel names  Default: the 8 vertical car-body and sideframe
        accelerometers; the 8 wheel loads ``force_wr_z_*``
    target_at : ``"centre"``, ``"end"`` or ``"window"``  Target sample: the window's centre
        (offline estimation), its last sample (causal estimation) or every sample
    """
    if length < 1:
        raise WagonInverseError(f"length = {length}: must be >= 1 sample")
    step = step or length
    if step < 1:
        raise WagonInverseError(f"step = {step}: must be >= 1 sample")
    if target_at not in ("centre", "end", "window"):
        raise WagonInverseError(f"target_at = {target_at!r}: must be 'centre', 'end' or 'window'")
    frames = (source if isinstance(source, Mapping)
              else load(source, split, fractions=fractions, group_by=group_by))
    inputs, targets = tuple(inputs), tuple(targets)
    xs, ys, ids, starts, speeds = [], [], [], [], []
    rate = None
    for rid, frame in frames.items():
        sig = Signals(frame, frame.attrs.get("meta", {}))
        sig.require(inputs + targets)
        fs = sig.sample_rate
        if rate is None:
            rate = fs
        elif abs(fs - rate) > 1e-6 * rate:
            raise WagonInverseError(f"run {rid}: sample rate {fs:g} Hz, other runs {rate:g} Hz: "
                                    "windows need one rate (set sensors.sample_rate_hz)")
        x = frame[list(inputs)].to_numpy(np.float32)
        y = frame[list(targets)].to_numpy(np.float32)
        n = len(frame)
        if n < length:
            continue
        s = np.arange(0, n - length + 1, step)
        idx = s[:, None] + np.arange(length)[None, :]
        xs.append(x[idx])
        if target_at == "window":
            ys.append(y[idx])
        else:
            ys.append(y[s + (length // 2 if target_at == "centre" else length - 1)])
        ids.append(np.full(len(s), rid, dtype=object))
        starts.append(s)
        speeds.append(_window_speeds(frame, sig, s, length, target_at))
    if not xs:
        shape_y = (0, length, len(targets)) if target_at == "window" else (0, len(targets))
        return Windows(np.zeros((0, length, len(inputs)), np.float32),
                       np.zeros(shape_y, np.float32), np.array([], object),
                       np.array([], int), np.array([]), inputs, targets, rate or float("nan"))
    return Windows(np.concatenate(xs), np.concatenate(ys), np.concatenate(ids),
                   np.concatenate(starts), np.concatenate(speeds), inputs, targets, rate)
