"""A tidal current along a channel of varying width (YAML kind ``channel_tide``).

The tide of a narrow channel runs along its axis and keeps its volume flux through each
cross-section: where the channel is half as wide, the current is twice as fast. With the axis
at heading ``chi`` (the direction of positive flow, rad from north) through the point
``p_0 = (x_0, y_0)``, the along-axis distance of a position is

    s = (x - x_0) cos chi + (y - y_0) sin chi,

and the current, the same at every depth and across the channel, is

    V = f(s) U(t) d,    d = (cos chi, sin chi, 0),    f(s) = w_ref / w(s),
    U(t) = U_0 + sum_k A_k cos(2 pi t / T_k + phi_k),

with ``w(s)`` the width, linear between the given stations and held beyond the first and last,
``w_ref`` the reference width at which ``U_0`` and the ``A_k`` are given (the first station's
by default). ``U(t)`` is the harmonic sum of :class:`~auvpf.currents.TidalCurrent` along the
axis (one home for the harmonics).

Its derivatives, used by the controller's kinematics and by the tests:

    dV_i/dx_j = f'(s) U(t) d_i d_j,    f'(s) = -w_ref w'(s) / w(s)^2,
    dV/dt     = f(s) U'(t) d.

The flow converges where the channel narrows (``div V = f' U != 0`` in the horizontal plane:
the banks, not resolved here, carry the rest of the continuity balance), so unlike the paper's
current it is neither uniform nor constant; it is horizontal and curl-free
(``dV_x/dy = dV_y/dx = f' U cos chi sin chi``). A channel too short or too straight for these
assumptions is better given as a NetCDF file from an ocean model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..inputs import InputError, as_finite_float, describe
from . import form as _form
from ._common import as_positive, as_vector, errors_from
from .analytic import TidalCurrent


@dataclass(frozen=True)
class ChannelTideCurrent:
    """Tidal current along a channel whose width varies along its axis (module docstring).

    Parameters
    ----------
    heading_deg : float
        ``chi``: direction of positive along-channel flow (deg clockwise from north).
    distance_m, width_m : sequence of floats
        Stations ``s`` along the axis (m from ``origin_m``, strictly increasing, at least two)
        and the channel's width there (m, > 0); linear between them, held beyond.
    mean_mps : float
        ``U_0``: residual along-channel current at the reference width (m/s).
    constituents : sequence of mappings
        Harmonics ``{amplitude_mps, period_s, phase_deg}`` of the along-channel current at the
        reference width; ``amplitude_mps`` is one number (m/s).
    origin_m : sequence of 2 floats
        ``p_0``: where ``s = 0`` (m, north and east in the mission frame).
    reference_width_m : float, optional
        ``w_ref`` (m, > 0); the first station's width by default.
    """

    heading_deg: float
    distance_m: tuple[float, ...]
    width_m: tuple[float, ...]
    mean_mps: float = 0.0
    constituents: tuple = ()
    origin_m: tuple[float, float] = (0.0, 0.0)
    reference_width_m: float | None = None
    _tide: TidalCurrent = field(default=None, init=False, repr=False, compare=False)
    _axis: tuple = field(default=(), init=False, repr=False, compare=False)
    _compiled: list = field(default_factory=list, init=False, repr=False, compare=False)
    kind: ClassVar[str] = "channel_tide"
    is_constant: ClassVar[bool] = False

    def __post_init__(self):
        src = "ChannelTideCurrent"
        heading = as_finite_float(self.heading_deg, src, "heading_deg")
        object.__setattr__(self, "heading_deg", heading)
        for name in ("distance_m", "width_m"):
            value = getattr(self, name)
            if isinstance(value, np.ndarray):
                value = value.tolist()
            if not isinstance(value, list | tuple) or len(value) < 2:
                raise InputError(src, name, f"expected a list of at least two numbers, got "
                                            f"{describe(value)}")
            object.__setattr__(self, name, tuple(as_finite_float(v, src, f"{name}[{i}]")
                                                 for i, v in enumerate(value)))
        if len(self.distance_m) != len(self.width_m):
            raise InputError(src, "width_m", f"expected one width per station "
                                             f"({len(self.distance_m)}), got "
                                             f"{len(self.width_m)}")
        for i in range(1, len(self.distance_m)):
            if not self.distance_m[i] > self.distance_m[i - 1]:
                raise InputError(src, f"distance_m[{i}]", f"expected stations strictly "
                                 f"increasing, got {self.distance_m[i]:g} after "
                                 f"{self.distance_m[i - 1]:g}")
        for i, w in enumerate(self.width_m):
            as_positive(w, src, f"width_m[{i}]")
        reference = self.width_m[0] if self.reference_width_m is None else \
            as_positive(self.reference_width_m, src, "reference_width_m")
        object.__setattr__(self, "reference_width_m", reference)
        object.__setattr__(self, "mean_mps", as_finite_float(self.mean_mps, src, "mean_mps"))
        object.__setattr__(self, "origin_m", as_vector(self.origin_m, (2,), src, "origin_m"))
        if not isinstance(self.constituents, list | tuple):
            raise InputError(src, "constituents", f"expected a list of constituents, got "
                                                  f"{describe(self.constituents)}")
        harmonics = []
        for i, c in enumerate(self.constituents):
            if not isinstance(c, dict):
                raise InputError(src, f"constituents[{i}]", f"expected a mapping "
                                 f"{{amplitude_mps, period_s, phase_deg}}, got {describe(c)}")
            c = dict(c)
            if "amplitude_mps" in c:
                c["amplitude_mps"] = [as_finite_float(c["amplitude_mps"], src,
                                                      f"constituents[{i}].amplitude_mps"),
                                      0.0, 0.0]
            harmonics.append(c)
        with errors_from(src):
            tide = TidalCurrent((self.mean_mps, 0.0, 0.0), harmonics)
        object.__setattr__(self, "constituents", tuple(
            {"amplitude_mps": c.amplitude_mps[0], "period_s": c.period_s,
             "phase_deg": c.phase_deg} for c in tide.constituents))
        object.__setattr__(self, "_tide", tide)
        chi = math.radians(heading)
        object.__setattr__(self, "_axis", (math.cos(chi), math.sin(chi)))

    def along_axis(self, position) -> float:
        """``s`` (m): the position's distance along the axis from ``origin_m``."""
        c, s = self._axis
        return (float(position[0]) - self.origin_m[0]) * c \
            + (float(position[1]) - self.origin_m[1]) * s

    def width_factor(self, s: float) -> tuple[float, float]:
        """``f(s) = w_ref / w(s)`` and ``f'(s)`` (1/m) at the along-axis distance ``s`` (m)."""
        d, w = self.distance_m, self.width_m
        if s <= d[0] or s >= d[-1]:
            width = w[0] if s <= d[0] else w[-1]
            return self.reference_width_m / width, 0.0
        i = int(np.searchsorted(d, s, side="right")) - 1
        slope = (w[i + 1] - w[i]) / (d[i + 1] - d[i])
        width = w[i] + slope * (s - d[i])
        return self.reference_width_m / width, -self.reference_width_m * slope / width ** 2

    def _direction(self) -> np.ndarray:
        c, s = self._axis
        return np.array([c, s, 0.0])

    def velocity(self, position: np.ndarray, t: float) -> np.ndarray:
        """``f(s) U(t) d`` (m/s, NED)."""
        f, _ = self.width_factor(self.along_axis(position))
        return f * float(self._tide.velocity(position, t)[0]) * self._direction()

    def gradient(self, position: np.ndarray, t: float) -> np.ndarray:
        """``J = f'(s) U(t) d d^T`` (1/s, NED)."""
        _, df = self.width_factor(self.along_axis(position))
        d = self._direction()
        return df * float(self._tide.velocity(position, t)[0]) * np.outer(d, d)

    def time_derivative(self, position: np.ndarray, t: float) -> np.ndarray:
        """``f(s) U'(t) d`` (m/s^2, NED)."""
        f, _ = self.width_factor(self.along_axis(position))
        return f * float(self._tide.time_derivative(position, t)[0]) * self._direction()

    def velocities(self, positions: np.ndarray, times: np.ndarray) -> np.ndarray:
        """:meth:`velocity` at every position and time at once, ``(P, T, 3)`` (m/s, NED).

        The field is separable, ``f(s) U(t) d``, so the planner's forecast of a whole path
        over a whole window costs one factor per position and one tide per time."""
        positions = np.asarray(positions, dtype=float).reshape(-1, 3)
        times = np.asarray(times, dtype=float).reshape(-1)
        f = np.array([self.width_factor(self.along_axis(p))[0] for p in positions])
        amp, omega, phase = self._tide._arrays()
        u = self.mean_mps + np.cos(np.outer(times, omega) + phase) @ amp[:, 0]
        return (f[:, None] * u[None, :])[:, :, None] * self._direction()

    def describe(self) -> dict:
        return {"kind": self.kind, "heading_deg": self.heading_deg,
                "distance_m": list(self.distance_m), "width_m": list(self.width_m),
                "reference_width_m": self.reference_width_m, "mean_mps": self.mean_mps,
                "constituents": [dict(c) for c in self.constituents],
                "origin_m": list(self.origin_m)}

    def sampler(self, until_s: float = 0.0) -> _form.FieldSampler:
        """The compiled form (:mod:`auvpf.currents.sampler`)."""
        return _form.memo_sampler(self._compiled, until_s, self._build_sampler)

    def _build_sampler(self, until_s: float) -> _form.FieldSampler:
        amp, omega, phase = self._tide._arrays()
        return _form.analytic_sampler(_form.KIND_CHANNEL, _form.pack_channel(
            self._axis, self.origin_m, self.reference_width_m, self.mean_mps, self.distance_m,
            self.width_m, amp[:, 0], omega, phase))
