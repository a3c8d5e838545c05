"""Stage 2: setpoint-tracking MPCs for the horizontal (eq. 10) and vertical (eq. 11) planes.

How each MPC is solved (one quadratic program per plane and control step):

1. The plane's nonlinear model (the 6-DOF model of :mod:`auvpf.vehicle` restricted to the
   plane, see :func:`horizontal_model` and :func:`vertical_model`) is linearised about the
   *measured state* at time t: ``x_dot ~ f(x0) + A (x - x0) + B u`` (inputs enter linearly).
2. The affine model is discretised with the control period ``dt`` by the 4th-order Taylor
   series of the matrix exponential (``|A dt| < 0.4`` here, error below 1e-4).
3. The states are eliminated (condensed form): the decision vector is the ``2N`` thrusts
   ``U = [T_a(0), T_b(0), ..., T_a(N-1), T_b(N-1)]``, and the predicted outputs
   ``y(k|t)``, ``k = 1..N`` (k = 1 is one period ahead; the horizon does not count the
   current state) are affine in U.
4. The cost of eq. 10 / 11, ``sum_{k=1}^{N} lambda (speed_k - speed_s)^2 + (angle_k -
   angle_s)^2``, plus the small regularisation ``rho * sum_j |U_j|^2`` (N^-2), is a strictly
   convex QP with box bounds ``-T_max <= U <= T_max`` (:func:`auvpf.qp.tracking_qp`). It is
   solved by :func:`auvpf.qp.box_qp`, a compiled projected-Newton kernel (default), or by
   DAQP (dual active set, ``MPCSettings(qp_solver="daqp")``, on the stand-alone
   :class:`PlaneMPC` only: the controllers run the compiled kernel and refuse another solver);
   both give the same solution to 1e-8 (``tests/test_qp.py``, ``tests/test_mpc.py``).

Steps 1-4 run as one compiled call per plane and step.

Why ``rho``: in eq. 10 the last input ``T1(N-1) - T2(N-1)`` changes no predicted yaw angle
(it acts on yaw rate only, which reaches the angle one step later), and in eq. 11 the last
differential input likewise affects no predicted pitch angle: without an extra term the Hessian
is singular. ``rho = 1e-4`` N^-2 is the smallest value that keeps DAQP's factorisation well
conditioned in our tests; it changes the tracked steady state by far less than 1 %.

Angles: the angle setpoint is unwrapped to lie within pi of the measured angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np
from numba import njit

from .fossen import I_PSI, I_Q, I_R, I_THETA, I_U, I_V, I_W, ssa
from .linalg import solve_spd
from .qp import (
    BOX_QP_MAX_ITER,
    BOX_QP_TOL,
    QP_SOLVERS,
    QPStats,
    _box_qp_into,
    _tracking_qp_into,
    box_qp,
    box_qp_size,
    solve_box_qp,
    tracking_qp,
    tracking_qp_size,
)
from .records import record
from .vehicle import MAX_THRUSTERS, Vehicle


@dataclass(frozen=True)
class MPCSettings:
    """Settings shared by both tracking MPCs.

    Attributes
    ----------
    horizon : int
        Prediction horizon N (steps); the paper uses 10.
    dt : float
        Control period (s); the paper uses 0.1.
    surge_weight : float
        ``lambda_h`` of eq. 10 (rad^2 s^2 / m^2), > 1; the paper uses 50.
    heave_weight : float
        ``lambda_v`` of eq. 11; the paper uses 50.
    input_weight : float
        ``rho`` (N^-2), the regularisation on the thrusts (see module docstring).
    qp_solver : {"native", "daqp"}
        QP solver: the compiled projected-Newton kernel :func:`box_qp` (default) or DAQP.
    """

    horizon: int = 10
    dt: float = 0.1
    surge_weight: float = 50.0
    heave_weight: float = 50.0
    input_weight: float = 1e-4
    qp_solver: str = "native"


# ---------------------------------------------------------------------- plane models
#: What the compiled horizontal-plane model takes of a :class:`Vehicle` (SI units): a
#: one-element record (:mod:`auvpf.records`).
HORIZONTAL_DTYPE = np.dtype([
    ("m11", "f8"),  # m - X_udot (kg)
    ("m22", "f8"),  # m - Y_vdot (kg)
    ("m66", "f8"),  # I_z - N_rdot (kg m^2)
    ("X_u", "f8"), ("Y_v", "f8"),  # surge and sway damping (N s/m)
    ("N_r", "f8"),  # yaw damping (N m s/rad)
    ("W_minus_B", "f8"),  # net weight (N)
    ("l_2", "f8"),  # horizontal thrusters' arm (m)
])
#: What the compiled vertical-plane model takes of a :class:`Vehicle` (SI units).
VERTICAL_DTYPE = np.dtype([
    ("m11", "f8"),  # m - X_udot (kg)
    ("m33", "f8"),  # m - Z_wdot (kg)
    ("m55", "f8"),  # I_y - M_qdot (kg m^2)
    ("m_z_g", "f8"),  # m z_g (kg m)
    ("Z_w", "f8"),  # heave damping (N s/m)
    ("M_q", "f8"),  # pitch damping (N m s/rad)
    ("W_minus_B", "f8"),  # net weight (N)
    ("restoring_z", "f8"),  # z_g W - z_b B (N m)
    ("restoring_x", "f8"),  # x_g W - x_b B (N m)
    ("l_1", "f8"),  # vertical thrusters' arm (m)
])


def horizontal_params(v: Vehicle) -> np.ndarray:
    """The :data:`HORIZONTAL_DTYPE` record of a vehicle."""
    return record(HORIZONTAL_DTYPE, m11=v.m - v.X_udot, m22=v.m - v.Y_vdot,
                  m66=v.I_z - v.N_rdot, X_u=v.X_u, Y_v=v.Y_v, N_r=v.N_r, W_minus_B=v.W - v.B,
                  l_2=v.l_2)


def vertical_params(v: Vehicle) -> np.ndarray:
    """The :data:`VERTICAL_DTYPE` record of a vehicle."""
    return record(VERTICAL_DTYPE, m11=v.m - v.X_udot, m33=v.m - v.Z_wdot,
                  m55=v.I_y - v.M_qdot, m_z_g=v.m * v.z_g, Z_w=v.Z_w, M_q=v.M_q,
                  W_minus_B=v.W - v.B, restoring_z=v.restoring_moment_arm,
                  restoring_x=v.x_g * v.W - v.x_b * v.B, l_1=v.l_1)


@njit(cache=True)
def _horizontal_model(hp, x, theta):
    f0, A, B = np.empty(4), np.empty((4, 4)), np.empty((4, 2))
    _horizontal_model_into(hp, x, theta, f0, A, B)
    return f0, A, B


@njit(cache=True)
def _horizontal_model_into(hp, x, theta, f0, A, B):
    """:func:`_horizontal_model` into given ``f0`` (4,), ``A`` (4, 4) and ``B`` (4, 2)."""
    p = hp[0]
    m11, m22, m66 = p.m11, p.m22, p.m66
    X_u, Y_v, N_r, WmB, l2 = p.X_u, p.Y_v, p.N_r, p.W_minus_B, p.l_2
    u, vv, r = x[0], x[1], x[2]
    sec = 1.0 / math.cos(theta)
    f0[0] = (-X_u * u + m22 * vv * r - WmB * math.sin(theta)) / m11
    f0[1] = (-Y_v * vv - m11 * u * r) / m22
    f0[2] = (-N_r * r - (m22 - m11) * u * vv) / m66
    f0[3] = r * sec
    A[:, :] = 0.0
    A[0, 0], A[0, 1], A[0, 2] = -X_u / m11, m22 * r / m11, m22 * vv / m11
    A[1, 0], A[1, 1], A[1, 2] = -m11 * r / m22, -Y_v / m22, -m11 * u / m22
    A[2, 0], A[2, 1], A[2, 2] = -(m22 - m11) * vv / m66, -(m22 - m11) * u / m66, -N_r / m66
    A[3, 2] = sec
    B[:, :] = 0.0
    B[0, 0], B[0, 1] = 1.0 / m11, 1.0 / m11
    B[2, 0], B[2, 1] = l2 / m66, -l2 / m66


def horizontal_model(v: Vehicle, x: np.ndarray, theta: float = 0.0):
    """Horizontal-plane dynamics (zero heave, roll and pitch motion) for eq. 10.

    State ``x = [u_r, v_r, r, psi]``, input ``[T1, T2]``. From eq. 1 with
    ``w_r = p = q = phi = 0`` and the pitch angle held at ``theta``:

    * ``m11 u_dot = T1 + T2 - X_u u_r + m22 v_r r - (W - B) sin(theta)``
    * ``m22 v_dot = -Y_v v_r - m11 u_r r``
    * ``m66 r_dot = l_2 (T1 - T2) - N_r r - (m22 - m11) u_r v_r``
    * ``psi_dot = r / cos(theta)`` (eq. 1a with ``phi = q = 0``)

    with ``m11 = m - X_udot``, ``m22 = m - Y_vdot``, ``m66 = I_z - N_rdot``.

    Returns
    -------
    f0, A, B : numpy.ndarray
        ``f(x, 0)`` (4,), its Jacobian ``df/dx`` (4, 4) and the input matrix (4, 2).
    """
    return _horizontal_model(horizontal_params(v), np.asarray(x, dtype=float), float(theta))


@njit(cache=True)
def _vertical_model(vp, x, u_r):
    f0, A, B = np.empty(3), np.empty((3, 3)), np.empty((3, 2))
    _vertical_model_into(vp, x, u_r, f0, A, B)
    return f0, A, B


@njit(cache=True)
def _vertical_model_into(vp, x, u_r, f0, A, B):
    """:func:`_vertical_model` into given ``f0`` (3,), ``A`` (3, 3) and ``B`` (3, 2)."""
    p = vp[0]
    m11, m33, m55, mzg = p.m11, p.m33, p.m55, p.m_z_g
    Z_w, M_q, WmB, l1 = p.Z_w, p.M_q, p.W_minus_B, p.l_1
    bg_z, bg_x = p.restoring_z, p.restoring_x
    w, q, th = x[0], x[1], x[2]
    sth, cth = math.sin(th), math.cos(th)
    f0[0] = (-Z_w * w + (m11 * u_r + mzg * q) * q + WmB * cth) / m33
    f0[1] = (-M_q * q - (m11 - m33) * u_r * w - mzg * q * w - bg_z * sth - bg_x * cth) / m55
    f0[2] = q
    A[:, :] = 0.0
    A[0, 0], A[0, 1], A[0, 2] = -Z_w / m33, (m11 * u_r + 2.0 * mzg * q) / m33, -WmB * sth / m33
    A[1, 0] = (-(m11 - m33) * u_r - mzg * q) / m55
    A[1, 1] = (-M_q - mzg * w) / m55
    A[1, 2] = (-bg_z * cth + bg_x * sth) / m55
    A[2, 1] = 1.0
    B[:, :] = 0.0
    B[0, 0], B[0, 1] = 1.0 / m33, 1.0 / m33
    B[1, 0], B[1, 1] = l1 / m55, -l1 / m55


def vertical_model(v: Vehicle, x: np.ndarray, u_r: float):
    """Vertical-plane dynamics (constant surge ``u_r``, zero sway and roll) for eq. 11.

    State ``x = [w_r, q, theta]``, input ``[T3, T4]``. From eq. 1 with
    ``v_r = p = r = phi = 0`` and ``u_r`` constant:

    * ``m33 w_dot = T3 + T4 - Z_w w_r + (m11 u_r + m z_g q) q + (W - B) cos(theta)``
    * ``m55 q_dot = l_1 (T3 - T4) - M_q q - (m11 - m33) u_r w_r - m z_g q w_r
      - (z_g W - z_b B) sin(theta) - (x_g W - x_b B) cos(theta)``
    * ``theta_dot = q``

    with ``m33 = m - Z_wdot``, ``m55 = I_y - M_qdot``.
    """
    return _vertical_model(vertical_params(v), np.asarray(x, dtype=float), float(u_r))


# ---------------------------------------------------------------------- one plane's QP
@njit(cache=True)
def _plane_qp(f0, A, B, x0, speed_index, angle_index, speed_ref, angle_ref, horizon, dt,
              speed_weight, input_weight):
    """The condensed QP of eq. 10 or 11 for the affine model ``(f0, A, B)`` about ``x0``."""
    outputs = np.array([speed_index, angle_index])
    weights = np.array([speed_weight, 1.0])
    refs = np.array([speed_ref, angle_ref])
    return tracking_qp(f0, A, B, x0, outputs, weights, refs, horizon, dt, input_weight)


@njit(cache=True)
def _shift_plan(U, status, warm):
    """Status ``-1`` if the plan is not finite; else write the next warm start (the plan
    shifted by one step) into ``warm`` in place and return ``status``."""
    m = U.shape[0]
    for i in range(m):
        if not math.isfinite(U[i]):
            return -1
    for i in range(m - 2):
        warm[i] = U[i + 2]
    return status


#: A plane's largest state, its inputs and its tracked outputs (as
#: NumPy integers: numba compiles a kernel again for each Python constant that compiled code
#: passes it (a literal type); see tests/test_compile_once.py.
PLANE_STATES, PLANE_INPUTS, PLANE_OUTPUTS = np.int64(4), np.int64(2), np.int64(2)


@njit(cache=True)
def plane_workspace_size(horizon):
    """Floats of scratch of one plane's plan (:func:`horizontal_plan_into`,
    :func:`vertical_plan_into`; 4 states at most, 2 inputs, 2 outputs); they also need
    ``2 + 4 N`` int64."""
    m = 2 * horizon
    return 28 + m * m + 5 * m + 4 + tracking_qp_size(PLANE_STATES, PLANE_INPUTS, PLANE_OUTPUTS,
                                                     horizon) + box_qp_size(m)


class PlaneProblem(NamedTuple):
    """One plane's tracking problem, eq. 10 or 11, besides its model and measured state.

    Attributes
    ----------
    speed_ref, angle_ref : float
        The setpoints: ``u_r,s`` (m/s) and ``psi`` (rad, unwrapped to within pi of the
        measured yaw) for eq. 10; ``w_r,s`` (m/s) and ``theta_s`` (rad) for eq. 11.
    horizon : int
        ``N``, steps.
    dt : float
        Step (s).
    speed_weight : float
        ``lambda_h`` or ``lambda_v``, the weight of the speed error against the angle's.
    input_weight : float
        The weight of the thrusts (1/N^2 in the cost's units).
    yaw_input_weight : float
        Eco's ``rho_d`` (on ``(T1 - T2)^2``, 1/N^2): where it is not 0 the horizontal plan adds
        ``rho_d sum (T1 - T2)^2`` to eq. 10 (:func:`horizontal_plan`); 0 for eq. 10 and 11
        themselves.
    t_max : float
        The thrust bound ``T_max`` (N), each thrust in ``[-T_max, T_max]``.
    """

    speed_ref: float
    angle_ref: float
    horizon: int
    dt: float
    speed_weight: float
    input_weight: float
    yaw_input_weight: float
    t_max: float


@njit(cache=True)
def _plane_solve_into(f0, A, B, x0, problem, warm, U, ws, iws):
    """The QP of one plane's affine model and ``problem`` (a :class:`PlaneProblem`; a
    ``yaw_input_weight`` other than 0 adds eco's ``rho_d sum (T1 - T2)^2`` to its Hessian,
    :func:`horizontal_plan`), tracking the speed ``x0[0]`` and the angle, the plane
    state's last element, solved from ``warm`` into ``U``,
    the next warm start written; the scratch ``ws`` and ``iws`` replace the fresh arrays of
    :func:`_plane_qp` and :func:`auvpf.qp.box_qp` (the same operations in the same order).
    Returns ``(status, iterations)``.

    The plane's kind is read from its data (the state's length, the weight), not passed as
    constants: numba compiles a function once per literal argument a compiled caller gives it,
    and this one once is enough for both planes, eco and the public wrappers.
    """
    horizon = problem.horizon
    m = 2 * horizon
    off = 0
    H = ws[off:off + m * m].reshape((m, m))
    off += m * m
    f = ws[off:off + m]
    off += m
    weights = ws[off:off + 2]
    refs = ws[off + 2:off + 4]
    off += 4
    lower = ws[off:off + m]
    upper = ws[off + m:off + 2 * m]
    off += 2 * m
    size_tq = tracking_qp_size(PLANE_STATES, PLANE_INPUTS, PLANE_OUTPUTS, horizon)
    ws_tq = ws[off:off + size_tq]
    off += size_tq
    ws_box = ws[off:off + box_qp_size(m)]
    outputs = iws[0:2]
    iws_box = iws[2:2 + 2 * m]
    outputs[0], outputs[1] = 0, x0.shape[0] - 1
    weights[0], weights[1] = problem.speed_weight, 1.0
    refs[0], refs[1] = problem.speed_ref, problem.angle_ref
    _tracking_qp_into(f0, A, B, x0, outputs, weights, refs, horizon, problem.dt,
                      problem.input_weight, H, f, ws_tq)
    if problem.yaw_input_weight != 0.0:
        w = 2.0 * problem.yaw_input_weight
        for j in range(horizon):
            a = 2 * j
            H[a, a] += w
            H[a + 1, a + 1] += w
            H[a, a + 1] -= w
            H[a + 1, a] -= w
    t_max = problem.t_max
    for i in range(m):
        upper[i] = t_max
        lower[i] = -t_max
    status, iterations = _box_qp_into(H, f, lower, upper, BOX_QP_MAX_ITER, BOX_QP_TOL, warm, U,
                                      ws_box, iws_box)
    return _shift_plan(U, status, warm), iterations


@njit(cache=True)
def horizontal_plan_into(hp, x0, theta, problem, warm, U, ws, iws):
    """:func:`horizontal_plan` (with eco's term if ``problem.yaw_input_weight`` is not 0,
    :func:`horizontal_plan`) of ``problem`` (a :class:`PlaneProblem`) into ``U`` (2N,), with the
    scratch ``ws`` (:func:`plane_workspace_size` floats) and ``iws`` (``2 + 4 N`` int64)
    instead of ~50 fresh arrays: the same numbers. Returns ``(status, iterations)``."""
    f0 = ws[0:4]
    A = ws[4:20].reshape((4, 4))
    B = ws[20:28].reshape((4, 2))
    _horizontal_model_into(hp, x0, theta, f0, A, B)
    return _plane_solve_into(f0, A, B, x0, problem, warm, U, ws[28:], iws)


@njit(cache=True)
def vertical_plan_into(vp, x0, u_r, problem, warm, U, ws, iws):
    """:func:`vertical_plan` of ``problem`` (a :class:`PlaneProblem`) into ``U`` (2N,), with
    the scratch of :func:`horizontal_plan_into`. Returns ``(status, iterations)``."""
    f0 = ws[0:3]
    A = ws[4:13].reshape((3, 3))
    B = ws[20:26].reshape((3, 2))
    _vertical_model_into(vp, x0, u_r, f0, A, B)
    return _plane_solve_into(f0, A, B, x0, problem, warm, U, ws[28:], iws)


@njit(cache=True)
def _scratch(horizon):
    """``(U, ws, iws)``: a fresh plan and scratch for one plane's ``*_plan_into``."""
    return (np.empty(2 * horizon), np.empty(plane_workspace_size(horizon)),
            np.empty(2 + 4 * horizon, dtype=np.int64))


