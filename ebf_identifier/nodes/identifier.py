"""identifier: the Lyapunov model-reference identifier on the graph, one estimate per sample.

Usage::

    ros2 run ebf_identifier identifier --ros-args --params-file config/ebf_sinusoid.yaml
    ros2 run ebf_identifier identifier --ros-args --params-file identifier.yaml

The file is a scenario, or for a system without one (a mapped system behind
``topic_adapter``, docs/own_system.md) the ``identifier.*`` parameters alone, as
``ebf_identifier identify --config`` takes them: n, m from C and Lambda (checked against the
plant description), G0 and H0 given, dt the plant description's.

Subscribes to ``/ebf/plant/sample``; for each sample it updates the core
:class:`~ebf_identifier.core.identifier.Identifier` once and publishes one
``IdentifierEstimate`` on ``/ebf/identifier/estimate`` (so 100 Hz at dt = 0.01 s).
``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``) at 1 Hz: samples in, estimates out,
rejected samples by reason, gaps, largest error, status, and the identifiability verdict.
The identifiability monitor's reports (:mod:`ebf_identifier.core.identifiability`) go to
``/ebf/identifier/identifiability`` (``Identifiability``) at ``identifier.monitor.rate``
(2 Hz of sample time by default): a companion topic, so that the per-sample estimate keeps
its cost and layout.

Faults (docs/failure.md):

- a bad sample (wrong length, non-finite, stamp or index not increasing, an implausible
  jump, beyond ``identifier.limits``, of another run) is rejected and changes nothing; it is
  counted by reason (``rejected_<reason>``, every reason always listed) and the status is
  WARN. Each rejected sample of the current run (its run id the description's) is also
  published on ``/ebf/identifier/rejected`` (``SampleRejection``: index, run id, reason,
  message): a flow-controlled sender counts it as the sample's acknowledgement, so that a
  stretch of rejected samples neither fills its window nor times its run out. The cheap
  checks come first, before the sample is held or converted: run id, then
  lengths, then finiteness, on its serialized bytes
  (:mod:`~ebf_identifier.nodes.sample_reader`, which also drains the reader each wakeup); so
  a flood of NaN or wrong-length samples costs microseconds a sample and never reaches the
  join buffer;
- runs (``PlantDescription.run_id``, set in every ``PlantSample``): a sample whose run id is
  not the current description's is rejected (``foreign_run``), e.g. a stale sample of an
  earlier run; a run id of 0 (unspecified) is accepted only while the description has none.
  A description with a new run id is a new run (a plant simulator started again): the core
  starts afresh from G0, H0 (parameter ``new_run: restart``) or from the last G, H
  (``new_run: continue``), and the run's length (duration / dt) bounds the indices;
- every sample received lands in exactly one counter: ``estimates_out``, ``rejected_<reason>``,
  ``dropped_join_evicted`` (evicted from the join buffer) or ``buffered``; they add up to
  ``samples_in`` (``unaccounted`` in ``/diagnostics`` says by how much they do not: 0);
- samples missing (lost, or the node was down) are counted (``samples_missed``, also in
  every estimate); a gap beyond ``identifier.limits.max_gap`` restarts the integration
  (``gap_restarts``);
- a divergence (``identifier.guard``) sends G, H back to a good state; the status is ERROR
  with the sample index (a message is published at once, at most every 0.2 s);
- what the node could not keep up with: ``lag_max_ms`` / ``lag_mean_ms`` (receive time minus
  source time of the samples in the last period) and ``samples_missed`` (samples the reader
  queue dropped show as index gaps).

Restart without loss of the estimate: the plant simulator keeps the last estimate it has
received and, when estimates stop for ``stall_timeout``, publishes it on
:data:`RESUME_TOPIC` (``IdentifierEstimate``, transient-local depth 1). A started identifier
whose first sample is not sample 0 is joining a run: it waits up to ``resume_timeout`` s
(buffering samples) for that message and resumes from it
(:meth:`~ebf_identifier.core.identifier.Identifier.resume_from`: G, H, y, x_linear, samples_missed,
gains_revision continue; samples missed in between are counted). Without it, it starts from
G0, H0 and says so. The identifier itself cannot keep this message: a transient-local
sample dies with its writer, and the point is to survive SIGKILL. The samples wait in a
:class:`~ebf_identifier.protocols.JoinBuffer`, bounded in count and bytes; every sample it
evicts is counted (``join_evicted`` in ``/diagnostics``, and as missed once it starts).

The sample period is the plant's step in integer ns (``dt_ns`` of the latched
``/ebf/plant/description``; of a description from before that field, its ``dt`` in whole ns),
which the core's configuration then holds (``IdentifierConfig.dt_ns``). If the scenario's
step (``simulation.dt``, held as ns too) is another: an error log line, ``/diagnostics``
ERROR naming both (``dt_config``, ``dt_plant``), and the plant's is used, so no false gaps
are counted.
Samples that come before an offered description wait for it in the join buffer (at most
``resume_timeout`` s). One clock, the steady clock; a stop signal ends the node, exit 0.

The gains (``identifier.C``, ``identifier.P``, ``identifier.Gamma``, ``identifier.Lambda``,
``identifier.vary``, schedule values) can be changed while it runs with a parameter set;
the change is validated by the core's rules, rejected with the reason if invalid, and
applied at the next sample boundary (visible in ``gamma_gains``, ``lambda_gains`` and
``gains_revision`` of the estimates).

Over 400 lines: one node wiring the core and the protocols to its topics, with the
joining, run and diagnostics bookkeeping that belongs to no protocol of its own.
"""

