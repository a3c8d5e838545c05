r"""The navigation filter: position, velocity over ground and the horizontal current.

A linear-Gaussian Kalman filter with the attitude as an input (the AHRS's), run at the
control rate, compiled end to end with the sensor models (:func:`navigation_step`). It is the
extended Kalman filter of the model below with the measured attitude taken as known: every
measurement is then linear in the state, the Jacobians are exact and the filter needs no
linearisation point.

State (NED {n}, SI units), ``n = 10`` (``8`` without the current's rate)::

    s = [p_n, p_e, p_d,  v_n, v_e, v_d,  c_n, c_e,  cdot_n, cdot_e]

``p`` the position (m), ``v`` the velocity over ground (m/s), ``c`` the horizontal current
(m/s; its vertical component is taken as zero, or as the forecast's), ``cdot`` its rate
(m/s^2). With a forecast as the prior (``forecast+filter``) ``c`` is the forecast's error
instead: the current is ``c_f(p, t) + c``.

Process model (continuous white-noise models, exactly discretised over the period ``h``)::

    pdot = v,                    vdot = w_a,        E[w_a w_a^T] = q_a I delta(t)
    cdot = cdot_state + w_c,     cddot = w_r,       E[w_c w_c^T] = q_c I,  E[w_r w_r^T] = q_r I

so ``s_{k+1} = F s_k + w_k`` with, per axis,

.. math::

    F_{pv} = \begin{bmatrix} 1 & h \\ 0 & 1 \end{bmatrix},\quad
    Q_{pv} = q_a \begin{bmatrix} h^3/3 & h^2/2 \\ h^2/2 & h \end{bmatrix},\quad
    Q_{c\dot c} = q_r \begin{bmatrix} h^3/3 & h^2/2 \\ h^2/2 & h \end{bmatrix}
               + q_c \begin{bmatrix} h & 0 \\ 0 & 0 \end{bmatrix}

(:func:`transition`, :func:`process_noise`). Without the rate state (``q_r = 0``) the current is
a random walk, ``c_{k+1} = c_k + w``, ``Var w = q_c h``.

Measurements, with ``R = R(phi_m, theta_m, psi_m)`` (Fossen eq. 2.18) from the AHRS:

* DVL bottom track ``z_bt`` ({b}): ``R z_bt = v + e``; an isotropic noise ``s_bt^2 I`` stays
  ``s_bt^2 I`` when rotated, so it is three scalar updates ``H = e_v``;
* DVL water track ``z_wt`` ({b}): ``R z_wt = v - [c_n, c_e, c_z] + e`` (``c_z`` zero or the
  forecast's): ``H_n = e_{v_n} - e_{c_n}``, ``H_e = e_{v_e} - e_{c_e}``, ``H_d = e_{v_d}``. This
  is where the current is observed: the difference of the velocity over ground and through
  the water. Without water track (and without a forecast) nothing observes ``c``: its
  variance grows by ``q_c h`` a step;
* depth ``z = p_d + e``; position fix ``[p_n, p_e] + e`` with the range-dependent sigma of
  :func:`auvpf.sensors.fix_sigma` at the estimated position.

Each measurement is one scalar update (sequential processing is exact for a diagonal noise
covariance)::

    S = H P H^T + r,   K = P H^T / S,   s <- s + K (z - H s),   P <- P - K S K^T

Outputs (what the controller is told, :func:`navigation_step`): the estimated position, the
AHRS's attitude and rates, the velocity through the water ``nu_r = R^T (v - c)`` and the
current estimate ``[c_n, c_e, c_z]`` (plus the forecast under ``forecast+filter``).

What it assumes, and where it breaks (docs/navigation.md):

* the attitude is known (the AHRS's, yaw bias and all): a yaw bias ``b`` turns the
  bottom-track velocity by ``b`` and is not estimated, so dead reckoning drifts across the
  track by about ``b |v| t``; only position fixes bound it;
* no fixes: the position error grows without bound (dead reckoning);
* no bottom lock (altitude out of the DVL's range, dropouts): the velocity over ground is
  observed only through the water track and the current model, so both drift and the
  position covariance grows;
* a current that changes faster than its model (``q_c``, ``q_r``): the estimate lags;
  a tide's rate is what ``current_rate_psd`` is for;
* the water-track layer moves with the water at the vehicle (no shear); the vertical current
  is zero (or the forecast's).

A diverged filter (a non-finite estimate, or a covariance that is not positive definite) is
reported by :func:`navigation_step`'s status; the simulation then ends the run
``navigation_diverged``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .fossen import Rzyx
from .inputs import InputError
from .sensors import (
    NOISE_COLUMNS,
    SENSOR_FIELDS,
    UNIFORM_COLUMNS,
    SensorSuite,
    fix_sigma,
    sense,
    sensor_values,
)

#: Filter state dimension (with the current's rate).
N_STATE = 10
#: Indices of the state's blocks.
P_SLICE, V_SLICE, C_SLICE, R_SLICE = slice(0, 3), slice(3, 6), slice(6, 8), slice(8, 10)
#: Indices of single states, and "no second state" for :func:`update` (NumPy integers, not
#: Python ones: numba compiles a function once for each literal integer a compiled caller
#: passes it, and :func:`navigation_step` would otherwise compile :func:`update_into` six
#: times).
I_PN, I_PE, I_PD, I_VN, I_VD, I_CN = (np.int64(k) for k in (0, 1, 2, 3, 5, 6))
NO_STATE = np.int64(-1)
#: Smallest measurement standard deviations the filter assumes (m/s, rad, m): an exact sensor
#: still leaves the covariance positive definite.
NOISE_FLOOR = 1e-4
#: Draws per chunk of the noise sequences.
CHUNK = 4096
#: Status of :func:`navigation_step`.
OK, DIVERGED = 0, 1

#: The filter's numbers in the kernel's record (besides :data:`auvpf.sensors.SENSOR_FIELDS`).
FILTER_FIELDS = ("n", "q_a", "q_c", "q_r", "floor")
#: The record the compiled step reads: the suite and the filter's numbers.
NAV_DTYPE = np.dtype([(name, np.float64) for name in (*SENSOR_FIELDS, *FILTER_FIELDS)])
#: The filter's state record: estimate, covariance, the sensors' next sample times (s), the
#: run's yaw bias (rad), the last AHRS sample, and counts of the updates made.
STATE_DTYPE = np.dtype([
    ("x", np.float64, (N_STATE,)), ("P", np.float64, (N_STATE, N_STATE)),
    ("F", np.float64, (N_STATE, N_STATE)), ("Q", np.float64, (N_STATE, N_STATE)),
    ("work", np.float64, (N_STATE, N_STATE)), ("chol", np.float64, (N_STATE, N_STATE)),
    ("vec", np.float64, (N_STATE,)), ("gain", np.float64, (N_STATE,)),
    ("due", np.uint8, (4,)),
    ("next_dvl", np.float64), ("next_ahrs", np.float64), ("next_depth", np.float64),
    ("next_fix", np.float64), ("heading_bias", np.float64),
    ("attitude", np.float64, (3,)), ("rates", np.float64, (3,)),
    ("n_bottom", np.int64), ("n_water", np.int64), ("n_fix", np.int64), ("steps", np.int64)])


# ---------------------------------------------------------------------- the linear model
@njit(cache=True)
def transition(h: float, n: int) -> np.ndarray:
    """``F`` (n, n) of the process model over ``h`` (s) (module docstring)."""
    F = np.eye(n)
    for i in range(3):
        F[i, 3 + i] = h
    if n == N_STATE:
        F[6, 8] = h
        F[7, 9] = h
    return F


@njit(cache=True)
def process_noise(h: float, n: int, q_a: float, q_c: float, q_r: float) -> np.ndarray:
    """``Q`` (n, n): the covariance of the discretised process noise over ``h`` (s)."""
    Q = np.zeros((n, n))
    for i in range(3):
        Q[i, i] = q_a * h ** 3 / 3.0
        Q[i, 3 + i] = Q[3 + i, i] = q_a * h ** 2 / 2.0
        Q[3 + i, 3 + i] = q_a * h
    for j in range(2):
        Q[6 + j, 6 + j] = q_c * h
        if n == N_STATE:
            Q[6 + j, 6 + j] += q_r * h ** 3 / 3.0
            Q[6 + j, 8 + j] = Q[8 + j, 6 + j] = q_r * h ** 2 / 2.0
            Q[8 + j, 8 + j] = q_r * h
    return Q


@njit(cache=True)
def predict(x, P, F, Q, work, n):
    """Time update in place: ``x <- F x``, ``P <- F P F^T + Q`` (first ``n`` states; ``work``
    (n, n) is scratch)."""
    predict_into(x, P, F, Q, work, n, np.empty(N_STATE))


@njit(cache=True)
def predict_into(x, P, F, Q, work, n, tmp):
    """:func:`predict` with its scratch vector ``tmp`` (n,) given (no allocation).

    Uses the structure of :func:`transition`: ``F = I + h E`` with at most one off-diagonal
    entry per row (``p`` from ``v``, ``c`` from ``cdot``), whose column's own row has none, so
    ``F x``, ``F P`` and ``(F P) F^T`` are row and column operations done in place, O(n^2)
    rather than O(n^3).
    """
    for i in range(n):  # the off-diagonal column of each row (-1: none)
        tmp[i] = -1.0
        for k in range(n):
            if k != i and F[i, k] != 0.0:
                tmp[i] = k
    for i in range(n):
        k = int(tmp[i])
        if k >= 0:
            x[i] += F[i, k] * x[k]
    for i in range(n):  # work = F P
        k = int(tmp[i])
        for j in range(n):
            work[i, j] = P[i, j] + (F[i, k] * P[k, j] if k >= 0 else 0.0)
    for i in range(n):  # P = work F^T + Q, symmetric
        for j in range(i, n):
            k = int(tmp[j])
            v = work[i, j] + (work[i, k] * F[j, k] if k >= 0 else 0.0) + Q[i, j]
            P[i, j] = v
            P[j, i] = v


@njit(cache=True)
def update(x, P, n, i, a, j, b, z, r):
    """One scalar measurement update in place: ``z = a s_i + b s_j + e``, ``Var e = r``
    (``j < 0``: ``z = a s_i + e``). Returns the innovation ``z - H s``."""
    return update_into(x, P, n, i, a, j, b, z, r, np.empty(N_STATE))


@njit(cache=True)
def update_into(x, P, n, i, a, j, b, z, r, pht):
    """:func:`update` with its scratch vector ``pht`` (n,) given (no allocation)."""
    for k in range(n):
        pht[k] = a * P[k, i] + (b * P[k, j] if j >= 0 else 0.0)
    S = a * pht[i] + (b * pht[j] if j >= 0 else 0.0) + r
    y = z - (a * x[i] + (b * x[j] if j >= 0 else 0.0))
    for k in range(n):
        x[k] += pht[k] / S * y
    for k in range(n):
        for m in range(k, n):
            v = P[k, m] - pht[k] * pht[m] / S
            P[k, m] = v
            P[m, k] = v
    return y


@njit(cache=True)
def healthy(x, P, n) -> bool:
    """A finite estimate and a positive definite covariance (a Cholesky factorisation of the
    first ``n`` states succeeds)."""
    return healthy_into(x, P, n, np.zeros((n, n)))


@njit(cache=True)
def healthy_into(x, P, n, L) -> bool:
    """:func:`healthy` with its scratch matrix ``L`` (n, n) given (no allocation)."""
    for i in range(n):
        if not math.isfinite(x[i]):
            return False
    for i in range(n):
        for j in range(i + 1):
            s = P[i, j]
            if not math.isfinite(s):
                return False
            for k in range(j):
                s -= L[i, k] * L[j, k]
            if i == j:
                if s <= 0.0:
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    return True


# ---------------------------------------------------------------------- the step
@njit(cache=True)
def _due(t, next_t, rate_hz):
    """Whether a sensor of ``rate_hz`` samples at ``t`` (s), and its next sample time."""
    if t + 1e-9 < next_t:
        return False, next_t
    period = 1.0 / rate_hz
    while next_t <= t + 1e-9:
        next_t += period
    return True, next_t


@njit(cache=True)
def navigation_step(cfg_record, state_record, t, x_true, current_ned, forecast_ned, noise,
                    uniform, meas, valid, state, current):
    """One control step of the navigation: sample the sensors, predict, update, and say what
    the controller is told.

    Parameters
    ----------
    cfg_record : ndarray (1,) of :data:`NAV_DTYPE`
    state_record : ndarray (1,) of :data:`STATE_DTYPE`
        The filter's state, updated in place (``x`` is the estimate *after* this step's
        measurements; the prediction to this step is done first, except at the first step).
    t : float
        Time (s).
    x_true : ndarray (12,)
        True state (what the sensors see).
    current_ned : ndarray (3,)
        True current at the vehicle (m/s).
    forecast_ned : ndarray (3,)
        The forecast at the estimated position (m/s); zeros without one.
    noise, uniform : ndarray
        This step's draws (:data:`auvpf.sensors.NOISE_COLUMNS`, ``UNIFORM_COLUMNS``).
    meas : ndarray (15,), valid : ndarray of bool (5,)
        Scratch for the measurements (:func:`auvpf.sensors.sense`).
    state : ndarray (12,)
        Written: what the controller is told, ``[p, Theta_m, nu_r, omega_m]`` (NaN when the
        filter diverged).
    current : ndarray (3,)
        Written: the current estimate (m/s, NED).

    Returns
    -------
    int
        :data:`OK` or :data:`DIVERGED`.
    """
    cfg = cfg_record[0]
    st = state_record[0]
    n = int(cfg.n)
    x = st.x
    P = st.P
    pht = st.gain
    if st.steps > 0:
        predict_into(x, P, st.F, st.Q, st.work, n, st.vec)
    st.steps += 1
    due = st.due
    due[0], st.next_dvl = _due(t, st.next_dvl, cfg.dvl_rate_hz)
    due[1], st.next_ahrs = _due(t, st.next_ahrs, cfg.ahrs_rate_hz)
    due[2], st.next_depth = _due(t, st.next_depth, cfg.depth_rate_hz)
    due[3], st.next_fix = _due(t, st.next_fix, 1.0 / cfg.fix_interval_s)
    sense(cfg, x_true, current_ned, st.heading_bias, noise, uniform, due, meas, valid)
    att = st.attitude
    if valid[2]:
        for i in range(3):
            att[i] = meas[6 + i]
            st.rates[i] = meas[9 + i]
    R = Rzyx(att[0], att[1], att[2])
    floor2 = cfg.floor * cfg.floor
    if valid[0]:
        r = max(cfg.bt_noise_mps * cfg.bt_noise_mps, floor2)
        for i in range(3):
            z = R[i, 0] * meas[0] + R[i, 1] * meas[1] + R[i, 2] * meas[2]
            update_into(x, P, n, I_VN + i, 1.0, NO_STATE, 0.0, z, r, pht)
        st.n_bottom += 1
    if valid[1]:
        r = max(cfg.wt_noise_mps * cfg.wt_noise_mps, floor2)
        for i in range(3):
            z = R[i, 0] * meas[3] + R[i, 1] * meas[4] + R[i, 2] * meas[5]
            if i < 2:
                # R z_wt = v - (c_f + c): z + c_f = v - c
                update_into(x, P, n, I_VN + i, 1.0, I_CN + i, -1.0, z + forecast_ned[i], r,
                            pht)
            else:
                update_into(x, P, n, I_VD, 1.0, NO_STATE, 0.0, z + forecast_ned[2], r, pht)
        st.n_water += 1
    if valid[3]:
        update_into(x, P, n, I_PD, 1.0, NO_STATE, 0.0, meas[12],
                    max(cfg.depth_noise_m * cfg.depth_noise_m, floor2), pht)
    if valid[4]:
        s = max(fix_sigma(cfg, x[0:3]), cfg.floor)
        update_into(x, P, n, I_PN, 1.0, NO_STATE, 0.0, meas[13], s * s, pht)
        update_into(x, P, n, I_PE, 1.0, NO_STATE, 0.0, meas[14], s * s, pht)
        st.n_fix += 1
    current[0] = forecast_ned[0] + x[6]
    current[1] = forecast_ned[1] + x[7]
    current[2] = forecast_ned[2]
    if not healthy_into(x, P, n, st.chol):
        state[:] = np.nan
        return DIVERGED
    for i in range(3):
        state[i] = x[i]
        state[3 + i] = att[i]
        state[9 + i] = st.rates[i]
    for i in range(3):  # nu_r = R^T (v - c)
        state[6 + i] = R[0, i] * (x[3] - current[0]) + R[1, i] * (x[4] - current[1]) \
            + R[2, i] * (x[5] - current[2])
    return OK


# ---------------------------------------------------------------------- the Python side
def nav_record(suite: SensorSuite, start: np.ndarray) -> np.ndarray:
    """The kernel's record (:data:`NAV_DTYPE`) of ``suite`` for a mission starting at
    ``start`` (m)."""
    f = suite.filter
    values = sensor_values(suite, start)
    values.update(n=float(N_STATE if f.current_rate_psd > 0.0 else 8),
                  q_a=f.acceleration_psd, q_c=f.current_psd, q_r=f.current_rate_psd,
                  floor=NOISE_FLOOR)
    out = np.zeros(1, dtype=NAV_DTYPE)
    for name in NAV_DTYPE.names:
        out[0][name] = values[name]
    return out


def initial_covariance(suite: SensorSuite, use_forecast: bool) -> np.ndarray:
    """``P_0`` (10, 10), diagonal: the tuning's initial 1-sigma errors (the position's at
    least :data:`NOISE_FLOOR`; the current's the forecast's error under ``forecast+filter``;
    zero for the rate states when there are none)."""
    f = suite.filter
    c0 = f.forecast_error_mps if use_forecast else f.initial_current_mps
    rate = f.initial_current_rate_mps2 if f.current_rate_psd > 0.0 else 0.0
    sig = [max(f.initial_position_m, NOISE_FLOOR)] * 3 + [f.initial_velocity_mps] * 3 \
        + [c0] * 2 + [rate] * 2
    return np.diag(np.square(sig))


class FilterNavigation:
    """What the controller is told on a vehicle with sensors: the navigation filter's output.

    Passed to :func:`auvpf.simulation.simulate` as ``navigation``. The simulation calls
    :meth:`reset` at the start of a run and :meth:`observe` at every control step; waypoint
    switching then uses the estimated position (:attr:`switches_on_estimate`), as on a real
    vehicle; the log and the metrics keep the truth.

    Parameters
    ----------
    suite : SensorSuite
    start : array-like (3,)
        The mission's first waypoint (m, NED): the true initial position, and where the fix
        transceiver is when the suite does not say.
    dt : float
        The control period (s).
    seed : numpy.random.SeedSequence or int
        The run's noise seed; every :meth:`reset` restarts the same sequence.
    forecast : current field or None
        The prior of the current (``forecast+filter``): the filter then estimates the
        forecast's error, asked at the estimated position.
    """

    #: The simulation switches waypoints on :meth:`observe`'s position, not the truth.
    switches_on_estimate = True

    def __init__(self, suite: SensorSuite, start, dt: float, seed=0, forecast=None):
        if suite.ahrs is None:
            raise InputError(suite.source or suite.name, "ahrs",
                             "the navigation filter needs an AHRS (the attitude is its input)")
        self.suite = suite
        self.start = np.asarray(start, dtype=float)
        self.dt = float(dt)
        self.seed = seed if isinstance(seed, np.random.SeedSequence) \
            else np.random.SeedSequence(int(seed))
        self.forecast = forecast
        self.cfg = nav_record(suite, self.start)
        self.state = np.zeros(1, dtype=STATE_DTYPE)
        self._meas = np.zeros(len(NOISE_COLUMNS))
        self._valid = np.zeros(5, dtype=np.bool_)
        self._zero3 = np.zeros(3)
        self.reset()

    def reset(self) -> None:
        """Start a run: the noise sequences from the seed, the initial estimate drawn."""
        self._rng = np.random.Generator(np.random.PCG64(self.seed))
        suite, rng = self.suite, self._rng
        bias_sigma = math.radians(suite.ahrs.heading_bias_deg)
        bias = bias_sigma * rng.standard_normal()
        x0 = self.start + suite.filter.initial_position_m * rng.standard_normal(3)
        st = self.state[0]
        n = int(self.cfg[0]["n"])
        st["x"] = 0.0
        st["x"][0:3] = x0
        st["P"] = initial_covariance(suite, self.forecast is not None)
        st["F"] = 0.0
        st["Q"] = 0.0
        st["F"][:n, :n] = transition(self.dt, n)
        st["Q"][:n, :n] = process_noise(self.dt, n, float(self.cfg[0]["q_a"]),
                                        float(self.cfg[0]["q_c"]), float(self.cfg[0]["q_r"]))
        for name in ("next_dvl", "next_ahrs", "next_depth", "next_fix"):
            st[name] = 0.0
        st["heading_bias"] = bias
        st["attitude"] = 0.0
        st["rates"] = 0.0
        for name in ("n_bottom", "n_water", "n_fix", "steps"):
            st[name] = 0
        self._noise = np.empty((0, len(NOISE_COLUMNS)))
        self._uniform = np.empty((0, len(UNIFORM_COLUMNS)))
        self._k = 0

    def _draws(self):
        k = self._k % CHUNK
        if k == 0:
            self._noise = self._rng.standard_normal((CHUNK, len(NOISE_COLUMNS)))
            self._uniform = self._rng.random((CHUNK, len(UNIFORM_COLUMNS)))
        self._k += 1
        return self._noise[k], self._uniform[k]

    def observe(self, t: float, x: np.ndarray, current_ned: np.ndarray):
        """One control step: the state (12,) and current (3,) the controller is told, and
        whether the filter is healthy (False: it diverged).

        Parameters
        ----------
        t : float
            Time (s), on the control grid.
        x : ndarray (12,)
            The true state.
        current_ned : ndarray (3,)
            The true current at the vehicle (m/s).
        """
        noise, uniform = self._draws()
        forecast = self._zero3
        if self.forecast is not None:
            forecast = np.asarray(self.forecast.velocity(self.state[0]["x"][0:3], t),
                                  dtype=float)
            if not np.all(np.isfinite(forecast)):
                forecast = np.full(3, np.nan)
        state, current = np.empty(12), np.empty(3)
        status = navigation_step(self.cfg, self.state, float(t), x, current_ned, forecast,
                                 noise, uniform, self._meas, self._valid, state, current)
        return state, current, status == OK

    @property
    def covariance(self) -> np.ndarray:
        """The filter's covariance now (n, n), a copy."""
        n = int(self.cfg[0]["n"])
        return np.array(self.state[0]["P"][:n, :n])

    @property
    def estimate(self) -> np.ndarray:
        """The filter's state now (n,), a copy (``c`` is the forecast's error under
        ``forecast+filter``)."""
        n = int(self.cfg[0]["n"])
        return np.array(self.state[0]["x"][:n])

    def describe(self) -> dict:
        """The navigation as data (``summary.json``)."""
        return {"sensors": self.suite.name, "file": self.suite.source or None,
                "forecast_prior": self.forecast is not None}

