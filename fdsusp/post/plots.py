"""PNG plots of time series against the strain (matplotlib, no display needed)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

__all__ = ["fig9_units", "mesh_differences", "mesh_report", "plot_orbit", "plot_periodic",
           "plot_rheology", "plot_series", "plot_steady", "read_series"]


def read_series(folder) -> dict[str, np.ndarray]:
    """The columns of a run's ``timeseries.csv``.

    Raises:
        ValueError: the file is empty, has no ``strain`` column, a row of another length or
            a value that is not a number (naming the file and the row).
    """
    path = Path(folder) / "timeseries.csv"
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows or "strain" not in rows[0]:
        raise ValueError(f"{path}: no header with a strain column (not a time series of fdsusp)")
    for k, r in enumerate(rows[1:], start=2):
        if len(r) != len(rows[0]):
            raise ValueError(f"{path}: row {k} has {len(r)} values, the header {len(rows[0])}")
    try:
        data = np.array(rows[1:], dtype=float).reshape(-1, len(rows[0]))
    except ValueError:
        bad = next(k for k, r in enumerate(rows[1:], start=2) if not _numbers(r))
        raise ValueError(f"{path}: row {bad} holds a value that is not a number") from None
    return {c: data[:, i] for i, c in enumerate(rows[0])}


def _numbers(row: list[str]) -> bool:
    try:
        [float(v) for v in row]
    except ValueError:
        return False
    return True


def plot_series(runs: dict[str, Path], column: str, ylabel: str, png: Path,
                scale: float = 1.0, ylim: tuple[float, float] | None = None) -> None:
    """One panel of ``scale * column`` against the strain, a line per run.

    Args:
        runs: Label -> run folder.
        column: Time-series column.
        ylabel: Axis label.
        png: File written.
        scale: Factor on the column (-1 for omega / (-shear rate) at unit rate).
        ylim: The axis's range (None: all of every line; a run's blow-up leaves the rest flat).
    """
    fig, ax = _axes()
    for label, folder in runs.items():
        s = read_series(folder)
        ax.plot(s["strain"], scale * s[column], label=label)
    ax.set_xlabel(r"$\dot\gamma t$")
    ax.set_ylabel(ylabel)
    if ylim is not None:
        ax.set_ylim(*ylim)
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


def fig9_units(row: dict) -> tuple[float, float]:
    """(<sigma12>, <N1>) of a steady.csv row in the units of the paper's Fig. 9 (eta_p = lam
    = 1, so shear rate = We): eta_r (1 + eta_s/eta_p) We and 2 Psi1r We^2."""
    we = row["We"]
    return (row["eta_r_mean"] * (1 + row["eta_s"] / row["eta_p"]) * we,
            2 * row["psi1_r_mean"] * we**2)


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


# --- the steady rheology of a sweep (paper, Figs. 5-11) -------------------------------------

def plot_periodic(runs: dict[str, Path], png: Path, title: str = "",
                  shear_rate: float = 1.0, pure: tuple[float, float, float] | None = None
                  ) -> None:
    """Three panels against the strain, a line per run, as the paper's Figs. 5 and 6:
    (a) omega_0 / (-shear rate), (b) eta_r, (c) Psi1r (Newtonian runs have none).

    Args:
        runs: Label -> run folder.
        png: File written.
        title: Figure title.
        shear_rate: The runs' shear rate.
        pure: (We, eta_s, eta_p): also draw the particle-free Oldroyd-B start-up in (b) and
            (c), eta_r = (eta_s + eta_p (1 - e^(-t/lam))) / (eta_s + eta_p) and
            Psi1r = 1 - (1 + t/lam) e^(-t/lam) ("r = 0").
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(5.5, 8.4), dpi=120, sharex=True)
    end = 0.0
    for label, folder in runs.items():
        s = read_series(folder)
        end = max(end, float(s["strain"][-1]))
        axes[0].plot(s["strain"], -s["omega_0"] / shear_rate, label=label, lw=1)
        axes[1].plot(s["strain"], s["eta_r"], label=label, lw=1)
        if not np.all(np.isnan(s["psi1_r"])):
            axes[2].plot(s["strain"], s["psi1_r"], label=label, lw=1)
        else:
            axes[2].plot([], [], label=label)
    if pure is not None:
        we, eta_s, eta_p = pure
        t = np.linspace(0, end, 400) / shear_rate
        e = np.exp(-t * shear_rate / we)
        axes[1].plot(t * shear_rate, (eta_s + eta_p * (1 - e)) / (eta_s + eta_p), "k:",
                     label="r = 0")
        axes[2].plot(t * shear_rate, 1 - (1 + t * shear_rate / we) * e, "k:", label="r = 0")
    for ax, name in zip(axes, [r"(a) $\omega / (-\dot\gamma)$", r"(b) $\eta_r$",
                               r"(c) $\Psi_{1r}$"]):
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel(r"$\dot\gamma t$")
    axes[0].legend(fontsize=7, ncol=2)
    if pure is not None:
        axes[1].legend(handles=axes[1].lines[-1:], fontsize=7)
    if title:
        axes[0].set_title(title)
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)


