"""Stage 1: steady-state energy estimate and energy-optimal setpoints (eqs. 5-9, 13).

The steady-state model (eq. 5) is derived from the same 6-DOF model the plant integrates
(:mod:`auvpf.vehicle`), with ``p = q = r = v_r = phi = 0`` and constant ``u_r, w_r, theta``.
This corrects two slips of the printed eq. 5 (see ``docs/vehicle_parameters.md``):

* heave: Fossen's restoring vector gives ``T3 + T4 = Z_w w_r - (W - B) cos(theta)``; the paper
  prints ``+ (W - B) cos(theta)``, which points the wrong way for a buoyant vehicle;
* pitch: the moment arm is ``l_1`` (eq. 2), not ``l_2``; and the plant's added-mass Coriolis
  term adds the Munk moment ``(m11 - m33) u_r w_r`` (``m11 = m - X_udot``, ``m33 = m - Z_wdot``),
  so that the thrusts of eq. 6 hold the plant exactly at a constant velocity and pitch.

Optimisation of eq. 9: the relative velocity is written in the rotated pair
``V_uw = cos(theta) u_r + sin(theta) w_r`` (horizontal, along the heading) and
``z_dot = -sin(theta) u_r + cos(theta) w_r`` (vertical). Constraint 9b,
``d_xy / U_h = d_z / z_dot``, then fixes ``z_dot = d_z U_h(V_uw) / d_xy``, leaving the two free
variables ``(V_uw, theta)``; ``u_r = cos V - sin z_dot``, ``w_r = sin V + cos z_dot``. The
search runs only inside the feasible domain (eq. 8 defined, 9c ``U_h > 0``, every steady thrust
within ``+-T_max``): a coarse grid over that domain, then a shrinking pattern search around the
best grid point. No iterate ever leaves the domain, so a strong cross-current (where eq. 8 is
undefined for slow speeds) cannot trap it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .allocation import allocate_into, pseudo_inverse, reduced_allocation
from .records import record
from .vehicle import (
    MAX_POWER_POINTS,
    MAX_THRUSTERS,
    Vehicle,
    quadratic_power,
    table_power_at,
)

#: Default pitch range of the setpoint search (rad), see :func:`optimal_setpoints`.
PITCH_LIMIT = math.radians(20.0)
#: Floor on ``d_xy`` in 9b (m): right above or below the target (a vertical segment, or a depth
#: error at the end of a leg) 9b asks for an unbounded vertical speed; with the floor it asks
#: for the depth to be made good over the last half metre.
MIN_HORIZONTAL_DISTANCE = 0.5
#: The relative surge setpoint of eq. 9 stays below this fraction of the vehicle's
#: directional-stability speed (:attr:`Vehicle.directional_stability_speed`, 0.573 m/s for
#: DROP-Sphere): above it a straight course is unstable in yaw, and a vehicle whose surge
#: thrusters are near saturation has no differential thrust left to hold its heading (with a
#: 20 W hotel load the energy-optimal speed is 0.67 m/s, and at the first turn the vehicle
#: spun on the spot for the rest of the run, both thrusters at T_max). The paper's
#: setpoints (0.1-0.4 m/s) never come near it.
STABLE_SPEED_FRACTION = 0.9
#: Coarse grid of the eq. 9 search: speeds x pitch angles, then local iterations (as
#: NumPy integers: numba compiles a kernel again for each Python constant that compiled code
#: passes it (a literal type); see tests/test_compile_once.py.
SEARCH_GRID_SPEED, SEARCH_GRID_PITCH, SEARCH_ITERATIONS = np.int64(24), np.int64(25), np.int64(200)
#: The eq. 13 search (:func:`_surge_search`): grid points over the speeds, then golden-section
#: iterations (NumPy integers, as above).
SURGE_SEARCH_GRID, SURGE_SEARCH_ITERATIONS = np.int64(48), np.int64(40)


# ---------------------------------------------------------------------- eqs. 5-8
# Each equation is one compiled scalar kernel (``_name``); the public function of the same name
# takes a Vehicle and broadcasts over arrays. The kernels run inside the setpoint search, about
# a thousand times per control step.
#: What the compiled kernels of eqs. 5-9 and 13 take of a :class:`Vehicle` (SI units); a
#: one-element record (:mod:`auvpf.records`), read as ``sp.X_u`` in the kernels.
STEADY_STATE_DTYPE = np.dtype([
    ("X_u", "f8"),  # surge damping (N s/m)
    ("Z_w", "f8"),  # heave damping (N s/m)
    ("W_minus_B", "f8"),  # net weight W - B (N)
    ("m11_minus_m33", "f8"),  # Munk-moment coefficient (m - X_udot) - (m - Z_wdot) (kg)
    ("restoring_z", "f8"),  # z_g W - z_b B (N m), pitch restoring moment per sin(theta)
    ("restoring_x", "f8"),  # x_g W - x_b B (N m), pitch restoring moment per cos(theta)
    ("l_1", "f8"),  # vertical thrusters' arm (m)
    ("alpha", "f8"),  # power conversion ratio of eq. 3 (W/N^2)
    ("T_max", "f8"),  # thrust limit (N)
    ("u_max", "f8"),  # top surge speed 2 T_max / X_u (m/s), Vehicle.max_surge_speed
    ("v_max", "f8"),  # upper end of the eq. 9 speed search (m/s), speed_limit()
    ("hotel_load", "f8"),  # hotel load P_hotel (W), Vehicle.hotel_load_W
    ("u_stable", "f8"),  # highest relative surge setpoint (m/s), see STABLE_SPEED_FRACTION
    # a thruster layout other than eq. 2's (n_thr = 0: eq. 2's closed forms, eq. 6)
    ("n_thr", "i8"),  # number of thrusters
    ("pitch_free", "?"),  # no thruster acts in pitch: the pitch is held level (theta_s = 0)
    ("alloc_A", "f8", (MAX_THRUSTERS, 3)),  # closed-form thrusts per surge, heave, pitch force
    ("alloc_resid", "f8", (6, 3)),  # (I - Q Q') on those three: unattainable part of tau
    ("alloc_spans", "?"),  # every entry of alloc_resid below RESIDUAL_NEGLIGIBLE: not checked
    ("alloc_Qt", "f8", (3, 6)),  # Q' on those three (rows surge, heave, pitch; r columns)
    ("alloc_Br", "f8", (6, MAX_THRUSTERS)),  # B_r = Q' B (r rows)
    ("alloc_r", "i8"),  # rank r of B
    ("thr_lower", "f8", (MAX_THRUSTERS,)), ("thr_upper", "f8", (MAX_THRUSTERS,)),  # bounds (N)
    ("thr_w", "f8", (MAX_THRUSTERS,)),  # allocation weights 2 alpha_i (W/N^2)
    ("thr_alpha", "f8", (MAX_THRUSTERS,)),  # alpha_i (W/N^2)
    ("thr_npts", "i8", (MAX_THRUSTERS,)),  # points of each power table (0: alpha T^2)
    ("thr_T", "f8", (MAX_THRUSTERS, MAX_POWER_POINTS)),  # power tables: thrust (N) ...
    ("thr_P", "f8", (MAX_THRUSTERS, MAX_POWER_POINTS)),  # ... and power (W)
    ("alloc_reach", "f8", (3, 2)),  # least and greatest surge, heave, pitch force in the box
    ("alloc_T", "f8", (MAX_THRUSTERS,)),  # scratch: the last steady thrusts (N)
    ("thr_seg", "i8", (MAX_THRUSTERS,)),  # scratch: each power table's last segment
    ("alloc_tau", "f8", (6,)), ("alloc_lam", "f8", (6,)),  # scratch of the bounded case
])


def steady_state_params(v: Vehicle) -> np.ndarray:
    """The :data:`STEADY_STATE_DTYPE` record of a vehicle."""
    layout = {} if v.is_legacy_layout else _layout_fields(v)
    zero = _layout_fields(None) if v.is_legacy_layout else {}
    return record(
        STEADY_STATE_DTYPE, X_u=v.X_u, Z_w=v.Z_w, W_minus_B=v.W - v.B,
        m11_minus_m33=v.Z_wdot - v.X_udot, restoring_z=v.restoring_moment_arm,
        restoring_x=v.x_g * v.W - v.x_b * v.B, l_1=v.l_1, alpha=v.alpha, T_max=v.T_max,
        u_max=v.max_surge_speed, v_max=speed_limit(v), hotel_load=v.hotel_load_W,
        u_stable=STABLE_SPEED_FRACTION * v.directional_stability_speed, **layout, **zero)


#: The steady state's degrees of freedom in tau: surge, heave, pitch (sway, roll, yaw are 0).
_STEADY_DOFS = (0, 2, 4)


def _layout_fields(v: Vehicle | None) -> dict:
    """The layout fields of :data:`STEADY_STATE_DTYPE` (all zero for eq. 2's layout)."""
    nt, npts = MAX_THRUSTERS, MAX_POWER_POINTS
    out = {"n_thr": 0, "pitch_free": False, "alloc_A": np.zeros((nt, 3)),
           "alloc_resid": np.zeros((6, 3)), "alloc_spans": False, "alloc_Qt": np.zeros((3, 6)),
           "alloc_Br": np.zeros((6, nt)), "alloc_r": 0, "thr_lower": np.zeros(nt),
           "thr_upper": np.zeros(nt), "thr_w": np.zeros(nt), "thr_alpha": np.zeros(nt),
           "thr_npts": np.zeros(nt, dtype=np.int64), "thr_T": np.zeros((nt, npts)),
           "thr_P": np.zeros((nt, npts)), "alloc_reach": np.zeros((3, 2)),
           "alloc_T": np.zeros(nt), "thr_seg": np.zeros(nt, dtype=np.int64),
           "alloc_tau": np.zeros(6),
           "alloc_lam": np.zeros(6)}
    if v is None:
        return out
    n = v.n_thrusters
    lower, upper = v.thrust_bounds
    Q, B_r = reduced_allocation(v.allocation_matrix)
    r = Q.shape[1]
    w = 2.0 * v.thruster_alphas
    A = pseudo_inverse(B_r, w, lower < upper) @ Q.T
    resid = np.eye(6) - Q @ Q.T
    pitch_free = float(np.linalg.norm(resid[:, 4])) > 0.5
    out.update(n_thr=n, pitch_free=pitch_free, alloc_r=r,
               alloc_spans=bool(np.max(np.abs(resid[:, _STEADY_DOFS])) <= RESIDUAL_NEGLIGIBLE))
    out["alloc_A"][:n] = A[:, _STEADY_DOFS]
    out["alloc_resid"][:] = resid[:, _STEADY_DOFS]
    out["alloc_Qt"][:, :r] = Q[_STEADY_DOFS, :]
    out["alloc_Br"][:r, :n] = B_r
    out["thr_lower"][:n], out["thr_upper"][:n] = lower, upper
    B = v.allocation_matrix
    for row, dof in enumerate(_STEADY_DOFS):  # each force alone, whatever the others need
        ends = np.stack([B[dof] * lower, B[dof] * upper])
        out["alloc_reach"][row] = ends.min(axis=0).sum(), ends.max(axis=0).sum()
    out["thr_w"][:n], out["thr_alpha"][:n] = w, v.thruster_alphas
    for i, t in enumerate(v.thrusters):
        if t.power_table is not None:
            k = len(t.power_table[0])
            out["thr_npts"][i] = k
            out["thr_T"][i, :k], out["thr_P"][i, :k] = t.power_table
    return out


#: Largest entry of ``(I - Q Q')`` on surge, heave and pitch for which the attainability check
#: of :func:`_layout_thrusts` is skipped: its residual is then at most this times
#: ``|surge| + |heave| + |pitch|``, below the check's ``1e-9 (1 + |surge| + |heave| + |pitch|)``
#: for any force, so the check could not refuse one (a layout that spans those three, such as
#: the BlueROV2 Heavy's, whose entries are rounding, 7e-16).
RESIDUAL_NEGLIGIBLE = 1e-10
#: Relative rounding allowance of a closed-form steady thrust at its bound (a thrust beyond
#: its bound by at most ``BOUND_SLACK (1 + |T_min| + |T_max|)`` is that bound). The top surge
#: speed puts thrusters exactly at their bound, where rounding (about 1e-10 N) would otherwise
#: send every search's last grid point to the bounded allocation, at its iteration limit.
BOUND_SLACK = 1e-9


@njit(cache=True)
def _layout_thrusts(sp, surge, heave, pitch):
    """Minimum-power steady thrusts of a layout (:mod:`auvpf.allocation`) for the generalised
    force ``[surge, 0, heave, 0, pitch, 0]`` (N, N m) into ``sp.alloc_T``; whether it is
    attainable within the bounds. Closed form when no bound is active (within
    :data:`BOUND_SLACK`), else the bounded QP.
    Without pitch authority the pitch moment is left to the restoring moment (not priced)."""
    if sp.pitch_free:
        pitch = 0.0
    n = sp.n_thr
    T = sp.alloc_T
    A = sp.alloc_A
    if not sp.alloc_spans:  # (with alloc_spans no force could fail this: RESIDUAL_NEGLIGIBLE)
        scale = 1.0 + abs(surge) + abs(heave) + abs(pitch)
        for k in range(6):
            res = sp.alloc_resid[k, 0] * surge + sp.alloc_resid[k, 1] * heave \
                + sp.alloc_resid[k, 2] * pitch
            if abs(res) > 1e-9 * scale:
                return False
    inside = True
    for i in range(n):
        t = A[i, 0] * surge + A[i, 1] * heave + A[i, 2] * pitch
        lo, hi = sp.thr_lower[i], sp.thr_upper[i]
        slack = BOUND_SLACK * (1.0 + abs(lo) + abs(hi))
        if t < lo:
            if t < lo - slack:
                inside = False
            t = lo
        elif t > hi:
            if t > hi + slack:
                inside = False
            t = hi
        T[i] = t
    if inside:
        return True
    # beyond what the thrusters reach in surge, heave or pitch alone: unattainable (the
    # bounded allocation would take its whole iteration limit to say so)
    reach = sp.alloc_reach
    for k, force in enumerate((surge, heave, pitch)):
        slack = BOUND_SLACK * (1.0 + abs(reach[k, 0]) + abs(reach[k, 1]))
        if force < reach[k, 0] - slack or force > reach[k, 1] + slack:
            return False
    r = sp.alloc_r
    tau = sp.alloc_tau
    lam = sp.alloc_lam
    for k in range(r):
        tau[k] = sp.alloc_Qt[0, k] * surge + sp.alloc_Qt[1, k] * heave \
            + sp.alloc_Qt[2, k] * pitch
        lam[k] = 0.0
    status, _ = allocate_into(sp.alloc_Br[:r, :n], tau[:r], sp.thr_w[:n], sp.thr_lower[:n],
                              sp.thr_upper[:n], lam[:r], T[:n])
    return status == 1


@njit(cache=True)
def _layout_power(sp):
    """Eq. 7 for the thrusts in ``sp.alloc_T``: the sum of each thruster's power (W), the two
    branches of :func:`auvpf.vehicle.thrust_power` written out (the same calls, so the same
    numbers). Through ``thrust_power`` the table's arrays, views of this record, went through
    one more call level whose reference counts the compiler did not remove: some 2,500 atomic
    increments and decrements per BlueROV2 Heavy control step, 11-12 us of its stage 1
    (``docs/performance.md``). Each table's lookup starts from the segment of its last one
    (``sp.thr_seg``, :func:`auvpf.vehicle.table_power_at`), where the next point of a search
    usually still is."""
    total = 0.0
    for i in range(sp.n_thr):
        k = sp.thr_npts[i]
        if k == 0:
            total += quadratic_power(sp.thr_alpha[i], sp.alloc_T[i])
        else:  # from the segment of the last point priced (the same number, fewer steps)
            power, j = table_power_at(sp.alloc_T[i], k, sp.thr_T[i], sp.thr_P[i],
                                      sp.thr_seg[i])
            sp.thr_seg[i] = j
            total += power
    return total


@njit(cache=True)
def _layout_steady(sp, u_r, w_r, sth, cth):
    """``(feasible, P^t)`` of a layout's steady state: the generalised force of eq. 5 (as
    :func:`_steady_state_thrusts_sc`), the minimum-power allocation, eq. 7."""
    p = sp
    surge = p.X_u * u_r + p.W_minus_B * sth
    heave = p.Z_w * w_r - p.W_minus_B * cth
    pitch = p.restoring_z * sth + p.restoring_x * cth + p.m11_minus_m33 * u_r * w_r
    if not _layout_thrusts(sp, surge, heave, pitch):
        return False, math.inf
    return True, _layout_power(sp)


def steady_state_allocation(v: Vehicle, u_r: float, w_r: float, theta: float
                            ) -> tuple[np.ndarray, bool]:
    """Steady thrusts of any layout (N, one per thruster) and whether they are within the
    bounds: eq. 5's generalised force, then the minimum-power allocation. Eq. 2's layout: the
    thrusts of :func:`steady_state_thrusts` (within ``+-T_max``)."""
    if v.is_legacy_layout:
        t = np.array(steady_state_thrusts(v, float(u_r), float(w_r), float(theta)))
        return t, bool(np.all(np.abs(t) <= v.T_max))
    params = steady_state_params(v)
    ok, _ = _layout_steady(params[0], float(u_r), float(w_r), math.sin(theta), math.cos(theta))
    return params[0]["alloc_T"][:v.n_thrusters].copy(), bool(ok)


@njit(cache=True)
def _steady_state_thrusts(sp, u_r, w_r, theta):
    return _steady_state_thrusts_sc(sp, u_r, w_r, math.sin(theta), math.cos(theta))


@njit(cache=True)
def _steady_state_thrusts_sc(sp, u_r, w_r, sth, cth):
    """:func:`_steady_state_thrusts` from ``sin(theta), cos(theta)`` (a search at one pitch
    computes them once)."""
    p = sp
    surge = p.X_u * u_r + p.W_minus_B * sth
    heave = p.Z_w * w_r - p.W_minus_B * cth
    pitch = p.restoring_z * sth + p.restoring_x * cth + p.m11_minus_m33 * u_r * w_r
    t12 = 0.5 * surge
    return t12, t12, 0.5 * heave + pitch / (2.0 * p.l_1), 0.5 * heave - pitch / (2.0 * p.l_1)


def steady_state_thrusts(v: Vehicle, u_r, w_r, theta):
    """Eqs. (5)-(6), steady-state thrusts ``T_a^1 .. T_a^4`` (N), consistent with the plant.

    ``T1 = T2 = (X_u u_r + (W - B) sin(theta)) / 2``;
    ``T3,4 = (Z_w w_r - (W - B) cos(theta)) / 2 +- M_y / (2 l_1)`` with
    ``M_y = (z_g W - z_b B) sin(theta) + (x_g W - x_b B) cos(theta) + (m11 - m33) u_r w_r``.

    Arguments broadcast (scalars or arrays, m/s and rad).
    """
    return _broadcast(_steady_state_thrusts, steady_state_params(v), u_r, w_r, theta)


@njit(cache=True)
def _steady_state_power(sp, u_r, w_r, theta):
    if sp.n_thr > 0:
        return _layout_steady(sp, u_r, w_r, math.sin(theta), math.cos(theta))[1]
    t1, t2, t3, t4 = _steady_state_thrusts(sp, u_r, w_r, theta)
    return _total_power(sp, t1, t2, t3, t4)


@njit(cache=True)
def _total_power(sp, t1, t2, t3, t4):
    """Eq. (7) from thrusts: ``P^t = alpha (T1^2 + T2^2 + T3^2 + T4^2)`` (W), eq. 2's layout.

    The sum of :func:`auvpf.vehicle.quadratic_power` over the four thrusters with the common
    ``alpha`` factored out (that rounding is Table I's; ``tests/test_one_home.py`` checks the
    two agree)."""
    return sp.alpha * (t1 * t1 + t2 * t2 + t3 * t3 + t4 * t4)


@njit(cache=True)
def _within_limits(sp, t1, t2, t3, t4):
    """Every steady thrust within ``+-T_max`` (``T1 = T2`` in steady state)."""
    t_max = sp.T_max
    return abs(t1) <= t_max and abs(t2) <= t_max and abs(t3) <= t_max and abs(t4) <= t_max


def steady_state_power(v: Vehicle, u_r, w_r, theta):
    """Eq. (7), ``P^t = sum_i h_p(T_a^i)`` (W) at the steady-state thrusts of eq. (6)."""
    return _broadcast(_steady_state_power, steady_state_params(v), u_r, w_r, theta)


@njit(cache=True)
def current_geometry(position, target, current_ned):
    """``d_xy, d_z, U_c, psi_cd`` of eqs. 8-9 (m, m, m/s, rad): the horizontal and vertical
    distance from ``position`` to ``target``, the current's speed and its direction against the
    course to the target."""
    dx, dy = target[0] - position[0], target[1] - position[1]
    psi_d = math.atan2(dy, dx)
    current_speed = math.hypot(current_ned[0], current_ned[1])
    psi_c = math.atan2(current_ned[1], current_ned[0])
    return math.hypot(dx, dy), target[2] - position[2], current_speed, psi_c - psi_d


@njit(cache=True)
def _speed_towards_waypoint(v_uw, current_speed, psi_cd):
    return _speed_towards_waypoint_ap(v_uw, current_speed * math.cos(psi_cd),
                                      current_speed * math.sin(psi_cd))


@njit(cache=True)
def _speed_towards_waypoint_ap(v_uw, v_a, v_p):
    """Eq. 8 from the current's components ``V_c^a, V_c^p`` (m/s; one search computes them
    once)."""
    radicand = v_uw * v_uw - v_p * v_p
    if radicand < 0.0:
        return math.nan
    return math.sqrt(radicand) + v_a


def speed_towards_waypoint(v_uw, current_speed: float, psi_cd: float):
    """Eq. (8), ``U_h = sqrt(V_uw^2 - (V_c^p)^2) + V_c^a`` (m/s).

    ``V_c^a = U_c cos(psi_cd)`` and ``V_c^p = U_c sin(psi_cd)`` are the current's components
    along and across the line to the waypoint. Returns NaN where eq. 8 is undefined
    (``V_uw < |V_c^p|``).
    """
    return _broadcast(_speed_towards_waypoint, None, v_uw, current_speed, psi_cd)


@njit(cache=True)
def _energy(sp, power, u_h, d_xy):
    """Eq. (8b) with the hotel load: ``E = (P^t + P_hotel) d_xy / U_h`` (J)."""
    return (power + sp.hotel_load) * d_xy / u_h


@njit(cache=True)
def _energy_estimate(sp, u_r, w_r, theta, current_speed, psi_cd, d_xy):
    v_uw = math.cos(theta) * u_r + math.sin(theta) * w_r
    u_h = _speed_towards_waypoint(v_uw, current_speed, psi_cd)
    if math.isnan(u_h):
        return math.nan
    if u_h <= 0.0:
        return math.inf
    return _energy(sp, _steady_state_power(sp, u_r, w_r, theta), u_h, d_xy)


def energy_estimate(v: Vehicle, u_r, w_r, theta, current_speed: float, psi_cd: float,
                    d_xy: float):
    """Eq. (8b), ``E = (P^t + P_hotel) d_xy / U_h`` (J), ``V_uw = cos(theta) u_r + sin(theta) w_r``.

    ``P_hotel`` is the vehicle's hotel load (:attr:`Vehicle.hotel_load_W`; 0 in the paper,
    which counts propulsion only). NaN where eq. 8 is undefined, ``inf`` where ``U_h <= 0``
    (the waypoint is never reached).
    """
    return _broadcast(_energy_estimate, steady_state_params(v), u_r, w_r, theta, current_speed,
                      psi_cd, d_xy)


def _broadcast(kernel, params, *args):
    """Call a scalar kernel on scalars, or element-wise on broadcast arrays."""
    head = () if params is None else (params[0],)
    if all(np.ndim(a) == 0 for a in args):
        return kernel(*head, *(float(a) for a in args))
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in args))
    out = [kernel(*head, *vals) for vals in zip(*(a.ravel() for a in arrays), strict=True)]
    shape = arrays[0].shape
    if isinstance(out[0], tuple):
        return tuple(np.array(col).reshape(shape) for col in zip(*out, strict=True))
    return np.array(out).reshape(shape)


