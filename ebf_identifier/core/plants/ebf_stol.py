"""Longitudinal dynamics of an externally blown flap STOL transport (thesis appendix A).

States x = (V, gamma, q, theta): airspeed (ft/s), flight-path angle (rad), pitch rate (rad/s),
attitude (rad). Inputs u = (u1, delta_e, delta_f): thrust input (-, see below), elevator (deg),
flap (deg). Equations of motion (appendix A; thrust is inside the aerodynamic coefficients):

    Vdot     = -D / m - g sin(gamma)
    gammadot = L / (m V) - (g / V) cos(gamma)
    qdot     = M / I_y
    thetadot = q

    D = qbar S C_D,   L = qbar S C_L,   M = qbar S cbar C_M,   qbar = rho V^2 / 2
    alpha = theta - gamma                   (converted to degrees for the polynomials)

    C_X = sum_{i,j,k=0..2} QC_X[i][j][k] alpha^i C_T^j delta_f^k  (+ C_X_de delta_e)
    C_M += C_M_q q                          (q in rad/s; C_M_q per rad/s)

The thesis never published QC_D, QC_L, QC_M, the elevator and pitch-rate derivatives or the
mass properties. The coefficient set used by default is ``ebf_identifier/data/
ebf_aero_reference.json``, constructed (not thesis data; see ebf_identifier/data/README.md and
docs/plants.md) so that the thesis reference (eq. 46, 47) is an equilibrium and the Jacobians
there reproduce Table 1.

Thrust input convention (``thrust_input``):

* ``'T'`` (default): u1 = T / (qbar_ref S) is thrust made dimensionless with the REFERENCE
  dynamic pressure, so thrust is constant when V changes at fixed u1; inside the aerodynamics
  C_T = u1 (V_ref / V)^2, V_ref = 180 ft/s. At V_ref, u1 = C_T. This reproduces Table 1's V
  column (to about 3e-4 relative).
* ``'CT'``: u1 = C_T literally (the thesis's wording). The V column of A then becomes
  (0, 2 g / V^2, 0, 0) at the reference, which Table 1 contradicts.

Pitch sign (``pitch_sign``): Table 1 prints dqdot/dgamma = dqdot/dtheta = +22.9235, which
alpha = theta - gamma forbids (the two must be opposite).

* ``'S'`` (default): the coefficient set as shipped, dqdot/dtheta = -22.9235 and
  dqdot/dgamma = +22.9235: statically stable (dC_M/dalpha < 0).
* ``'U'``: the other reading, dqdot/dtheta = +22.9235 and dqdot/dgamma = -22.9235, obtained by
  mirroring C_M's alpha dependence about alpha_ref (the polynomial of C_M is evaluated at
  2 alpha_ref - alpha). Statically UNSTABLE (dC_M/dalpha > 0): at the reference A has an
  oscillatory pair at +0.018 +- 0.239j 1/s (and, with 'CT', a real eigenvalue at +0.31 1/s).

Validity envelope: alpha in [-15, 15] deg, C_T in [0.2, 2] and delta_f in [30, 60] deg (the box
the polynomials were fitted over), V > 0, all values finite.
"""

import dataclasses
import functools
import importlib.resources
import json
import math
import pathlib

import numpy as np

from ebf_identifier.core.linearize import jacobians
from ebf_identifier.core.linearize import trim
from ebf_identifier.core.plants.base import Plant
from ebf_identifier.core.plants.base import finite_reason
from ebf_identifier.core.errors import ConfigError

__all__ = ['EbfStolPlant', 'V_REF', 'ALPHA_BOX_DEG', 'C_T_BOX', 'DELTA_F_BOX_DEG',
           'load_coefficients', 'transition_target']

# Reference point, eq. 46 and 47 (theta in rad, as Table 1 says; eq. 46 prints a degree sign).
V_REF = 180.0
X_REF = (180.0, 0.0, 0.0, -0.09848)
U_REF = (0.5399, -3.976, 49.97)

# Validity envelope: the box over which the polynomial coefficients were fitted.
ALPHA_BOX_DEG = (-15.0, 15.0)
C_T_BOX = (0.2, 2.0)
DELTA_F_BOX_DEG = (30.0, 60.0)

_DEG = 180.0 / math.pi
_THRUST_INPUTS = ('T', 'CT')
_PITCH_SIGNS = ('S', 'U')
_CONSTANTS = ('rho', 'S', 'cbar', 'm', 'Iy', 'g')
_SCALARS = ('C_D_delta_e', 'C_L_delta_e', 'C_M_delta_e', 'C_M_q')
_TABLES = ('QC_D', 'QC_L', 'QC_M')


