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

The rules are the ROS-free protocols of :mod:`ebf_identifier.protocols` -- the window is an
:class:`~ebf_identifier.protocols.AckWindow` (only acknowledgements of samples this node sent
count: a rogue estimate is ignored and counted), the wait a
:class:`~ebf_identifier.protocols.StartGate`, the stall handling a
:class:`~ebf_identifier.protocols.StallWatch` -- told the time by one clock, the steady
clock its timers run on. SIGINT, SIGTERM or SIGHUP mid-run: exit 128 + the signal (130 for
SIGINT); after the end of the program, the run's own code.
"""

import functools
import sys

from ebf_identifier_msgs.msg import IdentifierEstimate
from ebf_identifier_msgs.msg import PlantDescription
from ebf_identifier_msgs.msg import PlantSample
from ebf_identifier_msgs.msg import RunStatus
from ebf_identifier_msgs.msg import SampleRejection
from rclpy.clock import Clock
from rclpy.clock import ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rcl_interfaces.msg import ParameterDescriptor

from ebf_identifier.io import topics
from ebf_identifier.io.cdr import read_index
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
from ebf_identifier.nodes.drain import subscribe
from ebf_identifier.nodes.identifier import RESUME_TOPIC
from ebf_identifier.nodes.params import declare_node_parameter
from ebf_identifier.nodes.params import declare_scenario
from ebf_identifier.protocols import AckWindow
from ebf_identifier.protocols import StallWatch
from ebf_identifier.protocols import StartGate
from ebf_identifier.protocols import TIMEOUT
from ebf_identifier.protocols import WAIT

MODES = ('realtime', 'fast')
#: s of each 0.05 s wait tick spent computing samples ahead, and samples computed at a time
AHEAD_BUDGET = 0.04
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
        self.flow = AckWindow(self.window)
        self.gate = StartGate({f'on {topics.SAMPLE}': self.wait_samples,
                               f'on {topics.ESTIMATE}': self.wait_estimates},
                              settle=self.settle_time, timeout=self.wait_timeout)
        self.watch = StallWatch(stall_timeout=self.stall_timeout,
                                trickle_period=self.trickle_period if fast else None,
                                ack_timeout=self.ack_timeout if fast else None)
        self.published = 0
        self.trickled = 0
        #: samples acknowledged by the identifier's rejection, not by an estimate
        self.rejected = 0
        self.resume_published = 0
        self.exit_code = None
        self.failure = ''
        self._last_estimate = None
        self._next = None            # next sample to publish
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)   # the node's one clock
        self._t_start = None
        self._tick = None
        self._estimates = None
        if fast:
            self._subscribe_estimates()
            # a rejected sample's acknowledgement (one message per rejected sample)
            self.create_subscription(SampleRejection, topics.relative(topics.REJECTED),
                                     self.on_rejection, qos.STREAM)
        self._status(RunStatus.STARTING, 'waiting for subscribers')
        self._wait_timer = self.create_timer(0.05, self.on_wait, clock=self._steady)
        self.get_logger().info(
            f'scenario {self.scenario.name}: {self.sim.samples_total} samples at dt = '
            f'{self.scenario.dt} s, mode {self.mode}')

    # ------------------------------------------------------------------ helpers
    def _now(self) -> float:
        """The steady clock, s (timers, protocols and pacing all use it)."""
        return self._steady.now().nanoseconds * 1e-9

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
        if self._tick is not None:
            self._tick.cancel()
        self._status(state, message)
        (self.get_logger().info if code == 0 else self.get_logger().error)(message)
        self.exit_code = code

    def _publish_next(self) -> bool:
        """Publish the pending sample and compute the one after; False at the end."""
        last = self._next.index >= self.sim.samples_total - 1
        measured = self.sensors.measure(self._next, self.sim.plant.x_ref, self.sim.plant.u_ref,
                                        self._sensor_rng, keep=self._next.index == 0 or last)
        if measured is None:
            self.dropped += 1                  # a dropped sample (sensors.drop_rate)
        else:
            # its CDR bytes, written from the arrays (no Python message; raw publishing)
            self.pub_sample.publish(sample_cdr(measured, self.scenario.name, self.run_id))
            self.flow.sent(self._next.index)
            self.published += 1
        if last:
            self._next = None
            return False
        try:
            self._next = self.samples.take()
        except PlantLeftEnvelope as exc:
            self._next = None
            self._finish(1, RunStatus.FAILED, f'plant stopped: {exc}')
            return False
        return True

    def _compute_ahead(self):
        """While waiting: compute samples ahead for most of a wait tick (the plant's
        integration was about half of this node's work per sample in fast mode)."""
        until = self._now() + AHEAD_BUDGET
        while not self.samples.exhausted and self._now() < until:
            if not self.samples.fill(AHEAD_CHUNK):
                break

    # ------------------------------------------------------------------ callbacks
    def on_wait(self):
        """Wait for the subscribers, then start the pacing."""
        # samples: readers matched to this publisher, not merely discovered ones -- a reliable
        # reader matched before the first sample loses none of them
        state = self.gate.update(self._now(), {
            f'on {topics.SAMPLE}': self.pub_sample.get_subscription_count(),
            f'on {topics.ESTIMATE}': self.count_subscribers(topics.relative(topics.ESTIMATE))})
        if state == WAIT:
            self._compute_ahead()
            return
        self._wait_timer.cancel()
        if state == TIMEOUT:
            self._finish(1, RunStatus.FAILED,
                         f'no subscribers after {self.wait_timeout} s: {self.gate.reason}')
            return
        try:
            self._next = self.samples.take()
        except PlantLeftEnvelope as exc:
            self._finish(1, RunStatus.FAILED, f'plant stopped: {exc}')
            return
        self._status(RunStatus.RUNNING)
        self.get_logger().info(f'subscribers there: running ({len(self.samples) + 1} samples '
                               'computed while waiting)')
        self._t_start = self._now()
        self.watch.start(self._t_start)
        if self.mode == 'realtime':
            # the last estimate, for a restarting identifier (subscribed only now, so as not
            # to count as one of the estimate subscribers waited for)
            self._subscribe_estimates()
            self._tick = self.create_timer(self.scenario.dt, self.on_tick, clock=self._steady)
            self._watchdog = self.create_timer(0.05, self.on_watchdog, clock=self._steady)
            self.on_tick()
        else:
            self._tick = self.create_timer(0.05, self.on_watchdog, clock=self._steady)
            self._pump()

    def on_tick(self):
        """Realtime: publish every sample whose scheduled time has come."""
        elapsed = self._now() - self._t_start
        while self._next is not None and self._next.index * self.scenario.dt <= elapsed + 1e-6:
            if not self._publish_next():
                break
        if self._next is None and self.exit_code is None:
            self._finish(0, RunStatus.FINISHED,
                         f'program finished: {self.published} samples published')

    def _pump(self):
        """Fast: publish while fewer than ``window`` samples are unacknowledged."""
        while self._next is not None and self.flow.can_send(self._next.index):
            if not self._publish_next():
                break
        if self._next is None and self.exit_code is None and self.flow.all_acked:
            self._finish(0, RunStatus.FINISHED,
                         f'program finished: {self.published} samples published and '
                         f'acknowledged' + (f' ({self.rejected} by their rejection)'
                                            if self.rejected else ''))

    def _subscribe_estimates(self):
        """The estimates, raw: of each only its index is read (:func:`on_estimate`)."""
        # one wakeup takes every estimate already received (one wait-set rebuild of the
        # executor for a burst, as the identifier's sample reader)
        self._estimates = subscribe(self, IdentifierEstimate, topics.relative(topics.ESTIMATE),
                                    self.on_estimate, qos.STREAM, qos.STREAM_DEPTH, raw=True)

    def on_estimate(self, data: bytes):
        """An estimate (its serialized bytes) acknowledges its sample (fast mode) and is
        kept for a restart. Only its index is read: the node needs no more of it, and
        converting ~15 arrays into a message cost more than the rest of its work."""
        index = read_index(data)
        if index is None:
            self.get_logger().warning(f'ignored an estimate of {len(data)} bytes that does not '
                                      'decode', throttle_duration_sec=1.0)
            return
        if self._acknowledged(index, 'an estimate'):
            self._last_estimate = data
            self._pump_on()

    def on_rejection(self, msg: SampleRejection):
        """Fast mode: a sample of this run the identifier rejected is acknowledged by that,
        as by an estimate; a stretch of them then neither fills the window nor ends the run
        after ``ack_timeout``. (The run still lacks their estimates: the orchestrator's
        completeness check names the first one missing.)"""
        if msg.run_id != self.run_id:
            return                        # of another run: another plant's
        if self._acknowledged(msg.index, 'a rejection'):
            self.rejected += 1
            self.get_logger().warning(
                f'sample {msg.index} rejected by the identifier ({msg.reason}): {msg.message}'
                f' ({self.rejected} rejected in all)', throttle_duration_sec=1.0)
            self._pump_on()

    def _acknowledged(self, index: int, what: str) -> bool:
        """Sample ``index`` acknowledged (by ``what``): the window moves, a stall ends (the
        caller then pumps); False for an acknowledgement that does not count (not sent, or
        already acknowledged)."""
        rogue = self.flow.rogue
        if not self.flow.ack(index):
            if self.flow.rogue > rogue:
                self.get_logger().warning(
                    f'ignored {what} of sample {index}, which this node did not send '
                    f'(last sent {self.flow.last_sent}; {self.flow.rogue} such in all)',
                    throttle_duration_sec=1.0)
            return False
        if self.watch.ack(self._now()):
            self.get_logger().info(f'acknowledgements again (sample {index}); '
                                   f'{self.trickled} samples trickled out meanwhile')
        return True

    def _pump_on(self):
        """Fast mode, running: publish what the window now lets out."""
        if self.mode == 'fast' and self._t_start is not None and self.exit_code is None:
            self._pump()

    def on_watchdog(self):
        """No estimate for a while: publish the last one for a restart; fast: trickle, fail."""
        if self.exit_code is not None or (self.mode != 'fast' and self._next is None):
            return
        now = self._now()
        act = self.watch.poll(now)
        if act.resume:
            if self._last_estimate is not None:
                self.pub_resume.publish(self._last_estimate)
                self.resume_published += 1
            self.get_logger().warn(
                f'no estimate for {self.watch.quiet(now):.2f} s (last acknowledged sample '
                f'{self.flow.acked}); last estimate published on {RESUME_TOPIC} for a restart'
                + ('; letting samples trickle out' if self.mode == 'fast' else ''))
        if act.fail:
            self._finish(1, RunStatus.FAILED,
                         f'no estimate for {self.ack_timeout} s (last acknowledged sample '
                         f'{self.flow.acked}, published {self.published})')
        elif act.trickle and self._next is not None:
            self.trickled += 1
            self._publish_next()
        elif self._next is None and self.flow.all_acked:
            self._pump()

    # ------------------------------------------------------------------ process
    def run(self, spin) -> int:
        """Spin until the program has ended; let the last messages out; the exit code."""
        while self.exit_code is None:
            spin(0.05)
        if self.exit_code:
            print(f'plant_simulator: {self.failure}', file=sys.stderr)
        # let the latched status and the last samples reach the subscribers
        deadline = self._now() + FLUSH_TIMEOUT
        for pub in (self.pub_status, self.pub_sample):
            pub.wait_for_all_acked(Duration(seconds=max(0.0, deadline - self._now())))
        return self.exit_code

    def stopped_code(self, signum: int) -> int:
        """Exit code after a stop signal: 128 + signum while running, else the run's own."""
        return 128 + signum if self.exit_code is None else self.exit_code


def main(args=None):
    """Run the plant simulator until its program ends; exit 0, 1 on failure, 2 bad config."""
    return lifecycle.main(PlantSimulator, args, prog='plant_simulator')


if __name__ == '__main__':
    sys.exit(main())
