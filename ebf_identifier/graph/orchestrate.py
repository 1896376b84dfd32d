"""``run SCENARIO``: one experiment end to end on a real ROS 2 graph, without ``ros2 launch``.

:func:`run_scenario` is the graph runner (:func:`ebf_identifier.graph.runner.run_graph`) with one
member in the root namespace: the recorder, the identifier and the plant simulator as
separate processes -- each resolved as ``ros2 run ebf_identifier <exe>`` would resolve it and
given the scenario's parameter file -- on a private ROS domain with discovery limited to
this machine and every socket bound to loopback unless told otherwise
(:mod:`ebf_identifier.graph.environment`). When the plant simulator has finished (exit 0) and
every estimate has arrived, the nodes stop and it returns a :class:`RunResult` with the
summary; if any node fails it stops the rest and raises :class:`RunFailed` with that node's
last log lines.

Across hosts, ``role`` starts one part of the graph (plant simulator, identifier or
recorder) and ``discovery`` sets the discovery range and static peers of its nodes; see
:mod:`ebf_identifier.graph.roles`, :mod:`ebf_identifier.ros.discovery` and docs/distributed.md.

Signals. SIGINT, SIGTERM and SIGHUP stop a run in order (plant simulator, identifier,
recorder), the results collected so far are written and returned marked partial
(:attr:`RunResult.stopped_by`), and the command exits 128 + the signal number; the nodes
die with the orchestrator even if it is killed. See :mod:`ebf_identifier.graph.processes`.

Everything a run writes goes to a new folder ``<out>/<scenario>-<date>-<time>/``:
``<scenario>/`` (the bag), ``logs/<node>.log``, ``scenario.yaml`` (the file it ran),
``results.npz`` (read from the bag by :func:`~ebf_identifier.ros.history.history_from_bag`;
without a bag, what the monitor saw) and, when the report issue's code is present, the
report.
"""

from dataclasses import dataclass
from dataclasses import field
import pathlib
import shutil
import signal
import time

import numpy as np

from ebf_identifier.core.errors import UserError
from ebf_identifier.core.metrics import coefficient_summary
from ebf_identifier.core.metrics import error_summary
from ebf_identifier.core.metrics import reference_coefficients
from ebf_identifier.graph import roles
from ebf_identifier.graph.environment import check_domain
from ebf_identifier.graph.environment import DEFAULT_DOMAIN_ID
from ebf_identifier.graph.runner import default_timeout
from ebf_identifier.graph.runner import MemberPlan
from ebf_identifier.graph.runner import new_run_dir
from ebf_identifier.graph.runner import Plan
from ebf_identifier.graph.runner import run_graph
from ebf_identifier.graph.runner import RunFailed
from ebf_identifier.graph.runner import RunStopped
from ebf_identifier.io.bag import BagReader
from ebf_identifier.io.results import save_results
from ebf_identifier.io.scenario_file import find_scenario
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier.ros.discovery import Discovery
from ebf_identifier.ros.history import history_from_bag
from ebf_identifier.ros.history import history_from_messages

__all__ = ['DEFAULT_DOMAIN_ID', 'RunFailed', 'RunResult', 'RunStopped', 'collect_member',
           'format_summary', 'incomplete', 'run_scenario', 'summarise']


@dataclass
class RunResult:
    """What a run produced."""

    run_dir: pathlib.Path
    bag: pathlib.Path | None
    results: pathlib.Path
    samples: int
    estimates: int
    errors: list
    coefficients: list
    elapsed: float
    #: messages received by the monitor (duplicates counted; samples/estimates are distinct)
    sample_count: int = 0
    estimate_count: int = 0
    #: steady-clock receive time of each estimate at the monitor, s
    estimate_times: np.ndarray | None = None
    #: the signal that stopped the run early (the results are then partial), else None
    stopped_by: int | None = None
    #: samples the scenario has, and samples with their estimate in the results
    samples_total: int = 0
    collected: int = 0
    #: the role this host ran (:mod:`ebf_identifier.graph.roles`), and what it saw (summary lines)
    role: str = 'all'
    role_summary: list = field(default_factory=list)

    @property
    def partial(self) -> bool:
        """Whether a signal stopped the run (the results hold what was collected until then)."""
        return self.stopped_by is not None

    def partial_note(self) -> str:
        """One line saying the results are partial (``''`` for a complete run)."""
        if not self.partial:
            return ''
        return (f'PARTIAL: stopped by {signal.Signals(self.stopped_by).name}; results hold '
                f'{self.collected} of {self.samples_total} samples with their estimates')


#: The collected arrays whose values must all be finite.
_FINITE_KEYS = ('G', 'H', 'y', 'e', 'x_linear', 'e_linear')


