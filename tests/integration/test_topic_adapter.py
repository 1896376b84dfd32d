"""topic_adapter on a real graph: standard messages in, PlantSample and its description out.

The adapter runs as its own process (the installed console script); this test's in-process
node publishes nav_msgs/Odometry, sensor_msgs/JointState and std_msgs/Float64MultiArray and
compares the samples with the values it sent.
"""

import pytest
import yaml

from ebf_identifier.io import topics
from ebf_identifier.ros.ros2run import get_executable_path
from tests.integration.helpers import REPO

pytestmark = pytest.mark.integration

MS = 1_000_000
#: header stamps of the first test: 1000 s, on a grid of 10 ms
BASE_NS = 1000 * 1_000_000_000


def _mapping(tmp_path, signals: dict, states, inputs, **top) -> str:
    mapping = {'name': 'rig', 'dt': 0.01, 'staleness': 0.05, 'states': states,
               'inputs': inputs, 'signal': signals,
               'reference': {'mode': 'given', 'x_ref': [0.0] * len(states),
                             'u_ref': [0.0] * len(inputs)}}
    mapping.update(top)
    path = tmp_path / 'mapping.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': {'mapping': mapping}}}))
    return str(path)


def _start(procs, path, *params):
    return procs.start('topic_adapter', [str(get_executable_path('ebf_identifier',
                                                                  'topic_adapter')),
                                         '--ros-args', '--params-file', path,
                                         '-p', 'reliability:=reliable', *params])


def _listen(graph):
    from diagnostic_msgs.msg import DiagnosticArray
    from ebf_identifier_msgs.msg import PlantDescription
    from ebf_identifier_msgs.msg import PlantSample
    from ebf_identifier.nodes import qos
    got = {'samples': [], 'description': [], 'diagnostics': []}
    n = graph.node
    got['subscription'] = n.create_subscription(PlantSample, topics.SAMPLE,
                                                got['samples'].append, qos.STREAM)
    n.create_subscription(PlantDescription, topics.DESCRIPTION, got['description'].append,
                          qos.LATCHED)
    n.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, got['diagnostics'].append,
                          qos.DIAGNOSTICS)
    return got


def _stamp(t_ns):
    from builtin_interfaces.msg import Time
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def test_samples_are_the_mapped_values_at_header_stamps(graph, procs, tmp_path):
    """Nested fields, an array with scale and offset, linear interpolation, header time."""
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState
    signals = {
        'v': {'topic': '/odom', 'type': 'nav_msgs/msg/Odometry', 'field': 'twist.twist.linear.x',
              'unit': 'm/s', 'rule': 'linear'},
        'theta': {'topic': '/joints', 'type': 'sensor_msgs/JointState', 'field': 'position[1]',
                  'scale': 2.0, 'offset': -0.5, 'rule': 'latest'}}
    got = _listen(graph)
    # it subscribes to the inputs once its sample publisher has matched this test's reader
    _start(procs, _mapping(tmp_path, signals, ['v'], ['theta']), '-p', 'wait_for_subscribers:=1')
    odom = graph.node.create_publisher(Odometry, '/odom', 1000)
    joints = graph.node.create_publisher(JointState, '/joints', 1000)
    # a burst: the adapter must hear it, and this test must hear the adapter's samples
    assert graph.spin_until(lambda: odom.get_subscription_count() and
                            joints.get_subscription_count() and
                            got['subscription'].get_publisher_count(), 120.0), \
        procs.log('topic_adapter')
    K = 30
    for k in range(K):
        # odometry 5 ms off the grid: the sample is the mean of its two neighbours
        o = Odometry()
        o.header.stamp = _stamp(BASE_NS + k * 10 * MS + 5 * MS)
        o.twist.twist.linear.x = 0.1 * k
        odom.publish(o)
        j = JointState(name=['a', 'b'], position=[9.0, 0.01 * k])
        j.header.stamp = _stamp(BASE_NS + k * 10 * MS)
        joints.publish(j)
    assert graph.spin_until(lambda: len(got['samples']) >= K - 2, 120.0), \
        procs.log('topic_adapter')
    first = got['samples'][0]
    assert first.index == 0 and first.header.stamp.sec == 0   # stamps k dt from the origin
    for s in got['samples']:
        # grid origin: the first grid time after both first stamps, 10 ms
        k = s.index + 1
        assert s.x[0] == pytest.approx(0.1 * (k - 0.5))        # between k-1 and k, linear
        assert s.u[0] == pytest.approx(2.0 * 0.01 * k - 0.5)   # latest at the grid time
        assert s.x_abs[0] == s.x[0] and s.header.frame_id == 'rig'
    assert graph.spin_until(lambda: got['description'], 120.0)
    d = got['description'][-1]
    assert (d.plant, d.n, d.m, list(d.state_names), list(d.state_units)) == (
        'topics', 1, 1, ['v'], ['m/s'])
    assert list(d.time_sources) == ['header.stamp of /odom', 'header.stamp of /joints']
    assert d.dt == 0.01


