"""What the bag nodes (recorder, replayer) share: message classes by type name, QoS from names.

rclpy has no generic (type-string) publisher or subscription: both need the generated Python
class, imported from the type name (``importlib.import_module('pkg.msg').Type``), even when
they only carry raw bytes (``raw=True`` subscriptions, ``Publisher.publish(bytes)``).

A type name comes from a bag or from the graph, so it is untrusted: importing the module it
names would run whatever ``<pkg>/__init__.py`` the current directory (or a bag's folder) holds.
:func:`message_class` therefore resolves a type only from the ROS environment: its package must
be registered in a prefix of ``AMENT_PREFIX_PATH`` (the ament index marker, or the installed
``share/<pkg>/msg/<Type>.msg``), and its Python package is looked up only in the ``sys.path``
entries inside that prefix and loaded from there, never from ``''``, the current directory or
the bag's folder.
"""

import importlib
import importlib.machinery
import importlib.util
import os
from pathlib import Path
import re
import sys
from types import ModuleType
from typing import Any
from typing import Optional

from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy

from ebf_identifier.io.ament import prefixes as ament_prefixes
from ebf_identifier.io.ament import search_path_text
from ebf_identifier.core.errors import UserError

__all__ = ['message_class', 'qos_profile', 'ros_prefix']

_NAME = '[A-Za-z][A-Za-z0-9_]*'
_TYPE_NAME = re.compile(f'^({_NAME})/(msg|srv|action)/({_NAME})$')


def _inside(path: 'os.PathLike[str] | str', root: Path) -> bool:
    # Lexically: what is installed in a prefix is trusted as installed (colcon's
    # --symlink-install links the files to its build tree).
    here, top = os.path.abspath(path), os.path.abspath(root)
    return os.path.commonpath([here, top]) == top


def ros_prefix(package: str, namespace: str = 'msg', name: str = '') -> Optional[Path]:
    """The first absolute ``AMENT_PREFIX_PATH`` prefix that has a package, or None.

    :param package: Package name.
    :param namespace: ``'msg'`` (or ``'srv'``, ``'action'``), for the ``.msg`` file check.
    :param name: Type name; with it, an installed ``share/<pkg>/<namespace>/<name>.msg``
        (or ``.idl``) also counts, as for packages without an ament index marker.
    """
    for prefix in ament_prefixes():
        if not prefix.is_absolute():
            continue  # a relative prefix would resolve against the current directory
        share = prefix / 'share'
        if (share / 'ament_index/resource_index/packages' / package).is_file():
            return prefix
        if name and any((share / package / namespace / (name + ext)).is_file()
                        for ext in ('.msg', '.idl')):
            return prefix
    return None


def _module_in_prefix(type_name: str, package: str, prefix: Path) -> ModuleType:
    """The package's module, loaded only from a ``sys.path`` entry inside ``prefix``."""
    module = sys.modules.get(package)
    if module is not None:
        files = [f for f in (getattr(module, '__file__', None),) if f] + list(
            getattr(module, '__path__', None) or [])
        if files and all(_inside(f, prefix) for f in files):
            return module
        raise UserError(f'message type {type_name}: Python package {package} was already '
                        f'imported from outside its ROS prefix {prefix}; refusing to use it')
    search = [p for p in sys.path if p and os.path.isabs(p) and _inside(p, prefix)]
    spec = importlib.machinery.PathFinder.find_spec(package, search)
    if spec is None or spec.origin is None or spec.loader is None \
            or not _inside(spec.origin, prefix):
        raise UserError(f'message type {type_name} is not installed here: no Python package '
                        f'{package} on the Python path inside its ROS prefix {prefix}')
    module = importlib.util.module_from_spec(spec)
    sys.modules[package] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[package]
        raise
    return module


def message_class(type_name: str) -> Any:
    """The Python class of a ROS type such as ``'std_msgs/msg/String'``, from the ROS prefix.

    :param type_name: ``pkg/msg/Type`` (or ``srv``, ``action``), from a bag or the graph.
    :raises UserError: (one line) if the name is malformed, the package is not registered in
        ``AMENT_PREFIX_PATH``, or its Python package is not inside that prefix; nothing from
        the current directory or a bag's folder is imported.
    """
    match = _TYPE_NAME.match(type_name) if isinstance(type_name, str) else None
    if match is None:
        shown = repr(type_name)[:80]
        raise UserError(f'{shown} is not a pkg/msg/Type name')
    package, namespace, name = match.groups()
    prefix = ros_prefix(package, namespace, name)
    if prefix is None:
        raise UserError(f'message type {type_name} is not installed here: package {package} '
                        f'is in no prefix of {search_path_text()}')
    _module_in_prefix(type_name, package, prefix)
    try:
        module = importlib.import_module(f'{package}.{namespace}')
        cls = getattr(module, name)
    except (ImportError, AttributeError):
        raise UserError(f'message type {type_name} is not installed here '
                        f'(its Python module {package}.{namespace} has no {name})') from None
    if not _inside(getattr(module, '__file__', '') or '', prefix):
        raise UserError(f'message type {type_name}: module {package}.{namespace} is outside '
                        f'its ROS prefix {prefix}; refusing to use it')
    return cls


def qos_profile(reliability: str, durability: str, depth: int) -> QoSProfile:
    """A KEEP_LAST profile from rosbag2's policy names (``'reliable'``, ``'transient_local'``...).

    :param reliability: ``'reliable'``; anything else is best effort.
    :param durability: ``'transient_local'``; anything else is volatile.
    :param depth: History depth.
    """
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=(ReliabilityPolicy.RELIABLE if reliability == 'reliable'
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if durability == 'transient_local'
                    else DurabilityPolicy.VOLATILE))
