"""Find a package's executable exactly as ``ros2 run`` does, without ros2cli.

ros2cli is not among the PyPI wheels, so the orchestrator and the tests resolve executables
with the same steps as ``ros2run`` (ros2/ros2cli@jazzy: ros2run/api/__init__.py,
ros2pkg/api/__init__.py ``get_executable_paths``):

1. the package prefix is the first ``AMENT_PREFIX_PATH`` entry holding the marker
   ``share/ament_index/resource_index/packages/<pkg>``
   (:func:`ebf_identifier.io.ament.package_prefix`);
2. every executable file under ``<prefix>/lib/<pkg>`` (recursively, skipping dot-folders)
   whose basename is ``<exe>`` is a match; exactly one must match.
"""

import os
import pathlib

from ebf_identifier.io import ament
from ebf_identifier.core.errors import UserError

__all__ = ['get_package_prefix', 'get_executable_path', 'ros2_run_command']


def get_package_prefix(package: str) -> pathlib.Path:
    """The install prefix of ``package`` from AMENT_PREFIX_PATH, or UserError."""
    prefix = ament.package_prefix(package)
    if prefix is None:
        raise UserError(f'Package not found: {package!r} (searched '
                        f'{ament.search_path_text()}; source tools/env.sh)')
    return prefix


def get_executable_path(package: str, executable: str) -> pathlib.Path:
    """The one executable ``executable`` of ``package``, as ros2run finds it."""
    base = get_package_prefix(package) / 'lib' / package
    matches = []
    for dirpath, dirnames, filenames in os.walk(base):
        dirnames[:] = [d for d in dirnames if not d.startswith('.')]
        for name in filenames:
            path = pathlib.Path(dirpath, name)
            if name == executable and os.access(path, os.X_OK):
                matches.append(path)
    if not matches:
        raise UserError(f'No executable found: {executable!r} in {base}')
    if len(matches) > 1:
        raise UserError(f'Multiple executables found: {[str(m) for m in matches]}')
    return matches[0]


def ros2_run_command(package: str, executable: str, argv=()) -> list[str]:
    """The command ``ros2 run package executable argv...`` would run."""
    return [str(get_executable_path(package, executable)), *argv]