@njit(cache=True)
def horizontal_plan(hp, x0, theta, problem, warm):
    """Eq. 10 at the measured horizontal state ``x0 = [u_r, v_r, r, psi]`` and pitch ``theta``
    (rad) for ``problem`` (a :class:`PlaneProblem`), from the warm start ``warm`` (compiled).

    Eco's plan is this one with ``problem.yaw_input_weight`` set to its ``rho_d``: eq. 10 plus
    ``rho_d sum_{j=0}^{N-1} (T1(j) - T2(j))^2``, that is ``2 rho_d [[1, -1], [-1, 1]]`` added to
    each input block of the condensed Hessian, solved and warm-started the same way.

    Returns ``(U, status, iterations)``: the plan ``[T1(0), T2(0), ..., T2(N-1)]`` (N).
    """
    U, ws, iws = _scratch(problem.horizon)
    status, iterations = horizontal_plan_into(hp, x0, theta, problem, warm, U, ws, iws)
    return U, status, iterations


@njit(cache=True)
def vertical_plan(vp, x0, u_r, problem, warm):
    """Eq. 11 at the measured vertical state ``x0 = [w_r, q, theta]`` and relative surge
    ``u_r`` (m/s) for ``problem`` (a :class:`PlaneProblem`), from ``warm`` (compiled).

    Returns ``(U, status, iterations)``: the plan ``[T3(0), T4(0), ..., T4(N-1)]`` (N).
    """
    U, ws, iws = _scratch(problem.horizon)
    status, iterations = vertical_plan_into(vp, x0, u_r, problem, warm, U, ws, iws)
    return U, status, iterations