@functools.lru_cache(maxsize=8)
def _load(path):
    if path is None:
        text = (importlib.resources.files('ebf_identifier') / 'data'
                / 'ebf_aero_reference.json').read_text()
        source = 'ebf_identifier/data/ebf_aero_reference.json'
    else:
        text = pathlib.Path(path).read_text()
        source = str(path)
    data = json.loads(text)
    out = {}
    for key in _TABLES:
        if key not in data:
            raise ValueError(f'{source}: missing table {key!r}')
        table = np.array(data[key], dtype=float)
        if table.shape != (3, 3, 3) or not np.all(np.isfinite(table)):
            raise ValueError(f'{source}: {key} must be a finite 3x3x3 array, '
                             f'got shape {table.shape}')
        table.setflags(write=False)
        out[key] = table
    for key in _SCALARS:
        if key not in data or not math.isfinite(float(data[key])):
            raise ValueError(f'{source}: {key} must be a finite number, got {data.get(key)!r}')
        out[key] = float(data[key])
    constants = data.get('constants', {})
    for key in _CONSTANTS:
        value = constants.get(key)
        if value is None or not math.isfinite(float(value)) or float(value) <= 0.0:
            raise ValueError(f'{source}: constants.{key} must be a positive number, '
                             f'got {value!r}')
        out[key] = float(value)
    return out


def load_coefficients(path=None) -> dict:
    """Load and check an aerodynamic coefficient set.

    :param path: JSON file in the format of ebf_identifier/data/ebf_aero_reference.json;
        None for that packaged file.
    :returns: QC_D, QC_L, QC_M (read-only (3, 3, 3) arrays, index [i][j][k] multiplying
        alpha^i C_T^j delta_f^k, alpha and delta_f in deg), C_D_delta_e, C_L_delta_e,
        C_M_delta_e (per deg), C_M_q (per rad/s), rho (slug/ft^3), S (ft^2), cbar (ft),
        m (slug), Iy (slug ft^2), g (ft/s^2).
    :raises ValueError: a missing or malformed entry, named.
    """
    return dict(_load(None if path is None else str(path)))


def _poly(Q, alpha, c_t, delta_f):
    """Return sum_{ijk} Q[..., i, j, k] alpha^i C_T^j delta_f^k by nested Horner steps.

    :param Q: coefficient tables, shape (p, 3, 3, 3) (p tables evaluated at once).
    :param alpha: angle of attack in deg, shape (..., p) (one alpha per table).
    :param c_t: thrust coefficient, shape (...,).
    :param delta_f: flap angle in deg, shape (...,).
    :returns: shape (..., p); real or complex, following the arguments.
    """
    d = delta_f[..., None, None, None]
    # T[i, j] = Q[i, j, 0] + delta_f (Q[i, j, 1] + delta_f Q[i, j, 2])
    T = Q[..., 0] + d * (Q[..., 1] + d * Q[..., 2])
    c = c_t[..., None, None]
    # U[i] = T[i, 0] + C_T (T[i, 1] + C_T T[i, 2])
    U = T[..., 0] + c * (T[..., 1] + c * T[..., 2])
    # C = U[0] + alpha (U[1] + alpha U[2])
    return U[..., 0] + alpha * (U[..., 1] + alpha * U[..., 2])


