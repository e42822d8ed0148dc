"""Keep BLAS single-threaded in simulator processes.

The model solves many small (tens to ~130 unknowns) dense systems per step; a
multi-threaded OpenBLAS spends far longer synchronising its threads than
computing on them (measured here: 2 ms single-threaded against 130 ms with
the default threads on a busy two-core machine, for a 128 x 128 solve).
"""

from __future__ import annotations

import ctypes
import os

_SETTERS = ("openblas_set_num_threads", "scipy_openblas_set_num_threads64_",
            "openblas_set_num_threads64_", "scipy_openblas_set_num_threads")  # fmt: skip


def limit_threads(count: int = 1) -> bool:
    """Set the loaded OpenBLAS to `count` threads; True if one was found."""
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
        os.environ[var] = str(count)
    done = False
    try:
        with open("/proc/self/maps") as maps:
            paths = {line.split()[-1] for line in maps if "openblas" in line.lower()}
    except OSError:
        return False
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in _SETTERS:
            setter = getattr(lib, name, None)
            if setter is not None:
                setter(ctypes.c_int(count))
                done = True
                break
    return done
