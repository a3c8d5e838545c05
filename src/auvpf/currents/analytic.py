"""Analytic current fields: constant, tidal, depth shear, cylinder wake, Gauss-Markov, sums.

A current field gives the earth-frame current ``V_c = [V_c^x, V_c^y, V_c^z]`` (m/s, NED: north,
east, down) at a position ``p`` (m, NED, in the mission frame) and time ``t`` (s since the
mission start), with its spatial Jacobian ``dV_i/dx_j`` (1/s) and partial time derivative
``dV/dt`` (m/s^2): the plant needs the material derivative ``dV/dt + (grad V) p_dot``.

The paper assumes the current is (i) constant -- the same everywhere and always --, (ii)
irrotational and horizontal (no vertical component). Each class says which of these it keeps.
Every field is a frozen dataclass validated at construction (:class:`~auvpf.inputs.InputError`
naming the field, with the file's names: ``describe()`` returns the file's layout).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np
from numba import njit

from ..inputs import InputError, as_finite_float, check_keys, describe, parse_finite_float
from . import form as _form
from ._common import as_positive, as_vector, errors_from, zeros_gradient


@runtime_checkable
class CurrentField(Protocol):
    """Anything that gives the earth-frame current, its gradient and time derivative.

    All positions are m in the mission's NED frame (x north, y east, z down = depth), times
    are s since the mission start, velocities m/s in NED.
    """

    #: True only for a field that is the same everywhere and always (the plant then holds
    #: the current over a control period).
    is_constant: bool

    def velocity(self, position: np.ndarray, t: float) -> np.ndarray:
        """Current ``[V_c^x, V_c^y, V_c^z]`` (m/s, NED) at ``position`` (m) and ``t`` (s).

        NaN where there is no water (inside a structure, on land, outside a gridded file).
        """
        ...

    def gradient(self, position: np.ndarray, t: float) -> np.ndarray:
        """Spatial Jacobian ``J[i, j] = dV_i / dx_j`` (1/s, NED), shape ``(3, 3)``."""
        ...

    def time_derivative(self, position: np.ndarray, t: float) -> np.ndarray:
        """Partial time derivative ``dV/dt`` at a fixed point (m/s^2, NED), shape ``(3,)``."""
        ...

    def describe(self) -> dict:
        """The field as JSON-able data (``kind`` and parameters) for ``summary.json``."""
        ...

    # Optional: ``sampler(until_s) -> FieldSampler | None``, the field's compiled form
    # (:mod:`auvpf.currents.sampler`); a field without it is sampled in Python by the plant.


# ---------------------------------------------------------------------- constant
@dataclass(frozen=True)
class ConstantCurrent:
    """Constant, irrotational current (the paper's assumptions i-ii; horizontal iff vz = 0).

    Parameters
    ----------
    vx, vy : float
        North and east components ``V_c^x, V_c^y`` (m/s).
    vz : float
        Down component ``V_c^z`` (m/s); 0 (the paper's horizontal current) by default.
    """

    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    _compiled: list = field(default_factory=list, init=False, repr=False, compare=False)
    kind: ClassVar[str] = "constant"
    #: The same everywhere and always: lets the plant use its compiled integrator.
    is_constant: ClassVar[bool] = True

    def __post_init__(self):
        # numbers only (no booleans, no strings), finite; stored as Python floats
        for name in ("vx", "vy", "vz"):
            object.__setattr__(self, name,
                               as_finite_float(getattr(self, name), "ConstantCurrent", name))

    def velocity(self, position: np.ndarray, t: float) -> np.ndarray:
        """The same ``[vx, vy, vz]`` (m/s, NED) everywhere and always."""
        return np.array([self.vx, self.vy, self.vz])

    def gradient(self, position: np.ndarray, t: float) -> np.ndarray:
        """Zero (uniform in space), 1/s."""
        return zeros_gradient()

    def time_derivative(self, position: np.ndarray, t: float) -> np.ndarray:
        """Zero (steady), m/s^2."""
        return np.zeros(3)

    def describe(self) -> dict:
        """The field as data (``summary.json``): kind and velocity (m/s, NED)."""
        return {"kind": self.kind, "velocity_mps": [self.vx, self.vy, self.vz]}

    def sampler(self, until_s: float = 0.0) -> _form.FieldSampler:
        """The compiled form (:mod:`auvpf.currents.sampler`): held by the plant."""
        return _form.memo_sampler(self._compiled, until_s, self._build_sampler)

    def _build_sampler(self, until_s: float) -> _form.FieldSampler:
        return _form.analytic_sampler(
            _form.KIND_CONSTANT, _form.pack_constant((self.vx, self.vy, self.vz)),
            constant=True)

    @property
    def speed(self) -> float:
        """Horizontal magnitude ``U_c`` (m/s)."""
        return math.hypot(self.vx, self.vy)


def parse_current(text: str, source: str = "--current") -> ConstantCurrent:
    """Parse ``"VX,VY"`` (m/s, north and east) into a :class:`ConstantCurrent`.

    Raises
    ------
    InputError
        Not two comma-separated parts, or a part that is not a finite number (the error
        quotes the part as given, e.g. ``'1e400'``).
    """
    if not isinstance(text, str):
        raise InputError(source, "", f"expected VX,VY in m/s, got {describe(text)}")
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2:
        raise InputError(source, "", f"expected VX,VY in m/s (two numbers separated by a "
                                     f"comma), got {describe(text)}")
    vx, vy = (parse_finite_float(part, source, name)
              for name, part in zip(("VX", "VY"), parts, strict=True))
    return ConstantCurrent(vx, vy)


# ---------------------------------------------------------------------- tidal
@dataclass(frozen=True)
class TidalConstituent:
    """One harmonic of a tidal current: ``amplitude * cos(2 pi t / period + phase)``.

    Parameters
    ----------
    amplitude_mps : sequence of 3 floats
        Amplitude per NED component (m/s); a sign flips the component's phase.
    period_s : float
        Period (s, > 0), e.g. 44714.0 for M2 (12.42 h), 43200.0 for S2.
    phase_deg : float
        Phase at ``t = 0`` (deg).
    """

    amplitude_mps: tuple[float, float, float]
    period_s: float
    phase_deg: float = 0.0

    def __post_init__(self):
        src = "TidalConstituent"
        object.__setattr__(self, "amplitude_mps",
                           as_vector(self.amplitude_mps, (3,), src, "amplitude_mps"))
        object.__setattr__(self, "period_s", as_positive(self.period_s, src, "period_s"))
        object.__setattr__(self, "phase_deg", as_finite_float(self.phase_deg, src, "phase_deg"))

    def describe(self) -> dict:
        return {"amplitude_mps": list(self.amplitude_mps), "period_s": self.period_s,
                "phase_deg": self.phase_deg}


@dataclass(frozen=True)
class TidalCurrent:
    """Tidal current, uniform in space: ``V(t) = mean + sum_k A_k cos(2 pi t / T_k + phi_k)``.

    Irrotational (uniform in space: zero Jacobian) but not constant (varies in time);
    horizontal iff the down components of the mean and all amplitudes are zero.

    Parameters
    ----------
    mean_mps : sequence of 3 floats
        Residual (mean) current, NED (m/s).
    constituents : sequence of TidalConstituent, mappings or tuples
        The harmonics; a mapping ``{amplitude_mps, period_s, phase_deg}`` or a tuple
        ``(amplitude_mps, period_s[, phase_deg])`` is accepted.
    """

    mean_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    constituents: tuple[TidalConstituent, ...] = ()
    _harmonics: tuple = field(default=(), init=False, repr=False, compare=False)
    _compiled: list = field(default_factory=list, init=False, repr=False, compare=False)
    kind: ClassVar[str] = "tidal"
    is_constant: ClassVar[bool] = False

    def __post_init__(self):
        src = "TidalCurrent"
        object.__setattr__(self, "mean_mps", as_vector(self.mean_mps, (3,), src, "mean_mps"))
        if not isinstance(self.constituents, list | tuple):
            raise InputError(src, "constituents", f"expected a list of constituents, got "
                                                  f"{describe(self.constituents)}")
        out = []
        for i, c in enumerate(self.constituents):
            with errors_from(src, f"constituents[{i}]."):
                if isinstance(c, dict):
                    c = _constituent_from_mapping(c)
                elif isinstance(c, list | tuple) and len(c) in (2, 3):
                    c = TidalConstituent(*c)  # (amplitude_mps, period_s[, phase_deg])
            if not isinstance(c, TidalConstituent):
                raise InputError(src, f"constituents[{i}]", f"expected a constituent "
                                 f"(amplitude_mps, period_s, phase_deg), got {describe(c)}")
            out.append(c)
        object.__setattr__(self, "constituents", tuple(out))
        amp = np.array([c.amplitude_mps for c in out], dtype=float).reshape(-1, 3)
        omega = np.array([2.0 * math.pi / c.period_s for c in out], dtype=float)
        phase = np.radians(np.array([c.phase_deg for c in out], dtype=float))
        for a in (amp, omega, phase):
            a.flags.writeable = False
        object.__setattr__(self, "_harmonics", (amp, omega, phase))

    def _arrays(self):
        """Amplitudes ``(k, 3)`` (m/s), angular frequencies ``(k,)`` (rad/s), phases (rad)."""
        return self._harmonics

    def velocity(self, position: np.ndarray, t: float) -> np.ndarray:
        """``mean + sum A cos(omega t + phi)`` (m/s, NED), the same at every position."""
        amp, omega, phase = self._arrays()
        return np.asarray(self.mean_mps) + np.cos(omega * t + phase) @ amp

    def gradient(self, position: np.ndarray, t: float) -> np.ndarray:
        """Zero (uniform in space), 1/s."""
        return zeros_gradient()

    def time_derivative(self, position: np.ndarray, t: float) -> np.ndarray:
        """``-sum A omega sin(omega t + phi)`` (m/s^2, NED) with ``omega = 2 pi / T``."""
        amp, omega, phase = self._arrays()
        return -(omega * np.sin(omega * t + phase)) @ amp

    def describe(self) -> dict:
        return {"kind": self.kind, "mean_mps": list(self.mean_mps),
                "constituents": [c.describe() for c in self.constituents]}

    def sampler(self, until_s: float = 0.0) -> _form.FieldSampler:
        """The compiled form (:mod:`auvpf.currents.sampler`)."""
        return _form.memo_sampler(self._compiled, until_s, self._build_sampler)

    def _build_sampler(self, until_s: float) -> _form.FieldSampler:
        return _form.analytic_sampler(
            _form.KIND_TIDAL, _form.pack_tidal(self.mean_mps, *self._arrays()))


_CONSTITUENT_KEYS = frozenset({"amplitude_mps", "period_s", "phase_deg"})


def _constituent_from_mapping(m: dict) -> TidalConstituent:
    check_keys(m, _CONSTITUENT_KEYS, "TidalConstituent")
    for key in ("amplitude_mps", "period_s"):
        if key not in m:
            raise InputError("TidalConstituent", key, "missing")
    return TidalConstituent(**m)


# ---------------------------------------------------------------------- depth shear
@dataclass(frozen=True)
class ShearCurrent:
    """Steady current that varies with depth only, between a surface and a bottom value.

    With ``s`` the depth fraction and ``D = depth_m``:

    * ``linear``: ``V(z) = V_s + (V_b - V_s) z / D``;
    * ``power`` (the 1/7 law of a boundary layer, height above the bottom ``D - z``):
      ``V(z) = V_b + (V_s - V_b) ((D - z) / D) ** exponent``; its shear diverges at the
      bottom (``dV/dz ~ (D - z) ** (exponent - 1)``), as the law does.

    Above the surface (``z < 0``) the surface value is held; at and below ``z = D`` the bottom
    value is held (zero gradient there). Steady, not uniform, and *rotational* (a horizontal
    current that varies with depth has vorticity ``dV_x/dz``, ``dV_y/dz``): it breaks the
    paper's assumptions (i) and (ii) except for ``V_s = V_b``; horizontal iff both down
    components are zero (a depth-varying down component also has divergence ``dV_z/dz``).

    Parameters
    ----------
    profile : {"linear", "power"}
    surface_mps, bottom_mps : sequence of 3 floats
        Current at ``z = 0`` and at ``z = depth_m`` (m/s, NED).
    depth_m : float
        Depth of the bottom value (m, > 0).
    exponent : float or None
        Power-law exponent (> 0), only for ``power``; default 1/7.
    """

    profile: str
    surface_mps: tuple[float, float, float]
    bottom_mps: tuple[float, float, float]
    depth_m: float
    exponent: float | None = None
    _compiled: list = field(default_factory=list, init=False, repr=False, compare=False)
    kind: ClassVar[str] = "shear"
    is_constant: ClassVar[bool] = False

    def __post_init__(self):
        src = "ShearCurrent"
        if self.profile not in ("linear", "power"):
            raise InputError(src, "profile",
                             f"expected 'linear' or 'power', got {describe(self.profile)}")
        for name in ("surface_mps", "bottom_mps"):
            object.__setattr__(self, name, as_vector(getattr(self, name), (3,), src, name))
        object.__setattr__(self, "depth_m", as_positive(self.depth_m, src, "depth_m"))
        if self.profile == "linear":
            if self.exponent is not None:
                raise InputError(src, "exponent", "only for profile 'power' (a linear "
                                                  "profile has no exponent)")
        else:
            exponent = 1.0 / 7.0 if self.exponent is None else self.exponent
            object.__setattr__(self, "exponent", as_positive(exponent, src, "exponent"))

    def _shape(self, z: float) -> tuple[float, float]:
        """Weight ``f(z)`` of ``V_s - V_b`` in ``V = V_b + (V_s - V_b) f`` and ``df/dz``."""
        D = self.depth_m
        if z <= 0.0:
            return 1.0, 0.0
        if z >= D:
            return 0.0, 0.0
        if self.profile == "linear":
            return 1.0 - z / D, -1.0 / D
        h = (D - z) / D
        return h ** self.exponent, -self.exponent * h ** (self.exponent - 1.0) / D

    def velocity(self, position: np.ndarray, t: float) -> np.ndarray:
        f, _ = self._shape(float(position[2]))
        vs, vb = np.asarray(self.surface_mps), np.asarray(self.bottom_mps)
        return vb + (vs - vb) * f

    def gradient(self, position: np.ndarray, t: float) -> np.ndarray:
        """Only the depth column is non-zero: ``J[:, 2] = dV/dz`` (1/s)."""
        _, df = self._shape(float(position[2]))
        J = zeros_gradient()
        J[:, 2] = (np.asarray(self.surface_mps) - np.asarray(self.bottom_mps)) * df
        return J

    def time_derivative(self, position: np.ndarray, t: float) -> np.ndarray:
        """Zero (steady), m/s^2."""
        return np.zeros(3)

    def describe(self) -> dict:
        out = {"kind": self.kind, "profile": self.profile,
               "surface_mps": list(self.surface_mps), "bottom_mps": list(self.bottom_mps),
               "depth_m": self.depth_m}
        if self.profile == "power":
            out["exponent"] = self.exponent
        return out

    def sampler(self, until_s: float = 0.0) -> _form.FieldSampler:
        """The compiled form (:mod:`auvpf.currents.sampler`)."""
        return _form.memo_sampler(self._compiled, until_s, self._build_sampler)

    def _build_sampler(self, until_s: float) -> _form.FieldSampler:
        power = self.profile == "power"
        return _form.analytic_sampler(
            _form.KIND_SHEAR, _form.pack_shear(power, self.depth_m,
                                                     self.exponent if power else 0.0,
                                                     self.surface_mps, self.bottom_mps))


# ---------------------------------------------------------------------- cylinder
@dataclass(frozen=True)
class CylinderFlow:
    r"""Steady 2-D potential flow around a vertical cylinder (a pile, a monopile, a pier).

    Exact, irrotational, divergence-free, horizontal and steady, but not uniform: the paper's
    assumption (ii) holds, (i) does not.

    Derivation. In the horizontal plane take the complex coordinate ``zeta = dx + i dy`` with
    ``dx = x - c_x`` north and ``dy = y - c_y`` east of the axis (any Cartesian pair works: the
    potential-flow solution is the same under the reflection between a left- and a right-
    handed plane), and the free stream ``W = U_x + i U_y``. The complex potential of a uniform
    stream past a circle of radius ``a`` (Milne-Thomson circle theorem) is
    ``w(zeta) = conj(W) zeta + W a^2 / zeta``; its derivative is the conjugate velocity,

    .. math:: V_x - i V_y = \overline{W} - W a^2 / \zeta^2 .

    With ``r^2 = dx^2 + dy^2``, ``cos 2 theta = (dx^2 - dy^2) / r^2`` and
    ``sin 2 theta = 2 dx dy / r^2`` (``theta`` from north towards east) this is

    .. math::
        V_x = U_x - \frac{a^2}{r^2} (U_x \cos 2\theta + U_y \sin 2\theta), \quad
        V_y = U_y + \frac{a^2}{r^2} (U_y \cos 2\theta - U_x \sin 2\theta), \quad V_z = 0,

    which for a stream along x is the textbook ``U (1 - a^2/r^2 cos 2 theta,
    -a^2/r^2 sin 2 theta)``. ``V -> W`` far away; on ``r = a`` the radial component
    ``V . (dx, dy) / r`` is zero (no flow through the wall). The Jacobian comes from the
    analytic derivative ``d(V_x - i V_y)/d zeta = 2 W a^2 / zeta^3 = A + i B``: by the
    Cauchy-Riemann equations ``dV_x/dx = A = -dV_y/dy`` (no divergence) and
    ``dV_x/dy = dV_y/dx = -B`` (no curl). Nothing depends on depth.

    Inside the cylinder (``r < a``, less a relative 1e-12 so that points computed on the wall
    count as water) there is no water: every method returns NaN there (the run ends with
    that reason).

    Parameters
    ----------
    free_stream_mps : sequence of 2 floats
        ``(U_x, U_y)``, north and east, far from the cylinder (m/s).
    center_m : sequence of 2 floats
        Axis position ``(c_x, c_y)``, north and east in the mission frame (m).
    radius_m : float
        Radius ``a`` (m, > 0).
    """

    free_stream_mps: tuple[float, float]
    center_m: tuple[float, float]
    radius_m: float
    _compiled: list = field(default_factory=list, init=False, repr=False, compare=False)
    kind: ClassVar[str] = "cylinder"
    is_constant: ClassVar[bool] = False

    def __post_init__(self):
        src = "CylinderFlow"
        for name in ("free_stream_mps", "center_m"):
            object.__setattr__(self, name, as_vector(getattr(self, name), (2,), src, name))
        object.__setattr__(self, "radius_m", as_positive(self.radius_m, src, "radius_m"))

    def _zeta(self, position) -> complex | None:
        zeta = complex(float(position[0]) - self.center_m[0],
                       float(position[1]) - self.center_m[1])
        return None if abs(zeta) < self.radius_m * (1.0 - 1e-12) else zeta

    def velocity(self, position: np.ndarray, t: float) -> np.ndarray:
        zeta = self._zeta(position)
        if zeta is None:
            return np.full(3, np.nan)
        W = complex(*self.free_stream_mps)
        conj_v = W.conjugate() - W * self.radius_m ** 2 / zeta ** 2  # V_x - i V_y
        return np.array([conj_v.real, -conj_v.imag, 0.0])

    def gradient(self, position: np.ndarray, t: float) -> np.ndarray:
        zeta = self._zeta(position)
        if zeta is None:
            return np.full((3, 3), np.nan)
        W = complex(*self.free_stream_mps)
        d = 2.0 * W * self.radius_m ** 2 / zeta ** 3  # d(V_x - i V_y)/d zeta = A + i B
        J = zeros_gradient()
        J[0, 0], J[0, 1] = d.real, -d.imag
        J[1, 0], J[1, 1] = -d.imag, -d.real
        return J

    def time_derivative(self, position: np.ndarray, t: float) -> np.ndarray:
        """Zero (steady) in the water, NaN inside the cylinder."""
        return np.zeros(3) if self._zeta(position) is not None else np.full(3, np.nan)

    def describe(self) -> dict:
        return {"kind": self.kind, "free_stream_mps": list(self.free_stream_mps),
                "center_m": list(self.center_m), "radius_m": self.radius_m}

    def sampler(self, until_s: float = 0.0) -> _form.FieldSampler:
        """The compiled form (:mod:`auvpf.currents.sampler`); NaN inside the cylinder."""
        return _form.memo_sampler(self._compiled, until_s, self._build_sampler)

    def _build_sampler(self, until_s: float) -> _form.FieldSampler:
        return _form.analytic_sampler(
            _form.KIND_CYLINDER, _form.pack_cylinder(self.free_stream_mps, self.center_m,
                                                           self.radius_m))


# ---------------------------------------------------------------------- Gauss-Markov
#: Time steps per lazily generated block of a Gauss-Markov series.
GAUSS_MARKOV_BLOCK = 4096
#: Most blocks generated (about 100 MB; 48 days at ``dt_s = 1``): a guard against a query at
#: an absurd time filling the memory.
GAUSS_MARKOV_MAX_BLOCKS = 1024
#: Smallest grid step (s): the plant's integration step (0.1 s control period / 4 RK4
#: substeps), below which the simulation does not resolve the series; the longest series,
#: ``GAUSS_MARKOV_BLOCK * GAUSS_MARKOV_MAX_BLOCKS`` steps, then still covers the longest run
#: a command allows (1e5 s).
GAUSS_MARKOV_MIN_DT_S = 0.025


@njit(cache=True)
def gauss_markov_series(start, phi, scale, w):
    """A first-order Gauss-Markov process on a time grid, exactly discretised.

    ``dx/dt = -x / tau + noise`` sampled every ``h`` seconds is exactly
    ``x_{k+1} = phi x_k + sigma sqrt(1 - phi^2) w_k`` with ``phi = exp(-h / tau)`` and
    ``w_k ~ N(0, 1)``; this is that recursion, ``x_{k+1} = phi x_k + w_k scale`` per component,
    the one home of the step for :class:`GaussMarkovCurrent` and for the disturbances of
    :mod:`auvpf.studies.uncertainty`.

    The callers draw ``w`` and compute ``scale`` themselves, and the two do it differently on
    purpose (each way is what the published numbers were made with; they agree to
    rounding): :class:`GaussMarkovCurrent` runs the process in m/s with
    ``scale = sigma sqrt(1 - phi^2)`` and ``start = x_0 = sigma w``; the study's
    :class:`~auvpf.studies.uncertainty.GaussMarkovSequence` runs a unit process
    (``sigma = 1``, scaled afterwards) with ``scale = sqrt(-expm1(-2 h / tau))`` and
    ``start = x_{-1} = w``. Both are stationary from the start.

    Parameters
    ----------
    start : numpy.ndarray (d,)
        ``x_0`` (the state's units).
    phi : float
        ``exp(-h / tau)``, in ``[0, 1)``.
    scale : numpy.ndarray (d,)
        Innovation gain of each component (the state's units).
    w : numpy.ndarray (n, d)
        Standard normal draws ``w_0 .. w_{n-1}``.

    Returns
    -------
    numpy.ndarray (n + 1, d)
        ``x_0 .. x_n``.
    """
    n, d = w.shape
    out = np.empty((n + 1, d))
    out[0, :] = start
    for k in range(n):
        for j in range(d):
            out[k + 1, j] = phi * out[k, j] + w[k, j] * scale[j]
    return out


@dataclass(frozen=True)
class GaussMarkovCurrent:
    """First-order Gauss-Markov (Ornstein-Uhlenbeck) current, uniform in space.

    ``dV'/dt = -V'/tau + w`` with stationary standard deviation ``sigma`` per component,
    sampled exactly on the grid ``t_k = k dt`` (:func:`gauss_markov_series`):
    ``V'_{k+1} = phi V'_k + sigma sqrt(1 - phi^2) eps_k`` with ``phi = exp(-dt / tau)``,
    ``eps_k ~ N(0, 1)`` and ``V'_0 ~ N(0, sigma^2)`` (stationary from the start).
    ``V(t) = mean + V'(t)``, linear between the grid points (the variance between points is a
    little lower, by at most ``(1 - phi) / 2``); before ``t = 0`` the first value is held.

    The series is generated lazily in blocks of :data:`GAUSS_MARKOV_BLOCK` steps, at most
    :data:`GAUSS_MARKOV_MAX_BLOCKS` of them (:attr:`series_s` seconds; after that the last value
    is held, and :meth:`check_covers` refuses a mission longer than the series); block ``b``
    draws its innovations from ``SeedSequence(seed, spawn_key=(b,))`` and starts from the end
    of block ``b - 1``, so the same seed gives the same series whatever the order of the
    queries. The generated blocks are a memo of that deterministic series, not state.

    Uniform in space, so irrotational (zero Jacobian), but not constant; horizontal iff the
    down components of ``mean_mps`` and ``sigma_mps`` are zero. ``time_derivative`` is the
    slope of the linear piece that contains ``t`` (the right one at a grid point).

    Parameters
    ----------
    mean_mps, sigma_mps : sequence of 3 floats
        Mean and stationary standard deviation (>= 0) per NED component (m/s).
    time_constant_s : float
        Correlation time ``tau`` (s, > 0): the autocorrelation at lag ``L`` is ``exp(-L/tau)``.
    seed : int
        Seed (>= 0) of the series.
    dt_s : float
        Grid step (s, >= :data:`GAUSS_MARKOV_MIN_DT_S`), 1 s by default.
    """

    mean_mps: tuple[float, float, float]
    sigma_mps: tuple[float, float, float]
    time_constant_s: float
    seed: int
    dt_s: float = 1.0
    _blocks: list = field(default_factory=list, init=False, repr=False, compare=False)
    _compiled: list = field(default_factory=list, init=False, repr=False, compare=False)
    kind: ClassVar[str] = "gauss_markov"
    is_constant: ClassVar[bool] = False

    def __post_init__(self):
        src = "GaussMarkovCurrent"
        object.__setattr__(self, "mean_mps", as_vector(self.mean_mps, (3,), src, "mean_mps"))
        sigma = as_vector(self.sigma_mps, (3,), src, "sigma_mps")
        for i, s in enumerate(sigma):
            as_positive(s, src, f"sigma_mps[{i}]", allow_zero=True)
        object.__setattr__(self, "sigma_mps", sigma)
        object.__setattr__(self, "time_constant_s",
                           as_positive(self.time_constant_s, src, "time_constant_s"))
        object.__setattr__(self, "dt_s", as_positive(self.dt_s, src, "dt_s"))
        if self.dt_s < GAUSS_MARKOV_MIN_DT_S:
            span = GAUSS_MARKOV_BLOCK * GAUSS_MARKOV_MAX_BLOCKS
            raise InputError(src, "dt_s", f"expected a grid step >= {GAUSS_MARKOV_MIN_DT_S:g} s "
                                          f"(the plant's integration step), got "
                                          f"{self.dt_s:g} s: a finer grid is not resolved, and "
                                          f"the series of at most {span} steps would end "
                                          f"after {span * self.dt_s:.6g} s, before a long run")
        seed = self.seed
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise InputError(src, "seed", f"expected an integer >= 0, got {describe(seed)}")
        object.__setattr__(self, "seed", int(seed))

    @property
    def series_s(self) -> float:
        """Length (s) of the longest series generated: ``MAX_BLOCKS * BLOCK * dt_s``."""
        return GAUSS_MARKOV_MAX_BLOCKS * GAUSS_MARKOV_BLOCK * self.dt_s

    def check_covers(self, bbox_ned_m=None, duration_s: float | None = None,
                     margin_m: float = 0.0, source: str | None = None) -> None:
        """Raise :class:`InputError` (field ``dt_s``) if the series is shorter than the
        mission's time limit ``duration_s`` (s); uniform in space, so any box is covered."""
        steps = GAUSS_MARKOV_MAX_BLOCKS * GAUSS_MARKOV_BLOCK
        if duration_s is not None and not duration_s < self.series_s:
            raise InputError(source or "GaussMarkovCurrent", "dt_s",
                             f"the series of {steps} steps of {self.dt_s:g} s covers "
                             f"{self.series_s:.6g} s, less than the mission's time limit of "
                             f"{duration_s:.6g} s; use dt_s >= {1.01 * duration_s / steps:.3g}")

    def _block(self, b: int) -> np.ndarray:
        """Deviations ``V'`` at the grid points ``b N .. (b + 1) N`` (``N + 1`` rows, m/s)."""
        while len(self._blocks) <= b:
            k = len(self._blocks)
            rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(k,)))
            sigma = np.asarray(self.sigma_mps)
            phi = math.exp(-self.dt_s / self.time_constant_s)
            if k == 0:
                start = sigma * rng.standard_normal(3)
            else:
                start = self._blocks[-1][-1]
            w = rng.standard_normal((GAUSS_MARKOV_BLOCK, 3))
            out = gauss_markov_series(np.asarray(start, dtype=float), phi,
                                      sigma * math.sqrt(1 - phi ** 2), w)
            out.flags.writeable = False
            self._blocks.append(out)
        return self._blocks[b]

    def _piece(self, t: float) -> tuple[np.ndarray, np.ndarray, float]:
        """Deviations at the grid points around ``t`` and the weight of the right one."""
        s = max(float(t), 0.0) / self.dt_s
        k = math.floor(s)
        b, i = divmod(k, GAUSS_MARKOV_BLOCK)
        if b >= GAUSS_MARKOV_MAX_BLOCKS:  # after the series: its last value held
            last = self._block(GAUSS_MARKOV_MAX_BLOCKS - 1)[-1]
            return last, last, 0.0
        block = self._block(b)
        return block[i], block[i + 1], s - k

    def velocity(self, position: np.ndarray, t: float) -> np.ndarray:
        if not math.isfinite(t):
            return np.full(3, np.nan)
        left, right, w = self._piece(t)
        return np.asarray(self.mean_mps) + (1.0 - w) * left + w * right

    def gradient(self, position: np.ndarray, t: float) -> np.ndarray:
        """Zero (uniform in space), 1/s."""
        return zeros_gradient()

    def time_derivative(self, position: np.ndarray, t: float) -> np.ndarray:
        """Slope of the linear piece at ``t`` (m/s^2); zero before ``t = 0``."""
        if not math.isfinite(t):
            return np.full(3, np.nan)
        if t < 0.0:
            return np.zeros(3)
        left, right, _ = self._piece(t)
        return (right - left) / self.dt_s

    def describe(self) -> dict:
        return {"kind": self.kind, "mean_mps": list(self.mean_mps),
                "sigma_mps": list(self.sigma_mps), "time_constant_s": self.time_constant_s,
                "seed": self.seed, "dt_s": self.dt_s}

    def sampler(self, until_s: float = 0.0) -> _form.FieldSampler:
        """The compiled form (:mod:`auvpf.currents.sampler`) for times ``t <= until_s`` (s):
        the series generated that far (the same blocks :meth:`velocity` uses), all of it
        past :attr:`series_s`."""
        return _form.memo_sampler(self._compiled, until_s, self._build_sampler)

    def _build_sampler(self, until_s: float) -> _form.FieldSampler:
        # a non-finite time samples as NaN anyway: no series is generated for it
        s = max(float(until_s), 0.0) / self.dt_s if math.isfinite(until_s) else 0.0
        blocks = GAUSS_MARKOV_MAX_BLOCKS if s >= GAUSS_MARKOV_BLOCK * GAUSS_MARKOV_MAX_BLOCKS \
            else int(s) // GAUSS_MARKOV_BLOCK + 1
        parts = [self._block(b)[:-1] for b in range(blocks - 1)]
        series = np.concatenate([*parts, self._block(blocks - 1)])
        covered = math.inf if blocks == GAUSS_MARKOV_MAX_BLOCKS \
            else blocks * GAUSS_MARKOV_BLOCK * self.dt_s
        return _form.analytic_sampler(
            _form.KIND_GAUSS_MARKOV, _form.pack_gauss_markov(self.mean_mps, self.dt_s,
                                                                   series), until_s=covered)


# ---------------------------------------------------------------------- sum
@dataclass(frozen=True)
class SumCurrent:
    """The sum of current fields (e.g. a tide plus a cylinder wake plus turbulence).

    Velocities, gradients and time derivatives add (NaN in any part is NaN in the sum). It
    keeps an assumption of the paper only if every part does; constant iff every part is.

    Parameters
    ----------
    fields : sequence of current fields
    """

    fields: tuple
    _compiled: list = field(default_factory=list, init=False, repr=False, compare=False)
    kind: ClassVar[str] = "sum"

    def __post_init__(self):
        if not isinstance(self.fields, list | tuple) or not self.fields:
            raise InputError("SumCurrent", "fields", f"expected a non-empty list of current "
                                                     f"fields, got {describe(self.fields)}")
        for i, f in enumerate(self.fields):
            missing = [m for m in ("velocity", "gradient", "time_derivative", "describe")
                       if not callable(getattr(f, m, None))]
            if missing:
                raise InputError("SumCurrent", f"fields[{i}]", f"expected a current field, "
                                 f"got {type(f).__name__} without {', '.join(missing)}")
        object.__setattr__(self, "fields", tuple(self.fields))

    @property
    def is_constant(self) -> bool:
        return all(getattr(f, "is_constant", False) for f in self.fields)

    def velocity(self, position: np.ndarray, t: float) -> np.ndarray:
        return sum((np.asarray(f.velocity(position, t), dtype=float) for f in self.fields),
                   np.zeros(3))

    def gradient(self, position: np.ndarray, t: float) -> np.ndarray:
        return sum((np.asarray(f.gradient(position, t), dtype=float) for f in self.fields),
                   np.zeros((3, 3)))

    def time_derivative(self, position: np.ndarray, t: float) -> np.ndarray:
        return sum((np.asarray(f.time_derivative(position, t), dtype=float)
                    for f in self.fields), np.zeros(3))

    def describe(self) -> dict:
        return {"kind": self.kind, "fields": [f.describe() for f in self.fields]}

    def sampler(self, until_s: float = 0.0) -> _form.FieldSampler | None:
        """The compiled form (:mod:`auvpf.currents.sampler`): the parts' samplers joined;
        None if a part has none (the sum is then sampled in Python)."""
        return _form.memo_sampler(self._compiled, until_s, self._build_sampler)

    def _build_sampler(self, until_s: float) -> _form.FieldSampler | None:
        parts = [_form.field_sampler(f, until_s) for f in self.fields]
        return None if any(p is None for p in parts) else _form.sum_sampler(parts)
