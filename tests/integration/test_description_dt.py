"""The sample step travels as integer ns (PlantDescription.dt_ns), and old bags still read.

A bag recorded before ``PlantDescription`` had ``dt_ns`` holds descriptions of the old layout,
``float64 dt`` only. Such a bag is written here by an independent writer (rosbags' rosbag2
``Writer``) with the old definition -- today's ``.msg`` without its last field, ``dt_ns``,
which was appended after everything else -- and read back: by the package's reader
(:func:`~ebf_identifier.ros.history.description_from_bag`), whose step must be that of the
recorded dt; and replayed into a live identifier whose own scenario has another dt, which
must take the plant's step from the replayed description (a replayer that sent the old bytes
as they are would leave the identifier unable to decode the description: it would then run
on its own dt and count every sample as a gap).
"""

import pathlib
import re

from ament_index_python.packages import get_package_share_directory
import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer
from rosbags.typesys import get_types_from_msg
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores

from ebf_identifier.core.clock import dt_ns
from ebf_identifier.core.clock import sample_time_ns
from ebf_identifier.core.simulate import PlantSimulation
from ebf_identifier.graph.harness import scenario_copy
from ebf_identifier.io import topics
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.ros.conversions import description_dt_ns
from ebf_identifier.ros.conversions import description_msg
from ebf_identifier.ros.conversions import sample_cdr
from ebf_identifier.ros.history import DESCRIPTION_TYPE
from ebf_identifier.ros.history import description_from_bag
from ebf_identifier.ros.ros2run import get_executable_path

pytestmark = pytest.mark.integration

SAMPLE_TYPE = 'ebf_identifier_msgs/msg/PlantSample'
HEADER_TYPE = 'ebf_identifier_msgs/msg/SampleHeader'
#: the plant's step in the bag (its scenario's), and the identifier's own (another)
PLANT_DT, OWN_DT = 0.02, 0.01
START_NS = 1_750_000_000 * 1_000_000_000


def _msg_text(kind: str) -> str:
    share = pathlib.Path(get_package_share_directory('ebf_identifier_msgs'))
    return (share / 'msg' / f'{kind.rsplit("/", 1)[1]}.msg').read_text()


def old_description_text() -> str:
    """PlantDescription as it was before dt_ns: today's definition without its last field."""
    text = _msg_text(DESCRIPTION_TYPE)
    lines = text.rstrip('\n').splitlines()
    assert lines[-1] == 'int64 dt_ns', lines[-1]          # the field is the last one
    keep = [line for line in lines if not line.startswith('int64 dt_ns')]
    return '\n'.join(keep) + '\n'


