"""The cell without a seam: a configuration and its translate along x by whole cells of the
mesh give the same solution to round-off, at the first solve and over a run. The translation
maps the mesh and every tie onto themselves: those of u (lambda_h, and the mortar, whose
periodic multiplier has no ends at x = 0, L) and those of the DEVSS variable e (docs/model.md,
The DEVSS variable across the sides). Before e was tied and the multiplier periodic, a disk
astride x = 0 and its translate by half the cell differed by 5e-5 in omega at n = 20, one
astride the sliding sides by 5e-4.

The velocity reference u(0, H/2) = 0 sits at one node, which the translation does not map onto
itself: the bodies' velocities then differ by one common vector (a Galilean frame), which
the stress and the spins do not see at the first solve. Over a run that frame moves the bodies
apart (the point frame: 1e-5 to 2e-2 in the stress after five steps), so the runs take the
balanced frame, whose c = -(mean u over Gamma3 + over Gamma1)/2 does not depend on where the
sides fall (balanced in x only, as it was: 2e-5 to 2e-3)."""

import numpy as np
import pytest

import fdsusp

pytestmark = pytest.mark.mpi      # the tied rows and the solution over ranks

N = 16
STRESS = ("sigma11", "sigma22", "sigma12", "sigma12_h", "N1", "eta_r")


def disk(x, y, r):
    return {"shape": "circle", "center": [x, y], "radius": r}


def ellipse(x, y, a, b, angle):
    return {"shape": "ellipse", "center": [x, y], "axes": [a, b], "angle": angle}


def moved(bodies, dx):
    """The bodies translated by dx along x, centres back into the unit cell."""
    return [{**b, "center": [(b["center"][0] + dx) % 1.0, b["center"][1]]} for b in bodies]


def run(bodies, folder, steps=0, newtonian=False, frame="point"):
    """The time-series rows of a run at We = 0.5 (or Newtonian) to ``steps`` steps."""
    P = fdsusp.Parameters.of(n=N, dt=0.01, strain=max(steps, 1) * 0.01, we=0.5,
                             newtonian=newtonian, bodies=bodies, frame=frame,
                             output=str(folder))
    sim = fdsusp.Simulation(P)
    rows = [sim.solve()]
    while sim.step < steps:
        rows.append(sim.next_step())
    sim.close()
    return rows


def differences(a, b, count):
    """The largest difference of the stress (relative to its largest column) and of the
    spins over the rows; the common difference of the bodies' velocities (the frame) and the
    largest departure from it."""
    scale = max(abs(r[k]) for r in a for k in STRESS)
    stress = max(abs(ra[k] - rb[k]) for ra, rb in zip(a, b) for k in STRESS) / scale
    spins = max(abs(ra[f"omega_{i}"] - rb[f"omega_{i}"]) for ra, rb in zip(a, b)
                for i in range(count))
    dU = np.array([[ra[f"u_{i}"] - rb[f"u_{i}"], ra[f"v_{i}"] - rb[f"v_{i}"]]
                   for ra, rb in zip(a, b) for i in range(count)]).reshape(len(a), count, 2)
    return stress, spins, dU[:, :1], np.abs(dU - dU[:, :1]).max()


# (bodies, translation along x): whole cells of the n = 16 mesh
FIRST = {
    "disk astride x = 0": ([disk(0.0, 0.47, 0.2)], 0.5),
    "ellipse astride x = 0": ([ellipse(0.03, 0.47, 0.2, 0.1, 0.4)], 0.5),
    "several bodies": ([ellipse(0.97, 0.45, 0.2, 0.1, 0.3), disk(0.3, 0.03, 0.12),
                        ellipse(0.6, 0.7, 0.2, 0.1, -0.4)], 0.5),
    "disk astride the sliding sides": ([disk(0.13, 0.0, 0.2)], 0.25),
}


@pytest.mark.parametrize("name", FIRST)
def test_translation_first_solve(name, shared_tmp):
    """The first solve of a configuration and of its translate: the stress and the spins
    equal to round-off; the velocities of all bodies differ by one vector (the frame)."""
    bodies, dx = FIRST[name]
    a = run(bodies, shared_tmp / "a")
    b = run(moved(bodies, dx), shared_tmp / "b")
    stress, spins, frame, departure = differences(a, b, len(bodies))
    print(f"{name}: stress {stress:.1e}, spins {spins:.1e}, frame {frame.ravel()}, "
          f"departure {departure:.1e}")
    assert stress < 1e-10 and spins < 1e-10
    assert departure < 1e-10


def test_translation_along_the_sliding_sides_newtonian(shared_tmp):
    """Without e too: a Newtonian disk astride the sliding sides and its translate along them
    (with free ends at x = 0, L the mortar's multiplier gave 7.5e-5 in omega at n = 20)."""
    bodies, dx = FIRST["disk astride the sliding sides"]
    a = run(bodies, shared_tmp / "a", newtonian=True)
    b = run(moved(bodies, dx), shared_tmp / "b", newtonian=True)
    stress, spins, _, departure = differences(a, b, 1)
    assert stress < 1e-10 and spins < 1e-10


@pytest.mark.parametrize("name", FIRST)
def test_translation_over_a_run(name, shared_tmp):
    """Five steps of a configuration and of its translate, in the balanced frame: the stress,
    the spins and the velocities the same to round-off at every step (measured 1e-14 to
    4e-13), the velocities with no common difference (the frame is the same in both)."""
    bodies, dx = FIRST[name]
    a = run(bodies, shared_tmp / "a", steps=5, frame="balanced")
    b = run(moved(bodies, dx), shared_tmp / "b", steps=5, frame="balanced")
    stress, spins, frame, departure = differences(a, b, len(bodies))
    print(f"{name}: stress {stress:.1e}, spins {spins:.1e}, frame {np.abs(frame).max():.1e}")
    assert abs(a[-1]["shift"] - 0.05) < 1e-12                # the rows did run
    assert stress < 1e-11 and spins < 1e-11
    assert np.abs(frame).max() < 1e-11 and departure < 1e-11
