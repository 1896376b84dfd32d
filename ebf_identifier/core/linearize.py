"""Numerical linearization of a plant and a Newton trim solver.

For a plant xdot = f(t, x, u) (see :class:`ebf_identifier.core.plants.base.Plant`) the local
linearization at an absolute point (x0, u0) is

    A = df/dx (x0, u0)   (n, n),        B = df/du (x0, u0)   (n, m),

the matrices of eq. 2 of the thesis when (x0, u0) is the reference point, and the "local
Jacobian along a trajectory" when evaluated at every sample of one.

Derivatives are taken by the complex step (Squire and Trapp, SIAM Review 40, 1998),

    df/dz_j = Im f(z + i h e_j) / h + O(h^2),       h = 1e-20,

which has no subtractive cancellation and is exact to rounding on the plants here (their ``f``
is holomorphic). If a plant's ``f`` cannot take complex input, central differences

    df/dz_j = (f(z + h_j e_j) - f(z - h_j e_j)) / (2 h_j),   h_j = eps^(1/3) max(1, |z_j|),

are used instead (about 1e-10 relative on smooth plants).

:func:`trim` solves f(t, x, u) = 0 for n chosen unknowns among the states and inputs (the
others fixed) by damped Newton iteration with the Jacobian columns of the unknowns.
"""

from collections.abc import Sequence

import numpy as np

__all__ = ['TrimError', 'jacobians', 'jacobians_along', 'trim']

_COMPLEX_STEP = 1e-20
_CENTRAL_STEP = np.finfo(float).eps ** (1.0 / 3.0)


class TrimError(RuntimeError):
    """The trim iteration did not converge; the message gives the residual."""


def _jacobian_complex(plant, t, z, n):
    """Return df/dz (n, n + m) by the complex step; z = concatenate(x, u)."""
    cols = []
    for j in range(z.size):
        zc = z.astype(complex)
        zc[j] += 1j * _COMPLEX_STEP
        fz = np.asarray(plant.f(t, zc[:n], zc[n:]))
        if not np.iscomplexobj(fz):
            raise TypeError('f dropped the imaginary part')
        # df/dz_j = Im f(z + i h e_j) / h
        cols.append(fz.imag / _COMPLEX_STEP)
    return np.stack(cols, axis=-1)


def _jacobian_central(plant, t, z, n):
    """Return df/dz (n, n + m) by central differences; z = concatenate(x, u)."""
    cols = []
    for j in range(z.size):
        h = _CENTRAL_STEP * max(1.0, abs(z[j]))
        zp, zm = z.copy(), z.copy()
        zp[j] += h
        zm[j] -= h
        # df/dz_j = (f(z + h e_j) - f(z - h e_j)) / (2 h), with the step actually taken
        fp = np.asarray(plant.f(t, zp[:n], zp[n:]), dtype=float)
        fm = np.asarray(plant.f(t, zm[:n], zm[n:]), dtype=float)
        cols.append((fp - fm) / (zp[j] - zm[j]))
    return np.stack(cols, axis=-1)


def _as_xu(plant, x, u, who: str, xname: str = 'x', uname: str = 'u'):
    """``x``, ``u`` as float arrays (copies), checked against the plant's n and m."""
    x = np.array(x, dtype=float)
    u = np.array(u, dtype=float)
    if x.shape != (plant.n,):
        raise ValueError(f'{who}: {xname} must have shape ({plant.n},), got {x.shape}')
    if u.shape != (plant.m,):
        raise ValueError(f'{who}: {uname} must have shape ({plant.m},), got {u.shape}')
    return x, u


def _full_jacobian(plant, t, x, u, method):
    x, u = _as_xu(plant, x, u, 'jacobians')
    z = np.concatenate([x, u])
    if method == 'complex':
        return _jacobian_complex(plant, t, z, plant.n)
    if method == 'central':
        return _jacobian_central(plant, t, z, plant.n)
    if method == 'auto':
        try:
            return _jacobian_complex(plant, t, z, plant.n)
        except (TypeError, ValueError):
            return _jacobian_central(plant, t, z, plant.n)
    raise ValueError(f"jacobians: method must be one of 'auto', 'complex', 'central', "
                     f'got {method!r}')


def jacobians(plant, x, u, t=0.0, *, method='auto'):
    """Return the local linearization (A, B) of ``plant`` at absolute (x, u).

    :param plant: a :class:`~ebf_identifier.core.plants.base.Plant`.
    :param x: absolute state, shape (n,), state units.
    :param u: absolute input, shape (m,), input units.
    :param t: time in s.
    :param method: 'auto' (complex step, falling back to central differences if ``f`` does
        not accept complex input), 'complex' or 'central'.
    :returns: A = df/dx, shape (n, n), and B = df/du, shape (n, m); entry [i, j] in units of
        state i per second per unit of state (input) j.
    """
    J = _full_jacobian(plant, t, x, u, method)
    return J[:, :plant.n].copy(), J[:, plant.n:].copy()