# ---------------------------------------------------------------------- eq. 9
class SteadySetpoints(NamedTuple):
    """Result of the setpoint optimisation (eq. 9 or eq. 13).

    Attributes
    ----------
    u_r, w_r : float
        Relative surge and heave velocity setpoints (m/s).
    theta : float
        Pitch setpoint (rad).
    v_uw : float
        Relative speed along the heading in the horizontal plane (m/s).
    u_h : float
        Predicted speed towards the waypoint, eq. 8 (m/s).
    energy : float
        Estimated energy to the waypoint, eq. 8b (J).
    feasible : bool
        ``False`` when the constraints could not all be met and a best-effort setpoint was
        returned instead (``slope_scale < 1`` says 9b was relaxed).
    slope_scale : float
        Factor applied to the slope ``d_z / d_xy`` of 9b (1 when 9b holds).
    """

    u_r: float
    w_r: float
    theta: float
    v_uw: float
    u_h: float
    energy: float
    feasible: bool = True
    slope_scale: float = 1.0


@njit(cache=True)
def _speed_domain(current_speed, psi_cd):
    """Lower end of the open interval of ``V_uw`` (m/s) where eq. 8 is defined and 9c holds."""
    v_a = current_speed * math.cos(psi_cd)
    v_p = abs(current_speed * math.sin(psi_cd))
    return v_p if v_a >= 0.0 else current_speed


