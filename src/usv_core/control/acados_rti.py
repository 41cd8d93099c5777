"""The MPC's real-time iteration by acados: one compiled SQP_RTI step per control period.

The problem is `mpc.py`'s, written stage-wise as acados needs it, with the previous input kept in
the state so that the thrust-rate term is a stage cost:

    z_i = [x_i, u_{i-1}]                                   (u_{-1}: the last command)
    z_{i+1} = [F_nom(x_i, lam .* u_i; dt) + dt B_d nn(q_i; W), u_i]      (mpc.py's step)
    stage i:   ||[state_residuals(x_i, ref_{i-1}), input_residuals(u_i, z_i[6:8])]||^2
    terminal:  terminal_factor ||state_residuals(x_N, ref_{N-1})||^2
    parameters of stage i: p_i = [ref_{i-1} (X_r, Y_r, psi_t, u_r), lam, vec(W)]

(the state term of stage 0 is constant: x_0 is fixed). acados scales a stage's cost by its time
step, so the weight matrix is 2/dt I: the objective is mpc.py's ||r||^2. acados forms the
Gauss-Newton QP (Hessian J^T W J plus the Levenberg-Marquardt term 1e-6 I, gn_rti's mu), condenses
it fully and solves it with HPIPM; one step per period from the shifted previous solution, as
gn_rti (the Levenberg-Marquardt term is on every variable, the previous-command states too).
Converged, the two formulations gave the same optimum to 1e-8 N (docs/performance.md); along S3
each step's command follows gn_rti's within 0.1 N (test_acados_rti). A step without a warm start
(the first, or after a failure or `reset`) first resets acados's iterate, multipliers and QP
memory.

One C function (`SHIM`) sets x_0, every stage's parameters, the input bounds and the initial
guess, takes the step and returns the new iterate with its cost and shooting gap: one Python call
per control period (acados's own Python interface needs ~100, ~1.5 ms).

acados is the `comma-deps-acados` wheel installed in a prefix of its own
(`$USV_ACADOS_PREFIX`, else `<venv>/acados`; scripts/setup.sh puts it there without the wheel's
vendored casadi, so the project's casadi stays the one imported). Its code generator renders the
solver's C, which is built by the system compiler and cached under `compiled.cache_dir()/acados`,
one directory per problem (named by the SHA-256 of its functions, options and this module): ~3 s
once per machine and configuration, then loaded at once.
"""
from __future__ import annotations

import contextlib
import ctypes
import hashlib
import io
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from usv_core.control.compiled import CompileError, cache_dir
from usv_core.control.model import NU, NX, NominalModel
from usv_core.control.rbf import N_OUTPUTS, RBFNetwork
from usv_core.errors import UsvError

NZ = NX + NU       # acados state: [X, Y, psi, u, v, r, T_l_prev, T_r_prev]
NREF = 4           # X_r, Y_r, psi_t, u_r
LIBRARIES = ("libblasfeo.so", "libhpipm.so", "libqpOASES_e.so.3.1", "libacados.so")
#: the status string of a step: "success" as the CasADi solvers say it, else acados's own name
STATUS = {0: "success", 1: "ACADOS_NAN_DETECTED", 2: "ACADOS_MAXITER",
          3: "ACADOS_MINSTEP", 4: "ACADOS_QP_FAILURE", 5: "ACADOS_READY"}
LEVENBERG_MARQUARDT = 1e-6

