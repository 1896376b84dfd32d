"""Control programs: the plant input u(t) as a function of time (ABSOLUTE values).

Every program is a frozen, keyword-only dataclass built around the reference input u_ref
(shape (m,)) with ``u(t) -> (m,)`` and a vectorised ``values(ts) -> (N, m)``. Kinds:

    hold        u = u_ref
    step        u = u_ref + amplitude                      for t >= t0, u_ref before
    ramp        u = u_ref + amplitude min(max(t, 0) / ramp_time, 1)
    sinusoid    u_i = u_ref_i + amplitude sin(2 pi t / period)   on input ``index``
                (for ``cycles`` periods, then u_ref; cycles = 0: for ever)
    transition  u = u_ref + (u_target - u_ref) min(max(t, 0) / ramp_time, 1)

Thesis programs: spring step u = 0.4 for t >= 0 (``step``, amplitude 0.4), spring ramp
u = 0.4 t / 10 then 0.4 (``ramp``, amplitude 0.4, ramp_time 10 s); EBF/STOL eq. 48

    C_T = 0.5399 + 0.1 sin(pi t / 10)                                        (eq. 48)

(``sinusoid``, amplitude 0.1, period 20 s, index 0, other inputs held), and the EBF/STOL
transition: all three controls linear for 50 s from the reference to the 120 ft/s trim, then
held (``transition``, ramp_time 50 s, u_target from
:func:`ebf_identifier.core.plants.ebf_stol.transition_target`).

Amplitudes are scalars (added to every input, or to input ``index`` for the sinusoid) or
(m,) arrays; one value counts as a scalar. Before t = 0 the ramp and transition hold u_ref.
Times are finite, durations > 0. Each constructor checks its own arguments and raises
:class:`~ebf_identifier.core.errors.ConfigError` with ``field`` naming the argument.
"""

import dataclasses
import math

import numpy as np

from ebf_identifier.core.errors import ConfigError

__all__ = ['PROGRAMS', 'ControlProgram', 'HoldProgram', 'RampProgram', 'SinusoidProgram',
           'StepProgram', 'TransitionProgram', 'make_program']


def _vector(value, field, m=None):
    """Return ``value`` as a read-only finite float vector, checking its size.

    ``m`` None: any non-empty vector (a scalar becomes shape (1,)). ``m`` given: a scalar,
    one value (returned as a scalar, applied to every input) or ``m`` values.
    """
    try:
        if isinstance(value, (str, bytes)):
            raise TypeError
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f'expected numbers, got {value!r}', field=field) from None
    if arr.ndim == 0:
        arr = arr.reshape(1) if m is None else arr
    if m is None:
        if arr.ndim != 1 or arr.size == 0:
            raise ConfigError(f'expected shape (m,), got {arr.shape}', field=field)
    elif arr.shape == (1,):
        arr = arr.reshape(())
    elif arr.ndim > 1:
        raise ConfigError(f'expected 1 or {m} values, got shape {arr.shape}', field=field)
    elif arr.shape not in ((), (m,)):
        raise ConfigError(f'expected 1 or {m} values, got {arr.size}', field=field)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f'expected finite values, got {arr}', field=field)
    arr.setflags(write=False)
    return arr


def _real(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float, np.integer,
                                                              np.floating))


def _positive(value, field):
    if not (_real(value) and math.isfinite(value) and value > 0.0):
        raise ConfigError(f'expected a finite value > 0, got {value!r}', field=field)
    return float(value)


def _finite(value, field):
    if not (_real(value) and math.isfinite(value)):
        raise ConfigError(f'expected a finite number, got {value!r}', field=field)
    return float(value)


#: How a program argument is checked: ``rule(value, field, m) -> value``.
_RULES = {
    'inputs': _vector,                                     # scalar, 1 or m values
    'vector': lambda value, field, m: _vector(value, field),   # any non-empty vector
    'finite': lambda value, field, m: _finite(value, field),
    'positive': lambda value, field, m: _positive(value, field),
}


