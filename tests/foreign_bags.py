"""Foreign bags for tests and benchmarks, written by independent writers, standard types only.

Not the project's writer: rosbags' rosbag2 ``Writer`` (uncompressed MCAP, rosbag2 layout
with metadata.yaml), or the mcap library with ``mcap_ros2``'s schema handling (zstd chunks,
one or several ``.mcap`` files in one folder). The data is the cart-pendulum example's:
``sensor_msgs/msg/JointState`` (header stamped) and ``std_msgs/msg/Float64MultiArray``.
"""

import pathlib

from mcap.writer import CompressionType
from mcap_ros2.writer import Writer as McapRos2Writer
import numpy as np
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as RosbagsWriter
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores

from examples.cart_pendulum import simulate

JOINTS, FORCE = '/cart/joint_states', '/cart/force'
JOINT_TYPE, FORCE_TYPE = 'sensor_msgs/msg/JointState', 'std_msgs/msg/Float64MultiArray'
#: the recording's start, ns (a wall-clock date, as a real recording has)
START_NS = 1_750_000_000 * 1_000_000_000
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def cart_data(duration: float, dt: float = 0.01):
    """``(t_ns, X, U)`` of the vehicle: absolute stamps (N,), states (N, 4), force (N,)."""
    t, X, U = simulate(duration, dt)
    return START_NS + np.round(t * 1e9).astype(np.int64), X, U


def _messages(t_ns, X, U, skip=()):
    for k, (stamp, x, u) in enumerate(zip(t_ns, X, U)):
        if k in skip:
            continue
        yield JOINTS, int(stamp), {
            'header': {'stamp': {'sec': int(stamp) // 10**9, 'nanosec': int(stamp) % 10**9},
                       'frame_id': 'cart'},
            'name': ['cart', 'pendulum'], 'position': [float(x[0]), float(x[1])],
            'velocity': [float(x[2]), float(x[3])], 'effort': []}
        # the force message is received 1 ms after the states (it has no header)
        yield FORCE, int(stamp) + 1_000_000, {
            'layout': {'dim': [], 'data_offset': 0}, 'data': [float(u)]}


def write_rosbags(path, t_ns, X, U, skip=()) -> pathlib.Path:
    """An uncompressed rosbag2 MCAP bag written by rosbags."""
    S = TYPESTORE.types
    Header, Time = S['std_msgs/msg/Header'], S['builtin_interfaces/msg/Time']
    JointState, F64 = S[JOINT_TYPE], S[FORCE_TYPE]
    Layout = S['std_msgs/msg/MultiArrayLayout']
    with RosbagsWriter(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {JOINTS: w.add_connection(JOINTS, JOINT_TYPE, typestore=TYPESTORE),
                 FORCE: w.add_connection(FORCE, FORCE_TYPE, typestore=TYPESTORE)}
        for topic, log_ns, d in _messages(t_ns, X, U, skip):
            if topic == JOINTS:
                st = d['header']['stamp']
                msg = JointState(header=Header(stamp=Time(sec=st['sec'], nanosec=st['nanosec']),
                                               frame_id='cart'), name=d['name'],
                                 position=np.array(d['position']),
                                 velocity=np.array(d['velocity']), effort=np.array([]))
                kind = JOINT_TYPE
            else:
                msg = F64(layout=Layout(dim=[], data_offset=0), data=np.array(d['data']))
                kind = FORCE_TYPE
            w.write(conns[topic], log_ns, TYPESTORE.serialize_cdr(msg, kind))
    return pathlib.Path(path)


def write_mcap_zstd(folder, t_ns, X, U, files: int = 1, compression=CompressionType.ZSTD,
                    topics=(JOINTS, FORCE)) -> pathlib.Path:
    """A folder of ``files`` zstd-chunked .mcap files (a split recording), mcap + mcap_ros2."""
    folder = pathlib.Path(folder)
    folder.mkdir(parents=True)
    msgs = [m for m in _messages(t_ns, X, U) if m[0] in topics]
    bounds = np.linspace(0, len(msgs), files + 1).astype(int)
    for i in range(files):
        with open(folder / f'{folder.name}_{i}.mcap', 'wb') as stream:
            w = McapRos2Writer(stream, compression=compression)
            schemas = {JOINTS: w.register_msgdef(JOINT_TYPE, TYPESTORE.generate_msgdef(
                JOINT_TYPE, ros_version=2)[0]), FORCE: w.register_msgdef(
                FORCE_TYPE, TYPESTORE.generate_msgdef(FORCE_TYPE, ros_version=2)[0])}
            for topic, log_ns, d in msgs[bounds[i]:bounds[i + 1]]:
                w.write_message(topic, schemas[topic], d, log_time=log_ns, publish_time=log_ns)
            w.finish()
    return folder