@dataclasses.dataclass(frozen=True, kw_only=True, repr=False, eq=False)
class EbfStolPlant(Plant):
    """EBF/STOL longitudinal model of the thesis appendix with a constructed coefficient set.

    :param thrust_input: 'T' (default; u1 = T / (qbar_ref S), C_T = u1 (V_ref / V)^2) or
        'CT' (u1 = C_T).
    :param pitch_sign: 'S' (default; coefficient set as shipped, statically stable) or 'U'
        (C_M's alpha dependence mirrored about alpha_ref; reproduces Table 1's printed
        dqdot/dtheta = +22.9235; statically unstable).
    :param coefficients: path of a JSON coefficient set; None for the packaged
        ebf_identifier/data/ebf_aero_reference.json.
    :raises ConfigError: ``field`` naming the convention or coefficient set refused.
    """

    thrust_input: str = 'T'
    pitch_sign: str = 'S'
    coefficients: str | None = None
    _c: dict = dataclasses.field(init=False, repr=False, compare=False)
    _Q: np.ndarray = dataclasses.field(init=False, repr=False, compare=False)

    name = 'ebf_stol'
    state_names = ('V', 'gamma', 'q', 'theta')
    state_units = ('ft/s', 'rad', 'rad/s', 'rad')
    input_names = ('u1', 'delta_e', 'delta_f')
    input_units = ('-', 'deg', 'deg')

    def __post_init__(self):
        for field, choices in (('thrust_input', _THRUST_INPUTS), ('pitch_sign', _PITCH_SIGNS)):
            value = getattr(self, field)
            # every choice is a string; anything else (a list, an array) is wrong, not a crash
            if not isinstance(value, str) or value not in choices:
                raise ConfigError(f'expected one of {list(choices)}, got {value!r}',
                                  field=field)
        if self.coefficients is not None and not isinstance(self.coefficients,
                                                            (str, pathlib.Path)):
            raise ConfigError(f'expected a path or None, got {type(self.coefficients).__name__}',
                              field='coefficients')
        try:
            c = load_coefficients(self.coefficients)
        except OSError as exc:
            raise ConfigError(f'cannot read {self.coefficients!r}: {exc}',
                              field='coefficients') from None
        except ValueError as exc:
            raise ConfigError(str(exc), field='coefficients') from None
        object.__setattr__(self, '_c', c)
        Q = np.stack([c[key] for key in _TABLES])
        Q.setflags(write=False)
        object.__setattr__(self, '_Q', Q)

    @property
    def x_ref(self) -> np.ndarray:
        """Reference state (V, gamma, q, theta) = (180, 0, 0, -0.09848), eq. 46, shape (4,)."""
        return np.array(X_REF)

    @property
    def u_ref(self) -> np.ndarray:
        """Reference input (u1, delta_e, delta_f) = (0.5399, -3.976, 49.97), eq. 47.

        At V = V_ref the two thrust conventions coincide (u1 = C_T).
        """
        return np.array(U_REF)

    @property
    def alpha_ref_deg(self) -> float:
        """Angle of attack at the reference, theta_ref - gamma_ref, in deg."""
        return (X_REF[3] - X_REF[1]) * _DEG

    def thrust_coefficient(self, V, u1):
        """Return C_T seen by the aerodynamics for airspeed V (ft/s) and input u1 (-)."""
        if self.thrust_input == 'T':
            # C_T = u1 (V_ref / V)^2: thrust T = u1 qbar_ref S held when V changes
            return u1 * (V_REF / V) ** 2
        return u1 * np.ones_like(V)

    def aero_coefficients(self, x, u):
        """Return (alpha in deg, C_T, C_D, C_L, C_M) at absolute (x, u) (broadcast)."""
        x, u = self._check_xu(x, u)
        c = self._c
        V, gamma, q, theta = x[..., 0], x[..., 1], x[..., 2], x[..., 3]
        delta_e, delta_f = u[..., 1], u[..., 2]
        c_t = self.thrust_coefficient(V, u[..., 0])
        # alpha = theta - gamma, in deg
        alpha = (theta - gamma) * _DEG
        if self.pitch_sign == 'U':
            # C_M's alpha dependence mirrored about alpha_ref: dC_M/dalpha changes sign
            alpha_m = 2.0 * self.alpha_ref_deg - alpha
        else:
            alpha_m = alpha
        # C_X = sum QC_X[i][j][k] alpha^i C_T^j delta_f^k, X = D, L, M (alpha_m for M)
        alphas = np.stack(np.broadcast_arrays(alpha, alpha, alpha_m), axis=-1)
        C_poly = _poly(self._Q, alphas, c_t, delta_f)
        # C_D = poly_D + C_D_de delta_e
        C_D = C_poly[..., 0] + c['C_D_delta_e'] * delta_e
        # C_L = poly_L + C_L_de delta_e
        C_L = C_poly[..., 1] + c['C_L_delta_e'] * delta_e
        # C_M = poly_M + C_M_de delta_e + C_M_q q
        C_M = C_poly[..., 2] + c['C_M_delta_e'] * delta_e + c['C_M_q'] * q
        return alpha, c_t, C_D, C_L, C_M

    def f(self, t, x, u):
        """Return xdot = (Vdot, gammadot, qdot, thetadot); see :meth:`Plant.f` for shapes.

        Units: ft/s^2, rad/s, rad/s^2, rad/s.
        """
        x, u = self._check_xu(x, u)
        c = self._c
        V, gamma, q = x[..., 0], x[..., 1], x[..., 2]
        _, _, C_D, C_L, C_M = self.aero_coefficients(x, u)
        # qbar = rho V^2 / 2
        qbar = 0.5 * c['rho'] * V * V
        # Vdot = -qbar S C_D / m - g sin(gamma)
        Vdot = -qbar * c['S'] * C_D / c['m'] - c['g'] * np.sin(gamma)
        # gammadot = qbar S C_L / (m V) - (g / V) cos(gamma)
        gammadot = qbar * c['S'] * C_L / (c['m'] * V) - c['g'] / V * np.cos(gamma)
        # qdot = qbar S cbar C_M / I_y
        qdot = qbar * c['S'] * c['cbar'] * C_M / c['Iy']
        # thetadot = q
        return np.stack(np.broadcast_arrays(Vdot, gammadot, qdot, q), axis=-1)

    def parameters(self) -> dict:
        """Return the physical constants and the scalar derivatives (floats).

        rho slug/ft^3, S ft^2, cbar ft, m slug, Iy slug ft^2, g ft/s^2, V_ref ft/s,
        C_X_delta_e per deg, C_M_q per rad/s.
        """
        c = self._c
        out = {key: c[key] for key in _CONSTANTS}
        out['V_ref'] = V_REF
        out.update({key: c[key] for key in _SCALARS})
        return out

    def check_envelope(self, x, u):
        """Return None inside the fit box (alpha, C_T, delta_f), V > 0, finite; else why."""
        reason = finite_reason(self, x, u)
        if reason is not None:
            return reason
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        if not x[0] > 0.0:
            return f'V = {x[0]:.6g} ft/s is not > 0'
        alpha, c_t, _, _, _ = self.aero_coefficients(x, u)
        checks = (('alpha', float(alpha), ALPHA_BOX_DEG, 'deg'),
                  ('C_T', float(c_t), C_T_BOX, '-'),
                  ('delta_f', float(u[2]), DELTA_F_BOX_DEG, 'deg'))
        for name, value, (lo, hi), unit in checks:
            if not lo <= value <= hi:
                return f'{name} = {value:.6g} {unit} outside the fit box [{lo:g}, {hi:g}] {unit}'
        return None

    def exact_coefficients(self, x, u) -> dict:
        """Return the local Jacobian entries at (x, u): 'g11'..'g44' (A), 'h11'..'h43' (B).

        1-based indices as in the thesis; state order (V, gamma, q, theta), input order
        (u1, delta_e, delta_f).
        """
        A, B = jacobians(self, x, u)
        out = {f'g{i + 1}{j + 1}': float(A[i, j]) for i in range(self.n) for j in range(self.n)}
        out.update({f'h{i + 1}{j + 1}': float(B[i, j])
                    for i in range(self.n) for j in range(self.m)})
        return out

    def _repr_fields(self) -> dict:
        return {'thrust_input': self.thrust_input, 'pitch_sign': self.pitch_sign,
                'coefficients': self.coefficients}