import dataclasses
import sys

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
from ebf_identifier_msgs.msg import Identifiability
from ebf_identifier_msgs.msg import IdentifierEstimate
from ebf_identifier_msgs.msg import PlantDescription
from ebf_identifier_msgs.msg import SampleRejection
import numpy as np
from rclpy.clock import Clock
from rclpy.clock import ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import SetParametersResult

from ebf_identifier.core.clock import ms
from ebf_identifier.core.clock import ns
from ebf_identifier.core.clock import sample_time_ns
from ebf_identifier.core.clock import seconds
from ebf_identifier.core.clock import steps
from ebf_identifier.io import topics
from ebf_identifier.ros.conversions import check_sample_bounds
from ebf_identifier.ros.conversions import description_dt_ns
from ebf_identifier.ros.conversions import estimate_from_msg
from ebf_identifier.ros.conversions import estimate_cdr
from ebf_identifier.ros.conversions import identifiability_msg
from ebf_identifier.core.admission import check_early
from ebf_identifier.io.cdr import SampleBytes
from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.identifier import REJECT_REASONS
from ebf_identifier.core.identifier import SampleRejected
from ebf_identifier.core.schema import is_live
from ebf_identifier.nodes import lifecycle
from ebf_identifier.nodes import qos
from ebf_identifier.nodes.params import declare_node_parameter
from ebf_identifier.nodes.params import declare_identifier
from ebf_identifier.nodes.sample_memory import bound_sample_memory
from ebf_identifier.nodes.sample_memory import is_bounded
from ebf_identifier.nodes.sample_reader import SampleReader
from ebf_identifier.protocols import GO
from ebf_identifier.protocols import JoinBuffer
from ebf_identifier.protocols import TIMEOUT

#: The last estimate of a run, latched, for a restarted identifier (held by the plant
#: simulator, which outlives the identifier).
RESUME_TOPIC = topics.RESUME
#: what main() did to bound the sample reader in memory (logged by the node), or None
_MEMORY_NOTE = None
#: Samples, and bytes of their arrays, held while a joining identifier waits to start.
_BUFFER_MAX = 1000
_BUFFER_MAX_BYTES = 1 << 20
#: s the identifier waits at its stop for readers to acknowledge its last estimates
CLOSE_FLUSH_TIMEOUT = 2.0
#: Least time between two immediate ERROR diagnostics (divergences).
_ERROR_DIAG_PERIOD = 0.2
#: ns of the samples of zeros that warm the compiled kernels up when dt is not known yet
_WARM_STEP_NS = 10_000_000
#: What a description with a new run id does to the estimate.
NEW_RUN = ('restart', 'continue')


