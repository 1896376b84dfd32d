"""Run one experiment on a real ROS 2 graph without ``ros2 launch``.

:func:`run_scenario` starts the recorder, the identifier and the plant simulator as separate
processes -- each resolved as ``ros2 run ebf_identifier <exe>`` would resolve it and given
the scenario's parameter file -- on a private ROS domain with discovery limited to this
machine and, through ``config/fastdds/localhost_only.xml``, every socket it receives on bound
to loopback (unless told otherwise; docs/failure.md, "The network"). An in-process monitor
node watches the status, samples and estimates. When the plant simulator has finished (exit
0) and every estimate has arrived, it stops the other nodes with SIGINT and returns a
:class:`RunResult` with the summary; if any node fails it stops the rest and raises
:class:`RunFailed` with that node's last log lines.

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
report. (Over 400 lines: a run's one sequence -- start, watch, stop, collect -- with its
failure paths reads best in one module.)
"""

from collections.abc import Mapping
from dataclasses import dataclass
from dataclasses import field
import datetime
import os
import pathlib
import shutil
import signal
import time

import numpy as np

from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier.io.bag import BagReader
from ebf_identifier.ros.history import history_from_bag
from ebf_identifier.ros.history import history_from_messages
from ebf_identifier.io.cdr import read_index
from ebf_identifier.core.metrics import coefficient_summary
from ebf_identifier.core.metrics import error_summary
from ebf_identifier.core.metrics import reference_coefficients
from ebf_identifier.ros.discovery import Discovery
from ebf_identifier.core.errors import UserError
from ebf_identifier.graph.live_view import LiveView
from ebf_identifier.graph.live_view import monitor_snapshot
from ebf_identifier.graph.processes import NodeProcesses
from ebf_identifier.graph.processes import StopSignals
from ebf_identifier.nodes.affinity import parameter_override
from ebf_identifier.nodes.drain import subscribe
from ebf_identifier.io.paths import fresh_dir
from ebf_identifier.io.results import save_results
from ebf_identifier.graph import roles
from ebf_identifier.io.scenario_file import config_dir
from ebf_identifier.io.scenario_file import find_scenario
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.ros.ros2run import ros2_run_command

__all__ = ['DEFAULT_DOMAIN_ID', 'RunFailed', 'RunResult', 'RunStopped',
           'fastdds_profile', 'format_summary', 'run_scenario']

#: The ROS domain a run uses unless told otherwise (not 0, the domain of every default node).
DEFAULT_DOMAIN_ID = 47
#: s a node gets to stop after SIGINT before it is killed
STOP_TIMEOUT = 4.0


class RunFailed(UserError):
    """A node of the run failed; the message names it and quotes its last log lines."""


class RunStopped(UserError):
    """A signal stopped the run before there was anything to write; exit 128 + signal."""

    def __init__(self, signum: int, message: str):
        super().__init__(message)
        self.signum = signum
        #: the command's exit code, as a shell reports a process ended by ``signum``
        self.exit_code = 128 + signum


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


def _new_run_dir(out_root: pathlib.Path, name: str) -> pathlib.Path:
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    run_dir = fresh_dir(out_root / f'{name}-{stamp}')
    (run_dir / 'logs').mkdir()
    return run_dir


def _tail(path: pathlib.Path, lines: int = 15) -> str:
    try:
        text = path.read_text(errors='replace').splitlines()
    except OSError:
        return '(no log)'
    return '\n'.join('    ' + line for line in text[-lines:]) or '    (empty log)'


class GraphNode:
    """An in-process rclpy node in a context of its own, with its executor: the base of the
    run's and the fleet's monitors."""

    def __init__(self, domain_id: int, name: str):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id, args=[])
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin(self, seconds: float) -> None:
        self.executor.spin_once(timeout_sec=seconds)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


#: messages a wakeup of the monitor takes from one subscription at most
_DRAIN_MAX = 1000
#: s the monitor sleeps between two wakeups while it watches a run: in fast mode (a thousand
#: samples and estimates a second) each wakeup then takes a few of them instead of one, and
#: an estimate's receive time is late by at most this much (the flight of a run is measured
#: on them; 0.1 % of a 5 s flight)
MONITOR_PAUSE = 0.005


