"""topic_adapter: any ROS 2 topics -> ``PlantSample`` on the grid of ``dt``, for the identifier.

Usage::

    ros2 run ebf_identifier topic_adapter --ros-args --params-file mapping.yaml

The mapping file (:mod:`ebf_identifier.core.mapping`) says which field of which message is
each state and input. The node subscribes to the mapped topics, whatever their types (the
classes are imported by type name; a path that does not exist in the installed type is
refused at start in one line listing the type's fields), and hands every message to the
core :class:`~ebf_identifier.core.resample.Adapter`, which resamples the signals onto the
grid (``latest`` or ``linear`` per signal), drops grid times with a stale signal (counted
by reason) and subtracts the reference. Each sample goes out on ``/ebf/plant/sample``
(``PlantSample``, index k, stamp ``k dt``, the plant simulator's QoS), so the identifier
and the recorder work on it unchanged.

Time: ``header.stamp`` where the type has a ``std_msgs/Header header`` (and ``mapping.time``
is ``auto``), else the receive time on the node's ROS clock. Mixing both needs the
publishers to stamp with the same clock (ROS time). A timer at ``dt`` also decides grid
times when every signal's time is the receive time, so a silent system shows as missed
samples rather than as nothing.

``/ebf/plant/description`` (latched) is published once the reference is known (given, or
the mean of the first ``mapping.reference.seconds``): names, units, reference, dt, and in
``time_sources`` where each signal's time comes from. ``/diagnostics`` at 1 Hz: samples
out, grid times missed by reason, values dropped (stamps not increasing), unreadable fields.

Subscriptions are best effort (``reliability: best_effort``, depth 100), which matches
reliable and best-effort publishers alike; ``reliable`` for a graph that must lose nothing.
With ``wait_for_subscribers`` = N (default 0) the node subscribes to the mapped topics only
once N subscriptions (identifier, recorder, ...) have matched its sample publisher, so that
none of them misses the first samples to DDS discovery; a source that waits for its own
subscribers (as the example vehicle's ``wait_for_subscribers``) then starts after them.
"""

import sys

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
from ebf_identifier_msgs.msg import PlantDescription
from ebf_identifier_msgs.msg import PlantSample
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from ebf_identifier.io import topics
from ebf_identifier.ros.conversions import check_sample_bounds
from ebf_identifier.ros.conversions import new_run_id
from ebf_identifier.ros.conversions import sample_msg
from ebf_identifier.core.mapping import mapping_parameters_for
from ebf_identifier.core.mapping import mapping_from_parameters
from ebf_identifier.core.resample import Adapter
from ebf_identifier.core.simulate import PlantSample as CorePlantSample
from ebf_identifier.core.errors import ConfigError
from ebf_identifier.ros.mapping_file import has_header
from ebf_identifier.ros.mapping_file import installed_class
from ebf_identifier.ros.mapping_file import installed_fields
from ebf_identifier.ros.mapping_file import mapping_description_msg
from ebf_identifier.ros.mapping_file import time_sources
from ebf_identifier.nodes import lifecycle
from ebf_identifier.nodes import qos
from ebf_identifier.nodes.params import declare_node_parameter
from ebf_identifier.nodes.typesupport import qos_profile

_TYPES = {'string': Parameter.Type.STRING, 'double': Parameter.Type.DOUBLE,
          'string_array': Parameter.Type.STRING_ARRAY,
          'double_array': Parameter.Type.DOUBLE_ARRAY}


def declare_mapping(node):
    """Declare the mapping parameters on ``node`` (read-only) and return the Mapping.

    :raises ConfigError: a parameter missing, mistyped or invalid, named.
    """
    values = {}

    def read(params):
        for p in params:
            if p.name in values:
                continue
            descriptor = ParameterDescriptor(name=p.name, description=p.description,
                                             read_only=True)
            default = _TYPES[p.type] if p.default in (None, []) else p.default
            value = node.declare_parameter(p.name, default, descriptor).value
            if value is None:
                if p.default is None:
                    raise ConfigError(f'missing (expected {p.type}: {p.description})',
                                      parameter=p.name)
                value = p.default
            values[p.name] = list(value) if hasattr(value, '__len__') and not isinstance(
                value, str) else value

    read(mapping_parameters_for({}))
    read(mapping_parameters_for(values))          # the signals named by states and inputs
    return mapping_from_parameters(values)