def _rows_by(rows: list[dict], key: str) -> dict:
    """Rows grouped by a column, groups sorted by phi."""
    out: dict = {}
    for r in rows:
        out.setdefault(r[key], []).append(r)
    return {k: sorted(v, key=lambda r: r["phi"]) for k, v in out.items()}


def _we_lines(ax, rows, y, newtonian=True):
    """y(row) against phi, a line per We (the Newtonian row black, dashed); hollow markers
    for cases that did not converge."""
    import matplotlib.pyplot as plt

    groups = _rows_by(rows, "We_label")
    order = sorted((k for k in groups if k != "Newtonian"), key=lambda k: float(k[5:]))
    colours = dict(zip(order, plt.cm.viridis(np.linspace(0, 0.9, max(len(order), 1)))))
    if newtonian and "Newtonian" in groups:
        order = ["Newtonian"] + order
        colours["Newtonian"] = "k"
    for k in order:
        g, c = groups[k], colours[k]
        phi = np.array([r["phi"] for r in g])
        v = np.array([y(r) for r in g])
        ax.plot(phi, v, "--" if k == "Newtonian" else "-", color=c, lw=1, label=k)
        conv = np.array([bool(r["converged"]) for r in g])
        ax.plot(phi[conv], v[conv], "s" if k == "Newtonian" else "o", color=c, ms=4)
        ax.plot(phi[~conv], v[~conv], "s" if k == "Newtonian" else "o", mfc="none",
                color=c, ms=5)


def _phi_axis(ax, rows, ylabel):
    ax.set_xlabel(r"$\phi$")
    ax.set_ylabel(ylabel)
    ax.set_xlim(0, max(0.05, 1.08 * max(r["phi"] for r in rows)))


