"""A fleet on one machine: ``run SCENARIO --fleet N``, N plant/identifier pairs side by side.

Member k (``p1`` .. ``pN``) is a plant simulator and an identifier started in the ROS
namespace ``/fleet/pk`` (``--ros-args -r __ns:=/fleet/pk``). The nodes create their topics
under relative names (:func:`ebf_identifier.io.topics.relative`), so member k's are
``/fleet/pk/ebf/plant/sample``, ``/fleet/pk/ebf/identifier/estimate`` and so on, and its
nodes ``/fleet/pk/plant_simulator`` and ``/fleet/pk/identifier``; ``/diagnostics`` is
shared, each status naming its node with the namespace. One recorder, in the root
namespace, records every member's topics into one bag (its ``topics`` parameter lists them
all), and one in-process monitor watches every member.

Each member runs its own variation of the scenario (:func:`member_scenario`): its control
program's amplitude scaled by ``1 + AMPLITUDE_STEP (k - 1)`` (p1 runs the scenario itself)
and its sensor seed ``sensors.seed + k - 1``. A variation rather than only a seed because
a seed changes nothing in a scenario without sensor noise (every shipped thesis scenario):
members with equal samples would compute equal estimates, and a fleet whose members'
topics were crossed could not be told from a correct one. Small steps (2 %), so that every
member stays the experiment the scenario describes and inside its plant's envelope. Each
member's scenario file is written to the run folder, ``pk/scenario.yaml``: it is the
member's parameter file, and what ``offline pk/scenario.yaml`` runs in the core alone.

The run ends when every plant simulator has exited 0 and every estimate has arrived (or
none has come for :data:`~ebf_identifier.graph.orchestrate.ESTIMATE_SILENCE` s). The nodes are
stopped in order (plants, identifiers, recorder), and each member's samples and estimates
are read from the bag (:func:`~ebf_identifier.ros.history.history_from_bag` with its
namespace; without a bag, from what the monitor saw) into ``pk/results.npz``. The summary
has one row per member: its variation, samples published, estimates, samples without an
estimate, the latency from a sample's publication to its estimate's (bag publish times,
one clock: this machine's), and the RMS identification error of each state.
"""

from dataclasses import dataclass
from dataclasses import field
import functools
import pathlib
import shutil
import time

import numpy as np

from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier.graph import roles
from ebf_identifier.io import topics
from ebf_identifier.io.bag import BagReader
from ebf_identifier.ros.history import history_from_bag
from ebf_identifier.ros.history import history_from_messages
from ebf_identifier.io.cdr import read_index
from ebf_identifier.core.config import ConfigError
from ebf_identifier.ros.discovery import Discovery
from ebf_identifier.core.errors import UserError
from ebf_identifier.graph.processes import NodeProcesses
from ebf_identifier.graph.processes import StopSignals
from ebf_identifier.nodes.affinity import parameter_override
from ebf_identifier.nodes.drain import subscribe
from ebf_identifier.graph.orchestrate import DEFAULT_DOMAIN_ID
from ebf_identifier.graph.orchestrate import ESTIMATE_SILENCE
from ebf_identifier.graph.orchestrate import GraphNode
from ebf_identifier.graph.orchestrate import MONITOR_PAUSE
from ebf_identifier.graph.orchestrate import RawMessages
from ebf_identifier.graph.orchestrate import RunFailed
from ebf_identifier.graph.orchestrate import RunStopped
from ebf_identifier.graph.orchestrate import STOP_TIMEOUT
from ebf_identifier.graph.orchestrate import incomplete
from ebf_identifier.graph.orchestrate import node_environment
from ebf_identifier.graph.orchestrate import summarise
from ebf_identifier.graph.orchestrate import _DRAIN_MAX
from ebf_identifier.graph.orchestrate import _new_run_dir
from ebf_identifier.graph.orchestrate import _tail
from ebf_identifier.io.paths import atomic_write
from ebf_identifier.io.results import save_results
from ebf_identifier.ros.ros2run import ros2_run_command
from ebf_identifier.io.scenario_file import find_scenario
from ebf_identifier.io.scenario_file import load_scenario

__all__ = ['AMPLITUDE_STEP', 'FLEET_NAMESPACE', 'FleetResult', 'Member', 'format_fleet',
           'member_namespace', 'member_scenario', 'run_fleet']

#: the namespace under which the members run: /fleet/p1, /fleet/p2, ...
FLEET_NAMESPACE = '/fleet'
#: member k's program amplitude is the scenario's times 1 + AMPLITUDE_STEP (k - 1)
AMPLITUDE_STEP = 0.02
#: the largest fleet ``run`` accepts (each member is two processes of about 60 MiB)
MAX_FLEET = 64
#: the topics the recorder records of each member
MEMBER_TOPICS = (topics.SAMPLE, topics.DESCRIPTION, topics.STATUS, topics.ESTIMATE,
                 topics.IDENTIFIABILITY)