@dataclasses.dataclass(frozen=True, kw_only=True, eq=False)
class ControlProgram:
    """Base class: holds u_ref (m,) and evaluates u(t).

    :param u_ref: reference input, absolute, shape (m,).
    """

    u_ref: np.ndarray

    #: the program's name in a scenario (``program.kind``), and its arguments' rules:
    #: ``{argument: rule}``, a rule one of ``_RULES`` (applied in order, after u_ref)
    kind, rules = '', {}

    def __post_init__(self):
        object.__setattr__(self, 'u_ref', _vector(self.u_ref, 'u_ref'))
        for name, rule in self.rules.items():
            object.__setattr__(self, name, _RULES[rule](getattr(self, name), name, self.m))

    @property
    def m(self) -> int:
        """Number of inputs."""
        return self.u_ref.size

    def values(self, ts) -> np.ndarray:
        """Return the absolute inputs at times ``ts`` (s), shape (N, m) for ts of shape (N,)."""
        ts = np.asarray(ts, dtype=float)
        if ts.ndim != 1:
            raise ValueError(f'values: ts must have shape (N,), got {ts.shape}')
        return self._values(ts)

    def u(self, t: float) -> np.ndarray:
        """Return the absolute input at time ``t`` (s), shape (m,)."""
        return self._values(np.array([float(t)]))[0]

    def _values(self, ts):
        raise NotImplementedError


@dataclasses.dataclass(frozen=True, kw_only=True, eq=False)
class HoldProgram(ControlProgram):
    """u(t) = u_ref."""

    kind, rules = 'hold', {}

    def _values(self, ts):
        return np.broadcast_to(self.u_ref, (ts.size, self.m)).copy()


@dataclasses.dataclass(frozen=True, kw_only=True, eq=False)
class StepProgram(ControlProgram):
    """u(t) = u_ref + amplitude for t >= t0, u_ref before.

    :param amplitude: scalar or shape (m,), input units.
    :param t0: step time in s.
    """

    amplitude: object
    t0: float = 0.0

    kind, rules = 'step', {'amplitude': 'inputs', 't0': 'finite'}

    def _values(self, ts):
        # u = u_ref + amplitude 1(t >= t0)
        on = (ts >= self.t0).astype(float)[:, None]
        return self.u_ref + on * self.amplitude


@dataclasses.dataclass(frozen=True, kw_only=True, eq=False)
class RampProgram(ControlProgram):
    """u(t) = u_ref + amplitude min(max(t, 0) / ramp_time, 1).

    :param amplitude: final increment, scalar or shape (m,), input units.
    :param ramp_time: time to reach the final value, s, > 0.
    """

    amplitude: object
    ramp_time: float

    kind, rules = 'ramp', {'amplitude': 'inputs', 'ramp_time': 'positive'}

    def _values(self, ts):
        # s = min(max(t, 0) / ramp_time, 1);  u = u_ref + amplitude s
        s = np.clip(ts / self.ramp_time, 0.0, 1.0)[:, None]
        return self.u_ref + s * self.amplitude