def write_old_bag(path, scenario, run_id: int = 7) -> pathlib.Path:
    """A rosbag2 MCAP bag by rosbags: the old-layout description, then every sample."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for kind, text in ((HEADER_TYPE, _msg_text(HEADER_TYPE)),
                       (SAMPLE_TYPE, _msg_text(SAMPLE_TYPE)),
                       (DESCRIPTION_TYPE, old_description_text())):
        types.update(get_types_from_msg(text, kind))
    store.register(types)
    assert 'dt_ns' not in store.types[DESCRIPTION_TYPE].__dataclass_fields__
    new = description_msg(scenario, scenario.make_plant(), run_id)
    fields = {}
    for name in new.get_fields_and_field_types():
        if name == 'dt_ns':
            continue                                       # the field the old layout lacks
        value = getattr(new, name)
        if name == 'header':
            S = store.types
            value = S['std_msgs/msg/Header'](stamp=S['builtin_interfaces/msg/Time'](
                sec=0, nanosec=0), frame_id=new.header.frame_id)
        elif hasattr(value, 'tolist') or hasattr(value, 'typecode'):
            value = np.array(value, dtype=float)
        elif isinstance(value, list):
            value = list(value)
        fields[name] = value
    old = store.types[DESCRIPTION_TYPE](**fields)
    latched = [{'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
                'durability': 'transient_local', 'deadline': {'sec': 0, 'nsec': 0},
                'lifespan': {'sec': 0, 'nsec': 0}, 'liveliness': 'automatic',
                'liveliness_lease_duration': {'sec': 0, 'nsec': 0},
                'avoid_ros_namespace_conventions': False}]
    stream = [dict(latched[0], durability='volatile')]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        desc = w.add_connection(topics.DESCRIPTION, DESCRIPTION_TYPE, typestore=store,
                                offered_qos_profiles=_qos(latched))
        samples = w.add_connection(topics.SAMPLE, SAMPLE_TYPE, typestore=store,
                                   offered_qos_profiles=_qos(stream))
        w.write(desc, START_NS, store.serialize_cdr(old, DESCRIPTION_TYPE))
        for s in PlantSimulation(scenario):
            w.write(samples, START_NS + 1_000_000 + int(s.t_ns),
                    sample_cdr(s, scenario.name, run_id))
    return pathlib.Path(path)


def _qos(profiles):
    """The offered QoS as rosbags takes it (its Qos objects)."""
    from rosbags.rosbag2.metadata import parse_qos
    return parse_qos(profiles) if callable(parse_qos) else profiles


@pytest.fixture
def plant_scenario(tmp_path):
    return scenario_copy(tmp_path, 'spring_stiffness_step',
                         **{'simulation.duration': 4.0, 'simulation.dt': PLANT_DT})


def test_an_old_bags_description_reads_with_the_step_of_its_dt(tmp_path, plant_scenario):
    scenario = load_scenario(plant_scenario)
    bag = write_old_bag(tmp_path / 'old', scenario)
    desc = description_from_bag(bag)
    assert desc is not None
    assert desc.dt_ns == dt_ns(PLANT_DT) == 20_000_000 and desc.dt == PLANT_DT
    # every other field as recorded
    want = description_msg(scenario, scenario.make_plant(), 7)
    for name in want.get_fields_and_field_types():
        if name not in ('header', 'dt_ns'):
            a, b = getattr(desc, name), getattr(want, name)
            assert (list(a) == list(b)) if hasattr(a, '__len__') and not isinstance(a, str) \
                else a == b, name
    # today's message states its step itself; without one, its dt gives it
    assert description_dt_ns(want) == want.dt_ns == dt_ns(PLANT_DT)
    want.dt_ns = 0
    assert description_dt_ns(want) == dt_ns(PLANT_DT)
    want.dt_ns, want.dt = -5, 0.02
    assert description_dt_ns(want) is None


def test_an_old_bag_replayed_gives_a_live_identifier_the_plants_step(tmp_path, procs, graph,
                                                                       plant_scenario):
    from diagnostic_msgs.msg import DiagnosticArray
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from ebf_identifier.nodes import qos
    scenario = load_scenario(plant_scenario)
    bag = write_old_bag(tmp_path / 'old', scenario)
    (tmp_path / 'own').mkdir()
    own = scenario_copy(tmp_path / 'own', 'spring_stiffness_step',
                        **{'simulation.duration': 4.0, 'simulation.dt': OWN_DT})
    estimates, diagnostics = {}, []
    listen = graph.node.create_subscription(IdentifierEstimate, topics.ESTIMATE,
                                            lambda m: estimates.setdefault(int(m.index), m),
                                            qos.STREAM_DEEP)
    graph.node.create_subscription(
        DiagnosticArray, topics.DIAGNOSTICS,
        lambda msg: diagnostics.extend((s.level[0] if isinstance(s.level, bytes) else s.level,
                                        s.message, {kv.key: kv.value for kv in s.values})
                                       for s in msg.status), qos.DIAGNOSTICS)
    exe = str(get_executable_path('ebf_identifier', 'identifier'))
    procs.start('identifier', [exe, '--ros-args', '--params-file', str(own)])
    # this test hears every estimate: matched to the identifier before the replay starts
    assert graph.spin_until(lambda: listen.get_publisher_count() >= 1, 120.0), \
        procs.log('identifier')
    player = procs.start('replayer', [str(get_executable_path('ebf_identifier', 'replayer')),
                                      '--ros-args', '-p', f'bag:={bag}', '-p', 'mode:=fast',
                                      '-p', 'wait_for_subscribers:=1'])
    total = scenario.samples_total
    assert graph.spin_until(lambda: player.poll() is not None, 180.0), procs.log('replayer')
    assert player.returncode == 0, procs.log('replayer')
    assert graph.spin_until(lambda: len(estimates) >= total and any(
        d[2].get('last_index') == str(total - 1) for d in diagnostics), 120.0), \
        (len(estimates), diagnostics[-1:], procs.log('identifier'))
    # the plant's step, not the identifier's own: no sample is a gap
    assert sorted(estimates) == list(range(total))
    assert all(e.samples_missed == 0 for e in estimates.values())
    assert [e.header.stamp.sec * 10**9 + e.header.stamp.nanosec
            for _, e in sorted(estimates.items())] == list(
        sample_time_ns(np.arange(total), dt_ns(PLANT_DT)))
    level, message, values = [d for d in diagnostics if d[0] == 2][-1]
    assert re.search(r"simulation.dt = 0.01 s .* disagrees with the plant's dt = 0.02 s",
                     message), message
    assert values['dt'] == '0.02' and values['gaps'] == '0' and values['samples_missed'] == '0'
    assert 'recorded before PlantDescription.dt_ns' in procs.log('replayer')
