"""The discrete-time estimators (RLS, Kalman, normalised gradient) behind the identifier's API.

:class:`DiscreteEstimator` is a :class:`~ebf_identifier.core.identifier.Identifier` whose
step between two samples is a recursive estimate of the discrete model instead of the
integration of eq. 26, 30, 31. Everything else is the identifier's own code path, so the
protocol and the rules are the same: samples in through :meth:`update` / :meth:`run`, one
:class:`~ebf_identifier.core.estimate.Estimate` of G, H and their state out (``method``
names the estimator); the same admission (:mod:`~ebf_identifier.core.admission`: rejected
samples leave the state as it was, timelines), gaps (counted; beyond ``max_gap`` y and
x_linear restart), divergence guard, resume and run-time configuration changes.

The model, per sample pair (k, k+1) one dt apart (Ljung, *System Identification*, 1999,
ch. 4, the linear-regression form of an equation-error model; Astrom & Wittenmark,
*Computer-Controlled Systems*, 3rd ed., 1997, ch. 2, sampling under a zero-order hold)::

    x[k+1] = Phi x[k] + Gamma_d u[k]       Phi = exp(G dt),  Gamma_d = int_0^dt exp(G s) ds H
    x_i[k+1] = phi[k]^T theta_i            phi = [x[k]; u[k]],  theta_i = row i of [Phi Gamma_d]

and each row is estimated by one recursive rule (:mod:`.rules`); G, H come back by
:func:`.zoh.continuous` (``G = log(Phi) / dt``, ``H = Psi^-1 Gamma_d``).

The varying-element masks (``identifier.vary`` with a non-zero gain, as
:meth:`~ebf_identifier.core.config.IdentifierConfig.varying`) are on the *continuous* G, H,
and exp/log mix the elements, so they cannot be carried over one for one. The rule:

- the unknowns of row i are the discrete elements at the positions where row i of [G H]
  varies; a row with no varying element is not estimated;
- every other discrete element is on the known side, with its value from the ZOH
  discretisation of the current estimate (whose fixed elements are their known values),
  recomputed every sample: ``target_i = x_i[k+1] - sum_fixed Theta_ij phi_j``. At the true
  G, H this is exactly the truth's discretisation, so the true parameters are a fixed point
  of the regression (the rule adds no bias in the noise-free linear case);
- after the conversion every fixed element of G, H is put back to its value: a fixed element
  never moves.

When the assembled Phi has no real logarithm (an eigenvalue <= 0, possible in the first
samples of a poorly excited run) G, H keep their last values (``conversion_failures``)
while the discrete estimate goes on. An interval that is not one dt (a gap integrated over)
updates no parameter (``skipped_intervals``): the regression is for one step.

The state reported: ``y[k+1] = Phi_k x[k] + Gamma_d,k u[k]``, the a-priori one-step
prediction, so ``e = y - x`` is the one-step prediction error (the identification error of
these methods); ``x_linear`` is the linear model A, B stepped exactly under the same hold;
``lyapunov`` is ``e^T P e`` with the configured P. Gains and schedules only decide which
elements vary (their values do not enter). Joint integration (:func:`~.simulate.run_joint`)
is the Lyapunov ODE's and is refused.
"""

import numpy as np

from ebf_identifier.core.clock import ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.clock import steps
from ebf_identifier.core.estimators.rules import make_row
from ebf_identifier.core.estimators.rules import MethodSettings
from ebf_identifier.core.estimators.zoh import continuous
from ebf_identifier.core.estimators.zoh import discrete
from ebf_identifier.core.fit import FitError
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.schedule import element_index
from ebf_identifier.core.errors import ConfigError

__all__ = ['DiscreteEstimator', 'varying_masks']


def varying_masks(config) -> tuple[np.ndarray, np.ndarray]:
    """Boolean (n, n), (n, m) masks of the elements of G, H that vary."""
    mg = np.zeros((config.n, config.n), dtype=bool)
    mh = np.zeros((config.n, config.m), dtype=bool)
    for name in config.varying():
        which, r, c = element_index(name, config.n, config.m)
        (mg if which == 'G' else mh)[r, c] = True
    return mg, mh