def member_namespace(k: int) -> str:
    """The ROS namespace of member ``k`` (from 1): ``/fleet/pk``."""
    return f'{FLEET_NAMESPACE}/p{k}'


def member_scenario(scenario, k: int):
    """Member ``k``'s variation of ``scenario`` (see the module docstring).

    The program's amplitude (``program.amplitude``; for a ``transition`` its target's change
    from the reference) is scaled by ``1 + AMPLITUDE_STEP (k - 1)``, and ``sensors.seed``
    advanced by ``k - 1``. A ``hold`` program has no input to vary: its members differ only
    by their seed (and are equal without sensor noise).

    :raises UserError: the varied scenario is not valid (naming the member).
    """
    factor = 1.0 + AMPLITUDE_STEP * (k - 1)
    flat = scenario.parameters
    changes = {'sensors.seed': int(flat.get('sensors.seed', 0)) + k - 1}
    if 'program.amplitude' in flat:
        changes['program.amplitude'] = [float(a) * factor for a in flat['program.amplitude']]
    elif 'program.target' in flat:
        u_ref = scenario.make_plant().u_ref
        changes['program.target'] = [float(r + factor * (t - r))
                                     for t, r in zip(flat['program.target'], u_ref)]
    try:
        return scenario.with_parameters(**changes)
    except ConfigError as exc:
        raise UserError(f'fleet member p{k}: its variation of {scenario.name} is not valid: '
                        f'{exc}') from None


@dataclass
class Member:
    """What one member of a fleet did."""

    name: str
    namespace: str
    #: the member's amplitude factor and sensor seed
    amplitude: float
    seed: int
    scenario_file: pathlib.Path
    results: pathlib.Path | None = None
    #: samples the plant published (its FINISHED status; None: no such status) and total
    published: int | None = None
    samples_total: int = 0
    #: distinct samples with an estimate, in the collected data
    estimates: int = 0
    #: why the member's data are not a whole run ('' if they are)
    problem: str = ''
    #: latency p50 and p99, ms: a sample's publication to its estimate's (bag publish times)
    latency_p50: float = float('nan')
    latency_p99: float = float('nan')
    #: the plant's lateness p99 against its realtime schedule, ms (realtime mode)
    lateness_p99: float = float('nan')
    errors: list = field(default_factory=list)
    coefficients: list = field(default_factory=list)

    @property
    def missed(self) -> int:
        """Samples the plant published that have no estimate."""
        published = self.samples_total if self.published is None else self.published
        return max(published - self.estimates, 0)


