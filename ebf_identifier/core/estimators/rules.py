"""Recursive estimators of one linear regression ``y[k] = phi[k]^T theta + v[k]``.

Each rule updates one row's parameters ``theta`` (p,) from one regressor ``phi`` (p,) and
one target ``y`` (scalar); :class:`~.discrete.DiscreteEstimator` runs one per row of the
discrete model. ``eps = y - phi^T theta`` is the a-priori prediction error.

- :class:`RLSRow`: recursive least squares with a constant forgetting factor lambda
  (Ljung, *System Identification: Theory for the User*, 2nd ed., 1999, sec. 11.2, RLS with
  the weighting lambda^(t-k); Astrom & Wittenmark, *Adaptive Control*, 2nd ed., 1995,
  ch. 2, recursive least squares with exponential forgetting). Against wind-up, when the
  regressor does not excite (P then grows as lambda^-k), P is scaled back whenever
  trace(P) exceeds ``trace_max`` (a bounded covariance; Astrom & Wittenmark 1995, ch. 11,
  estimator wind-up and its remedies).
- :class:`KalmanRow`: the Kalman filter on parameters that drift as a random walk,
  ``theta[k+1] = theta[k] + w[k]``, ``E w w^T = Q_theta``, ``E v^2 = R`` (Ljung 1999,
  sec. 11.2, the Kalman-filter interpretation of RLS, with R1 = Q_theta, R2 = R).
- :class:`GradientRow`: the normalised gradient (projection, normalised LMS) algorithm,
  0 < gamma < 2, alpha > 0 (Astrom & Wittenmark 1995, ch. 2, the projection algorithm;
  Ljung 1999, sec. 11.4, gradient approximations of the Gauss-Newton direction).

Settings are checked in :class:`MethodSettings` (a ``ConfigError`` naming the field; the
builder maps it to ``identifier.<method>.<field>``).
"""

from dataclasses import dataclass
import math

import numpy as np

from ebf_identifier.core.errors import ConfigError

__all__ = ['GradientRow', 'KalmanRow', 'METHODS', 'MethodSettings', 'RLSRow', 'make_row']

#: The estimators: the thesis's Lyapunov identifier and the three discrete ones.
METHODS = ('lyapunov', 'rls', 'kalman', 'gradient')


def _number(name: str, value, low: float, high: float, *, low_open=True, high_open=False):
    """``value`` as a float in the interval, else a ConfigError naming ``name``."""
    ok = (isinstance(value, (int, float)) and not isinstance(value, bool)
          and math.isfinite(value)
          and (value > low if low_open else value >= low)
          and (value < high if high_open else value <= high))
    if not ok:
        lo, hi = '(' if low_open else '[', ')' if high_open else ']'
        raise ConfigError(f'expected a finite number in {lo}{low:g}, {high:g}{hi}, got '
                          f'{value!r}', field=name)
    return float(value)


@dataclass(frozen=True, kw_only=True)
class MethodSettings:
    """Which estimator, and the settings of each (only the chosen one's are used).

    :param method: one of :data:`METHODS`.
    :param forgetting: RLS forgetting factor lambda, (0, 1]; memory ``1 / (1 - lambda)``
        samples.
    :param trace_max: RLS: the bound on trace(P) against wind-up, > 0.
    :param rls_p0: RLS: initial covariance ``P = p0 I``, > 0 (large: no prior knowledge;
        P scales as theta^2 / target^2 for RLS).
    :param kalman_p0: Kalman: initial covariance, > 0 (theta^2).
    :param process_noise: Kalman: Q_theta = process_noise I, the random walk's variance per
        sample, >= 0 (units of theta^2); or one value per row of the model (a tuple of n),
        so that each row's memory can be set by its own regressors.
    :param measurement_noise: Kalman: R, the variance of the target's noise, > 0
        (state^2).
    :param gain: gradient: gamma, (0, 2).
    :param alpha: gradient: alpha, the normalisation's floor, > 0 (state^2).
    """

    method: str = 'lyapunov'
    forgetting: float = 0.995
    trace_max: float = 1e6
    rls_p0: float = 1e3
    process_noise: float | tuple = 1e-8
    measurement_noise: float = 1e-6
    kalman_p0: float = 1e3
    gain: float = 0.5
    alpha: float = 1e-6

    def __post_init__(self):
        if not isinstance(self.method, str) or self.method not in METHODS:
            raise ConfigError(f'expected one of {sorted(METHODS)}, got {self.method!r}',
                              field='method')
        set_ = object.__setattr__
        if isinstance(self.process_noise, (tuple, list)):
            set_(self, 'process_noise', tuple(
                _number('process_noise', q, 0.0, 1e100, low_open=False)
                for q in self.process_noise))
            if not self.process_noise:
                raise ConfigError('expected a number or one per row, got ()',
                                  field='process_noise')
        else:
            set_(self, 'process_noise', _number('process_noise', self.process_noise, 0.0,
                                                1e100, low_open=False))
        for name, low, high, kw in (
                ('forgetting', 0.0, 1.0, {}), ('trace_max', 0.0, 1e100, {}),
                ('rls_p0', 0.0, 1e100, {}), ('kalman_p0', 0.0, 1e100, {}),
                ('measurement_noise', 0.0, 1e100, {}), ('gain', 0.0, 2.0, {'high_open': True}),
                ('alpha', 0.0, 1e100, {})):
            set_(self, name, _number(name, getattr(self, name), low, high, **kw))
        if self.rls_p0 > self.trace_max:
            raise ConfigError(f'expected at most trace_max = {self.trace_max:g} (P starts as '
                              f'p0 I), got {self.rls_p0!r}', field='rls_p0')


