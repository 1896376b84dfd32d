"""identifier: the Lyapunov model-reference identifier on the graph, one estimate per sample.

Usage::

    ros2 run ebf_identifier identifier --ros-args --params-file config/ebf_sinusoid.yaml

Subscribes to ``/ebf/plant/sample``; for each sample it updates the core
:class:`~ebf_identifier.core.identifier.Identifier` once and publishes one
``IdentifierEstimate`` on ``/ebf/identifier/estimate`` (so 100 Hz at dt = 0.01 s).
``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``) at 1 Hz: samples in, estimates out,
rejected samples by reason, gaps, largest error, status.

The gains (``identifier.C``, ``identifier.P``, ``identifier.Gamma``, ``identifier.Lambda``,
``identifier.vary``, schedule values) can be changed while it runs with a parameter set;
the change is validated by the core's rules, rejected with the reason if invalid, and
applied at the next sample boundary (visible in ``gamma_gains``, ``lambda_gains`` and
``gains_revision`` of the estimates).
"""

import sys

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
from ebf_identifier_msgs.msg import IdentifierEstimate
from ebf_identifier_msgs.msg import PlantSample
import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import SetParametersResult

from ebf_identifier import topics
from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.identifier import SampleRejected
from ebf_identifier.nodes import qos
from ebf_identifier.nodes.conversions import estimate_msg
from ebf_identifier.nodes.conversions import sample_to_arrays
from ebf_identifier.nodes.params import declare_scenario

#: parameters that may change while running (everything else describes structure)
_LIVE_PREFIXES = ('identifier.C', 'identifier.P', 'identifier.Gamma', 'identifier.Lambda',
                  'identifier.vary', 'identifier.schedule.')


class IdentifierNode(Node):
    """A thin adapter: PlantSample -> core update -> IdentifierEstimate."""

    def __init__(self, **kwargs):
        super().__init__('identifier', **kwargs)
        self.scenario = declare_scenario(self)
        self.diag_period = self.declare_parameter('diagnostics_period', 1.0, ParameterDescriptor(
            description='s between /diagnostics messages', read_only=True)).value
        self.core = self.scenario.make_identifier()
        self.samples_in = 0
        self.estimates_out = 0
        self.rejected: dict[str, int] = {}
        self.gaps = 0
        self.max_abs_error = np.zeros(self.core.config.n)
        self.last_index = None
        self.last_problem = ''
        self.pub_estimate = self.create_publisher(IdentifierEstimate, topics.ESTIMATE,
                                                  qos.STREAM)
        self.pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS,
                                              qos.DIAGNOSTICS)
        self.create_subscription(PlantSample, topics.SAMPLE, self.on_sample, qos.STREAM)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.create_timer(self.diag_period, self.publish_diagnostics)
        self.get_logger().info(
            f'scenario {self.scenario.name}: n = {self.core.config.n}, m = '
            f'{self.core.config.m}, varying {self.core.config.varying()}, integrator '
            f'{self.core.config.integrator}')

    def on_sample(self, msg: PlantSample):
        """One sample in, one estimate out (or a counted rejection)."""
        self.samples_in += 1
        index, t, x, u = sample_to_arrays(msg)
        if self.last_index is not None and index > self.last_index + 1:
            self.gaps += 1
        try:
            est = self.core.update(t, x, u, index=index)
        except SampleRejected as exc:
            self.rejected[exc.reason] = self.rejected.get(exc.reason, 0) + 1
            self.last_problem = str(exc)
            return
        self.last_index = index
        np.maximum(self.max_abs_error, np.abs(est.e), out=self.max_abs_error)
        self.pub_estimate.publish(estimate_msg(est, msg.header.stamp, msg.header.frame_id))
        self.estimates_out += 1

    def on_set_parameters(self, params) -> SetParametersResult:
        """Validate a run-time gain change with the core's rules; apply it next sample."""
        changes = {}
        for p in params:
            if not p.name.startswith(_LIVE_PREFIXES):
                continue
            value = p.value
            if hasattr(value, 'tolist'):
                value = value.tolist()
            changes[p.name] = list(value) if isinstance(value, (list, tuple)) else value
        if not changes:
            return SetParametersResult(successful=True)
        try:
            scenario = self.scenario.with_parameters(**changes)
        except ConfigError as exc:
            self.get_logger().warn(f'rejected parameter change: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        self.scenario = scenario
        self.core.set_config(scenario.identifier)
        self.get_logger().info(f'gains changed ({", ".join(sorted(changes))}); in force from '
                               f'the next sample')
        return SetParametersResult(successful=True)

    def publish_diagnostics(self):
        """``/diagnostics``: counters and the state of the identifier."""
        rejected = sum(self.rejected.values())
        if rejected:
            level, message = DiagnosticStatus.WARN, f'{rejected} samples rejected'
        elif self.samples_in == 0:
            level, message = DiagnosticStatus.OK, 'waiting for samples'
        else:
            level, message = DiagnosticStatus.OK, 'identifying'
        values = [
            ('samples_in', self.samples_in), ('estimates_out', self.estimates_out),
            ('rejected', rejected), ('gaps', self.gaps),
            ('last_index', -1 if self.last_index is None else self.last_index),
            ('gains_revision', self.core.gains_revision),
            ('integrator_restarts', self.core.integrator_restarts),
        ]
        values += [(f'rejected_{k}', v) for k, v in sorted(self.rejected.items())]
        values += [(f'max_abs_error_x{i + 1}', f'{v:.6g}')
                   for i, v in enumerate(self.max_abs_error)]
        if self.last_problem:
            values.append(('last_rejection', self.last_problem))
        status = DiagnosticStatus(
            level=level, name=f'{self.get_name()}: identifier', message=message,
            hardware_id=self.scenario.name,
            values=[KeyValue(key=k, value=str(v)) for k, v in values])
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(arr)


def main(args=None):
    """Run the identifier until SIGINT."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = IdentifierNode()
        rclpy.spin(node)
    except ConfigError as exc:
        print(f'identifier: invalid scenario: {exc}', file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            if node.context.ok():
                node.publish_diagnostics()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
