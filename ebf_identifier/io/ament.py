"""Packages found as ament_index finds them, without importing ROS.

The one place that reads ``AMENT_PREFIX_PATH``: a package's prefix is the first entry of it
that holds the marker ``share/ament_index/resource_index/packages/<name>``
(ament_index_python's ``get_package_prefix``). The scenario files, the message definitions
of the bag writer and the executables of the orchestrator are all looked up through it.
Empty entries are skipped (they would mean the current directory).
"""

import os
from pathlib import Path

__all__ = ['package_prefix', 'prefixes', 'search_path_text', 'share_dir']

_MARKERS = Path('share', 'ament_index', 'resource_index', 'packages')


def prefixes() -> list[Path]:
    """The prefixes of ``AMENT_PREFIX_PATH``, in search order (empty entries dropped)."""
    return [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]


def package_prefix(name: str) -> Path | None:
    """The install prefix of package ``name``, or None if no prefix registers it."""
    for prefix in prefixes():
        if (prefix / _MARKERS / name).is_file():
            return prefix
    return None


def share_dir(name: str) -> Path | None:
    """``<prefix>/share/<name>`` of package ``name``, or None if it is not installed."""
    prefix = package_prefix(name)
    return None if prefix is None else prefix / 'share' / name


def search_path_text() -> str:
    """``AMENT_PREFIX_PATH=...`` as searched, for error messages."""
    return 'AMENT_PREFIX_PATH=' + (os.environ.get('AMENT_PREFIX_PATH') or '(unset)')
