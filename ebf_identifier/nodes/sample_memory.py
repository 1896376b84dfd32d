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

Fast DDS finds a reader's profile by the full name of its ROS topic, so the shipped files
bound ``/ebf/plant/sample`` only. An identifier in a namespace (``--ros-args -r
__ns:=/fleet/p1``, as ``run --fleet`` starts them) or with its sample topic remapped reads
another name: :func:`sample_topic` works that name out of the process's ``--ros-args`` as
rcl will, and :func:`bound_sample_memory` then points Fast DDS at a copy of the shipped
profile with the same bounded reader under that name too (a file in the temporary folder,
removed when the process exits). The node checks the name it really got
(:func:`is_bounded`) and says so in its log where the two differ.
"""

import atexit
import os
import pathlib
import re
import tempfile

from ebf_identifier.io.scenario_file import config_dir

__all__ = ['PROFILES', 'bound_sample_memory', 'is_bounded', 'sample_topic']

#: the shipped profiles that bound the sample reader (in ``config/fastdds``)
PROFILES = ('localhost_only.xml', 'bounded_samples.xml')
_FILE = 'FASTRTPS_DEFAULT_PROFILES_FILE'
_FROM_XML = 'RMW_FASTRTPS_USE_QOS_FROM_XML'
#: the topic the shipped profiles bound, and the node's name (for rules given to one node)
_SAMPLE, _NODE = '/ebf/plant/sample', 'identifier'
#: the reader names bounded in this process (set by bound_sample_memory)
_BOUNDED: set = set()


def _shipped(path: str) -> bool:
    p = pathlib.Path(path)
    return p.name in PROFILES and p.parent.name == 'fastdds'


def _ros_args(args) -> list[str]:
    """The arguments between ``--ros-args`` and ``--`` (or the end), every such group."""
    out, inside = [], False
    for a in args:
        if a == '--ros-args':
            inside = True
        elif a == '--':
            inside = False
        elif inside:
            out.append(a)
    return out


def _remaps(args) -> list[tuple[str, str]]:
    """``(from, to)`` of the remap rules in ``args`` that apply to the identifier node."""
    ros, rules = _ros_args(args), []
    for i, a in enumerate(ros):
        if a in ('-r', '--remap') and i + 1 < len(ros):
            rule = ros[i + 1]
            m = re.fullmatch(r'(?:([A-Za-z_][\w]*):)?([^:=]+):=(.*)', rule)
            if m and m.group(1) in (None, _NODE):
                rules.append((m.group(2), m.group(3)))
    return rules


def _absolute(name: str, namespace: str) -> str:
    if name.startswith('~'):
        name = f'{_NODE}{name[1:]}'
    return name if name.startswith('/') else f'{namespace.rstrip("/")}/{name}'


def sample_topic(args=None) -> str:
    """The full name of the identifier's sample topic, from the ``--ros-args`` in ``args``
    (default ``sys.argv``) as rcl resolves it: the namespace of the last ``__ns:=`` rule,
    then the first remap rule whose name matches the topic's."""
    import sys
    args = sys.argv if args is None else args
    rules = _remaps(args)
    namespace = '/'
    for src, dst in rules:
        if src == '__ns':
            namespace = dst if dst.startswith('/') else '/' + dst
    topic = _absolute(_SAMPLE.lstrip('/'), namespace)
    for src, dst in rules:
        if not src.startswith('__') and _absolute(src, namespace) == topic:
            return _absolute(dst, namespace)
    return topic


def is_bounded(topic: str) -> bool:
    """Whether this process bounded the reader of ``topic`` (the name the node got)."""
    return topic in _BOUNDED


def _with_reader(profile: pathlib.Path, topic: str) -> pathlib.Path:
    """A copy of the shipped ``profile`` that bounds the reader of ``topic`` as well."""
    text = profile.read_text(encoding='utf-8')
    block = re.search(rf'( *)<data_reader profile_name="{re.escape(_SAMPLE)}">.*?'
                      r'</data_reader>\n', text, flags=re.S)
    if block is None:
        raise ValueError(f'{profile}: no data_reader profile for {_SAMPLE}')
    copy = block.group(0).replace(f'"{_SAMPLE}"', f'"{topic}"')
    fd, name = tempfile.mkstemp(prefix='ebf_identifier_fastdds_', suffix='.xml')
    with os.fdopen(fd, 'w', encoding='utf-8') as f:
        f.write(text[:block.end()] + copy + text[block.end():])
    atexit.register(_remove, name)
    return pathlib.Path(name)


def _remove(name: str) -> None:
    try:
        os.unlink(name)
    except OSError:
        pass


def bound_sample_memory(env=None, args=None) -> str | None:
    """Make the sample reader of the process bounded, in ``env`` (default ``os.environ``),
    before ``rclpy.init``; return what was done (one line, for the log), None if nothing.

    No profile (or an empty name): ``bounded_samples.xml``. A shipped profile: kept. Either
    way ``RMW_FASTRTPS_USE_QOS_FROM_XML=1``. Nothing for a profile of the user's own, a
    ``RMW_FASTRTPS_USE_QOS_FROM_XML`` already set, or an rmw other than rmw_fastrtps_cpp.
    A sample topic other than ``/ebf/plant/sample`` (:func:`sample_topic` of ``args``, by
    default ``sys.argv``): a copy of the profile that bounds that name as well.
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
    shipped, topic = pathlib.Path(current), sample_topic(args)
    if topic != _SAMPLE:
        env[_FILE] = str(_with_reader(shipped, topic))
    env[_FROM_XML] = '1'
    _BOUNDED.add(topic)
    return (f'samples bounded in memory ({topic}): Fast DDS profile {shipped.name}, '
            f'{_FROM_XML}=1')
