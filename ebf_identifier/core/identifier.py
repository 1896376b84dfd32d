"""Narendra's Lyapunov model-reference identifier, driven by samples.

The identifier (thesis eq. 26, 30, 31; Narendra & Kudva 1974)::

    ydot = C (y - x) + G x + H u                    (26)
    Gdot = -Gamma (*) (P e x^T)                     (30)
    Hdot = -Lambda (*) (P e u^T)                    (31)
    e    = y - x

with ``x`` (n) and ``u`` (m) the state and input *perturbations* from the reference point
and ``(*)`` the element-by-element product. With C negative definite, P positive definite
and Q = -(C^T P + P C) positive definite, ``V = e^T P e + sum |phi_i|^2 + sum |psi_i|^2``
(eq. 9) does not increase while A, B are constant, so the error equation is globally
stable (eq. 15); when the coefficients vary, the error stays bounded near zero.

Beside it, the linear model of the experiment, ``x_lin_dot = A x_lin + B u`` with A, B the
linearisation at the reference, is integrated from the same inputs, so every estimate
carries both errors, as the thesis reports them.

:class:`Identifier` sees only samples ``(t_ns, x_k, u_k)``, as the identifier node does,
stamped in integer nanoseconds (:mod:`.clock`). :meth:`Identifier.update` takes one sample
and returns one :class:`~.estimate.Estimate`; :meth:`Identifier.run` takes arrays of
samples and returns a :class:`~.estimate.History`. Both use the same step
(:meth:`Identifier._advance`), so their results are identical.

Between two samples the identifier ODE is integrated over the real elapsed time
``h = seconds(t_ns[k+1] - t_ns[k])`` (from the integer difference) by the configured
integrator:

- ``hamming`` evaluates the right-hand side only at sample times, so it uses the samples
  exactly;
- ``rk4`` also needs ``x`` and ``u`` at ``t_k + h/2``; they are interpolated linearly between
  the two samples (first-order hold). That is the one approximation of sampled against
  joint integration (see :mod:`ebf_identifier.core.simulate` for the joint one).
- ``hpcg`` (Hamming with step-size control) evaluates at sub-step times ``t_k + j h / 2^L``
  when it has halved its step; there, too, ``x`` and ``u`` are the first-order hold of the
  two samples: the samples stay the only inputs. Its halvings and doublings are counted in
  every estimate (``step_halvings``, ``step_doublings``).

Gains (schedules of Table 2) are evaluated from the sample at the start of each interval and
held over it.

Robust laws and identifiability (issue 13): with ``config.law`` on, :func:`.laws.modify`
changes the update of eq. 30, 31 inside :meth:`Identifier.rhs` (sigma, e1, dead zone,
projection, normalisation) and :func:`.laws.clip` keeps a projected element in its box after
each step (:meth:`Identifier.project`; a clip that moved an element restarts the integrator's
history); with nothing on, neither is called. :attr:`Identifier.monitor`
(:mod:`.identifiability`) sees every accepted sample and leaves the estimates unchanged, unless
``freeze_unexcited`` freezes the elements it reports unexcited (``frozen_g``, ``frozen_h``).

(Over 400 lines: the ODE, its sample loop, the gap and divergence handling and the resume
share one state, which is clearest in one class.)

Robustness (docs/failure.md). Every sample is checked before it is used
(:mod:`.admission`); a bad one raises :class:`SampleRejected` with a reason code
(``'shape'``, ``'non_finite'``, ``'envelope'``, ``'stamp_not_increasing'``,
``'index_not_increasing'``, ``'implausible_jump'``) and leaves the state exactly as it was.
A sample must be plausible against the run (its step ahead at most ``max_jump`` samples,
its stamp advanced with its index, within ``samples_total`` when the run's length is known),
so one far-future sample cannot become the last sample that every later good one is
compared with. A genuine discontinuity is confirmed by :data:`~.admission.CONFIRM_SAMPLES`
mutually plausible samples in a row (:class:`~.admission.Timeline`); the integration then
starts again at the last of them (G, H kept; :attr:`Identifier.timeline_restarts`).

A *gap* (samples missing between two accepted ones, from the indices or, with ``dt``
known, from the stamps) adds to :attr:`Identifier.samples_missed`. Up to ``max_gap`` dt it is
integrated over the real elapsed time (Hamming restarts its history, as for any change of
step); beyond it the identifier does not integrate across it: the integrator history is
reset, ``y`` and ``x_linear`` start again at the new sample, G and H are kept
(:attr:`Identifier.gap_restarts`).

The *divergence guard* checks the state after every step: when an element of y, G or H is
beyond ``bound`` in magnitude or anything is non-finite, G and H go back to the last good
checkpoint (taken every ``checkpoint_interval`` samples; the older of the last two, so
that it predates the runaway) or to G0, H0 (``on_divergence='initial'``), y and x_linear
restart at the sample, the integrator history is reset, and
:attr:`Identifier.divergences` / :attr:`Identifier.last_divergence` record it. No
non-finite value is ever kept in the state or returned.
"""

