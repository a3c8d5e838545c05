"""The tracking-MPC problems of eqs. (10) and (11), read from a closed-loop log.

A plane is its MPC class (:class:`~auvpf.mpc.HorizontalMPC`, :class:`~auvpf.mpc.VerticalMPC`):
its class attributes name the log columns of the plane's state (``state_names``), of the
measured quantity held over the horizon (``parameter_name``), of the two setpoints
(``setpoint_names``) and of the two thrusters (``thrust_names``), and the positions of the
tracked speed and angle in the state (``speed_index``, ``angle_index``). Nothing here
branches on the plane.

The problem (k = 1..N is one period ahead up to the horizon; the current state, k = 0, is not
counted)::

    min_U  sum_{k=1}^{N} lambda (speed_k - speed_s)^2 + (angle_k - angle_s)^2 + rho |U|^2
    s.t.   x_{k+1} = RK4(f0(x_k) + B u_k, dt),  x_0 = measured,  |T| <= T_max,

with the plane dynamics of ``mpc.model`` (:func:`auvpf.mpc.horizontal_model`,
:func:`auvpf.mpc.vertical_model`). The angle setpoint is unwrapped to lie within pi of the
measured angle, as in our MPC. Our MPC solves the linearisation of this problem at the
measured state (:meth:`auvpf.mpc.PlaneMPC.plan`, the QP of :func:`auvpf.qp.tracking_qp`); the
nonlinear MPCs of :mod:`auvpf.bench.reference` solve it as stated, and :func:`plan_cost`
evaluates any plan on it (the tracking term is :func:`tracking_stage_cost`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..fossen import rk4, ssa
from ..mpc import HorizontalMPC, PlaneMPC, VerticalMPC

#: The planes by their key in ``bench/results.json``: horizontal (eq. 10, thrusters T1, T2)
#: and vertical (eq. 11, T3, T4).
PLANES: dict[str, type[PlaneMPC]] = {"horizontal": HorizontalMPC, "vertical": VerticalMPC}


def _plane_class(plane: PlaneMPC | type[PlaneMPC]) -> type[PlaneMPC]:
    """The MPC class of an MPC object or class."""
    return plane if isinstance(plane, type) else type(plane)


@dataclass(frozen=True)
class PlaneProblem:
    """One tracking-MPC problem, eq. (10) or eq. (11), at a measured state.

    Attributes
    ----------
    plane : type[PlaneMPC]
        :class:`~auvpf.mpc.HorizontalMPC` or :class:`~auvpf.mpc.VerticalMPC`.
    x0 : numpy.ndarray
        Measured plane state in the order of ``plane.state_names``: horizontal
        ``[u_r, v_r, r, psi]`` (m/s, m/s, rad/s, rad), vertical ``[w_r, q, theta]``
        (m/s, rad/s, rad). Read-only.
    parameter : float
        ``plane.parameter_name``, held over the horizon: the pitch ``theta`` (rad) of the
        horizontal plane, the relative surge ``u_r`` (m/s) of the vertical one.
    speed_setpoint : float
        ``u_r,s`` or ``w_r,s`` (m/s).
    angle_setpoint : float
        ``psi_s`` or ``theta_s`` (rad) as stage 1 gave it (unwrapped in
        :attr:`angle_reference`).
    log_index : int
        Row of the log the problem was taken from (-1: none).
    logged_thrusts : numpy.ndarray or None
        The plane's two thrusts (N) the closed loop applied at that row
        (``plane.thrust_names``); None if the problem is not from a log.
    """

    plane: type[PlaneMPC]
    x0: np.ndarray
    parameter: float
    speed_setpoint: float
    angle_setpoint: float
    log_index: int = -1
    logged_thrusts: np.ndarray | None = None

    def __post_init__(self):
        if not (isinstance(self.plane, type) and issubclass(self.plane, PlaneMPC)
                and self.plane.state_names):
            raise ValueError(f"plane must be a PlaneMPC class such as HorizontalMPC, got "
                             f"{self.plane!r}")
        x0 = np.array(self.x0, dtype=float)
        n = len(self.plane.state_names)
        if x0.shape != (n,):
            raise ValueError(f"the {self.plane.__name__} state {self.plane.state_names} must "
                             f"have {n} values, got shape {x0.shape}")
        x0.setflags(write=False)
        object.__setattr__(self, "x0", x0)
        if self.logged_thrusts is not None:
            thrusts = np.array(self.logged_thrusts, dtype=float).reshape(2)
            thrusts.setflags(write=False)
            object.__setattr__(self, "logged_thrusts", thrusts)

    @property
    def angle_reference(self) -> float:
        """The tracked angle (rad): the setpoint unwrapped to within pi of the measured one."""
        angle = float(self.x0[self.plane.angle_index])
        return angle + float(ssa(float(self.angle_setpoint) - angle))


def problem_at(log: np.ndarray, index: int, plane: PlaneMPC | type[PlaneMPC]) -> PlaneProblem:
    """The MPC problem of ``plane`` at row ``index`` of a closed-loop log.

    The measured plane state, the held parameter, the setpoints the controller used and the
    thrusts it applied at that row, read from the columns the MPC class names.
    """
    cls = _plane_class(plane)
    row = log[int(index)]
    speed_name, angle_name = cls.setpoint_names
    return PlaneProblem(cls, [row[c] for c in cls.state_names], float(row[cls.parameter_name]),
                        float(row[speed_name]), float(row[angle_name]), int(index),
                        [row[c] for c in cls.thrust_names])


def problems_from_log(log: np.ndarray, count: int = 50,
                      planes: dict[str, type[PlaneMPC]] | None = None
                      ) -> dict[str, list[PlaneProblem]]:
    """Each plane's MPC problems at ``count`` states evenly spaced in time along a log.

    Parameters
    ----------
    log : numpy structured array
        A :class:`~auvpf.simulation.SimulationResult` log (columns of
        :data:`~auvpf.runlog.LOG_COLUMNS`).
    count : int
        Number of states (fewer if the log is shorter).
    planes : dict or None
        ``{key: MPC class}``; None: :data:`PLANES`.

    Returns
    -------
    dict
        ``{key: [PlaneProblem, ...]}`` (:func:`problem_at`), the same rows for every plane.
    """
    planes = PLANES if planes is None else planes
    n = len(log)
    indices = np.unique(np.linspace(0, n - 1, min(count, n)).round().astype(int)) if n else []
    return {key: [problem_at(log, int(i), cls) for i in indices] for key, cls in planes.items()}


def transient_problems_from_log(log: np.ndarray, mpc: PlaneMPC, count: int = 50,
                                min_separation: int = 10) -> list[PlaneProblem]:
    """The ``count`` problems of ``mpc``'s plane farthest from their setpoints along a log.

    The states are ranked by the tracking cost of the measured state, ``lambda (speed -
    speed_s)^2 + (angle - angle_s)^2`` (``lambda = mpc.speed_weight``, angle error wrapped to
    +-pi), and picked greedily at least ``min_separation`` steps apart: course transitions,
    the start, saturated turns, where a linearisation is most likely to be off.

    Returns
    -------
    list of PlaneProblem
        In log order.
    """
    speed_name, angle_name = mpc.setpoint_names
    speed_err = log[mpc.state_names[mpc.speed_index]] - log[speed_name]
    angle_err = ssa(log[angle_name] - log[mpc.state_names[mpc.angle_index]])
    score = tracking_stage_cost(mpc.speed_weight, speed_err, angle_err)
    chosen: list[int] = []
    for i in np.argsort(-score, kind="stable"):
        if all(abs(int(i) - j) >= min_separation for j in chosen):
            chosen.append(int(i))
            if len(chosen) >= count:
                break
    return [problem_at(log, i, mpc) for i in sorted(chosen)]


# ---------------------------------------------------------------------- numeric model and cost
def tracking_stage_cost(speed_weight, speed_error, angle_error):
    """The tracking term of eqs. (10)-(11) at one step: ``lambda e_speed^2 + e_angle^2``.

    The output terms of the cost that :func:`auvpf.qp.tracking_qp` condenses, with our MPCs'
    weights ``[lambda, 1]`` (``lambda`` = :attr:`~auvpf.mpc.PlaneMPC.speed_weight`, 1/s^2 per
    (m/s)^2 against rad^2); the one numeric evaluation of it here (:func:`plan_cost`,
    :func:`transient_problems_from_log`). Errors in m/s and rad, scalars or arrays.
    """
    return speed_weight * speed_error ** 2 + angle_error ** 2


def model_rhs(mpc: PlaneMPC, x: np.ndarray, u: np.ndarray, parameter: float) -> np.ndarray:
    """``x_dot = f0(x) + B u`` of ``mpc.model`` (the model our MPC linearises), SI units."""
    f0, _A, B = mpc.model(np.asarray(x, dtype=float), parameter)
    return f0 + B @ np.asarray(u, dtype=float)


def plan_cost(mpc: PlaneMPC, problem: PlaneProblem, plan: np.ndarray,
              rk4_substeps: int = 1) -> float:
    """The nonlinear cost of a thrust plan (module docstring), by an RK4 rollout.

    Parameters
    ----------
    mpc : PlaneMPC
        Of ``problem.plane``; gives the model, the horizon, the period and the weights.
    problem : PlaneProblem
    plan : numpy.ndarray
        ``(N, 2)`` thrusts (N), or the ``2N`` vector ``[T_a(0), T_b(0), T_a(1), ...]``.
    rk4_substeps : int
        :func:`auvpf.fossen.rk4` steps per period, the input held.

    Returns
    -------
    float
        ``sum_{k=1}^{N} lambda (speed_k - speed_s)^2 + (angle_k - angle_s)^2 + rho |U|^2``
        (:func:`tracking_stage_cost` per step): the cost :func:`auvpf.qp.tracking_qp`
        condenses, on the nonlinear model (``tests/test_one_home.py`` checks that on an affine
        model the two agree: ``cost(U) - cost(0) = U'HU / 2 + f'U``).
    """
    s = mpc.settings
    U = np.asarray(plan, dtype=float).reshape(s.horizon, 2)
    si, ai = mpc.speed_index, mpc.angle_index
    speed_ref, angle_ref = problem.speed_setpoint, problem.angle_reference
    h = s.dt / rk4_substeps

    def f(_t, x, args):
        return model_rhs(mpc, x, args[0], args[1])

    x = np.array(problem.x0, dtype=float)
    cost = s.input_weight * float(np.sum(U * U))
    for k in range(s.horizon):
        for _ in range(rk4_substeps):
            x = rk4.py_func(f, 0.0, x, h, (U[k], problem.parameter))
        cost += tracking_stage_cost(mpc.speed_weight, x[si] - speed_ref, x[ai] - angle_ref)
    return float(cost)


def our_plan(mpc: PlaneMPC, problem: PlaneProblem) -> np.ndarray:
    """Our MPC's plan ``(N, 2)`` (N) for ``problem``, from a cold start.

    :meth:`auvpf.mpc.PlaneMPC.plan` (the one solve path) after :meth:`~auvpf.mpc.PlaneMPC.reset`.
    """
    if not isinstance(mpc, problem.plane):
        raise ValueError(f"a {problem.plane.__name__} problem given to a "
                         f"{type(mpc).__name__}")
    mpc.reset()
    U = mpc.plan(np.array(problem.x0), problem.parameter, problem.speed_setpoint,
                 problem.angle_reference)
    return np.asarray(U, dtype=float).reshape(mpc.settings.horizon, 2)
