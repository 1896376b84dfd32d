"""Figures of merit of a run: errors of identifier and linear model, coefficients vs. truth.

All functions take plain arrays (N samples first), so the orchestrator (live estimates), the
report (a bag) and offline studies (a :class:`~.identifier.History`) compute the same
numbers.
"""

import numpy as np

from ebf_identifier.core.config import element_index

__all__ = ['coefficient_summary', 'error_summary', 'reference_coefficients']


def _rms(a: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(np.square(a), axis=0))


def error_summary(e: np.ndarray, e_linear: np.ndarray, state_names, state_units) -> list[dict]:
    """Per state: max and RMS of |e| (identifier) and |e_linear| (linear model), and ratios.

    :param e: identification errors y - x, shape (N, n).
    :param e_linear: linear-model errors x_lin - x, shape (N, n).
    :returns: one dict per state with ``state``, ``unit``, ``max_id``, ``rms_id``,
        ``max_linear``, ``rms_linear``, ``ratio_max`` and ``ratio_rms`` (linear / identifier;
        inf where the identifier's error is exactly 0).
    """
    e, el = np.asarray(e, float), np.asarray(e_linear, float)
    mx, rm = np.abs(e).max(axis=0), _rms(e)
    mxl, rml = np.abs(el).max(axis=0), _rms(el)
    rows = []
    for i, name in enumerate(state_names):
        with np.errstate(divide='ignore', invalid='ignore'):
            ratio_max = float(mxl[i] / mx[i]) if mx[i] > 0 else float('inf')
            ratio_rms = float(rml[i] / rm[i]) if rm[i] > 0 else float('inf')
        rows.append({'state': name, 'unit': state_units[i], 'max_id': float(mx[i]),
                     'rms_id': float(rm[i]), 'max_linear': float(mxl[i]),
                     'rms_linear': float(rml[i]), 'ratio_max': ratio_max,
                     'ratio_rms': ratio_rms})
    return rows


def reference_coefficients(plant, x_abs: np.ndarray, u_abs: np.ndarray, names) -> np.ndarray:
    """The plant's reference value of each named element along a trajectory.

    For the spring, the exactly known secant coefficients; for the EBF/STOL, the local
    Jacobian (``plant.exact_coefficients``).

    :param x_abs: absolute states, shape (N, n).
    :param u_abs: absolute inputs, shape (N, m).
    :param names: element names (``'g21'``...).
    :returns: shape (N, len(names)).
    """
    out = np.empty((len(x_abs), len(names)))
    for k, (x, u) in enumerate(zip(x_abs, u_abs)):
        ref = plant.exact_coefficients(x, u)
        out[k] = [ref[name] for name in names]
    return out


def coefficient_summary(G, H, reference, names, n, m, t=None) -> list[dict]:
    """Per element: final and time-averaged estimate beside the reference.

    :param G: estimates of G, shape (N, n, n).
    :param H: estimates of H, shape (N, n, m).
    :param reference: :func:`reference_coefficients` of the same samples, (N, len(names)).
    :param names: element names.
    """
    rows = []
    for j, name in enumerate(names):
        which, r, c = element_index(name, n, m)
        series = (G if which == 'G' else H)[:, r, c]
        ref = reference[:, j]
        rows.append({'element': name, 'final': float(series[-1]), 'mean': float(series.mean()),
                     'reference_final': float(ref[-1]), 'reference_mean': float(ref.mean()),
                     'initial': float(series[0]),
                     'max_abs_deviation': float(np.abs(series - ref).max())})
    return rows
