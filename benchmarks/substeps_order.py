"""Order in time of the subcycled stress update (issue 30): particle-free start-up shear
against the analytic Oldroyd-B curves, at the substep counts --substeps and the macro steps
--dts.

    python benchmarks/substeps_order.py --we 0.5 --strain 1 [--substeps 1 2 4] \
        [--dts 0.05 0.025 0.0125] [--n 3] [--eta-x 0]

Printed per (m, dt): the errors of eta_r and Psi1r at the end, then the rates log2 of the
ratios of successive errors (2: second order). The velocity does not change in start-up, so
(m, dt) is AB2 at dt/m; the oscillatory oracle of tests/test_substeps.py sees the velocity's
extrapolation as well.
"""

from __future__ import annotations

import argparse

from mpi4py import MPI

import numpy as np
from options import at_least, checked

from fdsusp.parameters import Parameters
from fdsusp.run.simulation import Simulation


def errors(P: Parameters) -> tuple[float, float]:
    """|eta_r - exact|, |Psi1r - exact| at the end of the run P."""
    row = Simulation(P, MPI.COMM_SELF).advance()
    t, lam = row["time"], P.lam
    eta = 1 - P.fluid.eta_p / P.fluid.eta0 * np.exp(-t / lam)
    psi = 1 - (1 + t / lam) * np.exp(-t / lam)
    return abs(row["eta_r"] - eta), abs(row["psi1_r"] - psi)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--we", type=at_least(1e-12, float), default=0.5)
    ap.add_argument("--strain", type=at_least(1e-12, float), default=1.0)
    ap.add_argument("--n", type=at_least(2), default=3)
    ap.add_argument("--eta-x", type=at_least(0.0, float), default=0.0, dest="eta_x")
    ap.add_argument("--substeps", type=at_least(1), nargs="+", default=[1, 2, 4])
    ap.add_argument("--dts", type=at_least(1e-12, float), nargs="+",
                    default=[0.05, 0.025, 0.0125])
    a = ap.parse_args()
    runs = {(m, dt): checked(ap, Parameters.of(n=a.n, we=a.we, dt=dt, strain=a.strain,
                                               substeps=m, eta_x=a.eta_x,
                                               output="/tmp/substeps_order"))
            for m in a.substeps for dt in a.dts}
    for m in a.substeps:
        e = np.array([errors(runs[m, dt]) for dt in a.dts])
        for dt, (ee, ep) in zip(a.dts, e):
            print(f"We {a.we:g} m {m} dt {dt:<7g} error eta_r {ee:.3e} Psi1r {ep:.3e}")
        if len(e) > 1:
            rates = np.log2(e[:-1] / e[1:])
            print(f"We {a.we:g} m {m} rates eta_r {np.round(rates[:, 0], 3)} Psi1r "
                  f"{np.round(rates[:, 1], 3)}", flush=True)


if __name__ == "__main__":
    main()
