"""The one graph runner: N members with one recorder and one monitor, started, watched,
stopped in order and collected.

A *member* is a plant simulator and identifier pair in a ROS namespace of its own, with its
own parameter file (:class:`MemberPlan`). ``run SCENARIO`` is one member in the root
namespace (:func:`ebf_identifier.graph.orchestrate.run_scenario`, which also runs one part of
the graph across hosts, :mod:`ebf_identifier.graph.roles`); ``run SCENARIO --fleet N`` is N
members in ``/fleet/p1`` .. ``/fleet/pN`` (:func:`ebf_identifier.graph.fleet.run_fleet`).
Both hand a :class:`Plan` to :func:`run_graph`, which does, in this order:

1. the nodes' environment (:func:`~ebf_identifier.graph.environment.node_environment`), a
   process group of them (:class:`~ebf_identifier.graph.processes.NodeProcesses`: each
   node in its own session, dying with the orchestrator) and the stop signals
   (:class:`~ebf_identifier.graph.processes.StopSignals`: SIGINT, SIGTERM, SIGHUP become a
   flag), then the in-process :class:`~ebf_identifier.graph.monitor.Monitor`;
2. the nodes, each resolved as ``ros2 run ebf_identifier <exe>`` would resolve it: the
   Foxglove bridge (if asked), the one recorder, every identifier; once the monitor sees
   them on the graph (those of other hosts too, for a plant role), every plant simulator,
   told how many subscriptions to wait for before its first sample
   (:func:`~ebf_identifier.graph.roles.plant_subscriptions`);
3. the watch: until every member's plant has ended (its exit 0, or on another host its
   latched status FINISHED) and every estimate has arrived, or none has come for
   :data:`ESTIMATE_SILENCE` s, or a signal; a node that fails stops the run with its last
   log lines (:class:`RunFailed`), and so does the run's timeout; the live view (or a
   progress line every 5 s) meanwhile;
4. the stop in order -- plant simulators (no new sample), identifiers (the last estimate),
   the recorder (the bag is closed) -- whether the run ended, failed or was stopped;
5. the collection (the caller's, still under the stop signals), e.g. each member's samples
   and estimates from the bag by its namespace.

Every node gets SIGINT and :data:`STOP_TIMEOUT` s, then SIGKILL; the nodes die with the
orchestrator even when it is SIGKILLed (the parent-death signal,
:mod:`ebf_identifier.graph.processes`).
"""

from dataclasses import dataclass
import pathlib
import time

from ebf_identifier.core.errors import UserError
from ebf_identifier.graph import roles
from ebf_identifier.graph.environment import node_environment
from ebf_identifier.graph.live_view import LiveView
from ebf_identifier.graph.live_view import Snapshot
from ebf_identifier.graph.live_view import monitor_snapshot
from ebf_identifier.graph.monitor import MONITOR_PAUSE
from ebf_identifier.graph.monitor import Monitor
from ebf_identifier.graph.processes import NodeProcesses
from ebf_identifier.graph.processes import StopSignals
from ebf_identifier.io.paths import atomic_write
from ebf_identifier.io.paths import fresh_dir
from ebf_identifier.io import topics
from ebf_identifier.nodes.affinity import parameter_override
from ebf_identifier.ros.discovery import Discovery
from ebf_identifier.ros.ros2run import ros2_run_command

__all__ = ['ESTIMATE_SILENCE', 'MEMBER_TOPICS', 'MemberPlan', 'Outcome', 'Plan', 'RunFailed',
           'RunStopped', 'STOP_TIMEOUT', 'default_timeout', 'new_run_dir', 'run_graph', 'tail']

#: s a node gets to stop after SIGINT before it is killed
STOP_TIMEOUT = 4.0
#: s without a new estimate after the plants have finished before a run stops waiting for
#: the rest (they will not come: the run is then incomplete, and says so). A lost datagram
#: of a reliable topic is repaired after the writer's next heartbeat (Fast DDS: every 3 s),
#: so a few of those on a loaded machine must fit in it
ESTIMATE_SILENCE = 15.0
#: the topics the recorder records of each member in a namespace of its own
MEMBER_TOPICS = (topics.SAMPLE, topics.DESCRIPTION, topics.STATUS, topics.ESTIMATE,
                 topics.IDENTIFIABILITY)