class IdentifierNode(Node):
    """A thin adapter: PlantSample -> core update -> IdentifierEstimate."""

    def __init__(self, **kwargs):
        super().__init__('identifier', **kwargs)
        # a scenario, or an identifier.* file of a mapped system (n, m from C, Lambda)
        self.scenario = declare_identifier(self)
        d = ParameterDescriptor
        self.diag_period = declare_node_parameter(self, 'diagnostics_period', 1.0, d(
            description='s between /diagnostics messages', read_only=True), low=0.01)
        self.resume_enabled = declare_node_parameter(self, 'resume', True, d(
            description='joining a run (first sample not 0): resume from the last estimate '
                        f'on {RESUME_TOPIC}', read_only=True))
        self.resume_timeout = declare_node_parameter(self, 'resume_timeout', 3.0, d(
            description='s to wait for the resume message before starting from G0, H0',
            read_only=True), low=0.0)
        self.join_settle = declare_node_parameter(self, 'join_settle', 0.5, d(
            description='joining a run: s after start before the first estimate is published, '
                        'so the subscribers of the estimates (recorder, plant simulator, tools) '
                        'have matched this new publisher and miss none', read_only=True),
            low=0.0)
        self.new_run = declare_node_parameter(self, 'new_run', 'restart', d(
            description="a description with a new run id (the plant started again): "
                        "'restart' from G0, H0 or 'continue' from the last G, H",
            read_only=True), choices=NEW_RUN)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)   # the node's one clock
        #: the current run (PlantDescription.run_id; 0: unspecified) and its length
        self.run_id = 0
        self.samples_total = None
        self.runs = 0
        #: the plant's sample period from its description, ns (None: not received)
        self.plant_dt_ns = None
        self.dt_mismatch = ''
        self.core = self._make_core()
        self._warm_kernels()
        check_sample_bounds(self.core.config.n, self.core.config.m,
                            what=f'scenario {self.scenario.name}')
        self.samples_in = 0
        self.estimates_out = 0
        self.rejected: dict[str, int] = dict.fromkeys(REJECT_REASONS, 0)
        self.max_abs_error = np.zeros(self.core.config.n)
        self.last_index = None
        self.last_problem = ''
        self.resumed_from = None          # index of the estimate resumed from
        self._resume_msg = None
        self.join = JoinBuffer(max_count=_BUFFER_MAX, max_bytes=_BUFFER_MAX_BYTES,
                               timeout_ns=ns(self.resume_timeout),
                               settle_ns=ns(self.join_settle), created_ns=self._now_ns())
        self._div_reported = 0
        self._last_error_diag = None      # steady-clock ns of the last immediate one
        self._lag_max = 0.0
        self._lag_max_run = 0.0
        self._lag_sum = 0.0
        self._lag_n = 0
        self.pub_estimate = self.create_publisher(
            IdentifierEstimate, topics.relative(topics.ESTIMATE), qos.STREAM)
        self.pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS,
                                              qos.DIAGNOSTICS)
        # the monitor's reports: a companion topic at its own (lower) rate, so the 100 Hz
        # estimates keep their cost and layout (core.identifiability)
        self.pub_identifiability = self.create_publisher(
            Identifiability, topics.relative(topics.IDENTIFIABILITY), qos.STREAM)
        # each rejected sample of the current run: a flow-controlled sender's acknowledgement
        self.pub_rejected = self.create_publisher(
            SampleRejection, topics.relative(topics.REJECTED), qos.STREAM)
        self.rejections_published = 0
        self._published_report = None
        if self.resume_enabled:
            self.create_subscription(IdentifierEstimate, topics.relative(RESUME_TOPIC),
                                     self.on_resume, qos.LATCHED)
        self.create_subscription(PlantDescription, topics.relative(topics.DESCRIPTION),
                                 self.on_description, qos.LATCHED)
        self.sample_reader = SampleReader(self, self._on_sample_info, self._on_sample_rejected,
                                          self._expected)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.create_timer(self.diag_period, self.publish_diagnostics, clock=self._steady)
        self.create_timer(0.1, self._check_join, clock=self._steady)
        self.get_logger().info(
            f'scenario {self.scenario.name}: n = {self.core.config.n}, m = '
            f'{self.core.config.m}, varying {self.core.config.varying()}, integrator '
            f'{self.core.config.integrator}, method {self.core.method}')
        if _MEMORY_NOTE:
            self.get_logger().info(_MEMORY_NOTE)
            reader = self.sample_reader.subscription.topic_name
            if not is_bounded(reader):
                self.get_logger().warning(
                    f'the sample reader {reader} is not bounded in memory (the profile bounds '
                    'another name): a flood of huge samples can grow this process')

    def wait_samples(self, timeout: float) -> None:
        """The main loop's wait (:mod:`~ebf_identifier.nodes.lifecycle`): samples taken as
        they arrive, on a wait set of the sample reader alone."""
        self.sample_reader.wait_and_take(timeout)

    def _warm_kernels(self) -> None:
        """With the compiled kernels (``EBF_COMPILED=1``): compile them, or load them from
        numba's cache, now, on a throwaway identifier fed a few samples of zeros, not at the
        first samples of the run (which waited 0.7 s for it)."""
        if getattr(self.core, 'kernels', None) is None:
            return
        warm = self._make_core()
        n, m = self.core.config.n, self.core.config.m
        step = self.scenario.identifier.dt_ns or _WARM_STEP_NS
        for k in range(8):        # Hamming's start-up steps, then its own
            warm.update(sample_time_ns(k, step), np.zeros(n), np.zeros(m), index=k)

    def _now_ns(self) -> int:
        """The node's one clock: the steady clock, ns."""
        return self._steady.now().nanoseconds

    def _core_config(self, config):
        """``config`` with the plant's step, once it is known."""
        return (config if self.plant_dt_ns is None
                else dataclasses.replace(config, dt_ns=self.plant_dt_ns))

    def _dt(self) -> float | None:
        """The sample period in force, s: the plant's, else the scenario's (None: neither)."""
        step = self.plant_dt_ns if self.plant_dt_ns is not None else (
            self.scenario.identifier.dt_ns)
        return None if step is None else seconds(step)

    def _make_core(self, config=None) -> Identifier:
        # the one factory (core.build): the estimator identifier.method names
        return self.scenario.make_identifier(
            self._core_config(config or self.scenario.identifier), self.samples_total)

    def _on_sample_info(self, sample: SampleBytes, info) -> None:
        # two arguments: rclpy then passes the message info (source/receive timestamps)
        self.on_sample(sample, info)

    def _expected(self) -> tuple[int, int, int]:
        """What a sample must match now: ``(n, m, run id)`` (for the byte pre-check)."""
        return self.core.config.n, self.core.config.m, self.run_id

    def _on_sample_rejected(self, exc: SampleRejected, info) -> None:
        """A sample the byte pre-check refused (:mod:`~ebf_identifier.nodes.sample_reader`)."""
        self._received(info)
        self._count_rejected(exc, exc.index, exc.run_id)

    def _received(self, info) -> None:
        """Count one sample in, and its lag."""
        self.samples_in += 1
        self._lag(info)

    def _lag(self, info) -> None:
        """A sample's lag (receive - source timestamp) into the diagnostics' figures."""
        if info is not None:
            lag = ms(info.get('received_timestamp', 0) - info.get('source_timestamp', 0))
            if 0.0 <= lag < 1e9:
                self._lag_max = max(self._lag_max, lag)
                self._lag_max_run = max(self._lag_max_run, lag)
                self._lag_sum += lag
                self._lag_n += 1

    def on_sample(self, msg: SampleBytes, info=None):
        """One sample in, one estimate out (or a counted rejection).

        :param msg: the sample, decoded and through the cheap checks of its run, lengths and
            values by the sample reader (:func:`~ebf_identifier.nodes.sample_reader.decode_sample`).
        """
        if not self.core.started and not self.join.closed and (
                len(self.join) or self._joining(msg) or self._description_pending()):
            if self.join.since is None:
                self.get_logger().info(
                    f'first sample is {msg.index}, not 0: joining a running experiment; '
                    f'waiting up to {self.resume_timeout} s for the last estimate on '
                    f'{RESUME_TOPIC}' if self._joining(msg) else
                    f'first sample {msg.index} before the plant description: waiting up to '
                    f'{self.resume_timeout} s for it (its dt)')
            self._received(info)
            self.join.hold(self._now_ns(), msg, _sample_bytes(msg))
            self._check_join()
            return
        # counted first (the diagnostics a divergence publishes count this sample); its lag
        # is for the diagnostics only, so it comes after the publish, as the largest error does
        self.samples_in += 1
        self._process(msg)
        self._lag(info)

    def _early_check(self, msg: SampleBytes) -> None:
        """The cheap checks again, for a sample held before the description came: run,
        lengths, finiteness.

        :raises SampleRejected: ``'foreign_run'``, ``'shape'``, ``'non_finite'``.
        """
        check_early(msg.index, msg.x, msg.u, self.core.config.n, self.core.config.m,
                    msg.run_id, self.run_id, msg.x_abs.size, msg.u_abs.size)

    def _count_rejected(self, exc: SampleRejected, index: int | None,
                        run_id: int | None) -> None:
        """Count a rejected sample; one of the current run is published on
        ``/ebf/identifier/rejected``, its acknowledgement for a flow-controlled sender.

        Not one of another run, of no run id, or that did not decode (``index`` None): a
        flood of such samples costs no message each, and no sender waits for them.
        """
        self.rejected[exc.reason] = self.rejected.get(exc.reason, 0) + 1
        self.last_problem = str(exc)
        if index is None or not run_id or run_id != self.run_id:
            return
        msg = SampleRejection(index=int(index), run_id=int(run_id), reason=exc.reason,
                              message=str(exc))
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.scenario.name
        self.pub_rejected.publish(msg)
        self.rejections_published += 1

    def _joining(self, first: SampleBytes) -> bool:
        """Whether a first sample ``first`` means joining a run that is going on."""
        return self.resume_enabled and first.index > 0

    def _description_pending(self) -> bool:
        """A plant description is offered and has not come yet."""
        return (self.plant_dt_ns is None
                and self.count_publishers(topics.relative(topics.DESCRIPTION)) > 0)

    def _process(self, msg: SampleBytes):
        try:
            if self.run_id and msg.run_id != self.run_id:   # held before the description
                self._early_check(msg)
            est = self.core.update(msg.t_ns, msg.x, msg.u, index=msg.index)
        except SampleRejected as exc:
            self._count_rejected(exc, msg.index, msg.run_id)
            return
        self.last_index = msg.index
        # its CDR bytes, written from the arrays (no Python message; raw publishing)
        self.pub_estimate.publish(estimate_cdr(est, msg.frame_id))
        self.estimates_out += 1
        np.maximum(self.max_abs_error, np.abs(est.e), out=self.max_abs_error)
        report = self.core.identifiability
        if report is not None and report is not self._published_report:
            self._published_report = report
            self.pub_identifiability.publish(identifiability_msg(report, msg.frame_id))
        if self.core.divergences > self._div_reported:
            now = self._now_ns()
            if (self._last_error_diag is None
                    or now - self._last_error_diag >= ns(_ERROR_DIAG_PERIOD)):
                self._last_error_diag = now
                self.get_logger().error(f'divergence at sample {self.core.last_divergence[0]}: '
                                        f'{self.core.last_divergence[1]}; back to a good state')
                self.publish_diagnostics()

    # ------------------------------------------------------------------ restart
    def on_resume(self, msg: IdentifierEstimate):
        """The last estimate of the run (latched, from the plant simulator)."""
        if self.core.started:
            return
        n, m = self.core.config.n, self.core.config.m
        if (msg.n, msg.m) != (n, m) or msg.header.frame_id != self.scenario.name:
            self.get_logger().warn(
                f'ignoring the resume estimate: it is for {msg.header.frame_id!r} with n, m = '
                f'{msg.n}, {msg.m}; this node runs {self.scenario.name!r} with {n}, {m}')
            return
        self._resume_msg = msg
        self._check_join()

    def on_description(self, msg: PlantDescription):
        """The plant's description (latched): its step is the sample period, in ns
        (``dt_ns``; of a description from before that field, its ``dt``:
        :func:`~ebf_identifier.ros.conversions.description_dt_ns`)."""
        step = description_dt_ns(msg)
        if step is None:
            self.get_logger().warn(f'ignoring the plant description: dt_ns = {msg.dt_ns}, '
                                   f'dt = {msg.dt!r} s')
            return
        own = self.scenario.identifier.dt_ns    # None: no scenario, the plant's is the one
        if own is not None and step != own:
            self.dt_mismatch = (f'simulation.dt = {seconds(own)!r} s of scenario '
                                f'{self.scenario.name!r} disagrees with the plant\'s dt = '
                                f'{seconds(step)!r} s ({topics.DESCRIPTION}); using the '
                                f'plant\'s')
            self.get_logger().error(self.dt_mismatch)
        else:
            self.dt_mismatch = ''
        shape = _shape_mismatch(msg, self.core.config)
        if shape:
            self.dt_mismatch = shape
            self.get_logger().error(shape)
        elif own is None and msg.scenario != self.scenario.name:
            self.scenario = dataclasses.replace(self.scenario, name=msg.scenario)
            self.get_logger().info(f'plant {msg.scenario}: states {list(msg.state_names)}, '
                                   f'inputs {list(msg.input_names)}, dt = {seconds(step)} s')
        duration = float(msg.duration)
        total = (steps(ns(duration), step) + 1 if 0.0 < duration < float('inf')
                 else None)
        run_id = int(msg.run_id)
        # a first run id after samples without one is the same run, taken on
        new_run = self.core.started and self.run_id != 0 and run_id != self.run_id
        changed = step != self.plant_dt_ns or total != self.samples_total
        self.plant_dt_ns, self.samples_total, self.run_id = step, total, run_id
        if new_run:
            self._start_new_run()
        elif changed and not self.core.started:
            self.core = self._make_core()
        elif changed:
            self.core.set_config(self._core_config(self.scenario.identifier))
            self.core.samples_total = total
        if self.dt_mismatch:
            self.publish_diagnostics()
        self._check_join()

    def _start_new_run(self) -> None:
        """A description with a new run id: identify the new run afresh (``new_run``)."""
        old = self.core
        config = self.scenario.identifier
        if self.new_run == 'continue' and old.started:
            s = old.state_vector()
            n, m = old.config.n, old.config.m
            G = s[n:n + n * n].reshape(n, n)
            H = s[n + n * n:n + n * n + n * m].reshape(n, m)
            config = config.replace(G0=G, H0=H)
        self.core = self._make_core(config)
        self.runs += 1
        self.last_index = None
        self.resumed_from = None
        self.get_logger().warn(
            f'new run {self.run_id} ({topics.DESCRIPTION}): identifying it afresh from '
            f'{"the last G, H" if self.new_run == "continue" else "G0, H0"}; samples of '
            f'other runs are rejected')

    def _start_buffered(self):
        """Resume from the resume message (if usable), then take the buffered samples."""
        buffered = self.join.release()
        msg = self._resume_msg if buffered and self._joining(buffered[0]) else None
        if msg is not None and not self.core.started:
            try:
                self.core.resume_from(estimate_from_msg(msg))
            except ValueError as exc:
                self.get_logger().warn(f'cannot resume from the last estimate ({exc}); '
                                       f'starting from G0, H0')
            else:
                self.resumed_from = int(msg.index)
                self.last_index = int(msg.index)
                first = buffered[0].index if buffered else msg.index + 1
                self.get_logger().warn(
                    f'resumed from the estimate of sample {msg.index} (G, H continue); first '
                    f'new sample {first}: {max(first - msg.index - 1, 0)} samples missed')
        for sample in buffered:
            self._process(sample)

    def _check_join(self):
        """Start with the held samples once what they wait for has come, or the timeout."""
        if self.core.started or self.join.closed or not len(self.join):
            return
        first = self.join.peek()
        resume_ok = not self._joining(first) or self._resume_msg is not None
        description_ok = not self._description_pending()
        decision = self.join.poll(self._now_ns(), ready=resume_ok and description_ok)
        if decision == TIMEOUT:
            if not resume_ok:
                self.get_logger().warn(
                    f'no resume estimate on {RESUME_TOPIC} after {self.resume_timeout} s: '
                    f'starting from G0, H0 at sample {first.index}')
            if not description_ok:
                self.get_logger().warn(
                    f'no plant description after {self.resume_timeout} s: using simulation.dt'
                    f' = {self.scenario.dt} s of the scenario' if self.scenario.dt else
                    f'no plant description after {self.resume_timeout} s: dt unknown, gaps '
                    f'are found from the sample indices')
        if decision in (GO, TIMEOUT):
            if self.join.evicted:
                self.get_logger().warn(f'{self.join.evicted} samples evicted from the join '
                                       f'buffer while waiting (counted as missed)')
            self._start_buffered()

    def on_set_parameters(self, params) -> SetParametersResult:
        """Validate a run-time gain change with the core's rules; apply it next sample."""
        changes = {}
        for p in params:
            if not is_live(p.name):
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
        self.core.set_config(self._core_config(scenario.identifier))
        self.get_logger().info(f'gains changed ({", ".join(sorted(changes))}); in force from '
                               f'the next sample')
        return SetParametersResult(successful=True)

    def publish_diagnostics(self):
        """``/diagnostics``: counters and the state of the identifier."""
        core = self.core
        rejected = sum(self.rejected.values())
        dropped = self.join.evicted
        # every sample received in exactly one counter
        unaccounted = self.samples_in - (self.estimates_out + rejected + dropped + len(self.join))
        if core.divergences > self._div_reported:
            index, why = core.last_divergence
            level = DiagnosticStatus.ERROR
            message = (f'divergence at sample {index}: {why}; back to a good state '
                       f'({core.divergences} in all)')
            self._div_reported = core.divergences
        elif self.dt_mismatch:
            level, message = DiagnosticStatus.ERROR, self.dt_mismatch
        elif rejected or core.gaps:
            level = DiagnosticStatus.WARN
            message = ', '.join(part for part in (
                f'{rejected} samples rejected' if rejected else '',
                f'{core.samples_missed} samples missed' if core.samples_missed else '')
                if part) or 'identifying'
        elif self.samples_in == 0:
            level, message = DiagnosticStatus.OK, 'waiting for samples'
        else:
            level, message = DiagnosticStatus.OK, 'identifying'
        values = [
            ('samples_in', self.samples_in), ('estimates_out', self.estimates_out),
            ('rejected', rejected), ('rejections_published', self.rejections_published),
            ('gaps', core.gaps),
            ('samples_missed', core.samples_missed), ('gap_restarts', core.gap_restarts),
            ('divergences', core.divergences),
            ('last_index', -1 if self.last_index is None else self.last_index),
            ('gains_revision', core.gains_revision),
            ('integrator_restarts', core.integrator_restarts),
            ('resumed_from', -1 if self.resumed_from is None else self.resumed_from),
            ('lag_max_ms', f'{self._lag_max:.3f}'),
            ('lag_max_run_ms', f'{self._lag_max_run:.3f}'),
            ('lag_mean_ms', f'{self._lag_sum / self._lag_n:.3f}' if self._lag_n else '0'),
            ('buffered', len(self.join)), ('join_evicted', self.join.evicted),
            ('dropped_join_evicted', dropped), ('unaccounted', unaccounted),
            ('run_id', self.run_id), ('runs', self.runs),
            ('timeline_restarts', core.timeline_restarts),
            ('dt', repr(self._dt())),
        ]
        self._lag_max, self._lag_sum, self._lag_n = 0.0, 0.0, 0
        values += [(f'rejected_{k}', v) for k, v in sorted(self.rejected.items())]
        values += [(f'max_abs_error_x{i + 1}', f'{v:.6g}')
                   for i, v in enumerate(self.max_abs_error)]
        if core.last_divergence is not None:
            values.append(('last_divergence_index', core.last_divergence[0]))
            values.append(('last_divergence', core.last_divergence[1]))
        if self.last_problem:
            values.append(('last_rejection', self.last_problem))
        report = self.core.identifiability
        if report is not None:
            values.append(('identifiability', report.verdict))
            values += [(f'excitation_{el}', f'{v:.3g}')
                       for el, v in zip(report.elements, report.excitation)]
            values.append(('frozen', ' '.join(el for el, f in zip(report.elements,
                                                                  report.frozen) if f)))
        if self.dt_mismatch:
            own = self.scenario.identifier.dt_ns
            values += [('dt_config', repr(None if own is None else seconds(own))),
                       ('dt_plant', repr(self._dt()))]
        status = DiagnosticStatus(
            # the node's name with its namespace ('fleet/p1/identifier'; root: 'identifier')
            level=level, name=f'{self.get_fully_qualified_name().lstrip("/")}: identifier',
            message=message,
            hardware_id=self.scenario.name,
            values=[KeyValue(key=k, value=str(v)) for k, v in values])
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(arr)

    def close(self):
        """Before the node goes: the last diagnostics; let the last estimates out.

        A reliable reader that has not acknowledged every estimate yet (a recorder on a
        loaded host) gets them resent while the publisher lives: at most 2 s more.
        """
        self.publish_diagnostics()
        self.pub_estimate.wait_for_all_acked(Duration(seconds=CLOSE_FLUSH_TIMEOUT))


def _shape_mismatch(msg: PlantDescription, config) -> str:
    """'' if the plant's n, m are the identifier's, else the ERROR text saying both."""
    if (int(msg.n), int(msg.m)) == (config.n, config.m):
        return ''
    return (f'the plant {msg.scenario!r} has n, m = {msg.n}, {msg.m} ({topics.DESCRIPTION}); '
            f'this identifier has {config.n}, {config.m}: its samples are rejected')


def _sample_bytes(msg: SampleBytes) -> int:
    """Bytes of a sample's arrays (what the join buffer bounds)."""
    return 8 * (msg.x.size + msg.u.size + msg.x_abs.size + msg.u_abs.size) + 64


def main(args=None):
    """Run the identifier until stopped (exit 0); exit 2 with one line for a bad config.

    Its reader of samples is bounded in memory first (:mod:`~ebf_identifier.nodes.sample_memory`:
    Fast DDS settings read when ROS starts, so before ``rclpy.init``).
    """
    global _MEMORY_NOTE
    _MEMORY_NOTE = bound_sample_memory(args=args)
    return lifecycle.main(IdentifierNode, args, prog='identifier')


if __name__ == '__main__':
    sys.exit(main())
