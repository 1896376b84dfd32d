"""plant_simulator: integrates the scenario's plant and publishes one PlantSample per step.

Usage::

    ros2 run ebf_identifier plant_simulator --ros-args --params-file config/ebf_sinusoid.yaml \\
        -p mode:=fast

Publishes ``/ebf/plant/sample`` (PlantSample, one per dt), ``/ebf/plant/description``
(PlantDescription, latched) and ``/ebf/plant/status`` (RunStatus, latched: RUNNING, then
FINISHED at the end of the program or FAILED with the reason). Exits 0 when the program
has ended, 1 when it failed.

Pacing (parameter ``mode``):

- ``realtime``: sample k is published at ``t_start + k dt_ns`` of the steady clock, in
  integer ns (the sample's own stamp). The schedule is computed, never accumulated, so
  there is no drift; a late wakeup publishes every sample that is due, so none is skipped.
- ``fast``: as fast as the graph goes, with flow control: at most ``window`` samples are
  published ahead of the last sample acknowledged: by its estimate on
  ``/ebf/identifier/estimate``, or, for a sample the identifier rejected, by its
  ``SampleRejection`` on ``/ebf/identifier/rejected`` (of this run's id only). With the
  reliable depth-1000 stream QoS and ``window`` well below 1000, no subscriber that keeps
  up with the identifier loses a sample, and a stretch of rejected samples (a sensor fault,
  an envelope the plant leaves) runs through at the graph's pace.

Identifier restarts (docs/failure.md). The simulator keeps the last estimate it received
(it subscribes to the estimates in both modes; in realtime mode from the first sample on).
When none has come for ``stall_timeout`` s it publishes that estimate once on
:data:`~ebf_identifier.nodes.identifier.RESUME_TOPIC` (transient-local depth 1), so that an
identifier started again mid-run resumes from it. In fast mode a stall would otherwise be a
deadlock -- the window is full and only new estimates open it -- so while stalled it lets one
sample past the window every ``trickle_period`` s: a restarted identifier gets new samples,
acknowledges them, and the window opens again. The samples that went to the dead
identifier are missed; the restarted one counts them. Only after ``ack_timeout`` s without
any estimate does the run fail.

Every start draws a new run id (``PlantDescription.run_id``, set in every sample), so an
identifier that outlives this node identifies a restarted plant as a new run.

The plant leaving its validity envelope (or becoming non-finite) stops the run before
that sample is published: status FAILED with the reason, exit code 1.

Cost per sample (docs/graph_performance.md): while it waits for its subscribers the node
integrates the plant ahead (:class:`~ebf_identifier.core.simulate.SampleQueue`, the same
samples; the sensor model still runs as each is published); samples go out as CDR bytes
written from their arrays (:func:`~ebf_identifier.ros.conversions.sample_cdr`); estimates come
in raw, and only their index is read (:func:`~ebf_identifier.io.cdr.read_index`).

Before the first sample it waits until ``wait_for_sample_subscribers`` subscriptions are
matched to its sample publisher and ``wait_for_estimate_subscribers`` subscriptions to the
estimate topic exist (the orchestrator sets them: identifier, monitor, recorder), then
``settle_time`` more seconds for DDS matching, or fails after ``wait_timeout``.

The rules are the ROS-free flow-controlled sender,
:class:`~ebf_identifier.protocols.sender.FlowSender` -- the window an
:class:`~ebf_identifier.protocols.AckWindow` (only acknowledgements of samples this node sent
count: a rogue estimate is ignored and counted), the wait a
:class:`~ebf_identifier.protocols.StartGate`, the stall handling a
:class:`~ebf_identifier.protocols.StallWatch` -- told the time by one clock, the steady
clock, in integer ns; the replayer sends through the same one. Its rclpy side
(:class:`~ebf_identifier.nodes.sender.SenderLink`) runs the waits of :meth:`PlantSimulator.run`:
for the subscribers, before each sample, and for the last acknowledgements. SIGINT, SIGTERM
or SIGHUP mid-run: exit 128 + the signal (130 for SIGINT); after the end of the program, the
run's own code.
"""

