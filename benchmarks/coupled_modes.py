"""Twin runs from one state: does a small perturbation of the stress grow, with the flow
answering the stress (coupled) and with the velocity frozen (the stress update alone)?

    python benchmarks/coupled_modes.py --we 2.5 --radius 0.4 --n 25 --dt 0.01 --at 3 6 \
        [--dts 0.015 0.01 0.005] [--formulation log] [--frozen] [--steps 30]

One disk of radius --radius at the centre (the steady sweep's case), advanced to each strain
of --at with --dt. From each state two runs of --steps steps each, the second from the state
plus a random perturbation of size 1e-7 |q|max, are made at every dt of --dts (default: --dt
and --dt/2); the bodies stay put in them (their motion is slow against these modes). Printed:
the coupling number K = dt |tau_p|max / eta_s at that state (the ``coupling`` column), the
growth of the difference per step (geometric mean over the second half of the steps; above 1
the update is unstable there) and where the difference peaks. --frozen adds the same with u
frozen, which isolates the stress update from the flow's answer (docs/blowups.md).

    python benchmarks/coupled_modes.py --homogeneous 0.1 --we 2 --n 4 --ks 0.9 1.1 1.2

runs instead particle-free start-up shear (eta_s = 0.1, eta_p = 1 - eta_s) to strain 6 We
with the dt whose steady coupling number is each K of --ks, and says whether it blows up.
"""

from __future__ import annotations

import argparse

from mpi4py import MPI

import numpy as np
from options import at_least, checked

from fdsusp.parameters import Parameters
from fdsusp.run.checks import BlowUpError
from fdsusp.run.simulation import Simulation


def twin_growth(sim: Simulation, dt: float, coupled: bool, steps: int, rng) -> tuple:
    """Growth per step of a small perturbation from the simulation's state (which is put
    back), and the node where the difference peaks; (inf, None) if the run itself blows up.
    A step is the simulation's own (its substeps and both-sides diffusion) at macro step dt,
    all in the frame of the state (the time does not advance)."""
    pol, flow = sim.polymer, sim.flow
    q = pol.q
    X = q.function_space.tabulate_dof_coordinates()[:, :2]
    copy = lambda a: None if a is None else a.copy()  # noqa: E731
    saved = (q.x.array.copy(), copy(pol.history.previous), flow.u_h.x.array.copy(),
             copy(sim.u_prev), pol.history.dt)

    def put(dq=None):
        q.x.array[:] = saved[0] if dq is None else saved[0] + dq
        pol.history.previous = copy(saved[1])
        flow.u_h.x.array[:] = saved[2]
        sim.u_prev, pol.history.dt = copy(saved[3]), saved[4]
        q.x.scatter_forward()
        pol._update_tau()
        if coupled and dq is not None:
            sim.converge_u_x = True
            sim.solve_flow(sim.frame, sim.bodies)

    def run(dq=None):
        put(dq)
        if not coupled:
            sim.u_prev = None                   # the frozen u: no extrapolation
        out = []
        for _ in range(steps):
            sim.advance_stress(dt, sim.frame)
            if coupled:
                sim.pass_velocity()
                sim.solve_flow(sim.frame, sim.bodies)
            out.append(q.x.array.copy())
        return np.array(out)

    dq = rng.standard_normal(len(q.x.array)) * 1e-7 * max(1.0, np.abs(saved[0]).max())
    try:
        with np.errstate(over="raise", invalid="raise"):
            base, twin = run(), run(dq)
    except (ValueError, FloatingPointError):
        return np.inf, None
    finally:
        put()
        flow.solve(sim.frame, sim.bodies)
    d = np.linalg.norm(twin - base, axis=1)
    half = steps // 2
    peak = np.abs(twin[-1] - base[-1]).reshape(len(X), -1).max(axis=1).argmax()
    return (d[-1] / d[half - 1]) ** (1 / (steps - half)), X[peak]