# ---------------------------------------------------------------------- the controllers
@dataclass
class PlaneMPC:
    """Linear time-varying MPC of one plane (shared machinery of eqs. 10 and 11).

    Outputs tracked: a speed (weight ``lambda``) and an angle (weight 1). The class attributes
    name the plane's state, its held parameter, its setpoints and its thrusters as the columns
    of the simulation log, so that a plane's problem can be read from a log by the MPC object.
    """

    vehicle: Vehicle
    settings: MPCSettings = field(default_factory=MPCSettings)
    #: Statistics of the solves made by :meth:`solve` (this object's own calls). The
    #: controllers' compiled step solves the same problem in its own kernel and does not
    #: update them.
    stats: QPStats = field(default_factory=QPStats)

    state_names: ClassVar[tuple[str, ...]] = ()  #: the plane's state x0 (log columns)
    parameter_name: ClassVar[str] = ""  #: the measured quantity held over the horizon
    setpoint_names: ClassVar[tuple[str, str]] = ("", "")  #: speed and angle setpoints
    thrust_names: ClassVar[tuple[str, str]] = ("", "")  #: the two thrusters
    speed_index: ClassVar[int] = 0  #: index of the tracked speed in the plane's state
    angle_index: ClassVar[int] = 0  #: index of the tracked angle in the plane's state

    def __post_init__(self):
        if self.settings.qp_solver not in QP_SOLVERS:
            from .inputs import InputError

            raise InputError("MPCSettings", "qp_solver", f"expected one of {QP_SOLVERS}, got "
                                                         f"{self.settings.qp_solver!r}")
        self.params = self._vehicle_params(self.vehicle)
        self.reset()

    def reset(self) -> None:
        """Forget the previous plan (the QP's warm start)."""
        self.warm_start = np.zeros(2 * self.settings.horizon)

    @staticmethod
    def _vehicle_params(vehicle: Vehicle):
        raise NotImplementedError

    @property
    def speed_weight(self) -> float:
        """``lambda_h`` or ``lambda_v``."""
        raise NotImplementedError

    def model(self, x0: np.ndarray, parameter: float):
        """``(f0, A, B)``: the plane's model linearised at ``x0`` (see the module docstring)."""
        raise NotImplementedError

    def _compiled_plan(self, x0, parameter, speed_ref, angle_ref):
        raise NotImplementedError

    def _problem(self, speed_ref: float, angle_ref: float) -> PlaneProblem:
        """This plane's :class:`PlaneProblem` for the setpoints (no eco term)."""
        s = self.settings
        return PlaneProblem(speed_ref, angle_ref, s.horizon, s.dt, self.speed_weight,
                            s.input_weight, 0.0, self.vehicle.T_max)

    def plan(self, x0: np.ndarray, parameter: float, speed_ref: float, angle_ref: float
             ) -> np.ndarray:
        """The optimal thrust plan ``U`` (2N,) from the plane state ``x0`` (the one solve path).

        ``angle_ref`` is used as given (unwrap it to within pi of the measured angle first).
        The previous plan, shifted, is the warm start; the statistics go to :attr:`stats`.

        Raises
        ------
        FloatingPointError
            The QP solver failed (the warm start is reset).
        """
        s = self.settings
        x0 = np.asarray(x0, dtype=float)
        if s.qp_solver == "native":
            U, status, iterations = self._compiled_plan(x0, float(parameter), float(speed_ref),
                                                        float(angle_ref))
        else:
            f0, A, B = self.model(x0, parameter)
            H, f = _plane_qp(f0, A, B, x0, self.speed_index, self.angle_index,
                             float(speed_ref), float(angle_ref), s.horizon, s.dt,
                             self.speed_weight, s.input_weight)
            bound = np.full(2 * s.horizon, self.vehicle.T_max)
            U, status, iterations = solve_box_qp(H, f, -bound, bound, s.qp_solver)
            status = _shift_plan(U, status, self.warm_start)
        stats = self.stats
        stats.solves += 1
        stats.exitflag, stats.iterations = status, iterations
        if status < 1:
            stats.failures += 1
            self.reset()
            raise FloatingPointError(f"QP solver failed (status {status})")
        return U


