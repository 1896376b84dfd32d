"""plant_simulator: integrates the scenario's plant and publishes one PlantSample per step.

Usage::

    ros2 run ebf_identifier plant_simulator --ros-args --params-file config/ebf_sinusoid.yaml \\
        -p mode:=fast

Publishes ``/ebf/plant/sample`` (PlantSample, one per dt), ``/ebf/plant/description``
(PlantDescription, latched) and ``/ebf/plant/status`` (RunStatus, latched: RUNNING, then
FINISHED at the end of the program or FAILED with the reason). Exits 0 when the program
has ended, 1 when it failed.

Pacing (parameter ``mode``):

- ``realtime``: sample k is published at ``t_start + k dt`` of the steady clock. The
  schedule is computed, never accumulated, so there is no drift; a late timer callback
  publishes every sample that is due, so none is skipped.
- ``fast``: as fast as the graph goes, with flow control: at most ``window`` samples are
  published ahead of the last estimate received on ``/ebf/identifier/estimate`` (the
  identifier's acknowledgement). With the reliable depth-1000 stream QoS and ``window`` well
  below 1000, no subscriber that keeps up with the identifier loses a sample.

Before the first sample it waits until ``wait_for_sample_subscribers`` subscriptions to the
sample topic and ``wait_for_estimate_subscribers`` to the estimate topic exist (the
orchestrator sets them: identifier, monitor, recorder), then ``settle_time`` more seconds for
DDS matching, or fails after ``wait_timeout``.
"""

import sys
import time

from ebf_identifier_msgs.msg import IdentifierEstimate
from ebf_identifier_msgs.msg import PlantDescription
from ebf_identifier_msgs.msg import PlantSample
from ebf_identifier_msgs.msg import RunStatus
import rclpy
from rclpy.clock import Clock
from rclpy.clock import ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rcl_interfaces.msg import ParameterDescriptor

from ebf_identifier import topics
from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.simulate import PlantLeftEnvelope
from ebf_identifier.core.simulate import PlantSimulation
from ebf_identifier.nodes import qos
from ebf_identifier.nodes.conversions import description_msg
from ebf_identifier.nodes.conversions import sample_msg
from ebf_identifier.nodes.conversions import status_msg
from ebf_identifier.nodes.params import declare_scenario

MODES = ('realtime', 'fast')


