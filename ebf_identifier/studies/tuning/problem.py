"""What one evaluation of gain sets needs: the samples, the scenario, the window, the objective.

A :class:`Problem` is plain data (a flat parameter dict, numpy arrays, numbers), so it
pickles to a Dask worker and gives the same numbers wherever it runs. It is made from a
scenario (simulated here: its samples, and the true trajectory's local Jacobian) or from a
bag of the project's ``/ebf/plant/sample`` messages (its stored scenario, or one given):

- :func:`load_source` reads a source once: :class:`Source` (samples, parameters, truth);
- :meth:`Source.problem` cuts it into the problem that is fitted (the identifier runs over
  the first ``train`` fraction of the samples and is scored there) and
  :meth:`Source.validation` the one that validates (it runs over every sample and is scored
  on the later part only, which the fit never saw), or scores a second run whole.

A *member* is a gain set: a dict of dotted scenario parameters (``{'identifier.Gamma':
[...], 'identifier.C': [...]}``) applied over :attr:`Problem.parameters`.
"""

from dataclasses import dataclass
from dataclasses import replace
import math
import pathlib

import numpy as np

from ebf_identifier.core.clock import seconds
from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.linearize import jacobians_along
from ebf_identifier.core.scenario import from_parameters
from ebf_identifier.core.schedule import element_index
from ebf_identifier.core.simulate import true_states_at
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.core.errors import UserError

__all__ = ['AFTER_STARTUP', 'OBJECTIVES', 'Problem', 'Source', 'check_elements', 'is_bag',
           'load_source', 'schedule_name', 'without_schedules']

#: s: the first seconds of a run are not scored (start-up of e; as compare.AFTER_STARTUP)
AFTER_STARTUP = 5.0
#: objective -> what it is (all in %, lower is better)
OBJECTIVES = {
    'free_run': 'rms free-run prediction error of xdot = G x + H u frozen at the start of '
                'each horizon, in % of the rms state (data alone)',
    'ident_error': 'rms identification error e = y - x in % of the rms state (data alone)',
    'coef_jacobian': 'rms over the varying elements of rms_t(estimate - J) / rms_t(J), %, '
                     'J the local Jacobian along the true trajectory (simulated data only)',
}


@dataclass(frozen=True)
class Problem:
    """One evaluation problem (see the module docstring).

    :ivar name: the source's name (scenario or bag).
    :ivar parameters: flat scenario parameters every member is applied over.
    :ivar samples: ``t_ns`` (int64), ``index``, ``x`` (N, n), ``u`` (N, m).
    :ivar start: first sample the identifier runs over; ``stop``: one past the last.
    :ivar score_from: first sample that is scored (``start <= score_from < stop``).
    :ivar objective: a key of :data:`OBJECTIVES`.
    :ivar horizon: free-run horizon, s.
    :ivar jacobian: ``(J_A (N, n, n), J_B (N, n, m))`` along the true trajectory, or None
        (data without a simulator behind it).
    :ivar drift_weight: weight of the drift penalty in the objective.
    """

    name: str
    parameters: dict
    samples: dict
    start: int
    stop: int
    score_from: int
    objective: str = 'free_run'
    horizon: float = 1.0
    jacobian: tuple | None = None
    drift_weight: float = 0.1

    def __post_init__(self):
        if self.objective not in OBJECTIVES:
            raise UserError(f'objective {self.objective!r}: expected one of '
                            f'{", ".join(OBJECTIVES)}')
        if self.objective == 'coef_jacobian' and self.jacobian is None:
            raise UserError(f'{self.name}: objective coef_jacobian needs the true plant; these '
                            'data have none (use free_run or ident_error)')
        if not 0 <= self.start <= self.score_from < self.stop <= len(self.samples['t_ns']):
            raise ValueError(f'problem {self.name}: window {self.start}..{self.stop} scored from '
                             f'{self.score_from} does not fit {len(self.samples["t_ns"])} samples')
        if not (math.isfinite(self.horizon) and self.horizon > 0):
            raise UserError(f'horizon {self.horizon!r}: expected a positive number of seconds')

    def scenario(self, member: dict | None = None):
        """The validated scenario of ``member`` (dotted overrides) over :attr:`parameters`."""
        flat = dict(self.parameters)
        flat.update(member or {})
        return from_parameters(flat)