class RunFailed(UserError):
    """A node of the run failed; the message names it and quotes its last log lines."""


class RunStopped(UserError):
    """A signal stopped the run before there was anything to write; exit 128 + signal."""

    def __init__(self, signum: int, message: str):
        super().__init__(message)
        self.signum = signum
        #: the command's exit code, as a shell reports a process ended by ``signum``
        self.exit_code = 128 + signum


def default_timeout(mode: str, duration: float) -> float:
    """s a run may take: 3 x its duration + 60 in realtime, 600 in fast mode."""
    return 3 * duration + 60 if mode == 'realtime' else 600.0


def new_run_dir(out_root: pathlib.Path, name: str) -> pathlib.Path:
    """A new folder ``<out_root>/<name>-<date>-<time>/`` with its ``logs/``."""
    import datetime
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    run_dir = fresh_dir(pathlib.Path(out_root) / f'{name}-{stamp}')
    (run_dir / 'logs').mkdir()
    return run_dir


def tail(path: pathlib.Path, lines: int = 15) -> str:
    """The last ``lines`` lines of a log, indented (a failure's message quotes them)."""
    try:
        text = path.read_text(errors='replace').splitlines()
    except OSError:
        return '(no log)'
    return '\n'.join('    ' + line for line in text[-lines:]) or '    (empty log)'


@dataclass(frozen=True)
class MemberPlan:
    """One plant simulator and identifier pair.

    :param name: ``''`` (the one member of ``run``: its nodes and logs are
        ``plant_simulator``, ``identifier``) or ``'pk'`` (``pk/plant_simulator`` ...).
    :param namespace: its ROS namespace, ``''`` for the root one.
    :param scenario: its :class:`~ebf_identifier.core.scenario.Scenario`.
    :param scenario_file: its parameter file.
    """

    name: str
    namespace: str
    scenario: object
    scenario_file: pathlib.Path

    def node(self, exe: str) -> str:
        """The process name of this member's node ``exe``."""
        return f'{self.name}/{exe}' if self.name else exe

    @property
    def graph_namespace(self) -> str:
        """The namespace as the graph reports it (``'/'`` for the root one)."""
        return self.namespace or '/'

    def ros_args(self) -> list[str]:
        """``--ros-args`` of its nodes: the namespace and the parameter file."""
        ns = ['-r', f'__ns:={self.namespace}'] if self.namespace else []
        return ['--ros-args', *ns, '--params-file', str(self.scenario_file)]


@dataclass(frozen=True)
class Plan:
    """What :func:`run_graph` runs.

    :param label: names the run in its messages (``'run spring'``, ``'fleet of 3 x spring'``).
    :param members: one or more; more than one only with role ``all``, each in a namespace.
    :param mode: ``'fast'`` or ``'realtime'``.
    :param run_dir: the run folder (with ``logs/``).
    :param bag: the bag the recorder writes (None: no recorder).
    :param timeout: s for the whole run.
    :param role: the part of the graph this host runs (:mod:`ebf_identifier.graph.roles`).
    :param remote: plant role: the roles on other hosts it waits for.
    :param foxglove: ``(host, port)`` of a Foxglove bridge to start (one member only).
    :param identifier_cpus: every identifier's ``cpu_affinity`` (empty: not set).
    :param live: the live view on a terminal (realtime mode, one member).
    """

    label: str
    members: tuple
    mode: str
    run_dir: pathlib.Path
    bag: pathlib.Path | None
    domain_id: int
    discovery: Discovery
    timeout: float
    role: str = 'all'
    remote: tuple = ()
    foxglove: tuple | None = None
    identifier_cpus: tuple = ()
    live: bool = False

    def __post_init__(self):
        if self.mode not in ('fast', 'realtime'):
            raise UserError(f"mode: expected 'fast' or 'realtime', got {self.mode!r}")
        roles.check_role(self.role)
        if len(self.members) > 1 and (self.role != 'all' or self.foxglove is not None
                                      or not all(m.namespace for m in self.members)):
            raise UserError('more than one member: only with role all, without the Foxglove '
                            'bridge, each in a namespace of its own')

    @property
    def record(self) -> bool:
        return self.bag is not None


