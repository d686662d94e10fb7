"""Paper-style figures (matplotlib; PNG, JPEG, PDF or SVG by suffix).

Figures are built as :class:`matplotlib.figure.Figure` objects, not through pyplot, so importing
this module or drawing a reproduction's figures leaves the user's backend (a notebook's inline
one) and pyplot's figure list alone.
"""
from __future__ import annotations

import io
from pathlib import Path

from matplotlib.figure import Figure

from scenarios.atomic import atomic_write_bytes


def subplots(nrows: int = 1, ncols: int = 1, *, figsize=None, **kwargs):
    """(figure, axes) like ``pyplot.subplots``, without pyplot's global state."""
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **kwargs)


FORMATS = {".png": "png", ".jpg": "jpeg", ".jpeg": "jpeg", ".pdf": "pdf", ".svg": "svg"}
"""Figure file types, by suffix (the written bytes follow the suffix)."""


CREATOR = "wagon-inverse"
"""The creator every figure file names in its own metadata (PNG ``Software``, PDF and SVG
``Creator``, a JPEG comment): how a later run knows a figure it may replace
(:func:`is_own_figure`) from a user's."""

_CREATOR_KWARGS = {"png": {"metadata": {"Software": CREATOR}},
                   "pdf": {"metadata": {"Creator": CREATOR}},
                   "svg": {"metadata": {"Creator": CREATOR}},
                   "jpeg": {"pil_kwargs": {"comment": CREATOR.encode()}}}

MAX_FIGURE_BYTES = 50e6
"""A file larger than this [bytes] is no figure of ours (they are tens of kB): not read."""


def save(fig, path: str | Path, dpi: int = 120) -> Path:
    fmt = FORMATS.get(Path(path).suffix.lower())
    if fmt is None:
        from validation.outputs import OutputError

        raise OutputError(f"{path}: unknown figure type {Path(path).suffix!r}: use "
                          + ", ".join(FORMATS))
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, bbox_inches="tight", **_CREATOR_KWARGS[fmt])
    atomic_write_bytes(path, buf.getvalue())
    return Path(path)


def is_own_figure(path: str | Path) -> bool:
    """``path`` is a figure file this toolkit drew (it names :data:`CREATOR` in its metadata)."""
    p = Path(path)
    return p.stat().st_size <= MAX_FIGURE_BYTES and CREATOR.encode() in p.read_bytes()


def _track_axis(ax, df, title: str, fontsize=None) -> None:
    """Left and right rail heights [mm] against distance [m] on ``ax``."""
    ax.plot(df["distance_m"], df["left_m"] * 1e3, label="left rail")
    ax.plot(df["distance_m"], df["right_m"] * 1e3, "--", label="right rail")
    ax.set_xlabel("distance [m]")
    ax.set_ylabel("rail height [mm]")
    ax.set_title(title, fontsize=fontsize)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7 if fontsize else None)


def fig4_tracks(path: str | Path) -> Path:
    """The paper's Fig. 4: the rail heights of Case 1 (top surface) and Case 2 (cross level)."""
    from scenarios.runs import load_run

    fig, axes = subplots(1, 2, figsize=(10, 3))
    for ax, name, title in zip(axes, ("case1", "case2"), ("(a) Case 1: top surface",
                                                          "(b) Case 2: cross level")):
        _track_axis(ax, load_run(name).build_track().to_frame(dx=0.02, margin=2.0), title, 9)
    return save(fig, path)


def plot_track(df, label: str, path: str | Path) -> Path:
    """Rail heights [mm] against distance [m], left and right (paper Fig. 4)."""
    fig, ax = subplots(figsize=(7, 3))
    _track_axis(ax, df, f"Track irregularity: {label}")
    return save(fig, path)
