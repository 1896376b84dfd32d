"""Deterministic messages of every project type, built alike in the test and its peer process.

For each type: ``empty`` (default fields, every array empty), ``small`` (a realistic one)
and ``large`` (every array 10,000 elements long, or as long as its bound allows, e.g.
PlantSample's 64 states: values that exercise the encoding: signed zero, subnormals, huge and
tiny magnitudes, infinities).
"""

import array
import math

from ebf_identifier_msgs.msg import IdentifierEstimate
from ebf_identifier_msgs.msg import PlantDescription
from ebf_identifier_msgs.msg import PlantSample
from ebf_identifier_msgs.msg import RunStatus
from ebf_identifier_msgs.msg import SampleRejection

TYPES = {'PlantSample': PlantSample, 'PlantDescription': PlantDescription,
         'IdentifierEstimate': IdentifierEstimate, 'RunStatus': RunStatus,
         'SampleRejection': SampleRejection}
VARIANTS = ('empty', 'small', 'large')
LARGE = 10_000
_SPECIAL = [0.0, -0.0, 5e-324, 1e-300, 1e300, math.inf, -math.inf, math.pi, -1.5]


def _doubles(n: int, seed: int) -> array.array:
    vals = [_SPECIAL[i % len(_SPECIAL)] if i % 97 == 0 else math.sin(seed + 0.37 * i) * 10 ** (
        (i % 13) - 6) for i in range(n)]
    return array.array('d', vals)


def _strings(n: int, seed: int) -> list[str]:
    return [f's{seed}-{i}-\u00e9\u03b3' for i in range(n)]


def build(type_name: str, variant: str):
    """The message ``type_name`` (a key of TYPES) in ``variant`` (one of VARIANTS)."""
    cls = TYPES[type_name]
    msg = cls()
    if variant == 'empty':
        return msg
    size = LARGE if variant == 'large' else 4
    seed = sum(map(ord, type_name)) + size
    msg.header.stamp.sec = 12
    msg.header.stamp.nanosec = 340_000_000
    msg.header.frame_id = f'{type_name}-{variant}'
    for k, (name, ftype) in enumerate(cls.get_fields_and_field_types().items()):
        if name == 'header':
            continue
        if ftype == 'sequence<double>':
            setattr(msg, name, _doubles(size, seed + k))
        elif ftype.startswith('sequence<double, '):         # bounded: float64[<=N]
            setattr(msg, name, _doubles(min(size, int(ftype[17:-1])), seed + k))
        elif ftype == 'sequence<string>':
            setattr(msg, name, _strings(size if variant == 'large' else 3, seed + k))
        elif ftype == 'string':
            setattr(msg, name, f'{name}-{variant}-' + 'x' * (size if variant == 'large' else 5))
        elif ftype == 'double':
            setattr(msg, name, -0.125 * (k + 1))
        elif ftype in ('uint64', 'uint32', 'uint8'):
            bits = {'uint64': 64, 'uint32': 32, 'uint8': 8}[ftype]
            setattr(msg, name, (2 ** bits - 1 - k) if variant == 'large' else k + 1)
        elif ftype in ('int64', 'int32'):
            bits = {'int64': 64, 'int32': 32}[ftype]
            setattr(msg, name, (-2 ** (bits - 1) + k) if variant == 'large' else 10_000_000 * k)
        else:
            raise AssertionError(f'no builder for {type_name}.{name}: {ftype}')
    return msg
