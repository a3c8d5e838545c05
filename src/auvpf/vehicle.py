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
import yaml
from numba import njit

from .errors import (
    MAX_VEHICLE_FILE_BYTES,
    InputError,
    as_finite_float,
    check_keys,
    describe,
    load_yaml_text,
    read_input_text,
)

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


@dataclass(frozen=True)
class Vehicle:
    """Parameters of a four-thruster AUV with DROP-Sphere's thruster layout.

    All values in SI units; names as in Fossen. See ``data/drop_sphere.yaml`` for the
    default values and their provenance.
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
    name: str = field(default="vehicle", compare=False)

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
    def plant_arrays(self) -> tuple:
        """``(M, M^-1, D, W, B, r_g, r_b, B_alloc)``: what the compiled plant kernels take."""
        return (self.mass_matrix, self.mass_matrix_inv, self.damping_matrix, float(self.W),
                float(self.B), self.r_g, self.r_b, self.allocation_matrix)

    @cached_property
    def steady_params(self) -> np.ndarray:
        """Parameters of the compiled steady-state kernels of :mod:`auvpf.setpoints`.

        ``[X_u, Z_w, W - B, m11 - m33, z_g W - z_b B, x_g W - x_b B, l_1, alpha, T_max]``.
        """
        return np.array([self.X_u, self.Z_w, self.W - self.B, self.Z_wdot - self.X_udot,
                         self.restoring_moment_arm, self.x_g * self.W - self.x_b * self.B,
                         self.l_1, self.alpha, self.T_max])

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
        """A copy with some parameters changed (validated)."""
        data = {**self.as_dict(), "name": self.name}
        data.update(values)
        return vehicle_from_mapping(data, source="Vehicle.with_values", defaults=None)

    def as_dict(self) -> dict[str, float]:
        """Parameters as a plain ``{symbol: value}`` dict (no name)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "name"}


PARAMETER_NAMES: tuple[str, ...] = tuple(f.name for f in fields(Vehicle) if f.name != "name")


# ---------------------------------------------------------------------- loading / validation
def _validate(values: dict[str, float], source: str) -> None:
    """Physical ranges of the parameters (all already finite numbers).

    Masses, weight, buoyancy, inertias, damping, thruster arms, ``T_max`` and ``alpha``
    > 0; added-mass derivatives <= 0; centres of gravity and buoyancy and the thruster arms
    within :data:`MAX_BODY_OFFSET_M` of the body origin; the total mass matrix
    ``M_RB + M_A`` (eq. 1b) positive definite.
    """
    for key in PARAMETER_NAMES:
        value = values[key]
        if key in POSITIVE_PARAMETERS and value <= 0.0:
            raise InputError(source, key, f"expected a value > 0, got {value!r}")
        if key in ADDED_MASS_PARAMETERS and value > 0.0:
            raise InputError(source, key, f"expected an added-mass derivative <= 0 (it enters "
                                          f"as m - {key}), got {value!r}")
        if key in BODY_POSITION_PARAMETERS and abs(value) > MAX_BODY_OFFSET_M:
            raise InputError(source, key, f"expected a position within +-{MAX_BODY_OFFSET_M:g} m "
                                          f"of the body origin, got {value!r}")
    inertias = (values["I_x"] - values["K_pdot"], values["I_y"] - values["M_qdot"],
                values["I_z"] - values["N_rdot"])
    if min(inertias) <= 0.0:
        raise InputError(source, "I_x", "total inertias must be positive")
    m, (xg, yg, zg) = values["m"], (values["x_g"], values["y_g"], values["z_g"])
    s_g = np.array([[0.0, -zg, yg], [zg, 0.0, -xg], [-yg, xg, 0.0]])
    M = np.zeros((6, 6))
    M[0:3, 0:3] = m * np.eye(3)
    M[0:3, 3:6] = -m * s_g
    M[3:6, 0:3] = m * s_g
    M[3:6, 3:6] = np.diag([values["I_x"], values["I_y"], values["I_z"]])
    M -= np.diag([values[k] for k in ("X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot",
                                      "N_rdot")])
    smallest = float(np.linalg.eigvalsh(0.5 * (M + M.T))[0])
    if not smallest > 1e-12 * float(np.max(np.abs(M))):
        raise InputError(source, "I_x, I_y, I_z",
                         f"the mass matrix M_RB + M_A is not positive definite (smallest "
                         f"eigenvalue {smallest:.4g}): the inertias about the body origin are "
                         f"too small for a mass of {m:g} kg at r_g = [{xg:g}, {yg:g}, {zg:g}] m")