class RawMessages(Mapping):
    """Serialized messages of one type by index; each is deserialized when it is first
    looked at (and kept). The monitor receives every sample and estimate of a run but looks
    at few of them while it runs: in fast mode converting each into a Python message as it
    came cost the orchestrator more CPU than the identifier's own work
    (bench/profile_graph.py)."""

    def __init__(self, msg_class):
        from rclpy.serialization import deserialize_message
        self._deserialize = deserialize_message
        self._class = msg_class
        self._raw: dict[int, bytes] = {}
        self._msgs: dict[int, object] = {}

    def add(self, data: bytes) -> bool:
        """Keep serialized message ``data`` under its index (read in place,
        :func:`~ebf_identifier.io.cdr.read_index`; a later one of the same index replaces it);
        False, and nothing kept, for bytes that have no index (not one of the run's)."""
        index = read_index(data)
        if index is None:
            return False
        self.put(index, data)
        return True

    def put(self, index: int, data: bytes) -> None:
        """Keep ``data`` as message ``index`` (a later one of the same index replaces it)."""
        self._raw[index] = data
        self._msgs.pop(index, None)

    def __getitem__(self, index):
        msg = self._msgs.get(index)
        if msg is None:
            msg = self._msgs[index] = self._deserialize(self._raw[index], self._class)
        return msg

    def __contains__(self, index) -> bool:
        return index in self._raw

    def __iter__(self):
        return iter(self._raw)

    def __len__(self) -> int:
        return len(self._raw)


class _Monitor(GraphNode):
    """In-process rclpy node that collects status, samples and estimates of the run.

    Samples and estimates come raw (their bytes, :class:`RawMessages`; only the index is
    read, :func:`~ebf_identifier.io.cdr.read_index`), each wakeup taking every one received
    (:func:`~ebf_identifier.nodes.drain.subscribe`).
    """

    def __init__(self, domain_id: int):
        from ebf_identifier_msgs.msg import IdentifierEstimate
        from ebf_identifier_msgs.msg import PlantSample
        from ebf_identifier_msgs.msg import RunStatus
        from diagnostic_msgs.msg import DiagnosticArray
        from ebf_identifier.io import topics
        from ebf_identifier.nodes import qos
        super().__init__(domain_id, 'orchestrator_monitor')
        self.samples = RawMessages(PlantSample)
        self.estimates = RawMessages(IdentifierEstimate)
        self.sample_count = 0
        self.estimate_count = 0
        self.estimate_times: list[float] = []     # steady-clock receive times, s
        self.status = None
        self.RunStatus = RunStatus
        self.diagnostics: dict[str, object] = {}     # latest status by name, for the view
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diagnostics,
                                      qos.DIAGNOSTICS)
        subscribe(self.node, PlantSample, topics.SAMPLE, self._on_sample, qos.STREAM_DEEP,
                  _DRAIN_MAX, raw=True)
        subscribe(self.node, IdentifierEstimate, topics.ESTIMATE, self._on_estimate,
                  qos.STREAM_DEEP, _DRAIN_MAX, raw=True)
        self.node.create_subscription(RunStatus, topics.STATUS, self._on_status, qos.LATCHED)

    def _on_sample(self, data):
        if self.samples.add(data):
            self.sample_count += 1

    def _on_estimate(self, data):
        if self.estimates.add(data):
            self.estimate_count += 1
            self.estimate_times.append(time.monotonic())

    def _on_diagnostics(self, msg):
        for status in msg.status:
            self.diagnostics[status.name] = status

    def _on_status(self, msg):
        self.status = msg


def _collect(monitor, bag: pathlib.Path | None) -> dict:
    """The run's arrays: from its bag if it was recorded, else from what the monitor saw."""
    if not monitor.estimates:
        raise RunFailed('the run produced no estimate')
    if bag is not None:
        return history_from_bag(bag).results()
    try:
        run = history_from_messages(monitor.samples.values(), monitor.estimates.values())
    except ValueError as exc:
        raise RunFailed(f'the run produced no usable estimate: {exc}') from None
    return run.results()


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