def speed_limit(v: Vehicle) -> float:
    """Upper end of the setpoint search in ``V_uw`` (m/s).

    With every steady thrust within ``T_max``, ``|X_u u_r| <= 2 T_max + |W - B|`` and
    ``|Z_w w_r| <= 2 T_max + |W - B|``, so ``V_uw <= |(u_r, w_r)|`` is at most
    ``(2 T_max + |W - B|) sqrt(1 / X_u^2 + 1 / Z_w^2)``.
    """
    return (2.0 * v.T_max + abs(v.W - v.B)) * math.sqrt(1.0 / v.X_u ** 2 + 1.0 / v.Z_w ** 2)


@njit(cache=True)
def _eq9_objective(sp, v_uw, theta, slope, current_speed, psi_cd):
    """``(E / d_xy, u_r, w_r, U_h)`` (eq. 8b per metre) at ``(V_uw, theta)`` under 9b; cost
    ``inf`` if infeasible.

    Feasible: eq. 8 defined, ``U_h > 0`` (9c), every steady thrust within ``+-T_max``, and
    ``u_r`` below the directional-stability bound (:data:`STABLE_SPEED_FRACTION`).
    """
    return _eq9_objective_ap(sp, v_uw, theta, slope, current_speed * math.cos(psi_cd),
                             current_speed * math.sin(psi_cd))


