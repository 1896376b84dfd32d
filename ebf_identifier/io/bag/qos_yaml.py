"""Offered QoS profiles in rosbag2's YAML form (metadata version 9), without rclpy.

rosbag2 stores, per topic, the QoS of every publisher it recorded from
(``rosbag2_storage/src/rosbag2_storage/qos.cpp``, ``serialize_rclcpp_qos_vector(..., 9)``): a YAML
sequence of maps with the keys of :data:`KEYS`, policies as strings
(``rmw/src/qos_string_conversions.c``), durations as ``{sec, nsec}`` with "infinite"
``{sec: 9223372036, nsec: 854775807}``. In an MCAP channel it is the YAML *string*; in
``metadata.yaml`` (v9) the same sequence as YAML nodes.

A profile given to :func:`dump_profiles` is a plain dict with those keys, or any object with the
attributes of ``rclpy.qos.QoSProfile`` (enums with ``.name``, durations with ``.nanoseconds``).
"""

from typing import Any
from typing import Iterable
from typing import Mapping

import yaml

from ebf_identifier.io.bag.errors import BagError
from ebf_identifier.io.bag.files import load_yaml

#: The keys of one profile, in rosbag2's order.
KEYS = ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan', 'liveliness',
        'liveliness_lease_duration', 'avoid_ros_namespace_conventions')

DURATION_KEYS = ('deadline', 'lifespan', 'liveliness_lease_duration')

#: Policy names indexed by the rmw enum value (``rmw/types.h``), for v<=8 int policies.
POLICY_NAMES = {
    'history': ('system_default', 'keep_last', 'keep_all', 'unknown'),
    'reliability': ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available'),
    'durability': ('system_default', 'transient_local', 'volatile', 'unknown', 'best_available'),
    'liveliness': ('system_default', 'automatic', 'manual_by_node', 'manual_by_topic', 'unknown',
                   'best_available'),
}

#: ``RMW_DURATION_INFINITE`` as nanoseconds (int64 max) and as ``{sec, nsec}``.
INFINITE_NS = 2**63 - 1
INFINITE = {'sec': 9223372036, 'nsec': 854775807}

#: What a graph-discovered offer has for history (DDS discovery does not carry it).
DISCOVERED_HISTORY = {'history': 'unknown', 'depth': 0}


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + '...'


def _get(profile: Any, key: str) -> Any:
    if isinstance(profile, Mapping):
        return profile.get(key)
    return getattr(profile, key, None)


def _policy(key: str, value: Any, default: str) -> str:
    names = POLICY_NAMES[key]
    if value is None:
        return default
    name = getattr(value, 'name', None)  # rclpy enums (IntEnum): check before int
    if isinstance(name, str):
        value = name
    if isinstance(value, bool):
        raise BagError(f'QoS {key}: {value!r} is not a policy')
    if isinstance(value, int):
        if 0 <= value < len(names):
            return names[value]
        raise BagError(f'QoS {key}: {value} is not one of the rmw values 0..{len(names) - 1}')
    text = str(value).lower()
    if text not in names:
        raise BagError(f'QoS {key}: {_short(value)} is not one of {", ".join(names)}')
    return text