@dataclass(frozen=True)
class Source:
    """A source read once: its samples, its scenario parameters and, if simulated, the truth.

    :ivar name: scenario name or bag name.
    :ivar parameters: flat scenario parameters.
    :ivar samples: ``t_ns``, ``index``, ``x``, ``u`` (and ``t`` s).
    :ivar jacobian: ``(J_A, J_B)`` at every sample of the true trajectory, or None.
    :ivar kind: ``'scenario'`` or ``'bag'``.
    """

    name: str
    parameters: dict
    samples: dict
    jacobian: tuple | None
    kind: str

    @property
    def dt(self) -> float:
        """The sample period, s."""
        return float(self.parameters['simulation.dt'])

    def _first_scored(self, start: int, stop: int) -> int:
        t = self.samples['t'][start:stop]
        # skip the start-up, but never more than half of the window
        after = min(AFTER_STARTUP, t[0] + 0.5 * (t[-1] - t[0]))
        return start + int(np.searchsorted(t, after))

    def problem(self, train: float = 0.5, **kwargs) -> Problem:
        """The fitted problem: the identifier runs over the first ``train`` fraction of the
        samples (1.0: all of them) and is scored there, after the start-up."""
        N = len(self.samples['t_ns'])
        if not 0.0 < train <= 1.0:
            raise UserError(f'--train {train!r}: expected a fraction in (0, 1]')
        stop = max(2, int(round(train * N)))
        return Problem(name=self.name, parameters=self.parameters, samples=self.samples,
                       start=0, stop=stop, score_from=self._first_scored(0, stop),
                       jacobian=self.jacobian, **kwargs)

    def validation(self, train: float, **kwargs) -> Problem | None:
        """The held-out problem: every sample run, only those after the ``train`` part scored
        (None when ``train`` is 1: nothing is left to validate on)."""
        N = len(self.samples['t_ns'])
        first = max(2, int(round(train * N)))
        if first >= N - 1:
            return None
        return Problem(name=self.name, parameters=self.parameters, samples=self.samples,
                       start=0, stop=N, score_from=first, jacobian=self.jacobian, **kwargs)

    def whole(self, **kwargs) -> Problem:
        """A second run scored whole (after the start-up): held-out validation."""
        N = len(self.samples['t_ns'])
        return Problem(name=self.name, parameters=self.parameters, samples=self.samples,
                       start=0, stop=N, score_from=self._first_scored(0, N),
                       jacobian=self.jacobian, **kwargs)

    def with_parameters(self, parameters: dict) -> 'Source':
        """The same samples with other parameters (the tuned elements' schedules removed)."""
        return replace(self, parameters=dict(parameters))


def schedule_name(element: str) -> str:
    """The schedule of an element's gain: ``'g11'`` -> ``'gamma_11'``, ``'h12'`` ->
    ``'lambda_12'`` (``'g_10_2'`` -> ``'gamma_10_2'``)."""
    stem = 'gamma' if element[0] == 'g' else 'lambda'
    rest = element[1:]
    return f'{stem}{rest}' if rest.startswith('_') else f'{stem}_{rest}'


def without_schedules(flat: dict, elements) -> dict:
    """``flat`` with the gain schedules of ``elements`` removed (their gains then come from
    Gamma, Lambda: a tuned gain is constant)."""
    drop = {schedule_name(e) for e in elements}
    names = list(flat.get('identifier.schedules') or [])
    if not drop & set(names):
        return dict(flat)
    out = {k: v for k, v in flat.items()
           if not any(k.startswith(f'identifier.schedule.{d}.') for d in drop)}
    out['identifier.schedules'] = [s for s in names if s not in drop]
    return out


def is_bag(path: pathlib.Path) -> bool:
    """Whether ``path`` is a bag: an ``.mcap`` file or a folder with ``metadata.yaml``."""
    return (path.is_file() and path.suffix == '.mcap') or (path / 'metadata.yaml').is_file()