@njit(cache=True)
def _eq9_objective_ap(sp, v_uw, theta, slope, v_a, v_p):
    """:func:`_eq9_objective` from the current's components ``V_c^a, V_c^p`` (m/s), computed
    once per search; ``sin(theta), cos(theta)`` once per point (the same numbers)."""
    return _eq9_objective_sc(sp, v_uw, math.sin(theta), math.cos(theta), slope, v_a, v_p)


@njit(cache=True)
def _eq9_objective_sc(sp, v_uw, sth, cth, slope, v_a, v_p):
    """:func:`_eq9_objective_ap` from ``sin(theta), cos(theta)``: the compass search of
    :func:`_pattern_search` tries eight points on three pitches per iteration, and takes each
    pitch's sine and cosine once (the same numbers)."""
    u_h = _speed_towards_waypoint_ap(v_uw, v_a, v_p)
    if not (u_h > 1e-6):  # also catches NaN
        return math.inf, 0.0, 0.0, u_h
    z_dot = slope * u_h
    u_r = cth * v_uw - sth * z_dot
    w_r = sth * v_uw + cth * z_dot
    if sp.n_thr > 0:
        ok, power = _layout_steady(sp, u_r, w_r, sth, cth)
        if not ok or u_r > sp.u_stable:
            return math.inf, u_r, w_r, u_h
        return _energy(sp, power, u_h, 1.0), u_r, w_r, u_h
    t1, t2, t3, t4 = _steady_state_thrusts_sc(sp, u_r, w_r, sth, cth)
    if not _within_limits(sp, t1, t2, t3, t4) or u_r > sp.u_stable:
        return math.inf, u_r, w_r, u_h
    return _energy(sp, _total_power(sp, t1, t2, t3, t4), u_h, 1.0), u_r, w_r, u_h


