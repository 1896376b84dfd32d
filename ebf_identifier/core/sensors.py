"""Realistic sensors: what the plant simulator publishes is measured, not the true state.

A scenario's ``sensors.*`` parameters (all off by default, so the thesis scenarios publish
exactly what they did) describe the measurement of each published sample:

    x_meas = Q_x(x_abs + b_x + sigma_x w_x),    u_meas = Q_u(u_abs + b_u + sigma_u w_u)
    Q(v) = q round(v / q)  (q = 0: no quantisation),  w ~ N(0, 1) white, per sample

and the perturbations are ``x_meas - x_ref``, ``u_meas - u_ref``. A sample is dropped with
probability ``drop_rate`` (never the first or the last, so a run still starts and ends), and
its stamp moves by a uniform jitter in ``[-jitter, +jitter]`` s (``jitter < dt / 2``, so
stamps still increase). The plant's true state is never touched: noise is applied to the
published copy only. Everything is drawn from one ``numpy.random.Generator`` seeded by
``sensors.seed``, in sample order, so a run is reproducible.
"""

from dataclasses import dataclass
from dataclasses import replace

import numpy as np

from ebf_identifier.core.clock import ns
from ebf_identifier.core.errors import ConfigError

__all__ = ['SensorModel', 'sensors_of']


def _vector(name: str, value, size: int) -> np.ndarray:
    arr = np.zeros(size) if len(value) == 0 else np.array(value, dtype=float)
    if arr.shape == (1,):
        arr = np.full(size, arr[0])
    if arr.shape != (size,) or not np.isfinite(arr).all():
        raise ConfigError(f'expected {size} finite values (or one for all, or none), got '
                          f'{list(value)!r}', parameter=name)
    return arr


@dataclass(frozen=True, kw_only=True)
class SensorModel:
    """The measurement of published samples (see the module); units of the states/inputs.

    :param x_sigma: (n,) white-noise standard deviation of each state, >= 0.
    :param u_sigma: (m,) the same for the inputs.
    :param x_bias: (n,) constant bias; ``u_bias`` (m,).
    :param x_quantum: (n,) quantisation step, >= 0 (0: none); ``u_quantum`` (m,).
    :param drop_rate: probability that a sample is not published, 0 <= p < 1.
    :param jitter: half-width of the uniform stamp jitter, s, ``0 <= jitter < dt / 2``.
    :param seed: seed of the generator.
    """

    x_sigma: np.ndarray
    u_sigma: np.ndarray
    x_bias: np.ndarray
    u_bias: np.ndarray
    x_quantum: np.ndarray
    u_quantum: np.ndarray
    drop_rate: float = 0.0
    jitter: float = 0.0
    seed: int = 0

    @property
    def enabled(self) -> bool:
        """Whether the model changes anything (else samples pass through untouched)."""
        return bool(self.drop_rate or self.jitter or any(
            np.any(a) for a in (self.x_sigma, self.u_sigma, self.x_bias, self.u_bias,
                                self.x_quantum, self.u_quantum)))

    def generator(self) -> np.random.Generator:
        """A new generator of this model's seed."""
        return np.random.default_rng(self.seed)

    def measure(self, sample, x_ref, u_ref, rng, *, keep: bool = False):
        """The published copy of a core ``PlantSample``, or None if it is dropped.

        :param keep: never drop this one (the first and the last sample of a run).
        """
        if not self.enabled:
            return sample
        # one draw per quantity and sample, in a fixed order, whatever is enabled
        drop = rng.random() < self.drop_rate
        wx = rng.standard_normal(len(self.x_sigma))
        wu = rng.standard_normal(len(self.u_sigma))
        shift = rng.uniform(-1.0, 1.0) * self.jitter
        if drop and not keep:
            return None
        # x_meas = Q(x_abs + b + sigma w)
        x_abs = _quantise(sample.x_abs + self.x_bias + self.x_sigma * wx, self.x_quantum)
        u_abs = _quantise(sample.u_abs + self.u_bias + self.u_sigma * wu, self.u_quantum)
        t_ns = sample.t_ns + (ns(shift) if sample.index else 0)
        return replace(sample, t_ns=t_ns, x_abs=x_abs, u_abs=u_abs,
                       x=x_abs - np.asarray(x_ref), u=u_abs - np.asarray(u_ref))


def _quantise(v: np.ndarray, q: np.ndarray) -> np.ndarray:
    # Q(v) = q round(v / q) where q > 0
    safe = np.where(q > 0, q, 1.0)
    return np.where(q > 0, safe * np.round(v / safe), v)


def sensors_of(values: dict, n: int, m: int, dt: float) -> SensorModel:
    """The sensor model of a scenario's ``sensors.*`` parameters (flat, typed).

    :raises ConfigError: naming the parameter.
    """
    arrays = {}
    for key, size in (('x_sigma', n), ('u_sigma', m), ('x_bias', n), ('u_bias', m),
                      ('x_quantum', n), ('u_quantum', m)):
        name = f'sensors.{key}'
        arrays[key] = _vector(name, values.get(name, []), size)
        if key.endswith(('sigma', 'quantum')) and (arrays[key] < 0).any():
            raise ConfigError(f'expected values >= 0, got {list(values[name])!r}',
                              parameter=name)
    drop = values.get('sensors.drop_rate', 0.0)
    if not 0.0 <= drop < 1.0:
        raise ConfigError(f'expected 0 <= drop_rate < 1, got {drop!r}',
                          parameter='sensors.drop_rate')
    jitter = values.get('sensors.jitter', 0.0)
    if not 0.0 <= jitter < dt / 2:
        raise ConfigError(f'expected 0 <= jitter < dt / 2 = {dt / 2!r} s (stamps must keep '
                          f'increasing), got {jitter!r}', parameter='sensors.jitter')
    seed = values.get('sensors.seed', 0)
    if seed < 0:
        raise ConfigError(f'expected a seed >= 0, got {seed!r}', parameter='sensors.seed')
    return SensorModel(**arrays, drop_rate=drop, jitter=jitter, seed=seed)
