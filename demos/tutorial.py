# # Tutorial: two disks in a Giesekus fluid, from Python
#
# This tutorial builds a run of fdsusp from Python instead of the command line: a sliding
# bi-periodic cell (L = H = 1) in simple shear, two rigid, force- and torque-free disks and
# a Giesekus fluid. It steps the run in memory, reads the bulk rheology, looks at a picture
# of tr A, and finally writes a run folder that ParaView and the plots read.
#
# Run it with
#
#     python3 demos/tutorial.py [OUTPUT_FOLDER]
#     mpirun -n 2 python3 demos/tutorial.py
#
# The model and its weak form are in docs/model.md; every parameter is documented in
# `fdsusp.parameters.groups`.

# ## Parameters
#
# Parameters come in five groups: the fluid, the particles, the shear, the numerics and the
# output. Anything not given keeps its default (eta_s = eta_p = 0.5, shear rate 1, ...).
# The two disks sit point-symmetrically about the centre of the cell, so the flow keeps
# that symmetry: disk 1 stays the mirror image of disk 0 through (0.5, 0.5).

# +
import argparse
from pathlib import Path

import fdsusp  # first: one OpenBLAS thread per process (see fdsusp's docstring)
from fdsusp import Fluid, Numerics, Output, Parameters, Particles, Shear
from fdsusp.run.preflight import check_output

ap = argparse.ArgumentParser(description="The tutorial: two disks in a Giesekus fluid, run "
                             "from Python.")
ap.add_argument("output", nargs="?", default="results/tutorial",
                help="the run folder to write, new or empty (default results/tutorial)")
OUTPUT = ap.parse_args().output
try:                                  # refused before anything runs, as the demos do
    check_output(OUTPUT)
    if Path(OUTPUT).is_dir() and any(Path(OUTPUT).iterdir()):
        raise ValueError(f"output = {OUTPUT!r}: the folder holds files (a run made before?); "
                         "give a new or empty folder")
except ValueError as err:
    ap.error(str(err).replace(" (--output)", ""))
RADIUS = 0.12

P = Parameters(
    fluid=Fluid(eta_s=0.5, eta_p=0.5, we=0.5, law="giesekus", law_params={"alpha": 0.2}),
    particles=Particles(disks=[[0.3, 0.55, RADIUS], [0.7, 0.45, RADIUS]]),
    shear=Shear(protocol="steady", rate=1.0, strain=2.0),
    numerics=Numerics(n=16, dt=0.025, substeps="auto", eta_x=0.5),
    output=Output(folder=OUTPUT, write_every=10),
)
# -

# The flow is solved every macro step dt = 0.025; the polymer stress is advanced in
# substeps of it ("auto": as many as keep the Courant number of the substep within its limit,
# here 2) with both-sides diffusion eta_x = eta_s, which stabilises the explicit coupling of
# stress and flow (docs/model.md, time stepping). `substeps=1, eta_x=0` is the paper's scheme.
#
# `Parameters.of` takes the flat names of the command-line options instead, for instance
# `Parameters.of(n=16, we=0.5, law="giesekus", disks=[...])`. Bad values are refused with
# a `ValueError` that names the parameter and its allowed range:

try:
    P.replace(we=-1.0).check()
except ValueError as err:
    print(f"refused: {err}")

# ## A simulation in memory
#
# `Simulation` builds the mesh, the flow problem (28)-(30) with its constraint rows, the
# polymer stress and the bodies. It writes nothing. `advance(until=strain)` steps to a strain
# and returns the last row of the time series: the bulk stress, eta_r, Psi1_r and the
# position, velocity and spin of every disk.

sim = fdsusp.Simulation(P)
row = sim.advance(until=1.0)
if sim.comm.rank == 0:
    print(f"strain {row['strain']:.3g}: eta_r = {row['eta_r']:.5f}, "
          f"Psi1_r = {row['psi1_r']:.5f}")
    print(f"disk 0 at ({row['x_0']:.5f}, {row['y_0']:.5f}), disk 1 at "
          f"({row['x_1']:.5f}, {row['y_1']:.5f})")

# Calling it again goes on from there; `rows(until=...)` yields every step's row instead.
# Here we follow the gap between the two disks (`Bodies.gaps` includes the periodic and
# Lees-Edwards images).

gaps = [sim.bodies.gaps(sim.frame)[0, 1] for _ in sim.rows(until=1.5)]
if sim.comm.rank == 0:
    print(f"smallest gap between strain 1 and 1.5: {min(gaps):.4f}")

# ## A picture
#
# `snapshot` draws tr A of the conformation, sampled from the discontinuous stress, with the
# disks, their images and the collocation points (pyvista, off screen), beside the run's
# folder (whose parent may not exist yet in a fresh checkout: `results/`).

Path(OUTPUT).parent.mkdir(parents=True, exist_ok=True)
sim.snapshot(f"{OUTPUT}_trA.png")
sim.close()

# ```{figure} /figures/tutorial_trA.png
# :width: 60%
#
# `results/tutorial_trA.png`: tr A at strain 1.5, two disks in the Giesekus fluid
# ```

# ## A run that writes its folder
#
# `Runner` steps a simulation with the observers of its outputs: the time series, the fields
# for ParaView (`fields.xdmf`), the rings, pictures, a movie and checkpoints, as the demos do.
# A new output is one `fdsusp.Observer`, with hooks called at the start, after every step's
# move and solve, at a checkpoint and at the end. This one keeps the largest spin.


class Spin(fdsusp.Observer):
    """The largest |omega| of disk 0 over the run."""

    def __init__(self):
        self.largest = 0.0

    def row(self, sim, row):
        self.largest = max(self.largest, abs(row["omega_0"]))


spin = Spin()
sim = fdsusp.Simulation(P)
last = fdsusp.Runner(sim, observers=[spin]).run(progress=False)
sim.close()
if sim.comm.rank == 0:
    print(f"strain {last['strain']:.3g}: eta_r = {last['eta_r']:.5f}, "
          f"Psi1_r = {last['psi1_r']:.5f}, largest |omega_0| = {spin.largest:.5f}")
    print(f"time series, fields.xdmf and parameters.json in {OUTPUT}")

# ## What it prints
#
# Serially, `python3 demos/tutorial.py` prints
#
# ```text
# refused: we = -1.0: the Weissenberg number lam * shear_rate must be > 0
# strain 1: eta_r = 1.09440, Psi1_r = 0.53465
# disk 0 at (0.33135, 0.55849), disk 1 at (0.66865, 0.44151)
# smallest gap between strain 1 and 1.5: 0.0918
# strain 2: eta_r = 1.15376, Psi1_r = 0.74868, largest |omega_0| = 0.40666
# time series, fields.xdmf and parameters.json in results/tutorial
# ```