@njit(cache=True)
def _pattern_search(sp, slope, current_speed, psi_cd, v_lo, v_hi, theta_limit,
                    start_v, start_theta, grid_v, grid_theta, iterations):
    """Minimise :func:`_eq9_objective` over ``(v_lo, v_hi] x [-theta_limit, theta_limit]``.

    Without a start point: a coarse grid (denser at low speed, where the optimum of a slow
    AUV lies), then a local search. With a feasible start point (the previous control step's
    optimum): the local search only, so the setpoint follows one local optimum continuously
    instead of jumping between two near-equal ones. The local search (compass search) evaluates
    the 8 neighbours of the best point; it moves to the best one, or halves its spacing when
    none is better, down to 1e-5 (m/s, rad; finer next to v_lo). Iterates are clipped to the
    domain. Returns ``(V, theta, cost)``; ``cost = inf`` if no feasible point was found.
    (All arguments are positional: numba dispatches calls with omitted defaults through its
    slow path.)
    """
    v_a, v_p = current_speed * math.cos(psi_cd), current_speed * math.sin(psi_cd)
    best_v, best_th, best_c = v_hi, 0.0, math.inf
    if math.isfinite(start_v) and math.isfinite(start_theta):
        best_v = min(max(start_v, v_lo + 1e-9), v_hi)
        best_th = min(max(start_theta, -theta_limit), theta_limit)
        best_c = _eq9_objective_ap(sp, best_v, best_th, slope, v_a, v_p)[0]
        dv, dth = 0.002, 0.004
    if not math.isfinite(best_c):
        best_i = 0
        # speeds: 4 just above v_lo (where eq. 8's U_h is smallest, and where a steep 9b
        # leaves only a thin feasible sliver in a strong current), then a grid in s^2
        for i in range(-4, grid_v):
            if i < 0:
                vv = v_lo + (v_hi - v_lo) * 10.0 ** (i - 2)
            else:
                s = (i + 1.0) / grid_v
                vv = v_lo + (v_hi - v_lo) * s * s
            for j in range(grid_theta):
                th = -theta_limit + 2.0 * theta_limit * j / (grid_theta - 1.0)
                c = _eq9_objective_ap(sp, vv, th, slope, v_a, v_p)[0]
                if c < best_c:
                    best_v, best_th, best_c, best_i = vv, th, c, i
        if not math.isfinite(best_c):
            return best_v, best_th, best_c
        if best_i < 0:
            dv = max(0.5 * (best_v - v_lo), 1e-9)
        else:
            s_hi = (min(best_i + 1, grid_v - 1) + 1.0) / grid_v
            s_lo = (max(best_i - 1, 0) + 1.0) / grid_v
            dv = max(0.25 * (v_hi - v_lo) * (s_hi * s_hi - s_lo * s_lo), 1e-4)
        dth = theta_limit / (grid_theta - 1.0)
    for _ in range(iterations):
        cv, ct = best_v, best_th
        moved = False
        # the neighbours' three pitches (as the loop below computes them) and their sines and
        # cosines, once per iteration
        th_0 = min(max(ct + -1 * dth, -theta_limit), theta_limit)
        th_1 = min(max(ct + 0 * dth, -theta_limit), theta_limit)
        th_2 = min(max(ct + 1 * dth, -theta_limit), theta_limit)
        s_0, s_1, s_2 = math.sin(th_0), math.sin(th_1), math.sin(th_2)
        c_0, c_1, c_2 = math.cos(th_0), math.cos(th_1), math.cos(th_2)
        for a in range(-1, 2):
            vv = min(max(cv + a * dv, v_lo + 1e-9), v_hi)
            for b in range(-1, 2):
                if a == 0 and b == 0:
                    continue
                if b < 0:
                    th, sth, cth = th_0, s_0, c_0
                elif b == 0:
                    th, sth, cth = th_1, s_1, c_1
                else:
                    th, sth, cth = th_2, s_2, c_2
                c = _eq9_objective_sc(sp, vv, sth, cth, slope, v_a, v_p)[0]
                if c < best_c:
                    best_v, best_th, best_c = vv, th, c
                    moved = True
        if not moved:
            dv *= 0.5
            dth *= 0.5
            if dv < min(1e-5, 0.1 * (best_v - v_lo) + 1e-12) and dth < 1e-5:
                break
    return best_v, best_th, best_c