class TopicAdapterNode(Node):
    """A thin adapter: mapped messages -> core Adapter -> PlantSample."""

    def __init__(self, **kwargs):
        super().__init__('topic_adapter', **kwargs)
        self.mapping = declare_mapping(self)
        check_sample_bounds(self.mapping.n, self.mapping.m, self.mapping.name,
                            f'mapping {self.mapping.name}')
        d = ParameterDescriptor
        reliability = declare_node_parameter(self, 'reliability', 'best_effort', d(
            description="QoS of the subscriptions: 'best_effort' (matches every publisher) or "
                        "'reliable'", read_only=True), choices=('best_effort', 'reliable'))
        self.mapping.check_fields(installed_fields)
        self.sources = time_sources(self.mapping, installed_fields)
        header_topics = {s.topic for s in self.mapping.signals
                         if self.mapping.time == 'auto' and has_header(installed_fields(s.type))}
        self.core = Adapter(self.mapping, header_topics)
        self.samples_out = 0
        self.described = False
        #: this start of the adapter (PlantDescription.run_id, PlantSample.run_id)
        self.run_id = new_run_id()
        self.pub_sample = self.create_publisher(PlantSample, topics.relative(topics.SAMPLE),
                                                qos.STREAM)
        self.pub_description = self.create_publisher(
            PlantDescription, topics.relative(topics.DESCRIPTION), qos.LATCHED)
        self.pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS,
                                              qos.DIAGNOSTICS)
        self._inputs = (qos_profile(reliability, 'volatile', 100), not header_topics)
        self.wait_subscribers = declare_node_parameter(self, 'wait_for_subscribers', 0, d(
            description=f'Subscriptions matched to {topics.SAMPLE} to wait for before '
                        'subscribing to the mapped topics (0: none).', read_only=True), low=0)
        self._wait_timer = None
        if self.wait_subscribers:
            self._wait_timer = self.create_timer(0.05, self._on_wait)
        else:
            self._subscribe_inputs()
        self.create_timer(1.0, self.publish_diagnostics)
        self.get_logger().info(
            f'mapping {self.mapping.name}: n = {self.mapping.n}, m = {self.mapping.m} from '
            f'{len(self.mapping.topics)} topic(s) at dt = {self.mapping.dt} s; time: '
            f'{"; ".join(sorted(set(self.sources)))}')

    def _subscribe_inputs(self) -> None:
        """The mapped topics (and, with receive times only, the grid's timer)."""
        profile, receive_time_only = self._inputs
        for topic, kind in self.mapping.topics.items():
            self.create_subscription(installed_class(kind), topic,
                                     lambda msg, topic=topic: self.on_message(topic, msg),
                                     profile)
        if receive_time_only:
            self.create_timer(self.mapping.dt, self.on_tick)

    def _on_wait(self) -> None:
        """``wait_for_subscribers``: subscribe once that many readers matched the samples."""
        if self.pub_sample.get_subscription_count() < self.wait_subscribers:
            return
        self._wait_timer.cancel()
        self.get_logger().info(f'{self.pub_sample.get_subscription_count()} subscriptions '
                               f'matched on {topics.SAMPLE}: subscribing to the mapped topics')
        self._subscribe_inputs()

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def on_message(self, topic: str, msg) -> None:
        """One mapped message in; the samples it completes out."""
        self._publish(self.core.message(topic, msg, self._now_ns()))

    def on_tick(self) -> None:
        """Grid times the silence of every signal has decided (receive time only)."""
        self._publish(self.core.tick(self._now_ns()))

    def _publish(self, ready) -> None:
        if ready and not self.described:
            ref = self.core.reference
            self.pub_description.publish(mapping_description_msg(
                self.mapping, ref.x_ref, ref.u_ref, self.sources, self.run_id))
            self.described = True
            self.get_logger().info(f'reference x_ref = {ref.x_ref.tolist()}, u_ref = '
                                   f'{ref.u_ref.tolist()}'
                                   f'{"" if ref.given else " (estimated)"}')
        for point, x_abs, u_abs, x, u in ready:
            self.pub_sample.publish(sample_msg(CorePlantSample(
                index=point.index, t_ns=point.t_ns, x_abs=x_abs, u_abs=u_abs, x=x, u=u),
                self.mapping.name, self.run_id))
            self.samples_out += 1

    def publish_diagnostics(self) -> None:
        """``/diagnostics``: samples out, misses by reason, dropped values, unreadable fields."""
        core = self.core
        missed = sum(core.missed.values())
        bad = sum(core.bad_field.values())
        values = {'samples_out': self.samples_out, 'samples_missed': missed,
                  'values_dropped': sum(core.resampler.dropped.values()), 'bad_field': bad}
        values.update({f'missed[{r}]': c for r, c in sorted(core.missed.items())})
        if bad:
            values['last_bad_field'] = core.last_bad_field
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if missed or bad else DiagnosticStatus.OK,
            name=f'{self.get_fully_qualified_name()}: adapter', hardware_id=self.mapping.name,
            message=(f'{missed} grid times missed' if missed else
                     'unreadable fields' if bad else 'ok'),
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(msg)

    def close(self) -> None:
        """Before the node goes: the last diagnostics and a summary line."""
        self.publish_diagnostics()
        self.get_logger().info(
            f'{self.samples_out} samples out, {sum(self.core.missed.values())} grid times '
            f'missed {dict(self.core.missed)}')


def main(args=None):
    """Run the topic adapter until stopped (exit 0); exit 2 with one line for a bad mapping."""
    return lifecycle.main(TopicAdapterNode, args, prog='topic_adapter')


if __name__ == '__main__':
    sys.exit(main())