def incomplete(data: dict, samples_total: int, published: int | None = None) -> str:
    """Why the collected run data are not a whole run ('': they are): every sample the plant
    published has exactly one estimate, and every estimate is finite.

    :param samples_total: samples of the program (indices ``0 .. samples_total - 1``).
    :param published: how many of them the plant published (its FINISHED status); fewer
        than ``samples_total`` when its sensor model drops samples (``sensors.drop_rate``).
        None: all of them.
    """
    index = np.asarray(data['index'])
    expected = np.arange(samples_total)
    want = samples_total if published is None else int(published)
    inside = np.intersect1d(index, expected)
    if inside.size != want or index.size != inside.size:
        # which ones are missing is known only when the plant published every sample
        missing = np.setdiff1d(expected, index) if want == samples_total else np.array([])
        first = f' (first missing: sample {int(missing[0])})' if missing.size else ''
        return f'incomplete run: {inside.size} of {want} samples have an estimate{first}'

    for key in _FINITE_KEYS:
        if key in data:
            bad = np.flatnonzero(~np.isfinite(np.asarray(data[key], dtype=float)).reshape(
                len(index), -1).all(axis=1))
            if bad.size:
                return (f'non-finite estimates: {key} of sample {int(index[bad[0]])} '
                        f'({bad.size} samples in all)')
    return ''


def summarise(data: dict, scenario, plant) -> tuple[list, list]:
    """Error and coefficient summaries of collected run data (arrays as in results.npz)."""
    errors = error_summary(data['e'], data['e_linear'], plant.state_names, plant.state_units)
    names = scenario.identifier.varying()
    ref = reference_coefficients(plant, data['x_abs'][-1:], data['u_abs'][-1:], names)
    ref_all = np.repeat(ref, len(data['t']), axis=0)
    coeffs = coefficient_summary(data['G'], data['H'], ref_all, names, plant.n, plant.m)
    return errors, coeffs


def format_summary(scenario, errors, coeffs) -> str:
    """The summary table the orchestrator prints."""
    lines = [f'Scenario {scenario.name}: {scenario.description}',
             '', 'Identification error (identifier y - x) beside the linear model (x_lin - x):',
             f'  {"state":8} {"unit":6} {"max id":>11} {"rms id":>11} {"max linear":>11} '
             f'{"rms linear":>11} {"rms ratio":>10}']
    for r in errors:
        lines.append(f'  {r["state"]:8} {r["unit"]:6} {r["max_id"]:11.3e} {r["rms_id"]:11.3e} '
                     f'{r["max_linear"]:11.3e} {r["rms_linear"]:11.3e} {r["ratio_rms"]:10.3g}')
    lines += ['', 'Varying elements, final value beside the reference at the final state '
              '(spring: exact coefficient; EBF/STOL: local Jacobian):',
              f'  {"element":8} {"initial":>11} {"final":>11} {"reference":>11}']
    for c in coeffs:
        lines.append(f'  {c["element"]:8} {c["initial"]:11.5g} {c["final"]:11.5g} '
                     f'{c["reference_final"]:11.5g}')
    return '\n'.join(lines)


def collect_member(feed, bag: pathlib.Path | None, namespace: str = ''):
    """A member's run: from the bag by its namespace if it was recorded, else from what the
    monitor's ``feed`` saw (:class:`~ebf_identifier.ros.history.BagHistory`).

    :raises ValueError: no sample has an estimate (or one whose lengths disagree).
    :raises UserError: the bag does not read.
    """
    if bag is not None:
        return history_from_bag(bag, namespace)
    return history_from_messages(feed.samples.values(), feed.estimates.values())


