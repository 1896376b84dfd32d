"""``ebf_identifier ros ...``: the ros2cli habits (topic, node, param, bag) without ros2cli.

The PyPI ROS 2 wheels have no ros2cli; these verbs print what their ``ros2`` namesakes
print and take their arguments where they make sense, against any ROS 2 graph on
``ROS_DOMAIN_ID`` (or ``--domain-id``)::

    ebf_identifier ros topic list [-t]
    ebf_identifier ros topic echo TOPIC [--once] [--field PATH]
    ebf_identifier ros topic hz TOPIC [--window N] [--count N] [--duration S]
    ebf_identifier ros node list
    ebf_identifier ros param list [NODE] | get NODE NAME | set NODE NAME VALUE
    ebf_identifier ros bag info BAG          (the same as ``ebf_identifier info``)

rclpy is imported when a verb runs, not when the command line is parsed.
"""

import argparse
import sys
import time

from ebf_identifier.commands import info as info_command
from ebf_identifier.ros.cli.text import DEFAULT_TRUNCATE_LENGTH

HELP = 'ros2cli habits without ros2cli: topic list|echo|hz, node list, param list|get|set, ' \
       'bag info'


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value <= 0:
        raise argparse.ArgumentTypeError(f'expected a positive integer, got {text!r}')
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = 0.0
    if not value > 0:
        raise argparse.ArgumentTypeError(f'expected a positive number, got {text!r}')
    return value


def _common() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument('--domain-id', type=int, default=None,
                        help='ROS domain (default: ROS_DOMAIN_ID)')
    return common


