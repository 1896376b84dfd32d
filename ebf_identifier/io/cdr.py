"""The wire format of the per-sample messages: CDR bytes read and written from numpy.

One module for the format (classic CDR, little endian, as rmw_fastrtps writes it):
reading a ``PlantSample`` in place for admission (the first part), and writing any of the
per-sample messages from numpy through a :class:`Template` (the second part).

**Reading.** The cheap checks of sample admission, on a ``PlantSample``'s serialized bytes.

A flood of rogue samples must cost microseconds each (issue 11, "Bounded resources under
floods"). Deserializing a sample into a Python message costs tens of microseconds, and a
megabyte array copied into Python costs milliseconds, before any check can refuse it. So the
identifier takes samples raw and runs :func:`precheck` on the bytes: it reads the run id,
the lengths and the values of x and u in place (``numpy.frombuffer`` at their offsets, no
copy) and calls the admission's own cheap checks on them
(:func:`~ebf_identifier.core.admission.check_early`). A sample it refuses is refused with
the reason, and the message, that the full path (deserialize, then the same checks) gives;
a sample it passes is deserialized and goes through the full path unchanged. It is an
earlier place for the same rule, never a second rule.

The layout (``msg_defs/msg/PlantSample.msg``, serialized as classic CDR by rmw_fastrtps):
a 4-byte encapsulation header (``00 01``: little endian, ``00 00``: big endian, two option
bytes), then the body, whose alignment is counted from its own start: a primitive of size
``s`` starts at a multiple of ``s`` (OMG DDS-XTypes 1.3, 7.4.1.1, XCDR version 1)::

    int32 header.stamp.sec, uint32 header.stamp.nanosec
    uint32 length L (with the NUL) + L bytes of header.frame_id
    uint64 index                                   (aligned to 8)
    4 x: uint32 count (aligned to 4) + count float64 (aligned to 8; no padding when 0)
         for x, u, x_abs, u_abs
    uint64 run_id                                  (aligned to 8)

Bytes after ``run_id`` are allowed (the serializer may pad). Another encapsulation (e.g.
XCDR2) is left to the full path (:func:`precheck` returns without a verdict).

:func:`read_sample` goes one step further for the identifier's good samples: the same checks,
then the fields themselves, as deserializing the bytes would give them, so that a good sample
is decoded once, not three times (pre-check, ``deserialize_message``, conversion to arrays).
In realtime every sample meets a cold cache (the process slept 10 ms, and other work took
the core), and there the three cost about 350 us a sample against about 150 for one
(docs/graph_performance.md). It decodes only what it is sure of, and leaves the rest to the
full path: a ``frame_id`` that is empty, not NUL-terminated, holds a NUL, is longer than
``SampleHeader.MAX_FRAME_ID`` or is not UTF-8 (where Fast CDR's bounds and rclpy's decoding
decide).

**Writing.** Building an ``IdentifierEstimate`` (about 15 float64 arrays) or a ``PlantSample`` as a Python
message and letting rclpy convert it to C and serialize it costs tens of microseconds per
message, a large part of what a node spends per sample in fast mode (bench/profile_graph.py).
A node publishes the bytes instead (``publisher.publish(bytes)``, rclpy's raw publishing):
the wire format is fixed by the message definition, and within one run the lengths of the
arrays and the strings do not change, so a :class:`Template` lays the message out once --
strings, lengths and padding in place -- and each message only writes its numbers at their
offsets. The bytes are those of ``rclpy.serialization.serialize_message`` of the same message, but
for the alignment padding: Fast CDR leaves it as it finds it in memory (whatever was there;
no reader looks at it), this module writes zeros (tests/unit/test_cdr.py checks every other
byte over random messages: empty arrays, NaN, -0.0, infinities, the largest integers,
non-ASCII names).

The format (classic CDR, little endian, as rmw_fastrtps writes it; OMG DDS-XTypes 1.3,
7.4.1.1, XCDR version 1): a 4-byte encapsulation header ``00 01 00 00``, then the body,
where a primitive of size ``s`` starts at a multiple of ``s`` counted from the body's start;
a string is its uint32 length with the NUL, its UTF-8 bytes and the NUL; a sequence its
uint32 count, then the elements (no alignment for an empty one). Nested messages (headers,
stamps) are their fields in order. Supported: the fields these messages have -- integers,
float64, strings, sequences of float64 (bounded or not) and nested messages of those.

:func:`read_index` reads the
``index`` of a serialized sample or estimate (after the header) in place: what the plant
simulator needs of an estimate to acknowledge its sample.
"""

import struct

import numpy as np

from ebf_identifier.core.admission import SampleRejected
from ebf_identifier.core.admission import check_early

