"""The per-sample messages as CDR bytes, written from numpy without a Python message.

Building an ``IdentifierEstimate`` (about 15 float64 arrays) or a ``PlantSample`` as a Python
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

:func:`read_index` (:func:`ebf_identifier.core.cdr_check.read_index`, re-exported) reads the
``index`` of a serialized sample or estimate (after the header) in place: what the plant
simulator needs of an estimate to acknowledge its sample.
"""

import struct

import numpy as np

from ebf_identifier.core.cdr_check import read_index

__all__ = ['Template', 'fields_of', 'read_index']

_HEADER = b'\x00\x01\x00\x00'        # classic CDR, little endian, no options
_BODY = len(_HEADER)
#: rosidl primitive type -> struct code (little endian)
_PRIMITIVES = {'boolean': '?', 'octet': 'B', 'char': 'B', 'uint8': 'B', 'int8': 'b',
               'uint16': 'H', 'int16': 'h', 'uint32': 'I', 'int32': 'i', 'uint64': 'Q',
               'int64': 'q', 'float': 'f', 'double': 'd'}
_U32 = struct.Struct('<I')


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
        buf = bytearray(_HEADER)
        padding = []

        def align(k):
            pad = -(len(buf) - _BODY) % k
            if pad:
                padding.append((len(buf), pad))
                buf.extend(b'\x00' * pad)
        scalars = []                      # (name, offset, struct)
        arrays = []                       # (name, offset, count)
        for name, kind in fields_of(msg_class):
            if kind == 'string':
                raw = self.strings[name].encode() + b'\x00'
                align(4)
                buf += _U32.pack(len(raw)) + raw
            elif kind == 'sequence<double>':
                count = int(self.counts[name])
                align(4)
                buf += _U32.pack(count)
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
        self._doubles = np.frombuffer(buf, dtype='<f8', offset=_BODY,
                                      count=(len(buf) - _BODY) // 8)
        slices = [np.arange((offset - _BODY) // 8, (offset - _BODY) // 8 + count)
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