def _recorders_started_before(monitor, procs, expected: dict, deadline: float) -> int:
    """How many recorder nodes besides the run's own are on the graph.

    A recorder subscribes to a topic only once it has discovered a publisher of it, so a
    plant simulator that waits for its subscriptions loses none of its first messages to it.
    They are counted once the monitor sees the run's nodes (``expected``: name -> how many,
    :func:`ebf_identifier.graph.roles.expected_nodes`): by then it has exchanged discovery with
    the participants already running.
    """
    def names():
        return [name for name, _ in monitor.node.get_node_names_and_namespaces()]

    while any(names().count(name) < k for name, k in expected.items()):
        monitor.spin(0.05)
        bad = procs.failed()
        if bad or time.monotonic() > deadline:
            return 0   # the main loop reports the failure or the timeout
    return names().count('recorder') - expected.get('recorder', 0)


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
    plant = scenario.make_plant()
    domain_id = DEFAULT_DOMAIN_ID if domain_id is None else int(domain_id)
    if not 0 <= domain_id <= 232:
        raise UserError(f'domain id: expected 0..232 (0..101 are safe), got {domain_id}')
    if timeout is None:
        timeout = 3 * scenario.duration + 60 if mode == 'realtime' else 600.0
    # absolute: the recorder resolves its output against output_root, and the nodes run
    # with their own working directory
    run_dir = _new_run_dir(pathlib.Path(out_root).absolute(),
                           scenario.name if role == 'all' else f'{scenario.name}-{role}')
    shutil.copyfile(path, run_dir / 'scenario.yaml')
    env = node_environment(domain_id, discovery)
    params = ['--ros-args', '--params-file', str(path)]
    procs = NodeProcesses(env, run_dir / 'logs', STOP_TIMEOUT)
    bag = run_dir / scenario.name if record else None
    say = _quiet_on_closed_terminal(echo)
    with StopSignals() as stop:
        monitor = _Monitor(domain_id)
        t_start = time.monotonic()
        try:
            if remote:
                say(f'role plant: waiting for {", ".join(remote)} on ROS domain {domain_id}')
            _start_nodes(procs, monitor, params, mode, record, bag, run_dir,
                         t_start + timeout, foxglove, role, remote, identifier_cpus)
            say(f'run {scenario.name} ({mode} mode, ROS domain {domain_id}, '
                f'{discovery.describe()} discovery'
                f'{"" if role == "all" else ", role " + role}): {run_dir}')
            if foxglove is not None:
                say(f'live view: Foxglove app -> Open connection -> ws://{foxglove[0]}:'
                    f'{foxglove[1]} (log: {procs.logs["foxglove_bridge"]})')
            title = f'run {scenario.name} ({mode} mode, ROS domain {domain_id})'
            view = LiveView(lambda: monitor_snapshot(
                monitor, title, time.monotonic() - t_start, scenario.samples_total, plant,
                scenario.identifier.varying()), live=live and mode == 'realtime', say=say)
            try:
                _watch(procs, monitor, scenario.samples_total, timeout, t_start, stop, view,
                       _ended(procs, monitor, scenario.samples_total, role))
            finally:
                view.close()
            # in this order: no new sample, the last estimate, then the bag is closed
            procs.stop(['plant_simulator', 'identifier', 'recorder'])
            bad = procs.failed()
            if bad and stop.signum is None:
                name, code = bad
                raise RunFailed(f'node {name} failed on shutdown (exit code {code}); its last '
                                f'log lines ({procs.logs[name]}):\n{_tail(procs.logs[name])}')
            try:
                data = _collect(monitor, bag)
            except RunFailed as exc:
                if stop.signum is None:
                    raise
                raise RunStopped(stop.signum, f'stopped by {signal.Signals(stop.signum).name} '
                                 f'({exc}); nothing to write, bag in {run_dir}') from None
        finally:
            procs.stop()
            monitor.close()
    elapsed = time.monotonic() - t_start
    results = save_results(run_dir / 'results.npz', data, scenario_yaml(scenario), 'live')
    status = monitor.status
    published = (int(status.samples) if status is not None
                 and status.state == status.FINISHED else None)
    if stop.signum is None:
        # a run stopped by a signal is partial by design; any other must be whole and finite
        problem = incomplete(data, scenario.samples_total, published)
        if problem:
            raise RunFailed(f'{problem}; results kept in {results}')
    errors, coeffs = summarise(data, scenario, plant)
    last = monitor.estimates.get(max(monitor.estimates)) if monitor.estimates else None
    summary = roles.role_lines(
        role, published=published, total=scenario.samples_total,
        samples=len(monitor.samples), estimates=len(monitor.estimates),
        samples_missed=None if last is None else int(last.samples_missed),
        bag_counts=_bag_counts(bag) if role == 'recorder' else None, bag=bag)
    return RunResult(run_dir=run_dir, bag=bag, results=results, samples=len(monitor.samples),
                     estimates=len(monitor.estimates), errors=errors, coefficients=coeffs,
                     elapsed=elapsed, sample_count=monitor.sample_count,
                     estimate_count=monitor.estimate_count,
                     estimate_times=np.array(monitor.estimate_times), stopped_by=stop.signum,
                     samples_total=scenario.samples_total, collected=len(data['index']),
                     role=role, role_summary=summary)