class RLSRow:
    """RLS with forgetting for one row: ``theta`` (p,), ``P`` (p, p)."""

    def __init__(self, theta: np.ndarray, s: MethodSettings):
        self.theta = np.array(theta, dtype=float)
        self.P = s.rls_p0 * np.eye(self.theta.size)
        self.lam = s.forgetting
        self.trace_max = s.trace_max
        #: how often trace(P) was scaled back to trace_max
        self.resets = 0
        #: phi^T K of every update: the fraction of the a-priori error taken in, 1 / the
        #: memory in samples once the estimate is in its steady state
        self.taken = []

    def update(self, phi: np.ndarray, y: float) -> float:
        """Take one regressor and target; return the a-priori error eps."""
        P = self.P
        Pphi = P @ phi
        # eps = y - phi^T theta                                   (Ljung sec. 11.2)
        eps = y - phi @ self.theta
        # K = P phi / (lambda + phi^T P phi)                      (Ljung sec. 11.2)
        K = Pphi / (self.lam + phi @ Pphi)
        self.taken.append(float(phi @ K))
        # theta = theta + K eps                                   (Ljung sec. 11.2)
        self.theta = self.theta + K * eps
        # P = (P - K phi^T P) / lambda                            (Ljung sec. 11.2)
        P = (P - np.outer(K, Pphi)) / self.lam
        P = 0.5 * (P + P.T)
        # trace(P) <= trace_max: P scaled back (A & W ch. 11)
        tr = np.trace(P)
        if tr > self.trace_max:
            P *= self.trace_max / tr
            self.resets += 1
        self.P = P
        return eps


class KalmanRow:
    """The Kalman filter on random-walk parameters for one row."""

    def __init__(self, theta: np.ndarray, s: MethodSettings, row: int = 0):
        self.theta = np.array(theta, dtype=float)
        self.P = s.kalman_p0 * np.eye(self.theta.size)
        q = s.process_noise
        if isinstance(q, tuple):
            if row >= len(q):
                raise ConfigError(f'expected one value per row (at least {row + 1}), got '
                                  f'{len(q)}', field='process_noise')
            q = q[row]
        self.Q = q * np.eye(self.theta.size)
        self.R = s.measurement_noise
        self.resets = 0
        self.taken = []

    def update(self, phi: np.ndarray, y: float) -> float:
        """Take one regressor and target; return the a-priori error eps."""
        Pphi = self.P @ phi
        # eps = y - phi^T theta                                   (Ljung sec. 11.2, KF)
        eps = y - phi @ self.theta
        # K = P phi / (R + phi^T P phi)                           (Ljung sec. 11.2, R2 = R)
        self.K = K = Pphi / (self.R + phi @ Pphi)
        self.taken.append(float(phi @ K))
        # theta = theta + K eps                                   (Ljung sec. 11.2, KF)
        self.theta = self.theta + K * eps
        # P = P - K phi^T P + Q_theta  (next prior; Ljung 11.2, R1 = Q)
        P = self.P - np.outer(K, Pphi) + self.Q
        self.P = 0.5 * (P + P.T)
        return eps


class GradientRow:
    """The normalised gradient for one row (no covariance)."""

    def __init__(self, theta: np.ndarray, s: MethodSettings):
        self.theta = np.array(theta, dtype=float)
        self.gain = s.gain
        self.alpha = s.alpha
        self.resets = 0
        self.taken = []

    def update(self, phi: np.ndarray, y: float) -> float:
        """Take one regressor and target; return the a-priori error eps."""
        # eps = y - phi^T theta
        eps = y - phi @ self.theta
        # theta = theta + gamma phi eps / (alpha + phi^T phi)     (A & W ch. 2)
        k = self.gain / (self.alpha + phi @ phi)
        self.taken.append(float(k * (phi @ phi)))
        self.theta = self.theta + (k * eps) * phi
        return eps


_ROWS = {'rls': RLSRow, 'kalman': KalmanRow, 'gradient': GradientRow}


def make_row(settings: MethodSettings, theta: np.ndarray, row: int = 0):
    """The row estimator of ``settings.method`` (not 'lyapunov') for row ``row`` of the
    model, starting at ``theta``."""
    if settings.method == 'kalman':
        return KalmanRow(theta, settings, row)
    return _ROWS[settings.method](theta, settings)
