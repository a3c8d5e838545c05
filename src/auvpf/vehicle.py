"""6-DOF AUV model under a constant irrotational current (eqs. 1-3).

Conventions follow Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control* (2021):
NED earth frame {e}, body frame {b} with x forward, y starboard, z down;
``eta = [x, y, z, phi, theta, psi]`` (m, rad) and relative velocities
``nu_r = [u_r, v_r, w_r, p, q, r]`` (m/s, rad/s) in {b}. Added-mass derivatives are negative
(``m - X_udot``); damping coefficients are positive magnitudes (force ``-X_u * u_r``).

Thrust sign convention (eq. 2): positive horizontal thrust pushes along +x_b, positive vertical
thrust along +z_b (down). The pitch moment is ``tau_5 = l_1 (T3 - T4)`` as printed in the paper.
With positive thrust pointing down, ``r x F`` gives that moment when T3 acts at ``x = -l_1`` and
T4 at ``x = +l_1``; the paper calls T3 "fore". The relabelling changes no energy figure
(``tests/test_vehicle.py`` checks the allocation against ``r x F`` with this geometry).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from functools import cached_property
from importlib import resources
from pathlib import Path

import numpy as np
from numba import njit

from .allocation import allocate, pseudo_inverse, reduced_allocation
from .fossen import Rzyx, Smtrx, Tzyx, gvect, rk4, sat
from .inputs import (
    MAX_NAME_LENGTH,
    MAX_VEHICLE_FILE_BYTES,
    InputError,
    as_finite_float,
    check_known_keys,
    check_name,
    describe,
    load_yaml_text,
    printable,
    read_input_text,
)
from .records import record

#: Parameters that must be strictly positive.
POSITIVE_PARAMETERS = frozenset(
    {"m", "W", "B", "I_x", "I_y", "I_z", "X_u", "Y_v", "Z_w", "K_p", "M_q", "N_r",
     "l_1", "l_2", "T_max", "alpha"})
#: Added-mass derivatives: must be <= 0 (they enter as m - X_udot).
ADDED_MASS_PARAMETERS = frozenset({"X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot", "N_rdot"})
#: Positions in {b} (m): centres of gravity and buoyancy, thruster arms.
BODY_POSITION_PARAMETERS = frozenset({"x_g", "y_g", "z_g", "x_b", "y_b", "z_b", "l_1", "l_2"})
#: Largest distance (m) of a body position from the body origin.
MAX_BODY_OFFSET_M = 10.0
#: Plausible range (s) of each degree of freedom's time constant, total mass or inertia over
#: linear damping (``(m - X_udot) / X_u`` ... ``(I_z - N_rdot) / N_r``). DROP-Sphere's lie
#: between 0.022 s (roll) and 4.0 s (sway): 22 times above the floor, 2,500 times below the
#: ceiling. Below 1 ms a mode is far too stiff for the plant's RK4 sub-step (a run of any
#: length diverges or needs millions of sub-steps); above 10^4 s the vehicle does not respond
#: within a run (and a mass matrix of 10^30 kg m^2 is numerically meaningless).
TIME_CONSTANT_RANGE_S = (1e-3, 1e4)
#: Plausible range (m/s) of the top steady speeds in surge, ``2 T_max / X_u``
#: (:attr:`Vehicle.max_surge_speed`), and in heave, ``2 T_max / Z_w`` (both thrusters of the
#: pair at ``T_max``). DROP-Sphere: 1.05 m/s for both. Below 1 cm/s no mission ends within
#: the time limits; above 20 m/s no AUV moves, and the speed searches of the setpoint stage
#: would scan a meaningless range (``X_u = 1e-300`` made their limit infinite).
TOP_SPEED_RANGE_MPS = (0.01, 20.0)
#: Gravitational acceleration (m/s^2) relating mass and weight, ``W = m g``: DROP-Sphere's lab
#: code writes ``W = m * 9.8`` (docs/vehicle_parameters.md).
GRAVITY_MPS2 = 9.8
#: Largest relative difference between a file's ``W`` and ``m g``: local gravity on Earth lies
#: between 9.78 and 9.83 m/s^2, so a weight worked out with 9.81 or 9.80665 is accepted.
WEIGHT_TOLERANCE = 0.01
#: Words for a parameter that are far from its symbol, for the "did you mean" of an unknown key.
KEY_HINTS = {"mass": "m", "weight": "W", "buoyancy": "B", "hotel_load": "hotel_load_W",
             "hotel": "hotel_load_W", "thrust_max": "T_max", "max_thrust": "T_max"}
#: Appended to the defaults' name for a vehicle changed without a name of its own.
MODIFIED_SUFFIX = " (modified)"
#: The quantities of the parameters: a name for the messages, the SI unit (what the vehicle
#: holds) and the units a ``{value, unit}`` entry may give, with their factor to SI. Spelling:
#: ``*`` or ``·`` may separate the factors and ``²`` stands for ``^2``.
QUANTITIES = {
    "mass": ("kg", {"kg": 1.0, "g": 1e-3, "lb": 0.45359237}),
    "force": ("N", {"N": 1.0, "kN": 1e3, "mN": 1e-3}),
    "length": ("m", {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "km": 1e3, "ft": 0.3048,
                     "in": 0.0254}),
    "moment of inertia": ("kg m^2", {"kg m^2": 1.0, "g cm^2": 1e-7}),
    "linear damping": ("N s/m", {"N s/m": 1.0, "kg/s": 1.0}),
    "rotational damping": ("N m s/rad", {"N m s/rad": 1.0, "N m s": 1.0}),
    "power per squared thrust": ("W/N^2", {"W/N^2": 1.0}),
    "power": ("W", {"W": 1.0, "mW": 1e-3, "kW": 1e3}),
}
#: The quantity of each parameter (a key of :data:`QUANTITIES`).
PARAMETER_QUANTITIES = {
    "m": "mass", "W": "force", "B": "force",
    "I_x": "moment of inertia", "I_y": "moment of inertia", "I_z": "moment of inertia",
    "x_g": "length", "y_g": "length", "z_g": "length", "x_b": "length", "y_b": "length",
    "z_b": "length", "X_udot": "mass", "Y_vdot": "mass", "Z_wdot": "mass",
    "K_pdot": "moment of inertia", "M_qdot": "moment of inertia", "N_rdot": "moment of inertia",
    "X_u": "linear damping", "Y_v": "linear damping", "Z_w": "linear damping",
    "K_p": "rotational damping", "M_q": "rotational damping", "N_r": "rotational damping",
    "l_1": "length", "l_2": "length", "T_max": "force", "alpha": "power per squared thrust",
    "hotel_load_W": "power"}
#: Each degree of freedom: its name and the symbols of its mass (or inertia), added mass and
#: linear damping.
_DOF_TIME_CONSTANTS = (
    ("surge", "m", "X_udot", "X_u"), ("sway", "m", "Y_vdot", "Y_v"),
    ("heave", "m", "Z_wdot", "Z_w"), ("roll", "I_x", "K_pdot", "K_p"),
    ("pitch", "I_y", "M_qdot", "M_q"), ("yaw", "I_z", "N_rdot", "N_r"))


# ---------------------------------------------------------------------- thruster layout
#: Most thrusters a layout may have, and most points of a thruster's power table.
MAX_THRUSTERS, MAX_POWER_POINTS = 16, 64
#: The keys of one ``thrusters:`` entry.
THRUSTER_KEYS = frozenset({"name", "position_m", "direction", "T_min_N", "T_max_N",
                           "alpha_W_per_N2", "power_table", "source"})
#: The legacy parameters of DROP-Sphere's four-thruster layout (eq. 2); a file gives either
#: these or a ``thrusters`` list.
LEGACY_LAYOUT_PARAMETERS = ("l_1", "l_2", "T_max", "alpha")
#: Names of the four thrusters of the legacy layout, in the order of eq. 2 (T1 .. T4).
LEGACY_THRUSTER_NAMES = ("port", "starboard", "vertical_aft", "vertical_fore")
#: The degrees of freedom path following needs (index in tau, name): a layout that cannot
#: push both ways in each, independently of the others, is refused.
REQUIRED_DOFS = ((0, "surge"), (5, "yaw"), (2, "heave"))
#: Names of the six degrees of freedom of tau.
DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")


# ---------------------------------------------------------------------- eq. 3, thruster power
# The one home of a thruster's power model: the compiled setpoint search
# (:func:`auvpf.setpoints._layout_power`), :meth:`Thruster.power`, :func:`thruster_power` and
# the metrics all evaluate it here. Eq. 2's closed forms with one ``alpha`` factored out,
# ``alpha (T1^2 + ... + T4^2)`` (the eq. 9 search's ``_total_power`` and
# :func:`auvpf.metrics.propulsion_energy`), are the same sum with the rounding of the
# published tables; ``tests/test_one_home.py`` checks that they agree with it.
@njit(cache=True)
def quadratic_power(alpha, thrust):
    """Eq. 3, ``h_p(T) = alpha T^2`` (W): ``alpha`` in W/N^2, ``thrust`` in N.

    Compiled; scalars or arrays (elementwise, ``(alpha T) T``), from Python or compiled code.
    """
    return alpha * thrust * thrust


@njit(cache=True)
def table_power(thrust, n_points, table_thrust, table_power_W):
    """A thruster's power (W) at ``thrust`` (N, a scalar) from its power table: linear
    interpolation between the first ``n_points`` points ``(table_thrust, table_power_W)``
    (thrust increasing, N and W), the end values held beyond the ends. Compiled.

    ``np.interp`` by hand, because the setpoint search calls it for every thruster at every
    point it tries: numba's ``np.interp`` on one thrust took 233 ns in a compiled loop, this
    26 ns (20-point table, 200,000 thrusts). It agrees with ``np.interp`` to rounding
    (``tests/test_one_home.py``).

    The segment is the first table point ``j >= 1`` with ``xs[j] >= thrust``, found by a
    binary search whose steps are selects, not branches (:func:`_table_segment`): the eight
    BlueROV2 Heavy thrusters' lookups at one point of the setpoint search went from about 320
    to 100 ns against the scan from ``j = 1`` it replaced, whose exit the processor mispredicts
    from one thruster to the next. The same segment, so the same number
    (``tests/test_hstep.py`` holds it to the scan)."""
    return table_power_at(thrust, n_points, table_thrust, table_power_W, NO_SEGMENT_HINT)[0]


#: ``hint`` of :func:`table_power_at` for no hint: a NumPy integer (numba compiles a kernel again
#: for each Python constant that compiled code passes it; tests/test_compile_once.py).
NO_SEGMENT_HINT = np.int64(0)


@njit(cache=True)
def table_power_at(thrust, n_points, table_thrust, table_power_W, hint):
    """:func:`table_power` and the segment it interpolated on (0 beyond the table's ends),
    trying the segment ``hint`` first: a search that prices one thruster at nearby thrusts
    (the setpoint search, :func:`auvpf.setpoints._layout_power`) passes the last one, and
    where the thrust is still on it the bisection is skipped. The segment is the same either
    way (the first ``j >= 1`` with ``xs[j] >= thrust``; the table's thrusts increase), so the
    power is too."""
    xs, ys = table_thrust, table_power_W
    k = n_points
    if thrust <= xs[0]:
        return ys[0], 0
    if thrust >= xs[k - 1]:
        return ys[k - 1], 0
    if 1 <= hint < k and xs[hint - 1] < thrust <= xs[hint]:
        j = hint
    else:
        j = _table_segment(thrust, k, xs)
    f = (thrust - xs[j - 1]) / (xs[j] - xs[j - 1])
    return ys[j - 1] + f * (ys[j] - ys[j - 1]), j


@njit(cache=True)
def _table_segment(thrust, n_points, table_thrust):
    """The first ``j >= 1`` with ``table_thrust[j] >= thrust`` for ``table_thrust[0] < thrust
    < table_thrust[n_points - 1]`` (thrust increasing), by bisection: ``xs[lo] < thrust`` and
    the answer in ``(lo, lo + n]`` at every step; 1 for a NaN thrust, as the scan from 1."""
    xs = table_thrust
    lo = 0
    n = n_points - 1
    while n > 1:
        half = n >> 1
        mid = lo + half
        lo = mid if xs[mid] < thrust else lo
        n -= half
    return lo + 1


@njit(cache=True)
def thrust_power(thrust, alpha, n_points, table_thrust, table_power_W):
    """Eq. 3 for one thruster (W) at ``thrust`` (N, a scalar): :func:`quadratic_power` with
    ``alpha`` (W/N^2) if ``n_points == 0``, else :func:`table_power` of its table. Compiled."""
    if n_points == 0:
        return quadratic_power(alpha, thrust)
    return table_power(thrust, n_points, table_thrust, table_power_W)


@njit(cache=True)
def _thrust_power_array(thrusts, alpha, n_points, table_thrust, table_power_W, out):
    for i in range(thrusts.size):
        out[i] = thrust_power(thrusts[i], alpha, n_points, table_thrust, table_power_W)


@dataclass(frozen=True)
class Thruster:
    """One thruster of a layout (Fossen 2021, sec. 11.2): where it sits and which way it pushes.

    Attributes
    ----------
    name : str
    position_m : tuple of float
        ``r = [x, y, z]`` in {b} (m), from the body origin.
    direction : tuple of float
        Unit vector ``d`` of positive thrust in {b}.
    T_min_N, T_max_N : float
        Thrust bounds (N), ``T_min_N <= 0 <= T_max_N`` (reverse thrust may be weaker).
    alpha_W_per_N2 : float
        ``alpha`` of ``P = alpha T^2`` (W/N^2); with a power table, the least-squares fit of
        ``alpha T^2`` to its points within the bounds (the allocation's weight).
    power_table : tuple or None
        ``(thrust_N, power_W)``: the lower convex envelope of the measured points, interpolated
        linearly (eq. 7 takes the power from it); None: ``alpha T^2``.
    """

    name: str
    position_m: tuple[float, float, float]
    direction: tuple[float, float, float]
    T_min_N: float
    T_max_N: float
    alpha_W_per_N2: float
    power_table: tuple[tuple[float, ...], tuple[float, ...]] | None = None

    @property
    def column(self) -> np.ndarray:
        """Its column of the allocation matrix, ``[d; r x d]`` (Fossen 2021, eq. 11.7)."""
        r, d = self.position_m, self.direction
        # r x d written out (np.cross adds -0.0 terms the legacy matrix does not have)
        return np.array([d[0], d[1], d[2], r[1] * d[2] - r[2] * d[1],
                         r[2] * d[0] - r[0] * d[2], r[0] * d[1] - r[1] * d[0]]) + 0.0

    def power(self, thrust) -> np.ndarray:
        """Electrical power (W) at ``thrust`` (N): the table's envelope or ``alpha T^2``."""
        thrust = np.asarray(thrust, dtype=float)
        if self.power_table is None:
            return quadratic_power(self.alpha_W_per_N2, thrust)
        xs, ys = (np.asarray(c, dtype=float) for c in self.power_table)
        flat = np.ascontiguousarray(thrust).ravel()
        out = np.empty(flat.size)
        _thrust_power_array(flat, 0.0, len(xs), xs, ys, out)
        return out.reshape(thrust.shape)[()]  # a scalar for a scalar, as np.interp gave

    def as_dict(self) -> dict:
        """The entry as a vehicle file writes it."""
        out = {"name": self.name, "position_m": list(self.position_m),
               "direction": list(self.direction), "T_min_N": self.T_min_N,
               "T_max_N": self.T_max_N}
        if self.power_table is None:
            out["alpha_W_per_N2"] = self.alpha_W_per_N2
        else:
            out["power_table"] = {"thrust_N": list(self.power_table[0]),
                                  "power_W": list(self.power_table[1])}
        return out


def legacy_layout(l_1: float, l_2: float, T_max: float, alpha: float,
                  names: tuple[str, ...] = LEGACY_THRUSTER_NAMES) -> tuple[Thruster, ...]:
    """DROP-Sphere's four thrusters of eq. 2 from ``l_1, l_2, T_max, alpha``.

    T1 (port) and T2 (starboard) push along +x_b at ``y = -+l_2``; T3 and T4 push along +z_b
    (down) at ``x = -l_1`` and ``x = +l_1`` (the module docstring says why T3 sits aft).
    """
    def one(name, position, direction):
        return Thruster(name, position, direction, -T_max, T_max, alpha)

    zero = 0.0
    return (one(names[0], (zero, -l_2, zero), (1.0, zero, zero)),
            one(names[1], (zero, l_2, zero), (1.0, zero, zero)),
            one(names[2], (-l_1, zero, zero), (zero, zero, 1.0)),
            one(names[3], (l_1, zero, zero), (zero, zero, 1.0)))


def legacy_parameters(layout: tuple[Thruster, ...]) -> tuple[float, float, float, float] | None:
    """``(l_1, l_2, T_max, alpha)`` if ``layout`` is eq. 2's four-thruster layout exactly (in
    that order, symmetric equal bounds, one ``alpha``, no power table), else None."""
    if len(layout) != 4 or any(t.power_table is not None for t in layout):
        return None
    l_2, l_1 = layout[1].position_m[1], layout[3].position_m[0]
    t_max, alpha = layout[0].T_max_N, layout[0].alpha_W_per_N2
    if not (l_1 > 0.0 and l_2 > 0.0 and t_max > 0.0):
        return None
    expected = legacy_layout(l_1, l_2, t_max, alpha, tuple(t.name for t in layout))
    return (l_1, l_2, t_max, alpha) if tuple(layout) == expected else None


def _convex_envelope(thrust: np.ndarray, power: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The lower convex envelope of the points ``(thrust, power)`` (thrust increasing)."""
    hull: list[int] = []
    for i in range(len(thrust)):
        while len(hull) >= 2:
            a, b = hull[-2], hull[-1]
            cross = (thrust[b] - thrust[a]) * (power[i] - power[a]) \
                - (power[b] - power[a]) * (thrust[i] - thrust[a])
            if cross <= 0.0:
                hull.pop()
            else:
                break
        hull.append(i)
    return thrust[hull], power[hull]


def _vector3(raw, source: str, field: str) -> tuple[float, float, float]:
    if not isinstance(raw, list | tuple) or len(raw) != 3:
        raise InputError(source, field, f"expected 3 numbers [x, y, z], got {describe(raw)}")
    return tuple(as_finite_float(x, source, field) for x in raw)


def _power_table(raw, source: str, field: str, t_min: float, t_max: float):
    """A ``power_table`` entry checked; returns ``(envelope, alpha_fit)``."""
    if not isinstance(raw, Mapping):
        raise InputError(source, field, f"expected a mapping {{thrust_N: [...], power_W: "
                                        f"[...]}}, got {describe(raw)}")
    check_known_keys(raw, {"thrust_N", "power_W"}, source, prefix=f"{field}.")
    cols = []
    for key in ("thrust_N", "power_W"):
        if key not in raw:
            raise InputError(source, f"{field}.{key}", "missing")
        values = raw[key]
        if not isinstance(values, list | tuple) or not 2 <= len(values) <= MAX_POWER_POINTS:
            raise InputError(source, f"{field}.{key}", f"expected a list of 2 to "
                                                       f"{MAX_POWER_POINTS} numbers, got "
                                                       f"{describe(values)}")
        cols.append(np.array([as_finite_float(x, source, f"{field}.{key}") for x in values]))
    thrust, power = cols
    if len(thrust) != len(power):
        raise InputError(source, field, f"thrust_N has {len(thrust)} points but power_W has "
                                        f"{len(power)}")
    if np.any(np.diff(thrust) <= 0.0):
        raise InputError(source, f"{field}.thrust_N", "expected strictly increasing thrusts")
    if np.any(power < 0.0):
        raise InputError(source, f"{field}.power_W", "expected powers >= 0 (W)")
    if thrust[0] > t_min or thrust[-1] < t_max:
        raise InputError(source, f"{field}.thrust_N",
                         f"the table spans {thrust[0]:g} to {thrust[-1]:g} N but the thruster's "
                         f"bounds are {t_min:g} to {t_max:g} N: give points up to both bounds")
    ahead, behind = power[thrust >= 0.0], power[thrust <= 0.0]
    if np.any(np.diff(ahead) < 0.0) or np.any(np.diff(behind) > 0.0):
        raise InputError(source, f"{field}.power_W",
                         "the power is not monotone in |T| (it must not fall as the thrust "
                         "grows, forward or in reverse)")
    env_t, env_p = _convex_envelope(thrust, power)
    inside = (thrust >= t_min) & (thrust <= t_max) & (thrust != 0.0)
    t4 = float(np.sum(thrust[inside] ** 4))
    if t4 <= 0.0:
        raise InputError(source, f"{field}.thrust_N", "expected points with a thrust other "
                                                      "than 0 within the bounds")
    model = np.interp(thrust[inside], env_t, env_p)
    alpha = float(np.sum(model * thrust[inside] ** 2) / t4)
    if not alpha > 0.0:
        raise InputError(source, f"{field}.power_W", "expected a power > 0 for some thrust")
    return (tuple(env_t.tolist()), tuple(env_p.tolist())), alpha


def thruster_from_mapping(raw, source: str, index: int) -> Thruster:
    """One ``thrusters:`` entry, checked (the message names ``thrusters[i].field``)."""
    prefix = f"thrusters[{index}]"
    if not isinstance(raw, Mapping):
        raise InputError(source, prefix, f"expected a mapping with "
                                         f"{', '.join(sorted(THRUSTER_KEYS))}, got "
                                         f"{describe(raw)}")
    check_known_keys(raw, THRUSTER_KEYS, source, prefix=f"{prefix}.")
    if "source" in raw and not isinstance(raw["source"], str):
        raise InputError(source, f"{prefix}.source", f"expected a string, got "
                                                     f"{describe(raw['source'])}")
    for key in ("name", "position_m", "direction", "T_min_N", "T_max_N"):
        if key not in raw:
            raise InputError(source, f"{prefix}.{key}", "missing")
    name = check_name(raw["name"], source, f"{prefix}.name")
    position = _vector3(raw["position_m"], source, f"{prefix}.position_m")
    if max(abs(x) for x in position) > MAX_BODY_OFFSET_M:
        raise InputError(source, f"{prefix}.position_m", f"expected a position within "
                                                         f"+-{MAX_BODY_OFFSET_M:g} m of the "
                                                         f"body origin, got {list(position)}")
    direction = _vector3(raw["direction"], source, f"{prefix}.direction")
    length = math.sqrt(sum(x * x for x in direction))
    if not length > 1e-9:
        raise InputError(source, f"{prefix}.direction", f"a zero-length direction "
                                                        f"{list(direction)}: expected the "
                                                        f"vector of positive thrust")
    if length != 1.0:
        direction = tuple(x / length for x in direction)
    t_min = as_finite_float(raw["T_min_N"], source, f"{prefix}.T_min_N")
    t_max = as_finite_float(raw["T_max_N"], source, f"{prefix}.T_max_N")
    if t_min > t_max:
        raise InputError(source, f"{prefix}.T_min_N, {prefix}.T_max_N",
                         f"T_min_N = {t_min:g} N is above T_max_N = {t_max:g} N")
    if not (t_min <= 0.0 < t_max) and not (t_min < 0.0 <= t_max):
        raise InputError(source, f"{prefix}.T_min_N, {prefix}.T_max_N",
                         f"expected T_min_N <= 0 <= T_max_N with a range (a thruster can stop), "
                         f"got {t_min:g} to {t_max:g} N")
    has_alpha, has_table = "alpha_W_per_N2" in raw, "power_table" in raw
    if has_alpha == has_table:
        raise InputError(source, f"{prefix}.alpha_W_per_N2, {prefix}.power_table",
                         "expected exactly one power model: alpha_W_per_N2 (P = alpha T^2) "
                         "or power_table")
    table = None
    if has_alpha:
        alpha = as_finite_float(raw["alpha_W_per_N2"], source, f"{prefix}.alpha_W_per_N2")
        if not alpha > 0.0:
            raise InputError(source, f"{prefix}.alpha_W_per_N2",
                             f"expected a value > 0 (W/N^2), got {alpha!r}")
    else:
        table, alpha = _power_table(raw["power_table"], source, f"{prefix}.power_table",
                                    t_min, t_max)
    return Thruster(name, position, direction, t_min, t_max, alpha, table)


def layout_from_list(raw, source: str) -> tuple[Thruster, ...]:
    """The ``thrusters:`` list of a vehicle file, checked (names unique)."""
    if not isinstance(raw, list | tuple) or not 1 <= len(raw) <= MAX_THRUSTERS:
        raise InputError(source, "thrusters", f"expected a list of 1 to {MAX_THRUSTERS} "
                                              f"thrusters, got {describe(raw)}")
    layout = tuple(thruster_from_mapping(entry, source, i) for i, entry in enumerate(raw))
    seen: set[str] = set()
    for i, t in enumerate(layout):
        if t.name in seen:
            raise InputError(source, f"thrusters[{i}].name",
                             f"duplicate thruster name {printable(repr(t.name))}")
        seen.add(t.name)
    return layout


def failed_from_list(raw, layout: tuple[Thruster, ...], source: str) -> tuple[str, ...]:
    """``failed_thrusters``: names of the layout's thrusters, each once."""
    if not isinstance(raw, list | tuple):
        raise InputError(source, "failed_thrusters", f"expected a list of thruster names, got "
                                                     f"{describe(raw)}")
    names = [t.name for t in layout]
    out: list[str] = []
    for i, name in enumerate(raw):
        if not isinstance(name, str) or name not in names:
            raise InputError(source, f"failed_thrusters[{i}]",
                             f"{describe(name)} is not a thruster of the layout "
                             f"({', '.join(names)})")
        if name in out:
            raise InputError(source, f"failed_thrusters[{i}]", f"{printable(repr(name))} is "
                                                               f"listed twice")
        out.append(name)
    return tuple(out)


def layout_matrix(layout: tuple[Thruster, ...]) -> np.ndarray:
    """The allocation matrix ``B`` (6 x n), one column ``[d; r x d]`` per thruster."""
    return np.column_stack([t.column for t in layout]) if layout else np.zeros((6, 0))


def layout_bounds(layout: tuple[Thruster, ...], failed: tuple[str, ...] = ()
                  ) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` thrust bounds (N); a failed thruster is held at 0."""
    lower = np.array([0.0 if t.name in failed else t.T_min_N for t in layout])
    upper = np.array([0.0 if t.name in failed else t.T_max_N for t in layout])
    return lower, upper


def _attainable(B, alpha, lower, upper, tau) -> bool:
    return allocate(B, tau, alpha, lower, upper)[1]


def _max_force(B, alpha, lower, upper, direction) -> float:
    """The largest ``c`` (N or N m) with ``c * direction`` attainable (bisection)."""
    hi = float(np.sum(np.maximum(np.abs(lower), np.abs(upper)))) * 10.0 + 1.0
    if not _attainable(B, alpha, lower, upper, 1e-9 * hi * direction):
        return 0.0
    lo = 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _attainable(B, alpha, lower, upper, mid * direction):
            lo = mid
        else:
            hi = mid
    return lo


def check_layout(layout: tuple[Thruster, ...], failed: tuple[str, ...], source: str) -> None:
    """Refuse a layout that cannot actuate a degree of freedom path following needs
    (:data:`REQUIRED_DOFS`): each must be pushed both ways on its own (the others held at
    zero) by the thrusters that work. The message names the degrees of freedom."""
    B = layout_matrix(layout)
    lower, upper = layout_bounds(layout, failed)
    alpha = np.array([t.alpha_W_per_N2 for t in layout])
    scale = 1e-3 * (1.0 + float(np.max(np.abs(np.concatenate([lower, upper])))))
    missing = []
    for index, name in REQUIRED_DOFS:
        e = np.zeros(6)
        e[index] = scale
        if not (_attainable(B, alpha, lower, upper, e) and _attainable(B, alpha, lower, upper, -e)):
            missing.append(name)
    if missing:
        field = "failed_thrusters" if failed else "thrusters"
        left = f" with {', '.join(failed)} failed" if failed else ""
        raise InputError(source, field,
                         f"the layout{left} cannot actuate {' and '.join(missing)} on its own "
                         f"(path following needs surge, yaw and heave, each both ways, "
                         f"independently of the others)")


def layout_equivalents(layout: tuple[Thruster, ...], failed: tuple[str, ...]
                       ) -> dict[str, float]:
    """The legacy parameters a layout stands for where a formula of DROP-Sphere's layout is
    used (the eco turn rate, the speed ranges): ``T_max`` half the largest pure surge force
    (so ``2 T_max / X_u`` is the top surge speed); ``alpha`` twice the minimum-power cost of a
    surge force (``P = alpha X^2 / 2``, as two thrusters share it); ``l_2`` and ``l_1`` from the
    cost of a yaw and a pitch moment (``P = alpha N^2 / (2 l_2^2)``; ``l_1`` is ``l_2`` without
    pitch authority); and the largest pure heave forces up and down (N)."""
    B = layout_matrix(layout)
    lower, upper = layout_bounds(layout, failed)
    alpha_i = np.array([t.alpha_W_per_N2 for t in layout])
    Q, B_r = reduced_allocation(B)
    A = pseudo_inverse(B_r, 2.0 * alpha_i, lower < upper) @ Q.T

    def cost(index):
        return float(np.sum(quadratic_power(alpha_i, A[:, index])))

    alpha = 2.0 * cost(0)
    e_x, e_z = np.eye(6)[0], np.eye(6)[2]
    l_2 = math.sqrt(alpha / (2.0 * cost(5)))
    pitch = cost(4)
    pitch_ok = _attainable(B, alpha_i, lower, upper, 1e-6 * np.eye(6)[4])
    l_1 = math.sqrt(alpha / (2.0 * pitch)) if pitch > 0.0 and pitch_ok else l_2
    return {"T_max": 0.5 * _max_force(B, alpha_i, lower, upper, e_x), "alpha": alpha,
            "l_1": l_1, "l_2": l_2, "Z_down": _max_force(B, alpha_i, lower, upper, e_z),
            "Z_up": _max_force(B, alpha_i, lower, upper, -e_z)}


@dataclass(frozen=True)
class Vehicle:
    """Parameters of an AUV and its thruster layout (:class:`Thruster`, Fossen 2021 sec. 11.2).

    All values in SI units; names as in Fossen. See ``data/drop_sphere.yaml`` for the
    default values and their provenance. ``l_1, l_2, T_max, alpha`` are eq. 2's layout (the
    default); for another layout they hold its equivalents (:func:`layout_equivalents`) where a
    formula of eq. 2's layout is still used.
    """

    m: float  #: mass (kg)
    W: float  #: weight (N)
    B: float  #: buoyancy (N)
    I_x: float  #: moment of inertia about x_b (kg m^2)
    I_y: float  #: moment of inertia about y_b (kg m^2)
    I_z: float  #: moment of inertia about z_b (kg m^2)
    x_g: float  #: centre of gravity, x_b (m)
    y_g: float  #: centre of gravity, y_b (m)
    z_g: float  #: centre of gravity, z_b (m)
    x_b: float  #: centre of buoyancy, x_b (m)
    y_b: float  #: centre of buoyancy, y_b (m)
    z_b: float  #: centre of buoyancy, z_b (m)
    X_udot: float  #: surge added mass (kg), <= 0
    Y_vdot: float  #: sway added mass (kg), <= 0
    Z_wdot: float  #: heave added mass (kg), <= 0
    K_pdot: float  #: roll added inertia (kg m^2), <= 0
    M_qdot: float  #: pitch added inertia (kg m^2), <= 0
    N_rdot: float  #: yaw added inertia (kg m^2), <= 0
    X_u: float  #: linear surge damping (N s/m), > 0
    Y_v: float  #: linear sway damping (N s/m), > 0
    Z_w: float  #: linear heave damping (N s/m), > 0
    K_p: float  #: linear roll damping (N m s/rad), > 0
    M_q: float  #: linear pitch damping (N m s/rad), > 0
    N_r: float  #: linear yaw damping (N m s/rad), > 0
    l_1: float  #: vertical thrusters' distance from midship (m)
    l_2: float  #: horizontal thrusters' distance from the centre line (m)
    T_max: float  #: thrust limit of each thruster, both directions (N)
    alpha: float  #: power conversion ratio of eq. 3, h_p = alpha T^2 (W/N^2)
    #: hotel load: the power drawn by everything but the thrusters (W), >= 0; the paper's 0
    hotel_load_W: float = 0.0
    name: str = field(default="vehicle", compare=False)
    #: the thruster layout (:class:`Thruster`, in the order of the thrusts); empty: eq. 2's
    #: four thrusters from ``l_1, l_2, T_max, alpha`` (:func:`legacy_layout`)
    thrusters: tuple[Thruster, ...] = ()
    #: names of failed thrusters (held at zero thrust)
    failed_thrusters: tuple[str, ...] = ()
    #: the vehicle's own tuning of eq. 4 (a file's ``guidance:``, :data:`GUIDANCE_KEYS`), as
    #: ``((key, value), ...)``; the controllers take it where their settings leave the key
    #: unset (:meth:`auvpf.controllers.ControllerSettings.for_vehicle`)
    guidance: tuple[tuple[str, object], ...] = ()

    def __post_init__(self):
        if not self.thrusters:
            object.__setattr__(self, "thrusters",
                               legacy_layout(self.l_1, self.l_2, self.T_max, self.alpha))

    # ------------------------------------------------------------------ the layout
    @cached_property
    def is_legacy_layout(self) -> bool:
        """Whether the thrusters are eq. 2's four (DROP-Sphere's layout: two horizontal at
        ``+-l_2``, two vertical at ``-+l_1``, all within ``+-T_max``, ``P = alpha T^2``) with
        none failed: the steady state and the tracking MPCs then take the paper's closed forms
        and planes (bit-identical to auvpf before layouts)."""
        return not self.failed_thrusters and \
            legacy_parameters(self.thrusters) == (self.l_1, self.l_2, self.T_max, self.alpha)

    @property
    def n_thrusters(self) -> int:
        """Number of thrusters (the length of a thrust vector)."""
        return len(self.thrusters)

    @cached_property
    def thrust_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` bounds of each thruster (N); a failed one is held at 0."""
        return layout_bounds(self.thrusters, self.failed_thrusters)

    @cached_property
    def thruster_alphas(self) -> np.ndarray:
        """Each thruster's ``alpha`` (W/N^2): its quadratic power ratio or table fit."""
        return np.array([t.alpha_W_per_N2 for t in self.thrusters])

    def saturate(self, thrusts) -> np.ndarray:
        """The delivered thrusts: each clipped to its bounds (N; a failed thruster gives 0).

        Eq. 2's layout: :func:`auvpf.fossen.sat` to ``+-T_max`` (as before layouts).
        """
        thrusts = np.asarray(thrusts, dtype=float)
        if self.is_legacy_layout:
            return sat(thrusts, self.T_max)
        lower, upper = self.thrust_bounds
        return np.minimum(np.maximum(thrusts, lower), upper)

    # ------------------------------------------------------------------ derived matrices
    @cached_property
    def mass_matrix(self) -> np.ndarray:
        """Total mass matrix ``M = M_RB + M_A`` (6x6), see :func:`mass_matrix`."""
        return mass_matrix(self)

    @cached_property
    def mass_matrix_inv(self) -> np.ndarray:
        """Inverse of :attr:`mass_matrix`."""
        return np.linalg.inv(self.mass_matrix)

    @cached_property
    def damping_matrix(self) -> np.ndarray:
        """Linear damping matrix ``D`` (6x6), see :func:`damping_matrix`."""
        return damping_matrix(self)

    @cached_property
    def allocation_matrix(self) -> np.ndarray:
        """Thruster allocation ``tau = B T`` of eq. 2 (6x4)."""
        return thrust_allocation_matrix(self)

    @cached_property
    def plant_arrays(self) -> np.ndarray:
        """What the compiled plant kernels take (a :data:`PLANT_DTYPE` record)."""
        return plant_arrays(self)

    @property
    def max_surge_speed(self) -> float:
        """Top steady relative surge speed ``2 T_max / X_u`` (m/s), both horizontal thrusters
        at ``T_max`` on a level course."""
        return 2.0 * self.T_max / self.X_u

    @property
    def directional_stability_speed(self) -> float:
        """Relative surge speed (m/s) above which straight-line motion is unstable in yaw.

        The sway-yaw dynamics of eq. 1 linearised about a straight course at ``u_r``
        (``m22 v_dot = -Y_v v - m11 u_r r``, ``m66 r_dot = -N_r r - (m22 - m11) u_r v``) are
        stable while ``Y_v N_r > m11 (m22 - m11) u_r^2``: above
        ``sqrt(Y_v N_r / (m11 (m22 - m11)))`` the Munk moment ``(m22 - m11) u_r v_r`` of a
        body with more sway than surge added mass turns it away from its course faster than
        the yaw damping brings it back, and only the thrusters' differential keeps the
        heading. (DROP-Sphere: 0.573 m/s.) ``inf`` when ``m22 <= m11``.
        """
        m11, m22 = self.m - self.X_udot, self.m - self.Y_vdot
        if m22 <= m11:
            return math.inf
        return math.sqrt(self.Y_v * self.N_r / (m11 * (m22 - m11)))

    @property
    def r_g(self) -> np.ndarray:
        """Centre of gravity ``[x_g, y_g, z_g]`` in {b} (m)."""
        return np.array([self.x_g, self.y_g, self.z_g])

    @property
    def r_b(self) -> np.ndarray:
        """Centre of buoyancy ``[x_b, y_b, z_b]`` in {b} (m)."""
        return np.array([self.x_b, self.y_b, self.z_b])

    @property
    def restoring_moment_arm(self) -> float:
        """``z_g W - z_b B`` (N m): pitch restoring moment per unit ``sin(theta)``."""
        return self.z_g * self.W - self.z_b * self.B

    def with_values(self, **values: float) -> Vehicle:
        """A copy with some parameters changed (validated).

        As in a vehicle file (:func:`vehicle_from_mapping`): a changed ``m`` alone changes
        ``W = m g`` (``B`` is kept), and the copy is named ``"<name> (modified)"`` unless
        ``name=`` is given.
        """
        return vehicle_from_mapping(values, source="Vehicle.with_values", defaults=self)

    def as_dict(self) -> dict[str, float]:
        """Parameters as a plain ``{symbol: value}`` dict (no name)."""
        return {name: getattr(self, name) for name in PARAMETER_NAMES}

    def identity(self) -> dict:
        """What decides a run of this vehicle, as a sweep's spec hash and run keys take it:
        :meth:`as_dict`, plus :meth:`layout_dict` for a layout other than eq. 2's (or with a
        failed thruster) and ``guidance`` when the file tunes eq. 4. Eq. 2's layout without
        guidance is :meth:`as_dict` alone, so DROP-Sphere's keys (and draws) keep."""
        out: dict = dict(self.as_dict())
        if not self.is_legacy_layout:
            out["layout"] = self.layout_dict()
        if self.guidance:
            out["guidance"] = dict(self.guidance)
        return out

    def layout_dict(self) -> dict:
        """The thruster layout as a vehicle file gives it (``thrusters``,
        ``failed_thrusters``)."""
        return {"thrusters": [t.as_dict() for t in self.thrusters],
                "failed_thrusters": list(self.failed_thrusters)}


PARAMETER_NAMES: tuple[str, ...] = tuple(
    f.name for f in fields(Vehicle)
    if f.name not in ("name", "thrusters", "failed_thrusters", "guidance"))

#: The sideslip terms of eq. 4 a vehicle file's ``guidance: {sideslip: ...}`` may name
#: (:class:`auvpf.controllers.ControllerSettings`).
SIDESLIP_TERMS: tuple[str, ...] = ("crab", "measured", "course")
#: The keys of a vehicle file's ``guidance:`` section.
GUIDANCE_KEYS = frozenset({"sideslip", "crab_time_constant_s"})


def guidance_from_mapping(raw, source: str) -> tuple[tuple[str, object], ...]:
    """A vehicle file's ``guidance:`` section, validated: ``sideslip`` one of
    :data:`SIDESLIP_TERMS`, ``crab_time_constant_s`` a finite number >= 0 (s). Returns
    ``((key, value), ...)`` in :data:`GUIDANCE_KEYS` order."""
    if not isinstance(raw, Mapping):
        raise InputError(source, "guidance", f"expected a mapping of "
                                             f"{', '.join(sorted(GUIDANCE_KEYS))}, got "
                                             f"{describe(raw)}")
    check_known_keys(raw, GUIDANCE_KEYS, source, prefix="guidance.")
    out = []
    if "sideslip" in raw:
        term = raw["sideslip"]
        if not isinstance(term, str) or term not in SIDESLIP_TERMS:
            raise InputError(source, "guidance.sideslip", f"expected one of "
                                                          f"{', '.join(SIDESLIP_TERMS)}, got "
                                                          f"{describe(term)}")
        out.append(("sideslip", term))
    if "crab_time_constant_s" in raw:
        tau = as_finite_float(raw["crab_time_constant_s"], source,
                              "guidance.crab_time_constant_s")
        if tau < 0.0:
            raise InputError(source, "guidance.crab_time_constant_s",
                             f"expected a time >= 0 s, got {tau!r}")
        out.append(("crab_time_constant_s", tau))
    return tuple(out)


# ---------------------------------------------------------------------- loading / validation
def _validate(values: dict[str, float], source: str,
              layout: dict[str, float] | None = None) -> None:
    """Physical ranges of the parameters (all already finite numbers) and plausibility.

    Masses, weight, buoyancy, inertias, damping, thruster arms, ``T_max`` and ``alpha``
    > 0; added-mass derivatives <= 0; centres of gravity and buoyancy and the thruster arms
    within :data:`MAX_BODY_OFFSET_M` of the body origin. Then what makes a run meaningless:

    * a top steady speed ``2 T_max / X_u`` or ``2 T_max / Z_w`` outside
      :data:`TOP_SPEED_RANGE_MPS`;
    * a time constant of a degree of freedom, ``(m - X_udot) / X_u`` ...
      ``(I_z - N_rdot) / N_r``, outside :data:`TIME_CONSTANT_RANGE_S`;
    * a net buoyancy ``|W - B|`` the two vertical thrusters cannot hold, ``>= 2 T_max``: the
      vehicle would surface or sink whatever the controller does;
    * a restoring moment arm ``z_g W - z_b B <= 0`` (the centre of gravity not below the
      centre of buoyancy): roll has no thruster, so the vehicle would capsize;
    * a total mass matrix ``M_RB + M_A`` (eq. 1b) that is not positive definite, or so badly
      conditioned that its inverse is meaningless.
    """
    for key in PARAMETER_NAMES:
        value = values[key]
        if key in POSITIVE_PARAMETERS and value <= 0.0:
            raise InputError(source, key, f"expected a value > 0, got {value!r}")
        if key in ADDED_MASS_PARAMETERS and value > 0.0:
            raise InputError(source, key, f"expected an added-mass derivative <= 0 (it enters "
                                          f"as m - {key}), got {value!r}")
        if key == "hotel_load_W" and value < 0.0:
            raise InputError(source, key, f"expected a power >= 0 (W), got {value!r}")
        if key in BODY_POSITION_PARAMETERS and abs(value) > MAX_BODY_OFFSET_M:
            raise InputError(source, key, f"expected a position within +-{MAX_BODY_OFFSET_M:g} m "
                                          f"of the body origin, got {value!r}")
    low, high = TOP_SPEED_RANGE_MPS
    for dof, damping in (("surge", "X_u"), ("heave", "Z_w")):
        speed = 2.0 * values["T_max"] / values[damping]
        if layout is not None:  # a thruster layout: its own top forces
            force = 2.0 * values["T_max"] if dof == "surge" else \
                min(layout["Z_up"], layout["Z_down"])
            speed = force / values[damping]
            if not low <= speed <= high:
                raise InputError(source, f"thrusters, {damping}",
                                 f"the top steady {dof} speed of the layout, {force:.4g} N / "
                                 f"{damping} = {speed:.4g} m/s, is outside the plausible range "
                                 f"{low:g} to {high:g} m/s")
            continue
        if not low <= speed <= high:
            raise InputError(source, f"T_max, {damping}",
                             f"the top steady {dof} speed 2 T_max / {damping} = {speed:.4g} m/s "
                             f"is outside the plausible range {low:g} to {high:g} m/s")
    low, high = TIME_CONSTANT_RANGE_S
    for dof, mass, added, damping in _DOF_TIME_CONSTANTS:
        tau = (values[mass] - values[added]) / values[damping]
        if not low <= tau <= high:  # also catches an overflow to inf
            raise InputError(source, f"{mass}, {added}, {damping}",
                             f"the {dof} time constant ({mass} - {added}) / {damping} = "
                             f"{tau:.4g} s is outside the plausible range {low:g} to {high:g} s "
                             f"(check the values and their units)")
    net = values["W"] - values["B"]
    hold = 2.0 * values["T_max"]
    if layout is not None:
        hold = layout["Z_up"] if net > 0.0 else layout["Z_down"]
        if not abs(net) < hold:
            way = "sinks" if net > 0.0 else "rises"
            raise InputError(source, "W, B, thrusters",
                             f"the vehicle {way} with a net force |W - B| = {abs(net):.4g} N, "
                             f"which the thrusters cannot hold (at most {hold:.4g} N)")
    if not abs(net) < hold:
        way = "sinks" if net > 0.0 else "rises"
        raise InputError(source, "W, B, T_max",
                         f"the vehicle {way} with a net force |W - B| = {abs(net):.4g} N, which "
                         f"the two vertical thrusters cannot hold (2 T_max = {hold:.4g} N)")
    arm = values["z_g"] * values["W"] - values["z_b"] * values["B"]
    if not arm > 0.0:
        raise InputError(source, "z_g, z_b",
                         f"the restoring moment arm z_g W - z_b B = {arm:.4g} N m must be > 0 "
                         f"(the centre of gravity below the centre of buoyancy): roll has no "
                         f"thruster, so the vehicle would capsize")
    M = mass_matrix(Vehicle(**values))
    m, (xg, yg, zg) = values["m"], (values["x_g"], values["y_g"], values["z_g"])
    eigenvalues = np.linalg.eigvalsh(0.5 * (M + M.T))
    smallest, largest = float(eigenvalues[0]), float(eigenvalues[-1])
    if smallest > 1e-12 * largest:
        return
    if smallest < 1e-6 * float(np.min(np.diag(M))):
        # far below every diagonal entry: the mass-inertia coupling of r_g cancels it
        raise InputError(source, "I_x, I_y, I_z",
                         f"the mass matrix M_RB + M_A is not positive definite (smallest "
                         f"eigenvalue {smallest:.4g}): the inertias about the body origin are "
                         f"too small for a mass of {m:g} kg at r_g = [{xg:g}, {yg:g}, {zg:g}] m")
    raise InputError(source, "m, I_x, I_y, I_z",
                     f"the mass matrix M_RB + M_A is ill-conditioned (eigenvalues {smallest:.4g} "
                     f"to {largest:.4g}, more than 12 orders of magnitude apart): the masses and "
                     f"inertias are implausibly far apart")


def _unit_key(unit: str) -> str:
    """A unit's spelling reduced to the keys of :data:`QUANTITIES` (``kg*m²`` -> ``kg m^2``)."""
    text = unit.replace("\u00b7", " ").replace("*", " ").replace("\u00b2", "^2")
    return " ".join(text.split())


def unit_factor(key: str, unit: str, source: str) -> float:
    """The factor from ``unit`` to the SI unit of parameter ``key`` (``kW`` -> 1000 for W).

    Raises
    ------
    InputError
        ``unit`` is a unit of another quantity (``kg`` for a power), or one not supported for
        this quantity; the message names the units accepted.
    """
    quantity = PARAMETER_QUANTITIES[key]
    si, units = QUANTITIES[quantity]
    spelled = _unit_key(unit)
    if spelled in units:
        return units[spelled]
    accepted = ", ".join(units)
    other = next((q for q, (_, u) in QUANTITIES.items() if spelled in u), None)
    if other is not None:
        raise InputError(source, f"{key}.unit",
                         f"{printable(repr(unit))} is a unit of {other}, but {key} is a "
                         f"{quantity}; use {accepted} (converted to {si})")
    raise InputError(source, f"{key}.unit",
                     f"unit {printable(repr(unit))} not supported for {key} (a {quantity}); "
                     f"use {accepted} (converted to {si})")


def _parameter_value(key: str, raw, source: str) -> float:
    """One parameter's value in SI units: a number, or ``{value, unit, source}`` with the unit
    converted (:func:`unit_factor`)."""
    factor = 1.0
    if isinstance(raw, Mapping):
        check_known_keys(raw, {"value", "unit", "source"}, source, prefix=f"{key}.")
        if "value" not in raw:
            raise InputError(source, f"{key}.value", "missing")
        for note in ("unit", "source"):
            if note in raw and not isinstance(raw[note], str):
                raise InputError(source, f"{key}.{note}",
                                 f"expected a string, got {describe(raw[note])}")
        if "unit" in raw:
            factor = unit_factor(key, raw["unit"], source)
        raw = raw["value"]
    value = as_finite_float(raw, source, key)
    if factor != 1.0:
        value = as_finite_float(value * factor, source, key)
    return value


def _derive_weight(values: dict[str, float], given: set[str],
                   defaults: Vehicle | None) -> bool:
    """``W = m g`` (:data:`GRAVITY_MPS2`) when ``m`` is given and ``W`` is not; whether it was.

    ``B`` is the weight of the water the hull displaces, not a function of the mass: it keeps
    its value (given or the defaults'). Without defaults every value is given.
    """
    if defaults is None or "m" not in given or "W" in given or not values["m"] > 0.0:
        return False
    values["W"] = values["m"] * GRAVITY_MPS2
    return True


def _check_weight(values: dict[str, float], given: set[str], source: str) -> None:
    """``W`` agrees with ``m g`` within :data:`WEIGHT_TOLERANCE` (a value <= 0 is left to
    :func:`_validate`); the error names ``W`` when only ``W`` was given."""
    m, W = values["m"], values["W"]
    mg = m * GRAVITY_MPS2
    if m > 0.0 and W > 0.0 and not abs(W - mg) <= WEIGHT_TOLERANCE * mg:
        field = "W" if "m" not in given else "m, W"
        raise InputError(source, field,
                         f"the weight W = {W:.6g} N is not m g = {mg:.6g} N (m = {m:.6g} kg, "
                         f"g = {GRAVITY_MPS2:g} m/s^2) within {100 * WEIGHT_TOLERANCE:g} %; "
                         f"give m (W = m g is derived from it), or a W that agrees with it")


def vehicle_from_mapping(mapping: Mapping, source: str = "vehicle",
                         defaults: Vehicle | None = None) -> Vehicle:
    """Build a validated :class:`Vehicle` from ``{symbol: value}``.

    Parameters
    ----------
    mapping : Mapping
        Parameter values in SI units; a value may also be ``{value: x, unit: ..., source:
        ...}`` as in the package's data file, where ``unit`` is converted (``{value: 20,
        unit: kW}`` is 20,000 W; the units accepted per quantity are in :data:`QUANTITIES`)
        and a unit of another quantity is refused. An optional ``name`` key names the
        vehicle; without it the vehicle is called ``defaults.name``, with
        :data:`MODIFIED_SUFFIX` when a value differs from the defaults.
    source : str
        Name of the input (file path) for error messages.
    defaults : Vehicle or None
        Values for keys left out. ``None`` means every parameter is required.

    Notes
    -----
    Weight follows mass: with ``defaults``, ``m`` without ``W`` gives ``W = m g`` (``g`` =
    :data:`GRAVITY_MPS2`); a given ``W`` that differs from ``m`` (given or the defaults') times
    ``g`` by more than :data:`WEIGHT_TOLERANCE` is refused. ``B``,
    the weight of the displaced water, keeps its value unless given: a much heavier ``m`` alone
    makes a vehicle that sinks faster than its thrusters hold, which is refused with a line
    that asks for ``B``.

    Raises
    ------
    InputError
        Unknown keys (all of them in one error, each with the closest known key), missing key,
        a value that is not a number (booleans and strings are not), a unit not of the
        parameter's quantity, non-finite or out of range (see :func:`_validate`).
    """
    if not isinstance(mapping, Mapping):
        raise InputError(source, "", f"expected a mapping {{symbol: value}} of vehicle "
                                     f"parameters, got a {type(mapping).__name__} "
                                     f"({describe(mapping)})")
    if defaults is not None and not isinstance(defaults, Vehicle):
        raise InputError(source, "", f"defaults: expected a Vehicle or None, got "
                                     f"{describe(defaults)}")
    check_known_keys(mapping, set(PARAMETER_NAMES) | {"name", "thrusters", "failed_thrusters",
                                                      "guidance"},
                     source, hints=KEY_HINTS)
    guidance = guidance_from_mapping(mapping["guidance"], source) if "guidance" in mapping \
        else (() if defaults is None else defaults.guidance)
    values: dict[str, float] = {} if defaults is None else defaults.as_dict()
    layout, failed = _layout_of(mapping, defaults, source)
    given = set()
    for key in PARAMETER_NAMES:
        if key not in mapping:
            if key not in values and not (layout is not None and
                                          key in LEGACY_LAYOUT_PARAMETERS):
                raise InputError(source, key, "missing")
            continue
        values[key] = _parameter_value(key, mapping[key], source)
        given.add(key)
    info = None
    if layout is None:  # eq. 2's layout from l_1, l_2, T_max, alpha
        names = LEGACY_THRUSTER_NAMES if defaults is None or \
            legacy_parameters(defaults.thrusters) is None \
            else tuple(t.name for t in defaults.thrusters)
        for key in LEGACY_LAYOUT_PARAMETERS:
            if not values[key] > 0.0:
                raise InputError(source, key, f"expected a value > 0, got {values[key]!r}")
        layout = legacy_layout(values["l_1"], values["l_2"], values["T_max"], values["alpha"],
                               names)
        failed = failed_from_list(failed, layout, source) if failed else ()
        if failed:
            check_layout(layout, failed, source)
            info = layout_equivalents(layout, failed)
    else:
        failed = failed_from_list(failed, layout, source) if failed else ()
        legacy = legacy_parameters(layout)
        if legacy is not None:
            values.update(zip(LEGACY_LAYOUT_PARAMETERS, legacy, strict=True))
        if failed or legacy is None:
            check_layout(layout, failed, source)
            info = layout_equivalents(layout, failed)
            if legacy is None:
                values.update({k: info[k] for k in LEGACY_LAYOUT_PARAMETERS})
    derived = _derive_weight(values, given, defaults)
    _check_weight(values, given, source)
    try:
        _validate(values, source, info)
    except InputError as exc:
        if derived and exc.field == "W, B, T_max" and "B" not in given:
            raise InputError(source, "m, B", f"{exc.message}; W = m g = {values['W']:.6g} N "
                                             f"from m = {values['m']:.6g} kg: give B (the "
                                             f"buoyancy of the displaced water) too") from None
        raise
    if "name" in mapping:
        name = check_name(mapping["name"], source)
    elif defaults is None:
        name = "vehicle"
    elif values == defaults.as_dict() and layout == defaults.thrusters \
            and failed == defaults.failed_thrusters and guidance == defaults.guidance:
        name = defaults.name
    elif defaults.name.endswith(MODIFIED_SUFFIX):
        name = defaults.name
    else:
        name = (defaults.name[:MAX_NAME_LENGTH - len(MODIFIED_SUFFIX)] + MODIFIED_SUFFIX)
    return Vehicle(**values, name=name, thrusters=layout, failed_thrusters=failed,
                   guidance=guidance)


def _layout_of(mapping: Mapping, defaults: Vehicle | None, source: str):
    """``(layout or None, failed names as given)`` of a vehicle mapping: its ``thrusters``; or
    the defaults' layout when that is not eq. 2's; None: eq. 2's from the legacy keys. A
    ``thrusters`` list and the legacy keys together are refused."""
    legacy_given = [k for k in LEGACY_LAYOUT_PARAMETERS if k in mapping]
    if "thrusters" in mapping:
        if legacy_given:
            raise InputError(source, f"thrusters, {', '.join(legacy_given)}",
                             "give the thrusters either as a thrusters list or as l_1, l_2, "
                             "T_max, alpha (DROP-Sphere's four-thruster layout), not both")
        return layout_from_list(mapping["thrusters"], source), \
            mapping.get("failed_thrusters", ())
    failed = mapping.get("failed_thrusters",
                         () if defaults is None else defaults.failed_thrusters)
    if defaults is not None and legacy_parameters(defaults.thrusters) is None:
        if legacy_given:
            raise InputError(source, ", ".join(legacy_given),
                             f"{defaults.name} has a thruster layout of its own: change its "
                             f"thrusters list, not the legacy keys l_1, l_2, T_max, alpha")
        return defaults.thrusters, failed
    return None, failed


def _read_yaml(path: Path | str, text: str | None = None):
    """Parse a vehicle YAML file (or ``text`` read from it): see :func:`load_yaml_text`."""
    source = str(path)
    if text is None:
        text = read_input_text(path, MAX_VEHICLE_FILE_BYTES, source)
    return load_yaml_text(text, source)


def default_vehicle() -> Vehicle:
    """The DROP-Sphere parameters shipped with auvpf (``data/drop_sphere.yaml``)."""
    text = resources.files("auvpf").joinpath("data/drop_sphere.yaml").read_text("utf-8")
    data = _read_yaml("auvpf/data/drop_sphere.yaml", text)
    return _vehicle_from_file_data(data, "auvpf/data/drop_sphere.yaml", None)


def load_vehicle(path: Path | str) -> Vehicle:
    """Load a vehicle YAML file; keys left out keep the DROP-Sphere defaults.

    The file is a mapping ``{symbol: value}`` (or the package's ``parameters:`` layout). An
    empty file (or one with only comments) is the default vehicle. UTF-8 text of at most
    :data:`auvpf.inputs.MAX_VEHICLE_FILE_BYTES`; duplicate keys are an error. The vehicle is
    named by the file's ``name`` key, else by the file's stem (``heavy.yaml`` is ``heavy``).
    Mass and weight, units and buoyancy: see :func:`vehicle_from_mapping`.

    Raises
    ------
    InputError
        Unreadable, binary or too large file, invalid YAML, or invalid content (see
        :func:`vehicle_from_mapping`).
    """
    source = str(path)
    data = _read_yaml(path)
    if data is None:
        data = {}
    if isinstance(data, Mapping) and "name" not in data:
        data = {**data, "name": _name_from_path(path)}
    return _vehicle_from_file_data(data, source, default_vehicle())


#: The keys of a vehicle file's top level in the package's layout (``parameters:``).
FILE_KEYS = frozenset({"name", "parameters", "thrusters", "failed_thrusters", "guidance"})


def _vehicle_from_file_data(data, source: str, defaults: Vehicle | None) -> Vehicle:
    """A vehicle from a parsed file: the flat ``{symbol: value}`` mapping, or the package's
    layout (``name``, ``parameters``, ``thrusters``, ``failed_thrusters``, ``guidance``)."""
    if isinstance(data, Mapping) and "parameters" in data:
        check_known_keys(data, FILE_KEYS, source)
        params = data["parameters"]
        if not isinstance(params, Mapping):
            raise InputError(source, "parameters", f"expected a mapping {{symbol: value}}, "
                                                   f"got {describe(params)}")
        data = {**params, **{k: data[k] for k in FILE_KEYS - {"parameters"} if k in data}}
    return vehicle_from_mapping(data, source=source, defaults=defaults)


#: The vehicles shipped with auvpf, by name (``--vehicle NAME``): their files in ``data/``.
SHIPPED_VEHICLES = {"drop_sphere": "drop_sphere.yaml", "bluerov2_heavy": "bluerov2_heavy.yaml"}


def shipped_vehicle(name: str) -> Vehicle:
    """A vehicle shipped with auvpf by name (a key of :data:`SHIPPED_VEHICLES`)."""
    if name not in SHIPPED_VEHICLES:
        raise InputError("--vehicle", "", f"unknown vehicle {printable(repr(name))}; shipped: "
                                          f"{', '.join(SHIPPED_VEHICLES)} (or give a file)")
    if name == "drop_sphere":
        return default_vehicle()
    file = SHIPPED_VEHICLES[name]
    text = resources.files("auvpf").joinpath(f"data/{file}").read_text("utf-8")
    return _vehicle_from_file_data(_read_yaml(f"auvpf/data/{file}", text), f"auvpf/data/{file}",
                                   default_vehicle())


def resolve_vehicle(text: str, source: str = "--vehicle", field: str = "") -> Vehicle:
    """``--vehicle NAME|FILE`` (a sweep spec's ``vehicle``): a shipped vehicle by name
    (:data:`SHIPPED_VEHICLES`), else a vehicle file (:func:`load_vehicle`)."""
    if text in SHIPPED_VEHICLES:
        return shipped_vehicle(text)
    if not Path(text).suffix and not Path(text).exists():
        raise InputError(source, field, f"no shipped vehicle and no file "
                                        f"{printable(repr(text))}; shipped: "
                                        f"{', '.join(SHIPPED_VEHICLES)}")
    return load_vehicle(text)


def _name_from_path(path: Path | str) -> str:
    """A vehicle name from its file name: the stem, control characters escaped."""
    stem = printable(Path(path).stem).strip()[:MAX_NAME_LENGTH]
    return stem or "vehicle"


# ---------------------------------------------------------------------- kinetics (eq. 1b)
def rigid_body_mass_matrix(v: Vehicle) -> np.ndarray:
    """Rigid-body mass matrix ``M_RB`` about the body origin (Fossen eq. 3.44), 6x6.

    ``S(r_g)`` is taken from :func:`auvpf.fossen.Smtrx`'s Python body (the same numbers): the
    vehicle is validated with it before anything compiled has to be loaded (``auvpf run``
    refuses an infeasible mission within about a second).
    """
    S = Smtrx.py_func(np.asarray(v.r_g, dtype=float))
    M = np.zeros((6, 6))
    M[0:3, 0:3] = v.m * np.eye(3)
    M[0:3, 3:6] = -v.m * S
    M[3:6, 0:3] = v.m * S
    M[3:6, 3:6] = np.diag([v.I_x, v.I_y, v.I_z])
    return M


def added_mass_matrix(v: Vehicle) -> np.ndarray:
    """Diagonal added-mass matrix ``M_A = -diag(X_udot, ..., N_rdot)`` (kg, kg m^2)."""
    return -np.diag([v.X_udot, v.Y_vdot, v.Z_wdot, v.K_pdot, v.M_qdot, v.N_rdot])


def mass_matrix(v: Vehicle) -> np.ndarray:
    """Total mass matrix ``m_t = M_RB + M_A`` of eq. 1b (6x6, SI units)."""
    return rigid_body_mass_matrix(v) + added_mass_matrix(v)


def damping_matrix(v: Vehicle) -> np.ndarray:
    """Linear diagonal damping ``f_h = diag(X_u, Y_v, Z_w, K_p, M_q, N_r)`` of eq. 1b."""
    return np.diag([v.X_u, v.Y_v, v.Z_w, v.K_p, v.M_q, v.N_r])


def thrust_allocation_matrix(v: Vehicle) -> np.ndarray:
    """Thruster allocation ``tau = B T`` (6 x n), Fossen (2021) sec. 11.2: one column
    ``[d; r x d]`` per thruster (:func:`layout_matrix`).

    Eq. 2's layout (:attr:`Vehicle.is_legacy_layout`), ``T = [T1, T2, T3, T4]`` (N):
    ``tau = [T1 + T2, 0, T3 + T4, 0, l_1 (T3 - T4), l_2 (T1 - T2)]``, the same numbers.
    """
    if not v.is_legacy_layout:
        return layout_matrix(v.thrusters)
    return np.array([
        [1.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 1.0],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, v.l_1, -v.l_1],
        [v.l_2, -v.l_2, 0.0, 0.0]])


def thruster_power(v: Vehicle, thrusts) -> np.ndarray:
    """Eq. 3: power of each thruster (W), ``h_p(T) = alpha T^2``, or each thruster's own model
    (:meth:`Thruster.power`) for a layout other than eq. 2's; ``thrusts`` (..., n) in N."""
    thrusts = np.asarray(thrusts, dtype=float)
    if v.is_legacy_layout:
        return quadratic_power(v.alpha, thrusts)
    return np.stack([t.power(thrusts[..., i]) for i, t in enumerate(v.thrusters)], axis=-1)


#: What the compiled plant kernels take of a :class:`Vehicle` (SI units): a one-element record
#: (:mod:`auvpf.records`), read as ``p[0].M`` in the kernels.
#: One dtype for every layout, the allocation padded to :data:`MAX_THRUSTERS` columns: the plant
#: kernels compile once for all vehicles (a dtype per thruster count compiled the plant again,
#: some 10 s, for each vehicle with a new count).
PLANT_DTYPE = np.dtype([
    ("M", "f8", (6, 6)),  # total mass matrix M_RB + M_A
    ("M_inv", "f8", (6, 6)),  # its inverse
    ("D", "f8", (6, 6)),  # linear damping
    ("W", "f8"), ("B", "f8"),  # weight and buoyancy (N)
    ("r_g", "f8", (3,)), ("r_b", "f8", (3,)),  # centres of gravity and buoyancy in {b} (m)
    ("n_thr", "i8"),  # thrusters n: the allocation's columns in use
    ("alloc", "f8", (6, MAX_THRUSTERS)),  # thruster allocation tau = B T in columns 0..n-1
    ("T_max", "f8"),  # thrust limit of each thruster (N), eq. 2's layout
    ("M_RB_lin", "f8", (6, 3)),  # the first three columns of M_RB (kg, kg m)
    ("m_f", "f8"),  # mass of the displaced water, m B / W (kg)
])


def plant_arrays(v: Vehicle) -> np.ndarray:
    """The :data:`PLANT_DTYPE` record of ``v`` (also cached as :attr:`Vehicle.plant_arrays`)."""
    M = mass_matrix(v)
    alloc = np.zeros((6, MAX_THRUSTERS))
    alloc[:, :v.n_thrusters] = thrust_allocation_matrix(v)
    return record(PLANT_DTYPE, M=M, M_inv=np.linalg.inv(M), D=damping_matrix(v),
                  W=v.W, B=v.B, r_g=v.r_g, r_b=v.r_b, n_thr=v.n_thrusters, alloc=alloc,
                  T_max=v.T_max, M_RB_lin=rigid_body_mass_matrix(v)[:, 0:3], m_f=v.m * v.B / v.W)


@njit(cache=True)
def _relative_acceleration(p, eta, nu_r, tau):
    """Compiled body of :func:`relative_acceleration` (``p`` a :data:`PLANT_DTYPE` record).

    Written with scalar loops (no temporaries, no BLAS calls for 6x6 products), which makes
    it about 10x faster than the matrix form; ``tests/test_vehicle.py`` checks it against
    ``m2c``, ``gvect`` and a dense solve. ``C(nu) nu = [nu2 x d1, nu1 x d1 + nu2 x d2]`` with
    ``[d1; d2] = sym(M) nu`` (Fossen eq. 3.46).
    """
    rec = p[0]
    M, M_inv, D = rec.M, rec.M_inv, rec.D
    d = np.zeros(6)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += 0.5 * (M[i, j] + M[j, i]) * nu_r[j]
        d[i] = acc
    u, v, w, p_, q, r = nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]
    cn = np.empty(6)
    cn[0] = q * d[2] - r * d[1]
    cn[1] = r * d[0] - p_ * d[2]
    cn[2] = p_ * d[1] - q * d[0]
    cn[3] = v * d[2] - w * d[1] + q * d[5] - r * d[4]
    cn[4] = w * d[0] - u * d[2] + r * d[3] - p_ * d[5]
    cn[5] = u * d[1] - v * d[0] + p_ * d[4] - q * d[3]
    g = gvect(rec.W, rec.B, eta[4], eta[3], rec.r_g, rec.r_b)
    rhs = np.empty(6)
    for i in range(6):
        acc = tau[i] - cn[i] - g[i]
        for j in range(6):
            acc -= D[i, j] * nu_r[j]
        rhs[i] = acc
    out = np.zeros(6)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += M_inv[i, j] * rhs[j]
        out[i] = acc
    return out


def relative_acceleration(v: Vehicle, eta: np.ndarray, nu_r: np.ndarray,
                          tau: np.ndarray) -> np.ndarray:
    """Eq. 1b solved for ``nu_r_dot = m_t^-1 (tau - C(nu_r) nu_r - D nu_r - g(eta))``."""
    return _relative_acceleration(v.plant_arrays, np.asarray(eta, dtype=float),
                                  np.asarray(nu_r, dtype=float), np.asarray(tau, dtype=float))


@njit(cache=True)
def plant_derivative(t, x, args):
    """Eq. 1 as ``x_dot = f(t, x, args)`` for :func:`auvpf.fossen.rk4`.

    ``args = (plant record, delivered thrusts (4,) in N, current (3,) in m/s NED)``; ``t`` (s)
    is not used (the thrusts and the current are held over the step).
    """
    p, thrusts, current_ned = args
    alloc, n = p[0].alloc, p[0].n_thr
    eta = x[0:6]
    nu_r = x[6:12]
    R = Rzyx(eta[3], eta[4], eta[5])
    T = Tzyx(eta[3], eta[4])
    tau = np.zeros(6)
    for i in range(6):
        for j in range(n):
            tau[i] += alloc[i, j] * thrusts[j]
    out = np.empty(12)
    for i in range(3):
        out[i] = (R[i, 0] * nu_r[0] + R[i, 1] * nu_r[1] + R[i, 2] * nu_r[2]
                  + current_ned[i])
        out[i + 3] = T[i, 0] * nu_r[3] + T[i, 1] * nu_r[4] + T[i, 2] * nu_r[5]
    out[6:12] = _relative_acceleration(p, eta, nu_r, tau)
    return out


@njit(cache=True)
def plant_derivative_varying(t, x, args):
    """Eq. 1 extended to a current that varies in space and time, as ``x_dot = f(t, x, args)``.

    ``args = (plant record, delivered thrusts (4,) in N, V_c (3,) in m/s, grad V_c (3, 3) in
    1/s, dV_c/dt (3,) in m/s^2)``: the current, its spatial Jacobian ``dV_i/dx_j`` and its
    partial time derivative at the vehicle's position and time ``t``, all in {n} (NED).

    With ``nu = nu_r + nu_c``, ``nu_c = [R^T V_c; 0]`` (Fossen 2021, sec. 10.3; Thomasson and
    Woolsey, IEEE J. Oceanic Eng. 38(2), 2013), the current's acceleration along the vehicle's
    path is the material derivative

        a_c = dV_c/dt + (grad V_c) p_dot,    p_dot = R v_r + V_c,

    and the equations of motion in relative velocities gain two terms:

        M nu_r_dot + C(nu_r) nu_r + D nu_r + g(eta)
            = tau - M_RB [R^T a_c; 0] + [m_f R^T a_c; m_f r_b x R^T a_c]

    * the rigid-body term ``M_RB [R^T a_c; 0]``: the rigid body's equations contain the linear
      velocity only through ``v_dot + omega x v``, which splits exactly into the relative part
      and ``R^T a_c``;
    * the fluid-acceleration (Froude-Krylov) force of the pressure gradient that accelerates
      the water, ``m_f a_c`` at the centre of buoyancy (``m_f`` the displaced mass). The
      added-mass reaction is already ``M_A nu_r_dot`` (relative acceleration).

    A neutrally buoyant body with CG = CB (``m = m_f``, ``r_g = r_b``) then keeps
    ``nu_r = 0`` and moves with the water; for a constant current ``a_c = 0`` and this is
    :func:`plant_derivative`. The fluid's own rotation (vorticity of a sheared current) is not
    modelled: the irrotational fields (uniform, tidal, the cylinder flow) are exact.
    """
    p, thrusts, V_c, grad, dVdt = args
    rec = p[0]
    eta = x[0:6]
    nu_r = x[6:12]
    R = Rzyx(eta[3], eta[4], eta[5])
    T = Tzyx(eta[3], eta[4])
    out = np.empty(12)
    p_dot = np.empty(3)
    for i in range(3):
        p_dot[i] = R[i, 0] * nu_r[0] + R[i, 1] * nu_r[1] + R[i, 2] * nu_r[2] + V_c[i]
        out[i] = p_dot[i]
        out[i + 3] = T[i, 0] * nu_r[3] + T[i, 1] * nu_r[4] + T[i, 2] * nu_r[5]
    a_b = np.zeros(3)  # R^T a_c
    for i in range(3):
        a_i = dVdt[i] + grad[i, 0] * p_dot[0] + grad[i, 1] * p_dot[1] + grad[i, 2] * p_dot[2]
        for j in range(3):
            a_b[j] += R[i, j] * a_i
    tau = np.zeros(6)
    for i in range(6):
        for j in range(rec.n_thr):
            tau[i] += rec.alloc[i, j] * thrusts[j]
        for j in range(3):
            tau[i] -= rec.M_RB_lin[i, j] * a_b[j]
    r_b, m_f = rec.r_b, rec.m_f
    tau[0] += m_f * a_b[0]
    tau[1] += m_f * a_b[1]
    tau[2] += m_f * a_b[2]
    tau[3] += m_f * (r_b[1] * a_b[2] - r_b[2] * a_b[1])
    tau[4] += m_f * (r_b[2] * a_b[0] - r_b[0] * a_b[2])
    tau[5] += m_f * (r_b[0] * a_b[1] - r_b[1] * a_b[0])
    out[6:12] = _relative_acceleration(p, eta, nu_r, tau)
    return out


def state_derivative(v: Vehicle, x: np.ndarray, thrusts: np.ndarray,
                     current_ned: np.ndarray) -> np.ndarray:
    """Eq. 1 for the state ``x = [eta, nu_r]`` (12,).

    Parameters
    ----------
    v : Vehicle
    x : numpy.ndarray
        ``[x, y, z, phi, theta, psi, u_r, v_r, w_r, p, q, r]`` (m, rad, m/s, rad/s).
    thrusts : numpy.ndarray
        Delivered thrusts ``[T1, T2, T3, T4]`` (N), already saturated.
    current_ned : numpy.ndarray
        Earth-frame current ``[V_c^x, V_c^y, V_c^z]`` (m/s) at the vehicle.

    Returns
    -------
    numpy.ndarray
        ``[eta_dot, nu_r_dot]``: eq. 1a ``eta_dot = J(eta) nu_r + V_c`` and eq. 1b.
    """
    return plant_derivative(0.0, np.asarray(x, dtype=float),
                            (v.plant_arrays, np.asarray(thrusts, dtype=float),
                             np.asarray(current_ned, dtype=float)))


@njit(cache=True)
def integrate_plant(x, plant, thrusts, current_ned, dt, substeps):
    """Integrate eq. 1 (:func:`plant_derivative`) over ``dt`` (s) in ``substeps`` RK4 steps.

    ``plant`` is the :data:`PLANT_DTYPE` record; the delivered ``thrusts`` (N) and the current
    (m/s, NED) are held over ``dt``.
    """
    args = (plant, thrusts, current_ned)
    h = dt / substeps
    for i in range(substeps):
        x = rk4(plant_derivative, i * h, x, h, args)
    return x


def free_ascent_speed(v: Vehicle) -> float:
    """Steady heave ``w = -(B - W) / Z_w`` (m/s) with all thrusters off in still water."""
    return -(v.B - v.W) / v.Z_w
