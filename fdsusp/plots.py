"""PNG plots of time series against the strain (matplotlib, no display needed)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

__all__ = ["read_series", "plot_series"]


def read_series(folder) -> dict[str, np.ndarray]:
    """The columns of a run's ``timeseries.csv``."""
    with open(Path(folder) / "timeseries.csv", newline="") as f:
        rows = list(csv.reader(f))
    data = np.array(rows[1:], dtype=float).reshape(-1, len(rows[0]))
    return {c: data[:, i] for i, c in enumerate(rows[0])}


def plot_series(runs: dict[str, Path], column: str, ylabel: str, png: Path,
                scale: float = 1.0) -> None:
    """One panel of ``scale * column`` against the strain, a line per run.

    Args:
        runs: Label -> run folder.
        column: Time-series column.
        ylabel: Axis label.
        png: File written.
        scale: Factor on the column (-1 for omega / (-shear rate) at unit rate).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.6), dpi=120)
    for label, folder in runs.items():
        s = read_series(folder)
        ax.plot(s["strain"], scale * s[column], label=label)
    ax.set_xlabel(r"$\dot\gamma t$")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    if len(runs) > 1:
        ax.legend()
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)
