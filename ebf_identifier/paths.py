"""Fresh output paths: never write over a run, a bag or a report that is already there.

Every command that writes a new folder (a recorder restarted into the same run, a replay's
new bag, a run folder of ``ebf_identifier run``, a ``reproduce`` folder) takes the name it
was given if nothing is there, else the first free ``<name>-2``, ``<name>-3``, ... beside it.
A path counts as taken if anything is there, a dangling symlink included, so a new file can
never be written through a link.

This module imports the standard library only: nodes, offline tools and the core's callers
can all use it.
"""

import itertools
import os
from pathlib import Path

__all__ = ['fresh_dir', 'fresh_path']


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