def _truth_jacobian(scenario, samples: dict) -> tuple:
    """The local Jacobian along the true (noise-free) trajectory at the samples' indices."""
    x_abs, u_abs, plant = true_states_at(scenario, samples['index'])
    return jacobians_along(plant, x_abs, u_abs, samples['t'])


def _from_scenario(name_or_path, changes: dict) -> Source:
    from ebf_identifier.io.scenario_file import load_scenario
    scenario = load_scenario(name_or_path)
    if changes:
        try:
            scenario = scenario.with_parameters(**changes)
        except ConfigError as exc:
            raise UserError(f'--set: {exc}') from None
    samples = simulate_plant(scenario)
    keep = {k: samples[k] for k in ('t_ns', 't', 'index', 'x', 'u')}
    return Source(name=scenario.name, parameters=dict(scenario.parameters), samples=keep,
                  jacobian=_truth_jacobian(scenario, samples), kind='scenario')


def _from_bag(path: pathlib.Path, scenario, changes: dict) -> Source:
    from ebf_identifier.io import topics
    from ebf_identifier.io.bag import BagReader
    from ebf_identifier.ros.history import decode
    from ebf_identifier.ros.conversions import sample_from_msg
    from ebf_identifier.core.admission import SampleRejected
    from ebf_identifier.offline.replay import scenario_of_bag
    from ebf_identifier_msgs.msg import PlantSample
    from rclpy.serialization import deserialize_message
    reader = BagReader(path)
    sc = scenario_of_bag(reader, scenario, changes)
    plant = sc.make_plant()
    rows = {}
    for k, m in enumerate(reader.messages(topics=[topics.SAMPLE])):
        msg = decode(reader, m, k, PlantSample, deserialize_message)
        try:
            s = sample_from_msg(msg, plant.n, plant.m)
        except SampleRejected:
            continue
        rows[s.index] = s                         # of repeated indices the last counts
    if len(rows) < 3:
        raise UserError(f'{path}: {len(rows)} usable {topics.SAMPLE} messages; '
                        'tuning needs at least 3')
    ss = [rows[i] for i in sorted(rows)]
    t_ns = np.array([s.t_ns for s in ss], dtype=np.int64)
    samples = {'t_ns': t_ns, 't': seconds(t_ns), 'index': np.array([s.index for s in ss]),
               'x': np.array([s.x for s in ss]), 'u': np.array([s.u for s in ss])}
    # the bag came from the simulator of its scenario: the Jacobian of that plant along the
    # recorded absolute states (exact when the bag was recorded without sensor noise)
    J = jacobians_along(plant, np.array([s.x_abs for s in ss]),
                        np.array([s.u_abs for s in ss]), samples['t'])
    name = path.stem if path.is_file() else path.name
    return Source(name=name, parameters=dict(sc.parameters), samples=samples, jacobian=J,
                  kind='bag')


def load_source(source, *, scenario=None, changes: dict | None = None) -> Source:
    """Read a scenario (name or file; simulated here) or a bag (folder or ``.mcap``).

    :param scenario: for a bag, a scenario to use instead of the bag's own.
    :param changes: dotted parameter changes (``--set``), validated by the core.
    :raises UserError: (one line) an unknown scenario, an unreadable bag, a bad change.
    """
    path = pathlib.Path(str(source))
    if path.exists() and is_bag(path):
        return _from_bag(path, scenario, changes or {})
    if path.is_dir():
        raise UserError(f'{path}: a folder but not a bag (no metadata.yaml); give a bag, a '
                        'scenario file or a shipped scenario name')
    return _from_scenario(source, changes or {})


def check_elements(parameters: dict, elements) -> list[str]:
    """The element names normalised (``'G21'`` -> ``'g21'``), checked against n, m.

    :raises UserError: a malformed or out-of-range name (one line).
    """
    sc = from_parameters(parameters)
    n, m = sc.identifier.n, sc.identifier.m
    out = []
    for e in elements:
        try:
            which, r, c = element_index(e, n, m)
        except ConfigError as exc:
            raise UserError(f'--vary: {exc}') from None
        name = f'{which.lower()}{r + 1}{c + 1}' if r < 9 and c < 9 else \
            f'{which.lower()}_{r + 1}_{c + 1}'
        if name not in out:
            out.append(name)
    return out