def _duration(key: str, value: Any) -> dict:
    if value is None:
        return {'sec': 0, 'nsec': 0}
    if isinstance(value, Mapping):
        try:
            ns = int(value['sec']) * 10**9 + int(value['nsec'])
        except (KeyError, TypeError, ValueError, OverflowError):
            raise BagError(f'QoS {key}: {_short(value)} is not {{sec, nsec}}') from None
    elif hasattr(value, 'nanoseconds'):
        ns = int(value.nanoseconds)
    elif isinstance(value, int) and not isinstance(value, bool):
        ns = value
    else:
        raise BagError(f'QoS {key}: {_short(value)} is not a duration')
    ns = min(max(ns, 0), INFINITE_NS)
    return {'sec': ns // 10**9, 'nsec': ns % 10**9}


def normalize_profile(profile: Any) -> dict:
    """Turn one offered profile (dict or QoSProfile-like) into rosbag2's v9 dict form.

    Missing fields take the values of an unspecified rmw profile (system_default, 0 durations).

    :param profile: A mapping with the keys of :data:`KEYS`, or an object with those attributes.
    :return: A dict with exactly the keys of :data:`KEYS`, policies as lower-case strings.
    :raises BagError: If a policy or duration cannot be understood.
    """
    depth = _get(profile, 'depth')
    try:
        depth = int(depth or 0)
    except (TypeError, ValueError, OverflowError):
        raise BagError(f'QoS depth: {_short(depth)} is not an integer') from None
    out = {
        'history': _policy('history', _get(profile, 'history'), 'system_default'),
        'depth': depth,
        'reliability': _policy('reliability', _get(profile, 'reliability'), 'system_default'),
        'durability': _policy('durability', _get(profile, 'durability'), 'system_default'),
    }
    for key in ('deadline', 'lifespan'):
        out[key] = _duration(key, _get(profile, key))
    out['liveliness'] = _policy('liveliness', _get(profile, 'liveliness'), 'system_default')
    out['liveliness_lease_duration'] = _duration(
        'liveliness_lease_duration', _get(profile, 'liveliness_lease_duration'))
    out['avoid_ros_namespace_conventions'] = bool(
        _get(profile, 'avoid_ros_namespace_conventions') or False)
    return out


def offered_profile(profile: Any) -> dict:
    """Normalise a publisher's QoS as a graph-discovered offer: history unknown, depth 0.

    This is what rosbag2 records from ``get_publishers_info_by_topic`` (history is not
    discovered), so a bag made here and one made by ``ros2 bag record`` carry the same offers.

    :param profile: As for :func:`normalize_profile`.
    """
    out = normalize_profile(profile)
    out.update(DISCOVERED_HISTORY)
    return out


def dump_profiles(profiles: Iterable[Any]) -> str:
    """Serialise offered QoS profiles into rosbag2's v9 YAML string (an MCAP channel's value).

    :param profiles: Dicts or QoSProfile-like objects, see :func:`normalize_profile`.
    :return: YAML block sequence; ``'[]'`` for none, like yaml-cpp.
    """
    items = [normalize_profile(p) for p in profiles]
    if not items:
        return '[]'
    return yaml.safe_dump(items, default_flow_style=False, sort_keys=False).rstrip('\n')


def parse_profiles(text: Any) -> list[dict]:
    """Parse offered QoS profiles from YAML (v9 strings or v<=8 ints) into v9 dicts.

    :param text: The YAML string of an MCAP channel or a v4-8 ``metadata.yaml``, or the already
        parsed sequence of a v9 ``metadata.yaml``; ``''`` or None give ``[]``.
    :raises BagError: If it is not a sequence of profiles.
    """
    if text is None or text == '':
        return []
    if isinstance(text, str):
        data = load_yaml(text, 'offered_qos_profiles')
    else:
        data = text
    if data is None:
        return []
    if not isinstance(data, list) or not all(isinstance(p, Mapping) for p in data):
        raise BagError(f'offered_qos_profiles is not a sequence of maps: {_short(data)}')
    return [normalize_profile(p) for p in data]


def adapt_request_to_offers(offers: Iterable[Any]) -> dict:
    """Reliability and durability to request, as rosbag2's ``adapt_request_to_offers``.

    Reliable only if every offer is reliable, transient_local only if every offer is; otherwise
    best_effort / volatile, which connect to any publisher. No offers: reliable, volatile.

    :param offers: Offered profiles (dicts or QoSProfile-like).
    :return: ``{'reliability': ..., 'durability': ..., 'mixed': bool}``; ``mixed`` is True when
        the offers disagree (rosbag2 warns then).
    """
    items = [normalize_profile(p) for p in offers]
    if not items:
        return {'reliability': 'reliable', 'durability': 'volatile', 'mixed': False}
    reliable = [p['reliability'] == 'reliable' for p in items]
    latched = [p['durability'] == 'transient_local' for p in items]
    return {
        'reliability': 'reliable' if all(reliable) else 'best_effort',
        'durability': 'transient_local' if all(latched) else 'volatile',
        'mixed': (any(reliable) and not all(reliable)) or (any(latched) and not all(latched)),
    }