def plot_steady(rows: list[dict], folder: Path) -> list[Path]:
    """The steady rheology of a sweep as the paper's Figs. 7-11, from its steady.csv rows
    (cases that blew up are left out; hollow markers: not converged).

    - fig7a_eta_r.png: <eta_r> vs phi per We, the Newtonian values and 1 + 2 phi;
    - fig7b_psi1_r.png: <Psi1r> vs phi per We, with 1 and 1 + 2 phi;
    - fig8_psi1_over_eta.png: <Psi1r> / <eta_r> vs phi;
    - fig9_n1_sigma12.png: <N1> vs <sigma12>, log-log, a line per phi, in the units of the
      caption (eta_p = 1, eta_s = eta_s / eta_p of the runs, lam = 1, so shear rate = We),
      with the slope-2 line of the particle-free fluid;
    - fig10_beta.png: beta = <Psi1r> / <eta_r>^2 vs phi, with 1 / (1 + 2 phi);
    - fig11_omega.png: <omega> / (-shear rate) vs phi, the Newtonian values included.

    Args:
        rows: steady.csv rows (numbers as floats): phi, We (NaN: Newtonian), law,
            eta_r_mean, psi1_r_mean, sigma12_mean, N1_mean, omega_mean, beta, psi1_eta,
            converged, status, eta_s, eta_p.

    Returns:
        The files written.
    """
    folder = Path(folder)
    rows = [dict(r) for r in rows if r["status"] in ("converged", "not converged")]
    for r in rows:
        r["We_label"] = "Newtonian" if r["law"] == "newtonian" else f"We = {r['We']:g}"
    visco = [r for r in rows if r["law"] != "newtonian"]
    out: list[Path] = []
    if not rows:
        return out
    x = np.linspace(0, 1.08 * max(r["phi"] for r in rows), 50)

    def save(fig, ax, name, legend=True):
        _save(fig, ax, folder / name, legend)
        out.append(folder / name)

    fig, ax = _axes()
    _we_lines(ax, rows, lambda r: r["eta_r_mean"])
    ax.plot(x, 1 + 2 * x, "k:", lw=1, label=r"$1 + 2\phi$")
    _phi_axis(ax, rows, r"$\langle\eta_r\rangle$")
    save(fig, ax, "fig7a_eta_r.png")
    if visco:
        fig, ax = _axes()
        _we_lines(ax, visco, lambda r: r["psi1_r_mean"], newtonian=False)
        ax.plot(x, 1 + 2 * x, "k:", lw=1, label=r"$1 + 2\phi$")
        ax.axhline(1, color="k", lw=0.8)
        _phi_axis(ax, rows, r"$\langle\Psi_{1r}\rangle$")
        save(fig, ax, "fig7b_psi1_r.png")

        fig, ax = _axes()
        _we_lines(ax, visco, lambda r: r["psi1_eta"], newtonian=False)
        ax.axhline(1, color="k", lw=0.8, ls=":", label="SOF limit 1")
        _phi_axis(ax, rows, r"$\langle\Psi_{1r}\rangle / \langle\eta_r\rangle$")
        save(fig, ax, "fig8_psi1_over_eta.png")

        import matplotlib.pyplot as plt

        fig, ax = _axes()
        groups = _rows_by(visco, "phi")
        colours = plt.cm.plasma(np.linspace(0, 0.85, max(len(groups), 1)))
        lo, hi = np.inf, 0.0
        for c, (phi, g) in zip(colours, sorted(groups.items())):
            g = sorted(g, key=lambda r: r["We"])
            s12, n1 = np.array([fig9_units(r) for r in g]).reshape(-1, 2).T
            keep = (s12 > 0) & (n1 > 0)
            ax.loglog(s12[keep], n1[keep], "o-", color=c, ms=3, lw=1,
                      label=rf"$\phi$ = {phi:.3f}")
            if keep.any():
                lo, hi = min(lo, s12[keep].min()), max(hi, s12[keep].max())
        if hi > 0:
            s = np.geomspace(lo, hi, 20)
            ratio = visco[0]["eta_s"] / visco[0]["eta_p"]
            ax.loglog(s, 2 * s**2 / (1 + ratio) ** 2, "k:", lw=1,
                      label=r"slope 2: $\phi = 0$")
        ax.set_xlabel(r"$\langle\sigma_{12}\rangle$ ($\eta_p = \lambda = 1$)")
        ax.set_ylabel(r"$\langle N_1\rangle$")
        save(fig, ax, "fig9_n1_sigma12.png")

        fig, ax = _axes()
        _we_lines(ax, visco, lambda r: r["beta"], newtonian=False)
        ax.plot(x, 1 / (1 + 2 * x), "k:", lw=1, label=r"SOF $1/(1 + 2\phi)$")
        _phi_axis(ax, rows, r"$\beta = \langle\Psi_{1r}\rangle / \langle\eta_r\rangle^2$")
        save(fig, ax, "fig10_beta.png")
    fig, ax = _axes()
    _we_lines(ax, rows, lambda r: r["omega_mean"])
    ax.axhline(0.5, color="k", lw=0.8, ls=":", label=r"dilute limit 1/2")
    _phi_axis(ax, rows, r"$\langle\omega\rangle / (-\dot\gamma)$")
    save(fig, ax, "fig11_omega.png")
    return out