import numpy as np

from ebf_identifier.core.admission import check_sample
from ebf_identifier.core.admission import check_stamp
from ebf_identifier.core.admission import REJECT_REASONS
from ebf_identifier.core.admission import SampleRejected
from ebf_identifier.core.admission import Timeline
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.estimate import Estimate
from ebf_identifier.core.estimate import History
from ebf_identifier.core.estimate import history_from_estimates
from ebf_identifier.core.estimate import percent_error
from ebf_identifier.core.identifiability import Identifiability
from ebf_identifier.core.identifiability import Monitor
from ebf_identifier.core.compiled import enabled_by_environment
from ebf_identifier.core.compiled import kernels
from ebf_identifier.core.compiled import schedule_tables
from ebf_identifier.core.integrators import Hamming
from ebf_identifier.core.integration import make_integrator
from ebf_identifier.core.laws import clip
from ebf_identifier.core.laws import modify

__all__ = ['Estimate', 'History', 'Identifier', 'REJECT_REASONS', 'SampleRejected',
           'divergence_reason', 'percent_error']


def gap(index: int, last_index: int, h_ns: int, step_ns: int | None) -> tuple[int, float]:
    """The samples missed between the last accepted sample and this one, and the steps of
    ``dt`` between their stamps (from the indices where ``dt`` is not known): the one gap
    rule of the single identifier and of the ensemble."""
    steps = h_ns / step_ns if step_ns is not None else float(index - last_index)
    missed = index - last_index - 1
    if step_ns is not None:
        missed = max(missed, int(round(steps)) - 1)
    return missed, steps


def divergence_reason(s, n: int, m: int, bound: float) -> str:
    """Why the state ``s = [y, vec(G), vec(H), x_linear]`` tripped the divergence guard:
    the first non-finite element, or the first one of y, G, H beyond ``bound``."""
    nn, nm = n * n, n * m
    parts = (('y', slice(0, n), (n,)), ('G', slice(n, n + nn), (n, n)),
             ('H', slice(n + nn, n + nn + nm), (n, m)),
             ('x_linear', slice(n + nn + nm, 2 * n + nn + nm), (n,)))
    for name, sl, shape in parts:
        part = s[sl]
        bad = np.flatnonzero(~np.isfinite(part))
        if bad.size:
            where = np.unravel_index(int(bad[0]), shape)
            return f'{name}{list(map(int, where))} is not finite'
        if name != 'x_linear':
            big = np.flatnonzero(np.abs(part) > bound)
            if big.size:
                where = np.unravel_index(int(big[0]), shape)
                return (f'|{name}{list(map(int, where))}| = {abs(part[big[0]]):.3g} > bound '
                        f'{bound:.3g}')
    return 'state out of bounds'


