"""Compile CasADi Functions to native code, cached on disk.

CasADi's SX virtual machine evaluates the collocation interval function at
about 10 us per interval; the same graph compiled by a C compiler runs about
ten times faster, and it is the inner loop of every Newton step.  The C code
is generated once per graph and compiled into a shared library kept under
``$CRANKSYNTH_CACHE`` (default ``~/.cache/cranksynth``), keyed by a hash of the
serialized graph and the CasADi version, so later processes load it in
milliseconds.

Set ``CRANKSYNTH_JIT=0`` to use the virtual machine instead.  If no C
compiler works, the virtual machine is used and a warning says so once (the
results are identical; only speed differs).
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca

_warned = False

#: Generated C code above this size (bytes) is compiled at -O1, below it at -O2.
#: For the large graphs (the distributed rod's stage parts, 206-268 kB, the
#: two-mode Galerkin rod's condensed interval function, 508 kB) -O1 runs within
#: 2 % of -O2 (3.45 against 3.38 ms for the parts at 96 points, 0.21 against
#: 0.22 ms for the Galerkin function at 24 intervals) and compiles in half to two
#: thirds of the time (0.50 against 0.94 s, 2.2 against 3.3 s of CPU); for smaller
#: ones -O2 pays (the printed rod's condensed function, 116 kB: 103 against 112 us).
O1_ABOVE = 150_000


def _flags(csize: int) -> list[str]:
    return ["-O1" if csize > O1_ABOVE else "-O2", "-fPIC", "-shared"]


def cache_dir() -> Path:
    base = os.environ.get("CRANKSYNTH_CACHE") or os.path.join(
        os.path.expanduser("~"), ".cache", "cranksynth")
    return Path(base)


def _compiler() -> str | None:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    return cc


def c_name(text: str) -> str:
    """``text`` as part of a C identifier (the names of the compiled functions): every
    character that is not a word character becomes an underscore."""
    return re.sub(r"\W", "_", text)


def compiled(f: ca.Function) -> ca.Function:
    """A natively compiled equivalent of ``f`` (or ``f`` itself on failure)."""
    global _warned
    if os.environ.get("CRANKSYNTH_JIT", "1") == "0":
        return f
    cc = _compiler()
    if cc is None:
        if not _warned:
            warnings.warn("no C compiler found: CasADi functions run in the (slower) virtual "
                          "machine", RuntimeWarning, stacklevel=2)
            _warned = True
        return f
    # the optimization level is not part of the key: a library built at -O1 or -O2 (no
    # fast-math at either) computes the same function, so either serves
    key = hashlib.sha256((ca.__version__ + f.serialize()).encode()).hexdigest()[:20]
    name = f.name()
    d = cache_dir()
    lib = d / f"{name}_{key}.so"
    if not lib.exists():
        try:
            d.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=d) as tmp:
                cfile = Path(tmp) / f"{name}.c"
                cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
                cg.add(f)
                cg.generate(tmp + os.sep)
                out = Path(tmp) / f"{name}.so"
                subprocess.run([cc, *_flags(cfile.stat().st_size), str(cfile), "-o", str(out), "-lm"],
                               check=True, capture_output=True, timeout=300)
                os.replace(out, lib)   # atomic: concurrent processes never see half a file
        except (OSError, subprocess.SubprocessError) as exc:
            if not _warned:
                warnings.warn(f"compiling {name} failed ({exc}); using the CasADi virtual machine",
                              RuntimeWarning, stacklevel=2)
                _warned = True
            return f
    return ca.external(name, str(lib))
