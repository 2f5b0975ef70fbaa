"""The layers of the package (docs/model.md, Code map): the pure modules and the parameters
load neither DOLFINx nor PETSc, and the modules import nothing of the layers above them."""

import ast
import subprocess
import sys

import pytest
from support import ROOT

#: The layers, lowest first (docs/model.md).
LAYERS = [
    ["frame", "overlap", "ab2", "shear", "laws", "solvers", "shapes", "particles",
     "configurations", "formfiles", "checkpoint", "plots", "pictures", "intervals",
     "microstructure"],
    ["parameters", "average"],
    ["compat", "cell", "boundary", "numbering", "constraints", "collocation", "saddle", "schur",
     "invariant", "flow", "polymer", "bulk", "output"],
    ["simulation", "checks", "observers"],
    ["runner", "cli", "sweep", "verify"],
]
LEVEL = {m: k for k, layer in enumerate(LAYERS) for m in layer}


def _imports(module: str) -> set[str]:
    """The fdsusp modules a module imports, at its top or inside functions (read, not run)."""
    tree = ast.parse((ROOT / "fdsusp" / f"{module}.py").read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            if node.module == "fdsusp":
                out |= {a.name for a in node.names}
            elif node.module.startswith("fdsusp."):
                out.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            out |= {a.name.split(".")[1] for a in node.names if a.name.startswith("fdsusp.")}
    return out & set(LEVEL)


def test_every_module_has_a_layer():
    files = {p.stem for p in (ROOT / "fdsusp").glob("*.py")} - {"__init__"}
    assert files == set(LEVEL)


@pytest.mark.parametrize("module", sorted(LEVEL))
def test_no_arrow_up(module):
    """A module imports only from its own layer or below."""
    up = sorted(m for m in _imports(module) if LEVEL[m] > LEVEL[module])
    assert not up, f"{module} (layer {LEVEL[module] + 1}) imports {up} from above"


@pytest.mark.serial
def test_pure_modules_load_no_dolfinx_or_petsc():
    """Importing the pure layers and fdsusp itself, and checking a run's parameters, loads
    neither DOLFINx nor PETSc."""
    code = ("import sys, fdsusp\n"
            + "".join(f"import fdsusp.{m}\n" for m in LAYERS[0] + LAYERS[1])
            + "P = fdsusp.Parameters.of(n=8, disks=[[0.5, 0.5, 0.2]])\nP.check()\n"
            + "print(sorted(m for m in ('dolfinx', 'petsc4py') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split("\n")[-2] == "[]"