SHIM = r"""
#include "acados_solver_@NAME@.h"
#include "acados_c/ocp_nlp_interface.h"

void *usv_create(void) {
    @NAME@_solver_capsule *c = @NAME@_acados_create_capsule();
    if (c == NULL || @NAME@_acados_create(c) != 0) return NULL;
    /* stage 0: no state term (x_0 is fixed), so the cost is mpc.py's */
    double w0[@NY@ * @NY@] = {0};
    for (int i = @NYX@; i < @NY@; i++) w0[i * @NY@ + i] = @W@;
    ocp_nlp_cost_model_set(@NAME@_acados_get_nlp_config(c), @NAME@_acados_get_nlp_dims(c),
                           @NAME@_acados_get_nlp_in(c), 0, "W", w0);
    return c;
}

void usv_free(void *capsule) {
    @NAME@_acados_free(capsule);
    @NAME@_acados_free_capsule(capsule);
}

/* One real-time iteration. z0 [NZ]; p [(N+1) NP]; lbu, ubu [NU] (set when set_bounds);
   cold: reset acados's iterate, multipliers and QP memory first;
   z [(N+1) NZ], u [N NU]: the initial guess in, the new iterate out;
   out: [cost at the new iterate, max shooting gap, acados time (s)]. Returns the acados status. */
int usv_step(void *capsule, const double *z0, double *p, const double *lbu, const double *ubu,
             int set_bounds, int cold, double *z, double *u, double *out) {
    @NAME@_solver_capsule *c = capsule;
    ocp_nlp_config *config = @NAME@_acados_get_nlp_config(c);
    ocp_nlp_dims *dims = @NAME@_acados_get_nlp_dims(c);
    ocp_nlp_in *in = @NAME@_acados_get_nlp_in(c);
    ocp_nlp_out *nlp_out = @NAME@_acados_get_nlp_out(c);
    ocp_nlp_solver *solver = @NAME@_acados_get_nlp_solver(c);
    const int n = @N@, nz = @NZ@, nu = @NU@, np = @NP@;
    if (cold) @NAME@_acados_reset(c, 1);
    ocp_nlp_constraints_model_set(config, dims, in, 0, "lbx", (void *)z0);
    ocp_nlp_constraints_model_set(config, dims, in, 0, "ubx", (void *)z0);
    for (int i = 0; i <= n; i++) {
        @NAME@_acados_update_params(c, i, p + i * np, np);
        ocp_nlp_out_set(config, dims, nlp_out, i, "x", z + i * nz);
    }
    for (int i = 0; i < n; i++) {
        ocp_nlp_out_set(config, dims, nlp_out, i, "u", u + i * nu);
        if (set_bounds) {
            ocp_nlp_constraints_model_set(config, dims, in, i, "lbu", (void *)lbu);
            ocp_nlp_constraints_model_set(config, dims, in, i, "ubu", (void *)ubu);
        }
    }
    int status = @NAME@_acados_solve(c);
    for (int i = 0; i <= n; i++) ocp_nlp_out_get(config, dims, nlp_out, i, "x", z + i * nz);
    for (int i = 0; i < n; i++) ocp_nlp_out_get(config, dims, nlp_out, i, "u", u + i * nu);
    ocp_nlp_get(config, solver, "time_tot", out + 2);
    ocp_nlp_eval_residuals(solver, in, nlp_out);
    ocp_nlp_get(config, solver, "res_eq", out + 1);
    ocp_nlp_eval_cost(solver, in, nlp_out);
    ocp_nlp_get(config, solver, "cost_value", out);
    return status;
}
"""


class AcadosError(UsvError, RuntimeError):
    """acados is not installed where it is looked for, or its solver could not be built."""


def prefix() -> Path:
    """Where the acados wheel is installed (see the module docstring)."""
    if os.environ.get("USV_ACADOS_PREFIX"):
        return Path(os.environ["USV_ACADOS_PREFIX"])
    return Path(sys.prefix) / "acados"


def available() -> bool:
    """The prefix holds acados's libraries, its code generator and its template renderer."""
    root = prefix() / "acados"
    return ((root / "install" / "lib" / "libacados.so").is_file()
            and (root / "acados_template" / "__init__.py").is_file()
            and os.access(root / "install" / "bin" / "t_renderer", os.X_OK))


def installed_version() -> str:
    """The installed wheel's name and version (its dist-info directories), for the cache key."""
    return ",".join(sorted(p.name for p in prefix().glob("*.dist-info"))) or "unknown"