def optimal_setpoints(v: Vehicle, d_xy: float, d_z: float, current_speed: float,
                      psi_cd: float, pitch_limit: float = PITCH_LIMIT,
                      initial_guess: tuple[float, float] | None = None) -> SteadySetpoints:
    """Eq. (9): ``u_r,s, w_r,s, theta_s = argmin E(u_r, w_r, theta, U_c, psi_cd)``.

    Subject to 9b (equal arrival times in the horizontal and vertical plane), 9c (``U_h > 0``)
    and the thruster limits on the steady-state thrusts of eq. 6.

    Parameters
    ----------
    v : Vehicle
    d_xy : float
        Horizontal distance to the target waypoint (m).
    d_z : float
        Depth to go, ``WP^z - z`` (m, positive = descend).
    current_speed : float
        Horizontal current magnitude ``U_c`` (m/s).
    psi_cd : float
        ``psi_c - psi_d``: current direction relative to the line to the waypoint (rad).
    pitch_limit : float
        Search range ``|theta| <= pitch_limit`` (rad), default 20 deg. The paper gives none.
        With the plant's model the steady-state energy has a second, spurious family of minima
        at steep pitch for speeds above ~0.35 m/s: the heave damping is lower than the surge
        damping (``Z_w < X_u``) and the Munk moment ``(m11 - m33) u_r w_r`` cancels the
        restoring moment, so a fast vehicle "flies" at 60 deg, and the optimum jumps between
        +theta and -theta. A camera AUV is not flown like that; the bound keeps the setpoints
        in the regime the steady-state model was derived for.
    initial_guess : (float, float) or None
        ``(V_uw, theta)`` of the previous control step: search locally from there (see
        :func:`_pattern_search`); ``None`` searches the whole domain.

    Returns
    -------
    SteadySetpoints
        If 9b cannot be met within the thruster limits, the slope ``d_z / d_xy`` is halved
        until it can (``feasible=False``, ``slope_scale < 1``). If the current leaves no
        feasible speed at all, the best-effort setpoint is full surge with zero heave and
        pitch (``feasible=False``).
    """
    guess = (math.nan, math.nan) if initial_guess is None else initial_guess
    return _optimal_setpoints(
        steady_state_params(v), float(d_xy), float(d_z), float(current_speed), float(psi_cd),
        float(pitch_limit), float(guess[0]), float(guess[1]))


