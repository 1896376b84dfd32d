"""Messages <-> arrays: the one place where ROS messages meet the numpy core.

``numpify``-style functions turn a message into plain arrays and numbers; ``msgify``-style
ones build a message from core objects. Stamps are simulation time: ``t`` seconds is
``Time(sec, nanosec)`` with ``round(t * 1e9)`` nanoseconds, and back ``sec + nanosec * 1e-9``;
every path (node, bag replay, tests) converts through :func:`time_from_stamp`, so they all
see bit-identical sample times.
"""

import array

from builtin_interfaces.msg import Time
from ebf_identifier_msgs.msg import IdentifierEstimate
from ebf_identifier_msgs.msg import PlantDescription
from ebf_identifier_msgs.msg import PlantSample
from ebf_identifier_msgs.msg import RunStatus
import numpy as np

__all__ = ['description_msg', 'estimate_msg', 'estimate_to_arrays', 'sample_msg',
           'sample_to_arrays', 'stamp_from_time', 'status_msg', 'time_from_stamp']


def stamp_from_time(t: float) -> Time:
    """Simulation time in s -> ``builtin_interfaces/Time`` (nanosecond resolution)."""
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def time_from_stamp(stamp) -> float:
    """``builtin_interfaces/Time`` -> simulation time in s."""
    return stamp.sec + stamp.nanosec * 1e-9


def _f64(values) -> array.array:
    return array.array('d', np.asarray(values, dtype=float).ravel().tolist())


def sample_msg(sample, frame_id: str) -> PlantSample:
    """A core :class:`~ebf_identifier.core.simulate.PlantSample` as a message."""
    msg = PlantSample()
    msg.header.stamp = stamp_from_time(sample.t)
    msg.header.frame_id = frame_id
    msg.index = int(sample.index)
    msg.x = _f64(sample.x)
    msg.u = _f64(sample.u)
    msg.x_abs = _f64(sample.x_abs)
    msg.u_abs = _f64(sample.u_abs)
    return msg


def sample_to_arrays(msg: PlantSample) -> tuple[int, float, np.ndarray, np.ndarray]:
    """``(index, t, x, u)`` of a sample message (perturbations)."""
    return (msg.index, time_from_stamp(msg.header.stamp), np.array(msg.x, dtype=float),
            np.array(msg.u, dtype=float))


def estimate_msg(est, stamp, frame_id: str) -> IdentifierEstimate:
    """A core :class:`~ebf_identifier.core.identifier.Estimate` as a message."""
    msg = IdentifierEstimate()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.index = int(est.index)
    n, m = est.H.shape
    msg.n, msg.m = n, m
    msg.g = _f64(est.G)
    msg.h = _f64(est.H)
    msg.y = _f64(est.y)
    msg.e = _f64(est.e)
    msg.x_linear = _f64(est.x_linear)
    msg.e_linear = _f64(est.e_linear)
    msg.percent_error = _f64(est.percent_error)
    msg.percent_error_linear = _f64(est.percent_error_linear)
    msg.normalized_error = _f64(est.normalized_error)
    msg.normalized_error_linear = _f64(est.normalized_error_linear)
    msg.lyapunov = float(est.lyapunov)
    msg.gamma_gains = _f64(est.gamma)
    msg.lambda_gains = _f64(est.lam)
    msg.gains_revision = int(est.gains_revision)
    msg.samples_missed = int(est.samples_missed)
    return msg


def estimate_to_arrays(msg: IdentifierEstimate) -> dict:
    """The fields of an estimate message as arrays, matrices reshaped (n, n) / (n, m)."""
    n, m = msg.n, msg.m
    out = {'index': msg.index, 't': time_from_stamp(msg.header.stamp),
           'G': np.array(msg.g).reshape(n, n), 'H': np.array(msg.h).reshape(n, m),
           'gamma': np.array(msg.gamma_gains).reshape(n, n),
           'lam': np.array(msg.lambda_gains).reshape(n, m), 'lyapunov': msg.lyapunov,
           'gains_revision': msg.gains_revision, 'samples_missed': msg.samples_missed}
    for name in ('y', 'e', 'x_linear', 'e_linear', 'percent_error', 'percent_error_linear',
                 'normalized_error', 'normalized_error_linear'):
        out[name] = np.array(getattr(msg, name), dtype=float)
    return out


def description_msg(scenario, plant) -> PlantDescription:
    """What the plant simulator simulates, for ``/ebf/plant/description``."""
    msg = PlantDescription()
    msg.header.stamp = stamp_from_time(0.0)
    msg.header.frame_id = scenario.name
    msg.scenario = scenario.name
    msg.plant = plant.name
    msg.n, msg.m = plant.n, plant.m
    msg.state_names = list(plant.state_names)
    msg.state_units = list(plant.state_units)
    msg.input_names = list(plant.input_names)
    msg.input_units = list(plant.input_units)
    msg.x_ref = _f64(plant.x_ref)
    msg.u_ref = _f64(plant.u_ref)
    msg.dt = float(scenario.dt)
    msg.duration = float(scenario.duration)
    msg.a = _f64(scenario.A)
    msg.b = _f64(scenario.B)
    params = plant.parameters()
    msg.parameter_names = list(params)
    msg.parameter_values = _f64([float(v) for v in params.values()])
    msg.scenario_yaml = scenario.to_yaml()
    return msg


def status_msg(*, node: str, state: int, samples: int, samples_total: int, t: float,
               frame_id: str, message: str = '') -> RunStatus:
    """A :class:`RunStatus` message (``state`` one of ``RunStatus.STARTING`` ...)."""
    msg = RunStatus()
    msg.header.stamp = stamp_from_time(t)
    msg.header.frame_id = frame_id
    msg.node = node
    msg.state = state
    msg.samples = int(samples)
    msg.samples_total = int(samples_total)
    msg.message = message
    return msg