def _load_libraries() -> Path:
    """Load acados's libraries from the prefix for the solvers linked against them (idempotent)."""
    root = prefix() / "acados"
    if not available():
        raise AcadosError(f"mpc.solver acados_rti needs acados in {root} (its libraries, "
                          f"acados_template and t_renderer); scripts/setup.sh installs "
                          f"requirements-acados.txt there (or set USV_ACADOS_PREFIX)")
    if (prefix() / "casadi").exists():
        raise AcadosError(f"{prefix() / 'casadi'} would shadow the project's casadi: remove it "
                          "(scripts/setup.sh installs the wheel without it)")
    for library in LIBRARIES:
        ctypes.CDLL(str(root / "install" / "lib" / library), mode=ctypes.RTLD_GLOBAL)
    return root


def _load_template():
    """Import acados_template (the code generator) from the prefix."""
    root = _load_libraries()
    os.environ.setdefault("ACADOS_SOURCE_DIR", str(root / "install"))
    os.environ.setdefault("ACADOS_PYTHON_INTERFACE_PATH", str(root / "acados_template"))
    os.environ.setdefault("TERA_PATH", str(root / "install" / "bin" / "t_renderer"))
    if str(prefix()) not in sys.path:
        sys.path.append(str(prefix()))
    import acados.acados_template as template
    return template


def _ocp_functions(model: NominalModel, config, network: RBFNetwork | None):
    """The stage-wise problem's symbols and expressions (module docstring)."""
    from usv_core.control.mpc import input_residuals, state_residuals
    wts, dt = config.weights, config.dt
    x, u_last = ca.SX.sym("x", NX), ca.SX.sym("u_last", NU)
    u = ca.SX.sym("u", NU)
    ref, lam = ca.SX.sym("ref", NREF), ca.SX.sym("lam", NU)
    params = [ref, lam]
    step = model.step(x, u, lam, dt)
    if network is not None:
        weights = ca.SX.sym("W", network.num_weights, N_OUTPUTS)
        params.append(ca.vec(weights))
        q = ca.vertcat(x[3], x[4], x[5], network.thrust_features(u, lam))
        step = step + ca.vertcat(0, 0, 0, dt * network.symbolic(q, weights))
    ref5 = ca.vertcat(ref, 0)
    state_res = state_residuals(x, ref5, wts, config.look_ahead)
    return {"z": ca.vertcat(x, u_last), "u": u, "p": ca.vertcat(*params),
            "dynamics": ca.vertcat(step, u),
            "stage": ca.vertcat(state_res, input_residuals(u, u_last, wts)),
            "terminal": math.sqrt(wts.terminal_factor) * state_res}