def transition_target(plant: EbfStolPlant):
    """Return the 120 ft/s equilibrium that the thesis's transition program ends on.

    The thesis only says "another equilibrium where V is about 120 ft/s" (section IV.C). The
    one used here is a steady descent: V = 120 ft/s, gamma = -4 deg, q = 0, delta_f = 45 deg
    fixed; theta, u1 and delta_e solved by :func:`~ebf_identifier.core.linearize.trim`. With
    the default plant this gives theta = 0.06258 rad, delta_e = -11.331 deg, u1 = 0.2529
    (C_T = 0.5690 at 120 ft/s), as ebf_model_notes.md reports.

    :param plant: an :class:`EbfStolPlant` (any conventions; the guess is adapted to
        thrust_input).
    :returns: (x_eq, u_eq), shapes (4,), (3,), absolute values.
    :raises TrimError: if no equilibrium is found from the guess.
    """
    V = 120.0
    # Guess from the default plant; C_T = u1 (V_ref / V)^2 under 'T'.
    u1 = 0.2529 if plant.thrust_input == 'T' else 0.2529 * (V_REF / V) ** 2
    x_guess = np.array([V, math.radians(-4.0), 0.0, 0.06258])
    u_guess = np.array([u1, -11.331, 45.0])
    return trim(plant, x_guess, u_guess, free_states=['q', 'theta'],
                free_inputs=['u1', 'delta_e'])
