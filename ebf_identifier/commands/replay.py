"""``ebf_identifier replay BAG``: play a bag onto its topics, or re-identify it offline.

Onto topics, the ``replayer`` node runs in this process (as ``record`` runs the recorder)::

    ebf_identifier replay runs/run1                    # recorded timing
    ebf_identifier replay runs/run1 --rate 2 --topics /ebf/plant/sample
    ebf_identifier replay runs/run1 --fast             # paced by a live identifier

Offline, the core identifier runs over the bag's samples, no ROS graph::

    ebf_identifier replay runs/run1 --offline --out runs/reid \\
        --set 'identifier.Gamma=[0.0, 0.0, 200.0, 200.0]'
"""

import argparse
import shutil

from ebf_identifier.core.errors import UserError

HELP = 'play a bag back onto its topics (timed or flow-controlled), or re-identify it offline'

_ONLINE_ONLY = ('topics', 'rate', 'start_offset', 'loop', 'fast', 'window',
                'wait_for_subscribers')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``replay``.

    :param parser: The sub-parser.
    """
    parser.add_argument('bag', help='bag directory or .mcap file')
    onto = parser.add_argument_group('onto topics (the replayer node)')
    onto.add_argument('--topics', nargs='+', metavar='TOPIC',
                      help='topics to replay (default: all in the bag)')
    onto.add_argument('--rate', type=float, metavar='R',
                      help='speed factor on the recorded timing (default: 1.0)')
    onto.add_argument('--start-offset', type=float, metavar='S',
                      help='start S seconds into the bag')
    onto.add_argument('--loop', action='store_true', default=None,
                      help='replay again and again until Ctrl-C')
    onto.add_argument('--fast', action='store_true', default=None,
                      help='as fast as a live identifier takes the samples (flow control '
                           'on its estimates); the recorded estimates are not republished')
    onto.add_argument('--window', type=int, metavar='N',
                      help='with --fast: samples ahead of the last estimate (default: 8)')
    onto.add_argument('--wait-for-subscribers', type=int, metavar='N',
                      help='start once N subscriptions to /ebf/plant/sample exist')
    off = parser.add_argument_group('offline re-identification')
    off.add_argument('--offline', action='store_true',
                     help='run the core identifier over the bag\'s samples and write a new '
                          'bag with the new estimates (no ROS graph)')
    off.add_argument('--scenario', metavar='FILE',
                     help='scenario file or name instead of the one stored in the bag')
    off.add_argument('--set', action='append', metavar='NAME=VALUE', dest='set',
                     help='change a scenario parameter (the value is YAML), e.g. '
                          "'identifier.Gamma=[0.0, 0.0, 200.0, 200.0]'; repeatable")
    off.add_argument('--out', metavar='DIR',
                     help='folder for the new bag and its results (required with --offline)')


def main(args: argparse.Namespace) -> int:
    """Replay onto topics, or re-identify offline (``--offline``).

    :param args: Parsed arguments.
    :return: The exit code (0 at the end of the bag).
    """
    if args.offline:
        return _offline(args)
    for name in ('scenario', 'set', 'out'):
        if getattr(args, name) is not None:
            raise UserError(f'--{name} is for --offline re-identification')
    # rclpy only here, so that the rest of the command line starts without it.
    from rclpy.parameter import Parameter

    from ebf_identifier.nodes.replayer import run

    t = Parameter.Type
    overrides = [Parameter('bag', t.STRING, str(args.bag)),
                 Parameter('mode', t.STRING, 'fast' if args.fast else 'timed')]
    if args.topics:
        overrides.append(Parameter('topics', t.STRING_ARRAY, list(args.topics)))
    for name, ptype in (('rate', t.DOUBLE), ('start_offset', t.DOUBLE), ('loop', t.BOOL),
                        ('window', t.INTEGER), ('wait_for_subscribers', t.INTEGER)):
        value = getattr(args, name)
        if value is not None:
            overrides.append(Parameter(name, ptype, value))
    return run(args=['ebf_identifier'], parameter_overrides=overrides)


def _offline(args: argparse.Namespace) -> int:
    given = [f'--{n.replace("_", "-")}' for n in _ONLINE_ONLY if getattr(args, n) is not None]
    if given:
        raise UserError(f'{", ".join(given)}: for a replay onto topics, not with --offline')
    if not args.out:
        raise UserError('--offline needs --out DIR (the folder for the new bag)')
    from ebf_identifier.io.progress import Progress
    from ebf_identifier.offline.replay import parse_set
    from ebf_identifier.offline.replay import reidentify
    from ebf_identifier.io.results import save_results

    overrides = parse_set(args.set)
    bar = None

    def progress(done: int, total: int) -> None:
        nonlocal bar
        bar = bar or Progress(total, 'reidentify', unit='samples')
        bar.update(done)

    try:
        data, bag = reidentify(args.bag, scenario=args.scenario, overrides=overrides,
                               out=args.out, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    from ebf_identifier.io.bag import BagReader
    scenario_yaml = BagReader(bag).custom_data()['scenario_yaml']
    try:
        results = save_results(bag.with_name(bag.name + '.npz'), data, scenario_yaml, 'bag')
    except BaseException as exc:
        # the new bag and its results belong together: without the results, no bag either
        shutil.rmtree(bag, ignore_errors=True)
        if isinstance(exc, FileExistsError):
            raise UserError(f'{exc.filename}: exists; results are never overwritten') \
                from None
        raise
    rejected = sum(data['rejected'].values())
    print(f'{len(data["index"])} estimates from the samples of {args.bag}'
          + (f' ({rejected} samples rejected: {data["rejected"]})' if rejected else ''))
    print(f'bag:    {bag}')
    print(f'numpy:  {results}   (numpy.load)')
    return 0