class DiscreteEstimator(Identifier):
    """RLS, Kalman or normalised-gradient estimation of G, H, sample by sample.

    :param config: the identifier's configuration (masks, G0, H0, limits, guard); ``dt``
        must be known.
    :param settings: the method (not ``'lyapunov'``) and its settings.
    :param A: linear-model state matrix (n, n); ``B`` (n, m); ``samples_total``: as for
        :class:`~ebf_identifier.core.identifier.Identifier`.
    :raises ConfigError: no sample period (``identifier.method`` named).
    """

    def __init__(self, config, settings: MethodSettings, *, A=None, B=None,
                 samples_total: int | None = None):
        if settings.method == 'lyapunov':
            raise ValueError("DiscreteEstimator: method 'lyapunov' is the Identifier itself")
        if config.dt_ns is None:
            raise ConfigError(f'{settings.method!r} estimates a discrete model and needs the '
                              'sample period (simulation.dt)', parameter='identifier.method')
        super().__init__(config, A=A, B=B, samples_total=samples_total)
        self.settings = settings
        self.method = settings.method
        #: samples whose Phi had no real logarithm (G, H kept), intervals not one dt
        self.conversion_failures = 0
        self.skipped_intervals = 0
        self._rows = None            # [(i, unknown cols, known cols, row estimator)]
        self._masks = None
        self._linear = {}            # h_ns -> ZOH (Phi, Gamma_d) of A, B

    def memory(self, after: int = 0) -> dict[int, float]:
        """The memory each row really had, in samples: 1 / the median of ``phi^T K`` (the
        fraction of the a-priori error an update takes in) over its updates from the
        ``after``-th on; RLS in its steady state gives ``1 / (1 - lambda)``."""
        out = {}
        for i, _, _, row in self._rows or ():
            taken = np.asarray(row.taken[after:])
            med = float(np.median(taken)) if taken.size else float('nan')
            out[i] = 1.0 / med if med > 0 else float('inf')
        return out

    @property
    def covariance_resets(self) -> int:
        """How often a row's trace(P) was scaled back (RLS)."""
        return sum(r[3].resets for r in self._rows or ())

    def discrete_estimate(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The current discrete estimate ``(Phi, Gamma_d)``, (n, n) and (n, m): the rows'
        parameters where they are estimated, the discretisation of G, H elsewhere (None
        before the first regression)."""
        if self._rows is None:
            return None
        n, m = self._n, self._m
        s = self._s
        Theta = np.hstack(discrete(s[self._sg].reshape(n, n), s[self._sh].reshape(n, m),
                                   self.config.dt))
        for i, cols, _, row in self._rows:
            Theta[i, cols] = row.theta
        return Theta[:, :n], Theta[:, n:]

    def rhs(self, s, x, u, gamma, lam):
        """Not an ODE: joint integration is refused (one line)."""
        raise ConfigError(f'joint integration integrates the Lyapunov identifier\'s ODE; '
                          f'{self.method!r} has none (use the sampled integration)',
                          parameter='identifier.method')

    def resume_from(self, estimate, u=None) -> None:
        """As the identifier's; the discrete estimate restarts from G, H (P = p0 I)."""
        super().resume_from(estimate, u)
        self._rows = None

    def _guard(self, index, x) -> None:
        before = self.divergences
        super()._guard(index, x)
        if self.divergences != before:
            self._rows = None

    def _build_rows(self, Theta: np.ndarray) -> None:
        """One row estimator per row with a varying element, starting at ``Theta``."""
        mg, mh, _ = self._masks
        rows = []
        for i in range(self._n):
            unknown = np.concatenate([mg[i], mh[i]])
            if unknown.any():
                cols, known = np.flatnonzero(unknown), np.flatnonzero(~unknown)
                rows.append((i, cols, known, make_row(self.settings, Theta[i, cols], i)))
        self._rows = rows

    def _linear_step(self, h_ns: int, xl: np.ndarray, u0: np.ndarray) -> np.ndarray:
        if h_ns not in self._linear:
            if len(self._linear) > 64:
                self._linear.clear()
            self._linear[h_ns] = discrete(self.A, self.B, seconds(h_ns))
        Phi, Gd = self._linear[h_ns]
        return Phi @ xl + Gd @ u0

    def _step(self, t0, x0, u0, h, x, u) -> None:
        """One recursive update from sample (x0, u0) to sample x, ``h`` s later."""
        n, m = self._n, self._m
        cfg = self.config
        s = self._s.copy()
        G, H = s[self._sg].reshape(n, n), s[self._sh].reshape(n, m)
        if self._masks is None or self._masks[2] is not cfg:
            # a new configuration (a run-time change): new rows only if the masks changed
            mg, mh = varying_masks(cfg)
            if self._masks is None or not (np.array_equal(mg, self._masks[0])
                                           and np.array_equal(mh, self._masks[1])):
                self._rows = None
            self._masks = (mg, mh, cfg)
        phi = np.concatenate([x0, u0])
        with np.errstate(over='ignore', invalid='ignore'):
            if steps(ns(h), cfg.dt_ns) != 1:
                # not one step: no regression row; predict over h, keep the parameters
                self.skipped_intervals += 1
                Phi_h, Gd_h = discrete(G, H, h)
                s[self._sy] = Phi_h @ x0 + Gd_h @ u0
                s[self._sl] = self._linear_step(ns(h), s[self._sl], u0)
                self._s = s
                return
            # Theta = [Phi Gamma_d] of the current estimate (the known side's values)
            Phi_c, Gd_c = discrete(G, H, cfg.dt)
            Theta = np.hstack([Phi_c, Gd_c])
            if self._rows is None:
                self._build_rows(Theta)
            for i, cols, _, row in self._rows:
                Theta[i, cols] = row.theta
            # y[k+1] = Phi_k x[k] + Gamma_d,k u[k]: the a-priori one-step prediction
            s[self._sy] = Theta @ phi
            for i, cols, known, row in self._rows:
                # target_i = x_i[k+1] - sum_fixed Theta_ij phi_j
                row.update(phi[cols], x[i] - Theta[i, known] @ phi[known])
                Theta[i, cols] = row.theta
            try:
                Gn, Hn = continuous(Theta[:, :n], Theta[:, n:], cfg.dt)
            except (FitError, np.linalg.LinAlgError, ValueError):
                self.conversion_failures += 1
                Gn, Hn = G, H
            if not (np.isfinite(Gn).all() and np.isfinite(Hn).all()):
                self.conversion_failures += 1
                Gn, Hn = G, H
        # a fixed element never moves
        s[self._sg] = np.where(self._masks[0], Gn, G).ravel()
        s[self._sh] = np.where(self._masks[1], Hn, H).ravel()
        s[self._sl] = self._linear_step(ns(h), s[self._sl], u0)
        self._s = s
