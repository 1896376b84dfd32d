"""The example on a real graph: the vehicle (standard messages only) -> topic_adapter ->
recorder, three processes; the recorded samples are the vehicle's states."""

import numpy as np
import pytest

from ebf_identifier.bag import BagReader
from ebf_identifier.ros2run import get_executable_path
from examples.cart_pendulum import simulate
from tests.integration.graph import python
from tests.integration.graph import REPO
from tests.integration.graph import wait_until

pytestmark = pytest.mark.integration

MAPPING = REPO / 'examples' / 'cart_pendulum_mapping.yaml'


def test_vehicle_adapter_recorder(procs, tmp_path):
    from ebf_identifier_msgs.msg import PlantDescription
    from ebf_identifier_msgs.msg import PlantSample
    from rclpy.serialization import deserialize_message
    exe = lambda name: str(get_executable_path('ebf_identifier', name))  # noqa: E731
    procs.start('recorder', [exe('recorder'), '--ros-args', '-p',
                             f'output:={tmp_path / "bag"}'])
    procs.start('topic_adapter', [exe('topic_adapter'), '--ros-args', '--params-file',
                                  str(MAPPING)])
    assert wait_until(lambda: 'mapping cart_pendulum' in procs.log('topic_adapter') and
                      'ecording' in procs.log('recorder'), 60.0)
    vehicle = procs.start('vehicle', python(str(REPO / 'examples' / 'cart_pendulum.py'),
                                            '--ros-args', '-p', 'duration:=4.0'))
    assert vehicle.wait(120) == 0, procs.log('vehicle')
    assert procs.stop('topic_adapter') == 0, procs.log('topic_adapter')
    assert procs.stop('recorder') == 0, procs.log('recorder')
    reader = BagReader(tmp_path / 'bag')
    samples = [deserialize_message(bytes(m.data), PlantSample)
               for m in reader.messages(topics=['/ebf/plant/sample'])]
    (desc,) = [deserialize_message(bytes(m.data), PlantDescription)
               for m in reader.messages(topics=['/ebf/plant/description'])]
    assert list(desc.time_sources) == ['header.stamp of /cart/joint_states'] * 4 + [
        'receive time of /cart/force']
    assert len(samples) > 200                      # 4 s at 100 Hz, a few lost at most
    x = np.array([s.x for s in samples])
    _, X, _ = simulate(4.0)
    # the samples lie on the vehicle's trajectory: each close to some state it went through
    dist = np.min(np.linalg.norm(x[:, None, :] - X[None, :, :], axis=2), axis=1)
    assert dist.max() < 0.05 * np.abs(X).max()