def node_environment(domain_id: int, discovery: Discovery) -> dict:
    """The environment of a run's nodes: domain, discovery, Fast DDS profile.

    The discovery settings and the profile are also set in this process's environment: the
    monitor reads them when its participant is created.
    """
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED='1')
    discovery.apply(env)
    discovery.apply(os.environ)
    _choose_fastdds_profile(env, discovery.loopback_only)
    if 'FASTRTPS_DEFAULT_PROFILES_FILE' in env:
        os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = env['FASTRTPS_DEFAULT_PROFILES_FILE']
    else:
        os.environ.pop('FASTRTPS_DEFAULT_PROFILES_FILE', None)
    return env


def _start_nodes(procs, monitor, params, mode, record, bag, run_dir, deadline,
                 foxglove=None, role='all', remote=(), identifier_cpus=()) -> None:
    """Recorder, identifier (, Foxglove bridge), then the plant simulator: those of ``role``.

    The plant simulator waits for its listeners (those of ``remote`` roles on other hosts
    too, :func:`ebf_identifier.graph.roles.plant_subscriptions`). The bridge subscribes to the
    samples and estimates as soon as it starts, so it is counted among them: otherwise it
    could stand in for the monitor, which would then miss the first estimates. (A Foxglove
    app may still join the bridge at any time; it does not hold the run back.)
    """
    nodes = roles.local_nodes(role, record)
    if foxglove is not None:
        host, port = foxglove
        procs.start('foxglove_bridge', ros2_run_command('ebf_identifier', 'foxglove_bridge', [
            *params, '-p', f'host:={host}', '-p', f'port:={int(port)}']))
    if 'recorder' in nodes:
        procs.start('recorder', ros2_run_command('ebf_identifier', 'recorder', params + [
            '-p', f'output:={bag}', '-p', f'output_root:={run_dir}']))
    if 'identifier' in nodes:
        procs.start('identifier', ros2_run_command('ebf_identifier', 'identifier', params
                                                   + parameter_override(identifier_cpus)))
    if 'plant_simulator' not in nodes:
        return
    # who must be listening before the first sample: identifier, monitor (, recorder), and
    # every recorder started before the run (e.g. `ebf_identifier record`)
    others = _recorders_started_before(monitor, procs,
                                       roles.expected_nodes(role, record, remote), deadline)
    subs_sample, subs_estimate = roles.plant_subscriptions(role, mode, record, remote, others)
    # a Foxglove bridge subscribes to both too: counted, so that it cannot stand in for the
    # monitor, which then would miss the first estimates
    bridge = int(foxglove is not None)
    subs_sample, subs_estimate = subs_sample + bridge, subs_estimate + bridge
    procs.start('plant_simulator', ros2_run_command('ebf_identifier', 'plant_simulator', [
        *params, '-p', f'mode:={mode}',
        '-p', f'wait_for_sample_subscribers:={subs_sample}',
        '-p', f'wait_for_estimate_subscribers:={subs_estimate}']))


