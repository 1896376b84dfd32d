"""``ebf_identifier run SCENARIO``: one experiment end to end on a real ROS 2 graph.

Under ``make run`` (``MAKELEVEL`` set), the command asks the kernel for SIGTERM when its
parent (make) dies, with the same parent-death signal its nodes get: GNU make passes no
SIGTERM or SIGHUP on to its recipe, so without it ``kill <make>`` would leave the run going.
The signal then stops the run as any SIGTERM does (nodes in order, bag finished, partial
results, exit 143).

Across hosts (docs/distributed.md): ``--role`` starts one part of the graph
(:mod:`ebf_identifier.graph.roles`), ``--discovery`` and ``--peers`` say where the nodes look for
each other (:mod:`ebf_identifier.ros.discovery`), ``--wait-for`` what the plant role waits for.
A fleet on one machine: ``--fleet N`` runs N plant/identifier pairs in the namespaces
``/fleet/p1`` .. ``/fleet/pN``, each its own variation of the scenario, with one recorder
(:mod:`ebf_identifier.graph.fleet`).
"""

import os
import re

from ebf_identifier.ros.discovery import DISCOVERY_RANGES
from ebf_identifier.ros.discovery import Discovery
from ebf_identifier.ros.discovery import parse_peers
from ebf_identifier.core.errors import UserError
from ebf_identifier.graph.processes import die_with_parent
from ebf_identifier.nodes.affinity import parse_cpus
from ebf_identifier.graph.orchestrate import DEFAULT_DOMAIN_ID
from ebf_identifier.graph.orchestrate import RunFailed
from ebf_identifier.graph.orchestrate import format_summary
from ebf_identifier.graph.orchestrate import run_scenario
from ebf_identifier.io.paths import atomic_write
from ebf_identifier.graph.roles import ROLES

#: where ``--foxglove`` serves without a value
FOXGLOVE_ADDRESS = '127.0.0.1:8765'

HELP = ('run a scenario on a real graph (plant_simulator, identifier, recorder as separate '
        'processes), print the summary')


def add_arguments(parser):
    """Options of ``run``."""
    parser.add_argument('scenario', help='scenario name (see config/) or path to a scenario file')
    parser.add_argument('--mode', choices=('fast', 'realtime'), default='fast',
                        help='fast: as fast as possible with flow control (default); '
                             'realtime: one sample per dt of wall-clock time')
    parser.add_argument('--out', default='runs', help='output folder (default: runs/)')
    parser.add_argument('--domain-id', type=int, default=DEFAULT_DOMAIN_ID,
                        help=f'ROS domain of the run (default {DEFAULT_DOMAIN_ID})')
    parser.add_argument('--no-record', action='store_true', help='do not record a bag')
    parser.add_argument('--subnet', action='store_true',
                        help='the same as --discovery subnet')
    parser.add_argument('--role', default='all', metavar='|'.join(ROLES),
                        help='start only this part of the graph, for a run across hosts '
                             '(default all: every node here; docs/distributed.md)')
    parser.add_argument('--discovery', default=None, metavar='|'.join(DISCOVERY_RANGES),
                        help='ROS_AUTOMATIC_DISCOVERY_RANGE of the nodes: localhost (default, '
                             'with the loopback Fast DDS profile), subnet, off')
    parser.add_argument('--peers', default=None, metavar='HOST1,HOST2',
                        help='ROS_STATIC_PEERS of the nodes: hosts to announce to by unicast '
                             '(the loopback profile is then not applied)')
    parser.add_argument('--wait-for', default=None, metavar='ROLE,ROLE',
                        help='--role plant: the roles run on other hosts, which the plant '
                             'waits for before its first sample (default identifier,recorder)')
    parser.add_argument('--fleet', type=int, default=None, metavar='N',
                        help='N plant/identifier pairs side by side, in the namespaces '
                             '/fleet/p1 .. /fleet/pN, each its own variation of the scenario, '
                             'one recorder for all; a summary row per member')
    parser.add_argument('--identifier-cpu', default=None, metavar='CPU[,CPU]',
                        help="the CPUs the identifier node runs on (its cpu_affinity), e.g. 1 "
                             "in realtime mode, the other nodes on the others (default: "
                             "those it is started with)")
    parser.add_argument('--no-report', action='store_true', help='do not write the report')
    parser.add_argument('--timeout', type=float, default=None, help='s for the whole run')
    parser.add_argument('--foxglove', nargs='?', const=FOXGLOVE_ADDRESS, default=None,
                        metavar='HOST:PORT',
                        help='also serve the live view to the Foxglove app (foxglove_bridge '
                             f'node) on HOST:PORT, default {FOXGLOVE_ADDRESS}: this machine '
                             'only; 0.0.0.0:PORT serves every network, without authentication')
    parser.add_argument('--no-live', action='store_true',
                        help='realtime mode: no live view, a progress line every 5 s (the '
                             'default when stdout is not a terminal)')