@njit(cache=True)
def _optimal_setpoints(params, d_xy, d_z, current_speed, psi_cd, pitch_limit, guess_v,
                       guess_theta):
    """Compiled body of :func:`optimal_setpoints` (``params``: the one-element record)."""
    sp = params[0]
    if sp.n_thr > 0 and sp.pitch_free:
        pitch_limit = 0.0  # no pitch authority: the vehicle is flown level
    v_hi = sp.v_max
    d_xy_eff = max(d_xy, MIN_HORIZONTAL_DISTANCE)
    v_lo = _speed_domain(current_speed, psi_cd)
    scale = 1.0
    for _ in range(12):
        slope = scale * d_z / d_xy_eff
        bc = math.inf
        if v_hi > v_lo:
            gv = guess_v if scale == 1.0 else math.nan
            gt = guess_theta if scale == 1.0 else math.nan
            bv, bth, bc = _pattern_search(sp, slope, current_speed, psi_cd, v_lo, v_hi,
                                          pitch_limit, gv, gt, SEARCH_GRID_SPEED,
                                          SEARCH_GRID_PITCH, SEARCH_ITERATIONS)
        if math.isfinite(bc):
            _, u_r, w_r, u_h = _eq9_objective(sp, bv, bth, slope, current_speed, psi_cd)
            return SteadySetpoints(u_r, w_r, bth, bv, u_h, bc * d_xy, scale == 1.0, scale)
        scale *= 0.5
    return _best_effort(sp, current_speed, psi_cd)


@njit(cache=True)
def _best_effort(sp, current_speed, psi_cd):
    """Full surge, no heave, level: a :class:`SteadySetpoints` flagged infeasible."""
    u_max = sp.u_max
    u_h = _speed_towards_waypoint(u_max, current_speed, psi_cd)
    if math.isnan(u_h):
        u_h = -math.inf
    return SteadySetpoints(u_max, 0.0, 0.0, u_max, u_h, math.inf, False, 0.0)