def vehicle_from_mapping(mapping: Mapping, source: str = "vehicle",
                         defaults: Vehicle | None = None) -> Vehicle:
    """Build a validated :class:`Vehicle` from ``{symbol: value}``.

    Parameters
    ----------
    mapping : Mapping
        Parameter values; a value may also be ``{value: x, unit: ..., source: ...}`` as in the
        package's data file. An optional ``name`` key names the vehicle.
    source : str
        Name of the input (file path) for error messages.
    defaults : Vehicle or None
        Values for keys left out. ``None`` means every parameter is required.

    Raises
    ------
    InputError
        Unknown key, missing key, a value that is not a number (booleans and strings are
        not), non-finite or out of range (see :func:`_validate`).
    """
    if not isinstance(mapping, Mapping):
        raise InputError(source, "", f"expected a mapping {{symbol: value}} of vehicle "
                                     f"parameters, got a {type(mapping).__name__} "
                                     f"({describe(mapping)})")
    if defaults is not None and not isinstance(defaults, Vehicle):
        raise InputError(source, "", f"defaults: expected a Vehicle or None, got "
                                     f"{describe(defaults)}")
    check_keys(mapping, set(PARAMETER_NAMES) | {"name"}, source)
    values: dict[str, float] = {} if defaults is None else defaults.as_dict()
    for key in PARAMETER_NAMES:
        if key not in mapping:
            if key not in values:
                raise InputError(source, key, "missing")
            continue
        raw = mapping[key]
        if isinstance(raw, Mapping):
            check_keys(raw, {"value", "unit", "source"}, source, prefix=f"{key}.")
            if "value" not in raw:
                raise InputError(source, f"{key}.value", "missing")
            for note in ("unit", "source"):
                if note in raw and not isinstance(raw[note], str):
                    raise InputError(source, f"{key}.{note}",
                                     f"expected a string, got {describe(raw[note])}")
            raw = raw["value"]
        values[key] = as_finite_float(raw, source, key)
    _validate(values, source)
    name = mapping.get("name", defaults.name if defaults is not None else "vehicle")
    if not isinstance(name, str):
        raise InputError(source, "name", f"expected a string, got {describe(name)}")
    if not name.strip() or len(name) > 255:
        raise InputError(source, "name", f"expected 1 to 255 characters, got {describe(name)}")
    return Vehicle(**values, name=name)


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
    return vehicle_from_mapping({**data["parameters"], "name": data["name"]},
                                source="auvpf/data/drop_sphere.yaml")


def load_vehicle(path: Path | str) -> Vehicle:
    """Load a vehicle YAML file; keys left out keep the DROP-Sphere defaults.

    The file is a mapping ``{symbol: value}`` (or the package's ``parameters:`` layout). An
    empty file (or one with only comments) is the default vehicle. UTF-8 text of at most
    :data:`auvpf.errors.MAX_VEHICLE_FILE_BYTES`; duplicate keys are an error.

    Raises
    ------
    InputError
        Unreadable, binary or too large file, invalid YAML, or invalid content (see
        :func:`vehicle_from_mapping`).
    """
    source = str(path)
    data = _read_yaml(path)
    if isinstance(data, Mapping) and "parameters" in data:
        check_keys(data, {"name", "parameters"}, source)
        params = data["parameters"]
        if not isinstance(params, Mapping):
            raise InputError(source, "parameters", f"expected a mapping {{symbol: value}}, "
                                                   f"got {describe(params)}")
        data = {**params, **({"name": data["name"]} if "name" in data else {})}
    if data is None:
        data = {}
    return vehicle_from_mapping(data, source=source, defaults=default_vehicle())