@dataclass
class Outcome:
    """What :func:`run_graph` saw.

    :ivar monitor: the (closed) monitor, with what it received of each member
        (:attr:`~ebf_identifier.graph.monitor.Monitor.feeds`).
    :ivar stopped_by: the signal that stopped the run, else None.
    :ivar t_start: steady-clock time when the monitor was up, s.
    :ivar collected: what the ``collect`` of :func:`run_graph` returned.
    """

    monitor: Monitor
    stopped_by: int | None
    t_start: float
    collected: object = None


def run_graph(plan: Plan, *, echo=print, collect=None) -> Outcome:
    """Run ``plan`` on a real graph; see the module docstring.

    :param echo: prints a line (a closed terminal is ignored).
    :param collect: ``collect(outcome)``, called after the nodes stopped, still under the stop
        signals; its value is :attr:`Outcome.collected`.
    :raises RunFailed: a node failed (message with its last log lines), the nodes did not
        appear, or the run timed out.
    """
    env = node_environment(plan.domain_id, plan.discovery)
    procs = NodeProcesses(env, plan.run_dir / 'logs', STOP_TIMEOUT)
    for m in plan.members:
        if m.name:
            (plan.run_dir / 'logs' / m.name).mkdir(exist_ok=True)
    say = _quiet_on_closed_terminal(echo)
    with StopSignals() as stop:
        outcome = Outcome(Monitor(plan.domain_id, [m.namespace for m in plan.members]),
                          None, time.monotonic())
        monitor = outcome.monitor
        try:
            if plan.remote:
                say(f'role plant: waiting for {", ".join(plan.remote)} on ROS domain '
                    f'{plan.domain_id}')
            _start_nodes(plan, procs, monitor, stop, outcome.t_start + plan.timeout)
            say(f'{plan.label} ({plan.mode} mode, ROS domain {plan.domain_id}, '
                f'{plan.discovery.describe()} discovery'
                f'{"" if plan.role == "all" else ", role " + plan.role}): {plan.run_dir}')
            if plan.foxglove is not None:
                say(f'live view: Foxglove app -> Open connection -> ws://{plan.foxglove[0]}:'
                    f'{plan.foxglove[1]} (log: {procs.logs["foxglove_bridge"]})')
            view = _view(plan, monitor, outcome.t_start, say)
            try:
                _watch(plan, procs, monitor, outcome.t_start, stop, view)
            finally:
                view.close()
            # in this order: no new sample, the last estimate, then the bag is closed
            procs.stop(*[m.node('plant_simulator') for m in plan.members],
                       *[m.node('identifier') for m in plan.members], 'recorder')
            bad = procs.failed()
            if bad and stop.signum is None:
                raise node_failed(procs, bad, 'on shutdown ')
        finally:
            procs.stop()
            monitor.close()
        outcome.stopped_by = stop.signum
        if collect is not None:
            outcome.collected = collect(outcome)
    return outcome


def node_failed(procs: NodeProcesses, bad: tuple, when: str = '') -> RunFailed:
    """The failure of node ``bad = (name, exit code)``, quoting its last log lines."""
    name, code = bad
    return RunFailed(f'node {name} failed {when}(exit code {code}); its last log lines '
                     f'({procs.logs[name]}):\n{tail(procs.logs[name])}')


def _recorder_args(plan: Plan) -> list[str]:
    """The recorder's arguments: the scenario file for one member in the root namespace (it
    records the default topics), else a file listing every member's topics."""
    out = ['-p', f'output:={plan.bag}', '-p', f'output_root:={plan.run_dir}']
    first = plan.members[0]
    if len(plan.members) == 1 and not first.namespace:
        return first.ros_args() + out
    wanted = [topics.in_namespace(t, m.namespace) for m in plan.members for t in MEMBER_TOPICS]
    params = plan.run_dir / 'recorder.yaml'
    with atomic_write(params) as fh:
        fh.write('/**:\n  ros__parameters:\n    topics:\n'
                 + ''.join(f'      - {t}\n' for t in wanted + [topics.DIAGNOSTICS]))
    return ['--ros-args', '--params-file', str(params), *out]


