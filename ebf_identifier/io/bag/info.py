"""A summary of a bag in the form of ``ros2 bag info`` (``rosbag2_py`` ``format_bag_meta_data``).

Times are printed in local time, like ``ros2 bag info``; sizes in binary units.
"""

import time
from typing import Optional

from ebf_identifier.io.bag import schema
from ebf_identifier.io.bag.reader import BagReader

_LABEL = 19  # width of the label column ('Topic information: ')


def format_size(size: int) -> str:
    """Bytes as ``ros2 bag info`` prints them: ``'30.5 KiB'``."""
    value = float(size)
    for unit in ('B', 'KiB', 'MiB', 'GiB', 'TiB'):
        if value < 1024.0 or unit == 'TiB':
            return f'{int(value)} B' if unit == 'B' else f'{value:.1f} {unit}'
        value /= 1024.0
    raise AssertionError('unreachable')


def format_time(ns: Optional[int]) -> str:
    """A time as ``ros2 bag info`` prints it: ``'Apr 27 2023 10:48:01.620330817 (1682...)'``."""
    if ns is None:
        return '(no messages)'
    sec, nsec = divmod(ns, 10**9)
    try:
        text = time.strftime('%b %e %Y %H:%M:%S', time.localtime(sec))
    except (OverflowError, OSError, ValueError):
        text = '(out of range)'
    return f'{text}.{nsec:09d} ({sec}.{nsec:09d})'


def _line(label: str, value: str) -> str:
    return f'{label + ":":<{_LABEL}}{value}'


def format_info(reader: BagReader) -> str:
    """The summary of an opened bag, one fact per line.

    :param reader: The bag.
    :return: Text without a trailing newline.
    """
    meta = reader.metadata_yaml or reader.rosbag2_metadata() or {}
    start, end = reader.start_time, reader.end_time
    duration = (end - start) if start is not None else 0
    lines = [_line('Files', str(reader.files[0].path.name))]
    lines += [' ' * _LABEL + str(f.path.name) for f in reader.files[1:]]
    lines += [
        _line('Bag size', format_size(reader.size)),
        _line('Storage id', str(meta.get('storage_identifier') or 'mcap')),
        _line('ROS Distro', str(meta.get('ros_distro') or 'unknown')),
        _line('Duration', f'{duration // 10**9}.{duration % 10**9:09d}s'),
        _line('Start', format_time(start)),
        _line('End', format_time(end)),
        _line('Messages', str(reader.message_count)),
    ]
    topics = reader.topics()
    if not topics:
        lines.append(_line('Topic information', ''))
    for i, topic in enumerate(topics):
        missing = '' if schema.is_installed(topic.type) else ' (type not installed here)'
        text = (f'Topic: {topic.name} | Type: {topic.type}{missing} | Count: {topic.count} | '
                f'Serialization Format: cdr')
        lines.append(_line('Topic information', text) if i == 0 else ' ' * _LABEL + text)
    lines += [
        _line('Service', '0'),
        'Service information: ',
        _line('Compression', f'{reader.compression} (MCAP chunks)' if reader.compression
              else '(no chunks)'),
    ]
    scenario = reader.custom_data().get('scenario_name')
    if scenario:
        lines.append(_line('Scenario', scenario))
    if reader.recovered:
        lines.append(_line(
            'Recovered', f'{reader.recovered_messages} messages (truncated file, read up to '
                         'its last complete chunk)'))
    return '\n'.join(lines)