def _ended(procs, monitor, total, role):
    """``ended()`` of :func:`_watch`: None while the plant runs, then the estimates to wait for.

    With the plant simulator here: its exit 0, then all ``total``. Without (identifier and
    recorder roles): its latched status FINISHED, then as many as it published.

    :raises RunFailed: (from ``ended()``) the plant's status says FAILED.
    """
    sim = procs.procs.get('plant_simulator')
    if sim is not None:
        return lambda: total if sim.poll() == 0 else None

    def ended():
        status = monitor.status
        if status is None or status.state not in (status.FINISHED, status.FAILED):
            return None
        if status.state == status.FAILED:
            raise RunFailed(f'the plant failed ({status.node}): {status.message}')
        return int(status.samples)
    return ended


#: s without a new estimate after the plant has finished before a run stops waiting for the
#: rest (they will not come: the run is then incomplete, and says so). A lost datagram of a
#: reliable topic is repaired after the writer's next heartbeat (Fast DDS: every 3 s), so a
#: few of those on a loaded machine must fit in it
ESTIMATE_SILENCE = 15.0


def _watch(procs, monitor, total, timeout, t_start, stop, view, ended=None) -> None:
    """Spin the monitor until the plant has finished and every estimate is in, or a stop.

    :param ended: None while the plant runs, then how many estimates to wait for (while
        they keep coming: until none has arrived for :data:`ESTIMATE_SILENCE` s); default:
        the plant simulator process's exit 0, then ``total``.
    :raises RunFailed: a node failed, or the run took longer than ``timeout`` s.
    """
    ended = ended or _ended(procs, monitor, total, 'all')
    t_sim_end = None
    seen, t_seen = -1, 0.0
    while stop.signum is None:
        monitor.spin(0.05)
        # let messages gather: the next wakeup takes them all (one wait-set rebuild)
        time.sleep(MONITOR_PAUSE)
        bad = procs.failed()
        if bad and stop.signum is None:
            name, code = bad
            raise RunFailed(f'node {name} failed (exit code {code}); its last log lines '
                            f'({procs.logs[name]}):\n{_tail(procs.logs[name])}')
        want = ended()
        if want is not None:
            # finished: wait until every estimate has arrived, as long as they keep coming (a
            # loaded machine can leave this process seconds behind the identifier)
            now = time.monotonic()
            t_sim_end = t_sim_end or now
            if len(monitor.estimates) != seen:
                seen, t_seen = len(monitor.estimates), now
            if seen >= want or now - max(t_sim_end, t_seen) > ESTIMATE_SILENCE:
                return
        if time.monotonic() - t_start > timeout:
            raise RunFailed(f'run timed out after {timeout:.0f} s ({len(monitor.estimates)}'
                            f'/{total} estimates)')
        view.update()


def _bag_counts(bag) -> dict:
    """Messages per topic of a finished bag (the recorder role's summary)."""
    return {topic.name: int(topic.count) for topic in BagReader(bag).topics()}


def _quiet_on_closed_terminal(echo):
    """``echo`` that ignores a closed terminal (after SIGHUP writing to it fails with EIO)."""
    def say(text):
        try:
            echo(text)
        except OSError:
            pass
    return say


def _choose_fastdds_profile(env: dict, localhost_only: bool) -> None:
    """Set FASTRTPS_DEFAULT_PROFILES_FILE in ``env`` as docs/failure.md, "The network", says.

    LOCALHOST discovery: the shipped loopback profile unless the user has set one; set empty,
    none (removed, as Fast DDS logs an error for an empty name). Subnet discovery: never the
    shipped loopback profile (it would keep every node on this machine), a user's own stays.
    """
    name = 'FASTRTPS_DEFAULT_PROFILES_FILE'
    current = env.get(name)
    if current == '':
        del env[name]
    elif current is None and localhost_only:
        profile = fastdds_profile()
        if profile is not None:
            env[name] = str(profile)
    elif current is not None and not localhost_only and _is_loopback_profile(current):
        del env[name]


def _is_loopback_profile(path: str) -> bool:
    p = pathlib.Path(path)
    return p.name == 'localhost_only.xml' and p.parent.name == 'fastdds'


def fastdds_profile() -> pathlib.Path | None:
    """The shipped Fast DDS profile that binds every transport to loopback, if installed.

    ``config/fastdds/localhost_only.xml`` (installed to ``share/ebf_identifier/config``);
    see docs/failure.md, "The network".
    """
    path = config_dir() / 'fastdds' / 'localhost_only.xml'
    return path if path.is_file() else None
