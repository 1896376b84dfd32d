"""Fresh output paths: never write over a run, a bag or a report that is already there.

Every command that writes a new folder (a recorder restarted into the same run, a replay's
new bag, a run folder of ``ebf_identifier run``, a ``reproduce`` folder) takes the name it
was given if nothing is there, else the first free ``<name>-2``, ``<name>-3``, ... beside it.
A path counts as taken if anything is there, a dangling symlink included, so a new file can
never be written through a link.

Files are written with :func:`atomic_write` (a temporary name beside the file, put in
place only when complete) and, where several belong together, in an :class:`OutputGroup`
(all or none), so a failure -- a full disk, a read-only file system -- leaves nothing that
makes the retry refuse with "exists".

This module imports the standard library (and the project's errors) only: nodes, offline tools and the core's callers
can all use it.
"""

import contextlib
import errno
import itertools
import os
import secrets
from pathlib import Path

from ebf_identifier.core.errors import UserError

__all__ = ['OutputGroup', 'atomic_write', 'fresh_dir', 'fresh_path', 'output_dir']


def _taken(path: Path) -> bool:
    return path.exists() or path.is_symlink()


def _candidates(path: Path):
    yield path
    for k in itertools.count(2):
        yield path.with_name(f'{path.name}-{k}')


def fresh_path(path: 'os.PathLike[str] | str') -> Path:
    """``path`` if nothing is there, else the first free ``<path>-2``, ``-3``, ... beside it.

    Nothing is created: the caller creates the path (e.g. a bag writer that refuses an
    existing folder), so two processes racing for the same name are caught there.

    :param path: The wanted path; its last component gets the ``-k`` suffix.
    :returns: A path where nothing exists (not even a dangling symlink).
    """
    return next(p for p in _candidates(Path(path)) if not _taken(p))


def fresh_dir(path: 'os.PathLike[str] | str') -> Path:
    """Create and return ``path``, or the first ``<path>-2``, ``-3``, ... that can be created.

    The folder is made with ``mkdir`` (parents as needed, never ``exist_ok``), so a folder
    made by another process between the check and the creation is skipped, not shared.

    :param path: The wanted folder.
    :returns: The folder created, empty.
    :raises OSError: If a folder cannot be created for another reason (permissions, a file
        in place of a parent).
    """
    candidates = _candidates(Path(path))
    while True:
        candidate = next(candidates)
        if _taken(candidate):
            continue
        try:
            candidate.mkdir(parents=True)
        except FileExistsError:
            continue
        return candidate


class OutputGroup:
    """Files written together: all of them land, or none is left behind.

    Use it as a context manager around the :func:`atomic_write` calls of one output (a
    report's figures and summaries, a results ``.npz`` and ``.csv``): if the block raises, every
    file it already put in place is removed again, so the retry does not meet an ``exists``.
    Only files this group wrote are removed, never one that was there before.
    """

    def __init__(self):
        self.written: list[Path] = []

    def __enter__(self) -> 'OutputGroup':
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            for path in reversed(self.written):
                with contextlib.suppress(OSError):
                    path.unlink()
            self.written.clear()


@contextlib.contextmanager
def atomic_write(path: 'os.PathLike[str] | str', mode: str = 'w', *,
                 group: 'OutputGroup | None' = None, **open_kwargs):
    """Open a temporary file beside ``path``; on success put it in place as ``path``.

    The data goes to ``.<name>.<random>.tmp`` in the same folder, is flushed and fsynced, and
    is then hard-linked to ``path`` (``os.link`` fails if anything is there, so nothing is
    ever overwritten, not even through a symlink) and the temporary name is removed. If the
    block raises -- a full disk, a read-only file system, an error of the caller -- the
    temporary file is removed and ``path`` was never created: no partial file blocks a
    retry. On a file system without hard links the temporary file is renamed with
    ``os.rename`` after a check that ``path`` is free.

    :param path: The file to create; it must not exist.
    :param mode: ``'w'`` (text) or ``'wb'`` (binary).
    :param group: Record ``path`` in this :class:`OutputGroup` once it is in place.
    :param open_kwargs: Passed to :func:`open` (e.g. ``encoding``).
    :raises FileExistsError: ``path`` exists (checked first and again when linking).
    :raises OSError: The file cannot be written (the caller names the path).
    """
    if mode not in ('w', 'wb'):
        raise ValueError(f'atomic_write: mode {mode!r}: expected "w" or "wb"')
    path = Path(path)
    if _taken(path):
        raise FileExistsError(errno.EEXIST, 'exists; never overwritten', str(path))
    # os.open with O_EXCL and mode 0o666: the umask applies, as for open(path, 'x')
    tmp = path.with_name(f'.{path.name}.{secrets.token_hex(4)}.tmp')
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, 'O_CLOEXEC', 0),
                 0o666)
    try:
        if 'b' not in mode:
            open_kwargs.setdefault('encoding', 'utf-8')
        try:
            with open(fd, mode, **open_kwargs) as fh:
                yield fh
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as exc:
            if exc.filename is not None or exc.errno is None:
                raise
            # a write error names no file: name the one being written
            raise OSError(exc.errno, exc.strerror, str(path)) from None
        _link_into_place(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
    if group is not None:
        group.written.append(path)


def _link_into_place(tmp: Path, path: Path) -> None:
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise FileExistsError(errno.EEXIST, 'exists; never overwritten', str(path)) from None
    except OSError as exc:
        if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.EXDEV, errno.EMLINK):
            raise
        if _taken(path):
            raise FileExistsError(errno.EEXIST, 'exists; never overwritten',
                                  str(path)) from None
        os.rename(tmp, path)


def output_dir(path: 'os.PathLike[str] | str', option: str = 'output folder') -> Path:
    """The folder ``path``, created (with its parents) if missing.

    :param option: How the user gave it (``'--out'``), for the error.
    :raises UserError: ``path`` (or a parent) is something other than a folder.
    :raises OSError: It cannot be created (read-only file system, permission, full disk).
    """
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise UserError(f'{option} {out}: exists and is not a folder (or a parent is a '
                        f'file)') from None
    return out
