"""Load the UFL form modules of ``forms/`` (or a user's copy) by path.

The modules are plain files, not an installed package: a user copies one, edits it and points a
run at the copy (``--law path/to/my_law.py``).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

__all__ = ["FORMS_DIR", "load"]

#: The forms shipped with fdsusp.
FORMS_DIR = Path(__file__).resolve().parent.parent / "forms"

_cache: dict[Path, ModuleType] = {}


def load(name: str | Path) -> ModuleType:
    """A form module, by name in ``forms/`` ("oldroyd_b") or by path to a .py file."""
    p = Path(name)
    if p.suffix != ".py":
        p = FORMS_DIR / f"{name}.py"
    p = p.resolve()
    if not p.is_file():
        known = sorted(f.stem for f in FORMS_DIR.glob("*.py"))
        raise ValueError(f"form module '{name}' not found: give a path to a .py file or one of "
                         f"{known}")
    if p not in _cache:
        spec = importlib.util.spec_from_file_location(f"fdsusp_forms_{p.stem}", p)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        _cache[p] = mod
    return _cache[p]
