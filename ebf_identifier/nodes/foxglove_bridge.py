"""foxglove_bridge: the graph's topics and the identifier's gains, live, for the Foxglove app.

Usage::

    ros2 run ebf_identifier foxglove_bridge                     # ws://127.0.0.1:8765
    ros2 run ebf_identifier foxglove_bridge --ros-args -p host:=0.0.0.0 -p port:=8765

It serves the Foxglove WebSocket protocol (subprotocol ``foxglove.websocket.v1``) with the
server of ``foxglove-sdk`` (PyPI), on ``host``:``port``, by default ``127.0.0.1:8765``: this
machine only. ``host:=0.0.0.0`` serves every network the machine is on, to anyone who can
reach the port (the protocol has no authentication); the log says which it is.

Topics. Each topic of :data:`ebf_identifier.io.topics.RECORDED` is one channel, advertised with
its ROS 2 schema as rosbag2 stores it in MCAP (encoding ``cdr``, schema encoding
``ros2msg``, schema name ``pkg/msg/Type``, schema text the ``.msg`` with its dependencies
concatenated: :func:`ebf_identifier.io.bag.message_definition`), so the app decodes it as it
decodes a bag. The node subscribes with ``raw=True`` and forwards the serialized bytes
untouched; the message time is the publisher's source timestamp (system clock, ns). The
latched topics (description, status) are sent again when a client subscribes to them, as a
transient-local subscription would get them, so an app that connects mid-run has them.

One derived channel, ``/ebf/foxglove/reference`` (JSON, schema :data:`REFERENCE_SCHEMA`):
with each estimate, the linearisation at the reference from the latched
``/ebf/plant/description`` -- ``g`` = A and ``h`` = B, row-major like the estimate's ``g``,
``h`` -- so a plot draws the reference Jacobian as a constant series beside the estimate.
It is the Jacobian at the reference point, not at the current state.

Parameters. The live parameters of the identifier node (``identifier_node``; those the
schema marks live: :func:`ebf_identifier.core.schema.is_live`) are offered as Foxglove
parameters under their ROS names. A get asks the identifier (``rcl_interfaces``
ListParameters, GetParameters); a set is forwarded to its SetParameters, so the identifier's
own validation applies. A refused set leaves the value as it is (the answer carries the
current value) and is reported with the identifier's reason as an error status message to
the clients. Changes (``/parameter_events``) are pushed to clients that subscribed to them.

Node parameters (read once): ``host`` (string), ``port`` (integer, 0: any free port),
``identifier_node`` (string, default ``identifier``), ``service_timeout`` (double, s).
"""

import ipaddress
import sys
import threading

from ebf_identifier_msgs.msg import PlantDescription
import foxglove
from foxglove.websocket import Capability
from foxglove.websocket import StatusLevel
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import ParameterEvent
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import GetParameters
from rcl_interfaces.srv import ListParameters
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter as RosParameter
from rclpy.parameter import parameter_value_to_python

from ebf_identifier.io import topics
from ebf_identifier.io.bag.schema import message_definition
from ebf_identifier.core.schema import is_live
from ebf_identifier.core.errors import UserError
from ebf_identifier.nodes import lifecycle
from ebf_identifier.nodes import qos
from ebf_identifier.nodes.params import declare_node_parameter
from ebf_identifier.nodes.typesupport import message_class

__all__ = ['CHANNELS', 'FoxgloveBridge', 'REFERENCE_SCHEMA', 'REFERENCE_TOPIC', 'main']

#: The topics served: topic -> (ROS type, QoS of its publishers).
CHANNELS = {
    topics.SAMPLE: ('ebf_identifier_msgs/msg/PlantSample', qos.STREAM),
    topics.DESCRIPTION: ('ebf_identifier_msgs/msg/PlantDescription', qos.LATCHED),
    topics.STATUS: ('ebf_identifier_msgs/msg/RunStatus', qos.LATCHED),
    topics.ESTIMATE: ('ebf_identifier_msgs/msg/IdentifierEstimate', qos.STREAM),
    topics.DIAGNOSTICS: ('diagnostic_msgs/msg/DiagnosticArray', qos.DIAGNOSTICS),
    topics.IDENTIFIABILITY: ('ebf_identifier_msgs/msg/Identifiability', qos.STREAM),
}
assert set(CHANNELS) == set(topics.RECORDED)

#: Topics whose last message a client gets when it subscribes (transient local on ROS).
LATCHED_TOPICS = (topics.DESCRIPTION, topics.STATUS)

#: The derived channel: the reference Jacobian (A, B of the plant description), per estimate.
REFERENCE_TOPIC = '/ebf/foxglove/reference'
REFERENCE_SCHEMA = {
    'type': 'object',
    'title': 'ebf_identifier reference linearisation',
    'properties': {
        'g': {'type': 'array', 'items': {'type': 'number'},
              'description': 'A = df/dx at the reference, n x n row-major'},
        'h': {'type': 'array', 'items': {'type': 'number'},
              'description': 'B = df/du at the reference, n x m row-major'},
    },
}

