"""Running a scenario without ROS: the plant alone, sampled identification, joint integration.

Three ways to compute the same experiment, all from a :class:`~.scenario.Scenario`:

- :class:`PlantSimulation` steps the nonlinear plant under the control program, one sample
  per ``dt`` -- exactly what the plant simulator node publishes;
- :func:`run_sampled` feeds those samples to the sampled :class:`~.identifier.Identifier`
  (what the identifier node does, sample by sample);
- :func:`run_joint` integrates plant, identifier and linear model as one ODE with one
  integrator, as the thesis ran them on the IBM 370: the identifier then sees the exact
  plant state at every integrator stage, with no sampling.

Time: sample ``k`` is stamped ``t_ns = k dt_ns`` in integer nanoseconds
(:mod:`.clock`; computed, not accumulated, so no drift), and every time in seconds -- the
control program's argument, the integrators' -- is ``seconds(t_ns)``: the plant simulator
node, the identifier node and these functions compute from bit-identical times.
"""

from collections import deque
from dataclasses import dataclass
from dataclasses import replace

import numpy as np

from ebf_identifier.core.clock import sample_time_ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.compiled import JOINT_METHODS
from ebf_identifier.core.compiled import enabled_by_environment
from ebf_identifier.core.compiled import joint_run
from ebf_identifier.core.compiled import joint_system
from ebf_identifier.core.estimate import History
from ebf_identifier.core.estimate import history_from_estimates
from ebf_identifier.core.estimate import percent_error
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.integration import make_integrator

__all__ = ['PlantSample', 'PlantSimulation', 'PlantLeftEnvelope', 'SampleQueue', 'run_joint', 'run_sampled',
           'simulate_plant', 'true_states_at']


class PlantLeftEnvelope(RuntimeError):
    """The plant state left the model's validity envelope or became non-finite."""

    def __init__(self, index: int, t: float, reason: str):
        super().__init__(f'sample {index} (t = {t:.3f} s): {reason}')
        self.index, self.t, self.reason = index, t, reason


@dataclass(frozen=True)
class PlantSample:
    """One sample: index, stamp (ns), absolute and perturbation state and input."""

    index: int
    t_ns: int
    x_abs: np.ndarray
    u_abs: np.ndarray
    x: np.ndarray
    u: np.ndarray

    @property
    def t(self) -> float:
        """Sample time, s (from :attr:`t_ns`)."""
        return seconds(self.t_ns)


class PlantSimulation:
    """The nonlinear plant under its control program, stepped one ``dt`` at a time.

    :param scenario: the experiment.
    :param check_envelope: stop with :class:`PlantLeftEnvelope` when the state leaves the
        model's validity envelope (or is non-finite) instead of producing it.
    """

    def __init__(self, scenario, *, check_envelope: bool = True):
        self.scenario = scenario
        self.plant = scenario.make_plant()
        self.program = scenario.make_program(self.plant)
        self.dt = scenario.dt
        self.dt_ns = scenario.dt_ns
        self.samples_total = scenario.samples_total
        self._integrator = make_integrator(scenario.plant_integrator)
        self._check = check_envelope
        self.index = 0
        self._x = np.array(self.plant.x_ref, dtype=float)

    def _f(self, t, x):
        return self.plant.f(t, x, self.program.u(t))

    def current(self) -> PlantSample:
        """The sample at the current index."""
        t_ns = sample_time_ns(self.index, self.dt_ns)
        t = seconds(t_ns)
        u = np.asarray(self.program.u(t), dtype=float)
        if self._check:
            reason = self.plant.check_envelope(self._x, u)
            if reason is not None:
                raise PlantLeftEnvelope(self.index, t, reason)
        return PlantSample(index=self.index, t_ns=t_ns, x_abs=self._x.copy(), u_abs=u.copy(),
                           x=self._x - self.plant.x_ref, u=u - self.plant.u_ref)

    @property
    def finished(self) -> bool:
        """Whether the last sample of the program has been produced."""
        return self.index >= self.samples_total - 1

    def advance(self) -> PlantSample:
        """Integrate one step and return the new sample."""
        t = seconds(sample_time_ns(self.index, self.dt_ns))
        self._x = self._integrator.step(self._f, t, self._x, seconds(self.dt_ns))
        self.index += 1
        return self.current()

    def __iter__(self):
        yield self.current()
        while not self.finished:
            yield self.advance()


