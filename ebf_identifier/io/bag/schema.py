"""Message definitions as rosbag2 embeds them in MCAP schemas, found without rclpy.

rosbag2 (``rosbag2_cpp/src/rosbag2_cpp/message_definitions/local_message_definition_source.cpp``,
jazzy) writes, for each topic type, one schema whose data is the *full text*: the root ``.msg``
verbatim, then every dependency once, depth first, each after a delimiter line
(docs/bags.md, ros2_conventions.md section 1.2). This module reproduces that text byte for byte,
looking packages up the way ament_index does (:mod:`ebf_identifier.io.ament`: the first prefix in
``AMENT_PREFIX_PATH`` that holds ``share/ament_index/resource_index/packages/<pkg>``).
"""

import json
import re
from pathlib import Path
from typing import Optional

from ebf_identifier.io.ament import search_path_text as _search_path_text
from ebf_identifier.io.ament import share_dir as package_share_directory
from ebf_identifier.io.bag.errors import BagError

#: rosbag2's ``MSG_FIELD_TYPE_REGEX``: the first token of each line (the field type).
MSG_FIELD_TYPE_REGEX = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')

#: rosbag2's ``IDL_FIELD_TYPE_REGEX``: ``#include <pkg/msg/Type.idl>``.
IDL_FIELD_TYPE_REGEX = re.compile(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)')

#: Field types that are not messages (rosbag2's ``PRIMITIVE_TYPES``).
PRIMITIVE_TYPES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string'))

#: The line between two definitions in the full text (80 '=').
DELIMITER_LINE = '=' * 80

#: Recursion bound, as ``ROSBAG2_CPP_LOCAL_MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH``.
MAX_DEPTH = 50

_ROS_NAME = '[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_NAME_REGEX = re.compile(f'^({_ROS_NAME})/(?:({_ROS_NAME})/)?({_ROS_NAME})$')


class DefinitionNotFound(BagError):
    """No ``.msg`` (or ``.idl``) file for a type in any prefix of ``AMENT_PREFIX_PATH``."""


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """Split ``pkg/msg/Type`` (or ``pkg/Type``, meaning ``msg``) into its three parts.

    :param type_name: A ROS 2 interface type name.
    :return: ``(package, namespace, type)``.
    :raises BagError: If the name is not of either form.
    """
    match = _TYPE_NAME_REGEX.match(type_name)
    if match is None:
        raise BagError(
            f'{type_name!r}: not a ROS 2 type name (expected pkg/msg/Type or pkg/Type)')
    package, namespace, name = match.groups()
    return package, namespace or 'msg', name


def _interface_file(type_name: str, extension: str) -> Optional[Path]:
    package, namespace, name = split_type_name(type_name)
    share = package_share_directory(package)
    if share is None:
        return None
    path = share / namespace / (name + extension)
    return path if path.is_file() else None


def _read_definition(type_name: str, extension: str) -> str:
    path = _interface_file(type_name, extension)
    if path is None:
        raise DefinitionNotFound(
            f'{type_name}: no {extension} definition installed (searched {_search_path_text()})')
    # newline='' keeps the file verbatim, as the C++ istreambuf_iterator does.
    with open(path, encoding='utf-8', newline='') as stream:
        return stream.read()


def _msg_dependencies(text: str, package: str) -> list[str]:
    deps = set()
    for match in MSG_FIELD_TYPE_REGEX.finditer(text):
        token = match.group(1)
        if token in PRIMITIVE_TYPES:
            continue
        deps.add(token if '/' in token else f'{package}/{token}')
    return sorted(deps)


def _idl_dependencies(text: str) -> list[str]:
    return sorted({m.group(1) for m in IDL_FIELD_TYPE_REGEX.finditer(text)})


def _full_text(root: str, extension: str) -> str:
    header = 'MSG: ' if extension == '.msg' else 'IDL: '
    seen: set[str] = set()

    def append_recursive(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f'{root}: definition nests deeper than {MAX_DEPTH} levels')
        text = _read_definition(type_name, extension)
        if extension == '.msg':
            deps = _msg_dependencies(text, split_type_name(type_name)[0])
        else:
            deps = _idl_dependencies(text)
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                text += f'\n{DELIMITER_LINE}\n{header}{dep}\n' + append_recursive(dep, depth - 1)
        return text

    if extension == '.msg':
        return append_recursive(root, MAX_DEPTH)
    return f'{DELIMITER_LINE}\n{header}{root}\n' + append_recursive(root, MAX_DEPTH)


def message_definition(type_name: str, *, missing: str = 'error') -> tuple[str, str]:
    """Return the schema rosbag2 would write for a type: ``(encoding, full text)``.

    The encoding is ``'ros2msg'`` when the ``.msg`` files of the type and all its dependencies
    are installed, else ``'ros2idl'`` when the ``.idl`` files are (rosbag2's fallback).

    :param type_name: Type such as ``'ebf_identifier_msgs/msg/PlantSample'``.
    :param missing: ``'error'`` to raise when neither is installed, ``'empty'`` to return
        ``('', '')`` as rosbag2 does (an MCAP schema without a definition).
    :return: ``(encoding, text)``.
    :raises BagError: If the type name is malformed, or (with ``missing='error'``) no
        definition is installed; the message names the type and ``AMENT_PREFIX_PATH``.
    """
    if missing not in ('error', 'empty'):
        raise ValueError(f"missing must be 'error' or 'empty', not {missing!r}")
    split_type_name(type_name)
    try:
        return 'ros2msg', _full_text(type_name, '.msg')
    except DefinitionNotFound:
        pass
    try:
        return 'ros2idl', _full_text(type_name, '.idl')
    except DefinitionNotFound as exc:
        if missing == 'empty':
            return '', ''
        raise DefinitionNotFound(
            f'message type {type_name} is not installed: no .msg/.idl for it or a dependency '
            f'({exc}; searched {_search_path_text()})') from None


def is_installed(type_name: str) -> bool:
    """Tell whether the ``.msg`` or ``.idl`` of a type is installed (malformed names: False).

    :param type_name: Type such as ``'std_msgs/msg/Header'``.
    """
    try:
        return (_interface_file(type_name, '.msg') is not None
                or _interface_file(type_name, '.idl') is not None)
    except BagError:
        return False


def type_hash(type_name: str) -> str:
    """Return the REP-2011 hash ``'RIHS01_...'`` of an installed type, or ``''``.

    It is read from ``share/<pkg>/<namespace>/<Type>.json`` (``type_hashes[0].hash_string``),
    which rosidl installs next to the ``.msg``.

    :param type_name: Type such as ``'ebf_identifier_msgs/msg/PlantSample'``.
    :return: The hash string, or ``''`` if the type or its ``.json`` is not installed.
    """
    try:
        path = _interface_file(type_name, '.json')
    except BagError:
        return ''
    if path is None:
        return ''
    try:
        with open(path, encoding='utf-8') as stream:
            hashes = json.load(stream).get('type_hashes') or []
        return str(hashes[0]['hash_string']) if hashes else ''
    except (OSError, ValueError, KeyError, TypeError, IndexError):
        return ''