__all__ = ['MAX_FRAME_ID', 'SampleBytes', 'Template', 'fields_of', 'parse', 'precheck', 'read_index',
           'read_sample', 'serialize']

#: Encapsulation identifiers (the first two bytes) of classic CDR, by byte order.
_ENCAPSULATION = {b'\x00\x01': '<', b'\x00\x00': '>'}
_HEADER = 4
_ARRAYS = ('x', 'u', 'x_abs', 'u_abs')
_STAMP = {o: struct.Struct(o + 'iII') for o in _ENCAPSULATION.values()}
_U32 = {o: struct.Struct(o + 'I') for o in _ENCAPSULATION.values()}
_U64 = {o: struct.Struct(o + 'Q') for o in _ENCAPSULATION.values()}
#: Bytes of a ``frame_id`` at most (``SampleHeader.MAX_FRAME_ID``, ``string<=255``).
MAX_FRAME_ID = 255


class SampleBytes:
    """Where the fields of one serialized ``PlantSample`` are (views, no copies).

    :ivar index: the sample index.
    :ivar t_ns: the stamp, ns.
    :ivar run_id: the run id (0: unspecified).
    :ivar x, u, x_abs, u_abs: float64 arrays, shapes ``(len,)``, read-only views of the bytes.
    :ivar frame_id: ``header.frame_id`` (the scenario's name; None: not decoded, :func:`parse`).
    """

    __slots__ = ('index', 't_ns', 'run_id', 'x', 'u', 'x_abs', 'u_abs', 'frame_id')

    def __init__(self, index, t_ns, run_id, x, u, x_abs, u_abs, frame_id=None):
        self.index, self.t_ns, self.run_id = index, t_ns, run_id
        self.x, self.u, self.x_abs, self.u_abs = x, u, x_abs, u_abs
        self.frame_id = frame_id


def _undecodable(size: int, what: str) -> SampleRejected:
    return SampleRejected('shape', f'sample of {size} bytes does not decode as PlantSample '
                          f'({what})')


def _head(buf, order: str) -> tuple:
    """``(sec, nanosec, index, end of index)`` of the header and index that begin a
    serialized ``PlantSample`` or ``IdentifierEstimate`` (offsets from the body's start).

    :raises SampleRejected: ``'shape'``, bytes too short for them.
    """
    size = len(buf)
    end = size - _HEADER
    if end < 12:
        raise _undecodable(size, 'header past the end')
    sec, nanosec, length = _STAMP[order].unpack_from(buf, _HEADER)
    pos = (12 + length + 7) & ~7
    if pos + 8 > end:
        raise _undecodable(size, 'index past the end')
    return sec, nanosec, _U64[order].unpack_from(buf, _HEADER + pos)[0], pos + 8


def read_index(data) -> int | None:
    """The ``uint64 index`` that follows the header (stamp, frame_id) of a serialized
    ``PlantSample`` or ``IdentifierEstimate``, read in place; None for bytes too short or
    not classic CDR."""
    buf = memoryview(data).cast('B')
    order = _ENCAPSULATION.get(bytes(buf[:2])) if len(buf) >= _HEADER else None
    if order is None:
        return None
    try:
        return _head(buf, order)[2]
    except SampleRejected:
        return None


def _layout(data):
    """``(buf, order, index, t_ns, run_id, [(offset, count)] * 4)`` of serialized sample
    ``data``, offsets into ``buf``; None for another encapsulation (see :func:`parse`)."""
    buf = memoryview(data).cast('B')
    size = len(buf)
    if size < _HEADER:
        raise _undecodable(size, 'no encapsulation header')
    order = _ENCAPSULATION.get(bytes(buf[:2]))
    if order is None:
        return None
    end = size - _HEADER
    u32 = _U32[order]
    sec, nanosec, index, pos = _head(buf, order)
    fields = []
    for name in _ARRAYS:
        pos = (pos + 3) & ~3
        if pos + 4 > end:
            raise _undecodable(size, f'length of {name} past the end')
        count = u32.unpack_from(buf, _HEADER + pos)[0]
        pos += 4
        if count:
            pos = (pos + 7) & ~7
        if pos + 8 * count > end:
            raise _undecodable(size, f'{name} past the end')
        fields.append((_HEADER + pos, count))
        pos += 8 * count
    pos = (pos + 7) & ~7
    if pos + 8 > end:
        raise _undecodable(size, 'run_id past the end')
    run_id = _U64[order].unpack_from(buf, _HEADER + pos)[0]
    return buf, order, index, sec * 1_000_000_000 + nanosec, run_id, fields


def _view(buf, order: str, field) -> np.ndarray:
    offset, count = field
    return np.frombuffer(buf, dtype=order + 'f8', count=count, offset=offset)