def _start_nodes(plan: Plan, procs: NodeProcesses, monitor: Monitor, stop,
                 deadline: float) -> None:
    """The bridge, the recorder, every identifier, then every plant simulator: those of the
    plan's role (:func:`ebf_identifier.graph.roles.local_nodes`).

    The plant simulators start once the monitor sees the nodes they wait for
    (:func:`_wait_for_nodes`; across hosts, those of the other roles too). Each waits for its
    member's listeners: the monitor, its identifier, the recorder (and itself, fast mode), a
    Foxglove bridge (it subscribes to the samples and estimates as soon as it starts: not
    counted, it could stand in for the monitor, which would then miss the first estimates;
    a Foxglove app may still join the bridge at any time, it does not hold the run back),
    and, in the root namespace, every recorder started before the run (e.g. ``ebf_identifier
    record``): a recorder records the root namespace's topics, not a fleet member's.
    """
    nodes = roles.local_nodes(plan.role, plan.record)
    first = plan.members[0]
    if plan.foxglove is not None:
        host, port = plan.foxglove
        procs.start('foxglove_bridge', ros2_run_command('ebf_identifier', 'foxglove_bridge', [
            *first.ros_args(), '-p', f'host:={host}', '-p', f'port:={int(port)}']))
    if 'recorder' in nodes:
        procs.start('recorder', ros2_run_command('ebf_identifier', 'recorder',
                                                 _recorder_args(plan)))
    if 'identifier' in nodes:
        for m in plan.members:
            procs.start(m.node('identifier'), ros2_run_command(
                'ebf_identifier', 'identifier',
                m.ros_args() + parameter_override(plan.identifier_cpus)))
    if 'plant_simulator' not in nodes:
        return
    others = _wait_for_nodes(plan, procs, monitor, stop, deadline)
    if others is None:
        return
    bridge = int(plan.foxglove is not None)
    for m in plan.members:
        subs_sample, subs_estimate = roles.plant_subscriptions(
            plan.role, plan.mode, plan.record, plan.remote, 0 if m.namespace else others)
        procs.start(m.node('plant_simulator'), ros2_run_command(
            'ebf_identifier', 'plant_simulator', [
                *m.ros_args(), '-p', f'mode:={plan.mode}',
                '-p', f'wait_for_sample_subscribers:={subs_sample + bridge}',
                '-p', f'wait_for_estimate_subscribers:={subs_estimate + bridge}']))


def _expected_nodes(plan: Plan) -> dict:
    """``{(namespace, name): how many}`` to see on the graph before the plants start
    (:func:`ebf_identifier.graph.roles.expected_nodes`, each member's identifier in its
    namespace)."""
    out = {}
    for name, k in roles.expected_nodes(plan.role, plan.record, plan.remote).items():
        if name == 'identifier' and plan.role == 'all':
            out.update({(m.graph_namespace, name): k for m in plan.members})
        elif k:
            out[('/', name)] = k
    return out


def _wait_for_nodes(plan: Plan, procs: NodeProcesses, monitor: Monitor, stop,
                    deadline: float) -> int | None:
    """Spin until the monitor sees the plan's nodes (:func:`_expected_nodes`); then how many
    recorders besides the run's own are in the root namespace (None: a signal came).

    A recorder subscribes to a topic only once it has discovered a publisher of it, so a
    plant simulator that waits for its subscriptions loses none of its first messages to
    it. They are counted once the monitor sees the run's nodes: by then it has exchanged
    discovery with the participants already running.

    :raises RunFailed: a node failed, or the nodes did not appear before ``deadline``.
    """
    expected = _expected_nodes(plan)

    def seen():
        found = [(ns, name) for name, ns in monitor.node.get_node_names_and_namespaces()]
        return {key: found.count(key) for key in set(expected) | {('/', 'recorder')}}

    counts = seen()
    while any(counts[key] < k for key, k in expected.items()):
        monitor.spin(0.05)
        bad = procs.failed()
        if bad:
            raise node_failed(procs, bad)
        if stop.signum is not None:
            return None
        if time.monotonic() > deadline:
            missing = sorted(f'{ns.rstrip("/")}/{name} ({counts[(ns, name)]}/{k})'
                             for (ns, name), k in expected.items() if counts[(ns, name)] < k)
            raise RunFailed(f'the run\'s nodes did not appear in {plan.timeout:.0f} s: '
                            f'{", ".join(missing)}')
        counts = seen()
    return counts[('/', 'recorder')] - expected.get(('/', 'recorder'), 0)


