"""Type checks of ``rosbag2_bagfile_information`` (``metadata.yaml``, or the ``rosbag2`` record).

Every entry the readers use is checked before use, so a wrong-typed value is a one-line
:class:`ebf_identifier.io.bag.errors.BagError` naming its key (``topics_with_message_count[2].
topic_metadata.name: expected a string, got list``), not a ``TypeError`` deep inside. Keys this
project does not use are left as they are; missing keys take their defaults at the use site.
"""

from typing import Any
from typing import Callable

from ebf_identifier.io.bag.errors import BagError

#: What each checked entry must be; a callable checks a nested value.
Check = Callable[[Any, str], None]


def _name(value: Any) -> str:
    return 'null' if value is None else type(value).__name__


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _expect(ok: bool, value: Any, what: str, key: str) -> None:
    if not ok:
        raise BagError(f'{key}: expected {what}, got {_name(value)}')


def _string(value: Any, key: str) -> None:
    _expect(isinstance(value, str), value, 'a string', key)


def _count(value: Any, key: str) -> None:
    _expect(_is_int(value), value, 'a non-negative integer', key)
    if value < 0:
        raise BagError(f'{key}: expected a non-negative integer, got {value}')


def _integer(value: Any, key: str) -> None:
    _expect(_is_int(value), value, 'an integer', key)


def _map_of(fields: dict) -> Check:
    def check(value: Any, key: str) -> None:
        _expect(isinstance(value, dict), value, 'a map', key)
        for name, sub in fields.items():
            if value.get(name) is not None:
                sub(value[name], f'{key}.{name}')
    return check


def _list_of(item: Check) -> Check:
    def check(value: Any, key: str) -> None:
        _expect(isinstance(value, list), value, 'a list', key)
        for i, entry in enumerate(value):
            item(entry, f'{key}[{i}]')
    return check


def _qos(value: Any, key: str) -> None:
    # v9: a sequence of maps; v4-8: the same as one YAML string (parsed by qos_yaml)
    _expect(isinstance(value, (list, str)), value, 'a list or a YAML string', key)


def _string_map(value: Any, key: str) -> None:
    _expect(isinstance(value, dict), value, 'a map of strings', key)
    for name, entry in value.items():
        if not isinstance(name, str) or not isinstance(entry, str):
            raise BagError(f'{key}: expected a map of strings, got {_name(name)}: '
                           f'{_name(entry)}')


_DURATION = _map_of({'nanoseconds': _integer})
_TIME = _map_of({'nanoseconds_since_epoch': _integer})

_TOPIC = _map_of({
    'topic_metadata': _map_of({
        'name': _string, 'type': _string, 'serialization_format': _string,
        'offered_qos_profiles': _qos, 'type_description_hash': _string}),
    'message_count': _count,
})

#: The checked entries of ``rosbag2_bagfile_information``.
BAG_INFORMATION = _map_of({
    'version': _integer,
    'storage_identifier': _string,
    'duration': _DURATION,
    'starting_time': _TIME,
    'message_count': _count,
    'topics_with_message_count': _list_of(_TOPIC),
    'compression_format': _string,
    'compression_mode': _string,
    'relative_file_paths': _list_of(_string),
    'files': _list_of(_map_of({'path': _string, 'starting_time': _TIME,
                               'duration': _DURATION, 'message_count': _count})),
    'custom_data': _string_map,
    'ros_distro': _string,
})


def check_bag_information(data: Any, where: str) -> dict:
    """Check the types of a ``rosbag2_bagfile_information`` map.

    :param data: The parsed document (the whole file: a map with that one key).
    :param where: What to name in errors (the file, or the record).
    :return: The ``rosbag2_bagfile_information`` map.
    :raises BagError: ``<where>: rosbag2_bagfile_information.<key>: expected ..., got ...``.
    """
    if not isinstance(data, dict) or not isinstance(
            data.get('rosbag2_bagfile_information'), dict):
        raise BagError(f'{where}: no rosbag2_bagfile_information map')
    info = data['rosbag2_bagfile_information']
    try:
        BAG_INFORMATION(info, 'rosbag2_bagfile_information')
    except BagError as exc:
        raise BagError(f'{where}: {exc}') from None
    return info


def check_serialized_metadata(data: Any, where: str) -> dict:
    """Check the ``BagMetadata`` of a ``rosbag2`` record (the map itself, not wrapped).

    :raises BagError: As :func:`check_bag_information`.
    """
    return check_bag_information({'rosbag2_bagfile_information': data}, where)