def parse(data) -> SampleBytes | None:
    """The fields of serialized sample ``data`` (bytes-like), or None for an encapsulation
    other than classic CDR (left to the full path).

    :raises SampleRejected: ``'shape'`` for bytes that cannot be a ``PlantSample`` (a length
        that runs past the end): the full path cannot decode them either.
    """
    layout = _layout(data)
    if layout is None:
        return None
    buf, order, index, t_ns, run_id, fields = layout
    return SampleBytes(index, t_ns, run_id, *(_view(buf, order, f) for f in fields))


def precheck(data, n: int, m: int, current_run: int = 0) -> None:
    """Refuse serialized sample ``data`` if the admission's cheap checks refuse it.

    :param n, m: the identifier's state and input dimensions.
    :param current_run: the current run id (0: none known, any run id passes).
    :raises SampleRejected: ``'foreign_run'``, ``'shape'`` or ``'non_finite'``, with the
        message of :func:`~ebf_identifier.core.admission.check_early`; nothing when the sample
        passes (or is left to the full path).
    """
    read_sample(data, n, m, current_run)


def read_sample(data, n: int, m: int, current_run: int = 0) -> SampleBytes | None:
    """Serialized sample ``data`` checked as :func:`precheck` checks it, and decoded: the
    fields deserializing it would give (``frame_id`` included), the arrays views of the
    bytes. None: the fast path does not decode these bytes (another encapsulation, or a
    ``frame_id`` it leaves to the full path: see the module); deserialize them.

    :raises SampleRejected: as :func:`precheck`.
    """
    layout = _layout(data)
    if layout is None:
        return None
    buf, order, index, t_ns, run_id, (x, u, x_abs, u_abs) = layout
    x, u = _view(buf, order, x), _view(buf, order, u)
    check_early(index, x, u, n, m, run_id=run_id, current_run=current_run,
                x_abs_len=x_abs[1], u_abs_len=u_abs[1])
    length = _U32[order].unpack_from(buf, _HEADER + 8)[0]
    name = bytes(buf[_HEADER + 12:_HEADER + 12 + length])
    if not name or len(name) > MAX_FRAME_ID + 1 or name[-1] != 0 or 0 in name[:-1]:
        return None
    try:
        frame_id = name[:-1].decode()
    except UnicodeDecodeError:
        return None
    return SampleBytes(index, t_ns, run_id, x, u, _view(buf, order, x_abs),
                       _view(buf, order, u_abs), frame_id)