def _group(groups, name: str, help_text: str):
    """The sub-parsers of the verbs of group ``name`` (``topic``, ``param``...)."""
    return groups.add_parser(name, help=help_text).add_subparsers(
        dest='ros_verb', metavar='VERB', required=True)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the nested verbs of ``ros`` (``topic list``, ``param set``, ...).

    :param parser: The sub-parser of ``ros``.
    """
    common = _common()
    spin = argparse.ArgumentParser(add_help=False)
    spin.add_argument('--spin-time', type=_positive_float, default=0.5,
                      help='s to wait for discovery before listing (default 0.5, as ros2cli)')
    wait = argparse.ArgumentParser(add_help=False)
    wait.add_argument('--wait', type=_positive_float, default=10.0, metavar='S',
                      help='s to wait for the topic to appear (default 10)')
    node_wait = argparse.ArgumentParser(add_help=False)
    node_wait.add_argument('--timeout', type=_positive_float, default=5.0, metavar='S',
                           help='s to wait for the node and its answer (default 5)')
    groups = parser.add_subparsers(dest='ros_group', metavar='GROUP', required=True)

    topic = _group(groups, 'topic', 'topics of the graph')
    p = topic.add_parser('list', parents=[common, spin], help='list the topics')
    p.add_argument('-t', '--show-types', action='store_true', help='show the types too')
    p.add_argument('-c', '--count-topics', action='store_true',
                   help='only print the number of topics')
    p.add_argument('--include-hidden-topics', action='store_true')
    p.set_defaults(_ros_main=_topic_list)

    p = topic.add_parser('echo', parents=[common, wait], help="print a topic's messages")
    p.add_argument('topic_name', help="topic to listen to (e.g. '/ebf/identifier/estimate')")
    p.add_argument('--once', action='store_true', help='print the first message, then exit')
    p.add_argument('--field', default=None,
                   help="print only this field ('.' for sub-fields, e.g. header.stamp)")
    p.add_argument('--full-length', '-f', action='store_true',
                   help='print sequences and strings whole (default: cut at the truncate '
                        'length)')
    p.add_argument('--truncate-length', '-l', type=_positive_int,
                   default=DEFAULT_TRUNCATE_LENGTH,
                   help=f'elements kept of sequences and strings (default '
                        f'{DEFAULT_TRUNCATE_LENGTH})')
    p.add_argument('--timeout', type=_positive_float, default=None, metavar='S',
                   help='exit after S s')
    p.set_defaults(_ros_main=_topic_echo)

    p = topic.add_parser('hz', parents=[common, wait], help="print a topic's receive rate")
    p.add_argument('topic_name', help='topic to measure')
    p.add_argument('--window', '-w', type=_positive_int, default=10000, metavar='N',
                   help='intervals averaged over (default 10000)')
    p.add_argument('--count', type=_positive_int, default=None, metavar='N',
                   help='exit after N reports (one a second)')
    p.add_argument('--duration', type=_positive_float, default=None, metavar='S',
                   help='exit after S s')
    p.set_defaults(_ros_main=_topic_hz)

    node = _group(groups, 'node', 'nodes of the graph')
    p = node.add_parser('list', parents=[common, spin], help='list the nodes')
    p.add_argument('-a', '--all', action='store_true', help='hidden nodes too')
    p.add_argument('-c', '--count-nodes', action='store_true',
                   help='only print the number of nodes')
    p.set_defaults(_ros_main=_node_list)

    param = _group(groups, 'param', 'parameters of a node')
    p = param.add_parser('list', parents=[common, spin, node_wait],
                         help='list the parameters of a node (of every node without NODE)')
    p.add_argument('node_name', nargs='?', help='node (e.g. /identifier)')
    p.add_argument('--param-type', action='store_true', help='print the types too')
    p.add_argument('--param-prefixes', nargs='+', default=[],
                   help='only parameters with these prefixes')
    p.set_defaults(_ros_main=_param_list)
    p = param.add_parser('get', parents=[common, node_wait], help='print a parameter')
    p.add_argument('node_name', help='node (e.g. /identifier)')
    p.add_argument('parameter_name', help='parameter (e.g. identifier.Gamma)')
    p.add_argument('--hide-type', action='store_true', help='print the value only')
    p.set_defaults(_ros_main=_param_get)
    p = param.add_parser('set', parents=[common, node_wait], help='set a parameter')
    p.add_argument('node_name', help='node (e.g. /identifier)')
    p.add_argument('parameter_name', help='parameter (e.g. identifier.Gamma)')
    p.add_argument('value', help="value in YAML, as ros2 param set: 0.5, '[0.0, 100.0]', "
                                 'true, text')
    p.set_defaults(_ros_main=_param_set)

    bag = _group(groups, 'bag', 'bags')
    p = bag.add_parser('info', help=info_command.HELP)
    info_command.add_arguments(p)
    p.set_defaults(_ros_main=info_command.main)


def main(args: argparse.Namespace) -> int:
    """Run the chosen verb; its exit code."""
    return int(args._ros_main(args) or 0)


def _graph(args):
    from ebf_identifier.ros.cli.graph import GraphNode
    return GraphNode(args.domain_id)


def _after_discovery(args, query):
    """``query(graph)`` once ``--spin-time`` of discovery has passed."""
    with _graph(args) as graph:
        graph.discover(args.spin_time)
        return query(graph)


def _topic_list(args) -> int:
    topics = _after_discovery(args, lambda g: g.topics(args.include_hidden_topics))
    if args.count_topics:
        print(len(topics))
    for name, types in ([] if args.count_topics else topics):
        print(f'{name} [{", ".join(types)}]' if args.show_types else name)
    return 0


def _node_list(args) -> int:
    names = _after_discovery(args, lambda g: g.node_names(args.all))
    if args.count_nodes:
        print(len(names))
    elif names:
        if len(set(names)) < len(names):
            print('WARNING: Be aware that there are nodes in the graph that share an exact '
                  'name, which can have unintended side effects.', file=sys.stderr)
        print(*names, sep='\n')
    return 0


def _topic_echo(args) -> int:
    from ebf_identifier.core.errors import UserError
    from ebf_identifier.nodes.typesupport import message_class
    from ebf_identifier.ros.cli.graph import echo_qos
    from ebf_identifier.ros.cli.text import message_to_yaml
    from ebf_identifier.ros.cli.text import select_field
    path = None if args.field is None else [p for p in args.field.split('.') if p]
    if path is not None and not path:
        raise UserError(f'--field: invalid value {args.field!r}')
    truncate = None if args.full_length else args.truncate_length
    printed = []

    def on_message(msg):
        try:
            value = msg if path is None else select_field(msg, path)
        except AttributeError as exc:
            raise UserError(f'--field {args.field}: {exc}') from None
        if hasattr(value, 'get_fields_and_field_types'):
            print(message_to_yaml(value, truncate_length=truncate), end='---\n', flush=True)
        else:
            print(value, end='\n---\n', flush=True)
        printed.append(True)

    with _graph(args) as graph:
        name, type_name = graph.topic_type(args.topic_name, args.wait)
        cls = message_class(type_name)
        graph.node.create_subscription(cls, name, on_message, echo_qos(graph.node, name))
        end = None if args.timeout is None else time.monotonic() + args.timeout
        graph.spin_until(lambda: (args.once and printed) or (
            end is not None and time.monotonic() > end), None)
    return 0


def _topic_hz(args) -> int:
    from rclpy.qos import qos_profile_sensor_data
    from ebf_identifier.nodes.typesupport import message_class
    from ebf_identifier.ros.cli.text import format_rate
    from ebf_identifier.ros.cli.text import RateWindow
    window = RateWindow(args.window)
    reports = []

    def on_message(_raw):
        window.add(time.monotonic_ns())
        stats = window.report()
        if stats is not None:
            print(format_rate(stats), flush=True)
            reports.append(stats)

    with _graph(args) as graph:
        name, type_name = graph.topic_type(args.topic_name, args.wait)
        graph.node.create_subscription(message_class(type_name), name, on_message,
                                       qos_profile_sensor_data, raw=True)
        end = None if args.duration is None else time.monotonic() + args.duration
        graph.spin_until(lambda: (args.count is not None and len(reports) >= args.count) or (
            end is not None and time.monotonic() > end), None)
    return 0


def _param_list(args) -> int:
    from ebf_identifier.core.errors import UserError
    from ebf_identifier.ros.cli.graph import absolute_node_name
    from ebf_identifier.ros.cli.params import describe_parameters
    from ebf_identifier.ros.cli.params import list_parameters
    from ebf_identifier.ros.cli.params import TYPE_NAMES
    with _graph(args) as graph:
        if args.node_name:
            nodes = [absolute_node_name(args.node_name)]
            graph.wait_for_node(nodes[0], args.timeout)
        else:
            graph.discover(args.spin_time)
            nodes = graph.node_names()
        for node in nodes:
            try:
                names = list_parameters(graph, node, args.param_prefixes, args.timeout)
            except UserError as exc:
                if args.node_name:
                    raise
                # every node listed: one without parameter services does not end the list
                print(f'{node}: {exc}', file=sys.stderr)
                continue
            if not args.node_name and names:
                print(f'{node}:')
            types = {}
            if args.param_type and names:
                types = {d.name: TYPE_NAMES.get(d.type, str(d.type))
                         for d in describe_parameters(graph, node, names, args.timeout)}
            for name in names:
                print(f'  {name} (type: {types[name]})' if args.param_type else f'  {name}')
    return 0


def _param_get(args) -> int:
    from ebf_identifier.core.errors import UserError
    from ebf_identifier.ros.cli.graph import absolute_node_name
    from ebf_identifier.ros.cli.params import format_value
    from ebf_identifier.ros.cli.params import get_parameter
    node = absolute_node_name(args.node_name)
    with _graph(args) as graph:
        graph.wait_for_node(node, args.timeout)
        value = get_parameter(graph, node, args.parameter_name, args.timeout)
    if value is None:
        raise UserError(f'parameter {args.parameter_name} not set on node {node}')
    print(format_value(value, args.hide_type))
    return 0


def _param_set(args) -> int:
    from ebf_identifier.ros.cli.graph import absolute_node_name
    from ebf_identifier.ros.cli.params import parameter_value
    from ebf_identifier.ros.cli.params import set_parameter
    node = absolute_node_name(args.node_name)
    value = parameter_value(args.value)
    with _graph(args) as graph:
        graph.wait_for_node(node, args.timeout)
        result = set_parameter(graph, node, args.parameter_name, value, args.timeout)
    line = 'Set parameter successful' if result.successful else 'Setting parameter failed'
    if result.reason:
        line += ': ' + result.reason
    print(line, file=sys.stdout if result.successful else sys.stderr)
    return 0 if result.successful else 1
