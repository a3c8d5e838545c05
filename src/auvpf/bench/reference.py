"""The nonlinear MPC tools a user would otherwise pick, set up on our problems.

* :func:`casadi_plane_rhs`: the plane models of :mod:`auvpf.mpc` written in CasADi symbols
  (:func:`casadi_model_mismatch` checks them against ``mpc.model``); :func:`casadi_rk4` is
  their RK4 map, built by :func:`auvpf.fossen.rk4` (``rk4.py_func``) on CasADi symbols.
* :class:`NonlinearPlaneMPC`: the problem of :mod:`auvpf.bench.problems` as a full nonlinear
  MPC with CasADi + IPOPT, the accuracy reference; :class:`NonlinearHorizontalMPC` and
  :class:`NonlinearVerticalMPC` have our MPCs' ``solve`` and drop into a controller
  (:func:`nmpc_controller`).
* :class:`DoMPCPlaneMPC`: the same problem set up in do-mpc.

The cost and the model are written again here in CasADi symbols on purpose: these are the
independent formulations that cross-check our MPC (the condensed QP of
:func:`auvpf.qp.tracking_qp`, solved by :meth:`auvpf.mpc.PlaneMPC.plan`) and its cost
(:func:`auvpf.bench.problems.plan_cost`, :func:`~auvpf.bench.problems.tracking_stage_cost`);
sharing their code would make the comparison check nothing. ``casadi_model_mismatch`` and
``tests/test_benchmark.py`` check that the formulations agree.

CasADi and do-mpc are optional (``pip install 'auvpf[bench]'``); :func:`optional_module`
tells whether they are installed, and the classes raise :class:`ImportError` without them.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import time
import warnings
from dataclasses import dataclass

import numpy as np

from ..controllers import PathFollowingController, make_controller
from ..fossen import rk4
from ..mpc import HorizontalMPC, MPCSettings, PlaneMPC, VerticalMPC
from ..vehicle import Vehicle
from .problems import PLANES, PlaneProblem, model_rhs

#: IPOPT return statuses accepted as a solution.
IPOPT_SUCCESS = frozenset({"Solve_Succeeded", "Solved_To_Acceptable_Level"})


# ---------------------------------------------------------------------- optional packages
def optional_module(name: str):
    """Import ``name`` or return None if it is not installed (do-mpc's feature warnings off)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return importlib.import_module(name)
        except ImportError:
            return None


def _require(name: str, pip_name: str):
    module = optional_module(name)
    if module is None:
        raise ImportError(f"{pip_name} is not installed; pip install 'auvpf[bench]'")
    return module


@contextlib.contextmanager
def _quiet():
    """Silence stdout and warnings (do-mpc prints and warns about its defaults)."""
    with open(os.devnull, "w") as sink, contextlib.redirect_stdout(sink), \
            warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


# ---------------------------------------------------------------------- CasADi models
def _casadi_horizontal(ca, v: Vehicle, x, u, p):
    """:func:`auvpf.mpc.horizontal_model` in CasADi symbols (``p`` = pitch, rad)."""
    m11, m22, m66 = v.m - v.X_udot, v.m - v.Y_vdot, v.I_z - v.N_rdot
    ur, vr, r = x[0], x[1], x[2]
    return ca.vertcat(
        (u[0] + u[1] - v.X_u * ur + m22 * vr * r - (v.W - v.B) * ca.sin(p)) / m11,
        (-v.Y_v * vr - m11 * ur * r) / m22,
        (v.l_2 * (u[0] - u[1]) - v.N_r * r - (m22 - m11) * ur * vr) / m66,
        r / ca.cos(p))


def _casadi_vertical(ca, v: Vehicle, x, u, p):
    """:func:`auvpf.mpc.vertical_model` in CasADi symbols (``p`` = relative surge, m/s)."""
    m11, m33, m55, mzg = v.m - v.X_udot, v.m - v.Z_wdot, v.I_y - v.M_qdot, v.m * v.z_g
    bg_z, bg_x = v.z_g * v.W - v.z_b * v.B, v.x_g * v.W - v.x_b * v.B
    w, q, th = x[0], x[1], x[2]
    return ca.vertcat(
        (u[0] + u[1] - v.Z_w * w + (m11 * p + mzg * q) * q + (v.W - v.B) * ca.cos(th)) / m33,
        (v.l_1 * (u[0] - u[1]) - v.M_q * q - (m11 - m33) * p * w - mzg * q * w
         - bg_z * ca.sin(th) - bg_x * ca.cos(th)) / m55,
        q)


#: The CasADi equations of each plane (the one place a plane's symbolic model is chosen).
_CASADI_MODELS = {HorizontalMPC: _casadi_horizontal, VerticalMPC: _casadi_vertical}


def casadi_plane_rhs(vehicle: Vehicle, plane: type[PlaneMPC]):
    """The plane dynamics as a CasADi function ``f(x, u, p) -> x_dot``.

    Parameters
    ----------
    vehicle : Vehicle
    plane : type[PlaneMPC]
        :class:`~auvpf.mpc.HorizontalMPC` (``x = [u_r, v_r, r, psi]``, ``p`` the pitch) or
        :class:`~auvpf.mpc.VerticalMPC` (``x = [w_r, q, theta]``, ``p`` the relative surge).
    """
    ca = _require("casadi", "casadi")
    try:
        equations = _CASADI_MODELS[plane]
    except KeyError:
        raise ValueError(f"no CasADi model of {plane!r}; expected one of "
                         f"{[c.__name__ for c in _CASADI_MODELS]}") from None
    x = ca.SX.sym("x", len(plane.state_names))
    u, p = ca.SX.sym("u", 2), ca.SX.sym("p")
    return ca.Function(f"{plane.__name__}_rhs", [x, u, p], [equations(ca, vehicle, x, u, p)])


def casadi_rk4(rhs, dt: float, substeps: int = 1):
    """CasADi function ``F(x, u, p)``: ``substeps`` RK4 steps of ``rhs`` over ``dt`` (s).

    The steps are :func:`auvpf.fossen.rk4` (its ``py_func``) applied to CasADi symbols, the
    input ``u`` and parameter ``p`` held.
    """
    ca = _require("casadi", "casadi")
    x, u, p = ca.SX.sym("x", rhs.size1_in(0)), ca.SX.sym("u", 2), ca.SX.sym("p")
    h = dt / substeps

    def f(_t, xs, args):
        return rhs(xs, args[0], args[1])

    xk = x
    for _ in range(substeps):
        xk = rk4.py_func(f, 0.0, xk, h, (u, p))
    return ca.Function("rk4", [x, u, p], [xk])


def casadi_model_mismatch(vehicle: Vehicle, samples: int = 200, seed: int = 0) -> dict:
    """Largest difference between :func:`casadi_plane_rhs` and our MPCs' ``model``.

    Evaluated at random states (speeds and rates within +-1, the tracked angle within +-3
    rad), thrusts within +-T_max and parameters within +-0.6 (rad or m/s).

    Returns
    -------
    dict
        ``{"horizontal": max |dx_dot|, "vertical": ...}`` (SI units).
    """
    rng = np.random.default_rng(seed)
    out = {}
    for key, cls in PLANES.items():
        f = casadi_plane_rhs(vehicle, cls)
        mpc = cls(vehicle)
        scale = np.ones(len(cls.state_names))
        scale[cls.angle_index] = 3.0
        worst = 0.0
        for _ in range(samples):
            x = rng.uniform(-1.0, 1.0, len(scale)) * scale
            u = rng.uniform(-vehicle.T_max, vehicle.T_max, 2)
            p = float(rng.uniform(-0.6, 0.6))
            diff = np.asarray(f(x, u, p)).ravel() - model_rhs(mpc, x, u, p)
            worst = max(worst, float(np.max(np.abs(diff))))
        out[key] = worst
    return out


# ---------------------------------------------------------------------- CasADi + IPOPT
@dataclass
class NLPSolution:
    """A solution of the nonlinear MPC problem.

    Attributes
    ----------
    plan : numpy.ndarray
        ``(N, 2)`` thrusts (N), ``plan[0]`` the first move.
    states : numpy.ndarray
        ``(N, n)`` predicted states ``x(1) ... x(N)``.
    cost : float
        The optimal cost (:mod:`auvpf.bench.problems`).
    success : bool
        IPOPT's return status is in :data:`IPOPT_SUCCESS` and the solution is finite.
    status : str
        IPOPT's return status.
    iterations : int
    solve_time_ns : int
        Wall time of the solver call (ns).
    """

    plan: np.ndarray
    states: np.ndarray
    cost: float
    success: bool
    status: str
    iterations: int
    solve_time_ns: int


class NonlinearPlaneMPC:
    """Nonlinear MPC of one plane with CasADi and IPOPT: the accuracy reference.

    Multiple shooting: the decision vector is ``[U; X]`` with ``U = [T_a(0), T_b(0), ...,
    T_b(N-1)]`` and ``X = [x(1); ...; x(N)]``; the shooting constraints are ``x(k+1) =
    RK4(x(k), u(k))`` (:func:`casadi_rk4`) with ``x(0)`` the measured state; bounds
    ``|T| <= T_max``; the cost of :mod:`auvpf.bench.problems`, exact Hessian.

    Parameters
    ----------
    vehicle : Vehicle
    plane : type[PlaneMPC]
        :class:`~auvpf.mpc.HorizontalMPC` or :class:`~auvpf.mpc.VerticalMPC`: the plane, its
        state and its tracked outputs.
    settings : MPCSettings or None
        Horizon, period, weights (the same as our MPC's).
    rk4_substeps : int
    warm_start : bool
        Start each :meth:`plan` from the previous solution shifted by one period (primal
        variables), as an MPC in a loop would. :meth:`solve_problem` starts cold unless given
        a guess.
    ipopt_options : dict or None
        Extra IPOPT options (``{"tol": 1e-10}``), added to ``print_level 0``, ``sb yes``.
    """

    def __init__(self, vehicle: Vehicle, plane: type[PlaneMPC],
                 settings: MPCSettings | None = None, rk4_substeps: int = 1,
                 warm_start: bool = False, ipopt_options: dict | None = None):
        ca = _require("casadi", "casadi")
        self.vehicle, self.plane = vehicle, plane
        self.settings = s = settings or MPCSettings()
        self.warm_start = warm_start
        n, N = len(plane.state_names), s.horizon
        self._n = n
        step = casadi_rk4(casadi_plane_rhs(vehicle, plane), s.dt, rk4_substeps)
        lam = plane(vehicle, s).speed_weight
        U = ca.SX.sym("U", 2, N)
        X = ca.SX.sym("X", n, N)
        P = ca.SX.sym("P", n + 3)  # x0, parameter, speed reference, angle reference
        x0, par, speed_ref, angle_ref = P[0:n], P[n], P[n + 1], P[n + 2]
        si, ai = plane.speed_index, plane.angle_index
        cost = s.input_weight * ca.sumsqr(U)
        gaps = []
        xk = x0
        for k in range(N):
            gaps.append(X[:, k] - step(xk, U[:, k], par))
            xk = X[:, k]
            cost += lam * (xk[si] - speed_ref) ** 2 + (xk[ai] - angle_ref) ** 2
        w = ca.vertcat(ca.vec(U), ca.vec(X))
        opts = {"print_time": False,
                "ipopt": {"print_level": 0, "sb": "yes", **(ipopt_options or {})}}
        self._solver = ca.nlpsol(f"nmpc_{plane.__name__}", "ipopt",
                                 {"x": w, "f": cost, "g": ca.vertcat(*gaps), "p": P}, opts)
        self._lbx = np.concatenate([np.full(2 * N, -vehicle.T_max), np.full(n * N, -np.inf)])
        self._ubx = np.concatenate([np.full(2 * N, vehicle.T_max), np.full(n * N, np.inf)])
        self._previous: np.ndarray | None = None
        self.solve_times_ns: list[int] = []
        self.failures = 0

    def reset(self) -> None:
        """Forget the warm start, the solve times and the failure count."""
        self._previous = None
        self.solve_times_ns = []
        self.failures = 0

    def cold_guess(self, x0: np.ndarray) -> np.ndarray:
        """Zero thrusts and the measured state ``x0`` held over the horizon."""
        N = self.settings.horizon
        return np.concatenate([np.zeros(2 * N), np.tile(np.asarray(x0, dtype=float), N)])

    def _solve(self, x0, parameter, speed_ref, angle_ref, guess) -> NLPSolution:
        N, n = self.settings.horizon, self._n
        x0 = np.asarray(x0, dtype=float)
        guess = self.cold_guess(x0) if guess is None else guess
        p = np.concatenate([x0, [float(parameter), float(speed_ref), float(angle_ref)]])
        start = time.perf_counter_ns()
        sol = self._solver(x0=guess, p=p, lbx=self._lbx, ubx=self._ubx, lbg=0.0, ubg=0.0)
        elapsed = time.perf_counter_ns() - start
        stats = self._solver.stats()
        w = np.asarray(sol["x"], dtype=float).ravel()
        status = str(stats.get("return_status", "unknown"))
        return NLPSolution(plan=w[:2 * N].reshape(N, 2), states=w[2 * N:].reshape(N, n),
                           cost=float(sol["f"]), success=status in IPOPT_SUCCESS and
                           bool(np.all(np.isfinite(w))), status=status,
                           iterations=int(stats.get("iter_count", -1)),
                           solve_time_ns=int(elapsed))

    def solve_problem(self, problem: PlaneProblem,
                      initial_guess: np.ndarray | None = None) -> NLPSolution:
        """Solve the nonlinear MPC problem at ``problem`` (cold start unless a guess is given).

        Parameters
        ----------
        problem : PlaneProblem
            Of this MPC's plane.
        initial_guess : numpy.ndarray or None
            ``[U; X]`` (see the class docstring); None: :meth:`cold_guess`.
        """
        if problem.plane is not self.plane:
            raise ValueError(f"a {problem.plane.__name__} problem given to the "
                             f"{self.plane.__name__} NMPC")
        return self._solve(problem.x0, problem.parameter, problem.speed_setpoint,
                           problem.angle_reference, initial_guess)

    def _shifted_guess(self) -> np.ndarray | None:
        if not self.warm_start or self._previous is None:
            return None
        N, n = self.settings.horizon, self._n
        U = self._previous[:2 * N].reshape(N, 2)
        X = self._previous[2 * N:].reshape(N, n)
        U = np.vstack([U[1:], U[-1:]])
        X = np.vstack([X[1:], X[-1:]])
        return np.concatenate([U.ravel(), X.ravel()])

    def plan(self, x0: np.ndarray, parameter: float, speed_ref: float, angle_ref: float
             ) -> np.ndarray:
        """The optimal plan ``U`` (2N,) (N), as :meth:`auvpf.mpc.PlaneMPC.plan` returns it.

        Warm-started if enabled; ``angle_ref`` is used as given. The solve time is appended
        to :attr:`solve_times_ns`.

        Raises
        ------
        FloatingPointError
            IPOPT did not converge (the controller then holds its previous thrusts).
        """
        sol = self._solve(x0, parameter, speed_ref, angle_ref, self._shifted_guess())
        self.solve_times_ns.append(sol.solve_time_ns)
        if not sol.success:
            self.failures += 1
            self._previous = None
            raise FloatingPointError(f"IPOPT failed ({sol.status})")
        self._previous = np.concatenate([sol.plan.ravel(), sol.states.ravel()])
        return np.clip(sol.plan.ravel(), -self.vehicle.T_max, self.vehicle.T_max)


class NonlinearHorizontalMPC(NonlinearPlaneMPC):
    """Eq. (10) as a nonlinear MPC, with :meth:`auvpf.mpc.HorizontalMPC.solve`."""

    #: The same ``solve`` as our MPC's (argument order, yaw unwrapping), calling :meth:`plan`.
    solve = HorizontalMPC.solve

    def __init__(self, vehicle: Vehicle, settings: MPCSettings | None = None, **kwargs):
        super().__init__(vehicle, HorizontalMPC, settings, **kwargs)


class NonlinearVerticalMPC(NonlinearPlaneMPC):
    """Eq. (11) as a nonlinear MPC, with :meth:`auvpf.mpc.VerticalMPC.solve`."""

    #: The same ``solve`` as our MPC's (argument order), calling :meth:`plan`.
    solve = VerticalMPC.solve

    def __init__(self, vehicle: Vehicle, settings: MPCSettings | None = None, **kwargs):
        super().__init__(vehicle, VerticalMPC, settings, **kwargs)


def nmpc_controller(method: str, vehicle: Vehicle, rk4_substeps: int = 1,
                    ipopt_options: dict | None = None, mission=None) -> PathFollowingController:
    """A controller of ``method`` whose two tracking MPCs are the nonlinear reference MPCs.

    Built by :func:`auvpf.controllers.make_controller` (with ``mission``, a
    :class:`~auvpf.missions.Mission` or None, for its LOS lookahead); stage 1 (setpoints) is
    unchanged; ``horizontal_mpc`` and ``vertical_mpc`` are replaced by warm-started
    :class:`NonlinearHorizontalMPC` and :class:`NonlinearVerticalMPC`.
    """
    controller = make_controller(method, vehicle, mission=mission)
    mpc_settings = controller.settings.mpc
    controller.horizontal_mpc = NonlinearHorizontalMPC(
        vehicle, mpc_settings, rk4_substeps=rk4_substeps, warm_start=True,
        ipopt_options=ipopt_options)
    controller.vertical_mpc = NonlinearVerticalMPC(
        vehicle, mpc_settings, rk4_substeps=rk4_substeps, warm_start=True,
        ipopt_options=ipopt_options)
    return controller


# ---------------------------------------------------------------------- do-mpc
class DoMPCPlaneMPC:
    """The same plane problem set up in do-mpc (what a user would pick instead of auvpf).

    A discrete-time do-mpc model ``x+ = RK4(x, u)`` (:func:`casadi_rk4`, the map of
    :class:`NonlinearPlaneMPC`) with the references and the held parameter as time-varying
    parameters; do-mpc's stage cost ``lterm = lambda (speed - speed_s)^2 + (angle -
    angle_s)^2 + rho |u|^2`` at k = 0..N-1 and ``mterm`` the tracking term at k = N. do-mpc
    also charges the k = 0 tracking term, which the measured state fixes: the minimiser is the
    same as ours. IPOPT output is suppressed; no move penalty (``rterm``) is set.

    Each :meth:`first_move` resets do-mpc's initial guess to zero thrusts and the measured
    state (the same cold start as the reference) and calls ``make_step``.

    Parameters
    ----------
    vehicle : Vehicle
    plane : type[PlaneMPC]
        :class:`~auvpf.mpc.HorizontalMPC` or :class:`~auvpf.mpc.VerticalMPC`.
    settings : MPCSettings or None
    rk4_substeps : int
    """

    def __init__(self, vehicle: Vehicle, plane: type[PlaneMPC],
                 settings: MPCSettings | None = None, rk4_substeps: int = 1):
        ca = _require("casadi", "casadi")
        do_mpc = _require("do_mpc", "do-mpc")
        self.vehicle, self.plane = vehicle, plane
        self.settings = settings or MPCSettings()
        with _quiet():
            self._mpc, self._template = self._setup(ca, do_mpc, rk4_substeps)

    def _setup(self, ca, do_mpc, rk4_substeps):
        vehicle, plane, s = self.vehicle, self.plane, self.settings
        step = casadi_rk4(casadi_plane_rhs(vehicle, plane), s.dt, rk4_substeps)
        model = do_mpc.model.Model("discrete", "SX")
        x = model.set_variable("_x", "x", (len(plane.state_names), 1))
        u = model.set_variable("_u", "u", (2, 1))
        ref = model.set_variable("_tvp", "ref", (2, 1))
        par = model.set_variable("_tvp", "par")
        model.set_rhs("x", step(x, u, par))
        model.setup()
        mpc = do_mpc.controller.MPC(model)
        mpc.settings.n_horizon = s.horizon
        mpc.settings.t_step = s.dt
        mpc.settings.n_robust = 0
        mpc.settings.store_full_solution = False
        mpc.settings.supress_ipopt_output()
        lam = plane(vehicle, s).speed_weight
        si, ai = plane.speed_index, plane.angle_index
        tracking = lam * (x[si] - ref[0]) ** 2 + (x[ai] - ref[1]) ** 2
        mpc.set_objective(mterm=tracking, lterm=tracking + s.input_weight * ca.sumsqr(u))
        mpc.bounds["lower", "_u", "u"] = -vehicle.T_max * np.ones((2, 1))
        mpc.bounds["upper", "_u", "u"] = vehicle.T_max * np.ones((2, 1))
        template = mpc.get_tvp_template()
        mpc.set_tvp_fun(lambda _t_now: template)
        mpc.setup()
        return mpc, template

    def first_move(self, problem: PlaneProblem) -> tuple[np.ndarray, int]:
        """``(first move [T_a, T_b] (N), wall time of make_step (ns))`` for ``problem``."""
        if problem.plane is not self.plane:
            raise ValueError(f"a {problem.plane.__name__} problem given to the "
                             f"{self.plane.__name__} do-mpc MPC")
        for k in range(self.settings.horizon + 1):
            self._template["_tvp", k, "ref"] = np.array(
                [problem.speed_setpoint, problem.angle_reference])
            self._template["_tvp", k, "par"] = problem.parameter
        x0 = np.array(problem.x0, dtype=float).reshape(-1, 1)
        mpc = self._mpc
        mpc.x0 = x0
        mpc.u0 = np.zeros((2, 1))
        mpc.set_initial_guess()
        with _quiet():
            start = time.perf_counter_ns()
            u0 = mpc.make_step(x0)
            elapsed = time.perf_counter_ns() - start
        return np.asarray(u0, dtype=float).ravel(), int(elapsed)