class SampleQueue:
    """The samples of a :class:`PlantSimulation` in order, some of them computed ahead.

    :meth:`take` returns the next sample (the first is the simulation's current one);
    :meth:`fill` computes up to ``count`` more ahead of time, e.g. while a node waits for
    its subscribers, so that fewer are computed while the graph runs. The samples are those
    of the simulation stepped one at a time, whenever they are computed. The plant leaving
    its envelope while computing ahead stops the filling; :meth:`take` raises the
    :class:`PlantLeftEnvelope` when its sample is due, after every sample before it.

    :param limit: samples held ahead at most.
    """

    def __init__(self, sim: PlantSimulation, limit: int = 100_000):
        self.sim = sim
        self.limit = limit
        self._ahead: deque = deque()
        self._error: PlantLeftEnvelope | None = None
        self._started = False

    def __len__(self) -> int:
        """Samples computed ahead and not taken yet."""
        return len(self._ahead)

    @property
    def exhausted(self) -> bool:
        """Nothing more to compute: the program's last sample is computed, or the plant
        left its envelope."""
        return self._error is not None or (self._started and self.sim.finished)

    def _compute(self) -> PlantSample:
        if not self._started:
            self._started = True
            return self.sim.current()
        return self.sim.advance()

    def fill(self, count: int) -> int:
        """Compute up to ``count`` samples ahead; return how many."""
        done = 0
        while done < count and len(self._ahead) < self.limit and not self.exhausted:
            try:
                self._ahead.append(self._compute())
            except PlantLeftEnvelope as exc:
                self._error = exc
                break
            done += 1
        return done

    def take(self) -> PlantSample:
        """The next sample.

        :raises PlantLeftEnvelope: its state is outside the model's envelope.
        :raises IndexError: past the program's last sample.
        """
        if self._ahead:
            return self._ahead.popleft()
        if self._error is not None:
            raise self._error
        if self._started and self.sim.finished:
            raise IndexError(f'no sample after the last one ({self.sim.index})')
        return self._compute()


def true_states_at(scenario, index) -> tuple:
    """The true plant's absolute states (N, n) and inputs (N, m) at the sample indices
    ``index`` (no sensors), and the plant: the truth that measured samples are scored
    against."""
    sim = PlantSimulation(scenario)
    xs, us = [], []
    for s in sim:
        xs.append(s.x_abs)
        us.append(s.u_abs)
    idx = np.asarray(index)
    return np.array(xs)[idx], np.array(us)[idx], sim.plant


def simulate_plant(scenario, *, check_envelope: bool = True) -> dict:
    """All published samples of the plant: arrays ``index``, ``t_ns`` (int64), ``t`` (s)
    (N,), ``x``, ``x_abs`` (N, n), ``u``, ``u_abs`` (N, m); measured by the scenario's
    sensors (``sensors.*``: noise, bias, quantisation, drops, jitter; off by default)."""
    sim = PlantSimulation(scenario, check_envelope=check_envelope)
    sensors = scenario.make_sensors()
    rng = sensors.generator()
    samples = []
    for sample in sim:
        # the published copy: measured (core.sensors), or None when dropped
        measured = sensors.measure(sample, sim.plant.x_ref, sim.plant.u_ref, rng,
                                   keep=sample.index == 0 or sim.finished)
        if measured is not None:
            samples.append(measured)
    t_ns = np.array([s.t_ns for s in samples], dtype=np.int64)
    return {
        'index': np.array([s.index for s in samples]),
        't_ns': t_ns, 't': seconds(t_ns),
        'x': np.array([s.x for s in samples]), 'u': np.array([s.u for s in samples]),
        'x_abs': np.array([s.x_abs for s in samples]),
        'u_abs': np.array([s.u_abs for s in samples]),
    }


def run_sampled(scenario, samples: dict | None = None) -> History:
    """The sampled identifier over the plant's samples (as the node graph computes it)."""
    samples = simulate_plant(scenario) if samples is None else samples
    return scenario.make_identifier().run(samples['t_ns'], samples['x'], samples['u'],
                                          index=samples.get('index'))