def main(args) -> int:
    """Run, print the summary and where everything is; 128 + signal if a signal stopped it.

    The summary is also written to ``summary.txt`` in the run folder, first (a terminal that
    hung up loses what is printed), with a ``PARTIAL:`` line when a signal stopped the run.
    """
    from ebf_identifier.io.scenario_file import load_scenario
    if os.environ.get('MAKELEVEL'):
        # make's death stops the run (see the module docstring); set before any node starts
        die_with_parent(os.getppid())()
    discovery = _discovery(args)
    if args.no_record and args.role != 'all':
        raise UserError(f'--no-record: only with --role all (the recorder role is what '
                        f'records), got --role {args.role}')
    wait_for = None if args.wait_for is None else tuple(args.wait_for.split(','))
    cpus = ([] if args.identifier_cpu is None
            else parse_cpus(args.identifier_cpu, '--identifier-cpu'))
    if args.fleet is not None:
        return _fleet(args, discovery, cpus)
    try:
        result = run_scenario(args.scenario, mode=args.mode, out_root=args.out,
                              domain_id=args.domain_id, record=not args.no_record,
                              timeout=args.timeout, foxglove=_host_port(args.foxglove),
                              live=not args.no_live, role=args.role, discovery=discovery,
                              wait_for=wait_for, identifier_cpus=cpus)
    except RunFailed as exc:
        raise RunFailed(one_line_failure(str(exc))) from None
    scenario = load_scenario(result.run_dir / 'scenario.yaml')
    lines = ([result.partial_note(), ''] if result.partial else []) + [
        format_summary(scenario, result.errors, result.coefficients), '',
        *result.role_summary,
        f'{result.estimates} estimates for {result.samples} samples in {result.elapsed:.1f} s',
        f'run folder: {result.run_dir}']
    if result.bag is not None:
        lines.append(f'bag:        {result.bag}   (inspect: python -m ebf_identifier info '
                     f'{result.bag})')
    lines.append(f'results:    {result.results}')
    with atomic_write(result.run_dir / 'summary.txt') as fh:
        fh.write('\n'.join(lines) + '\n')
    _print('\n' + '\n'.join(lines))
    if result.partial:
        return 128 + result.stopped_by
    if not args.no_report:
        try:
            from ebf_identifier.offline import report
        except ImportError:
            report = None
        if report is not None:
            out = report.write_report(result.results, result.run_dir / 'report')
            _print(f'report:     {out}')
    return 0


def _fleet(args, discovery, cpus=()) -> int:
    """``run --fleet N``: run, print the summary with a row per member (also written to
    ``summary.txt``); exit 1 if a member's data are not whole, 128 + signal after a signal.

    :raises UserError: an option that a fleet does not take, naming it.
    """
    from ebf_identifier.graph.fleet import format_fleet
    from ebf_identifier.graph.fleet import run_fleet
    for given, option in ((args.role != 'all', f'--role {args.role}'),
                          (args.wait_for is not None, '--wait-for'),
                          (args.foxglove is not None, '--foxglove')):
        if given:
            raise UserError(f'--fleet: not with {option} (a fleet runs every role on this '
                            f'machine, without the Foxglove bridge)')
    try:
        result = run_fleet(args.scenario, args.fleet, mode=args.mode, out_root=args.out,
                           domain_id=args.domain_id, record=not args.no_record,
                           discovery=discovery, timeout=args.timeout, echo=_print,
                           identifier_cpus=cpus)
    except RunFailed as exc:
        raise RunFailed(one_line_failure(str(exc))) from None
    lines = [format_fleet(result), f'run folder: {result.run_dir}']
    if result.bag is not None:
        lines.append(f'bag:        {result.bag}   (inspect: python -m ebf_identifier info '
                     f'{result.bag})')
    lines.append('results:    ' + ', '.join(f'{m.name}/results.npz' for m in result.members
                                            if m.results is not None))
    with atomic_write(result.run_dir / 'summary.txt') as fh:
        fh.write('\n'.join(lines) + '\n')
    _print('\n' + '\n'.join(lines))
    if result.stopped_by is not None:
        return 128 + result.stopped_by
    return 0 if result.ok else 1


def _discovery(args) -> Discovery:
    """``--discovery``, ``--subnet`` and ``--peers`` as one :class:`Discovery`.

    :raises UserError: naming the value: an unknown range, ``--subnet`` beside another range,
        a bad peer.
    """
    if args.subnet and args.discovery not in (None, 'subnet'):
        raise UserError(f'--subnet: contradicts --discovery {args.discovery}')
    return Discovery('subnet' if args.subnet else args.discovery or 'localhost',
                     parse_peers(args.peers))


def _host_port(address: str | None) -> tuple[str, int] | None:
    """``('host', port)`` of ``--foxglove HOST:PORT`` (None: not given).

    :raises UserError: naming the value, when it is not HOST:PORT with a port 0..65535.
    """
    if address is None:
        return None
    host, _, port = address.rpartition(':')
    if not host or not port.isdigit() or int(port) > 65535:
        raise UserError(f'--foxglove: expected HOST:PORT such as {FOXGLOVE_ADDRESS}, '
                        f'got {address!r}')
    return host, int(port)


def _print(text: str) -> None:
    """Print, unless the terminal is gone (after SIGHUP a write to it fails)."""
    try:
        print(text, flush=True)
    except OSError:
        pass


def one_line_failure(message: str) -> str:
    """A failed node's message in one line: its first line and the node's own error lines.

    ``RunFailed`` says ``node <name> failed ...`` and quotes the last lines of the node's
    log; the lines that begin with ``<name>:`` are what the node printed on stderr, its
    one-line errors (``recorder: error: ... No space left on device ...``). Those are kept,
    joined by ``'; '``; without any, the last log line.
    """
    head, _, tail = message.partition('\n')
    lines = [line.strip() for line in tail.splitlines() if line.strip()]
    if not lines:
        return head
    node = re.match(r'node (\S+) failed', head)
    own = [line for line in lines if node and line.startswith(f'{node.group(1)}:')]
    return f'{head.rstrip(":")}: {"; ".join(own or lines[-1:])}'