def serialize(index: int, t_ns: int, frame_id: str, x, u, x_abs=None, u_abs=None,
              run_id: int = 0) -> bytes:
    """The classic CDR (little endian) of a ``PlantSample``, laid out as :func:`parse` reads
    it, with arrays of any length: what a publisher of another (or no) definition of the
    type can send, such as a sample beyond the bounds of ``PlantSample.msg``, which its
    Python message class refuses to hold. Publish it with ``publisher.publish(bytes)``.

    :param x_abs, u_abs: default: ``x``, ``u``.
    """
    out = bytearray(b'\x00\x01\x00\x00')
    name = frame_id.encode() + b'\x00'
    out += _STAMP['<'].pack(t_ns // 1_000_000_000, t_ns % 1_000_000_000, len(name)) + name

    def align(k):
        out.extend(b'\x00' * (-(len(out) - _HEADER) % k))
    align(8)
    out += _U64['<'].pack(index)
    for values in (x, u, x if x_abs is None else x_abs, u if u_abs is None else u_abs):
        values = np.asarray(values, dtype='<f8').ravel()
        align(4)
        out += _U32['<'].pack(values.size)
        if values.size:
            align(8)
            out += values.tobytes()
    align(8)
    out += _U64['<'].pack(run_id)
    return bytes(out)


# -------------------------------------------------------------------------- writing
_WRITE_HEADER = b'\x00\x01\x00\x00'        # classic CDR, little endian, no options
_WRITE_BODY = len(_WRITE_HEADER)
#: rosidl primitive type -> struct code (little endian)
_PRIMITIVES = {'boolean': '?', 'octet': 'B', 'char': 'B', 'uint8': 'B', 'int8': 'b',
               'uint16': 'H', 'int16': 'h', 'uint32': 'I', 'int32': 'i', 'uint64': 'Q',
               'int64': 'q', 'float': 'f', 'double': 'd'}
_WRITE_U32 = struct.Struct('<I')


def _is_string(type_name: str) -> bool:
    return type_name == 'string' or type_name.startswith('string<')


def _is_double_sequence(type_name: str) -> bool:
    return type_name == 'sequence<double>' or type_name.startswith('sequence<double,')


def fields_of(msg_class) -> list[tuple[str, str]]:
    """The leaf fields of ``msg_class`` in wire order: ``(dotted name, kind)``, kind a
    primitive type, ``'string'`` or ``'sequence<double>'``; nested messages expanded.

    :raises ValueError: a field of another kind (arrays of fixed size, other sequences).
    """
    out = []
    example = msg_class()
    for name, type_name in msg_class.get_fields_and_field_types().items():
        if type_name in _PRIMITIVES:
            out.append((name, type_name))
        elif _is_string(type_name):
            out.append((name, 'string'))
        elif _is_double_sequence(type_name):
            out.append((name, 'sequence<double>'))
        elif '/' in type_name and '[' not in type_name and '<' not in type_name:
            out += [(f'{name}.{sub}', kind) for sub, kind in
                    fields_of(type(getattr(example, name)))]
        else:
            raise ValueError(f'{msg_class.__name__}.{name}: type {type_name!r} is not '
                             'supported by the CDR template')
    return out


class Template:
    """The serialized form of one ``msg_class`` layout: strings and array lengths fixed.

    :param msg_class: a message class (e.g. ``IdentifierEstimate``).
    :param strings: the value of every string field, by dotted name (``'header.frame_id'``).
    :param counts: the length of every sequence field, by name.

    :meth:`pack` (or :meth:`serialize`) writes the numbers of one message and returns its
    bytes.
    """

    def __init__(self, msg_class, strings: dict, counts: dict):
        self.strings = dict(strings)
        self.counts = dict(counts)
        buf = bytearray(_WRITE_HEADER)
        padding = []

        def align(k):
            pad = -(len(buf) - _WRITE_BODY) % k
            if pad:
                padding.append((len(buf), pad))
                buf.extend(b'\x00' * pad)
        scalars = []                      # (name, offset, struct)
        arrays = []                       # (name, offset, count)
        for name, kind in fields_of(msg_class):
            if kind == 'string':
                raw = self.strings[name].encode() + b'\x00'
                align(4)
                buf += _WRITE_U32.pack(len(raw)) + raw
            elif kind == 'sequence<double>':
                count = int(self.counts[name])
                align(4)
                buf += _WRITE_U32.pack(count)
                if count:
                    align(8)
                    arrays.append((name, len(buf), count))
                    buf += bytes(8 * count)
            else:
                code = struct.Struct('<' + _PRIMITIVES[kind])
                align(code.size)
                scalars.append((name, len(buf), code))
                buf += bytes(code.size)
        self._buf = buf
        self._scalars = tuple((offset, code) for _, offset, code in scalars)
        #: the scalar and the (non-empty) sequence fields, in the order :meth:`pack` takes
        self.scalar_names = tuple(name for name, _, _ in scalars)
        self.array_names = tuple(name for name, _, _ in arrays)
        # every float64 of the body is 8-aligned from the body's start: one view holds them
        # all, and the sequences are slices of it
        self._doubles = np.frombuffer(buf, dtype='<f8', offset=_WRITE_BODY,
                                      count=(len(buf) - _WRITE_BODY) // 8)
        slices = [np.arange((offset - _WRITE_BODY) // 8, (offset - _WRITE_BODY) // 8 + count)
                  for _, offset, count in arrays]
        self._where = np.concatenate(slices) if slices else np.zeros(0, dtype=np.intp)
        self._counts = tuple(count for _, _, count in arrays)
        self.size = len(buf)
        #: ``(offset, length)`` of every run of alignment padding (zeros)
        self.padding = tuple(padding)

    def pack(self, scalars, arrays) -> bytes:
        """The bytes of the message with the numbers ``scalars`` and ``arrays`` (in the order
        of :attr:`scalar_names` and :attr:`array_names`; each array of exactly the
        template's length, any array-like of float64 values, matrices row-major).

        :raises ValueError: an array of another length than the template's.
        """
        buf = self._buf
        for (offset, code), value in zip(self._scalars, scalars):
            code.pack_into(buf, offset, value)
        if self._counts:
            flat = [np.asarray(a, dtype=np.float64).reshape(-1) for a in arrays]
            sizes = tuple(a.size for a in flat)
            if sizes != self._counts:
                raise ValueError(f'arrays of {sizes} values, the template has {self._counts} '
                                 f'({", ".join(self.array_names)})')
            self._doubles[self._where] = np.concatenate(flat)
        return bytes(buf)

    def serialize(self, values: dict) -> bytes:
        """:meth:`pack` of ``values``: every scalar and non-empty sequence field, by
        dotted name."""
        return self.pack([values[name] for name in self.scalar_names],
                         [values[name] for name in self.array_names])
