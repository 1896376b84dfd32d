"""The nonlinear spring of section III of the thesis (eq. 36).

State equation (no units in the thesis; all quantities dimensionless, written '-'):

    x1dot = x2
    x2dot = -5 (1 + eps1 x1^2) x2 - (1 + x1^2) x1 + (1 + eps2 x2^2) u          (eq. 36)

The cubic stiffness is always present; ``eps1`` adds a nonlinear damping and ``eps2`` a
nonlinear input gain. The reference point is x = (0, 0), u = 0 (eq. 37) and the linearization
there is A = [[0, 1], [-1, -5]], B = [[0], [1]] (eq. 39).

Because the reference is the origin, perturbations equal absolute values and eq. 36 can be
written exactly as a linear system with state-dependent ("secant") coefficients,

    x2dot = g21(x) x1 + g22(x) x2 + h21(x) u,
    g21 = -(1 + x1^2),   g22 = -5 (1 + eps1 x1^2),   h21 = 1 + eps2 x2^2          (eq. 40)

with g11 = 0, g12 = 1, h11 = 0. These are the values the identifier should track, and
:meth:`SpringPlant.exact_coefficients` returns them. They are not the local Jacobian (for
example dx2dot/dx1 = -(1 + 3 x1^2) - 10 eps1 x1 x2).
"""

import dataclasses
import math

import numpy as np

from ebf_identifier.core.plants.base import Plant
from ebf_identifier.core.plants.base import finite_reason
from ebf_identifier.core.errors import ConfigError

__all__ = ['SpringPlant']


@dataclasses.dataclass(frozen=True, kw_only=True, repr=False)
class SpringPlant(Plant):
    """Nonlinear spring, eq. 36.

    :param eps1: nonlinear damping coefficient (-), 0 <= eps1 < 1; the thesis uses 0 and 0.2.
    :param eps2: nonlinear input-gain coefficient (-), 0 <= eps2 < 1; the thesis uses 0 and
        0.3.
    :raises ConfigError: ``field`` naming the coefficient out of range.
    """

    eps1: float = 0.0
    eps2: float = 0.0

    name = 'spring'
    state_names = ('x1', 'x2')
    state_units = ('-', '-')
    input_names = ('u',)
    input_units = ('-',)

    def __post_init__(self):
        for field in ('eps1', 'eps2'):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating,
                                                                 np.integer)):
                raise ConfigError(f'expected a real number, got {type(value).__name__} '
                                  f'{value!r}', field=field)
            # 0 <= eps < 1: a bounded perturbation of the linear spring (eq. 33)
            if not (math.isfinite(value) and 0.0 <= value < 1.0):
                raise ConfigError(f'expected 0 <= {field} < 1 (eq. 33), got {float(value)!r}',
                                  field=field)
            object.__setattr__(self, field, float(value))

    @property
    def x_ref(self) -> np.ndarray:
        """Reference state (0, 0), eq. 37, shape (2,)."""
        return np.zeros(2)

    @property
    def u_ref(self) -> np.ndarray:
        """Reference input (0,), eq. 37, shape (1,)."""
        return np.zeros(1)

    def f(self, t, x, u):
        """Return xdot of eq. 36; see :meth:`Plant.f` for shapes."""
        x, u = self._check_xu(x, u)
        x1, x2, u1 = x[..., 0], x[..., 1], u[..., 0]
        # x2dot = -5 (1 + eps1 x1^2) x2 - (1 + x1^2) x1 + (1 + eps2 x2^2) u       (eq. 36)
        x2dot = (-5.0 * (1.0 + self.eps1 * x1 * x1) * x2 - (1.0 + x1 * x1) * x1
                 + (1.0 + self.eps2 * x2 * x2) * u1)
        # x1dot = x2
        return np.stack(np.broadcast_arrays(x2, x2dot), axis=-1)

    def parameters(self) -> dict:
        """Return {'eps1': ..., 'eps2': ...}."""
        return {'eps1': self.eps1, 'eps2': self.eps2}

    def check_envelope(self, x, u):
        """Return None for finite x, u (eq. 36 holds everywhere), else the reason."""
        return finite_reason(self, x, u)

    def exact_coefficients(self, x, u) -> dict:
        """Return the exact secant coefficients of eq. 40 at (x, u).

        :param x: state, shape (2,).
        :param u: input, shape (1,) (unused: no coefficient depends on u).
        :returns: g11, g12, g21, g22, h11, h21, such that
            x2dot = g21 x1 + g22 x2 + h21 u exactly.
        """
        x, u = self._check_xu(x, u)
        x1, x2 = float(x[0]), float(x[1])
        return {
            'g11': 0.0,
            'g12': 1.0,
            # g21 = -(1 + x1^2)
            'g21': -(1.0 + x1 * x1),
            # g22 = -5 (1 + eps1 x1^2)
            'g22': -5.0 * (1.0 + self.eps1 * x1 * x1),
            'h11': 0.0,
            # h21 = 1 + eps2 x2^2
            'h21': 1.0 + self.eps2 * x2 * x2,
        }

    def _repr_fields(self) -> dict:
        return {'eps1': self.eps1, 'eps2': self.eps2}
