"""PNG plots of time series against the strain (matplotlib, no display needed)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

__all__ = ["mesh_differences", "mesh_report", "plot_orbit", "plot_rheology", "plot_series",
           "read_series"]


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
    fig, ax = _axes()
    for label, folder in runs.items():
        s = read_series(folder)
        ax.plot(s["strain"], scale * s[column], label=label)
    ax.set_xlabel(r"$\dot\gamma t$")
    ax.set_ylabel(ylabel)
    _save(fig, ax, png, len(runs) > 1)


def plot_rheology(runs: dict[str, Path], folder: Path, newtonian: bool,
                  shear_rate: float | None = None) -> None:
    """eta_r.png, psi1_r.png (not for a Newtonian fluid) and, given the shear rate,
    omega.png (omega_0 / (-shear rate)) in ``folder``, a line per run."""
    if shear_rate is not None:
        plot_series(runs, "omega_0", r"$\omega / (-\dot\gamma)$", folder / "omega.png",
                    -1.0 / shear_rate)
    plot_series(runs, "eta_r", r"$\eta_r$", folder / "eta_r.png")
    if not newtonian:
        plot_series(runs, "psi1_r", r"$\Psi_{1r}$", folder / "psi1_r.png")


def plot_orbit(runs: dict[str, Path], disk: int, png: Path) -> None:
    """The path of a disk's centre in the cell (x_i, y_i), a line per run; the path is broken
    where the relocation rule moves the centre across a side."""
    fig, ax = _axes()
    for label, folder in runs.items():
        s = read_series(folder)
        x, y = s[f"x_{disk}"].copy(), s[f"y_{disk}"].copy()
        jump = np.flatnonzero((np.abs(np.diff(x)) > 0.5) | (np.abs(np.diff(y)) > 0.5)) + 1
        x, y = np.insert(x, jump, np.nan), np.insert(y, jump, np.nan)
        ax.plot(x, y, label=label)
        ax.plot(x[:1], y[:1], "o", color=ax.lines[-1].get_color())
    ax.set_xlabel(f"$x_{disk}$")
    ax.set_ylabel(f"$y_{disk}$")
    ax.set_aspect("equal", adjustable="datalim")
    _save(fig, ax, png, len(runs) > 1)


def mesh_differences(runs: dict[str, Path], columns: list[str], strains) -> str:
    """A table of the columns of runs on successive meshes at the given strains, and the
    differences between neighbouring runs (each series read at the step nearest the strain).

    Args:
        runs: Label -> run folder, coarse to fine.
        columns: Time-series columns (``omega_0`` is shown as omega/(-shear rate)).
        strains: Strains shear_rate * t to read them at.
    """
    series = {k: read_series(f) for k, f in runs.items()}
    labels = list(series)
    lines = ["strain  column   " + "  ".join(f"{k:>10}" for k in labels) + "  " + "  ".join(
        f"{f'{b} - {a}':>20}" for a, b in zip(labels, labels[1:]))]
    for g in strains:
        for c in columns:
            v = []
            for s in series.values():
                i = int(np.argmin(np.abs(s["strain"] - g)))
                v.append(-s[c][i] / s["shear_rate"][i] if c == "omega_0" else s[c][i])
            name = "omega/-rate" if c == "omega_0" else c
            lines.append(f"{g:6g}  {name:<8} " + "  ".join(f"{x:10.6f}" for x in v) + "  "
                         + "  ".join(f"{b - a:20.2e}" for a, b in zip(v, v[1:])))
    return "\n".join(lines)


def mesh_report(runs: dict[str, Path], columns: list[str], final_strain: float,
                folder: Path) -> None:
    """Print :func:`mesh_differences` at five strains up to the final one and write it to
    ``folder/mesh_differences.txt``."""
    table = mesh_differences(runs, columns, [final_strain * k / 5 for k in range(1, 6)])
    (Path(folder) / "mesh_differences.txt").write_text(table + "\n")
    print(table)


def _axes():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=(5, 3.6), dpi=120)


def _save(fig, ax, png, legend: bool) -> None:
    import matplotlib.pyplot as plt

    ax.grid(alpha=0.3)
    if legend:
        ax.legend()
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)