_LOOPBACK_NAMES = ('localhost',)


def is_loopback(host: str) -> bool:
    """Whether ``host`` (an address or ``localhost``) is reachable from this machine only."""
    if host in _LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def to_foxglove(name: str, value) -> foxglove.Parameter:
    """A Foxglove parameter from a ROS ``ParameterValue`` (doubles keep their type hint)."""
    native = parameter_value_to_python(value)
    if value.type == ParameterType.PARAMETER_DOUBLE:
        return foxglove.Parameter(name, value=float(native),
                                  type=foxglove.ParameterType.Float64)
    if value.type == ParameterType.PARAMETER_DOUBLE_ARRAY:
        return foxglove.Parameter(name, value=[float(v) for v in native],
                                  type=foxglove.ParameterType.Float64Array)
    if hasattr(native, 'tolist'):
        native = native.tolist()
    return foxglove.Parameter(name, value=list(native) if isinstance(native, tuple) else native)


def to_ros(name: str, value, ros_type: int):
    """A ``rcl_interfaces/Parameter`` of ``ros_type`` from a value the app sent.

    JSON has one number type: whole numbers of a double (array) parameter become floats.

    :raises ValueError: naming the parameter, when the value does not fit its type.
    """
    if ros_type == ParameterType.PARAMETER_DOUBLE and isinstance(value, (int, float)) \
            and not isinstance(value, bool):
        value = float(value)
    elif ros_type == ParameterType.PARAMETER_DOUBLE_ARRAY and isinstance(value, list) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        value = [float(v) for v in value]
    try:
        param = RosParameter(name, RosParameter.Type(ros_type), value)
        return param.to_parameter_msg()
    except (TypeError, ValueError):
        raise ValueError(f'{name}: expected {RosParameter.Type(ros_type).name.lower()}, '
                         f'got {value!r}') from None