def vehicle_parameter_table() -> list[dict[str, str]]:
    """Rows ``{symbol, value, unit, source}`` of the default vehicle's data file."""
    text = resources.files("auvpf").joinpath("data/drop_sphere.yaml").read_text("utf-8")
    data = yaml.safe_load(text)
    return [{"symbol": k, "value": str(v["value"]), "unit": v["unit"], "source": v["source"]}
            for k, v in data["parameters"].items()]


# ---------------------------------------------------------------------- kinematics (Fossen)
# The functions below are compiled with numba (they run inside the plant's RK4 loop, ~16 times
# per control step); they take and return plain arrays, so they are also called from Python.
@njit(cache=True)
def Smtrx(a: np.ndarray) -> np.ndarray:  # noqa: N802 (Fossen's name)
    """Skew-symmetric matrix ``S(a)`` with ``S(a) b = a x b`` (Fossen eq. 2.10)."""
    S = np.zeros((3, 3))
    S[0, 1], S[0, 2] = -a[2], a[1]
    S[1, 0], S[1, 2] = a[2], -a[0]
    S[2, 0], S[2, 1] = -a[1], a[0]
    return S


@njit(cache=True)
def Rzyx(phi: float, theta: float, psi: float) -> np.ndarray:  # noqa: N802
    """Rotation matrix from {b} to {n}, zyx convention (Fossen eq. 2.18)."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    R = np.empty((3, 3))
    R[0, 0] = cpsi * cth
    R[0, 1] = -spsi * cphi + cpsi * sth * sphi
    R[0, 2] = spsi * sphi + cpsi * cphi * sth
    R[1, 0] = spsi * cth
    R[1, 1] = cpsi * cphi + sphi * sth * spsi
    R[1, 2] = -cpsi * sphi + sth * spsi * cphi
    R[2, 0] = -sth
    R[2, 1] = cth * sphi
    R[2, 2] = cth * cphi
    return R


@njit(cache=True)
def Tzyx(phi: float, theta: float) -> np.ndarray:  # noqa: N802
    """Euler-angle rate transformation, ``Theta_dot = T(Theta) omega`` (Fossen eq. 2.28).

    Singular at ``theta = +-90 deg`` (returns non-finite entries there).
    """
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, tth = math.cos(theta), math.tan(theta)
    T = np.zeros((3, 3))
    T[0, 0], T[0, 1], T[0, 2] = 1.0, sphi * tth, cphi * tth
    T[1, 1], T[1, 2] = cphi, -sphi
    T[2, 1], T[2, 2] = sphi / cth, cphi / cth
    return T


def eulerang(eta: np.ndarray) -> np.ndarray:
    """6-DOF transformation ``J(eta) = diag(R, T)`` of eq. 1a (Fossen eq. 2.40)."""
    J = np.zeros((6, 6))
    J[0:3, 0:3] = Rzyx(eta[3], eta[4], eta[5])
    J[3:6, 3:6] = Tzyx(eta[3], eta[4])
    return J


def ssa(angle):
    """Smallest signed angle: ``angle`` wrapped to [-pi, pi) (rad)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


# ---------------------------------------------------------------------- kinetics (Fossen)
def rigid_body_mass_matrix(v: Vehicle) -> np.ndarray:
    """Rigid-body mass matrix ``M_RB`` about the body origin (Fossen eq. 3.44)."""
    r_g = np.array([v.x_g, v.y_g, v.z_g])
    M = np.zeros((6, 6))
    M[0:3, 0:3] = v.m * np.eye(3)
    M[0:3, 3:6] = -v.m * Smtrx(r_g)
    M[3:6, 0:3] = v.m * Smtrx(r_g)
    M[3:6, 3:6] = np.diag([v.I_x, v.I_y, v.I_z])
    return M


def added_mass_matrix(v: Vehicle) -> np.ndarray:
    """Diagonal added-mass matrix ``M_A = -diag(X_udot, ..., N_rdot)``."""
    return -np.diag([v.X_udot, v.Y_vdot, v.Z_wdot, v.K_pdot, v.M_qdot, v.N_rdot])