def homogeneous(eta_s: float, we: float, n: int, ks: list[float], scheme: dict,
                strain: float | None = None) -> None:
    """Particle-free start-up to ``strain`` (default 6 We) at the dt of each steady coupling
    number, with the stress ``scheme`` (substeps, eta_x)."""
    eta_p = 1 - eta_s
    steady = eta_p * we + np.hypot(eta_p * we, eta_p)     # |tau| of steady shear, rate 1
    strain = 6 * we if strain is None else strain
    for k in ks:
        dt = strain / np.ceil(strain / (k * eta_s / steady))
        P = Parameters.of(n=n, we=we, dt=dt, strain=strain, eta_s=eta_s, eta_p=eta_p,
                          allow_large_dt=True, output="/tmp/coupled_modes", **scheme)
        try:
            row = Simulation(P, MPI.COMM_SELF).advance()
            end = f"runs to strain {row['strain']:.3g} (coupling {row['coupling']:.3f})"
        except BlowUpError as e:
            end = str(e).split(":")[0]
        print(f"eta_s {eta_s} We {we} n {n} {scheme}: steady K {dt * steady / eta_s:.3f}, "
              f"dt {dt:.4g}: {end}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--we", type=at_least(1e-12, float), default=2.5)
    ap.add_argument("--radius", type=at_least(1e-12, float, 0.5), default=0.4)
    ap.add_argument("--n", type=at_least(2), default=25)
    ap.add_argument("--dt", type=at_least(1e-12, float), default=0.01)
    ap.add_argument("--formulation", choices=["stress", "log"], default="stress")
    ap.add_argument("--frame", choices=["point", "balanced"], default="point")
    ap.add_argument("--at", type=at_least(0.0, float), nargs="+")
    ap.add_argument("--homogeneous", type=at_least(1e-12, float, 1.0), metavar="ETA_S")
    ap.add_argument("--ks", type=at_least(1e-12, float), nargs="+",
                    default=[0.8, 0.9, 1.0, 1.1, 1.2, 1.4])
    ap.add_argument("--dts", type=at_least(1e-12, float), nargs="+")
    ap.add_argument("--steps", type=at_least(2), default=30)
    ap.add_argument("--frozen", action="store_true")
    ap.add_argument("--substeps", type=at_least(1), default=1, help="stress substeps")
    ap.add_argument("--eta-x", type=at_least(0.0, float), default=0.0, dest="eta_x",
                    help="both-sides diffusion")
    ap.add_argument("--allow-large-dt", action="store_true", dest="allow_large_dt")
    ap.add_argument("--until", type=at_least(1e-12, float),
                    help="--homogeneous: the final strain (default 6 We)")
    a = ap.parse_args()
    scheme = {"substeps": a.substeps, "eta_x": a.eta_x}
    if a.homogeneous is not None:
        return homogeneous(a.homogeneous, a.we, a.n, a.ks, scheme, a.until)
    if not a.at:
        ap.error("--at is needed (or --homogeneous)")
    P = Parameters.of(disks=[[0.5, 0.5, a.radius]], we=a.we, n=a.n, dt=a.dt,
                      strain=max(a.at) + 1, formulation=a.formulation, frame=a.frame,
                      output="/tmp/coupled_modes", allow_large_dt=a.allow_large_dt, **scheme)
    sim = Simulation(checked(ap, P), MPI.COMM_SELF)
    rng = np.random.default_rng(0)
    rows = sim.rows()
    for target in sorted(a.at):
        row = next(r for r in rows if sim.strain >= target - 1e-9)
        print(f"strain {sim.strain:.3f}: |tau_p|max {sim.polymer.largest():.4g}, A_min "
              f"{row['A_min']:.3g}, Courant {row['courant']:.4f}", flush=True)
        for dt in a.dts or (a.dt, a.dt / 2):
            K = dt * sim.polymer.largest() / P.fluid.eta_s
            for coupled in (True, False) if a.frozen else (True,):
                g, where = twin_growth(sim, dt, coupled, a.steps, rng)
                at = "" if where is None else f", peak at ({where[0]:.2f}, {where[1]:.2f})"
                print(f"  dt {dt:<7g} K {K:.3f} {'coupled' if coupled else 'frozen '}: "
                      f"growth/step {g:.4f}{at}", flush=True)


if __name__ == "__main__":
    main()
