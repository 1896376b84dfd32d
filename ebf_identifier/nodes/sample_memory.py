"""The identifier's memory under floods of huge samples: a bounded reader of samples.

Fast DDS receives and reassembles a sample before any callback can refuse it. rmw_fastrtps
gives every reader the ``PREALLOCATED_WITH_REALLOC`` history memory policy, whose buffers
grow to the biggest sample they have held and stay that size: a flood of 8 MB samples grew
the identifier by 1.0 to 2.3 GiB, for good (issue 11; docs/failure.md, "Floods"). Fast DDS
2.14 refuses a sample bigger than the reader's buffers only with the ``PREALLOCATED`` policy
(``ReaderHistory::can_change_be_added_nts``, on the sample size a first fragment announces,
before anything is allocated), and only a type with a maximum serialized size gives buffers
of a known size. So:

- ``PlantSample`` is bounded (``msg_defs/msg/PlantSample.msg``: ``MAX_STATES``,
  ``MAX_INPUTS``, ``SampleHeader.MAX_FRAME_ID``; about 2.4 KB at most);
- the shipped Fast DDS profiles (``config/fastdds/localhost_only.xml``,
  ``bounded_samples.xml``) give the reader of ``/ebf/plant/sample`` ``PREALLOCATED``, and
  restate rmw_fastrtps' own choices for every other endpoint;
- rmw_fastrtps honours an XML memory policy only with ``RMW_FASTRTPS_USE_QOS_FROM_XML=1``
  (then it leaves memory policy, data sharing and publication mode of every endpoint of the
  process to the XML), so :func:`bound_sample_memory` sets it in the identifier's own
  environment before ROS starts, where one of those profiles is in effect.

A profile of the user's own, or ``RMW_FASTRTPS_USE_QOS_FROM_XML`` set already, is left as it
is (the user's file decides), as is another rmw implementation.
"""

import os
import pathlib

from ebf_identifier.scenario_io import config_dir

__all__ = ['PROFILES', 'bound_sample_memory']

#: the shipped profiles that bound the sample reader (in ``config/fastdds``)
PROFILES = ('localhost_only.xml', 'bounded_samples.xml')
_FILE = 'FASTRTPS_DEFAULT_PROFILES_FILE'
_FROM_XML = 'RMW_FASTRTPS_USE_QOS_FROM_XML'


def _shipped(path: str) -> bool:
    p = pathlib.Path(path)
    return p.name in PROFILES and p.parent.name == 'fastdds'


def bound_sample_memory(env=None) -> str | None:
    """Make the sample reader of the process bounded, in ``env`` (default ``os.environ``),
    before ``rclpy.init``; return what was done (one line, for the log), None if nothing.

    No profile (or an empty name): ``bounded_samples.xml``. A shipped profile: kept. Either
    way ``RMW_FASTRTPS_USE_QOS_FROM_XML=1``. Nothing for a profile of the user's own, a
    ``RMW_FASTRTPS_USE_QOS_FROM_XML`` already set, or an rmw other than rmw_fastrtps_cpp.
    """
    env = os.environ if env is None else env
    if env.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') != 'rmw_fastrtps_cpp':
        return None
    if _FROM_XML in env:
        return None
    current = env.get(_FILE) or None
    if current is None:
        profile = config_dir() / 'fastdds' / 'bounded_samples.xml'
        if not profile.is_file():
            return None
        env[_FILE] = current = str(profile)
    elif not _shipped(current):
        return None
    env[_FROM_XML] = '1'
    return (f'samples bounded in memory: Fast DDS profile {pathlib.Path(current).name}, '
            f'{_FROM_XML}=1')