def mass_matrix(v: Vehicle) -> np.ndarray:
    """Total mass matrix ``m_t = M_RB + M_A`` of eq. 1b (6x6, SI units)."""
    return rigid_body_mass_matrix(v) + added_mass_matrix(v)


@njit(cache=True)
def m2c(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Coriolis-centripetal matrix ``C(nu)`` from a mass matrix (Fossen eq. 3.46).

    Applied to ``M = M_RB + M_A`` it gives ``C_RB(nu_r) + C_A(nu_r)``, the term
    ``f_c(nu_r) = C(nu_r) nu_r`` of eq. 1b.
    """
    Ms = 0.5 * (M + M.T)
    dt_dnu1 = np.zeros(3)
    dt_dnu2 = np.zeros(3)
    for i in range(3):
        for j in range(6):
            dt_dnu1[i] += Ms[i, j] * nu[j]
            dt_dnu2[i] += Ms[i + 3, j] * nu[j]
    S1 = Smtrx(dt_dnu1)
    C = np.zeros((6, 6))
    C[0:3, 3:6] = -S1
    C[3:6, 0:3] = -S1
    C[3:6, 3:6] = -Smtrx(dt_dnu2)
    return C


def damping_matrix(v: Vehicle) -> np.ndarray:
    """Linear diagonal damping ``f_h = diag(X_u, Y_v, Z_w, K_p, M_q, N_r)`` of eq. 1b."""
    return np.diag([v.X_u, v.Y_v, v.Z_w, v.K_p, v.M_q, v.N_r])


@njit(cache=True)
def _gvect(W: float, B: float, r_g: np.ndarray, r_b: np.ndarray, phi: float,
           theta: float) -> np.ndarray:
    """Compiled body of :func:`gvect`."""
    sth, cth = math.sin(theta), math.cos(theta)
    sphi, cphi = math.sin(phi), math.cos(phi)
    xg, yg, zg = r_g[0], r_g[1], r_g[2]
    xb, yb, zb = r_b[0], r_b[1], r_b[2]
    g = np.empty(6)
    g[0] = (W - B) * sth
    g[1] = -(W - B) * cth * sphi
    g[2] = -(W - B) * cth * cphi
    g[3] = -(yg * W - yb * B) * cth * cphi + (zg * W - zb * B) * cth * sphi
    g[4] = (zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cphi
    g[5] = -(xg * W - xb * B) * cth * sphi - (yg * W - yb * B) * sth
    return g


def gvect(v: Vehicle, eta: np.ndarray) -> np.ndarray:
    """Restoring forces and moments ``g(eta)`` (``f_g`` of eq. 1b; Fossen eq. 4.6).

    Returns
    -------
    numpy.ndarray
        ``[X, Y, Z, K, M, N]`` in N and N m, on the left-hand side of eq. 1b.
    """
    return _gvect(v.W, v.B, v.r_g, v.r_b, float(eta[3]), float(eta[4]))


def thrust_allocation_matrix(v: Vehicle) -> np.ndarray:
    """Thruster allocation of eq. 2: ``tau = B T`` with ``T = [T1, T2, T3, T4]`` (N).

    ``tau = [T1 + T2, 0, T3 + T4, 0, l_1 (T3 - T4), l_2 (T1 - T2)]``.
    """
    return np.array([
        [1.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 1.0],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, v.l_1, -v.l_1],
        [v.l_2, -v.l_2, 0.0, 0.0]])


def thruster_power(v: Vehicle, thrusts) -> np.ndarray:
    """Eq. 3: power of each thruster ``h_p(T) = alpha T^2`` (W)."""
    thrusts = np.asarray(thrusts, dtype=float)
    return v.alpha * thrusts * thrusts


def saturate(v: Vehicle, thrusts) -> np.ndarray:
    """Thrusts clipped to ``[-T_max, T_max]`` (N): what the thrusters actually deliver."""
    return _saturate(np.asarray(thrusts, dtype=float), v.T_max)


@njit(cache=True)
def _saturate(thrusts, t_max):
    """Compiled body of :func:`saturate` (``np.clip`` costs ~10 us on 4 numbers)."""
    out = np.empty_like(thrusts)
    for i in range(thrusts.shape[0]):
        out[i] = min(max(thrusts[i], -t_max), t_max)
    return out


@njit(cache=True)
def _relative_acceleration(M, M_inv, D, W, B, r_g, r_b, eta, nu_r, tau):
    """Compiled body of :func:`relative_acceleration`.

    Written with scalar loops (no temporaries, no BLAS calls for 6x6 products), which makes
    it about 10x faster than the matrix form; ``tests/test_vehicle.py`` checks it against
    ``m2c``, ``gvect`` and a dense solve. ``C(nu) nu = [nu2 x d1, nu1 x d1 + nu2 x d2]`` with
    ``[d1; d2] = sym(M) nu`` (Fossen eq. 3.46).
    """
    d = np.zeros(6)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += 0.5 * (M[i, j] + M[j, i]) * nu_r[j]
        d[i] = acc
    u, v, w, p, q, r = nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]
    cn = np.empty(6)
    cn[0] = q * d[2] - r * d[1]
    cn[1] = r * d[0] - p * d[2]
    cn[2] = p * d[1] - q * d[0]
    cn[3] = v * d[2] - w * d[1] + q * d[5] - r * d[4]
    cn[4] = w * d[0] - u * d[2] + r * d[3] - p * d[5]
    cn[5] = u * d[1] - v * d[0] + p * d[4] - q * d[3]
    g = _gvect(W, B, r_g, r_b, eta[3], eta[4])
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
    return _relative_acceleration(*v.plant_arrays[:7], np.asarray(eta, dtype=float),
                                  np.asarray(nu_r, dtype=float), np.asarray(tau, dtype=float))


@njit(cache=True)
def _state_derivative(M, M_inv, D, W, B, r_g, r_b, alloc, x, thrusts, current_ned):
    """Compiled body of :func:`state_derivative` (eq. 1)."""
    eta = x[0:6]
    nu_r = x[6:12]
    R = Rzyx(eta[3], eta[4], eta[5])
    T = Tzyx(eta[3], eta[4])
    tau = np.zeros(6)
    for i in range(6):
        for j in range(4):
            tau[i] += alloc[i, j] * thrusts[j]
    out = np.empty(12)
    for i in range(3):
        out[i] = (R[i, 0] * nu_r[0] + R[i, 1] * nu_r[1] + R[i, 2] * nu_r[2]
                  + current_ned[i])
        out[i + 3] = T[i, 0] * nu_r[3] + T[i, 1] * nu_r[4] + T[i, 2] * nu_r[5]
    out[6:12] = _relative_acceleration(M, M_inv, D, W, B, r_g, r_b, eta, nu_r, tau)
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
    return _state_derivative(*v.plant_arrays, np.asarray(x, dtype=float),
                             np.asarray(thrusts, dtype=float),
                             np.asarray(current_ned, dtype=float))


@njit(cache=True)
def rk4_plant_step(M, M_inv, D, W, B, r_g, r_b, alloc, x, thrusts, current_ned, dt, substeps):
    """Integrate eq. 1 over ``dt`` (s) with thrusts and current held, RK4 in ``substeps``.

    Arguments after ``alloc`` as in :func:`state_derivative`; the first eight are
    :attr:`Vehicle.plant_arrays`.
    """
    h = dt / substeps
    for _ in range(substeps):
        k1 = _state_derivative(M, M_inv, D, W, B, r_g, r_b, alloc, x, thrusts, current_ned)
        k2 = _state_derivative(M, M_inv, D, W, B, r_g, r_b, alloc, x + 0.5 * h * k1, thrusts,
                               current_ned)
        k3 = _state_derivative(M, M_inv, D, W, B, r_g, r_b, alloc, x + 0.5 * h * k2, thrusts,
                               current_ned)
        k4 = _state_derivative(M, M_inv, D, W, B, r_g, r_b, alloc, x + h * k3, thrusts,
                               current_ned)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def free_ascent_speed(v: Vehicle) -> float:
    """Steady heave ``w = -(B - W) / Z_w`` (m/s) with all thrusters off in still water."""
    return -(v.B - v.W) / v.Z_w
