"""Atomic file writes: a temporary file beside the target, then a rename.

A reader never sees a half-written file, and a failed write leaves what was
there before (or nothing) and no temporary file.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable

from ..errors import InputError

__all__ = ["FileExistsInputError", "atomic_write"]


class FileExistsInputError(InputError, FileExistsError):
    """The target exists and overwriting was not allowed."""


def atomic_write(path: str | os.PathLike, write: Callable[[str], None], *, force: bool = False) -> Path:
    """Write a file atomically.

    Parameters
    ----------
    path : path-like
        Target file.
    write : callable
        ``write(temporary_path)`` writes the whole file there.
    force : bool
        Replace an existing file. Without it an existing file is kept, even
        one that appears while ``write`` runs.

    Returns
    -------
    Path
        The target.

    Raises
    ------
    FileExistsInputError
        If the target exists and ``force`` is false.
    OSError
        If the directory is not writable; nothing is left behind.
    """
    target = Path(path)
    if target.exists() and not force:
        raise FileExistsInputError(f"{str(target)!r} exists; pass --force (force=True) to replace it")
    directory = target.parent if str(target.parent) else Path(".")
    # The temporary keeps the target's suffix so that writers that choose a
    # format by extension choose the same one.
    handle, temporary = tempfile.mkstemp(
        prefix=f".{target.name}.", suffix=f".tmp{target.suffix}", dir=directory
    )
    os.close(handle)
    try:
        write(temporary)
        if force:
            os.replace(temporary, target)
        else:
            # link() fails if the target appeared meanwhile: no clobbering.
            try:
                os.link(temporary, target)
            except FileExistsError:
                raise FileExistsInputError(
                    f"{str(target)!r} appeared while writing; pass --force to replace it"
                ) from None
            except OSError:
                # File systems without hard links: fall back to a rename.
                if target.exists():
                    raise FileExistsInputError(f"{str(target)!r} exists") from None
                os.replace(temporary, target)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)
    return target