@dataclass
class FleetResult:
    """What a fleet run produced."""

    run_dir: pathlib.Path
    bag: pathlib.Path | None
    mode: str
    scenario_name: str
    members: list
    elapsed: float
    #: steady-clock receive time of every estimate at the monitor (all members), s
    estimate_times: np.ndarray
    stopped_by: int | None = None

    @property
    def throughput(self) -> float:
        """Estimates per second of all members together, first to last at the monitor."""
        t = np.sort(self.estimate_times)
        return (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 and t[-1] > t[0] else 0.0

    @property
    def ok(self) -> bool:
        """Every member whole and finite, and no signal stopped the run."""
        return self.stopped_by is None and not any(m.problem for m in self.members)


class _FleetMonitor(GraphNode):
    """In-process rclpy node: every member's status, samples and estimates.

    As the run's monitor (:class:`~ebf_identifier.graph.orchestrate.RawMessages`): samples and
    estimates come raw, only their index read in place
    (:func:`~ebf_identifier.io.cdr.read_index`), each wakeup taking every one received
    (:func:`~ebf_identifier.nodes.drain.subscribe`); one is deserialized when it is looked
    at (the results of a fleet without a bag).
    """

    def __init__(self, domain_id: int, namespaces):
        from ebf_identifier_msgs.msg import IdentifierEstimate
        from ebf_identifier_msgs.msg import PlantSample
        from ebf_identifier_msgs.msg import RunStatus
        from ebf_identifier.nodes import qos
        super().__init__(domain_id, roles.MONITOR)
        self.samples = {ns: RawMessages(PlantSample) for ns in namespaces}
        self.estimates = {ns: RawMessages(IdentifierEstimate) for ns in namespaces}
        self.status = {ns: None for ns in namespaces}
        self.estimate_times: list[float] = []
        # partial, not a lambda with a default: rclpy passes the message info to a callback
        # that takes two arguments (the status's; the drains call theirs with the bytes only)
        for ns in namespaces:
            subscribe(self.node, PlantSample, topics.in_namespace(topics.SAMPLE, ns),
                      self.samples[ns].add, qos.STREAM_DEEP,
                      _DRAIN_MAX, raw=True)
            subscribe(self.node, IdentifierEstimate, topics.in_namespace(topics.ESTIMATE, ns),
                      functools.partial(self._on_estimate, self.estimates[ns]),
                      qos.STREAM_DEEP, _DRAIN_MAX, raw=True)
            self.node.create_subscription(RunStatus, topics.in_namespace(topics.STATUS, ns),
                                          functools.partial(self._on_status, ns), qos.LATCHED)

    def _on_estimate(self, estimates, data):
        if estimates.add(data):
            self.estimate_times.append(time.monotonic())

    def _on_status(self, ns, msg):
        self.status[ns] = msg

    def estimate_count(self) -> int:
        return sum(len(e) for e in self.estimates.values())

    def nodes(self) -> set:
        """``(namespace, name)`` of every node on the graph."""
        return {(ns, name) for name, ns in self.node.get_node_names_and_namespaces()}


def run_fleet(scenario_path, n: int, *, mode: str = 'fast', out_root='runs',
              domain_id: int | None = None, record: bool = True,
              discovery: Discovery | None = None, timeout: float | None = None,
              echo=print, identifier_cpus=()) -> FleetResult:
    """Run ``n`` members of a scenario side by side on this machine; see the module docstring.

    :param n: members, 1 .. :data:`MAX_FLEET`.
    :param mode: ``'fast'`` (each plant paced by its own identifier) or ``'realtime'``.
    :param record: start the one recorder (else the members' data are what the monitor saw).
    :param timeout: s for the whole run (default: 3 x duration + 60 in realtime, 600 fast).
    :param identifier_cpus: the CPUs every member's identifier runs on (its ``cpu_affinity``);
        empty: those it is started with.
    :returns: the result; a member whose data are not whole says why in its ``problem``.
    :raises RunFailed: a node failed (naming it, with its last log lines), or a timeout.
    :raises RunStopped: a signal stopped the run before any estimate came.
    """
    if mode not in ('fast', 'realtime'):
        raise UserError(f"mode: expected 'fast' or 'realtime', got {mode!r}")
    if not 1 <= int(n) <= MAX_FLEET:
        raise UserError(f'--fleet: expected 1..{MAX_FLEET} members, got {n}')
    n = int(n)
    path = find_scenario(scenario_path).resolve()
    base = load_scenario(path)
    domain_id = DEFAULT_DOMAIN_ID if domain_id is None else int(domain_id)
    if not 0 <= domain_id <= 232:
        raise UserError(f'domain id: expected 0..232 (0..101 are safe), got {domain_id}')
    if timeout is None:
        timeout = 3 * base.duration + 60 if mode == 'realtime' else 600.0
    discovery = discovery or Discovery('localhost')
    run_dir = _new_run_dir(pathlib.Path(out_root).absolute(), f'{base.name}-fleet{n}')
    shutil.copyfile(path, run_dir / 'scenario.yaml')
    members, scenarios = [], []
    for k in range(1, n + 1):
        sc = member_scenario(base, k)
        folder = run_dir / f'p{k}'
        folder.mkdir()
        (run_dir / 'logs' / f'p{k}').mkdir()
        with atomic_write(folder / 'scenario.yaml') as fh:
            fh.write(scenario_yaml(sc))
        members.append(Member(name=f'p{k}', namespace=member_namespace(k),
                              amplitude=1.0 + AMPLITUDE_STEP * (k - 1),
                              seed=int(sc.parameters.get('sensors.seed', 0)),
                              scenario_file=folder / 'scenario.yaml',
                              samples_total=sc.samples_total))
        scenarios.append(sc)
    env = node_environment(domain_id, discovery)
    procs = NodeProcesses(env, run_dir / 'logs', STOP_TIMEOUT)
    bag = run_dir / base.name if record else None
    namespaces = [m.namespace for m in members]
    with StopSignals() as stop:
        monitor = _FleetMonitor(domain_id, namespaces)
        t_start = time.monotonic()
        try:
            _start(procs, monitor, members, mode, bag, run_dir, t_start + timeout, stop,
                   identifier_cpus)
            echo(f'fleet of {n} x {base.name} ({mode} mode, ROS domain {domain_id}, '
                 f'{discovery.describe()} discovery): {run_dir}')
            _watch(procs, monitor, members, timeout, t_start, stop, echo)
            order = [f'{m.name}/plant_simulator' for m in members]
            order += [f'{m.name}/identifier' for m in members] + ['recorder']
            procs.stop(order)
            bad = procs.failed()
            if bad and stop.signum is None:
                raise _node_failed(procs, bad, 'on shutdown ')
        finally:
            procs.stop()
            monitor.close()
    if stop.signum is not None and not monitor.estimate_count():
        raise RunStopped(stop.signum, f'stopped by a signal before any estimate; {run_dir}')
    for member, sc in zip(members, scenarios):
        _collect(member, sc, monitor, bag, stop.signum is None)
    return FleetResult(run_dir=run_dir, bag=bag, mode=mode, scenario_name=base.name,
                       members=members, elapsed=time.monotonic() - t_start,
                       estimate_times=np.array(monitor.estimate_times),
                       stopped_by=stop.signum)


def _node_failed(procs, bad, when: str = '') -> RunFailed:
    name, code = bad
    return RunFailed(f'node {name} failed {when}(exit code {code}); its last log lines '
                     f'({procs.logs[name]}):\n{_tail(procs.logs[name])}')


def _start(procs, monitor, members, mode, bag, run_dir, deadline, stop,
           identifier_cpus=()) -> None:
    """The recorder and every identifier; once the monitor sees them, every plant simulator.

    Each plant simulator waits for the subscriptions of its own member, as ``run`` does for
    its one pair (:func:`ebf_identifier.graph.roles.plant_subscriptions`): the monitor, its
    identifier, the recorder (and itself, fast mode). A recorder started before the run
    records the root namespace's topics, not the members': it is not waited for.
    """
    record = bag is not None
    if record:
        wanted = [topics.in_namespace(t, m.namespace) for m in members for t in MEMBER_TOPICS]
        params = run_dir / 'recorder.yaml'
        with atomic_write(params) as fh:
            fh.write('/**:\n  ros__parameters:\n    topics:\n'
                     + ''.join(f'      - {t}\n' for t in wanted + [topics.DIAGNOSTICS]))
        procs.start('recorder', ros2_run_command('ebf_identifier', 'recorder', [
            '--ros-args', '--params-file', str(params), '-p', f'output:={bag}',
            '-p', f'output_root:={run_dir}']))
    for m in members:
        procs.start(f'{m.name}/identifier', ros2_run_command('ebf_identifier', 'identifier', [
            '--ros-args', '-r', f'__ns:={m.namespace}', '--params-file', str(m.scenario_file),
            *parameter_override(identifier_cpus)]))
    expected = {(m.namespace, 'identifier') for m in members}
    if record:
        expected.add(('/', 'recorder'))
    while not expected <= monitor.nodes():
        monitor.spin(0.05)
        bad = procs.failed()
        if bad:
            raise _node_failed(procs, bad)
        if stop.signum is not None:
            return
        if time.monotonic() > deadline:
            missing = sorted(f'{ns.rstrip("/")}/{name}' for ns, name in
                             expected - monitor.nodes())
            raise RunFailed(f'the fleet\'s nodes did not appear in time: {", ".join(missing)}')
    subs_sample, subs_estimate = roles.plant_subscriptions('all', mode, record, (), 0)
    for m in members:
        procs.start(f'{m.name}/plant_simulator', ros2_run_command(
            'ebf_identifier', 'plant_simulator', [
                '--ros-args', '-r', f'__ns:={m.namespace}', '--params-file',
                str(m.scenario_file), '-p', f'mode:={mode}',
                '-p', f'wait_for_sample_subscribers:={subs_sample}',
                '-p', f'wait_for_estimate_subscribers:={subs_estimate}']))


def _watch(procs, monitor, members, timeout, t_start, stop, echo) -> None:
    """Spin until every plant has exited 0 and every estimate is in (or a silence, a stop).

    :raises RunFailed: a node failed, or the run took longer than ``timeout`` s.
    """
    sims = [procs.procs.get(f'{m.name}/plant_simulator') for m in members]
    want = sum(m.samples_total for m in members)
    t_end = None
    seen, t_seen, t_say = -1, 0.0, time.monotonic()
    while stop.signum is None and all(s is not None for s in sims):
        monitor.spin(0.05)
        # let messages gather, as the run's monitor does: the next wakeup takes all of one
        # stream's. A wakeup serves one of the 2 N streams, so an estimate's receive time is
        # late by up to 2 N pauses (80 ms for N = 8; the throughput spans seconds)
        time.sleep(MONITOR_PAUSE)
        bad = procs.failed()
        if bad:
            raise _node_failed(procs, bad)
        now = time.monotonic()
        count = monitor.estimate_count()
        if all(s.poll() == 0 for s in sims):
            t_end = t_end or now
            if count != seen:
                seen, t_seen = count, now
            if count >= want or now - max(t_end, t_seen) > ESTIMATE_SILENCE:
                return
        if now - t_start > timeout:
            raise RunFailed(f'fleet run timed out after {timeout:.0f} s ({count}/{want} '
                            f'estimates)')
        if now - t_say > 5.0:
            t_say = now
            echo(f'  {count}/{want} estimates')


def _collect(member, scenario, monitor, bag, whole: bool) -> None:
    """Read member's data (the bag, else the monitor's), write its results, summarise it."""
    ns = member.namespace
    status = monitor.status[ns]
    member.published = (int(status.samples) if status is not None
                        and status.state == status.FINISHED else None)
    try:
        if bag is not None:
            run = history_from_bag(bag, ns)
        else:
            run = history_from_messages(monitor.samples[ns].values(),
                                        monitor.estimates[ns].values())
    except (ValueError, UserError) as exc:
        member.problem = f'no usable estimate: {exc}'
        return
    data = run.results()
    member.estimates = len(data['index'])
    member.results = save_results(member.scenario_file.parent / 'results.npz', data,
                                  scenario_yaml(scenario), 'live')
    if whole:
        member.problem = incomplete(data, scenario.samples_total, member.published)
    member.errors, member.coefficients = summarise(data, scenario, scenario.make_plant())
    if bag is not None:
        _latencies(member, bag, scenario.dt)


def _latencies(member, bag, dt: float) -> None:
    """Latency (sample publication -> estimate publication) and the plant's lateness, ms."""
    sample_topic = topics.in_namespace(topics.SAMPLE, member.namespace)
    estimate_topic = topics.in_namespace(topics.ESTIMATE, member.namespace)
    sent, answered = {}, {}
    for msg in BagReader(bag).messages([sample_topic, estimate_topic]):
        # the index read in place: a sample's and an estimate's header are alike
        index = read_index(msg.data)
        if index is not None:
            (sent if msg.topic == sample_topic else answered)[index] = msg.publish_time
    both = sorted(set(sent) & set(answered))
    if both:
        lat = np.array([answered[i] - sent[i] for i in both]) * 1e-6
        member.latency_p50, member.latency_p99 = (float(np.percentile(lat, q))
                                                  for q in (50, 99))
    if len(sent) > 1:
        index = np.array(sorted(sent))
        t = np.array([sent[i] for i in index], dtype=float) * 1e-6
        # against the schedule that the first sample defines: late only, never early
        late = t - t[0] - (index - index[0]) * dt * 1e3
        member.lateness_p99 = float(np.percentile(late, 99))


def _ms(value: float) -> str:
    """A latency column: ms, or '-' when unknown (no bag)."""
    return f'{value:7.2f}' if np.isfinite(value) else f'{"-":>7}'


def format_fleet(result: FleetResult) -> str:
    """The fleet's summary: one row per member, then the totals."""
    members = result.members
    states = [r['state'] for r in next((m.errors for m in members if m.errors), [])]
    lines = [f'Fleet of {len(members)} x {result.scenario_name} ({result.mode} mode): member k '
             f'runs the program amplitude x (1 + {AMPLITUDE_STEP} (k - 1)), sensors.seed + '
             f'k - 1 (its file: pk/scenario.yaml)', '',
             f'  {"member":7} {"namespace":11} {"ampl.":>5} {"seed":>4} {"samples":>7} '
             f'{"estimates":>9} {"missed":>6} {"p50 ms":>7} {"p99 ms":>7} '
             + ' '.join(f'{"rms e " + s:>11}' for s in states)]
    for m in members:
        published = '?' if m.published is None else str(m.published)
        rms = {r['state']: r['rms_id'] for r in m.errors}
        lines.append(
            f'  {m.name:7} {m.namespace:11} {m.amplitude:5.2f} {m.seed:4d} {published:>7} '
            f'{m.estimates:9d} {m.missed:6d} {_ms(m.latency_p50)} {_ms(m.latency_p99)} '
            + ' '.join(f'{rms[s]:11.3e}' if s in rms else f'{"-":>11}' for s in states))
    if result.bag is None:
        lines.append('  (no bag: no latency; the samples and estimates are the monitor\'s)')
    lines += ['', f'{sum(m.estimates for m in members)} estimates in {result.elapsed:.1f} s '
              f'({result.throughput:.0f} estimates/s, all members together)']
    lines += [f'{m.name}: {m.problem}' for m in members if m.problem]
    return '\n'.join(lines)
