"""The example on a real graph, four processes: the vehicle (standard messages only) ->
topic_adapter -> identifier (an identifier-only file, no scenario) -> recorder. The recorded
samples are the vehicle's states; the live estimates are the offline core's on them, bit for
bit, none missing; the bag's report is identify's summary of the same samples."""

import re

import numpy as np
import pytest

from ebf_identifier.io import topics
from ebf_identifier.io.bag import BagReader
from ebf_identifier.ros.history import history_from_bag
from ebf_identifier.core.estimate import FIELDS
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.identifier_file import fit_model
from ebf_identifier.core.identifier_file import identifier_config
from ebf_identifier.core.identifier_file import identifier_file
from ebf_identifier.offline.identify import summary_lines
from ebf_identifier.ros.mapping_file import load_mapping
from ebf_identifier.offline.report import write_report
from ebf_identifier.ros.ros2run import get_executable_path
from ebf_identifier.io.scenario_file import parse_parameter_file
from examples.cart_pendulum import simulate
from ebf_identifier.graph.harness import python
from tests.integration.helpers import REPO

pytestmark = pytest.mark.integration

MAPPING = REPO / 'examples' / 'cart_pendulum_mapping.yaml'
LIVE = REPO / 'examples' / 'cart_pendulum_identifier_live.yaml'
DURATION = 3.0          # s of vehicle time


def _subscribed(node, topic: str, names: set) -> bool:
    return names <= {i.node_name for i in node.get_subscriptions_info_by_topic(topic)}


def test_vehicle_adapter_identifier_recorder(procs, graph, tmp_path):
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from ebf_identifier_msgs.msg import PlantDescription
    from ebf_identifier_msgs.msg import PlantSample
    from rclpy.serialization import deserialize_message

    from ebf_identifier.nodes import qos
    exe = lambda name: str(get_executable_path('ebf_identifier', name))  # noqa: E731
    seen = {'samples': set(), 'estimates': set()}
    mine = [graph.node.create_subscription(PlantSample, topics.SAMPLE,
                                           lambda m: seen['samples'].add(m.index), qos.STREAM),
            graph.node.create_subscription(IdentifierEstimate, topics.ESTIMATE,
                                           lambda m: seen['estimates'].add(m.index),
                                           qos.STREAM)]
    procs.start('recorder', [exe('recorder'), '--ros-args', '-p',
                             f'output:={tmp_path / "bag"}'])
    procs.start('identifier', [exe('identifier'), '--ros-args', '--params-file', str(LIVE)])
    # subscribes to the vehicle once the identifier, the recorder and this test have matched
    # its samples; the vehicle waits for that subscription
    procs.start('topic_adapter', [exe('topic_adapter'), '--ros-args', '--params-file',
                                  str(MAPPING), '-p', 'wait_for_subscribers:=3'])
    # the recorder subscribes once it has found a topic's publisher: all listening, and this
    # test's own subscriptions matched (the test compares what it heard with the bag)
    node = graph.node
    assert graph.spin_until(lambda: _subscribed(node, topics.SAMPLE, {'identifier', 'recorder'})
                            and _subscribed(node, topics.DESCRIPTION, {'identifier', 'recorder'})
                            and _subscribed(node, topics.ESTIMATE, {'recorder'})
                            and all(s.get_publisher_count() for s in mine), 120.0), (
        procs.log('identifier'), procs.log('recorder'), procs.log('topic_adapter'))
    vehicle = procs.start('vehicle', python(
        str(REPO / 'examples' / 'cart_pendulum.py'), '--ros-args', '-p',
        f'duration:={DURATION}', '-p', 'wait_for_subscribers:=1'))
    assert graph.spin_until(lambda: vehicle.poll() is not None, 120.0), procs.log('vehicle')
    assert vehicle.returncode == 0, procs.log('vehicle')
    # the last sample the adapter made has its estimate
    assert graph.spin_until(lambda: seen['samples'] and seen['samples'] <= seen['estimates'],
                            120.0), procs.log('identifier')
    for name in ('topic_adapter', 'identifier', 'recorder'):
        assert procs.stop(name) == 0, procs.log(name)
    assert 'plant cart_pendulum: states' in procs.log('identifier')

    reader = BagReader(tmp_path / 'bag')
    samples = [deserialize_message(bytes(m.data), PlantSample)
               for m in reader.messages(topics=[topics.SAMPLE])]
    (desc,) = [deserialize_message(bytes(m.data), PlantDescription)
               for m in reader.messages(topics=[topics.DESCRIPTION])]
    assert desc.dt_ns == 10_000_000 and desc.dt == 0.01     # the mapping's step, both ways
    assert list(desc.time_sources) == ['header.stamp of /cart/joint_states'] * 4 + [
        'receive time of /cart/force']
    index = [s.index for s in samples]
    # the bag has every sample the adapter made, and this test heard the same ones
    out, missed = map(int, re.search(r'(\d+) samples out, (\d+) grid times missed',
                                     procs.log('topic_adapter')).groups())
    assert out == len(index) > 0.5 * DURATION / 0.01 and set(index) == seen['samples']
    # the grid starts at the vehicle's first message: every grid point up to the last sample
    # is a sample or a miss the adapter counted (a vehicle tick late by more than the
    # staleness, on a loaded machine, leaves one stale: grid point 0 too)
    assert index == sorted(index) and index[-1] + 1 <= len(index) + missed, (index[:5], missed)
    x = np.array([s.x for s in samples])
    _, X, _ = simulate(DURATION)
    # the samples lie on the vehicle's trajectory: each close to some state it went through
    dist = np.min(np.linalg.norm(x[:, None, :] - X[None, :, :], axis=2), axis=1)
    assert dist.max() < 0.05 * np.abs(X).max()

    # live = the core on the recorded samples, from the same file: every field, every bit
    live = history_from_bag(reader).history
    assert live.index.tolist() == index                     # an estimate for every sample
    assert live.samples_missed[-1] == index[-1] + 1 - len(index)
    setup = identifier_file(parse_parameter_file(LIVE))
    config = setup.identifier.replace(dt_ns=desc.dt_ns)     # the plant's step, as the node
    offline = Identifier(config, A=setup.A, B=setup.B).run(live.t_ns, live.x, live.u,
                                                           live.index)
    for spec in FIELDS:
        assert getattr(live, spec.name).tobytes() == getattr(offline, spec.name).tobytes(), \
            spec.name

    # the bag's report is identify's summary of these samples, with the same fitted model
    text = write_report(tmp_path / 'bag', tmp_path / 'report').read_text()
    mapping = load_mapping(MAPPING)
    model = fit_model(live.x, live.u, mapping.dt, 0.5, live.index)
    assert model.fitted and f'Linear model: {model.description}.' in text
    fitted = identifier_config(parse_parameter_file(LIVE), 4, 1, desc.dt, model)
    identified = Identifier(fitted, A=model.A, B=model.B).run(live.t_ns, live.x, live.u,
                                                              live.index)
    expected = '\n'.join(summary_lines(mapping, identified, model, 1.0, 0.5, {}))
    assert text.split('\n')[3:] == (expected + '\n').split('\n')[3:]
    assert '| theta | rad |' in text and 'A (the linear model):' in text
