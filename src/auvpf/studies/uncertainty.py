"""Uncertainty models of a sweep: what the controller is told differs from the truth.

The paper assumes perfect knowledge of the current, the position and the vehicle. Three
models relax that, each on the controller's side only (the plant, the waypoint switching and
the metrics keep the truth):

* :class:`EstimatedCurrent` -- current-estimate error: the controller sees the true current
  plus a bias drawn once per run (north and east, each ``N(0, bias_mps^2)``) plus first-order
  Gauss-Markov noise (``noise_mps``, ``time_constant_s``). A current field
  (``velocity(position, t)``), passed to :func:`auvpf.simulation.simulate` as
  ``current_estimate``.
* :class:`NoisyNavigation` -- navigation error: the controller sees the position plus a
  Gauss-Markov drift (north and east ``noise_m``, depth ``depth_noise_m``, one
  ``time_constant_s``) plus optional white noise (north and east, ``white_m``). Passed to
  :func:`~auvpf.simulation.simulate` as ``navigation``.
* ``sensors`` -- a sensor suite (:mod:`auvpf.sensors`, a built-in name or a file): the
  controller runs on the navigation filter's estimates of the state and of the current
  (:class:`auvpf.navigation.FilterNavigation`, ``current_knowledge="filter"``); the sensor
  noise of a run comes from its own stream (``"sensors"``), so the methods of a sample see
  the same noise. It replaces the two models above (they cannot be combined with it).
* :func:`perturbed_vehicle` -- model error: the controller's vehicle parameters are
  ``p (1 + e)``, ``e ~ N(0, sigma_p^2)`` clipped to ``+-3 sigma_p`` (relative 1-sigma errors,
  ``sigma_p < 1/3`` so a parameter keeps its sign); the plant keeps the nominal ones.

Gauss-Markov processes ``dx = -x / tau dt + sqrt(2 / tau) sigma dW`` are sampled on a fixed
time grid (the control period ``h``) with the exact discretisation
``x_{k+1} = phi x_k + sigma sqrt(1 - phi^2) w_k``, ``phi = exp(-h / tau)``, ``w_k ~ N(0, 1)``,
started in the stationary distribution (the step is
:func:`auvpf.currents.analytic.gauss_markov_series`, shared with the Gauss-Markov current
field; its docstring says why the two compute the gain differently); between grid points
they are interpolated linearly (the simulation asks exactly at the grid points). The
sequence is generated in fixed-size chunks, always in order, so its value at a time does not
depend on the order of the queries.

Random numbers: every stream of a run has its own :class:`numpy.random.SeedSequence`
(:func:`run_seed_sequence`), derived from the sweep seed and the run's *disturbance key* -- the
run's key without the method -- so every method of a sample sees the same realisation (common
random numbers: a saving is a paired comparison), and a run's numbers do not depend on the
worker or the order in which runs are executed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..currents.analytic import gauss_markov_series
from ..inputs import InputError, as_finite_float, check_keys, describe
from ..vehicle import PARAMETER_NAMES, Vehicle

#: Keys of the ``uncertainty`` section.
UNCERTAINTY_KEYS = frozenset({"current_estimate", "position", "model", "sensors"})
CURRENT_ESTIMATE_KEYS = frozenset({"bias_mps", "noise_mps", "time_constant_s"})
POSITION_KEYS = frozenset({"noise_m", "time_constant_s", "white_m", "depth_noise_m"})
#: Largest relative 1-sigma model error: clipped at 3 sigma, a parameter keeps its sign.
MAX_RELATIVE_SIGMA = 1.0 / 3.0
#: Random streams of a run (the last word of their seed sequence's spawn key).
STREAMS = {"current_bias": 0, "current_noise": 1, "position_drift": 2, "position_white": 3,
           "model": 4, "sensors": 5}
#: Draws per chunk of a lazily generated sequence.
CHUNK = 4096


# ---------------------------------------------------------------------- settings
@dataclass(frozen=True)
class CurrentEstimateError:
    """Current-estimate error: bias (m/s, 1 sigma per horizontal component) and
    Gauss-Markov noise (m/s, 1 sigma; time constant in s)."""

    bias_mps: float = 0.0
    noise_mps: float = 0.0
    time_constant_s: float | None = None

    @property
    def active(self) -> bool:
        """Any error at all."""
        return self.bias_mps > 0.0 or self.noise_mps > 0.0


@dataclass(frozen=True)
class PositionError:
    """Navigation error: Gauss-Markov drift north/east (``noise_m``) and in depth
    (``depth_noise_m``) with ``time_constant_s``, white noise north/east (``white_m``)."""

    noise_m: float = 0.0
    time_constant_s: float | None = None
    white_m: float = 0.0
    depth_noise_m: float = 0.0

    @property
    def active(self) -> bool:
        """Any error at all."""
        return self.noise_m > 0.0 or self.white_m > 0.0 or self.depth_noise_m > 0.0


@dataclass(frozen=True)
class ModelError:
    """Relative 1-sigma errors of the controller's vehicle parameters, ``((name, sigma), ...)``
    in the order of :data:`auvpf.vehicle.PARAMETER_NAMES`."""

    relative_sigmas: tuple[tuple[str, float], ...] = ()

    @property
    def active(self) -> bool:
        """Any error at all."""
        return any(s > 0.0 for _, s in self.relative_sigmas)


@dataclass(frozen=True)
class UncertaintySpec:
    """The uncertainty section of a sweep spec (``None``: the truth is known)."""

    current_estimate: CurrentEstimateError | None = None
    position: PositionError | None = None
    model: ModelError | None = None
    #: the vehicle's sensors (:class:`auvpf.sensors.SensorSuite`): the filter in the loop
    sensors: object | None = None
    #: the sensor file as the spec names it (``""``: none, or a built-in suite)
    sensors_file: str = ""

    @property
    def active(self) -> bool:
        """Any model with a non-zero error, or sensors (the filter in the loop)."""
        return self.sensors is not None or any(
            m is not None and m.active for m in (self.current_estimate, self.position,
                                                 self.model))

    def identity(self) -> dict:
        """The settings as data (part of every run key); inactive models are left out."""
        out = {}
        if self.current_estimate is not None and self.current_estimate.active:
            c = self.current_estimate
            out["current_estimate"] = {"bias_mps": c.bias_mps, "noise_mps": c.noise_mps,
                                       "time_constant_s": c.time_constant_s}
        if self.position is not None and self.position.active:
            p = self.position
            out["position"] = {"noise_m": p.noise_m, "time_constant_s": p.time_constant_s,
                               "white_m": p.white_m, "depth_noise_m": p.depth_noise_m}
        if self.model is not None and self.model.active:
            out["model"] = {k: s for k, s in self.model.relative_sigmas if s > 0.0}
        if self.sensors is not None:
            out["sensors"] = self.sensors.identity()
        return out

    def display(self) -> dict:
        """:meth:`identity` as the reports show it: a sensor suite by its name and file."""
        out = self.identity()
        if self.sensors is not None:
            import os

            out["sensors"] = {"suite": self.sensors.name,
                              "file": os.path.basename(self.sensors_file) or "built-in"}
        return out


def _sigma(section: Mapping, key: str, source: str, prefix: str) -> float:
    if key not in section or section[key] is None:
        return 0.0
    value = as_finite_float(section[key], source, prefix + key)
    if value < 0.0:
        raise InputError(source, prefix + key, f"expected a standard deviation >= 0, got "
                                               f"{describe(section[key])}")
    return value


def _time_constant(section: Mapping, needed: bool, source: str, prefix: str) -> float | None:
    key = "time_constant_s"
    if key not in section or section[key] is None:
        if needed:
            raise InputError(source, prefix + key, "missing; a Gauss-Markov noise needs its "
                                                   "time constant (s)")
        return None
    value = as_finite_float(section[key], source, prefix + key)
    if value <= 0.0:
        raise InputError(source, prefix + key, f"expected a time constant > 0 (s), got "
                                               f"{describe(section[key])}")
    return value


def _section(data: Mapping, key: str, allowed, source: str) -> Mapping | None:
    section = data.get(key)
    if section is None:
        return None
    if not isinstance(section, Mapping):
        raise InputError(source, f"uncertainty.{key}", f"expected a mapping, got "
                                                       f"{describe(section)}")
    if allowed is not None:
        check_keys(section, allowed, source, prefix=f"uncertainty.{key}.")
    return section


def uncertainty_from_mapping(data, source: str = "spec", base_dir=None) -> UncertaintySpec:
    """Validate the ``uncertainty`` section of a spec (a sensor file is relative to
    ``base_dir``, default the working folder).

    Raises
    ------
    InputError
        An unknown key, a sigma that is not a finite number >= 0, a missing or non-positive
        time constant of a Gauss-Markov noise, a model error of an unknown parameter or of
        ``sigma >= 1/3``, an invalid sensor suite, or sensors with a current-estimate or
        position error model.
    """
    if data is None:
        return UncertaintySpec()
    if not isinstance(data, Mapping):
        raise InputError(source, "uncertainty", f"expected a mapping, got {describe(data)}")
    check_keys(data, UNCERTAINTY_KEYS, source, prefix="uncertainty.")
    current = position = model = None
    if (c := _section(data, "current_estimate", CURRENT_ESTIMATE_KEYS, source)) is not None:
        prefix = "uncertainty.current_estimate."
        noise = _sigma(c, "noise_mps", source, prefix)
        current = CurrentEstimateError(_sigma(c, "bias_mps", source, prefix), noise,
                                       _time_constant(c, noise > 0.0, source, prefix))
    if (p := _section(data, "position", POSITION_KEYS, source)) is not None:
        prefix = "uncertainty.position."
        noise = _sigma(p, "noise_m", source, prefix)
        depth = _sigma(p, "depth_noise_m", source, prefix)
        position = PositionError(noise, _time_constant(p, noise > 0.0 or depth > 0.0, source,
                                                       prefix),
                                 _sigma(p, "white_m", source, prefix), depth)
    if (m := _section(data, "model", None, source)) is not None:
        check_keys(m, set(PARAMETER_NAMES), source, prefix="uncertainty.model.")
        sigmas = []
        for name in PARAMETER_NAMES:
            if name in m:
                value = _sigma(m, name, source, "uncertainty.model.")
                if value >= MAX_RELATIVE_SIGMA:
                    raise InputError(source, f"uncertainty.model.{name}",
                                     f"expected a relative 1-sigma error below 1/3 (clipped at "
                                     f"3 sigma a parameter keeps its sign), got {value!r}")
                sigmas.append((name, value))
        model = ModelError(tuple(sigmas))
    sensors, sensors_file = _sensors(data, source, base_dir, current, position)
    return UncertaintySpec(current, position, model, sensors, sensors_file)


def _sensors(data: Mapping, source: str, base_dir, current, position):
    """``uncertainty.sensors``: the suite and its file (``""`` for a built-in suite)."""
    import os

    from ..sensors import BUILTIN_SUITES, load_sensor_suite

    name = data.get("sensors")
    if name is None:
        return None, ""
    if not isinstance(name, str) or not name.strip():
        raise InputError(source, "uncertainty.sensors", f"expected a sensor suite "
                                                        f"({', '.join(BUILTIN_SUITES)}) or a "
                                                        f"file name, got {describe(name)}")
    for other, value in (("current_estimate", current), ("position", position)):
        if value is not None:
            raise InputError(source, f"uncertainty.{other}",
                             "not with uncertainty.sensors (the navigation filter's estimate "
                             "replaces this error model)")
    if name in BUILTIN_SUITES:
        return load_sensor_suite(name), ""
    path = os.path.expanduser(name)
    if not os.path.isabs(path) and base_dir is not None:
        path = os.path.join(os.fspath(base_dir), path)
    if not os.path.isfile(path):
        raise InputError(source, "uncertainty.sensors",
                         f"{name!r} is neither a built-in sensor suite "
                         f"({', '.join(BUILTIN_SUITES)}) nor an existing file")
    return load_sensor_suite(path, path), path


# ---------------------------------------------------------------------- random numbers
def run_seed_sequence(seed: int, disturbance_key: str, stream: str,
                      *extra: int) -> np.random.SeedSequence:
    """The seed sequence of one random stream of a run.

    ``SeedSequence(entropy=seed, spawn_key=(eight 32-bit words of the disturbance key,
    STREAMS[stream], *extra))``: a function of the sweep seed, the run's specification without
    its method, and the stream alone.
    """
    words = tuple(int(disturbance_key[i:i + 8], 16) for i in range(0, 64, 8))
    return np.random.SeedSequence(entropy=int(seed),
                                  spawn_key=(*words, STREAMS[stream], *map(int, extra)))


def _generator(seq: np.random.SeedSequence) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(seq))


class GaussMarkovSequence:
    """A unit first-order Gauss-Markov process on the grid ``t_k = k h``, scaled per component.

    Parameters
    ----------
    seq : numpy.random.SeedSequence
    sigma : array-like (dims,)
        Stationary standard deviation of each component.
    time_constant_s : float
        ``tau`` (s).
    dt : float
        Grid step ``h`` (s).
    """

    def __init__(self, seq: np.random.SeedSequence, sigma, time_constant_s: float,
                 dt: float):
        self.sigma = np.atleast_1d(np.asarray(sigma, dtype=float))
        self.dt = float(dt)
        self.time_constant_s = float(time_constant_s)
        self.phi = math.exp(-self.dt / self.time_constant_s)
        self._gain = math.sqrt(-math.expm1(-2.0 * self.dt / self.time_constant_s))
        self._rng = _generator(seq)
        dims = len(self.sigma)
        self._last = self._rng.standard_normal(dims)  # x_{-1}, stationary
        self._unit = np.empty((0, dims))

    def _extend(self, n: int) -> None:
        while len(self._unit) < n:
            dims = len(self.sigma)
            w = self._rng.standard_normal((CHUNK, dims))
            chunk = gauss_markov_series(self._last, self.phi, np.full(dims, self._gain), w)[1:]
            self._last = chunk[-1].copy()
            self._unit = np.concatenate((self._unit, chunk))

    def grid(self, n: int) -> np.ndarray:
        """The first ``n`` grid values ``(n, dims)``."""
        self._extend(n)
        return self._unit[:n] * self.sigma

    def at(self, t: float) -> np.ndarray:
        """The value at ``t`` (s): the grid value, linearly interpolated between grid points."""
        s = max(float(t), 0.0) / self.dt
        k = round(s)
        if abs(s - k) <= 1e-6:
            self._extend(k + 1)
            return self._unit[k] * self.sigma
        k = math.floor(s)
        f = s - k
        self._extend(k + 2)
        return (self._unit[k] * (1.0 - f) + self._unit[k + 1] * f) * self.sigma


class WhiteSequence:
    """White Gaussian noise on the grid ``t_k = k h``, held between grid points."""

    def __init__(self, seq: np.random.SeedSequence, sigma, dt: float):
        self.sigma = np.atleast_1d(np.asarray(sigma, dtype=float))
        self.dt = float(dt)
        self._rng = _generator(seq)
        self._unit = np.empty((0, len(self.sigma)))

    def at(self, t: float) -> np.ndarray:
        """The draw of the grid interval holding ``t``."""
        k = math.floor(max(float(t), 0.0) / self.dt + 1e-6)
        while len(self._unit) <= k:
            self._unit = np.concatenate(
                (self._unit, self._rng.standard_normal((CHUNK, len(self.sigma)))))
        return self._unit[k] * self.sigma


# ---------------------------------------------------------------------- the models
class EstimatedCurrent:
    """The current the controller is told: the true field plus a bias and Gauss-Markov noise.

    Parameters
    ----------
    truth : current field
        The true current (``velocity(position, t)``, m/s NED).
    bias_mps : array-like (2,)
        North and east bias (m/s), fixed for the run.
    noise : GaussMarkovSequence or None
        North and east noise (m/s).
    """

    #: Not the same everywhere and always (the plant never integrates with it anyway).
    is_constant = False

    def __init__(self, truth, bias_mps, noise: GaussMarkovSequence | None = None):
        self.truth = truth
        self.bias_mps = np.asarray(bias_mps, dtype=float)
        self.noise = noise

    def velocity(self, position: np.ndarray, t: float) -> np.ndarray:
        """``[V_c^x, V_c^y, V_c^z]`` (m/s) as the controller is told at ``position``, ``t``."""
        v = np.array(self.truth.velocity(position, t), dtype=float)
        error = self.bias_mps if self.noise is None else self.bias_mps + self.noise.at(t)
        v[0:2] += error
        return v

    def describe(self) -> dict:
        """The field as data (``summary.json``)."""
        truth = getattr(self.truth, "describe", None)
        return {"kind": "estimated", "truth": truth() if callable(truth) else
                type(self.truth).__name__, "bias_mps": self.bias_mps.tolist(),
                "noise_mps": None if self.noise is None else float(self.noise.sigma[0]),
                "time_constant_s": None if self.noise is None else self.noise.time_constant_s}


class NoisyNavigation:
    """What the controller is told of the state: the position with drift and white noise.

    ``measure(t, x)`` returns ``x`` with ``x[0:3] += drift(t) + white(t)``; the attitude and
    the velocities are passed through.
    """

    def __init__(self, drift: GaussMarkovSequence | None, white: WhiteSequence | None):
        self.drift = drift
        self.white = white

    def reset(self) -> None:
        """Nothing to forget: the noise is a fixed function of time for the run."""

    def measure(self, t: float, x: np.ndarray) -> np.ndarray:
        """The measured state (12,) at ``t`` (s) from the true one."""
        out = np.array(x, dtype=float)
        if self.drift is not None:
            out[0:3] += self.drift.at(t)
        if self.white is not None:
            out[0:2] += self.white.at(t)
        return out


def current_estimate_for_run(truth, error: CurrentEstimateError | None, seed: int,
                             disturbance_key: str, dt: float):
    """The controller's current field of a run (``truth`` itself when there is no error)."""
    if error is None or not error.active:
        return truth
    bias = np.zeros(2)
    if error.bias_mps > 0.0:
        rng = _generator(run_seed_sequence(seed, disturbance_key, "current_bias"))
        bias = rng.normal(0.0, error.bias_mps, 2)
    noise = None
    if error.noise_mps > 0.0:
        noise = GaussMarkovSequence(run_seed_sequence(seed, disturbance_key, "current_noise"),
                                    [error.noise_mps] * 2, error.time_constant_s, dt)
    return EstimatedCurrent(truth, bias, noise)