import functools
import sys

from ebf_identifier_msgs.msg import IdentifierEstimate
from ebf_identifier_msgs.msg import PlantDescription
from ebf_identifier_msgs.msg import PlantSample
from ebf_identifier_msgs.msg import RunStatus
from rclpy.duration import Duration
from rclpy.node import Node
from rcl_interfaces.msg import ParameterDescriptor

from ebf_identifier.core.clock import ns
from ebf_identifier.io import topics
from ebf_identifier.ros.conversions import check_sample_bounds
from ebf_identifier.ros.conversions import description_msg
from ebf_identifier.ros.conversions import new_run_id
from ebf_identifier.ros.conversions import sample_cdr
from ebf_identifier.ros.conversions import status_msg
from ebf_identifier.core.simulate import PlantLeftEnvelope
from ebf_identifier.core.simulate import PlantSimulation
from ebf_identifier.core.simulate import SampleQueue
from ebf_identifier.nodes import lifecycle
from ebf_identifier.nodes import qos
from ebf_identifier.nodes.identifier import RESUME_TOPIC
from ebf_identifier.nodes.params import declare_node_parameter
from ebf_identifier.nodes.params import declare_scenario
from ebf_identifier.nodes.sender import SenderLink
from ebf_identifier.protocols import TIMEOUT
from ebf_identifier.protocols.sender import FlowSender

MODES = ('realtime', 'fast')
#: ns of each look at the start gate spent computing samples ahead, and samples computed at
#: a time
AHEAD_BUDGET_NS = 40_000_000
AHEAD_CHUNK = 16
#: s the end of a run waits for the subscribers to acknowledge the last samples and status
FLUSH_TIMEOUT = 2.0


