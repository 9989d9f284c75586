"""Files that reading opens: only regular files, and text of a bounded size.

A FIFO would block a reader forever and a device such as ``/dev/zero`` be
read until memory runs out; a link is followed to what it names, and that
is checked. Every reader of ase_sph (particle files, metadata beside them,
case files, meshes and structures) asks here before it opens a path.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from ..errors import FormatError, InputError

__all__ = ["kind_of", "read_small_text", "regular_input", "special_kind"]

_SPECIAL_KINDS = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                  (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def special_kind(mode: int) -> str | None:
    """What a file of ``st_mode`` ``mode`` that is neither regular nor a directory is
    ("a FIFO", "a character device", ...); None for any other."""
    for test, kind in _SPECIAL_KINDS:
        if test(mode):
            return kind
    return None


def kind_of(mode: int) -> str:
    """What a file of ``st_mode`` ``mode`` is, in words ("a directory", "a FIFO", ...)."""
    if stat.S_ISDIR(mode):
        return "a directory"
    return special_kind(mode) or "not a regular file"


def regular_input(path: str | os.PathLike, what: str) -> Path:
    """``path`` if it is a regular file (a link to one counts), checked before any open.

    Raises
    ------
    InputError
        If ``path`` is missing, unreadable, or not a regular file; the
        message names ``what`` and the path.
    """
    try:
        status = os.stat(path)
    except OSError as exc:
        raise InputError(f"cannot read {what} {str(path)!r}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(status.st_mode):
        raise InputError(f"{what} {str(path)!r} is {kind_of(status.st_mode)}; "
                         "a regular file is needed") from None
    return Path(path)


def read_small_text(path: str | os.PathLike, what: str, *, max_bytes: int) -> str:
    """The UTF-8 text of a regular file of at most ``max_bytes`` bytes.

    Raises
    ------
    InputError
        If ``path`` is not a regular file (see :func:`regular_input`).
    FormatError
        If it is larger than ``max_bytes`` or not UTF-8 text.
    """
    checked = regular_input(path, what)
    size = checked.stat().st_size
    if size > max_bytes:
        raise FormatError(f"{what} {str(path)!r} holds {size} bytes, more than the "
                          f"{max_bytes} such a file may hold")
    try:
        return checked.read_bytes()[:max_bytes].decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FormatError(f"{str(path)!r}: not UTF-8 text ({exc.reason})") from None
