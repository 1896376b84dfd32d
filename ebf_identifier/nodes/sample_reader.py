"""The identifier's subscription to ``/ebf/plant/sample``: raw, pre-checked, drained.

Under a flood of rogue samples (issue 11: NaN or wrong-length samples at 5 to 10 kHz beside a
100 Hz plant) the identifier lost most good samples: its reader's history (depth
:data:`~ebf_identifier.nodes.qos.STREAM_DEPTH`) overflowed because each sample cost about a
millisecond, almost all of it the executor's wait-set rebuild for one callback and the
conversion of the bytes into a Python message (measured with cProfile in the node). So:

- the subscription is raw (``create_subscription(..., raw=True)``): a sample arrives as its
  CDR bytes, and :func:`~ebf_identifier.core.cdr_check.precheck` runs the admission's cheap
  checks (run id, lengths, finiteness) on them in place; a refused sample costs microseconds
  and never becomes a message;
- a sample that passes is deserialized (``rclpy.serialization.deserialize_message``, the
  conversion rclpy does for a typed subscription) and handed to the node's usual callback, so
  good samples take exactly the path they took before (bit-identical estimates);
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
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message

from ebf_identifier import topics
from ebf_identifier.core.admission import SampleRejected
from ebf_identifier.core.cdr_check import precheck
from ebf_identifier.nodes import qos
from ebf_identifier.nodes.drain import subscribe

__all__ = ['DRAIN_MAX', 'READER_DEPTH', 'SampleReader']

#: Samples taken in one wakeup of the executor at most (then timers and other callbacks run;
#: 500 samples take a few ms even when they are all good ones).
DRAIN_MAX = 500
#: Depth of the reader's history (KEEP_LAST; reliable, volatile as the writers' qos.STREAM).
READER_DEPTH = 4 * qos.STREAM_DEPTH
_READER = QoSProfile(history=qos.STREAM.history, depth=READER_DEPTH,
                     reliability=qos.STREAM.reliability, durability=qos.STREAM.durability)


class SampleReader:
    """A raw subscription to ``/ebf/plant/sample`` on ``node``.

    :param on_sample: ``(msg: PlantSample, info: dict)``, for each sample the pre-check passes.
    :param on_rejected: ``(exc: SampleRejected, info: dict)``, for each sample it refuses.
    :param expect: ``() -> (n, m, current_run)``: what samples must match now.
    """

    def __init__(self, node, on_sample, on_rejected, expect):
        self._on_sample, self._on_rejected, self._expect = on_sample, on_rejected, expect
        self.subscription = subscribe(node, PlantSample, topics.relative(topics.SAMPLE),
                                      self._one, _READER, DRAIN_MAX, raw=True, with_info=True)

    def _one(self, data: bytes, info: dict) -> None:
        n, m, current_run = self._expect()
        try:
            precheck(data, n, m, current_run)
            try:
                msg = deserialize_message(data, PlantSample)
            except RuntimeError:  # rclpy's RMWError: Fast CDR could not decode it
                raise SampleRejected('shape', f'sample of {len(data)} bytes does not decode '
                                     'as PlantSample (Fast CDR)') from None
        except SampleRejected as exc:
            self._on_rejected(exc, info)
            return
        self._on_sample(msg, info)
