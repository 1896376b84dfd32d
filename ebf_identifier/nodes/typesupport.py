"""What the bag nodes (recorder, replayer) share: message classes by type name, QoS from names.

rclpy has no generic (type-string) publisher or subscription: both need the generated Python
class, imported from the type name (``importlib.import_module('pkg.msg').Type``), even when
they only carry raw bytes (``raw=True`` subscriptions, ``Publisher.publish(bytes)``).
"""

import importlib
from typing import Any

from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy

from ebf_identifier.errors import UserError

__all__ = ['message_class', 'qos_profile']


def message_class(type_name: str) -> Any:
    """Import the Python class of a ROS type such as ``'std_msgs/msg/String'``.

    :raises UserError: If the type's package is not importable here.
    """
    parts = type_name.split('/')
    if len(parts) != 3:
        raise UserError(f'{type_name!r} is not a pkg/msg/Type name')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.{parts[1]}'), parts[2])
    except (ImportError, AttributeError):
        raise UserError(f'message type {type_name} is not installed here '
                        '(its Python package cannot be imported)') from None


def qos_profile(reliability: str, durability: str, depth: int) -> QoSProfile:
    """A KEEP_LAST profile from rosbag2's policy names (``'reliable'``, ``'transient_local'``...).

    :param reliability: ``'reliable'``; anything else is best effort.
    :param durability: ``'transient_local'``; anything else is volatile.
    :param depth: History depth.
    """
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=(ReliabilityPolicy.RELIABLE if reliability == 'reliable'
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if durability == 'transient_local'
                    else DurabilityPolicy.VOLATILE))
