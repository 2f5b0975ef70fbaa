"""OpenBLAS runs one thread per process (fdsusp's policy, its package docstring) whether
fdsusp is imported before numpy or after it, unless the user's environment says otherwise;
the oracle is OpenBLAS's own count."""

import os
import subprocess
import sys

import pytest

QUERY = """
import ctypes, os, sys
{first}
blas = ctypes.CDLL("libopenblas.so.0", mode=os.RTLD_NOLOAD)
print(blas.openblas_get_num_threads())
"""


def threads(first: str, **env) -> int | None:
    """OpenBLAS's thread count in a fresh process that runs ``first`` (None: no OpenBLAS)."""
    base = {k: v for k, v in os.environ.items()
            if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", QUERY.format(first=first)], text=True,
                         capture_output=True, env={**base, **env})
    return int(out.stdout) if out.returncode == 0 else None


@pytest.mark.serial
def test_one_openblas_thread_whatever_the_import_order():
    bare = threads("import numpy")
    if bare is None:
        pytest.skip("numpy's BLAS is not OpenBLAS")
    if os.cpu_count() and os.cpu_count() > 1:
        assert bare > 1                         # the default the policy changes
    assert threads("import fdsusp; import numpy") == 1
    assert threads("import numpy; import fdsusp") == 1      # was the default
    assert threads("import numpy; import fdsusp", OPENBLAS_NUM_THREADS="2") == 2