class HorizontalMPC(PlaneMPC):
    """Eq. (10): thrusts ``T1, T2`` tracking ``u_r,s`` (weight ``lambda_h``) and ``psi_s``."""

    state_names = ("u_r", "v_r", "r", "psi")
    parameter_name = "theta"
    setpoint_names = ("u_r_s", "psi_s")
    thrust_names = ("T1", "T2")
    speed_index = 0
    angle_index = 3

    _vehicle_params = staticmethod(horizontal_params)

    @property
    def speed_weight(self) -> float:
        """``lambda_h`` of eq. 10."""
        return self.settings.surge_weight

    def model(self, x0, parameter):
        """:func:`horizontal_model` at ``x0 = [u_r, v_r, r, psi]`` with pitch ``parameter``."""
        return _horizontal_model(self.params, np.asarray(x0, dtype=float), float(parameter))

    def _compiled_plan(self, x0, parameter, speed_ref, angle_ref):
        return horizontal_plan(self.params, x0, parameter, self._problem(speed_ref, angle_ref),
                               self.warm_start)

    def solve(self, u_r: float, v_r: float, r: float, psi: float, theta: float,
              u_r_setpoint: float, psi_setpoint: float) -> np.ndarray:
        """First move ``[T1, T2]`` (N) for the measured horizontal state.

        Parameters are the measured relative surge and sway (m/s), yaw rate (rad/s), yaw and
        pitch (rad), and the setpoints (m/s, rad). The yaw setpoint is unwrapped to within pi
        of ``psi``.
        """
        psi_ref = psi + ssa(float(psi_setpoint) - psi)
        return self.plan([u_r, v_r, r, psi], theta, u_r_setpoint, psi_ref)[0:2].copy()


