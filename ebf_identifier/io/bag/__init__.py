"""MCAP bags in rosbag2's layout (Jazzy, metadata v9), on the mcap library; no rclpy.

Write with :class:`BagWriter`, read with :class:`BagReader`, summarise with
:func:`format_info`. Errors are :class:`BagError` (a one-line
:class:`ebf_identifier.core.errors.UserError`). See docs/bags.md.
"""

from ebf_identifier.io.bag.errors import BagError
from ebf_identifier.io.bag.info import format_info
from ebf_identifier.io.bag.qos_yaml import adapt_request_to_offers
from ebf_identifier.io.bag.qos_yaml import dump_profiles
from ebf_identifier.io.bag.qos_yaml import offered_profile
from ebf_identifier.io.bag.qos_yaml import parse_profiles
from ebf_identifier.io.bag.reader import BagMessage
from ebf_identifier.io.bag.reader import BagReader
from ebf_identifier.io.bag.reader import TopicInfo
from ebf_identifier.io.bag.schema import is_installed
from ebf_identifier.io.bag.schema import message_definition
from ebf_identifier.io.bag.schema import type_hash
from ebf_identifier.io.bag.writer import BagWriter

__all__ = [
    'BagError', 'BagMessage', 'BagReader', 'BagWriter', 'TopicInfo', 'adapt_request_to_offers',
    'dump_profiles', 'format_info', 'is_installed', 'message_definition', 'offered_profile',
    'parse_profiles', 'type_hash',
]