class FoxgloveBridge(Node):
    """ROS topics -> Foxglove channels (raw CDR); Foxglove parameters <-> the identifier's."""

    def __init__(self, **kwargs):
        super().__init__('foxglove_bridge', **kwargs)
        d = ParameterDescriptor
        self.host = declare_node_parameter(self, 'host', '127.0.0.1', d(
            description='address to serve on; 127.0.0.1: this machine only, 0.0.0.0: every '
                        'network (no authentication)', read_only=True))
        self.port = declare_node_parameter(self, 'port', 8765, d(
            description='TCP port of the WebSocket server (0: any free port)', read_only=True),
            low=0, high=65535)
        target = declare_node_parameter(self, 'identifier_node', 'identifier', d(
            description='node whose live parameters are offered', read_only=True))
        #: fully qualified name of that node, '/identifier'
        self.target = f'/{target.lstrip("/")}'
        self.service_timeout = declare_node_parameter(self, 'service_timeout', 3.0, d(
            description='s to wait for an answer of the identifier to a get or set',
            read_only=True), low=0.1)
        self.context_fox = foxglove.Context()
        self.channels = {}
        self._latched = {}   # topic -> (serialized message, log time) of a latched topic
        for topic, (type_name, profile) in CHANNELS.items():
            encoding, text = message_definition(type_name)
            self.channels[topic] = foxglove.Channel(
                topic, message_encoding='cdr', context=self.context_fox,
                schema=foxglove.Schema(name=type_name, encoding=encoding,
                                       data=text.encode()))
            self.create_subscription(message_class(type_name), topic,
                                     self._forwarder(self.channels[topic]), profile, raw=True)
        self.reference = foxglove.Channel(REFERENCE_TOPIC, schema=REFERENCE_SCHEMA,
                                          context=self.context_fox)
        self._ab = None   # (A, B) row-major lists from the plant description
        self.create_subscription(PlantDescription, topics.DESCRIPTION, self._on_description,
                                 qos.LATCHED)
        # called from the server's threads; the answers come on the executor's (main) thread
        self.lister = self.create_client(ListParameters, f'{self.target}/list_parameters')
        self.getter = self.create_client(GetParameters, f'{self.target}/get_parameters')
        self.setter = self.create_client(SetParameters, f'{self.target}/set_parameters')
        self._types: dict[str, int] = {}   # ROS type of each live parameter seen
        self._lock = threading.Lock()
        self.create_subscription(ParameterEvent, '/parameter_events', self._on_parameter_event,
                                 10)
        try:
            self.server = foxglove.start_server(
                name='ebf_identifier', host=self.host, port=self.port,
                context=self.context_fox, capabilities=[Capability.Parameters],
                server_listener=self, supported_encodings=['cdr', 'json'])
        except RuntimeError as exc:
            raise UserError(f'cannot serve on {self.host}:{self.port}: {exc}') from None
        where = ('this machine only (host:=0.0.0.0 serves every network)'
                 if is_loopback(self.host) else
                 'EVERY NETWORK this machine is on, without authentication')
        self.get_logger().info(
            f'Foxglove WebSocket server on ws://{self.host}:{self.server.port}, {where}; '
            f'{len(self.channels) + 1} channels, gains of {self.target} as '
            f'parameters')

    # ------------------------------------------------------------------ topics
    def _forwarder(self, channel):
        """The raw-subscription callback of ``channel``'s topic: the bytes as they came."""
        topic = channel.topic()
        latched = topic in LATCHED_TOPICS
        estimate = topic == topics.ESTIMATE

        def forward(data: bytes, info: dict) -> None:
            log_time = int(info.get('source_timestamp') or 0) or None
            if latched:
                self._latched[topic] = (data, log_time)
            channel.log(data, log_time=log_time)
            if estimate and self._ab is not None:
                self.reference.log({'g': self._ab[0], 'h': self._ab[1]}, log_time=log_time)
        return forward

    def _on_description(self, msg: PlantDescription) -> None:
        self._ab = ([float(v) for v in msg.a], [float(v) for v in msg.b])

    def on_subscribe(self, client, channel) -> None:
        """A client subscribed: a latched topic's last message goes out again."""
        last = self._latched.get(channel.topic)
        if last is not None:
            self.channels[channel.topic].log(last[0], log_time=last[1])

    # ------------------------------------------------------------------ parameters
    def _call(self, client, request):
        """Call a service of the identifier from a server thread; the response or None."""
        if not client.service_is_ready():
            return None
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _: done.set())
        if not done.wait(self.service_timeout):
            future.cancel()
            return None
        return future.result()

    def _live_names(self) -> list[str]:
        answer = self._call(self.lister, ListParameters.Request(depth=0))
        if answer is None:
            return []
        return sorted(n for n in answer.result.names if is_live(n))

    def _get(self, names: list[str]) -> list:
        names = [n for n in names if is_live(n)]
        if not names:
            return []
        answer = self._call(self.getter, GetParameters.Request(names=names))
        if answer is None:
            self._unavailable('get')
            return []
        values = list(answer.values)
        if len(values) != len(names) and len(names) > 1:
            # one parameter without a value (a list declared empty, by type only) makes the
            # service answer nothing: ask one by one, leaving that one out
            pairs = [(n, v) for n in names for v in self._get_values([n])]
            names, values = [n for n, _ in pairs], [v for _, v in pairs]
        out = []
        with self._lock:
            for name, value in zip(names, values):
                if value.type == ParameterType.PARAMETER_NOT_SET:
                    continue
                self._types[name] = value.type
                out.append(to_foxglove(name, value))
        return out

    def _get_values(self, names: list[str]) -> list:
        answer = self._call(self.getter, GetParameters.Request(names=names))
        return [] if answer is None or len(answer.values) != len(names) else list(answer.values)

    def _unavailable(self, what: str) -> None:
        self.server.publish_status(
            f'{what} parameters: no answer from {self.target} within '
            f'{self.service_timeout} s', StatusLevel.Warning, id='parameters')

    def on_get_parameters(self, client, param_names, request_id=None):
        """A client's get: the live parameters asked for (all when none named), current."""
        return self._get(list(param_names) or self._live_names())

    def on_set_parameters(self, client, parameters, request_id=None):
        """A client's set, forwarded to the identifier; answers with the values in force."""
        names = [p.name for p in parameters]
        with self._lock:
            unknown = [n for n in names if n not in self._types]
        if unknown:
            self._get(unknown)   # learn their types
        requests, refused = [], []
        for p in parameters:
            if not is_live(p.name) or p.name not in self._types:
                refused.append(f'{p.name}: not a live parameter of {self.target}')
                continue
            try:
                requests.append(to_ros(p.name, p.get_value(), self._types[p.name]))
            except ValueError as exc:
                refused.append(str(exc))
        if requests:
            answer = self._call(self.setter, SetParameters.Request(parameters=requests))
            if answer is None:
                self._unavailable('set')
            else:
                refused += [result.reason if r.name in result.reason
                            else f'{r.name}: {result.reason}'
                            for r, result in zip(requests, answer.results)
                            if not result.successful]
        for reason in refused:
            self.get_logger().warn(f'refused parameter set from Foxglove: {reason}')
            self.server.publish_status(f'parameter refused: {reason}', StatusLevel.Error,
                                       id='set_parameters')
        return self._get(names)

    def _on_parameter_event(self, event: ParameterEvent) -> None:
        if event.node != self.target:
            return
        changed = [to_foxglove(p.name, p.value) for p in event.changed_parameters
                   if is_live(p.name)]
        if changed:
            self.server.publish_parameter_values(changed)

    def close(self) -> None:
        """Stop the server (the clients see the connection close)."""
        self.server.stop()


def main(args=None):
    """Serve until stopped (exit 0); exit 2 with one line for a bad setting."""
    return lifecycle.main(FoxgloveBridge, args, prog='foxglove_bridge')


if __name__ == '__main__':
    sys.exit(main())
