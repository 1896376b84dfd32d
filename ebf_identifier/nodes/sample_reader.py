"""The identifier's subscription to ``/ebf/plant/sample``: raw, pre-checked, drained.

Under a flood of rogue samples (issue 11: NaN or wrong-length samples at 5 to 10 kHz beside a
100 Hz plant) the identifier lost most good samples: its reader's history (depth
:data:`~ebf_identifier.nodes.qos.STREAM_DEPTH`) overflowed because each sample cost about a
millisecond, almost all of it the executor's wait-set rebuild for one callback and the
conversion of the bytes into a Python message (measured with cProfile in the node). So:

- the subscription is raw (``create_subscription(..., raw=True)``): a sample arrives as its
  CDR bytes, and :func:`~ebf_identifier.io.cdr.precheck` runs the admission's cheap
  checks (run id, lengths, finiteness) on them in place; a refused sample costs microseconds
  and never becomes a message;
- a sample that passes is decoded in the same pass
  (:func:`~ebf_identifier.io.cdr.read_sample`: its fields, views of the bytes), and
  handed to the node as a :class:`~ebf_identifier.io.cdr.SampleBytes`. Bytes the
  fast path leaves alone (another encapsulation, an unusual ``frame_id``) are deserialized
  (``rclpy.serialization.deserialize_message``, the conversion rclpy does for a typed
  subscription) into the same record, so Fast CDR's bounds and rclpy's decoding decide
  them as before (``tests/unit/test_cdr_check.py`` holds the two paths equal, field by field,
  on good and mangled bytes);
- each wakeup drains the reader: after the sample the executor took, it takes the others
  the reader holds, :data:`DRAIN_MAX` in all (:func:`~ebf_identifier.nodes.drain.subscribe`:
  ``take_message`` on the subscription's handle, as the executor does), so one wait-set
  rebuild serves a burst; then the executor runs timers and the other subscriptions again.

- the reader's history is :data:`READER_DEPTH` deep (the writers' 1000, four times): what
  a flood of 5 kHz fills while the node gets no CPU for 0.8 s, where 1000 (0.2 s) lost good
  samples on a busy machine. Its memory is bounded, as every buffer of the reader has
  ``PlantSample``'s maximum serialized size (:mod:`~ebf_identifier.nodes.sample_memory`):
  at most about 4000 x 2.4 KB = 9.3 MiB, when it is full.

Bytes that do not decode as a ``PlantSample`` are refused as ``'shape'`` (a typed
subscription would raise out of the executor).
"""

from ebf_identifier_msgs.msg import PlantSample
import numpy as np
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message

from ebf_identifier.io import topics
from ebf_identifier.ros.conversions import ns_from_stamp
from ebf_identifier.core.admission import SampleRejected
from ebf_identifier.core.admission import check_early
from ebf_identifier.io.cdr import SampleBytes
from ebf_identifier.io.cdr import read_sample
from ebf_identifier.nodes import qos
from ebf_identifier.nodes.drain import OwnWaitSet
from ebf_identifier.nodes.drain import drain
from ebf_identifier.nodes.drain import subscribe

__all__ = ['DRAIN_MAX', 'READER_DEPTH', 'SampleReader', 'decode_sample', 'record_of']

#: Samples taken in one wakeup of the executor at most (then timers and other callbacks run;
#: 500 samples take a few ms even when they are all good ones).
DRAIN_MAX = 500
#: Depth of the reader's history (KEEP_LAST; reliable, volatile as the writers' qos.STREAM).
READER_DEPTH = 4 * qos.STREAM_DEPTH
_READER = QoSProfile(history=qos.STREAM.history, depth=READER_DEPTH,
                     reliability=qos.STREAM.reliability, durability=qos.STREAM.durability)


def record_of(msg: PlantSample) -> SampleBytes:
    """A ``PlantSample`` message as the record :func:`decode_sample` gives (arrays: views of
    the message's)."""
    return SampleBytes(int(msg.index), ns_from_stamp(msg.header.stamp), int(msg.run_id),
                       np.frombuffer(msg.x), np.frombuffer(msg.u), np.frombuffer(msg.x_abs),
                       np.frombuffer(msg.u_abs), msg.header.frame_id)


def decode_sample(data: bytes, n: int, m: int, current_run: int = 0) -> SampleBytes:
    """Serialized sample ``data`` checked (run, lengths, finiteness) and decoded: in one pass
    (:func:`~ebf_identifier.io.cdr.read_sample`), or else by Fast CDR and the same
    checks on the message.

    :raises SampleRejected: ``'foreign_run'``, ``'shape'`` (also for bytes that do not
        decode), ``'non_finite'``.
    """
    record = read_sample(data, n, m, current_run)
    if record is not None:
        return record
    try:
        msg = deserialize_message(data, PlantSample)
    except RuntimeError:  # rclpy's RMWError: Fast CDR could not decode it
        raise SampleRejected('shape', f'sample of {len(data)} bytes does not decode '
                             'as PlantSample (Fast CDR)') from None
    record = record_of(msg)
    check_early(record.index, record.x, record.u, n, m, run_id=record.run_id,
                current_run=current_run, x_abs_len=record.x_abs.size,
                u_abs_len=record.u_abs.size)
    return record


class SampleReader:
    """A raw subscription to ``/ebf/plant/sample`` on ``node``.

    :param on_sample: ``(sample: SampleBytes, info: dict)``, for each sample the checks pass.
    :param on_rejected: ``(exc: SampleRejected, info: dict)``, for each sample it refuses.
    :param expect: ``() -> (n, m, current_run)``: what samples must match now.
    """

    def __init__(self, node, on_sample, on_rejected, expect):
        self._on_sample, self._on_rejected, self._expect = on_sample, on_rejected, expect
        self.subscription = subscribe(node, PlantSample, topics.relative(topics.SAMPLE),
                                      self._one, _READER, DRAIN_MAX, raw=True, with_info=True)
        self._own = OwnWaitSet(self.subscription, node.context)

    def wait_and_take(self, timeout: float) -> int:
        """Wait at most ``timeout`` s for samples on a wait set of this reader alone
        (:class:`~ebf_identifier.nodes.drain.OwnWaitSet`), and take every one it holds (at
        most :data:`DRAIN_MAX`), as the executor's callback would; how many were taken."""
        if not self._own.wait(timeout):
            return 0
        return drain(self.subscription, self._one, DRAIN_MAX, with_info=True)

    def _one(self, data: bytes, info: dict) -> None:
        try:
            sample = decode_sample(data, *self._expect())
        except SampleRejected as exc:
            self._on_rejected(exc, info)
            return
        self._on_sample(sample, info)
