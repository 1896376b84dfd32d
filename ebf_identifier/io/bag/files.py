"""Opening what a bag names, safely: regular files only, inside the bag folder, bounded YAML.

Everything a bag folder says is untrusted input. A storage file or ``metadata.yaml`` must be a
regular file (a FIFO would block ``open``, a device would stream forever), and the files a bag
lists must resolve inside its folder (no ``..``, no absolute path, no symlink leading out). The
YAML of a bag (``metadata.yaml``, the ``rosbag2`` record, a channel's QoS) is read without
aliases or anchors (rosbag2 writes none; an alias bomb would expand without bound) and with a
size bound. Errors are :class:`ebf_identifier.io.bag.errors.BagError`, one line; none echoes the
bytes of a file.
"""

import os
from pathlib import Path
import stat
from typing import Any
from typing import BinaryIO

import yaml

from ebf_identifier.io.bag.errors import BagError

#: Bytes of YAML read from a bag (``metadata.yaml``, metadata records, QoS strings).
MAX_YAML_BYTES = 16 * 1024 * 1024

_KINDS = ((stat.S_ISDIR, 'a directory'), (stat.S_ISFIFO, 'a FIFO'), (stat.S_ISCHR, 'a device'),
          (stat.S_ISBLK, 'a device'), (stat.S_ISSOCK, 'a socket'))


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), 'not a regular file')


def open_regular(path: Path) -> tuple[BinaryIO, int]:
    """Open a file for reading only if it is a regular file; never block on a FIFO.

    The file is opened with ``O_NONBLOCK`` (a FIFO opens at once instead of waiting for a
    writer) and checked with ``fstat`` on the open descriptor, so a swap between check and
    open cannot slip a FIFO or device through.

    :param path: The file.
    :return: ``(binary stream, size in bytes)``.
    :raises BagError: If it is missing, unreadable, or not a regular file.
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:
        raise BagError(f'{path}: cannot read: {exc.strerror or exc}') from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise BagError(f'{path}: {_kind(info.st_mode)}, not a regular file; refusing to '
                           'read it')
        os.set_blocking(fd, True)
        return os.fdopen(fd, 'rb'), info.st_size
    except BaseException:
        os.close(fd)
        raise


def inside(folder: Path, name: Any, where: str) -> Path:
    """Resolve a file name a bag lists to a path inside the bag folder.

    :param folder: The bag folder.
    :param name: The listed name (``relative_file_paths`` entry); must be a relative string.
    :param where: What to name in errors, e.g. ``'<bag>/metadata.yaml: relative_file_paths[0]'``.
    :return: ``folder / name``, which resolves (symlinks followed) inside ``folder``.
    :raises BagError: If the name is not a string, is absolute, has a ``..`` component, or
        resolves outside the folder; the message shows the name, never the file's content.
    """
    if not isinstance(name, str) or not name:
        raise BagError(f'{where}: expected a file name, got {_short(name)}')
    shown = _short(name)
    relative = Path(name)
    if relative.is_absolute() or '..' in relative.parts:
        raise BagError(f'{where}: {shown} is not a plain name inside the bag folder')
    path = folder / relative
    root = os.path.realpath(folder)
    if os.path.commonpath([root, os.path.realpath(path)]) != root:
        raise BagError(f'{where}: {shown} leads outside the bag folder (a symlink)')
    return path


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + '...'


class _NoAliasLoader(yaml.SafeLoader):  # pylint: disable=too-many-ancestors
    """``yaml.SafeLoader`` that refuses anchors and aliases (as rcl's parameter parser does)."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent) or getattr(event, 'anchor', None) is not None:
            raise yaml.YAMLError('YAML anchors and aliases are not allowed in a bag')
        return super().compose_node(parent, index)


def load_yaml(text: 'str | bytes', where: str) -> Any:
    """Parse bag YAML: no aliases, at most :data:`MAX_YAML_BYTES`, bounded nesting.

    :param text: The YAML text.
    :param where: What to name in errors (file and key).
    :raises BagError: If it is too large, not YAML, uses aliases, or nests too deep.
    """
    if len(text) > MAX_YAML_BYTES:
        raise BagError(f'{where}: {len(text)} bytes of YAML, more than the limit of '
                       f'{MAX_YAML_BYTES}')
    try:
        return yaml.load(text, Loader=_NoAliasLoader)  # noqa: S506 - a SafeLoader subclass
    except RecursionError:
        raise BagError(f'{where}: YAML nested too deep') from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        first = str(exc).strip().splitlines()
        raise BagError(f'{where}: not valid YAML ({first[0] if first else type(exc).__name__})') \
            from None


def read_yaml_file(path: Path) -> Any:
    """Read and parse a YAML file of a bag (regular file, size-bounded, no aliases).

    :raises BagError: As :func:`open_regular` and :func:`load_yaml`.
    """
    stream, size = open_regular(path)
    with stream:
        if size > MAX_YAML_BYTES:
            raise BagError(f'{path}: {size} bytes, more than the limit of {MAX_YAML_BYTES} '
                           'for YAML')
        try:
            data = stream.read(MAX_YAML_BYTES + 1)
        except OSError as exc:
            raise BagError(f'{path}: cannot read: {exc.strerror or exc}') from None
    return load_yaml(data, str(path))
