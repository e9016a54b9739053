"""One BLAS thread around cranksynth's small batched linear algebra.

The collocation blocks are many small matrices (the distributed rod's stage
Schur complements are 116 x 116 for one mode, the mesh maps 58 x 58): OpenBLAS
gains nothing from threads on them, and on a machine whose cores are busy its
spinning threads make each call wait for a core, which on a loaded machine
costs up to two orders of magnitude (docs/distributed.md section 8.2
measures it).

:func:`single_threaded` sets every OpenBLAS loaded in the process (numpy's and
scipy's each bundle one) to one thread for the duration of a call and
restores the previous counts afterwards; where no OpenBLAS is found (another
BLAS, or no ``/proc/self/maps``) it does nothing.
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Callable
from typing import TypeVar

F = TypeVar("F", bound=Callable)

# (get, set) entry points of the OpenBLAS builds numpy and scipy ship, and of a plain one
_NAMES = (("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
          ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
          ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
          ("openblas_get_num_threads", "openblas_set_num_threads"))


@functools.cache
def _libraries() -> tuple:
    """The (get, set) thread-count functions of the OpenBLAS libraries loaded now."""
    try:
        with open("/proc/self/maps") as fh:
            paths = sorted({ln.split()[-1] for ln in fh if "openblas" in ln.lower() and ".so" in ln})
    except OSError:
        return ()
    out = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for get, set_ in _NAMES:
            if hasattr(lib, get) and hasattr(lib, set_):
                g, s = getattr(lib, get), getattr(lib, set_)
                g.restype, s.argtypes = ctypes.c_int, [ctypes.c_int]
                out.append((g, s))
                break
    return tuple(out)


def single_threaded(fn: F) -> F:
    """Decorator: run ``fn`` with one OpenBLAS thread (see the module docstring)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        libs = _libraries()
        old = [g() for g, _ in libs]
        if all(n == 1 for n in old):
            return fn(*args, **kwargs)
        for _, s in libs:
            s(1)
        try:
            return fn(*args, **kwargs)
        finally:
            for (_, s), n in zip(libs, old, strict=True):
                s(n)

    return wrapper  # type: ignore[return-value]
