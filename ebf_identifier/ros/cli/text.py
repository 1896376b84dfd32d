"""What ``ros2 topic echo`` and ``ros2 topic hz`` print, without rclpy.

:func:`message_to_yaml` renders any generated ROS message as ``rosidl_runtime_py``'s
``message_to_yaml`` does (block-style YAML, fields in ``.msg`` order, sequences longer than
the truncate length cut with ``'...'``); :class:`RateWindow` keeps the receive intervals of
``ros2 topic hz`` and :func:`format_rate` prints them in its two lines.
"""

import array
import collections
import math
import sys

import yaml

from ebf_identifier.core.clock import seconds

__all__ = ['DEFAULT_TRUNCATE_LENGTH', 'RateWindow', 'format_rate', 'message_to_yaml',
           'select_field']

#: elements of a sequence (or characters of a string) ``ros2 topic echo`` prints by default
DEFAULT_TRUNCATE_LENGTH = 128


class _Dumper(yaml.SafeDumper):
    """SafeDumper that keeps the order of the fields (dicts are ordered)."""


def _is_message(value) -> bool:
    return hasattr(value, 'get_fields_and_field_types')


def _convert(value, truncate: int | None):
    """A message field as plain Python (dicts in field order), sequences truncated."""
    if isinstance(value, bytes):
        cut = value if truncate is None else value[:truncate]
        text = ''.join(chr(c) for c in cut)
        return text + '...' if len(cut) < len(value) else text
    if isinstance(value, str):
        return value[:truncate] + '...' if truncate is not None and len(value) > truncate \
            else value
    if isinstance(value, (list, tuple, array.array)) or hasattr(value, 'tolist'):
        items = [_convert(v.item() if hasattr(v, 'item') else v, truncate)
                 for v in (value[:truncate] if truncate is not None else value)]
        if truncate is not None and len(value) > truncate:
            items.append('...')
        return items
    if _is_message(value):
        return {name: _convert(getattr(value, name), truncate)
                for name in value.get_fields_and_field_types()}
    return value


def message_to_yaml(msg, *, truncate_length: int | None = DEFAULT_TRUNCATE_LENGTH) -> str:
    """A message as the YAML text ``ros2 topic echo`` prints (without the ``---`` line).

    :param msg: An instance of a generated ROS message class.
    :param truncate_length: Elements of a sequence (characters of a string) kept; ``None``
        keeps all (``--full-length``).
    """
    return yaml.dump(_convert(msg, truncate_length), Dumper=_Dumper, allow_unicode=True,
                     width=sys.maxsize, default_flow_style=False, sort_keys=False)


def select_field(msg, path: list[str]):
    """The sub-field ``a.b.c`` (given as ``['a', 'b', 'c']``) of a message.

    :raises AttributeError: If a part of the path is not a field (the message names it).
    """
    value = msg
    for part in path:
        if not _is_message(value) or part not in value.get_fields_and_field_types():
            raise AttributeError(f"{type(value).__name__!r} has no field {part!r}")
        value = getattr(value, part)
    return value


class RateWindow:
    """The last ``window`` receive intervals of a topic, as ``ros2 topic hz`` keeps them.

    Times are integer nanoseconds of the caller's clock; a time earlier than the first one
    (a clock reset) starts over.

    :param window: Intervals kept (``ros2 topic hz --window``).
    """

    def __init__(self, window: int = 10000):
        if window < 1:
            raise ValueError(f'window: expected a positive integer, got {window}')
        self.intervals: collections.deque = collections.deque(maxlen=window)
        self.t0: int | None = None
        self.tn: int | None = None
        self._reported: int | None = None

    def add(self, t_ns: int) -> None:
        """Record a message received at ``t_ns``."""
        if self.t0 is None or t_ns < self.t0:
            self.t0 = self.tn = t_ns
            self.intervals.clear()
            return
        self.intervals.append(t_ns - self.tn)
        self.tn = t_ns

    def stats(self) -> tuple[float, float, float, float, int] | None:
        """``(rate Hz, min s, max s, std dev s, window)``, or None before two messages."""
        n = len(self.intervals)
        if n == 0:
            return None
        mean = sum(self.intervals) / n
        # population standard deviation of the intervals, as ros2 topic hz
        std = math.sqrt(sum((d - mean) ** 2 for d in self.intervals) / n)
        rate = 1.0 / seconds(mean) if mean > 0 else 0.0
        return (rate, seconds(min(self.intervals)), seconds(max(self.intervals)),
                seconds(std), n)

    def report(self) -> tuple[float, float, float, float, int] | None:
        """:meth:`stats` once a second of receive time, as ``ros2 topic hz`` prints; else None.

        The first call with intervals only starts the second (ros2cli skips it too).
        """
        if not self.intervals:
            return None
        if self._reported is None or self.tn < self._reported:
            self._reported = self.tn
            return None
        if self.tn < self._reported + 1_000_000_000:
            return None
        self._reported = self.tn
        return self.stats()


def format_rate(stats: tuple[float, float, float, float, int]) -> str:
    """The two lines ``ros2 topic hz`` prints for :meth:`RateWindow.stats`."""
    rate, low, high, std, n = stats
    return (f'average rate: {rate:.3f}\n'
            f'\tmin: {low:.3f}s max: {high:.3f}s std dev: {std:.5f}s window: {n}')
