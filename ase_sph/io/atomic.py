"""Atomic file writes: temporary files beside the targets, then renames.

A reader never sees a half-written file, and a failed write leaves what was
there before (or nothing) and no temporary file:

* every file is written to a hidden temporary beside its target, and only
  when all of them are written are they published;
* publishing several files is all-or-nothing: an existing target is first
  hard-linked to a hidden backup, and if any later step fails every target
  already published is put back (or removed if it is new);
* SIGTERM and SIGHUP, which would otherwise kill the process without running
  any ``finally``, are turned into an exception while a write runs in the
  main thread, so that the clean-up runs; the signal is then delivered again,
  and the process dies of it as it would have.
"""

from __future__ import annotations

import errno
import hashlib
import os
import secrets
import signal
import stat
import threading
import warnings
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any, Callable, Iterator, Mapping, Union

from ..errors import FileExistsInputError
from .inputs import special_kind

__all__ = ["FileExistsInputError", "atomic_write", "atomic_write_files", "check_replaceable",
           "signal_guard"]

Writer = Callable[[str], None]
_Handler = Union[Callable[[int, Union[FrameType, None]], Any], int, signal.Handlers, None]

# Random names beside the target; a clash is retried, so this only bounds a
# pathological directory.
_NAME_ATTEMPTS = 100

# O_EXCL: never open a file someone else made. Mode 0o666 lets the kernel
# apply the umask (or the directory's default ACL) in force at write time,
# as for any new file; mkstemp's 0o600 would need a chmod guessing it.
_CREATE_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
_CREATE_MODE = 0o666

# Without follow_symlinks=False, link() on Linux would back up the file a
# symbolic link points to, and restoring it would replace the link by a copy.
_LINK_OPTIONS: dict[str, bool] = (
    {"follow_symlinks": False} if os.link in os.supports_follow_symlinks else {}
)

# The signals whose default action kills the process without unwinding.
_TERMINATING = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP")
                     if hasattr(signal, name))


# --------------------------------------------------------------------------
# Names and files beside the target


def _refuse_existing(target: Path) -> None:
    raise FileExistsInputError(f"{str(target)!r} exists; pass --force (force=True) to replace it")


def check_replaceable(target: str | os.PathLike) -> None:
    """Refuse to replace ``target`` if it is a special file, or a symbolic link to one.

    Only a regular file (or a link, which is replaced, not followed) may
    give way to a written file, with force or without: a FIFO, a device or
    a socket is someone's channel, not a file of ours, and replacing a
    device node by a regular file breaks it for everyone.

    Raises
    ------
    FileExistsInputError
        If ``target`` is, or a symbolic link points to, a FIFO, a device or
        a socket; the message names it and says what it is.
    """
    path = Path(target)
    try:
        status = os.lstat(path)
    except FileNotFoundError:
        return
    via = ""
    if stat.S_ISLNK(status.st_mode):
        try:
            status = os.stat(path)
        except OSError:
            return  # a dangling link (or a loop): replacing the link touches nothing else
        via = ", through a symbolic link,"
    kind = special_kind(status.st_mode)
    if kind is not None:
        raise FileExistsInputError(f"{str(path)!r} is{via} {kind}, not a regular file; "
                                   "not replacing it, with force or without")