class VerticalMPC(PlaneMPC):
    """Eq. (11): thrusts ``T3, T4`` tracking ``w_r,s`` (weight ``lambda_v``) and ``theta_s``."""

    state_names = ("w_r", "q", "theta")
    parameter_name = "u_r"
    setpoint_names = ("w_r_s", "theta_s")
    thrust_names = ("T3", "T4")
    speed_index = 0
    angle_index = 2

    _vehicle_params = staticmethod(vertical_params)

    @property
    def speed_weight(self) -> float:
        """``lambda_v`` of eq. 11."""
        return self.settings.heave_weight

    def model(self, x0, parameter):
        """:func:`vertical_model` at ``x0 = [w_r, q, theta]`` with surge ``parameter``."""
        return _vertical_model(self.params, np.asarray(x0, dtype=float), float(parameter))

    def _compiled_plan(self, x0, parameter, speed_ref, angle_ref):
        return vertical_plan(self.params, x0, parameter, self._problem(speed_ref, angle_ref),
                             self.warm_start)

    def solve(self, u_r: float, w_r: float, q: float, theta: float,
              w_r_setpoint: float, theta_setpoint: float) -> np.ndarray:
        """First move ``[T3, T4]`` (N) for the measured vertical state (m/s, rad/s, rad)."""
        return self.plan([w_r, q, theta], u_r, w_r_setpoint, theta_setpoint)[0:2].copy()


# ---------------------------------------------------------------------- any thruster layout
#: What the tracking MPCs of a layout other than eq. 2's take (one record, arrays padded to
#: :data:`auvpf.vehicle.MAX_THRUSTERS`): the thrusters of each plane and their columns of ``B``.
LAYOUT_DTYPE = np.dtype([
    ("n", "i8"),  # thrusters
    ("n_h", "i8"), ("n_v", "i8"),  # in the horizontal and the vertical plane
    ("idx_h", "i8", (MAX_THRUSTERS,)), ("idx_v", "i8", (MAX_THRUSTERS,)),  # their indices
    ("B", "f8", (6, MAX_THRUSTERS)),  # the allocation matrix tau = B T
    ("lower", "f8", (MAX_THRUSTERS,)), ("upper", "f8", (MAX_THRUSTERS,)),  # bounds (N)
    ("sway", "?"),  # the horizontal thrusters act in sway: v_r is tracked to 0 too
    ("pitch", "?"),  # the vertical thrusters act in pitch: theta is tracked
    ("yaw_arm", "f8"),  # l_2 of the layout (Vehicle.l_2): eco prices (N / l_2)^2
    # each plane's minimum-norm map (layout_params): the forces it acts in, as rows of tau
    # and as the plane model's states, R (lower Cholesky factor of B_r W B_r'), and
    # T_j = sum_c map[j, c] v_c; `reduced` False where B_r W B_r' is singular
    ("reduced_h", "?"), ("nf_h", "i8"), ("rows_h", "i8", (3,)), ("states_h", "i8", (3,)),
    ("R_h", "f8", (3, 3)), ("map_h", "f8", (MAX_THRUSTERS, 3)),
    ("reduced_v", "?"), ("nf_v", "i8"), ("rows_v", "i8", (3,)), ("states_v", "i8", (3,)),
    ("R_v", "f8", (3, 3)), ("map_v", "f8", (MAX_THRUSTERS, 3)),
    # each plane's tracked outputs (states of its model: u_r, psi and, with sway, v_r; w_r and,
    # with pitch, theta) and the rows of tau of its model's states (the box QP's input matrix)
    ("n_out_h", "i8"), ("outputs_h", "i8", (3,)), ("n_out_v", "i8"), ("outputs_v", "i8", (3,)),
    ("fallback_rows_h", "i8", (3,)), ("fallback_rows_v", "i8", (3,)),
])

#: Largest condition number of a plane's ``B_r W B_r'`` for its reduced solve
#: (:func:`layout_params`); beyond it the plane always solves in thruster space.
REDUCED_MAX_CONDITION = 1e10