class Identifier:
    """The sampled identifier: one :meth:`update` per sample.

    :param config: gains, initial values, integrator.
    :param A: linear-model state matrix (n, n); defaults to ``config.G0``.
    :param B: linear-model input matrix (n, m); defaults to ``config.H0``.
    :param samples_total: samples in the run (the plant's description: duration / dt + 1);
        a sample beyond it is rejected. None: unknown, unbounded.
    :param compiled: use the compiled kernels of :mod:`.compiled` (numba) for the thesis law;
        None: as ``EBF_COMPILED`` says (off unless ``1``). The numpy code is the reference.
    :raises ImportError: ``compiled=True`` without numba.
    """

    #: the estimator (:mod:`.estimators`): this one is the thesis's
    method = 'lyapunov'

    def __init__(self, config: IdentifierConfig, *, A=None, B=None,
                 samples_total: int | None = None, compiled: bool | None = None):
        self.config = config
        if compiled is None:
            compiled = enabled_by_environment()
        #: the compiled kernels (:mod:`.compiled`), or None: numpy
        self.kernels = kernels() if compiled else None
        self._gains_packed = self._matrices_packed = None
        # the compiled Hamming step's [x, u] and zeros (made at its first use), the
        # compiled gains lookup and the outputs it made with them (_gains_at)
        self._buffers = self._band_key = self._fused = None
        self.samples_total = None if samples_total is None else int(samples_total)
        n, m = config.n, config.m
        self.A = np.array(config.G0 if A is None else A, dtype=float).reshape(n, n)
        self.B = np.array(config.H0 if B is None else B, dtype=float).reshape(n, m)
        self._n, self._m = n, m
        nn, nm = n * n, n * m
        # slices of the flat state s = [y, vec(G), vec(H), x_lin]
        self._sy = slice(0, n)
        self._sg = slice(n, n + nn)
        self._sh = slice(n + nn, n + nn + nm)
        self._sl = slice(n + nn + nm, 2 * n + nn + nm)
        # the elements of y and x_linear in s, for the outputs
        self._yl = np.r_[0:n, n + nn + nm:2 * n + nn + nm]
        self._integrator = make_integrator(config.integrator, config.integrator_tolerance,
                                           config.integrator_past_limit)   # issue 27 hook
        # step-control counts of integrators replaced by a run-time change
        self._control_base = (0, 0)
        self._dt_ns = config.dt_ns
        self.gains_revision = 0
        #: samples not processed before the last accepted one (index or stamp gaps)
        self.samples_missed = 0
        #: gaps seen, and those beyond ``max_gap`` (integration started again)
        self.gaps = 0
        self.gap_restarts = 0
        #: new timelines confirmed (:class:`~.admission.Timeline`)
        self.timeline_restarts = 0
        self._timeline = Timeline()
        #: divergence-guard interventions, and the last one as ``(index, reason)``
        self.divergences = 0
        self.last_divergence: tuple[int, str] | None = None
        self._pending_config: IdentifierConfig | None = None
        self._s: np.ndarray | None = None
        # the last accepted sample: (index, t_ns, x, u)
        self._last: tuple[int, int, np.ndarray, np.ndarray] | None = None
        self._peak = np.zeros(n)
        self._gains = None
        self._restart_next = False
        # checkpoints of (G, H) for the divergence guard: [older, newer], and the index
        # of the newer one
        self._checkpoints: list[tuple[np.ndarray, np.ndarray]] = []
        self._checkpoint_index = -1
        #: the identifiability monitor (:mod:`.identifiability`; None: off), its last report
        #: (:attr:`identifiability`), the ``(index, t_ns)`` of a report due and not made yet,
        #: and the keep masks of the elements it freezes (None: none frozen)
        self.monitor = self._make_monitor(config)
        self._identifiability = None
        self._report_due = None
        self._frozen = None
        self._no_frozen = (np.zeros((n, n)), np.zeros((n, m)))
        for a in self._no_frozen:
            a.setflags(write=False)

    # ------------------------------------------------------------------ state
    @property
    def started(self) -> bool:
        """Whether the first sample has been seen."""
        return self._s is not None

    @property
    def integrator_restarts(self) -> int:
        """How often the multistep history was restarted (0 for RK4)."""
        return self._integrator.restarts

    def step_control(self) -> tuple[int, int]:
        """Sub-step halvings and doublings of a step-controlled integrator (``'hpcg'``)
        so far, ``(0, 0)`` for the fixed-step ones."""
        b = self._control_base
        return (b[0] + getattr(self._integrator, 'halvings', 0),
                b[1] + getattr(self._integrator, 'doublings', 0))

    def state(self) -> dict:
        """A copy of everything the next update depends on (for checks and restarts)."""
        return {
            's': None if self._s is None else self._s.copy(),
            'last': None if self._last is None else (
                self._last[0], self._last[1], self._last[2].copy(), self._last[3].copy()),
            'peak': self._peak.copy(),
            'counters': (self.samples_missed, self.gaps, self.gap_restarts, self.divergences,
                         self.gains_revision, self._restart_next),
            'checkpoints': [(g.copy(), h.copy()) for g, h in self._checkpoints],
            'integrator_history': self._integrator.history(),
        }

    def resume_from(self, estimate: Estimate, u=None) -> None:
        """Continue from a published estimate (a restart after a crash).

        G, H, y, x_linear continue from the estimate, and so do ``samples_missed`` and
        ``gains_revision``; the sample state is ``x = y - e``. The multistep history is not
        in the estimate, so a Hamming integrator starts again with RK4 steps from here.

        :param estimate: the last estimate of the run.
        :param u: the input of that sample; ``None`` when it is not known (an estimate carries
            no u): the next sample then starts the integration again (as after a gap beyond
            ``max_gap``: y and x_linear restart at it, G and H continue from here).
        :raises ValueError: for non-finite values or wrong shapes.
        """
        n, m = self._n, self._m
        est = estimate
        s = np.empty(self._sl.stop)
        s[self._sy] = np.asarray(est.y, dtype=float).reshape(n)
        s[self._sg] = np.asarray(est.G, dtype=float).reshape(n * n)
        s[self._sh] = np.asarray(est.H, dtype=float).reshape(n * m)
        s[self._sl] = np.asarray(est.x_linear, dtype=float).reshape(n)
        x = (np.asarray(est.y, dtype=float) - np.asarray(est.e, dtype=float)).reshape(n)
        known_u = u is not None
        u = np.zeros(m) if u is None else np.asarray(u, dtype=float).reshape(m).copy()
        if not (np.isfinite(s).all() and np.isfinite(x).all() and np.isfinite(u).all()):
            raise ValueError('resume: non-finite values in the estimate')
        index = int(est.index)
        self._s = s
        self._last = (index, check_stamp(est.t_ns), x, u)
        self._peak = np.abs(x)
        self._gains = self.config.gains(x, u)
        self._restart_next = not known_u
        self.samples_missed = int(est.samples_missed)
        self.gains_revision = int(est.gains_revision)
        self._checkpoints = [(s[self._sg].copy(), s[self._sh].copy())]
        self._checkpoint_index = index
        self._integrator.reset()

    def set_config(self, config: IdentifierConfig) -> None:
        """Use new gains from the next sample on (applied at a sample boundary).

        :raises ValueError: if the dimensions differ.
        """
        if (config.n, config.m) != (self._n, self._m):
            raise ValueError(f'new config has n, m = {config.n}, {config.m}; the identifier '
                             f'runs with {self._n}, {self._m}')
        self._pending_config = config

    # ------------------------------------------------------------------ model
    def rhs(self, s, x, u, gamma, lam) -> np.ndarray:
        """The identifier ODE (eq. 26, 30, 31) and the linear model, ``sdot``.

        :param s: state ``[y, vec(G), vec(H), x_linear]``, shape (2n + n^2 + n m,).
        :param x: state perturbation (n,); ``u``: input perturbation (m,).
        :param gamma: gains Gamma (n, n); ``lam``: gains Lambda (n, m).
        """
        cfg = self.config
        if self.kernels is not None and cfg.robust_law is None and self._frozen is None:
            return self.kernels.rhs(s, np.concatenate((x, u)), self._packed_gains(gamma, lam),
                                    self._packed_matrices(), np.empty_like(s))
        n, m = self._n, self._m
        sg, sh, sl = self._sg, self._sh, self._sl
        e = s[:n] - x
        Pe = cfg.P @ e
        out = np.empty_like(s)
        # ydot = C (y - x) + G x + H u                       (26)
        out[:n] = cfg.C @ e + s[sg].reshape(n, n) @ x + s[sh].reshape(n, m) @ u
        # Gdot = -Gamma (*) (P e x^T)                        (30)
        np.multiply(gamma, np.multiply.outer(Pe, -x), out=out[sg].reshape(n, n))
        # Hdot = -Lambda (*) (P e u^T)                       (31)
        np.multiply(lam, np.multiply.outer(Pe, -u), out=out[sh].reshape(n, m))
        if cfg.robust_law is not None or self._frozen is not None:
            # the robust modifications of the law and the monitor's freeze (core.laws)
            modify(cfg.robust_law, self._frozen, out[sg].reshape(n, n),
                   out[sh].reshape(n, m), s[sg].reshape(n, n), s[sh].reshape(n, m), e, Pe, x, u)
        # linear model: x_lin_dot = A x_lin + B u
        out[sl] = self.A @ s[sl] + self.B @ u
        return out

    def project(self, s) -> bool:
        """Keep the G, H part of the state ``s`` (flat, as :meth:`rhs` takes it) in the
        projection box, in place (:func:`.laws.clip`); whether an element was moved.

        After every step of the sampled and of the joint integration; the caller restarts
        its integrator's history when it returns True.
        """
        if self.config.robust_law is None:
            return False
        n, m = self._n, self._m
        return clip(self.config.robust_law, s[self._sg].reshape(n, n),
                    s[self._sh].reshape(n, m))

    # ------------------------------------------------------------------ samples
    def _advance(self, index, t_ns, x, u) -> Estimate:
        """Take one checked sample: integrate from the previous one, then evaluate outputs."""
        if self._report_due is not None:    # of the window as it was at the previous sample
            self._make_report()
        if self._s is None:
            s = np.empty(self._sl.stop)
            s[self._sy] = x
            s[self._sg] = self.config.G0.ravel()
            s[self._sh] = self.config.H0.ravel()
            s[self._sl] = x
            self._s = s
            # a first sample after index 0: the ones before it were missed
            self.samples_missed += max(int(index), 0)
            gamma, lam = self._gains_at(x, u)
            self._checkpoints = [(self.config.G0.copy(), self.config.H0.copy())]
            self._checkpoint_index = index
        else:
            li, t0_ns, x0, u0 = self._last
            # the elapsed time from the integer stamps: h = seconds(t_k+1 - t_k)
            h_ns = t_ns - t0_ns
            missed, steps = gap(index, li, h_ns, self._dt_ns)
            if missed > 0:
                self.gaps += 1
                self.samples_missed += missed
            if self._restart_next or (missed > 0 and steps > self.config.max_gap):
                self._restart_at(x)
                self.gap_restarts += int(not self._restart_next)
                self._restart_next = False
            else:
                self._step(seconds(t0_ns), x0, u0, seconds(h_ns), x, u)
            if self._pending_config is not None:
                new = self._pending_config
                if (new.integrator, new.integrator_tolerance, new.integrator_past_limit) != (
                        self.config.integrator, self.config.integrator_tolerance,
                        self.config.integrator_past_limit):
                    self._control_base = self.step_control()
                    self._integrator = make_integrator(   # issue 27 hook: past_limit
                        new.integrator, new.integrator_tolerance, new.integrator_past_limit)
                if (new.monitor, new.varying()) != (self.config.monitor, self.config.varying()):
                    self.monitor, self._frozen = self._make_monitor(new), None
                self.config = self._pending_config
                self._dt_ns = self.config.dt_ns
                self._pending_config = None
                self.gains_revision += 1
            gamma, lam = self._gains_at(x, u)
            self._guard(index, x)
        if self.monitor is not None:
            self._watch(index, t_ns, x, u)
        self._last = (index, t_ns, x, u)
        self._gains = (gamma, lam)
        return self._outputs(index, t_ns, x, gamma, lam)

    def _make_monitor(self, config) -> Monitor | None:
        mon = config.monitor
        return None if mon is None or not mon.enabled else Monitor(
            mon, config.n, config.m, config.varying(),
            gains=(config.gamma_base, config.lambda_base))   # issue 27 hook: relative floor

    @property
    def identifiability(self) -> Identifiability | None:
        """The monitor's last report (None: none yet, or no monitor).

        A report falls due at a sample (at the monitor's rate) and is made when it is first
        looked at, or at the next sample at the latest: the same report of the same window
        either way. So a node can publish the sample's estimate before it pays for the
        report's eigen-decompositions (0.4 to 0.7 ms on a cold cache, twice a second), which
        would otherwise lie on the path of one sample in fifty. A monitor that freezes
        unexcited elements reports at once: its masks act on this sample's estimate.
        """
        if self._report_due is not None:
            self._make_report()
        return self._identifiability

    def _make_report(self) -> None:
        index, t_ns = self._report_due
        self._report_due = None
        self._identifiability = self.monitor.report(index, t_ns)
        self._frozen = self.monitor.keep_masks(self._identifiability)

    def _watch(self, index, t_ns, x, u) -> None:
        """Feed the monitor; at its rate, its report (and the elements it freezes)."""
        self.monitor.add(t_ns, x, u)
        if self.monitor.due(t_ns):
            self._report_due = (index, t_ns)
            if self.monitor.config.freeze_unexcited:
                self._make_report()

    def _restart_at(self, x) -> None:
        """Start the integration again at sample state ``x``: y, x_linear = x; G, H kept."""
        s = self._s.copy()
        s[self._sy] = x
        s[self._sl] = x
        self._s = s
        self._integrator.reset()

    def _guard(self, index, x) -> None:
        """The divergence guard: back to a good G, H when the state runs away."""
        s = self._s
        cfg = self.config
        fused = self._fused
        # one pass: NaN compares False, so "not <= bound" also catches non-finite values
        if (fused[3] if fused is not None and fused[0] is s
                else self.kernels.inside(s, self._sl.start, cfg.bound)
                if self.kernels is not None
                else np.abs(s[:self._sl.start]).max() <= cfg.bound
                and np.isfinite(s[self._sl]).all()):
            if index - self._checkpoint_index >= cfg.checkpoint_interval:
                self._checkpoints = (self._checkpoints + [
                    (s[self._sg].copy(), s[self._sh].copy())])[-2:]
                self._checkpoint_index = index
            return
        self.divergences += 1
        self.last_divergence = (int(index), self._divergence_reason(s))
        if cfg.on_divergence == 'last' and self._checkpoints:
            G, H = self._checkpoints[0]
            self._checkpoints = self._checkpoints[:1]
        else:
            G, H = cfg.G0, cfg.H0
        good = np.empty_like(s)
        good[self._sy] = x
        good[self._sg] = np.ravel(G)
        good[self._sh] = np.ravel(H)
        xl = s[self._sl]
        good[self._sl] = xl if np.isfinite(xl).all() and np.abs(xl).max() <= cfg.bound else x
        self._s = good
        self._checkpoint_index = index
        self._integrator.reset()

    def _divergence_reason(self, s) -> str:
        return divergence_reason(s, self._n, self._m, self.config.bound)

    def _step(self, t0, x0, u0, h, x, u) -> None:
        """Integrate the identifier ODE from the previous sample to this one."""
        # the gains in force at the previous sample (published with its estimate)
        gamma, lam = self._gains
        rhs = self.rhs

        def fun(tau, s):
            # The samples themselves at the ends of the interval (all Hamming needs);
            # a first-order hold in between (RK4's midpoint stages).
            a = (tau - t0) / h
            if a <= 1e-9:
                return rhs(s, x0, u0, gamma, lam)
            if a >= 1.0 - 1e-9:
                return rhs(s, x, u, gamma, lam)
            return rhs(s, x0 + a * (x - x0), u0 + a * (u - u0), gamma, lam)
        if (self.kernels is not None and isinstance(self._integrator, Hamming)
                and self.config.robust_law is None and self._frozen is None):
            # the kernels raise no floating-point warnings: no errstate (2 us a sample)
            self._s = self._integrator.step(fun, t0, self._s, h,
                                            pmc=self._compiled_pmc(x, u, gamma, lam))
        else:
            # a runaway overflows quietly here; the guard right after handles it
            with np.errstate(over='ignore', invalid='ignore'):
                self._s = self._integrator.step(fun, t0, self._s, h)
        if self.project(self._s):
            # the clipped state is not on the path the multistep history describes
            self._integrator.reset()

    def _gains_at(self, x, u):
        """:meth:`~.config.IdentifierConfig.gains` at this sample. With the kernels, one
        kernel call (``sample``) also makes the divergence guard's test and the estimate's
        outputs of the state as it is now (kept in ``_fused`` for :meth:`_guard` and
        :meth:`_outputs`, which recompute them if the guard replaced the state), and finds
        the schedules' bands, by which the configuration looks its gains up
        (:meth:`~.config.IdentifierConfig.gains_in_bands`; 1 us instead of 2.6 for Table 2's
        nine)."""
        cfg = self.config
        if self.kernels is None:
            return cfg.gains(x, u)
        key = self._band_key
        if key is None or key[0] is not cfg:
            rows, bands = schedule_tables(cfg)
            key = self._band_key = (cfg, rows, bands, np.empty(self._n + self._m),
                                    np.empty(len(rows), dtype=np.int64))
        _, rows, bands, xu, points = key
        xu[:self._n] = x
        xu[self._n:] = u
        s = self._s
        out = np.empty(6 * self._n + s.size)
        lyapunov, inside = self.kernels.sample(s, xu, self._peak, cfg.error_floor, cfg.P,
                                               rows, bands, cfg.bound, points, out)
        self._fused = (s, out, lyapunov, inside)
        return cfg.gains_in_bands(tuple(points.tolist()))

    def _packed_gains(self, gamma, lam) -> np.ndarray:
        """``[Gamma | Lambda]`` for the kernels, kept while the same arrays come back (the
        configuration returns the same arrays for the same schedule bands)."""
        key = self._gains_packed
        if key is None or key[0] is not gamma or key[1] is not lam:
            key = self._gains_packed = (gamma, lam, np.hstack((gamma, lam)))
        return key[2]

    def _packed_matrices(self) -> np.ndarray:
        """``[C | P | A | B]`` for the kernels, made again when the configuration changes."""
        key = self._matrices_packed
        if key is None or key[0] is not self.config:
            cfg = self.config
            key = self._matrices_packed = (cfg, np.hstack((cfg.C, cfg.P, self.A, self.B)))
        return key[1]

    def _compiled_pmc(self, x, u, gamma, lam):
        """A :func:`~.integrators.hamming_pmc` by the compiled kernel, whose corrector
        evaluates the right-hand side at this interval's end sample ``x``, ``u``."""
        # [x, u] kept between samples (the kernel reads it during its call only), and zeros
        # for p_n, c_n before the first modifier
        if self._buffers is None or self._buffers[1].size != self._s.size:
            self._buffers = (np.empty(self._n + self._m), np.zeros(self._s.size))
        xu, zero = self._buffers
        xu[:self._n] = x
        xu[self._n:] = u
        gl, mats = self._packed_gains(gamma, lam), self._packed_matrices()
        kernel = self.kernels.pmc

        def pmc(fun, t, h, ys, fs, pc):
            pn, cn = (zero, zero) if pc is None else pc
            # fresh: the integrator keeps p, c, y_{n+1} and f(y_{n+1})
            work = np.empty((6, zero.size))
            kernel(ys[0], ys[1], ys[3], fs[0], fs[1], fs[2], pn, cn, h, xu, gl, mats, work)
            return work[0], work[3], work[4], work[5]
        return pmc

    def _outputs(self, index, t_ns, x, gamma, lam) -> Estimate:
        n, m = self._n, self._m
        s = self._s
        nn = n * n
        fused, self._fused = self._fused, None
        if self.kernels is not None:
            if fused is not None and fused[0] is s:
                # made with the gains from this very state (_gains_at)
                out, lyapunov = fused[1], fused[2]
            else:
                # one fresh array for all of the estimate's: 8 vectors, then G, H
                out = np.empty(6 * n + s.size)
                cfg = self.config
                lyapunov = self.kernels.outputs(s, x, self._peak, cfg.error_floor, cfg.P, out)
            y, xl, e, el, pe, pel, ne, nel = out[:8 * n].reshape(8, n)
            G, H = out[8 * n:8 * n + nn].reshape(n, n), out[8 * n + nn:].reshape(n, m)
        else:
            # y and x_linear in one array, e and e_linear in one subtraction; G, H one copy
            # (the estimate's arrays are views of these fresh arrays, never of the state)
            gh = s[self._sg.start:self._sh.stop].copy()
            G, H = gh[:nn].reshape(n, n), gh[nn:].reshape(n, m)
            yl = s[self._yl].reshape(2, n)
            err = yl - x
            np.maximum(self._peak, np.abs(x), out=self._peak)
            denom = np.maximum(self._peak, self.config.error_floor)
            (pe, pel), (ne, nel) = percent_error(err, x), 100.0 * err / denom
            (y, xl), (e, el) = yl, err
            lyapunov = float(e @ self.config.P @ e)
        halvings, doublings = self.step_control()
        frozen = self._no_frozen if self._frozen is None else (1.0 - self._frozen[0],
                                                               1.0 - self._frozen[1])
        return Estimate.trusted(
            index=index, t_ns=t_ns, G=G, H=H, y=y, e=e, x_linear=xl, e_linear=el,
            percent_error=pe, percent_error_linear=pel,
            normalized_error=ne, normalized_error_linear=nel,
            lyapunov=lyapunov,
            # gains() returns the config's read-only arrays or fresh ones: no copy needed
            gamma=gamma, lam=lam,
            gains_revision=self.gains_revision, samples_missed=self.samples_missed,
            step_halvings=halvings, step_doublings=doublings,
            frozen_g=frozen[0], frozen_h=frozen[1], method=self.method)

    def update(self, t_ns: int, x, u, index: int | None = None) -> Estimate:
        """Take one sample and return the estimate at its time.

        :param t_ns: sample stamp, integer ns (strictly increasing; :mod:`.clock`).
        :param x: state perturbation, shape (n,).
        :param u: input perturbation, shape (m,).
        :param index: sample index (default: previous + 1, or 0).
        :raises SampleRejected: the sample is unusable; the state is unchanged.
        :raises TypeError: ``t_ns`` is not an integer.
        """
        t_ns = check_stamp(t_ns)
        x = np.array(x, dtype=float).ravel()
        u = np.array(u, dtype=float).ravel()
        if index is None:
            index = 0 if self._last is None else self._last[0] + 1
        return self._admit(int(index), t_ns, x, u)

    def _admit(self, index, t_ns, x, u) -> Estimate:
        """Check a sample (:mod:`.admission`), then take it; a confirmed new timeline
        starts the integration again at it."""
        try:
            check_sample(index, t_ns, x, u, self._last, self.config, self.samples_total)
        except SampleRejected as exc:
            if not (exc.confirmable and self._timeline.offer(
                    index, t_ns, self._dt_ns, self.config.max_jump)):
                raise
            self.timeline_restarts += 1
            self._restart_next = True
        else:
            self._timeline.clear()
        return self._advance(index, t_ns, x, u)

    def run(self, t_ns, X, U, index=None) -> History:
        """Take N samples at once; identical to N calls of :meth:`update`.

        :param t_ns: sample stamps, integer ns, shape (N,).
        :param X: state perturbations, shape (N, n).
        :param U: input perturbations, shape (N, m).
        :param index: sample indices, shape (N,) (default 0..N-1 after the last one).
        """
        t_ns = np.asarray(t_ns).ravel()
        if t_ns.size and t_ns.dtype.kind not in 'iu':
            raise TypeError(f't_ns: expected integer nanoseconds (see core.clock), got an '
                            f'array of {t_ns.dtype}')
        N = len(t_ns)
        X = np.asarray(X, dtype=float).reshape(N, self._n)
        U = np.asarray(U, dtype=float).reshape(N, self._m)
        start = 0 if self._last is None else self._last[0] + 1
        idx = np.arange(start, start + N) if index is None else np.asarray(index, dtype=int)
        ests = []
        for k in range(N):
            xk, uk = X[k].copy(), U[k].copy()
            ests.append(self._admit(int(idx[k]), int(t_ns[k]), xk, uk))
        return history_from_estimates(ests, X, U)

    # ------------------------------------------------------------------ joint integration
    def state_vector(self) -> np.ndarray | None:
        """A copy of the state ``[y, vec(G), vec(H), x_linear]`` (None before the first sample)."""
        return None if self._s is None else self._s.copy()

    def load_state(self, s, t_ns: int, x, u, index: int) -> Estimate:
        """Take state ``s`` as integrated by someone else to sample ``(t_ns, x, u)``.

        For an integration of this identifier's :meth:`rhs` jointly with the plant
        (:func:`~.simulate.run_joint`): the state becomes ``s`` at that sample, its gains
        are evaluated there, and its estimate is returned. No admission check, no guard.
        """
        x = np.array(x, dtype=float).ravel()
        u = np.array(u, dtype=float).ravel()
        self._s = np.array(s, dtype=float).reshape(self._sl.stop)
        self._last = (int(index), check_stamp(t_ns), x, u)
        self._gains = self.config.gains(x, u)
        return self._outputs(int(index), int(t_ns), x, *self._gains)