def jacobians_along(plant, xs, us, ts=None, *, method='auto'):
    """Return the local Jacobians at every sample of a trajectory.

    :param plant: a :class:`~ebf_identifier.core.plants.base.Plant`.
    :param xs: absolute states, shape (N, n).
    :param us: absolute inputs, shape (N, m).
    :param ts: times in s, shape (N,); zeros if None.
    :param method: as in :func:`jacobians`.
    :returns: A, shape (N, n, n), and B, shape (N, n, m).
    """
    xs = np.asarray(xs, dtype=float)
    us = np.asarray(us, dtype=float)
    if xs.ndim != 2 or xs.shape[1] != plant.n:
        raise ValueError(f'jacobians_along: xs must have shape (N, {plant.n}), got {xs.shape}')
    if us.shape != (xs.shape[0], plant.m):
        raise ValueError(f'jacobians_along: us must have shape ({xs.shape[0]}, {plant.m}), '
                         f'got {us.shape}')
    ts = np.zeros(xs.shape[0]) if ts is None else np.asarray(ts, dtype=float)
    if ts.shape != (xs.shape[0],):
        raise ValueError(f'jacobians_along: ts must have shape ({xs.shape[0]},), '
                         f'got {ts.shape}')
    A = np.empty((xs.shape[0], plant.n, plant.n))
    B = np.empty((xs.shape[0], plant.n, plant.m))
    for k in range(xs.shape[0]):
        A[k], B[k] = jacobians(plant, xs[k], us[k], ts[k], method=method)
    return A, B


def _resolve(indices, names, what):
    """Map names or indices of states (inputs) to sorted unique integer indices."""
    out = []
    for item in indices:
        if isinstance(item, str):
            if item not in names:
                raise ValueError(f'trim: unknown {what} {item!r}; valid: {", ".join(names)}')
            out.append(names.index(item))
        elif isinstance(item, (int, np.integer)) and not isinstance(item, bool):
            if not 0 <= item < len(names):
                raise ValueError(f'trim: {what} index {item} out of range 0..{len(names) - 1}')
            out.append(int(item))
        else:
            raise ValueError(f'trim: {what} must be given by name or index, got {item!r}')
    if len(set(out)) != len(out):
        raise ValueError(f'trim: repeated {what} in {list(indices)!r}')
    return out


def trim(plant, x_guess, u_guess, *, free_states: Sequence, free_inputs: Sequence, t=0.0,
         tol=1e-12, max_iter=50):
    """Find an equilibrium f(t, x, u) = 0 by Newton's method on chosen unknowns.

    The unknowns are the states ``free_states`` and inputs ``free_inputs`` (names or
    indices); all other entries keep their values from ``x_guess``, ``u_guess``. Their
    number must equal n. Each iteration solves

        J_free dz = -f(t, x, u),      J_free = columns of [A B] belonging to the unknowns,

    and takes the largest step z + s dz, s in 1, 1/2, 1/4, ..., that reduces max |f|.

    :param plant: a :class:`~ebf_identifier.core.plants.base.Plant`.
    :param x_guess: absolute state, shape (n,): fixed values and initial guesses.
    :param u_guess: absolute input, shape (m,): fixed values and initial guesses.
    :param free_states: states to solve for, names or indices.
    :param free_inputs: inputs to solve for, names or indices.
    :param t: time in s.
    :param tol: convergence when max |f| <= tol (state units per second).
    :param max_iter: maximum number of Newton iterations.
    :returns: (x_eq, u_eq), shapes (n,), (m,).
    :raises ValueError: unknown names, or number of unknowns != n.
    :raises TrimError: no convergence (singular Jacobian, no descent, non-finite values or
        ``max_iter`` reached); the message gives the residual.
    """
    x, u = _as_xu(plant, x_guess, u_guess, 'trim', 'x_guess', 'u_guess')
    sx = _resolve(free_states, plant.state_names, 'state')
    su = _resolve(free_inputs, plant.input_names, 'input')
    if len(sx) + len(su) != plant.n:
        raise ValueError(f'trim: the number of unknowns must equal n = {plant.n}, got '
                         f'{len(sx)} states + {len(su)} inputs = {len(sx) + len(su)}')
    cols = sx + [plant.n + j for j in su]

    def residual(z):
        return np.asarray(plant.f(t, z[:plant.n], z[plant.n:]), dtype=float)

    z = np.concatenate([x, u])
    r = residual(z)
    for iteration in range(max_iter + 1):
        if not np.all(np.isfinite(r)):
            raise TrimError(f'trim: non-finite residual {r} at x = {z[:plant.n]}, '
                            f'u = {z[plant.n:]} (iteration {iteration})')
        if np.max(np.abs(r)) <= tol:
            return z[:plant.n].copy(), z[plant.n:].copy()
        if iteration == max_iter:
            break
        J = _full_jacobian(plant, t, z[:plant.n], z[plant.n:], 'auto')[:, cols]
        try:
            # J_free dz = -f
            dz = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            raise TrimError(f'trim: singular Jacobian at iteration {iteration}, residual '
                            f'max |f| = {np.max(np.abs(r)):.3e}') from None
        step = 1.0
        while True:
            trial = z.copy()
            trial[cols] += step * dz
            r_trial = residual(trial)
            if np.all(np.isfinite(r_trial)) and (
                    np.max(np.abs(r_trial)) < np.max(np.abs(r)) or step == 1.0
                    and np.max(np.abs(r_trial)) <= 10.0 * tol):
                break
            step *= 0.5
            if step < 1e-10:
                raise TrimError(f'trim: no descent direction at iteration {iteration}, '
                                f'residual max |f| = {np.max(np.abs(r)):.3e} > tol = {tol:g}')
        z, r = trial, r_trial
    raise TrimError(f'trim: not converged in {max_iter} iterations, residual max |f| = '
                    f'{np.max(np.abs(r)):.3e} > tol = {tol:g} (residual {r})')