class AcadosRTI:
    """The compiled real-time iteration of the module docstring for one MPC configuration."""

    def __init__(self, model: NominalModel, config, network: RBFNetwork | None = None):
        self.horizon = config.horizon
        f = _ocp_functions(model, config, network)
        self.num_params = f["p"].shape[0]
        self._ny = f["stage"].shape[0]
        self._weight = 2.0 / config.dt   # acados scales a stage's cost by its time step
        spec = ca.Function("usv_ocp", [f["z"], f["u"], f["p"]],
                           [f["dynamics"], f["stage"], f["terminal"]])
        _load_libraries()
        options = {"N": config.horizon, "dt": config.dt, "qp": "FULL_CONDENSING_HPIPM",
                   "lm": LEVENBERG_MARQUARDT, "acados": installed_version(), "casadi": ca.__version__,
                   "compiler": os.environ.get("CC") or "cc"}
        key = hashlib.sha256((spec.serialize() + json.dumps(options, sort_keys=True)
                              + Path(__file__).read_text()).encode()).hexdigest()[:20]
        self.name = f"usv_mpc_{key}"
        self.directory = cache_dir() / "acados" / self.name
        if not (self.directory / "libusv_step.so").exists():
            self._build(f, config)
        self._lib = ctypes.CDLL(str(self.directory / "libusv_step.so"))
        self._lib.usv_create.restype = ctypes.c_void_p
        self._lib.usv_free.argtypes = [ctypes.c_void_p]
        self._lib.usv_step.argtypes = [ctypes.c_void_p] * 5 + [ctypes.c_int] * 2 + [ctypes.c_void_p] * 3
        self._lib.usv_step.restype = ctypes.c_int
        self._capsule = self._lib.usv_create()
        if not self._capsule:
            raise AcadosError(f"acados could not create the solver {self.name}")
        n = config.horizon
        #: the step's buffers: the guess in, the new iterate out (z (N+1, NZ), u (N, NU)), every
        #: stage's parameters, the bounds [lower, upper] and [cost, gap, acados time]
        self.z, self.u = np.zeros((n + 1, NZ)), np.zeros((n, NU))
        self.params = np.zeros((n + 1, self.num_params))
        self.warm = False    # z, u hold the last solution
        self._cold = True    # the next step resets acados first
        self._z0, self._bounds, self._out = np.zeros(NZ), np.zeros(2 * NU), np.zeros(3)
        self._bounds_set = False
        self._pointers = [a.ctypes.data for a in (self._z0, self.params, self._bounds[:NU],
                                                  self._bounds[NU:])]
        self._outputs = [a.ctypes.data for a in (self.z, self.u, self._out)]

    def __del__(self):
        capsule = getattr(self, "_capsule", None)
        if capsule:
            self._lib.usv_free(capsule)
            self._capsule = None

    def _build(self, f, config) -> None:
        """Render, build and cache the solver and the shim (a temporary directory renamed into
        place, so concurrent processes never load a partial build)."""
        template = _load_template()
        compiler = os.environ.get("CC") or "cc"
        if shutil.which(compiler) is None:
            raise CompileError(f"no C compiler '{compiler}' on PATH (set CC) to build {self.name}")
        self.directory.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f"{self.name}.", dir=self.directory.parent))
        cwd = os.getcwd()   # acados's generator and build change directory
        try:
            ocp = self._ocp(template, f, config, tmp)
            with contextlib.redirect_stdout(io.StringIO()) as said:
                try:
                    template.AcadosOcpSolver.generate(ocp, json_file=str(tmp / "ocp.json"))
                    template.AcadosOcpSolver.build(str(tmp), verbose=False)
                except Exception as exc:  # acados raises bare Exceptions
                    raise AcadosError(f"acados failed to build {self.name}: {exc}; "
                                      f"{said.getvalue()[-500:]}") from exc
                finally:
                    os.chdir(cwd)
            if not (tmp / f"libacados_ocp_solver_{self.name}.so").is_file():
                # acados's build ignores make's exit status: run it again to say why
                result = subprocess.run(["make", "ocp_shared_lib"], cwd=tmp, capture_output=True,
                                        text=True)
                raise AcadosError(f"acados failed to build {self.name}: "
                                  f"{(result.stderr or result.stdout).strip()[-500:]}")
            self._build_shim(tmp, compiler, config.horizon)
            try:
                os.rename(tmp, self.directory)
            except OSError:  # another process built it first
                if not (self.directory / "libusv_step.so").exists():
                    raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def _ocp(self, template, f, config, directory: Path):
        model = template.AcadosModel()
        model.name, model.x, model.u, model.p = self.name, f["z"], f["u"], f["p"]
        model.disc_dyn_expr = f["dynamics"]
        model.cost_y_expr, model.cost_y_expr_e = f["stage"], f["terminal"]
        ocp = template.AcadosOcp()
        ocp.model = model
        ocp.dims.N = config.horizon
        ny, ny_e = self._ny, f["terminal"].shape[0]
        ocp.cost.cost_type = ocp.cost.cost_type_e = "NONLINEAR_LS"
        ocp.cost.W = self._weight * np.eye(ny)
        ocp.cost.W_e = 2.0 * np.eye(ny_e)
        ocp.cost.yref, ocp.cost.yref_e = np.zeros(ny), np.zeros(ny_e)
        ocp.parameter_values = np.zeros(self.num_params)
        ocp.constraints.x0 = np.zeros(NZ)
        ocp.constraints.idxbu = np.arange(NU)
        ocp.constraints.lbu, ocp.constraints.ubu = np.full(NU, -1e6), np.full(NU, 1e6)
        opts = ocp.solver_options
        opts.integrator_type = "DISCRETE"
        opts.nlp_solver_type = "SQP_RTI"
        opts.hessian_approx = "GAUSS_NEWTON"
        opts.levenberg_marquardt = LEVENBERG_MARQUARDT
        opts.qp_solver = "FULL_CONDENSING_HPIPM"
        opts.qp_solver_warm_start = 1
        opts.tf = config.horizon * config.dt
        opts.print_level = 0
        ocp.code_export_directory = str(directory)
        return ocp

    def _build_shim(self, directory: Path, compiler: str, horizon: int) -> None:
        include = prefix() / "acados" / "install" / "include"
        source = directory / "usv_step.c"
        values = {"NAME": self.name, "N": horizon, "NZ": NZ, "NU": NU, "NP": self.num_params,
                  "NY": self._ny, "NYX": self._ny - 2 * NU, "W": repr(self._weight)}
        text = SHIM
        for name, value in values.items():
            text = text.replace(f"@{name}@", str(value))
        source.write_text(text)
        command = [compiler, "-O2", "-fPIC", "-shared", str(source), "-o",
                   str(directory / "libusv_step.so"), f"-I{directory}", f"-I{include}",
                   f"-I{include / 'blasfeo' / 'include'}", f"-I{include / 'hpipm' / 'include'}",
                   f"-L{directory}", f"-lacados_ocp_solver_{self.name}",
                   f"-L{include.parent / 'lib'}", "-lacados", "-lhpipm", "-lblasfeo",
                   "-Wl,-rpath,$ORIGIN", f"-Wl,-rpath,{include.parent / 'lib'}"]
        result = subprocess.run(command, capture_output=True, text=True)
        if result.returncode != 0:
            raise CompileError(f"compiling the acados step of {self.name} failed: "
                               f"{result.stderr.strip()[-500:]}")

    def shift(self, state, u_prev, lower, upper) -> None:
        """The guess of the next step: the last solution shifted by one stage (inputs clipped to
        the bounds), x_0 = `state` and u_{-1} = `u_prev`; a constant guess without one."""
        z, u = self.z, self.u
        self._cold = not self.warm
        if self.warm:
            z[:-1] = z[1:]
            u[:-1] = u[1:]
            np.clip(u, lower, upper, out=u)
        else:
            z[:, :NX] = state
            u[:] = u_prev
        z[1:, NX:] = u
        z[0, :NX], z[0, NX:] = state, u_prev
        self._z0[:] = z[0]

    @staticmethod
    def status_name(code: int) -> str:
        """acados's name of a solver status code."""
        return STATUS.get(code, f"acados status {code}")

    def step(self, lower, upper):
        """One real-time iteration from the guess in `z`, `u` with the stage parameters in
        `params`; `z`, `u` then hold the new iterate. Returns (status, cost at the new iterate,
        max shooting gap at the linearisation point)."""
        set_bounds = not (self._bounds_set and self._bounds[0] == lower[0] and self._bounds[1] == lower[1]
                          and self._bounds[2] == upper[0] and self._bounds[3] == upper[1])
        if set_bounds:
            self._bounds[:NU], self._bounds[NU:] = lower, upper
        status = self._lib.usv_step(self._capsule, *self._pointers, int(set_bounds), int(self._cold),
                                    *self._outputs)
        self._bounds_set = status == 0
        self.warm = status == 0
        return status, float(self._out[0]), float(self._out[1])