@dataclasses.dataclass(frozen=True, kw_only=True, eq=False)
class SinusoidProgram(ControlProgram):
    """u(t) = u_ref + amplitude sin(2 pi t / period), eq. 48 with the thesis's numbers.

    :param amplitude: scalar (applied to input ``index``, default 0) or shape (m,) (one
        amplitude per input; ``index`` must then be None), input units.
    :param period: s, > 0 (eq. 48: 20 s, i.e. sin(pi t / 10)).
    :param index: the input that varies for a scalar amplitude; None means 0.
    :param cycles: periods of the sinusoid, after which the input is held at u_ref (where
        the sine is zero, so u stays continuous); 0: for ever.
    """

    amplitude: object
    period: float
    index: int | None = None
    cycles: int = 0

    kind, rules = 'sinusoid', {'amplitude': 'inputs', 'period': 'positive'}

    def __post_init__(self):
        super().__post_init__()
        amplitude = np.array(self.amplitude)
        index = self.index
        if amplitude.ndim == 0:
            index = 0 if index is None else index
            if (isinstance(index, bool) or not isinstance(index, (int, np.integer))
                    or not 0 <= index < self.m):
                raise ConfigError(f'expected an integer in 0..{self.m - 1}, got {index!r}',
                                  field='index')
            vector = np.zeros(self.m)
            vector[index] = float(amplitude)
            amplitude = vector
            index = int(index)
        elif index is not None:
            raise ConfigError(f'expected None with an amplitude of shape ({self.m},), got '
                              f'{index!r}', field='index')
        amplitude.setflags(write=False)
        object.__setattr__(self, 'amplitude', amplitude)
        object.__setattr__(self, 'index', index)
        if (isinstance(self.cycles, bool) or not isinstance(self.cycles, (int, np.integer))
                or self.cycles < 0):
            raise ConfigError(f'expected an integer >= 0, got {self.cycles!r}', field='cycles')
        object.__setattr__(self, 'cycles', int(self.cycles))

    def _values(self, ts):
        # u = u_ref + amplitude sin(2 pi t / period)     (eq. 48: 0.5399 + 0.1 sin(pi t / 10))
        wave = np.sin(2.0 * math.pi * ts / self.period)
        if self.cycles:
            # held at u_ref after the last whole period
            wave = np.where(ts < self.cycles * self.period, wave, 0.0)
        return self.u_ref + wave[:, None] * self.amplitude


@dataclasses.dataclass(frozen=True, kw_only=True, eq=False)
class TransitionProgram(ControlProgram):
    """Linear from u_ref at t = 0 to u_target at t = ramp_time, held afterwards.

    :param u_target: final absolute input, shape (m,).
    :param ramp_time: s, > 0 (the thesis: 50 s).
    """

    u_target: object
    ramp_time: float

    kind, rules = 'transition', {'u_target': 'vector', 'ramp_time': 'positive'}

    def __post_init__(self):
        super().__post_init__()
        if self.u_target.shape != (self.m,):
            raise ConfigError(f'expected {self.m} values (one per input), got '
                              f'{self.u_target.size}', field='u_target')

    def _values(self, ts):
        # s = min(max(t, 0) / ramp_time, 1);  u = u_ref + (u_target - u_ref) s
        s = np.clip(ts / self.ramp_time, 0.0, 1.0)[:, None]
        return self.u_ref + s * (self.u_target - self.u_ref)


PROGRAMS = {cls.kind: cls for cls in (StepProgram, RampProgram, SinusoidProgram,
                                      TransitionProgram, HoldProgram)}


def make_program(kind: str, *, u_ref, **params) -> ControlProgram:
    """Build a control program by kind.

    :param kind: 'step', 'ramp', 'sinusoid', 'transition' or 'hold'.
    :param u_ref: reference input, absolute, shape (m,).
    :param params: the kind's parameters (step: amplitude, t0; ramp: amplitude, ramp_time;
        sinusoid: amplitude, period, index, cycles; transition: u_target, ramp_time; hold: none).
    :raises ValueError: unknown kind, unknown or missing parameter (named, with the valid
        ones listed) or an invalid value.
    """
    if kind not in PROGRAMS:
        raise ValueError(f'unknown program kind {kind!r}; valid kinds: {", ".join(PROGRAMS)}')
    cls = PROGRAMS[kind]
    fields = [f for f in dataclasses.fields(cls) if f.init and f.name != 'u_ref']
    valid = [f.name for f in fields]
    for key in params:
        if key not in valid:
            raise ValueError(f'unknown parameter {key!r} for program {kind!r}; valid '
                             f'parameters: {", ".join(valid) or "(none)"}')
    required = [f.name for f in fields
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    for name in required:
        if name not in params:
            raise ValueError(f'missing parameter {name!r} for program {kind!r}; required: '
                             f'{", ".join(required)}')
    return cls(u_ref=u_ref, **params)