def _minimum_norm_map(B: np.ndarray, plane: list[int], working: np.ndarray,
                      rows: list[int]) -> tuple[bool, np.ndarray, np.ndarray]:
    """``(ok, R, map)`` of one plane: ``B_r`` is ``B[rows][:, plane]`` with the failed
    thrusters' columns zeroed (``W``), ``R`` the lower Cholesky factor of ``B_r W B_r'``
    (padded to (3, 3)) and ``map = W B_r' R^-T`` (padded to (MAX_THRUSTERS, 3)), so that the
    thrusts ``T = map v`` give the forces ``B_r T = R v`` with ``|T| = |v|``: the least-norm
    thrusts of those forces. ``ok`` is False if ``B_r W B_r'`` is singular (then no map)."""
    R = np.zeros((3, 3))
    out = np.zeros((MAX_THRUSTERS, 3))
    if not plane or not rows:
        return False, R, out
    Br = B[np.ix_(rows, plane)] * working[plane]
    M = Br @ Br.T
    if not np.all(np.isfinite(M)) or np.linalg.cond(M) > REDUCED_MAX_CONDITION:
        return False, R, out
    L = np.linalg.cholesky(M)
    nf = len(rows)
    R[:nf, :nf] = L
    out[:len(plane), :nf] = np.linalg.solve(L, Br).T  # W B_r' L^-T = (L^-1 B_r W)'
    return True, R, out


def layout_params(v: Vehicle) -> np.ndarray:
    """The :data:`LAYOUT_DTYPE` record of a vehicle's layout.

    The planes split by thruster: a thruster whose direction is mostly horizontal
    (``|d_z| < |(d_x, d_y)|``) belongs to the horizontal MPC (eq. 10, surge, sway and yaw), the
    others to the vertical MPC (eq. 11, heave and pitch). Each MPC decides its own thrusters,
    with the allocation inside (its input matrix is its thrusters' columns of ``B``, its
    bounds theirs, and ``rho |T|^2`` keeps the thrusters of a redundant plane near the minimum
    norm). What a plane's thrusters do in the other plane's degrees of freedom (the pitch moment
    of the BlueROV2's horizontal thrusters, 85 mm below the centre of gravity) enters the other
    MPC as a known force, held over its horizon: the horizontal plan is solved first.
    """
    B = v.allocation_matrix
    lower, upper = v.thrust_bounds
    n = v.n_thrusters
    horizontal = [i for i, t in enumerate(v.thrusters)
                  if abs(t.direction[2]) < math.hypot(t.direction[0], t.direction[1])]
    vertical = [i for i in range(n) if i not in horizontal]
    pad = np.zeros(MAX_THRUSTERS, dtype=np.int64)
    idx_h, idx_v = pad.copy(), pad.copy()
    idx_h[:len(horizontal)], idx_v[:len(vertical)] = horizontal, vertical
    Bp = np.zeros((6, MAX_THRUSTERS))
    Bp[:, :n] = B
    lo, up = np.zeros(MAX_THRUSTERS), np.zeros(MAX_THRUSTERS)
    lo[:n], up[:n] = lower, upper
    working = lower < upper
    sway = bool(np.any(np.abs(B[1, horizontal] * working[horizontal]) > 1e-9))
    pitch = bool(np.any(np.abs(B[4, vertical] * working[vertical]) > 1e-9))
    # the forces each plane acts in: rows of tau (X, Y, N; Z, M) and its model's states
    rows_h, states_h = ([0, 1, 5], [0, 1, 2]) if sway else ([0, 5], [0, 2])
    rows_v, states_v = ([2, 4], [0, 1]) if pitch else ([2], [0])
    # the outputs eq. 10 and 11 track, as indices of the plane models' states
    outputs_h = [0, 3, 1] if sway else [0, 3]
    outputs_v = [0, 2] if pitch else [0]
    ok_h, R_h, map_h = _minimum_norm_map(B, horizontal, working, rows_h)
    ok_v, R_v, map_v = _minimum_norm_map(B, vertical, working, rows_v)

    def padded(values):
        return np.array(list(values) + [0] * (3 - len(values)), dtype=np.int64)

    return record(LAYOUT_DTYPE, n=n, n_h=len(horizontal), n_v=len(vertical), idx_h=idx_h,
                  idx_v=idx_v, B=Bp, lower=lo, upper=up, sway=sway, pitch=pitch,
                  yaw_arm=v.l_2, reduced_h=ok_h, nf_h=len(rows_h), rows_h=padded(rows_h),
                  states_h=padded(states_h), R_h=R_h, map_h=map_h, reduced_v=ok_v,
                  nf_v=len(rows_v), rows_v=padded(rows_v), states_v=padded(states_v),
                  R_v=R_v, map_v=map_v, n_out_h=len(outputs_h), outputs_h=padded(outputs_h),
                  n_out_v=len(outputs_v), outputs_v=padded(outputs_v),
                  fallback_rows_h=padded([0, 1, 5]), fallback_rows_v=padded([2, 4]))


@njit(cache=True)
def reduced_plane_size(nx, nf, ny, horizon):
    """Floats of scratch of :func:`_reduced_plane_into` (``nx`` states, ``nf`` forces, ``ny``
    outputs, horizon ``N``)."""
    m = horizon * nf
    return nx * nf + m * m + 3 * m + tracking_qp_size(nx, nf, ny, horizon)