def run_joint(scenario, *, compiled: bool | None = None) -> History:
    """Plant, identifier and linear model as one ODE (the thesis's set-up).

    The combined state ``[x_abs, y, vec(G), vec(H), x_lin]`` is integrated by the scenario's
    identifier integrator (the thesis used one method for both; with ``'hpcg'`` the whole
    combined state is step-controlled, and its halvings and doublings are the estimates'
    ``step_halvings``, ``step_doublings``). The inputs are the control
    program evaluated at every stage time; gains are evaluated at the start of each step.

    :param compiled: run the whole loop in one compiled kernel (:mod:`.compiled`, numba) for
        the Lyapunov identifier with RK4 or Hamming, no robust law, no frozen elements, and
        the plants and programs of this package; anything else keeps this numpy loop, the
        reference.
        None: as ``EBF_COMPILED`` says (off unless ``1``).
    :raises ImportError: ``compiled=True`` without numba.
    """
    ident = scenario.make_identifier()
    plant = scenario.make_plant()
    program = scenario.make_program(plant)
    n = plant.n
    x_ref, u_ref = plant.x_ref, plant.u_ref
    step_ns, N = scenario.dt_ns, scenario.samples_total
    h = seconds(step_ns)
    # sample 0 initialises the identifier exactly as update() does
    u0 = np.asarray(program.u(0.0), dtype=float)
    first = ident.update(0, np.zeros(n) + (x_ref - x_ref), u0 - u_ref, index=0)
    z = np.concatenate([np.array(x_ref, dtype=float), ident.state_vector()])
    if compiled is None:
        compiled = enabled_by_environment()
    cfg = ident.config
    if (compiled and type(ident) is Identifier and cfg.integrator in JOINT_METHODS
            and cfg.robust_law is None and not (first.frozen_g.any() or first.frozen_h.any())):
        sysp = joint_system(plant, program)
        if sysp is not None:
            ts = seconds(sample_time_ns(np.arange(N), step_ns))
            Z, U, GL = joint_run(cfg.integrator, ts, h, z, sysp, cfg, ident.A, ident.B)
            return _joint_history(first, Z, U, GL, x_ref, cfg, step_ns)
    integ = make_integrator(cfg.integrator, cfg.integrator_tolerance,
                            cfg.integrator_past_limit)   # issue 27 hook

    def joint_rhs(t, z, gamma, lam):
        x_abs = z[:n]
        u_abs = np.asarray(program.u(t), dtype=float)
        out = np.empty_like(z)
        out[:n] = plant.f(t, x_abs, u_abs)
        out[n:] = ident.rhs(z[n:], x_abs - x_ref, u_abs - u_ref, gamma, lam)
        return out

    ests = [first]
    xs, us = [np.zeros(n)], [u0 - u_ref]
    for k in range(1, N):
        t0 = seconds(sample_time_ns(k - 1, step_ns))
        x0 = z[:n] - x_ref
        gamma, lam = ident.config.gains(x0, np.asarray(program.u(t0)) - u_ref)
        z = integ.step(lambda t, zz: joint_rhs(t, zz, gamma, lam), t0, z, h)
        if ident.project(z[n:]):
            # projection (core.laws): back in the box, and the multistep history restarted
            integ.reset()
        t_ns = sample_time_ns(k, step_ns)
        x = z[:n] - x_ref
        u = np.asarray(program.u(seconds(t_ns)), dtype=float) - u_ref
        est = ident.load_state(z[n:], t_ns, x, u, index=k)
        # the joint integrator's step control, not the (unused) identifier's
        control = (getattr(integ, 'halvings', 0), getattr(integ, 'doublings', 0))
        if control != (est.step_halvings, est.step_doublings):
            est = replace(est, step_halvings=control[0], step_doublings=control[1])
        ests.append(est)
        xs.append(x)
        us.append(u)
    return history_from_estimates(ests, np.array(xs), np.array(us))


def _joint_history(first, Z, U, GL, x_ref, config, step_ns) -> History:
    """The history of a compiled joint run from its states ``Z`` (N, n + L), inputs ``U``
    and gains ``GL`` (N, n, n + m): what :meth:`~.identifier.Identifier.load_state` makes
    of each sample, computed for all samples at once (the peak of ``|x|`` as a running
    maximum)."""
    N, n, m = len(Z), config.n, config.m
    nn, nm = n * n, n * m
    X = Z[:, :n] - x_ref
    s = Z[:, n:]
    yl = np.stack([s[:, :n], s[:, n + nn + nm:]])           # y, x_linear  (2, N, n)
    err = yl - X                                             # e, e_linear
    peak = np.maximum.accumulate(np.abs(X), axis=0)
    ne = 100.0 * err / np.maximum(peak, config.error_floor)
    pe = percent_error(err, X)
    zeros = np.zeros(N, dtype=np.int64)
    return History(
        x=X, u=U, index=np.arange(N, dtype=np.int64),
        t_ns=sample_time_ns(np.arange(N), step_ns),
        G=s[:, n:n + nn].reshape(N, n, n).copy(),
        H=s[:, n + nn:n + nn + nm].reshape(N, n, m).copy(),
        y=yl[0], e=err[0], x_linear=yl[1], e_linear=err[1],
        percent_error=pe[0], percent_error_linear=pe[1],
        normalized_error=ne[0], normalized_error_linear=ne[1],
        lyapunov=np.einsum('ki,ij,kj->k', err[0], config.P, err[0]),
        gamma=GL[:, :, :n].copy(), lam=GL[:, :, n:].copy(),
        gains_revision=zeros + first.gains_revision, samples_missed=zeros + first.samples_missed,
        step_halvings=zeros.copy(), step_doublings=zeros.copy(),
        frozen_g=np.zeros((N, n, n)), frozen_h=np.zeros((N, n, m)))
