"""The identifier's sample reader on a wait set of its own (nodes/drain.OwnWaitSet), over
Fast DDS: the node under test is in no executor, so only the reader's own wait can take its
samples, and it takes them with their message info, checked as the executor's path checks
them."""

import numpy as np

from ebf_identifier.io import topics
from ebf_identifier.io.cdr import serialize
from ebf_identifier.nodes import qos
from ebf_identifier.nodes.sample_reader import SampleReader
from ebf_identifier.graph.harness import wait_until


def test_the_readers_own_wait_set_takes_every_sample_without_an_executor(graph):
    import rclpy
    from ebf_identifier_msgs.msg import PlantSample
    node = rclpy.create_node('reader_under_test', context=graph.context)
    try:
        got, refused = [], []
        reader = SampleReader(node, lambda s, info: got.append((s, info)),
                              lambda exc, info: refused.append(exc), lambda: (2, 1, 0))
        pub = graph.node.create_publisher(PlantSample, topics.SAMPLE, qos.STREAM)
        assert graph.spin_until(lambda: pub.get_subscription_count() >= 1
                                and reader.subscription.get_publisher_count() >= 1, 120)
        assert reader.wait_and_take(0.0) == 0          # nothing yet: no block, nothing taken
        sent = [serialize(0, 0, 'a', [1.0, 2.0], [0.5]),
                serialize(1, 10_000_000, 'a', [np.nan, 2.0], [0.5]),
                serialize(2, 20_000_000, 'a', [3.0, -4.0], [0.25])]
        for data in sent:
            pub.publish(data)
        taken = []
        assert wait_until(lambda: taken.append(reader.wait_and_take(0.05)) or
                          sum(taken) >= len(sent), 120)
        assert sum(taken) == len(sent)
        assert [s.index for s, _ in got] == [0, 2]
        np.testing.assert_array_equal(got[1][0].x, [3.0, -4.0])
        assert got[1][0].frame_id == 'a' and got[1][0].t_ns == 20_000_000
        assert [exc.reason for exc in refused] == ['non_finite']
        assert all(info['received_timestamp'] >= info['source_timestamp'] > 0
                   for _, info in got)
    finally:
        node.destroy_node()