@njit(cache=True)
def _reduced_plane_into(f0, A, x0, lay, idx, count, nf, states, R, fmap, inv_mass, outputs,
                        weights, refs, horizon, dt, input_weight, yaw_weight, U, ws):
    """One plane's QP of :func:`_layout_plane` without its bounds, solved in the space of the
    forces it acts in: True, with the plan in ``U`` (N count,), if that optimum is within the
    thrusters' bounds, and then it is the QP's optimum; False otherwise (``U`` partly written).

    The thruster-space cost depends on the thrusts ``T`` only through the forces ``B_r T`` (the
    rows of tau the plane acts in) and ``rho |T|^2``, so its optimum is a least-norm thrust:
    ``T = map v`` with ``B_r T = R v`` and ``|T| = |v|`` (:func:`layout_params`). In ``v`` the
    problem is eq. 10 or 11 with the input matrix ``R`` scaled by the inverse masses: ``nf N``
    unknowns (30 or 20 for the BlueROV2 Heavy) instead of ``count N`` (40 and 40), solved by
    one Cholesky factorisation (:func:`auvpf.linalg.solve_spd`). Eco's ``w N^2`` per step
    is ``w ((R v)_N)^2``, ``N`` being the plane's last force.

    ``ws`` is the scratch (:func:`reduced_plane_size` floats) in place of the fresh arrays of
    :func:`auvpf.qp.tracking_qp` and of the solve: the same operations in the same order.
    """
    nx = f0.shape[0]
    m = horizon * nf
    off = 0
    Bv = ws[off:off + nx * nf].reshape((nx, nf))
    off += nx * nf
    H = ws[off:off + m * m].reshape((m, m))
    off += m * m
    f = ws[off:off + m]
    off += m
    v = ws[off:off + m]
    off += m
    b = ws[off:off + m]
    off += m
    ws_tq = ws[off:off + tracking_qp_size(nx, nf, outputs.shape[0], horizon)]
    Bv[:, :] = 0.0
    for a in range(nf):
        for c in range(nf):
            Bv[states[a], c] = inv_mass[states[a]] * R[a, c]
    _tracking_qp_into(f0, A, Bv, x0, outputs, weights, refs, horizon, dt, input_weight, H, f,
                      ws_tq)
    if yaw_weight > 0.0:
        k = nf - 1
        for s in range(horizon):
            a = s * nf
            for i in range(nf):
                for j in range(nf):
                    H[a + i, a + j] += 2.0 * yaw_weight * R[k, i] * R[k, j]
    for i in range(m):
        b[i] = -f[i]
    solve_spd(H, b, v)
    for s in range(horizon):
        for j in range(count):
            acc = 0.0
            for c in range(nf):
                acc += fmap[j, c] * v[s * nf + c]
            if not (lay.lower[idx[j]] <= acc <= lay.upper[idx[j]]):  # NaN too
                return False
            U[s * count + j] = acc
    return True


@njit(cache=True)
def _reduced_plane(f0, A, x0, lay, idx, count, nf, states, R, fmap, inv_mass, outputs, weights,
                   refs, horizon, dt, input_weight, yaw_weight, U):
    """:func:`_reduced_plane_into` with fresh scratch."""
    ws = np.empty(reduced_plane_size(f0.shape[0], nf, outputs.shape[0], horizon))
    return _reduced_plane_into(f0, A, x0, lay, idx, count, nf, states, R, fmap, inv_mass,
                               outputs, weights, refs, horizon, dt, input_weight, yaw_weight,
                               U, ws)


@njit(cache=True)
def _layout_plane_into(f0, A, x0, lay, idx, count, rows, inv_mass, outputs, weights, refs,
                       horizon, dt, input_weight, yaw_weight, warm, reduced, nf, states, R, fmap,
                       U, ws):
    """One plane's QP in its thrusters' space: input matrix ``B[rows[k], j] * inv_mass[k]`` for
    its thrusters ``idx[:count]``; ``yaw_weight`` adds ``w (B_N T)^2`` per step (eco).
    With ``reduced`` (the plane's least-norm map, :func:`layout_params`) the bounds-free optimum
    is tried first (:func:`_reduced_plane_into`, in the scratch ``ws``), and the box QP runs
    only if it leaves the bounds (with fresh arrays: rarely, once in some 10,000 steps of the
    BlueROV2 Heavy's lawnmower). Writes the plan into ``U`` (N count,) and returns its status;
    ``warm`` (N count,) is shifted in place."""
    nx = f0.shape[0]
    if reduced:
        if _reduced_plane_into(f0, A, x0, lay, idx, count, nf, states, R, fmap, inv_mass,
                               outputs, weights, refs, horizon, dt, input_weight, yaw_weight, U,
                               ws):
            for i in range(horizon * count - count):
                warm[i] = U[i + count]
            return 1
    Bm = np.zeros((nx, count))
    for k in range(rows.shape[0]):
        for j in range(count):
            Bm[k, j] = lay.B[rows[k], idx[j]] * inv_mass[k]
    H, f = tracking_qp(f0, A, Bm, x0, outputs, weights, refs, horizon, dt, input_weight)
    if yaw_weight > 0.0:
        for s in range(horizon):
            a = s * count
            for i in range(count):
                for j in range(count):
                    H[a + i, a + j] += 2.0 * yaw_weight * lay.B[5, idx[i]] * lay.B[5, idx[j]]
    m = horizon * count
    lower, upper = np.empty(m), np.empty(m)
    for s in range(horizon):
        for j in range(count):
            lower[s * count + j] = lay.lower[idx[j]]
            upper[s * count + j] = lay.upper[idx[j]]
    for i in range(m):
        warm[i] = min(max(warm[i], lower[i]), upper[i])
    Ub, status, _it = box_qp(H, f, lower, upper, BOX_QP_MAX_ITER, BOX_QP_TOL, warm)
    U[:m] = Ub
    for i in range(m):
        if not math.isfinite(U[i]):
            return -1
    for i in range(m - count):
        warm[i] = U[i + count]
    return status


@njit(cache=True)
def _layout_plane(f0, A, x0, lay, idx, count, rows, inv_mass, outputs, weights, refs, horizon,
                  dt, input_weight, yaw_weight, warm, reduced, nf, states, R, fmap):
    """:func:`_layout_plane_into` with fresh arrays; returns ``(U, status)``."""
    U = np.empty(horizon * count)
    ws = np.empty(reduced_plane_size(f0.shape[0], nf, outputs.shape[0], horizon))
    status = _layout_plane_into(f0, A, x0, lay, idx, count, rows, inv_mass, outputs, weights,
                                refs, horizon, dt, input_weight, yaw_weight, warm, reduced, nf,
                                states, R, fmap, U, ws)
    return U, status


#: A layout plane's largest state, forces and tracked outputs (NumPy integers, as
#: :data:`PLANE_STATES`).
LAYOUT_PLANE_STATES, LAYOUT_PLANE_FORCES, LAYOUT_PLANE_OUTPUTS = (np.int64(4), np.int64(3),
                                                                  np.int64(3))


@njit(cache=True)
def layout_work_size(n, n_h, n_v, horizon):
    """Floats of a layout controller's work array (:func:`layout_track_into`): the thrusts
    (``n``), both planes' warm starts (``N n_h``, ``N n_v``) and the scratch of one plane at a
    time (at most 4 states, 3 forces and 3 outputs)."""
    plane = 4 + 4 + 16 + 8 + 3 + 3 + 3 + horizon * max(n_h, n_v) \
        + reduced_plane_size(LAYOUT_PLANE_STATES, LAYOUT_PLANE_FORCES, LAYOUT_PLANE_OUTPUTS,
                             horizon)
    return n + horizon * (n_h + n_v) + plane