def test_receive_time_and_a_stale_signal_counted_as_missed(graph, procs, tmp_path):
    """mapping.time receive ignores header stamps; a signal that stops makes misses."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    signals = {
        'p': {'topic': '/joints', 'type': 'sensor_msgs/msg/JointState', 'field': 'position[0]'},
        'F': {'topic': '/force', 'type': 'std_msgs/msg/Float64MultiArray', 'field': 'data[1]'}}
    _start(procs, _mapping(tmp_path, signals, ['p'], ['F'], time='receive'))
    got = _listen(graph)
    joints = graph.node.create_publisher(JointState, '/joints', 1000)
    force = graph.node.create_publisher(Float64MultiArray, '/force', 1000)
    assert graph.spin_until(lambda: joints.get_subscription_count() and
                            force.get_subscription_count(), 60.0), procs.log('topic_adapter')
    sent = {'k': 0}

    def tick():
        k = sent['k']
        # a header stamp of 1970 + k ms: used, it would put p 50 years away from F
        j = JointState(position=[float(k)])
        j.header.stamp = _stamp(k * MS)
        joints.publish(j)
        if k < 50:                                  # the force stops after 50 messages
            force.publish(Float64MultiArray(data=[0.0, -float(k)]))
        sent['k'] = k + 1

    graph.node.create_timer(0.01, tick)
    assert graph.spin_until(lambda: len(got['samples']) >= 20, 120.0), procs.log('topic_adapter')

    def missed():
        for arr in got['diagnostics']:
            for st in arr.status:
                values = {kv.key: kv.value for kv in st.values}
                if int(values.get('samples_missed', 0)) >= 10:
                    return values
        return None

    assert graph.spin_until(missed, 120.0), procs.log('topic_adapter')
    values = missed()
    # F went stale and is counted so; on a loaded machine this test's own 100 Hz timer runs
    # late too, so p can be stale as well: the reasons add up to the samples missed
    reasons = {k: int(v) for k, v in values.items() if k.startswith('missed[')}
    assert reasons.get('missed[stale: F]', 0) > 0, values
    assert sum(reasons.values()) == int(values['samples_missed']), values
    # while both came, the samples are the values sent at about the same time
    for s in got['samples']:
        assert s.u[0] <= 0.0 and abs(s.x[0] + s.u[0]) <= 6.0
    d = got['description'][-1]
    assert list(d.time_sources) == ['receive time of /joints', 'receive time of /force']


@pytest.mark.parametrize('change, match', [
    ({'field': 'position'}, r"topic_adapter: invalid scenario: mapping.signal.p.field: field "
                            r"path 'position': position is sequence<double>, an array"),
    ({'field': 'positions[0]'}, r"has no field 'positions'; its fields: header, name, "
                                r"position, velocity, effort"),
    ({'type': 'no_such_pkg/msg/Thing'}, r"mapping.signal.p.type: message type "
                                        r"no_such_pkg/msg/Thing cannot be found"),
], ids=['array', 'unknown_field', 'unknown_type'])
def test_a_bad_mapping_is_one_line_and_exit_2(procs, tmp_path, change, match):
    p = {'topic': '/joints', 'type': 'sensor_msgs/msg/JointState', 'field': 'position[0]'}
    p.update(change)
    signals = {'p': p, 'F': {'topic': '/force', 'type': 'std_msgs/msg/Float64MultiArray',
                             'field': 'data[0]'}}
    proc = _start(procs, _mapping(tmp_path, signals, ['p'], ['F']))
    assert proc.wait(60) == 2
    log = procs.log('topic_adapter')
    assert len(log.strip().splitlines()) == 1 and 'Traceback' not in log
    import re
    assert re.search(match, log), log


def test_the_example_mapping_is_valid_against_the_installed_types():
    from ebf_identifier.ros.mapping_file import installed_fields
    from ebf_identifier.ros.mapping_file import load_mapping
    mapping = load_mapping(REPO / 'examples' / 'cart_pendulum_mapping.yaml')
    mapping.check_fields(installed_fields)
    assert (mapping.n, mapping.m) == (4, 1)
