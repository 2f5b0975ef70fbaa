"""Run parameters: defaults, the checks that refuse bad input, and the record of a run."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from fdsusp.flow import SOLVERS
from fdsusp.formfiles import load
from fdsusp.particles import Disks, default_points
from fdsusp.shear import PROTOCOLS, Shear

__all__ = ["COURANT_MAX", "Parameters"]

#: Largest Courant number |u|max dt / h of the explicit DG/AB2 stress update. The measured
#: AB2 limit of the upwind DQ1 operator (benchmarks/dg_stability.py) is 0.179 in the shear
#: flow, 0.167 in a uniform flow along x or y and 0.118 in a diagonal one; 0.125 admits the
#: paper's settings (dt = 0.01 at h = 1/25, 0.005 at 1/50).
COURANT_MAX = 0.125
#: Largest dt / lam of the AB2 relaxation (its stability limit is 1).
DT_LAM_MAX = 0.5


@dataclass
class Parameters:
    """Parameters of a run (units: L = H = 1, shear rate 1 by default).

    Attributes:
        n: Cells per side.
        we: Weissenberg number lam * shear_rate.
        dt: Time step.
        strain: Final nominal strain shear_rate * t.
        eta_s: Solvent viscosity.
        eta_p: Polymer viscosity.
        shear_rate: Imposed shear rate (the amplitude of a time-dependent one); eta_r and
            Psi1r are normalised with it.
        shear: Shear protocol: steady (start-up), reversal or oscillatory (:mod:`fdsusp.shear`).
        reverse_at: Nominal strain shear_rate * t at which a reversal happens (None: half the
            final strain).
        frequency: Angular frequency of oscillatory shear, shear_rate * cos(frequency t).
        L: Cell width.
        H: Cell height.
        law: Constitutive form module: a name in forms/ or a path to a .py file.
        newtonian: A Newtonian fluid of viscosity eta_s + eta_p (no polymer stress).
        disks: Disks as [x, y, radius] each.
        points: Collocation points per disk (one number for all, a list, or None for about
            one per element along the ring).
        repulsion: Strength F0 of the optional short-range repulsion between disks (0: off,
            as in the paper): F_i = sum_j F0 (1 - gap_ij / repulsion_range)^2 e_ij over the
            pairs closer than repulsion_range, e_ij the unit vector between the centres.
        repulsion_range: Gap below which the repulsion acts.
        output: Output folder.
        write_every: Write the fields every this many steps (the time series every step).
        snapshots: Nominal strains shear_rate * t at which to write a PNG of tr A with the
            disks (``trA_<strain>.png``, at the first step at or after each).
        allow_large_dt: Skip the explicit-stability checks on dt.
        solver: Saddle solver: "schur" factors the fixed part of (44) once and solves each
            step through the Schur complement of the moving rows (:mod:`fdsusp.schur`);
            "direct" factors the whole system at every step (the reference, slow).
    """

    n: int = 16
    we: float = 0.5
    dt: float = 0.0125
    strain: float = 3.0
    eta_s: float = 0.5
    eta_p: float = 0.5
    shear_rate: float = 1.0
    shear: str = "steady"
    reverse_at: float | None = None
    frequency: float = 1.0
    L: float = 1.0
    H: float = 1.0
    law: str = "oldroyd_b"
    newtonian: bool = False
    disks: list = field(default_factory=list)
    points: int | list | None = None
    repulsion: float = 0.0
    repulsion_range: float = 0.0
    output: str = "results/startup_shear"
    write_every: int = 10
    snapshots: list = field(default_factory=list)
    allow_large_dt: bool = False
    solver: str = "schur"

    @property
    def lam(self) -> float:
        """Relaxation time We / shear rate."""
        return self.we / self.shear_rate

    @property
    def history(self) -> Shear:
        """The imposed shear history."""
        at = self.strain / 2 if self.reverse_at is None else self.reverse_at
        return Shear(self.shear_rate, self.shear, at / self.shear_rate, self.frequency)

    @property
    def eta0(self) -> float:
        return self.eta_s + self.eta_p

    @property
    def steps(self) -> int:
        return int(round(self.strain / (self.shear_rate * self.dt)))

    @property
    def courant(self) -> float:
        """|u|max dt / h, with |u|max = shear_rate H / 2 of the particle-free cell."""
        return abs(self.shear_rate) * self.H / 2 * self.dt / (min(self.L, self.H) / self.n)

    def check(self) -> None:
        """Raise ValueError, naming the parameter and its allowed range, for bad input."""
        def need(ok, msg):
            if not ok:
                raise ValueError(msg)

        need(isinstance(self.n, int) and self.n >= 2, f"n = {self.n}: cells per side must be "
             "an integer >= 2")
        for name in ("L", "H", "shear_rate", "dt", "strain"):
            v = getattr(self, name)
            need(v > 0, f"{name} = {v} must be > 0")
        for name in ("repulsion", "repulsion_range"):
            v = getattr(self, name)
            need(v >= 0, f"{name} = {v} must be >= 0")
        need((self.repulsion > 0) == (self.repulsion_range > 0), "repulsion and "
             "repulsion_range: give both > 0 to switch the repulsion on, or neither")
        for name in ("eta_s", "eta_p"):
            v = getattr(self, name)
            need(v >= 0, f"{name} = {v}: viscosities must be >= 0")
        need(self.eta0 > 0, "eta_s + eta_p must be > 0")
        need(self.solver in SOLVERS, f"solver = {self.solver!r}: one of {', '.join(SOLVERS)}")
        need(self.shear in PROTOCOLS, f"shear = {self.shear!r}: one of {', '.join(PROTOCOLS)}")
        need(self.frequency > 0, f"frequency = {self.frequency} must be > 0")
        if self.shear == "reversal" and self.reverse_at is not None:
            need(0 < self.reverse_at < self.strain, f"reverse_at = {self.reverse_at} must be in "
                 f"(0, strain) = (0, {self.strain:g})")
        need(isinstance(self.write_every, int) and self.write_every >= 1,
             f"write_every = {self.write_every} must be an integer >= 1")
        self._check_disks()
        if self.newtonian:
            need(not self.snapshots, "snapshots (pictures of tr A) need a polymer stress: not "
                 "with newtonian")
            return
        need(all(0 <= s <= self.strain for s in self.snapshots),
             f"snapshots = {self.snapshots}: strains must be in [0, strain] = [0, {self.strain:g}]")
        need(self.we > 0, f"we = {self.we}: the Weissenberg number lam * shear_rate must be > 0")
        load(self.law).check(eta_p=self.eta_p, lam=self.lam)
        if not self.allow_large_dt:
            h = min(self.L, self.H) / self.n
            need(self.courant <= COURANT_MAX,
                 f"dt = {self.dt} gives Courant number {self.courant:.3g} > {COURANT_MAX} "
                 f"(|u|max = {self.shear_rate * self.H / 2:g}, h = {h:g}); allowed: dt <= "
                 f"{COURANT_MAX * h / (self.shear_rate * self.H / 2):.4g}, or pass "
                 "allow_large_dt (--allow-large-dt)")
            need(self.dt <= DT_LAM_MAX * self.lam,
                 f"dt = {self.dt} > {DT_LAM_MAX} lam = {DT_LAM_MAX * self.lam:g}: the explicit "
                 "stress update needs dt <= lam/2; or pass allow_large_dt (--allow-large-dt)")

    def make_disks(self) -> Disks:
        """The disks of the run, with their collocation point counts."""
        d = np.array(self.disks, dtype=float).reshape(-1, 3)
        h = min(self.L, self.H) / self.n
        if self.points is None:
            pts = np.array([default_points(r, h) for r in d[:, 2]], dtype=int)
        else:
            pts = np.broadcast_to(np.asarray(self.points, dtype=int), (len(d),)).copy()
        return Disks(d[:, :2], d[:, 2], pts)

    def _check_disks(self) -> None:
        d = np.array(self.disks, dtype=float)
        if d.size == 0:
            return
        if d.ndim != 2 or d.shape[1] != 3:
            raise ValueError(f"disks = {self.disks}: each disk is [x, y, radius]")
        rmax = min(self.L, self.H) / 2
        for i, (x, y, r) in enumerate(d):
            if not 0 < r < rmax:
                raise ValueError(f"disk {i}: radius = {r:g} must be in (0, {rmax:g}) "
                                 "(0 < r < min(L, H)/2)")
            if not (0 <= x < self.L and 0 <= y < self.H):
                raise ValueError(f"disk {i}: centre ({x:g}, {y:g}) must lie in [0, L) x [0, H) "
                                 f"= [0, {self.L:g}) x [0, {self.H:g})")
        if self.points is not None and np.size(self.points) not in (1, len(d)):
            raise ValueError(f"points = {self.points}: give one count, or one per disk "
                             f"({len(d)})")
        disks = self.make_disks()
        if (disks.points < 8).any():
            raise ValueError(f"points = {disks.points.tolist()}: each disk needs >= 8 "
                             "collocation points")
        gaps = disks.gaps(0.0, self.L, self.H)
        i, j = (int(k) for k in np.unravel_index(np.argmin(gaps), gaps.shape))
        if gaps[i, j] <= 0:
            raise ValueError(f"disks {min(i, j)} and {max(i, j)} overlap at the start (gap "
                             f"{gaps[i, j]:.3g}, periodic and Lees-Edwards images included)")

    def save(self, path: Path, **extra) -> None:
        """Write the parameters (and extra facts of the run) as JSON."""
        Path(path).write_text(json.dumps({"parameters": asdict(self), **extra}, indent=2) + "\n")

    @classmethod
    def from_file(cls, path) -> Parameters:
        """The parameters of a recorded run (``parameters.json``)."""
        data = json.loads(Path(path).read_text())["parameters"]
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"{path}: unknown parameters {sorted(unknown)}")
        return cls(**data)