class PlantSimulator(Node):
    """The plant of a scenario on the graph (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('plant_simulator', **kwargs)
        self.scenario = declare_scenario(self)
        d = ParameterDescriptor
        self.mode = self.declare_parameter('mode', 'realtime', d(
            description="'realtime' (one sample per dt of wall-clock time) or 'fast' (as "
                        'fast as possible, flow-controlled by the estimates)',
            read_only=True)).value
        if self.mode not in MODES:
            raise ConfigError(f'mode: expected one of {list(MODES)}, got {self.mode!r}')
        self.window = self.declare_parameter('window', 8, d(
            description='fast mode: samples published ahead of the last estimate',
            read_only=True)).value
        if not 1 <= self.window <= qos.STREAM_DEPTH // 4:
            raise ConfigError(f'window: expected 1..{qos.STREAM_DEPTH // 4}, got {self.window}')
        self.wait_samples = self.declare_parameter('wait_for_sample_subscribers', 1, d(
            description='subscriptions to the sample topic to wait for before starting',
            read_only=True)).value
        self.wait_estimates = self.declare_parameter('wait_for_estimate_subscribers', 0, d(
            description='subscriptions to the estimate topic to wait for (this node counts '
                        'in fast mode)', read_only=True)).value
        self.settle_time = self.declare_parameter('settle_time', 0.5, d(
            description='s to wait after the subscribers appeared (DDS endpoint matching)',
            read_only=True)).value
        self.wait_timeout = self.declare_parameter('wait_timeout', 30.0, d(
            description='s to wait for subscribers before failing', read_only=True)).value
        self.ack_timeout = self.declare_parameter('ack_timeout', 10.0, d(
            description='fast mode: s without an estimate before the run fails',
            read_only=True)).value

        self.sim = PlantSimulation(self.scenario)
        self.pub_sample = self.create_publisher(PlantSample, topics.SAMPLE, qos.STREAM)
        self.pub_desc = self.create_publisher(PlantDescription, topics.DESCRIPTION, qos.LATCHED)
        self.pub_status = self.create_publisher(RunStatus, topics.STATUS, qos.LATCHED)
        self.pub_desc.publish(description_msg(self.scenario, self.sim.plant))
        self.published = 0
        self.acked = -1
        self.exit_code = None
        self._next = None            # next sample to publish
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._t_start = None
        self._wait_since = time.monotonic()
        self._ready_since = None
        self._last_ack_time = None
        if self.mode == 'fast':
            self.create_subscription(IdentifierEstimate, topics.ESTIMATE, self.on_estimate,
                                     qos.STREAM)
        self._status(RunStatus.STARTING, 'waiting for subscribers')
        self._wait_timer = self.create_timer(0.05, self.on_wait, clock=self._steady)
        self._tick = None
        self.get_logger().info(
            f'scenario {self.scenario.name}: {self.sim.samples_total} samples at dt = '
            f'{self.scenario.dt} s, mode {self.mode}')

    # ------------------------------------------------------------------ helpers
    def _status(self, state, message=''):
        t = 0.0 if self._next is None else self._next.t
        self.pub_status.publish(status_msg(
            node=self.get_fully_qualified_name(), state=state, samples=self.published,
            samples_total=self.sim.samples_total, t=t, frame_id=self.scenario.name,
            message=message))

    def _finish(self, code, state, message):
        if self.exit_code is not None:
            return
        self._status(state, message)
        (self.get_logger().info if code == 0 else self.get_logger().error)(message)
        self.exit_code = code

    def _publish_next(self) -> bool:
        """Publish the pending sample and compute the one after; False at the end."""
        self.pub_sample.publish(sample_msg(self._next, self.scenario.name))
        self.published += 1
        if self.sim.finished:
            self._next = None
            return False
        try:
            self._next = self.sim.advance()
        except PlantLeftEnvelope as exc:
            self._next = None
            self._finish(1, RunStatus.FAILED, f'plant stopped: {exc}')
            return False
        return True

    # ------------------------------------------------------------------ callbacks
    def on_wait(self):
        """Wait for the subscribers, then start the pacing."""
        subs_s = self.count_subscribers(topics.SAMPLE)
        subs_e = self.count_subscribers(topics.ESTIMATE)
        now = time.monotonic()
        if subs_s < self.wait_samples or subs_e < self.wait_estimates:
            self._ready_since = None
            if now - self._wait_since > self.wait_timeout:
                self._wait_timer.cancel()
                self._finish(1, RunStatus.FAILED,
                             f'no subscribers after {self.wait_timeout} s: {subs_s}/'
                             f'{self.wait_samples} on {topics.SAMPLE}, {subs_e}/'
                             f'{self.wait_estimates} on {topics.ESTIMATE}')
            return
        if self._ready_since is None:
            self._ready_since = now
        if now - self._ready_since < self.settle_time:
            return
        self._wait_timer.cancel()
        try:
            self._next = self.sim.current()
        except PlantLeftEnvelope as exc:
            self._finish(1, RunStatus.FAILED, f'plant stopped: {exc}')
            return
        self._status(RunStatus.RUNNING)
        self._t_start = self._steady.now().nanoseconds
        self._last_ack_time = now
        if self.mode == 'realtime':
            self._tick = self.create_timer(self.scenario.dt, self.on_tick, clock=self._steady)
            self.on_tick()
        else:
            self._tick = self.create_timer(0.1, self.on_fast_watchdog, clock=self._steady)
            self._pump()

    def on_tick(self):
        """Realtime: publish every sample whose scheduled time has come."""
        elapsed = (self._steady.now().nanoseconds - self._t_start) * 1e-9
        while self._next is not None and self._next.index * self.scenario.dt <= elapsed + 1e-6:
            if not self._publish_next():
                break
        if self._next is None and self.exit_code is None:
            self._tick.cancel()
            self._finish(0, RunStatus.FINISHED,
                         f'program finished: {self.published} samples published')

    def _pump(self):
        """Fast: publish while fewer than ``window`` samples are unacknowledged."""
        while self._next is not None and self._next.index - self.acked <= self.window:
            if not self._publish_next():
                break
        if self._next is None and self.exit_code is None and self.acked >= self.published - 1:
            self._tick.cancel()
            self._finish(0, RunStatus.FINISHED,
                         f'program finished: {self.published} samples published and '
                         f'acknowledged')

    def on_estimate(self, msg):
        """An estimate acknowledges its sample (fast mode)."""
        if msg.index > self.acked:
            self.acked = msg.index
            self._last_ack_time = time.monotonic()
        if self._t_start is not None and self.exit_code is None:
            self._pump()

    def on_fast_watchdog(self):
        """Fast: fail when the identifier stops answering."""
        if self.exit_code is None and time.monotonic() - self._last_ack_time > self.ack_timeout:
            self._tick.cancel()
            self._finish(1, RunStatus.FAILED,
                         f'no estimate for {self.ack_timeout} s (last acknowledged sample '
                         f'{self.acked}, published {self.published})')


def main(args=None):
    """Run the plant simulator until its program ends; exit 0, or 1 on failure."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = PlantSimulator()
        while rclpy.ok() and node.exit_code is None:
            rclpy.spin_once(node, timeout_sec=0.1)
        code = node.exit_code or 0
        # let the latched status and the last samples reach the subscribers
        deadline = time.monotonic() + 2.0
        for pub in (node.pub_status, node.pub_sample):
            pub.wait_for_all_acked(rclpy.duration.Duration(
                seconds=max(0.0, deadline - time.monotonic())))
    except ConfigError as exc:
        print(f'plant_simulator: invalid scenario: {exc}', file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130 if node is None or node.exit_code is None else node.exit_code
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