@njit(cache=True)
def _eq13_objective(sp, u_r, w_r, theta, current_speed, psi_cd):
    """``E / d_xy`` (J/m) of eq. 13 at ``u_r``; ``inf`` if infeasible (thrust limits, 9c).

    The benchmark is left as the paper has it: no directional-stability bound (it would
    change two Table I cells, where LOS flies faster than 0.52 m/s against the current).
    """
    return _eq13_objective_sc(sp, u_r, w_r, math.sin(theta), math.cos(theta),
                              current_speed * math.cos(psi_cd), current_speed * math.sin(psi_cd))


@njit(cache=True)
def _eq13_objective_sc(sp, u_r, w_r, sth, cth, v_a, v_p):
    """:func:`_eq13_objective` from ``sin(theta), cos(theta)`` and the current's components
    ``V_c^a, V_c^p``, which are the same at every point of one search (computed once there;
    otherwise the operations of :func:`_energy_estimate`, in its order)."""
    if sp.n_thr > 0:
        ok, power = _layout_steady(sp, u_r, w_r, sth, cth)
        if not ok:
            return math.inf
        v_uw = cth * u_r + sth * w_r
        u_h = _speed_towards_waypoint_ap(v_uw, v_a, v_p)
        if not u_h > 0.0:
            return math.inf
        e = _energy(sp, power, u_h, 1.0)
        return math.inf if math.isnan(e) else e
    t1, t2, t3, t4 = _steady_state_thrusts_sc(sp, u_r, w_r, sth, cth)
    if not _within_limits(sp, t1, t2, t3, t4):
        return math.inf
    v_uw = cth * u_r + sth * w_r
    u_h = _speed_towards_waypoint_ap(v_uw, v_a, v_p)
    if math.isnan(u_h):
        return math.inf
    if u_h <= 0.0:
        return math.inf
    e = _energy(sp, _total_power(sp, t1, t2, t3, t4), u_h, 1.0)
    return math.inf if math.isnan(e) else e


@njit(cache=True)
def _surge_search(sp, w_r, theta, current_speed, psi_cd, u_hi, grid, iterations):
    """Grid over ``(0, u_hi]``, then golden-section search in the best point's bracket."""
    sth, cth = math.sin(theta), math.cos(theta)
    v_a, v_p = current_speed * math.cos(psi_cd), current_speed * math.sin(psi_cd)
    best_u, best_c, best_k = u_hi, math.inf, 0
    for k in range(grid):
        u = u_hi * (k + 1.0) / grid
        c = _eq13_objective_sc(sp, u, w_r, sth, cth, v_a, v_p)
        if c < best_c:
            best_u, best_c, best_k = u, c, k
    if not math.isfinite(best_c):
        return best_u, best_c
    lo = u_hi * max(best_k, 1e-6) / grid
    hi = u_hi * (min(best_k + 1, grid - 1) + 1.0) / grid
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    ca = _eq13_objective_sc(sp, a, w_r, sth, cth, v_a, v_p)
    cb = _eq13_objective_sc(sp, b, w_r, sth, cth, v_a, v_p)
    for _ in range(iterations):
        if ca < cb:
            hi, b, cb = b, a, ca
            a = hi - g * (hi - lo)
            ca = _eq13_objective_sc(sp, a, w_r, sth, cth, v_a, v_p)
        else:
            lo, a, ca = a, b, cb
            b = lo + g * (hi - lo)
            cb = _eq13_objective_sc(sp, b, w_r, sth, cth, v_a, v_p)
    if ca < best_c:
        best_u, best_c = a, ca
    if cb < best_c:
        best_u, best_c = b, cb
    return best_u, best_c


def optimal_surge_setpoint(v: Vehicle, w_r: float, theta: float, d_xy: float,
                           current_speed: float, psi_cd: float) -> SteadySetpoints:
    """Eq. (13), benchmark: ``u_r,s = argmin_{u_r} E(u_r, w_r,s, theta_s, U_c, psi_cd)``, U_h > 0.

    ``w_r`` and ``theta`` are the benchmark's given setpoints (0 and the LOS pitch of eq. 12).
    The search (:func:`_surge_search`) is a grid over the feasible surge range ``(0, 2 T_max /
    X_u]`` followed by golden-section refinement inside the bracket of the best grid point;
    steady thrusts must be within ``+-T_max``.
    """
    return _optimal_surge_setpoint(
        steady_state_params(v), float(w_r), float(theta), float(d_xy), float(current_speed),
        float(psi_cd))


@njit(cache=True)
def _optimal_surge_setpoint(params, w_r, theta, d_xy, current_speed, psi_cd):
    """Compiled body of :func:`optimal_surge_setpoint` (``params``: the one-element record)."""
    sp = params[0]
    u_hi = sp.u_max
    u_best, c_best = _surge_search(sp, w_r, theta, current_speed, psi_cd, u_hi,
                                   SURGE_SEARCH_GRID, SURGE_SEARCH_ITERATIONS)
    if not math.isfinite(c_best):
        return _best_effort(sp, current_speed, psi_cd)
    v_uw = math.cos(theta) * u_best + math.sin(theta) * w_r
    u_h = _speed_towards_waypoint(v_uw, current_speed, psi_cd)
    return SteadySetpoints(u_best, w_r, theta, v_uw, u_h, c_best * d_xy, True, 1.0)
