"""The identifier node, or the bare relay, with each realtime sample's stages timed (for
``bench/profile_latency.py``; not a product node).

Per sample: the DDS source and receive timestamps (message info), the system time when the
callback starts and when the answer is handed to ``publish``. Per part of the identifier's
work (decoding, the core update, the estimate's bytes, the diagnostics, the monitor's report,
the collector's runs): its durations. Written as JSON to ``$STAGES_OUT`` at exit.
"""

import atexit
import collections
import gc
import json
import os
import sys
import time


def _record(samples, parts):
    with open(os.environ['STAGES_OUT'], 'w') as fh:
        json.dump({'samples': samples, 'parts': parts}, fh)


def _timed(owner, name, parts, label=None):
    fn = getattr(owner, name)

    def wrapper(*args, **kwargs):
        t = time.perf_counter_ns()
        try:
            return fn(*args, **kwargs)
        finally:
            parts[label or name].append(time.perf_counter_ns() - t)
    setattr(owner, name, wrapper)


def identifier() -> int:
    from ebf_identifier.core import identifiability
    from ebf_identifier.nodes import identifier as node
    from ebf_identifier.nodes import sample_reader
    samples, parts = [], collections.defaultdict(list)
    published = []
    one = sample_reader.SampleReader._one

    def timed_one(self, data, info):
        start = time.time_ns()
        published.clear()
        one(self, data, info)
        samples.append((info['source_timestamp'], info['received_timestamp'], start,
                        published[0] if published else 0))
    sample_reader.SampleReader._one = timed_one
    make_core = node.IdentifierNode._make_core

    def timed_core(self, *args, **kwargs):
        core = make_core(self, *args, **kwargs)
        update = core.update

        def timed_update(*a, **k):
            t = time.perf_counter_ns()
            try:
                return update(*a, **k)
            finally:
                parts['core update'].append(time.perf_counter_ns() - t)
        core.update = timed_update
        pub = getattr(self, 'pub_estimate', None)
        if pub is not None and not hasattr(pub, '_timed'):
            publish = pub.publish

            def timed_publish(msg):
                published.append(time.time_ns())
                publish(msg)
            pub.publish, pub._timed = timed_publish, True
        return core
    node.IdentifierNode._make_core = timed_core
    init = node.IdentifierNode.__init__

    def timed_init(self, *a, **k):
        init(self, *a, **k)
        self.core = timed_core(self)     # the publisher exists now
    node.IdentifierNode.__init__ = timed_init
    _timed(sample_reader, 'decode_sample', parts, 'decode the sample')
    _timed(node, 'estimate_cdr', parts, 'estimate -> CDR bytes')
    _timed(node.IdentifierNode, 'publish_diagnostics', parts, '/diagnostics (1 Hz)')
    _timed(identifiability.Monitor, 'report', parts, 'monitor report (2 Hz)')
    started = {}

    def collector(phase, info):
        if not samples:          # start-up (imports, numba, the freeze): not the samples'
            return
        if phase == 'start':
            started['t'] = time.perf_counter_ns()
        elif 't' in started:
            parts[f'garbage collection, generation {info["generation"]}'].append(
                time.perf_counter_ns() - started.pop('t'))
    gc.callbacks.append(collector)
    atexit.register(lambda: _record(samples, parts))
    return node.main()


def relay() -> int:
    from ebf_identifier_msgs.msg import PlantSample
    import rclpy
    from ebf_identifier.nodes import qos
    samples = []
    rclpy.init()
    node = rclpy.create_node('bare_relay')
    pub = node.create_publisher(PlantSample, '/bench/out', qos.STREAM)

    def relayed(msg, info):
        start = time.time_ns()
        pub.publish(msg)
        samples.append((info['source_timestamp'], info['received_timestamp'], start, start))
    node.create_subscription(PlantSample, '/bench/in', relayed, qos.STREAM)
    try:
        rclpy.spin(node)
    except BaseException:
        pass
    _record(samples, {})
    return 0


if __name__ == '__main__':
    which = sys.argv.pop(1)
    sys.exit(identifier() if which == 'identifier' else relay())
