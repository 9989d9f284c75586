"""Atomic file writes: temporary files beside the targets, then renames.

A reader never sees a half-written file, and a failed write leaves what was
there before (or nothing) and no temporary file.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable, Mapping

from ..errors import FileExistsInputError

__all__ = ["FileExistsInputError", "atomic_write", "atomic_write_files"]

Writer = Callable[[str], None]


def _current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# mkstemp makes 0600 files; a finished file gets the permissions any new file would.
_FILE_MODE = 0o666 & ~_current_umask()


def _refuse_existing(target: Path) -> None:
    raise FileExistsInputError(f"{str(target)!r} exists; pass --force (force=True) to replace it")


def _temporary_beside(target: Path) -> str:
    # The temporary keeps the target's suffix so that writers that choose a
    # format by extension choose the same one.
    handle, temporary = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=f".tmp{target.suffix}", dir=target.parent
    )
    os.close(handle)
    return temporary


def _publish(temporary: str, target: Path, force: bool) -> None:
    if force:
        os.replace(temporary, target)
        return
    # link() fails if the target appeared meanwhile: no clobbering.
    try:
        os.link(temporary, target)
    except FileExistsError:
        _refuse_existing(target)
    except OSError:
        # File systems without hard links: fall back to a rename.
        if target.exists():
            _refuse_existing(target)
        os.replace(temporary, target)


def atomic_write_files(writers: Mapping[str | os.PathLike, Writer], *, force: bool = False) -> list[Path]:
    """Write several files atomically, all or none of them.

    Parameters
    ----------
    writers : mapping
        ``{target: write}``; ``write(temporary_path)`` writes the whole file.
    force : bool
        Replace existing files. Without it no existing file is touched.

    Returns
    -------
    list of Path
        The targets.

    Raises
    ------
    FileExistsInputError
        If a target exists and ``force`` is false (checked before writing).
    OSError
        If a directory is not writable; nothing is left behind.
    """
    targets = [Path(t) for t in writers]
    if not force:
        for target in targets:
            if target.exists():
                _refuse_existing(target)
    temporaries: list[str] = []
    try:
        for target, write in zip(targets, writers.values()):
            temporaries.append(_temporary_beside(target))
            write(temporaries[-1])
            os.chmod(temporaries[-1], _FILE_MODE)
        for temporary, target in zip(temporaries, targets):
            _publish(temporary, target, force)
    finally:
        for temporary in temporaries:
            if os.path.exists(temporary):
                os.unlink(temporary)
    return targets


def atomic_write(path: str | os.PathLike, write: Writer, *, force: bool = False) -> Path:
    """Write one file atomically; see :func:`atomic_write_files`."""
    return atomic_write_files({path: write}, force=force)[0]