def run_scenario(scenario_path, *, mode: str = 'fast', out_root='runs',
                 domain_id: int | None = None, record: bool = True, localhost_only: bool = True,
                 timeout: float | None = None, echo=print,
                 foxglove: tuple[str, int] | None = None, live: bool = False,
                 role: str = 'all', discovery: Discovery | None = None,
                 wait_for: tuple[str, ...] | None = None,
                 identifier_cpus=()) -> RunResult:
    """Run a scenario end to end on a real graph; see the module docstring.

    :param scenario_path: scenario name or file.
    :param mode: ``'fast'`` or ``'realtime'``.
    :param out_root: folder under which the run folder is made.
    :param domain_id: ROS domain (default :data:`DEFAULT_DOMAIN_ID`).
    :param record: start the recorder.
    :param localhost_only: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and the loopback Fast DDS
        profile (unless FASTRTPS_DEFAULT_PROFILES_FILE is set); else SUBNET, without it.
    :param timeout: s for the whole run (default: 3 x duration + 60 in realtime, 600 fast).
    :param foxglove: ``(host, port)``: also start the ``foxglove_bridge`` node there (the live
        view in the Foxglove app); None: not.
    :param live: in realtime mode, the live view (:mod:`ebf_identifier.graph.live_view`) on a
        terminal stdout; else a progress line through ``echo`` every 5 s.
    :param role: the part of the graph this host runs (:mod:`ebf_identifier.graph.roles`).
    :param discovery: discovery range and static peers; None: ``localhost_only`` decides
        (LOCALHOST or SUBNET, no peers).
    :param wait_for: plant role: the roles on other hosts it waits for (default identifier,
        recorder; :func:`ebf_identifier.graph.roles.parse_wait_for`).
    :param identifier_cpus: the CPUs the identifier node runs on, its ``cpu_affinity``
        (:mod:`ebf_identifier.nodes.affinity`); empty: those it is started with.
    :raises RunFailed: a node failed (message with its last log lines), or the run timed out.
    :raises RunStopped: SIGINT, SIGTERM or SIGHUP came before the first estimate (the nodes
        are stopped and the bag is finished all the same).
    """
    if mode not in ('fast', 'realtime'):
        raise UserError(f"mode: expected 'fast' or 'realtime', got {mode!r}")
    roles.check_role(role)
    if discovery is None:
        discovery = Discovery('localhost' if localhost_only else 'subnet')
    remote = roles.parse_wait_for(None if wait_for is None else ','.join(wait_for), role, mode)
    record = record and role in ('all', 'recorder')
    path = find_scenario(scenario_path).resolve()
    scenario = load_scenario(path)
    domain_id = check_domain(domain_id)
    # absolute: the recorder resolves its output against output_root, and the nodes run
    # with their own working directory
    run_dir = new_run_dir(pathlib.Path(out_root).absolute(),
                          scenario.name if role == 'all' else f'{scenario.name}-{role}')
    shutil.copyfile(path, run_dir / 'scenario.yaml')
    bag = run_dir / scenario.name if record else None
    member = MemberPlan(name='', namespace='', scenario=scenario, scenario_file=path)
    plan = Plan(label=f'run {scenario.name}', members=(member,), mode=mode, run_dir=run_dir,
                bag=bag, domain_id=domain_id, discovery=discovery,
                timeout=default_timeout(mode, scenario.duration) if timeout is None
                else timeout, role=role, remote=remote, foxglove=foxglove,
                identifier_cpus=tuple(identifier_cpus), live=live)

    def collect(outcome):
        feed = outcome.monitor.feeds['']
        try:
            if not feed.estimates:
                raise RunFailed('the run produced no estimate')
            try:
                return collect_member(feed, bag).results()
            except ValueError as exc:
                raise RunFailed(f'the run produced no usable estimate: {exc}') from None
        except RunFailed as exc:
            if outcome.stopped_by is None:
                raise
            raise RunStopped(outcome.stopped_by, f'stopped by '
                             f'{signal.Signals(outcome.stopped_by).name} ({exc}); nothing to '
                             f'write, bag in {run_dir}') from None

    outcome = run_graph(plan, echo=echo, collect=collect)
    data, feed, stopped_by = outcome.collected, outcome.monitor.feeds[''], outcome.stopped_by
    elapsed = time.monotonic() - outcome.t_start
    results = save_results(run_dir / 'results.npz', data, scenario_yaml(scenario), 'live')
    status = feed.status
    published = (int(status.samples) if status is not None
                 and status.state == status.FINISHED else None)
    if stopped_by is None:
        # a run stopped by a signal is partial by design; any other must be whole and finite
        problem = incomplete(data, scenario.samples_total, published)
        if problem:
            raise RunFailed(f'{problem}; results kept in {results}')
    errors, coeffs = summarise(data, scenario, scenario.make_plant())
    last = feed.estimates.get(max(feed.estimates)) if feed.estimates else None
    summary = roles.role_lines(
        role, published=published, total=scenario.samples_total,
        samples=len(feed.samples), estimates=len(feed.estimates),
        samples_missed=None if last is None else int(last.samples_missed),
        bag_counts=_bag_counts(bag) if role == 'recorder' else None, bag=bag)
    return RunResult(run_dir=run_dir, bag=bag, results=results, samples=len(feed.samples),
                     estimates=len(feed.estimates), errors=errors, coefficients=coeffs,
                     elapsed=elapsed, sample_count=feed.sample_count,
                     estimate_count=feed.estimate_count,
                     estimate_times=np.array(outcome.monitor.estimate_times),
                     stopped_by=stopped_by, samples_total=scenario.samples_total,
                     collected=len(data['index']), role=role, role_summary=summary)


def _bag_counts(bag) -> dict:
    """Messages per topic of a finished bag (the recorder role's summary)."""
    return {topic.name: int(topic.count) for topic in BagReader(bag).topics()}
