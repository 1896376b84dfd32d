"""A fleet on one machine: ``run SCENARIO --fleet N``, N plant/identifier pairs side by side.

The graph runner (:func:`ebf_identifier.graph.runner.run_graph`) with N members, one recorder
and one monitor; what this module adds is the members' variations, their collection and the
fleet's summary.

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
none has come for :data:`~ebf_identifier.graph.runner.ESTIMATE_SILENCE` s). The nodes are
stopped in order (plants, identifiers, recorder), and each member's samples and estimates
are read from the bag (:func:`~ebf_identifier.ros.history.history_from_bag` with its
namespace; without a bag, from what the monitor saw) into ``pk/results.npz``. The summary
has one row per member: its variation, samples published, estimates, samples without an
estimate, the latency from a sample's publication to its estimate's (bag publish times,
one clock: this machine's), and the RMS identification error of each state.
"""

from dataclasses import dataclass
from dataclasses import field
import pathlib
import shutil
import time

import numpy as np

from ebf_identifier.core.clock import ms
from ebf_identifier.core.clock import sample_time_ns
from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.errors import UserError
from ebf_identifier.graph.environment import check_domain
from ebf_identifier.graph.orchestrate import collect_member
from ebf_identifier.graph.orchestrate import incomplete
from ebf_identifier.graph.orchestrate import summarise
from ebf_identifier.graph.runner import default_timeout
from ebf_identifier.graph.runner import MEMBER_TOPICS
from ebf_identifier.graph.runner import MemberPlan
from ebf_identifier.graph.runner import new_run_dir
from ebf_identifier.graph.runner import Plan
from ebf_identifier.graph.runner import run_graph
from ebf_identifier.graph.runner import RunStopped
from ebf_identifier.io import topics
from ebf_identifier.io.bag import BagReader
from ebf_identifier.io.cdr import read_index
from ebf_identifier.io.paths import atomic_write
from ebf_identifier.io.results import save_results
from ebf_identifier.io.scenario_file import find_scenario
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier.ros.discovery import Discovery

__all__ = ['AMPLITUDE_STEP', 'FLEET_NAMESPACE', 'FleetResult', 'MEMBER_TOPICS', 'Member',
           'format_fleet', 'member_namespace', 'member_scenario', 'run_fleet']

#: the namespace under which the members run: /fleet/p1, /fleet/p2, ...
FLEET_NAMESPACE = '/fleet'
#: member k's program amplitude is the scenario's times 1 + AMPLITUDE_STEP (k - 1)
AMPLITUDE_STEP = 0.02
#: the largest fleet ``run`` accepts (each member is two processes of about 60 MiB)
MAX_FLEET = 64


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
    domain_id = check_domain(domain_id)
    run_dir = new_run_dir(pathlib.Path(out_root).absolute(), f'{base.name}-fleet{n}')
    shutil.copyfile(path, run_dir / 'scenario.yaml')
    members, plans = [], []
    for k in range(1, n + 1):
        sc = member_scenario(base, k)
        folder = run_dir / f'p{k}'
        folder.mkdir()
        with atomic_write(folder / 'scenario.yaml') as fh:
            fh.write(scenario_yaml(sc))
        members.append(Member(name=f'p{k}', namespace=member_namespace(k),
                              amplitude=1.0 + AMPLITUDE_STEP * (k - 1),
                              seed=int(sc.parameters.get('sensors.seed', 0)),
                              scenario_file=folder / 'scenario.yaml',
                              samples_total=sc.samples_total))
        plans.append(MemberPlan(name=f'p{k}', namespace=member_namespace(k), scenario=sc,
                                scenario_file=folder / 'scenario.yaml'))
    bag = run_dir / base.name if record else None
    plan = Plan(label=f'fleet of {n} x {base.name}', members=tuple(plans), mode=mode,
                run_dir=run_dir, bag=bag, domain_id=domain_id,
                discovery=discovery or Discovery('localhost'),
                timeout=default_timeout(mode, base.duration) if timeout is None else timeout,
                identifier_cpus=tuple(identifier_cpus))

    def collect(outcome):
        if outcome.stopped_by is not None and not outcome.monitor.estimates_received():
            raise RunStopped(outcome.stopped_by,
                             f'stopped by a signal before any estimate; {run_dir}')
        for member, mp in zip(members, plans):
            _collect(member, mp.scenario, outcome.monitor.feeds[member.namespace], bag,
                     outcome.stopped_by is None)

    outcome = run_graph(plan, echo=echo, collect=collect)
    return FleetResult(run_dir=run_dir, bag=bag, mode=mode, scenario_name=base.name,
                       members=members, elapsed=time.monotonic() - outcome.t_start,
                       estimate_times=np.array(outcome.monitor.estimate_times),
                       stopped_by=outcome.stopped_by)


def _collect(member, scenario, feed, bag, whole: bool) -> None:
    """Read member's data (the bag, else the monitor's ``feed``), write its results,
    summarise it."""
    status = feed.status
    member.published = (int(status.samples) if status is not None
                        and status.state == status.FINISHED else None)
    try:
        run = collect_member(feed, bag, member.namespace)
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
        _latencies(member, bag, scenario.dt_ns)


def _latencies(member, bag, step_ns: int) -> None:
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
        lat = ms(np.array([answered[i] - sent[i] for i in both]))
        member.latency_p50, member.latency_p99 = (float(np.percentile(lat, q))
                                                  for q in (50, 99))
    if len(sent) > 1:
        index = np.array(sorted(sent))
        t = np.array([sent[i] for i in index], dtype=np.int64)
        # against the schedule that the first sample defines, in ns: late only, never early
        late = ms(t - t[0] - sample_time_ns(index - index[0], step_ns))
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
