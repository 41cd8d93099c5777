"""CasADi Functions as compiled C: generated code built by the system C compiler, cached on disk.

`compiled(fun)` returns a `casadi.external` with `fun`'s inputs and outputs. CasADi generates
the operations of `fun`'s algorithm in their order and the compiler keeps IEEE semantics (no
-ffast-math), so the results are bit for bit `fun`'s (test_mpc checks it), at a fraction of the
virtual machine's cost for the large expanded linearisations of the MPC. `CFunction(fun)` calls
the same library through ctypes on numpy vectors, without CasADi's per-call conversions: the
plant's RK4 period and the controller's one-step prediction (its training target) run that way,
bit for bit the interpreted Function's numbers (test_dynamics, test_mpc).

Cache: `$USV_CACHE_DIR`, else `$XDG_CACHE_HOME/usv_core`, else `~/.cache/usv_core`; one shared
library per function, named by the SHA-256 of its serialized form, the compiler command and the
CasADi version, so a changed model, horizon or weight set builds anew and an unchanged one is
loaded at once. A build goes to a temporary file renamed into place (concurrent processes cannot
see a partial library).
The compiler is `$CC` or `cc`; building the MPC's linearisation takes ~20 s on the 2-core
machine (once per machine and configuration).
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from usv_core.errors import UsvError

CFLAGS = ("-O1", "-fPIC", "-shared")  # -O2 runs no faster here and compiles 2-3x longer


class CompileError(UsvError, RuntimeError):
    """The C compiler is missing or failed; the message says which and how."""


def cache_dir() -> Path:
    if os.environ.get("USV_CACHE_DIR"):
        return Path(os.environ["USV_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "usv_core"


def compiled(fun: ca.Function) -> ca.Function:
    """`fun` as a compiled external Function (built, or loaded from the cache)."""
    return ca.external(fun.name(), str(library(fun)))


class CFunction:
    """`fun` compiled (as `compiled`) and called through ctypes on numpy vectors: the same numbers
    without CasADi's per-call conversions (~50 us of a small Function's ~55 us here). Dense
    inputs and outputs only; one instance is one set of work buffers (not for concurrent calls)."""

    def __init__(self, fun: ca.Function):
        if not all(fun.sparsity_in(i).is_dense() for i in range(fun.n_in())) or \
                not all(fun.sparsity_out(i).is_dense() for i in range(fun.n_out())):
            raise CompileError(f"{fun.name()}: CFunction needs dense inputs and outputs")
        lib = ctypes.CDLL(str(library(fun)))
        self._fun = getattr(lib, fun.name())
        sizes = [ctypes.c_longlong() for _ in range(4)]   # casadi_int: long long
        getattr(lib, f"{fun.name()}_work")(*[ctypes.byref(v) for v in sizes])
        n_arg, n_res, n_iw, n_w = (int(v.value) for v in sizes)
        self._inputs = [np.zeros(fun.nnz_in(i)) for i in range(fun.n_in())]
        self.outputs = [np.zeros(fun.nnz_out(i)) for i in range(fun.n_out())]
        self._iw = np.zeros(max(n_iw, 1), dtype=np.int64)
        self._w = np.zeros(max(n_w, 1))
        pointer = ctypes.POINTER(ctypes.c_double)
        self._arg = (pointer * max(n_arg, 1))(*[a.ctypes.data_as(pointer) for a in self._inputs])
        self._res = (pointer * max(n_res, 1))(*[r.ctypes.data_as(pointer) for r in self.outputs])
        self._iw_p = self._iw.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong))
        self._w_p = self._w.ctypes.data_as(pointer)
        self.name = fun.name()

    def __call__(self, *args) -> list[np.ndarray]:
        """The outputs for `args` (one array-like per input); the returned arrays are reused by
        the next call."""
        if len(args) != len(self._inputs):
            raise CompileError(f"{self.name} takes {len(self._inputs)} inputs, got {len(args)}")
        for buffer, value in zip(self._inputs, args):
            buffer[:] = value
        if self._fun(self._arg, self._res, self._iw_p, self._w_p, 0):
            raise CompileError(f"{self.name}: the compiled function failed")
        return self.outputs


def library(fun: ca.Function) -> Path:
    """The cached shared library of `fun`'s generated C (built when missing)."""
    compiler = os.environ.get("CC") or "cc"
    key = hashlib.sha256(" ".join((fun.serialize(), compiler, *CFLAGS, ca.__version__)).encode())
    path = cache_dir() / f"{fun.name()}-{key.hexdigest()[:20]}.so"
    if not path.exists():
        if shutil.which(compiler) is None:
            raise CompileError(f"no C compiler '{compiler}' on PATH (set CC) to compile {fun.name()}")
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix="usv_casadi_") as tmp:
            generator = ca.CodeGenerator(f"{fun.name()}.c", {"with_header": False})
            generator.add(fun)
            generator.generate(tmp + os.sep)
            partial = path.with_suffix(f".{os.getpid()}.tmp")
            result = subprocess.run([compiler, *CFLAGS, str(Path(tmp) / f"{fun.name()}.c"), "-o", str(partial)],
                                    capture_output=True, text=True)
            if result.returncode != 0:
                partial.unlink(missing_ok=True)
                raise CompileError(f"compiling {fun.name()} with {compiler} failed: "
                                   f"{result.stderr.strip()[-500:]}")
            os.replace(partial, path)
    return path
