"""Live parameters of a running identifier process, changed by real SetParameters calls.

The schema's ``live`` flag decides both sides: the descriptors the node declares
(``read_only = not live``, seen through DescribeParameters) and what its parameter callback
applies. ``identifier.vary`` is live: an element joining the list starts adapting from its
current value at the next sample, one leaving it keeps the value it has.
"""

import math

import pytest

from ebf_identifier.core.schema import is_live
from ebf_identifier.ros.ros2run import get_executable_path
from tests.integration.helpers import REPO

pytestmark = pytest.mark.integration

#: vary: [g21]; Gamma = [0, 0, 100, 100], so g22 may join; Gamma g11 = 0, so g11 may not.
SCENARIO = REPO / 'config' / 'spring_stiffness_step.yaml'
DT_NS = 20_000_000                                   # simulation.dt = 0.02 s


def _sample(k: int):
    """Sample k of a smooth made-up motion (not the spring's: the estimates must move)."""
    from builtin_interfaces.msg import Time
    from ebf_identifier_msgs.msg import PlantSample
    t_ns = k * DT_NS
    t = t_ns * 1e-9
    x = [0.3 * math.sin(2.0 * t), 0.6 * math.cos(2.0 * t)]
    msg = PlantSample()
    msg.header.stamp = Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9)
    msg.header.frame_id = 'test'
    msg.index = k
    msg.x, msg.u, msg.x_abs, msg.u_abs = x, [0.4], x, [0.4]
    return msg


def test_vary_changes_live_and_structure_is_read_only(procs, graph):
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from ebf_identifier_msgs.msg import PlantSample
    from rcl_interfaces.srv import DescribeParameters
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from ebf_identifier.io import topics
    from ebf_identifier.nodes import qos
    procs.start('identifier', [str(get_executable_path('ebf_identifier', 'identifier')),
                               '--ros-args', '--params-file', str(SCENARIO)])
    node = graph.node
    estimates = []
    sub = node.create_subscription(IdentifierEstimate, topics.ESTIMATE, estimates.append,
                                   qos.STREAM)
    pub = node.create_publisher(PlantSample, topics.SAMPLE, qos.STREAM)
    setter = node.create_client(SetParameters, '/identifier/set_parameters')
    describer = node.create_client(DescribeParameters, '/identifier/describe_parameters')
    # matched both ways: no sample and no estimate is lost to discovery
    assert graph.spin_until(lambda: setter.service_is_ready() and describer.service_is_ready()
                            and pub.get_subscription_count() and sub.get_publisher_count(),
                            120.0), procs.log('identifier')

    def call(client, request):
        future = client.call_async(request)
        assert graph.spin_until(future.done, 120.0), procs.log('identifier')
        return future.result()

    def set_parameter(name, value):
        request = SetParameters.Request(parameters=[
            Parameter(name, value=value).to_parameter_msg()])
        return call(setter, request).results[0]

    sent = 0

    def send(k):
        nonlocal sent
        for _ in range(k):
            pub.publish(_sample(sent))
            sent += 1
        assert graph.spin_until(lambda: len(estimates) >= sent, 120.0), procs.log('identifier')
        return estimates[-k:]

    # the descriptors follow the schema
    names = ['identifier.vary', 'identifier.Gamma', 'identifier.schedules', 'identifier.G0',
             'simulation.dt', 'plant.model']
    described = call(describer, DescribeParameters.Request(names=names)).descriptors
    assert {d.name: d.read_only for d in described} == {n: not is_live(n) for n in names}
    refused = set_parameter('identifier.G0', [0.0, 1.0, -1.0, -5.0])
    assert not refused.successful and 'read-only' in refused.reason

    # vary: [g21] -- g22 (G[1][1], the linearisation's -5) does not move
    before = send(10)
    assert all(list(e.gamma_gains) == [0.0, 0.0, 100.0, 0.0] for e in before)
    assert all(e.g[3] == -5.0 for e in before) and len({e.g[2] for e in before}) > 1

    # g22 joins. The next sample is the boundary: the interval up to it was integrated with
    # the old gains (its estimate still has g22 = -5), the new ones are in force after it.
    joined = set_parameter('identifier.vary', ['g21', 'g22'])
    assert joined.successful, joined.reason
    after = send(10)
    assert all(list(e.gamma_gains) == [0.0, 0.0, 100.0, 100.0] for e in after)
    assert all(e.gains_revision == 1 for e in after) and before[-1].gains_revision == 0
    assert after[0].g[3] == -5.0 and len({e.g[3] for e in after[1:]}) == len(after) - 1

    # g21 leaves: from the boundary on it keeps the value it has there
    left = set_parameter('identifier.vary', ['g22'])
    assert left.successful, left.reason
    held = send(10)
    assert all(list(e.gamma_gains) == [0.0, 0.0, 0.0, 100.0] for e in held)
    assert len({e.g[2] for e in held}) == 1 and len({e.g[3] for e in held}) == len(held)

    # an element whose gain is 0 cannot vary: refused with the reason, nothing changes
    bad = set_parameter('identifier.vary', ['g11'])
    assert not bad.successful
    assert 'identifier.vary: g11 is listed as varying but its gain Gamma[0][0] is 0' in bad.reason
    last = send(3)
    assert all(list(e.gamma_gains) == [0.0, 0.0, 0.0, 100.0] and e.gains_revision == 2
               for e in last)
