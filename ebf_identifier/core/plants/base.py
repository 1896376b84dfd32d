"""The plant contract every model in :mod:`ebf_identifier.core.plants` follows.

A plant is a nonlinear state equation

    xdot = f(t, x, u),      x (n,), u (m,), both ABSOLUTE values (not perturbations),

with a reference point (x_ref, u_ref) about which the identifier linearizes (eq. 2 of the
thesis: xdot = A x + B u with x, u perturbations from that point). The shape follows
python-control's ``updfcn(t, x, u, params)``: 1-D arrays, never (n, 1) columns.

Concrete plants are frozen, keyword-only dataclasses that validate their parameters in
``__post_init__``. ``f`` must also accept complex arrays, so that
:func:`ebf_identifier.core.linearize.jacobians` can use the complex step: every operation in
``f`` is holomorphic (no ``abs``, no ``np.real``, no branching on values).
"""

import numpy as np

__all__ = ['Plant', 'finite_reason']


class Plant:
    """Base class of the plant models.

    Subclasses set the class attributes ``name``, ``state_names``, ``state_units``,
    ``input_names`` and ``input_units`` and implement :meth:`f`, :meth:`parameters`,
    :meth:`check_envelope`, :meth:`exact_coefficients` and the ``x_ref``/``u_ref`` properties.
    """

    name: str = ''
    state_names: tuple = ()
    state_units: tuple = ()
    input_names: tuple = ()
    input_units: tuple = ()

    @property
    def n(self) -> int:
        """Number of states."""
        return len(self.state_names)

    @property
    def m(self) -> int:
        """Number of inputs."""
        return len(self.input_names)

    @property
    def x_ref(self) -> np.ndarray:
        """Reference state, absolute values, shape (n,)."""
        raise NotImplementedError

    @property
    def u_ref(self) -> np.ndarray:
        """Reference input, absolute values, shape (m,)."""
        raise NotImplementedError

    def f(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Return xdot at absolute state ``x`` and input ``u``.

        :param t: time in s (the plants here are autonomous; it is part of the contract).
        :param x: state, shape (n,) (a leading batch shape (..., n) also works); real or
            complex.
        :param u: input, shape (m,) (or (..., m), broadcast against ``x``).
        :returns: xdot, shape of ``x``, in state units per second.
        """
        raise NotImplementedError

    def parameters(self) -> dict:
        """Return the named physical parameters (name -> float), for the description."""
        raise NotImplementedError

    def check_envelope(self, x: np.ndarray, u: np.ndarray):
        """Return None inside the model's validity envelope, else a one-line reason.

        The reason names the variable, its value and the bound it violates; non-finite
        values are always outside.
        """
        raise NotImplementedError

    def exact_coefficients(self, x: np.ndarray, u: np.ndarray) -> dict:
        """Return reference values of the varying elements, keys 'g21', 'h13', ... (1-based)."""
        raise NotImplementedError

    # Helpers shared by the subclasses.

    def _check_xu(self, x, u):
        """Return ``x``, ``u`` as arrays after checking their last dimension is n, m."""
        x = np.asarray(x)
        u = np.asarray(u)
        if x.ndim < 1 or x.shape[-1] != self.n:
            raise ValueError(f'{self.name}: x must have shape ({self.n},), got {x.shape}')
        if u.ndim < 1 or u.shape[-1] != self.m:
            raise ValueError(f'{self.name}: u must have shape ({self.m},), got {u.shape}')
        return x, u

    def __repr__(self) -> str:
        params = ', '.join(f'{k}={v!r}' for k, v in self._repr_fields().items())
        return f'{type(self).__name__}({params})'

    def _repr_fields(self) -> dict:
        return {}


def finite_reason(plant: Plant, x, u):
    """Return a one-line reason if any entry of ``x`` or ``u`` is not finite, else None.

    :param plant: the plant, for the variable names.
    :param x: state, shape (n,).
    :param u: input, shape (m,).
    """
    x, u = plant._check_xu(x, u)
    if x.ndim != 1 or u.ndim != 1:
        raise ValueError(f'{plant.name}: check_envelope takes 1-D x and u, got shapes '
                         f'{x.shape} and {u.shape}')
    for names, units, values in ((plant.state_names, plant.state_units, x),
                                 (plant.input_names, plant.input_units, u)):
        for name, unit, value in zip(names, units, values):
            if not np.isfinite(value):
                return f'{name} = {value} is not finite (unit {unit})'
    return None