@njit(cache=True)
def layout_track_into(lay, hp, vp, state, u_s, w_s, th_s, psi_ref, horizon, dt, surge_weight,
                      heave_weight, input_weight, yaw_input_weight, work):
    """Stage 2 of a layout: eq. 10 over the horizontal thrusters (tracking ``u_r,s``,
    ``psi_ref`` and, if they act in sway, ``v_r = 0``), then eq. 11 over the vertical ones
    (``w_r,s`` and, with pitch authority, ``theta_s``), the horizontal plan's first move acting
    on the vertical plane as a known force (:func:`layout_params`). ``work``
    (:func:`layout_work_size` floats) holds the thrusts (n,: the previous ones on entry, the
    new first moves on exit, a failed plane keeping its previous ones), then the horizontal and
    the vertical warm starts (shifted in place), then the scratch that replaces the ~30 fresh
    arrays of a step (the same operations in the same order, so the same numbers). Returns
    the number of planes whose QP failed. ``psi_ref`` is already unwrapped to within pi of
    ``psi``."""
    p = lay[0]
    failed = 0
    n, n_h, n_v = p.n, p.n_h, p.n_v
    thrusts = work[0:n]
    warm_h = work[n:n + horizon * n_h]
    warm_v = work[n + horizon * n_h:n + horizon * (n_h + n_v)]
    s = work[n + horizon * (n_h + n_v):]
    x0 = s[0:4]
    f0 = s[4:8]
    A = s[8:24]
    Bm = s[24:32]
    weights = s[32:35]
    refs = s[35:38]
    inv = s[38:41]
    off = 41
    U = s[off:off + horizon * max(n_h, n_v)]
    off += horizon * max(n_h, n_v)
    ws = s[off:]
    u_r, v_r, w_r, q, r = state[I_U], state[I_V], state[I_W], state[I_Q], state[I_R]
    theta, psi = state[I_THETA], state[I_PSI]
    hrec = hp[0]
    vrec = vp[0]
    if n_h > 0:
        xh = x0[0:4]
        xh[0], xh[1], xh[2], xh[3] = u_r, v_r, r, psi
        fh, Ah = f0[0:4], A[0:16].reshape((4, 4))
        _horizontal_model_into(hp, xh, theta, fh, Ah, Bm[0:8].reshape((4, 2)))
        no = p.n_out_h
        weights[0], weights[1], weights[2] = surge_weight, 1.0, surge_weight
        refs[0], refs[1], refs[2] = u_s, psi_ref, 0.0
        inv[0], inv[1], inv[2] = 1.0 / hrec.m11, 1.0 / hrec.m22, 1.0 / hrec.m66
        yaw_w = yaw_input_weight / (p.yaw_arm * p.yaw_arm) if yaw_input_weight > 0.0 else 0.0
        status = _layout_plane_into(fh, Ah, xh, p, p.idx_h, n_h, p.fallback_rows_h, inv,
                                    p.outputs_h[:no], weights[:no], refs[:no], horizon, dt,
                                    input_weight, yaw_w, warm_h, p.reduced_h, p.nf_h,
                                    p.states_h, p.R_h, p.map_h, U, ws)
        if status >= 1:
            for j in range(n_h):
                thrusts[p.idx_h[j]] = U[j]
        else:
            failed += 1
            warm_h[:] = 0.0
    if n_v > 0:
        xv = x0[0:3]
        xv[0], xv[1], xv[2] = w_r, q, theta
        fv, Av = f0[0:3], A[0:9].reshape((3, 3))
        _vertical_model_into(vp, xv, u_r, fv, Av, Bm[0:6].reshape((3, 2)))
        z_h, m_h = 0.0, 0.0  # the horizontal thrusters' heave force and pitch moment
        for j in range(n_h):
            i = p.idx_h[j]
            z_h += p.B[2, i] * thrusts[i]
            m_h += p.B[4, i] * thrusts[i]
        fv[0] += z_h / vrec.m33
        fv[1] += m_h / vrec.m55
        no = p.n_out_v
        weights[0], weights[1] = heave_weight, 1.0
        refs[0], refs[1] = w_s, th_s
        inv[0], inv[1] = 1.0 / vrec.m33, 1.0 / vrec.m55
        status = _layout_plane_into(fv, Av, xv, p, p.idx_v, n_v, p.fallback_rows_v[:2], inv[:2],
                                    p.outputs_v[:no], weights[:no], refs[:no], horizon, dt,
                                    input_weight, 0.0, warm_v, p.reduced_v, p.nf_v, p.states_v,
                                    p.R_v, p.map_v, U, ws)
        if status >= 1:
            for j in range(n_v):
                thrusts[p.idx_v[j]] = U[j]
        else:
            failed += 1
            warm_v[:] = 0.0
    for i in range(n):
        thrusts[i] = min(max(thrusts[i], p.lower[i]), p.upper[i])
    return failed


@njit(cache=True)
def layout_track(lay, hp, vp, state, u_s, w_s, th_s, psi_ref, horizon, dt, surge_weight,
                 heave_weight, input_weight, yaw_input_weight, warm_h, warm_v, thrusts):
    """:func:`layout_track_into` with the thrusts (n,) and warm starts apart, and fresh
    scratch: the same numbers. Writes the first moves into ``thrusts`` and the shifted warm
    starts into ``warm_h`` and ``warm_v``; returns the number of planes whose QP failed."""
    p = lay[0]
    n, n_h, n_v = p.n, p.n_h, p.n_v
    work = np.empty(layout_work_size(n, n_h, n_v, horizon))
    work[0:n] = thrusts
    work[n:n + horizon * n_h] = warm_h
    work[n + horizon * n_h:n + horizon * (n_h + n_v)] = warm_v
    failed = layout_track_into(lay, hp, vp, state, u_s, w_s, th_s, psi_ref, horizon, dt,
                               surge_weight, heave_weight, input_weight, yaw_input_weight, work)
    thrusts[:] = work[0:n]
    warm_h[:] = work[n:n + horizon * n_h]
    warm_v[:] = work[n + horizon * n_h:n + horizon * (n_h + n_v)]
    return failed
