"""CasADi Functions as compiled C: generated code built by the system C compiler, cached on disk.

`compiled(fun)` returns a `casadi.external` with `fun`'s inputs and outputs. CasADi generates
the operations of `fun`'s algorithm in their order and the compiler keeps IEEE semantics (no
-ffast-math), so the results are bit for bit `fun`'s (test_mpc checks it), at a fraction of the
virtual machine's cost for the large expanded linearisations of the MPC.

Cache: `$USV_CACHE_DIR`, else `$XDG_CACHE_HOME/usv_core`, else `~/.cache/usv_core`; one shared
library per function, named by the SHA-256 of its serialized form, the compiler command and the
CasADi version, so a changed model, horizon or weight set builds anew and an unchanged one is
loaded at once. A build goes to a temporary file renamed into place (concurrent processes cannot
see a partial library).
The compiler is `$CC` or `cc`; building the MPC's linearisation takes ~20 s on the 2-core
machine (once per machine and configuration).
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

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
    compiler = os.environ.get("CC") or "cc"
    key = hashlib.sha256(" ".join((fun.serialize(), compiler, *CFLAGS, ca.__version__)).encode())
    library = cache_dir() / f"{fun.name()}-{key.hexdigest()[:20]}.so"
    if not library.exists():
        if shutil.which(compiler) is None:
            raise CompileError(f"no C compiler '{compiler}' on PATH (set CC) to compile {fun.name()}")
        library.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix="usv_casadi_") as tmp:
            generator = ca.CodeGenerator(f"{fun.name()}.c", {"with_header": False})
            generator.add(fun)
            generator.generate(tmp + os.sep)
            partial = library.with_suffix(f".{os.getpid()}.tmp")
            result = subprocess.run([compiler, *CFLAGS, str(Path(tmp) / f"{fun.name()}.c"), "-o", str(partial)],
                                    capture_output=True, text=True)
            if result.returncode != 0:
                partial.unlink(missing_ok=True)
                raise CompileError(f"compiling {fun.name()} with {compiler} failed: "
                                   f"{result.stderr.strip()[-500:]}")
            os.replace(partial, library)
    return ca.external(fun.name(), str(library))