def _name_max(directory: Path) -> int:
    try:
        return int(os.pathconf(directory, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):
        return 255


def _hidden_name(target: Path, kind: str) -> Path:
    """A random hidden name beside ``target`` ending in ``kind``, short enough to exist.

    The name holds the target's name where it fits; a name near the file
    system's limit is replaced by a digest of it, so that a target whose own
    name fits always has a temporary too.
    """
    token = secrets.token_hex(4)
    name = f".{target.name}.{token}.{kind}"
    if len(os.fsencode(name)) > _name_max(target.parent):
        digest = hashlib.sha256(os.fsencode(target.name)).hexdigest()[:16]
        name = f".{digest}.{token}.{kind}"
    return target.with_name(name)


def _no_free_name(target: Path, kind: str) -> OSError:
    return FileExistsError(errno.EEXIST, f"no free name for a {kind} file beside {str(target)!r}",
                           str(target.parent))


def _create_temporary(target: Path) -> str:
    """Create an empty hidden file beside ``target`` and return its path.

    The temporary keeps the target's suffix so that writers that choose a
    format by extension choose the same one.
    """
    for _ in range(_NAME_ATTEMPTS):
        candidate = str(_hidden_name(target, f"tmp{target.suffix}"))
        try:
            handle = os.open(candidate, _CREATE_FLAGS, _CREATE_MODE)
        except FileExistsError:
            continue
        os.close(handle)
        return candidate
    raise _no_free_name(target, "temporary")


def _remove_if_present(path: str | os.PathLike) -> None:
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


def _identity(path: str | os.PathLike) -> tuple[int, int] | None:
    """The device and inode of ``path`` itself (not of a link's target), or None."""
    try:
        status = os.lstat(path)
    except FileNotFoundError:
        return None
    return status.st_dev, status.st_ino


def _back_up(target: Path) -> str | None:
    """Give the existing ``target`` a second, hidden name beside it.

    Returns
    -------
    str or None
        The backup's path, or None if ``target`` does not exist (any more).

    Raises
    ------
    IsADirectoryError
        If ``target`` is a directory: a file never replaces one.
    """
    try:
        status = os.lstat(target)
    except FileNotFoundError:
        return None
    if stat.S_ISDIR(status.st_mode):
        raise IsADirectoryError(errno.EISDIR, "is a directory; not replacing it", str(target))
    check_replaceable(target)
    for _ in range(_NAME_ATTEMPTS):
        backup = str(_hidden_name(target, "bak"))
        try:
            # A hard link keeps the target in place: readers never miss it.
            os.link(target, backup, **_LINK_OPTIONS)
        except FileExistsError:
            continue
        except OSError:
            # No hard links on this file system: moving the old file aside
            # still lets us put it back, at the cost of a moment without it.
            if os.path.lexists(backup):
                continue
            os.rename(target, backup)
        return backup
    raise _no_free_name(target, "backup")


# --------------------------------------------------------------------------
# Publishing, all or nothing


@dataclass
class _Step:
    """One target's publication, with what is needed to undo it."""

    target: Path
    temporary: str
    # Tells our published file from one someone else put there meanwhile.
    identity: tuple[int, int] | None
    backup: str | None = None


def _keep_mode(temporary: str, target: Path) -> None:
    """Give the new file the permission bits of the regular file it replaces.

    A file someone made private (0600) stays private when it is written
    again; a link's target's bits are taken, as the link's are meaningless.
    """
    try:
        status = os.stat(target)
    except OSError:
        return  # nothing there (any more), or a dangling link: the new file's own bits
    if stat.S_ISREG(status.st_mode):
        os.chmod(temporary, stat.S_IMODE(status.st_mode))


def _publish(step: _Step, force: bool) -> None:
    if force:
        step.backup = _back_up(step.target)
        _keep_mode(step.temporary, step.target)
        os.replace(step.temporary, step.target)
        return
    # link() fails if the target appeared meanwhile: no clobbering.
    try:
        os.link(step.temporary, step.target)
    except FileExistsError:
        _refuse_existing(step.target)
    except OSError:
        # File systems without hard links: fall back to a rename.
        if os.path.lexists(step.target):
            _refuse_existing(step.target)
        os.replace(step.temporary, step.target)


def _undo(step: _Step) -> None:
    """Put back what ``step.target`` was before ``step``, as far as it changed."""
    if step.backup is not None:
        # If the replace never happened, backup and target are one file and
        # rename() does nothing; the backup is then removed below.
        os.replace(step.backup, step.target)
        _remove_if_present(step.backup)
    elif step.identity is not None and _identity(step.target) == step.identity:
        os.unlink(step.target)


def _roll_back(steps: list[_Step], error: BaseException) -> None:
    """Undo ``steps``, last first; note on ``error`` whatever could not be undone."""
    for step in reversed(steps):
        try:
            _undo(step)
        except OSError as failure:
            kept = f"; its old content is kept in {step.backup!r}" if step.backup else ""
            error.add_note(f"could not restore {str(step.target)!r}: {failure}{kept}")


def _remove_backups(steps: list[_Step]) -> None:
    for step in steps:
        if step.backup is None:
            continue
        try:
            _remove_if_present(step.backup)
        except OSError as failure:
            # Every file is published: failing the write now would mislead.
            warnings.warn(f"{str(step.target)!r} was written, but its backup {step.backup!r} "
                          f"could not be removed: {failure}", RuntimeWarning, stacklevel=4)


def _publish_all(temporaries: list[str], targets: list[Path], force: bool) -> None:
    """Rename every temporary to its target, or leave every target as it was."""
    steps: list[_Step] = []
    try:
        for temporary, target in zip(temporaries, targets):
            steps.append(_Step(target, temporary, _identity(temporary)))
            _publish(steps[-1], force)
    except BaseException as error:  # re-raised: a KeyboardInterrupt must roll back too
        _roll_back(steps, error)
        raise
    _remove_backups(steps)


# --------------------------------------------------------------------------
# Clean-up on SIGTERM and SIGHUP


class _Interrupted(BaseException):
    """A terminating signal arrived while a writer ran.

    A BaseException, like KeyboardInterrupt, so that a writer's
    ``except Exception`` does not swallow it.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(f"{signal.Signals(signum).name} received during an atomic write")
        self.signum = signum


class _Unguarded:
    """The session of a thread that may not touch signal handlers."""

    @contextmanager
    def interruptible(self, while_doing: str) -> Iterator[None]:
        yield


class _SignalGuard:
    """The main thread's handlers, shared by nested writes.

    Only the main thread touches this: it alone may set handlers, and
    Python runs handlers in it. The handler raises only while a writer runs
    (``armed``), never while files are published or cleaned up; a signal
    arriving then is kept in ``pending`` and acted on later.
    """

    def __init__(self) -> None:
        self.depth = 0
        self.saved: dict[int, _Handler] = {}
        self.armed = False
        self.pending: int | None = None
        self.raised = False

    def handle(self, signum: int, frame: FrameType | None) -> None:
        if self.pending is None:
            self.pending = signum
        if self.armed:
            self._interrupt()

    def _interrupt(self) -> None:
        # Once: a second signal must not cut short the clean-up of the first.
        if self.raised or self.pending is None:
            return
        self.raised = True
        self.armed = False
        raise _Interrupted(self.pending)

    def arm(self) -> None:
        """Let the handler raise; raise at once for a signal that came meanwhile."""
        self.armed = True
        self._interrupt()

    @contextmanager
    def interruptible(self, while_doing: str) -> Iterator[None]:
        """Run the block armed: a terminating signal raises inside it.

        Disarmed again on the way out, so that whatever cleans up after the
        block (publishing, removing temporaries) runs to its end.
        """
        try:
            self.arm()
            yield
        except _Interrupted as interrupted:
            # Seen only if delivering the signal again does not end the process.
            interrupted.add_note(while_doing)
            raise
        finally:
            self.armed = False

    def install(self) -> None:
        for signum in _TERMINATING:
            current = signal.getsignal(signum)
            # A handler someone chose (or SIG_IGN) is theirs to keep.
            if current not in (signal.SIG_DFL, signal.default_int_handler):
                continue
            try:
                signal.signal(signum, self.handle)
            except (ValueError, OSError):
                # E.g. a subinterpreter: no clean-up on this signal, but the
                # write itself still works.
                continue
            self.saved[signum] = current

    def finish(self) -> None:
        """Restore the handlers, then deliver a signal that arrived meanwhile."""
        pending = self.pending
        for signum, previous in self.saved.items():
            # Someone who set a handler during the write keeps it.
            if signal.getsignal(signum) == self.handle:
                signal.signal(signum, previous)
        self.saved.clear()
        self.pending, self.raised, self.armed = None, False, False
        if pending is not None:
            # With SIG_DFL this ends the process with the signal's status.
            signal.raise_signal(pending)


_GUARD = _SignalGuard()
_UNGUARDED = _Unguarded()


@contextmanager
def signal_guard() -> Iterator[_SignalGuard | _Unguarded]:
    """Clean up on SIGTERM and SIGHUP during the block, if this is the main thread.

    The one signal guard of ase_sph: every atomic write runs in one, and so
    does :func:`ase_sph.store.fill_to_store`. Within the block, only what
    runs under ``guard.interruptible(note)`` is interrupted (by a
    BaseException carrying ``note``); a signal arriving elsewhere waits. When the block
    ends, the handlers there were before are restored and the signal is
    delivered again, so that the process dies of it as it would have.

    Nested guards share the handlers the outermost one installed; each
    disarms the handler while it cleans up.

    Examples
    --------
    >>> with signal_guard() as guard:
    ...     try:
    ...         with guard.interruptible("while doing the work, which was undone"):
    ...             pass  # the work
    ...     except BaseException:
    ...         raise  # after undoing the work
    """
    if threading.current_thread() is not threading.main_thread():
        yield _UNGUARDED
        return
    guard = _GUARD
    outer_armed, guard.armed = guard.armed, False
    if guard.depth == 0:
        guard.install()
    guard.depth += 1
    try:
        yield guard
    finally:
        guard.depth -= 1
        if guard.depth == 0:
            guard.finish()
        elif outer_armed:
            guard.arm()


# --------------------------------------------------------------------------
# The interface


def _remove_temporaries(temporaries: list[str]) -> None:
    for temporary in temporaries:
        _remove_if_present(temporary)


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
        If a target exists and ``force`` is false (checked before writing,
        and again when publishing); or, force or not, if a target is (or a
        symbolic link to) a FIFO, a device or a socket.
    IsADirectoryError
        If ``force`` is true and a target is a directory.
    OSError
        If a directory is not writable; nothing is left behind.

    Notes
    -----
    Whatever fails, a writer's exception, a KeyboardInterrupt, or SIGTERM or
    SIGHUP in the main thread, every target keeps its old content (or stays
    absent) and no temporary or backup file is left, except a backup that
    could not be put back, which the exception's notes name. After the
    clean-up a SIGTERM or SIGHUP is delivered again under the handler there
    was before.
    """
    targets = [Path(t) for t in writers]
    for target in targets:
        check_replaceable(target)
        if not force and os.path.lexists(target):
            _refuse_existing(target)
    with signal_guard() as guard:
        temporaries: list[str] = []
        try:
            for target, write in zip(targets, writers.values()):
                temporaries.append(_create_temporary(target))
                note = f"while writing {str(target)!r}, which was left as it was"
                with guard.interruptible(note):
                    write(temporaries[-1])
            _publish_all(temporaries, targets, force)
        finally:
            _remove_temporaries(temporaries)
    return targets


def atomic_write(path: str | os.PathLike, write: Writer, *, force: bool = False) -> Path:
    """Write one file atomically; see :func:`atomic_write_files`."""
    return atomic_write_files({path: write}, force=force)[0]
