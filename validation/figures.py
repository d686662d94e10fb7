"""Paper-style figures (matplotlib, Agg backend; PNG, JPEG, PDF or SVG by suffix)."""
from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from scenarios.tomlio import atomic_write_bytes  # noqa: E402


FORMATS = {".png": "png", ".jpg": "jpeg", ".jpeg": "jpeg", ".pdf": "pdf", ".svg": "svg"}
"""Figure file types, by suffix (the written bytes follow the suffix)."""


def save(fig, path: str | Path, dpi: int = 120) -> Path:
    fmt = FORMATS.get(Path(path).suffix.lower())
    if fmt is None:
        from validation.outputs import OutputError

        plt.close(fig)
        raise OutputError(f"{path}: unknown figure type {Path(path).suffix!r}: use "
                          + ", ".join(FORMATS))
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return Path(path)


def plot_track(df, label: str, path: str | Path) -> Path:
    """Rail heights [mm] against distance [m], left and right (paper Fig. 4)."""
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(df["distance_m"], df["left_m"] * 1e3, label="left rail")
    ax.plot(df["distance_m"], df["right_m"] * 1e3, "--", label="right rail")
    ax.set_xlabel("distance [m]")
    ax.set_ylabel("rail height [mm]")
    ax.set_title(f"Track irregularity: {label}")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return save(fig, path)