def navigation_for_run(error: PositionError | None, seed: int, disturbance_key: str,
                       dt: float) -> NoisyNavigation | None:
    """The navigation model of a run (``None``: the true state)."""
    if error is None or not error.active:
        return None
    drift = white = None
    if error.noise_m > 0.0 or error.depth_noise_m > 0.0:
        drift = GaussMarkovSequence(run_seed_sequence(seed, disturbance_key, "position_drift"),
                                    [error.noise_m, error.noise_m, error.depth_noise_m],
                                    error.time_constant_s, dt)
    if error.white_m > 0.0:
        white = WhiteSequence(run_seed_sequence(seed, disturbance_key, "position_white"),
                              [error.white_m] * 2, dt)
    return NoisyNavigation(drift, white)


def sensor_navigation_for_run(u: UncertaintySpec, mission, seed: int, disturbance_key: str,
                              dt: float):
    """The navigation filter of a run with sensors (``None`` without), its noise from the
    run's ``"sensors"`` stream."""
    if u.sensors is None:
        return None
    from ..navigation import FilterNavigation

    return FilterNavigation(u.sensors, mission.waypoints[0], dt,
                            seed=run_seed_sequence(seed, disturbance_key, "sensors"))


def perturbed_vehicle(vehicle: Vehicle, error: ModelError | None, seed: int,
                      disturbance_key: str) -> Vehicle:
    """The controller's vehicle of a run: each listed parameter times ``1 + e``.

    ``e = sigma clip(z, -3, 3)``, ``z ~ N(0, 1)`` from the parameter's own stream (adding a
    parameter to the spec does not change the draws of the others).

    Raises
    ------
    InputError
        The drawn parameters are not a valid vehicle (e.g. the mass matrix is not positive
        definite); the message names the run's disturbance key.
    """
    if error is None or not error.active:
        return vehicle
    values = {}
    for name, sigma in error.relative_sigmas:
        if sigma <= 0.0:
            continue
        z = _generator(run_seed_sequence(seed, disturbance_key, "model",
                                         PARAMETER_NAMES.index(name))).standard_normal()
        values[name] = getattr(vehicle, name) * (1.0 + sigma * min(max(z, -3.0), 3.0))
    try:
        return vehicle.with_values(**values)
    except InputError as exc:
        raise InputError("uncertainty.model", exc.field,
                         f"the controller model drawn for run {disturbance_key[:12]} is not a "
                         f"valid vehicle: {exc.message}") from None
