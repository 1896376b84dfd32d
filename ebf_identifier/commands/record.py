"""``ebf_identifier record OUTPUT``: run the recorder node in this process until Ctrl-C."""

import argparse

HELP = 'record the graph into an MCAP bag (rosbag2 layout) until Ctrl-C or SIGTERM'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``record``.

    :param parser: The sub-parser.
    """
    parser.add_argument('output', help='bag directory to create (must not exist)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC',
                        help='topics to record (default: the project\'s topics)')
    parser.add_argument('--regex', default='', metavar='R',
                        help='also record every topic matching this regex')
    parser.add_argument('--compression', choices=('zstd', 'none'), default='zstd',
                        help='MCAP chunk compression (default: zstd)')


def main(args: argparse.Namespace) -> int:
    """Record until interrupted; the bag is closed in every case.

    :param args: Parsed arguments.
    :return: 0, or 2 if the recorder could not start (e.g. the output exists).
    """
    # rclpy only here, so that the rest of the command line starts without it.
    from rclpy.parameter import Parameter

    from ebf_identifier.nodes.recorder import run

    overrides = [Parameter('output', Parameter.Type.STRING, args.output),
                 Parameter('topic_regex', Parameter.Type.STRING, args.regex),
                 Parameter('compression', Parameter.Type.STRING, args.compression)]
    if args.topics:
        overrides.append(Parameter('topics', Parameter.Type.STRING_ARRAY, list(args.topics)))
    return run(args=['ebf_identifier'], parameter_overrides=overrides)