class PlantSimulator(Node):
    """The plant of a scenario on the graph (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('plant_simulator', **kwargs)
        self.scenario = declare_scenario(self)
        d = ParameterDescriptor
        p = functools.partial(declare_node_parameter, self)
        self.mode = p('mode', 'realtime', d(
            description="'realtime' (one sample per dt of wall-clock time) or 'fast' (as "
                        'fast as possible, flow-controlled by the estimates)',
            read_only=True), choices=MODES)
        self.window = p('window', 8, d(
            description='fast mode: samples published ahead of the last estimate',
            read_only=True), low=1, high=qos.STREAM_DEPTH // 4)
        self.wait_samples = p('wait_for_sample_subscribers', 1, d(
            description='subscriptions to the sample topic to wait for before starting',
            read_only=True), low=0)
        self.wait_estimates = p('wait_for_estimate_subscribers', 0, d(
            description='subscriptions to the estimate topic to wait for (this node counts '
                        'in fast mode)', read_only=True), low=0)
        self.settle_time = p('settle_time', 0.5, d(
            description='s to wait after the subscribers appeared (DDS endpoint matching)',
            read_only=True), low=0.0)
        self.wait_timeout = p('wait_timeout', 30.0, d(
            description='s to wait for subscribers before failing', read_only=True), low=0.0)
        self.ack_timeout = p('ack_timeout', 10.0, d(
            description='fast mode: s without an estimate before the run fails',
            read_only=True), low=0.0)
        self.stall_timeout = p('stall_timeout', 0.5, d(
            description='s without an estimate after which the last one is published for a '
                        'restarting identifier (and, fast mode, samples trickle out)',
            read_only=True), low=0.01)
        self.trickle_period = p('trickle_period', 0.1, d(
            description='fast mode, while no estimate comes: s between samples let past '
                        'the window', read_only=True), low=0.01)

        self.sim = PlantSimulation(self.scenario)
        #: the samples, computed ahead while the node waits for its subscribers
        self.samples = SampleQueue(self.sim)
        check_sample_bounds(self.sim.plant.n, self.sim.plant.m, self.scenario.name,
                            f'scenario {self.scenario.name}')
        # realistic sensors (scenario sensors.*): the published copy only, seeded
        self.sensors = self.scenario.make_sensors()
        self._sensor_rng = self.sensors.generator()
        self.dropped = 0
        # relative names: a namespace (a fleet member's) applies to them (ebf_identifier.io.topics)
        rel = topics.relative
        self.pub_sample = self.create_publisher(PlantSample, rel(topics.SAMPLE), qos.STREAM)
        self.pub_desc = self.create_publisher(PlantDescription, rel(topics.DESCRIPTION),
                                              qos.LATCHED)
        self.pub_status = self.create_publisher(RunStatus, rel(topics.STATUS), qos.LATCHED)
        self.pub_resume = self.create_publisher(IdentifierEstimate, rel(RESUME_TOPIC),
                                                qos.LATCHED)
        #: this start's run id, in the description and every sample (a restart is a new run)
        self.run_id = new_run_id()
        self.pub_desc.publish(description_msg(self.scenario, self.sim.plant, self.run_id))
        fast = self.mode == 'fast'
        self.sender = FlowSender(
            fast=fast, window=self.window,
            required={f'on {topics.SAMPLE}': self.wait_samples,
                      f'on {topics.ESTIMATE}': self.wait_estimates},
            settle_ns=ns(self.settle_time), wait_timeout_ns=ns(self.wait_timeout),
            stall_timeout_ns=ns(self.stall_timeout),
            trickle_period_ns=ns(self.trickle_period) if fast else None,
            ack_timeout_ns=ns(self.ack_timeout) if fast else None)
        self.link = SenderLink(self, self.sender, estimate_topic=rel(topics.ESTIMATE),
                               rejection_topic=rel(topics.REJECTED), run_id=lambda: self.run_id,
                               on_resume=self.pub_resume.publish)
        self.published = 0
        self.exit_code = None
        self.failure = ''
        self._next = None            # next sample to publish
        if fast:
            # the estimates pace the plant: subscribed from the start (this node counts among
            # the estimate subscribers waited for), and a rejected sample's acknowledgement
            self.link.listen(rejections=True)
        self._status(RunStatus.STARTING, 'waiting for subscribers')
        self.get_logger().info(
            f'scenario {self.scenario.name}: {self.sim.samples_total} samples at dt = '
            f'{self.scenario.dt} s ({self.scenario.dt_ns} ns), mode {self.mode}')

    # ------------------------------------------------------------------ helpers
    @property
    def trickled(self) -> int:
        """Samples let past the full window while no estimate came."""
        return self.sender.trickled

    @property
    def rejected(self) -> int:
        """Samples acknowledged by the identifier's rejection, not by an estimate."""
        return self.link.rejected

    def _status(self, state, message=''):
        t_ns = 0 if self._next is None else self._next.t_ns
        self.pub_status.publish(status_msg(
            node=self.get_fully_qualified_name(), state=state, samples=self.published,
            samples_total=self.sim.samples_total, t_ns=t_ns, frame_id=self.scenario.name,
            message=message))

    def _finish(self, code, state, message):
        if self.exit_code is not None:
            return
        self.failure = message if code else ''
        self._status(state, message)
        (self.get_logger().info if code == 0 else self.get_logger().error)(message)
        self.exit_code = code

    def _take(self) -> bool:
        """The next sample into ``_next``; False (and the run failed) if the plant left its
        envelope."""
        try:
            self._next = self.samples.take()
        except PlantLeftEnvelope as exc:
            self._next = None
            self._finish(1, RunStatus.FAILED, f'plant stopped: {exc}')
            return False
        return True

    def _publish_next(self) -> None:
        """Publish the pending sample (its sensor model applied; a dropped one is counted)."""
        last = self._next.index >= self.sim.samples_total - 1
        measured = self.sensors.measure(self._next, self.sim.plant.x_ref, self.sim.plant.u_ref,
                                        self._sensor_rng, keep=self._next.index == 0 or last)
        if measured is None:
            self.dropped += 1                  # a dropped sample (sensors.drop_rate)
            return
        # its CDR bytes, written from the arrays (no Python message; raw publishing)
        self.pub_sample.publish(sample_cdr(measured, self.scenario.name, self.run_id))
        self.sender.sent(self._next.index)
        self.published += 1

    def _compute_ahead(self):
        """While waiting: compute samples ahead for most of the wait (the plant's integration
        was about half of this node's work per sample in fast mode)."""
        until = self.link.now_ns() + AHEAD_BUDGET_NS
        while not self.samples.exhausted and self.link.now_ns() < until:
            if not self.samples.fill(AHEAD_CHUNK):
                break

    def _counts(self) -> dict:
        """The start gate's counts: readers matched to the sample publisher (not merely
        discovered ones: a reliable reader matched before the first sample loses none of
        them) and subscriptions to the estimate topic."""
        return {f'on {topics.SAMPLE}': self.pub_sample.get_subscription_count(),
                f'on {topics.ESTIMATE}': self.count_subscribers(topics.relative(topics.ESTIMATE))}

    # ------------------------------------------------------------------ process
    def run(self, spin) -> int:
        """Wait for the subscribers, publish the program's samples as the sender paces them,
        let the last messages out; the exit code."""
        self._send(spin)
        if self.exit_code:
            print(f'plant_simulator: {self.failure}', file=sys.stderr)
        # let the latched status and the last samples reach the subscribers
        deadline = self.link.now_ns() + ns(FLUSH_TIMEOUT)
        for pub in (self.pub_status, self.pub_sample):
            left = max(0, deadline - self.link.now_ns())
            pub.wait_for_all_acked(Duration(nanoseconds=left))
        return self.exit_code

    def _send(self, spin) -> None:
        """The run: the start gate, every sample when the sender lets it go, the end."""
        if self.link.wait_for_start(spin, self._counts, idle=self._compute_ahead) == TIMEOUT:
            self._finish(1, RunStatus.FAILED, f'no subscribers after {self.wait_timeout} s: '
                                              f'{self.sender.gate.reason}')
            return
        if not self._take():
            return
        self._status(RunStatus.RUNNING)
        self.get_logger().info(f'subscribers there: running ({len(self.samples) + 1} samples '
                               'computed while waiting)')
        if self.mode == 'realtime':
            # the last estimate, for a restarting identifier (subscribed only now, so as not
            # to count as one of the estimate subscribers waited for)
            self.link.listen(rejections=False)
        # the schedule's origin now, as the first sample goes (not at the gate's GO: the
        # first sample would be late against it by the start-up above, and every other one
        # early against the first)
        self.sender.start(self.link.now_ns())
        # sample k at t_start + k dt_ns (realtime), or when the window lets it go (fast)
        while self.link.wait_to_send(spin, self._next.index, self._next.t_ns):
            self._publish_next()
            if self._next.index >= self.sim.samples_total - 1:
                self._next = None
                break
            if not self._take():
                return
        if self._next is None and self.link.wait_for_end(spin):
            rejected = self.link.rejected
            self._finish(0, RunStatus.FINISHED, f'program finished: {self.published} samples '
                         'published' + (' and acknowledged' if self.mode == 'fast' else '')
                         + (f' ({rejected} by their rejection)' if rejected else ''))
            return
        self._finish(1, RunStatus.FAILED, f'{self.link.failure}, published {self.published}')

    def stopped_code(self, signum: int) -> int:
        """Exit code after a stop signal: 128 + signum while running, else the run's own."""
        return 128 + signum if self.exit_code is None else self.exit_code


def main(args=None):
    """Run the plant simulator until its program ends; exit 0, 1 on failure, 2 bad config."""
    return lifecycle.main(PlantSimulator, args, prog='plant_simulator')


if __name__ == '__main__':
    sys.exit(main())