def _ended(procs: NodeProcesses, monitor: Monitor, member: MemberPlan):
    """``ended()`` of a member: None while its plant runs, then the estimates to wait for.

    With its plant simulator here: its exit 0, then all of the program's samples. Without
    (identifier and recorder roles): its latched status FINISHED, then as many as it
    published.

    :raises RunFailed: (from ``ended()``) the plant's status says FAILED.
    """
    sim = procs.procs.get(member.node('plant_simulator'))
    total = member.scenario.samples_total
    if sim is not None:
        return lambda: total if sim.poll() == 0 else None
    feed = monitor.feeds[member.namespace]

    def ended():
        status = feed.status
        if status is None or status.state not in (status.FINISHED, status.FAILED):
            return None
        if status.state == status.FAILED:
            raise RunFailed(f'the plant failed ({status.node}): {status.message}')
        return int(status.samples)
    return ended


def _watch(plan: Plan, procs: NodeProcesses, monitor: Monitor, t_start: float, stop,
           view) -> None:
    """Spin the monitor until every plant has ended and every estimate is in, or a stop.

    After the plants: wait while estimates keep coming (a loaded machine can leave this
    process seconds behind the identifiers), until none has come for
    :data:`ESTIMATE_SILENCE` s.

    :raises RunFailed: a node failed, or the run took longer than its timeout.
    """
    ended = [_ended(procs, monitor, m) for m in plan.members]
    total = sum(m.scenario.samples_total for m in plan.members)
    t_end = None
    seen, t_seen = -1, 0.0
    while stop.signum is None:
        monitor.spin(0.05)
        # let messages gather: the next wakeup takes them all (one wait-set rebuild)
        time.sleep(MONITOR_PAUSE)
        bad = procs.failed()
        if bad and stop.signum is None:
            raise node_failed(procs, bad)
        wants = [e() for e in ended]
        count = monitor.estimates_received()
        now = time.monotonic()
        if all(w is not None for w in wants):
            t_end = t_end or now
            if count != seen:
                seen, t_seen = count, now
            if count >= sum(wants) or now - max(t_end, t_seen) > ESTIMATE_SILENCE:
                return
        if now - t_start > plan.timeout:
            raise RunFailed(f'{plan.label} timed out after {plan.timeout:.0f} s ({count}/'
                            f'{total} estimates)')
        view.update()


def _view(plan: Plan, monitor: Monitor, t_start: float, say) -> LiveView:
    """The live view of one member (a frame redrawn in place in realtime mode on a terminal,
    :mod:`ebf_identifier.graph.live_view`), else a progress line every 5 s."""
    title = f'{plan.label} ({plan.mode} mode, ROS domain {plan.domain_id})'
    total = sum(m.scenario.samples_total for m in plan.members)
    if len(plan.members) == 1:
        m = plan.members[0]
        plant, names = m.scenario.make_plant(), m.scenario.identifier.varying()

        def source():
            return monitor_snapshot(monitor, title, time.monotonic() - t_start, total, plant,
                                    names, m.namespace)
        return LiveView(source, live=plan.live and plan.mode == 'realtime', say=say)
    return LiveView(lambda: Snapshot(title=title, elapsed=time.monotonic() - t_start,
                                     done=monitor.estimates_received(), total=total),
                    live=False, say=say)


def _quiet_on_closed_terminal(echo):
    """``echo`` that ignores a closed terminal (after SIGHUP writing to it fails with EIO)."""
    def say(text):
        try:
            echo(text)
        except OSError:
            pass
    return say
