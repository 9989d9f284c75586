"""Atomic writes: all or nothing, whatever fails, and the usual permissions."""

from __future__ import annotations

import errno
import os
import signal
import stat
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from ase_sph.errors import FileExistsInputError
from ase_sph.io import atomic
from ase_sph.io.atomic import atomic_write, atomic_write_files

posix_only = pytest.mark.skipif(os.name != "posix", reason="POSIX signals")


def _writing(text: str):
    return lambda temporary: Path(temporary).write_text(text)


def _pair(directory: Path) -> tuple[Path, Path]:
    # A LAMMPS data file and its input script: the two-file case.
    return directory / "set.data", directory / "set.data.in"


def _prepare(targets, existing: str) -> dict[Path, str]:
    """Give the targets named by ``existing`` old contents; return them."""
    old = {}
    for index, target in enumerate(targets):
        if existing in ("both", ("first", "second")[index]):
            target.write_text(f"old {index}")
            old[target] = f"old {index}"
    return old


def _assert_untouched(directory: Path, targets, old: dict[Path, str]) -> None:
    for target in targets:
        if target in old:
            assert target.read_text() == old[target]
        else:
            assert not os.path.lexists(target)
    # No temporary, no backup.
    assert sorted(os.listdir(directory)) == sorted(t.name for t in old)


def _failing_once(real, victim: Path, error: OSError):
    """``real`` (os.replace or os.link), failing the first time it targets ``victim``."""
    calls = []

    def fake(src, dst, **options):
        if Path(dst) == victim and not calls:
            calls.append(dst)
            raise error
        return real(src, dst, **options)

    return fake


# --------------------------------------------------------------------------
# Publishing is all or nothing


@pytest.mark.parametrize("existing", ["both", "none", "first", "second"])
def test_force_rolls_back_when_the_second_replace_fails(tmp_path, monkeypatch, existing):
    targets = _pair(tmp_path)
    old = _prepare(targets, existing)
    error = OSError(errno.EIO, "injected failure", str(targets[1]))
    monkeypatch.setattr(atomic.os, "replace", _failing_once(os.replace, targets[1], error))
    with pytest.raises(OSError, match="injected failure"):
        atomic_write_files({t: _writing("new") for t in targets}, force=True)
    _assert_untouched(tmp_path, targets, old)


def test_without_force_a_target_appearing_meanwhile_unlinks_the_first(tmp_path, monkeypatch):
    first, second = _pair(tmp_path)
    real = os.link

    def racing(src, dst, **options):
        if Path(dst) == second:
            # Another process creates the file between the check and the link.
            second.write_text("theirs")
        return real(src, dst, **options)

    monkeypatch.setattr(atomic.os, "link", racing)
    with pytest.raises(FileExistsInputError, match=str(second.name)):
        atomic_write_files({first: _writing("new"), second: _writing("new")})
    _assert_untouched(tmp_path, (first, second), {second: "theirs"})


def test_without_force_a_failed_fallback_rename_unlinks_the_first(tmp_path, monkeypatch):
    first, second = _pair(tmp_path)

    def no_hard_links(src, dst, **options):
        raise OSError(errno.EPERM, "hard links not supported", str(dst))

    monkeypatch.setattr(atomic.os, "link", no_hard_links)
    error = OSError(errno.EIO, "injected failure", str(second))
    monkeypatch.setattr(atomic.os, "replace", _failing_once(os.replace, second, error))
    with pytest.raises(OSError, match="injected failure"):
        atomic_write_files({first: _writing("new"), second: _writing("new")})
    _assert_untouched(tmp_path, (first, second), {})


def test_force_without_hard_links_still_rolls_back(tmp_path, monkeypatch):
    targets = _pair(tmp_path)
    old = _prepare(targets, "both")

    def no_hard_links(src, dst, **options):
        raise OSError(errno.EPERM, "hard links not supported", str(dst))

    monkeypatch.setattr(atomic.os, "link", no_hard_links)
    error = OSError(errno.EIO, "injected failure", str(targets[1]))
    monkeypatch.setattr(atomic.os, "replace", _failing_once(os.replace, targets[1], error))
    with pytest.raises(OSError, match="injected failure"):
        atomic_write_files({t: _writing("new") for t in targets}, force=True)
    _assert_untouched(tmp_path, targets, old)


@pytest.mark.skipif(not hasattr(os, "symlink"), reason="no symbolic links")
def test_force_rollback_puts_back_a_symbolic_link(tmp_path, monkeypatch):
    real_file = tmp_path / "real.data"
    real_file.write_text("old 0")
    first, second = _pair(tmp_path)
    try:
        first.symlink_to(real_file.name)
    except OSError:
        pytest.skip("cannot make symbolic links here")
    error = OSError(errno.EIO, "injected failure", str(second))
    monkeypatch.setattr(atomic.os, "replace", _failing_once(os.replace, second, error))
    with pytest.raises(OSError, match="injected failure"):
        atomic_write_files({first: _writing("new"), second: _writing("new")}, force=True)
    assert first.is_symlink() and os.readlink(first) == real_file.name
    assert real_file.read_text() == "old 0"
    assert sorted(os.listdir(tmp_path)) == sorted([real_file.name, first.name])


def test_a_backup_that_cannot_be_put_back_is_kept_and_named(tmp_path, monkeypatch):
    first, second = _pair(tmp_path)
    first.write_text("old 0")
    real = os.replace

    def failing(src, dst, **options):
        if Path(dst) == second or ".bak" in Path(src).name:
            raise OSError(errno.EIO, "injected failure", str(dst))
        return real(src, dst, **options)

    monkeypatch.setattr(atomic.os, "replace", failing)
    with pytest.raises(OSError, match="injected failure") as caught:
        atomic_write_files({first: _writing("new"), second: _writing("new")}, force=True)
    notes = " ".join(getattr(caught.value, "__notes__", []))
    assert f"could not restore {str(first)!r}" in notes
    backups = [name for name in os.listdir(tmp_path) if name.endswith(".bak")]
    assert len(backups) == 1 and backups[0] in notes
    assert (tmp_path / backups[0]).read_text() == "old 0"
    assert not second.exists()


def test_a_directory_is_never_replaced(tmp_path):
    first, second = _pair(tmp_path)
    first.write_text("old 0")
    second.mkdir()
    with pytest.raises(IsADirectoryError, match=str(second.name)):
        atomic_write_files({first: _writing("new"), second: _writing("new")}, force=True)
    assert first.read_text() == "old 0" and second.is_dir()
    assert sorted(os.listdir(tmp_path)) == sorted([first.name, second.name])


@pytest.mark.parametrize("force", [True, False])
def test_a_successful_write_leaves_only_the_targets(tmp_path, force):
    targets = _pair(tmp_path)
    if force:
        _prepare(targets, "both")
    atomic_write_files({t: _writing(f"new {t.name}") for t in targets}, force=force)
    for target in targets:
        assert target.read_text() == f"new {target.name}"
    assert sorted(os.listdir(tmp_path)) == sorted(t.name for t in targets)


# --------------------------------------------------------------------------
# A failing writer


@pytest.mark.parametrize("failure", [ValueError("writer failed"), KeyboardInterrupt()])
@pytest.mark.parametrize("force", [True, False])
def test_a_failing_writer_leaves_the_old_targets(tmp_path, force, failure):
    targets = _pair(tmp_path)
    old = _prepare(targets, "both") if force else {}

    def failing(temporary):
        Path(temporary).write_text("half")
        raise failure

    with pytest.raises(type(failure)):
        atomic_write_files({targets[0]: _writing("new"), targets[1]: failing}, force=force)
    _assert_untouched(tmp_path, targets, old)


# --------------------------------------------------------------------------
# Permissions


@pytest.mark.parametrize("mask", [0o077, 0o027, 0o002])
def test_a_new_files_mode_follows_the_umask_at_write_time(tmp_path, mask):
    target = tmp_path / "set.csv"
    previous = os.umask(mask)
    try:
        atomic_write(target, _writing("new"), force=False)
    finally:
        os.umask(previous)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~mask


@pytest.mark.parametrize("mask", [0o077, 0o027, 0o002])
@pytest.mark.parametrize("mode", [0o600, 0o640, 0o664])
def test_a_replaced_files_mode_is_kept_whatever_the_umask(tmp_path, mask, mode):
    target = tmp_path / "set.csv"
    target.write_text("old")
    os.chmod(target, mode)
    previous = os.umask(mask)
    try:
        atomic_write(target, _writing("new"), force=True)
    finally:
        os.umask(previous)
    assert stat.S_IMODE(target.stat().st_mode) == mode


# --------------------------------------------------------------------------
# Signals, in this process


@pytest.fixture
def default_handlers():
    """SIGTERM and SIGHUP at SIG_DFL during the test, whatever they were before."""
    signums = [signal.SIGTERM, signal.SIGHUP]
    saved = {signum: signal.getsignal(signum) for signum in signums}
    for signum in signums:
        signal.signal(signum, signal.SIG_DFL)
    yield signums
    for signum, handler in saved.items():
        signal.signal(signum, handler)


@posix_only
def test_handlers_are_installed_during_a_write_and_restored(tmp_path, default_handlers):
    seen = {}

    def write(temporary):
        seen.update({s: signal.getsignal(s) for s in default_handlers})
        Path(temporary).write_text("new")

    atomic_write(tmp_path / "a.csv", write)
    assert all(handler != signal.SIG_DFL for handler in seen.values())
    for signum in default_handlers:
        assert signal.getsignal(signum) == signal.SIG_DFL


@posix_only
def test_a_handler_someone_chose_is_left_alone(tmp_path, default_handlers):
    def theirs(signum, frame):
        pass

    signal.signal(signal.SIGTERM, theirs)
    seen = []
    atomic_write(tmp_path / "a.csv",
                 lambda temporary: seen.append(signal.getsignal(signal.SIGTERM)))
    assert seen == [theirs]
    assert signal.getsignal(signal.SIGTERM) is theirs


@posix_only
def test_a_handler_set_during_the_write_is_kept(tmp_path, default_handlers):
    def theirs(signum, frame):
        pass

    atomic_write(tmp_path / "a.csv", lambda temporary: signal.signal(signal.SIGHUP, theirs))
    assert signal.getsignal(signal.SIGHUP) is theirs
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL


@posix_only
def test_nested_writes_restore_the_handlers_once(tmp_path, default_handlers):
    inner = tmp_path / "inner.csv"

    def outer_write(temporary):
        atomic_write(inner, _writing("inner"))
        # The outer write's handlers survive the inner write's end.
        assert signal.getsignal(signal.SIGTERM) != signal.SIG_DFL
        Path(temporary).write_text("outer")

    atomic_write(tmp_path / "outer.csv", outer_write)
    assert inner.read_text() == "inner"
    assert sorted(os.listdir(tmp_path)) == ["inner.csv", "outer.csv"]
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL


@posix_only
def test_a_signal_in_the_writer_is_delivered_again_after_clean_up(tmp_path, default_handlers):
    # Python's own handler makes the redelivery observable without dying.
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    targets = _pair(tmp_path)
    old = _prepare(targets, "first")

    def interrupted(temporary):
        Path(temporary).write_text("half")
        signal.raise_signal(signal.SIGTERM)
        time.sleep(5)  # not reached

    with pytest.raises(KeyboardInterrupt):
        atomic_write_files({targets[0]: _writing("new"), targets[1]: interrupted}, force=True)
    _assert_untouched(tmp_path, targets, old)
    assert signal.getsignal(signal.SIGTERM) is signal.default_int_handler


@posix_only
def test_a_signal_while_publishing_waits_until_all_is_published(tmp_path, default_handlers,
                                                                monkeypatch):
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    targets = _pair(tmp_path)
    _prepare(targets, "both")
    real = os.replace

    def signalled(src, dst, **options):
        if Path(dst) == targets[0]:
            signal.raise_signal(signal.SIGTERM)
        return real(src, dst, **options)

    monkeypatch.setattr(atomic.os, "replace", signalled)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_files({t: _writing("new") for t in targets}, force=True)
    assert [t.read_text() for t in targets] == ["new", "new"]
    assert sorted(os.listdir(tmp_path)) == sorted(t.name for t in targets)


@posix_only
def test_a_signal_in_a_nested_writer_cleans_up_both(tmp_path, default_handlers):
    signal.signal(signal.SIGTERM, signal.default_int_handler)

    def inner_write(temporary):
        Path(temporary).write_text("half")
        signal.raise_signal(signal.SIGTERM)

    def outer_write(temporary):
        Path(temporary).write_text("half")
        atomic_write(tmp_path / "inner.csv", inner_write)

    with pytest.raises(KeyboardInterrupt):
        atomic_write(tmp_path / "outer.csv", outer_write)
    assert os.listdir(tmp_path) == []
    assert signal.getsignal(signal.SIGTERM) is signal.default_int_handler


@posix_only
def test_a_write_in_another_thread_leaves_the_handlers_alone(tmp_path, default_handlers):
    errors: list[BaseException] = []
    seen = []

    def run():
        try:
            atomic_write(tmp_path / "a.csv",
                         lambda temporary: seen.append(signal.getsignal(signal.SIGTERM)))
        except BaseException as error:  # re-raised in the main thread below
            errors.append(error)

    thread = threading.Thread(target=run)
    thread.start()
    thread.join(timeout=10)
    if errors:
        raise errors[0]
    assert seen == [signal.SIG_DFL]
    assert os.listdir(tmp_path) == ["a.csv"]


# --------------------------------------------------------------------------
# Signals, in a child process

_CHILD = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from ase_sph.io.atomic import atomic_write, atomic_write_files

    case, directory, ready = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])

    def blocking(temporary):
        Path(temporary).write_text("half")
        ready.write_text("ready")
        time.sleep(30)

    if case == "single":
        atomic_write(directory / "set.csv", blocking, force=True)
    elif case == "pair":
        atomic_write_files({directory / "set.data": lambda t: Path(t).write_text("new"),
                            directory / "set.data.in": blocking}, force=True)
    elif case == "nested":
        def outer(temporary):
            Path(temporary).write_text("half")
            atomic_write(directory / "inner.csv", blocking)
        atomic_write(directory / "outer.csv", outer)
    print("not interrupted")
""")


def _run_child_until_ready(case: str, directory: Path, ready: Path) -> subprocess.Popen:
    root = Path(atomic.__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(root),
                                                                    os.environ.get("PYTHONPATH")]))}
    child = subprocess.Popen([sys.executable, "-c", _CHILD, case, str(directory), str(ready)],
                             env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    # Importing ase_sph takes seconds on a loaded machine: wait long, fail only if stuck.
    deadline = time.monotonic() + 60
    while not ready.exists():
        if child.poll() is not None or time.monotonic() > deadline:
            child.kill()
            _, err = child.communicate(timeout=5)
            pytest.fail(f"the child never got to its writer: {err.decode()}")
        time.sleep(0.01)
    return child


@posix_only
@pytest.mark.parametrize("case", ["single", "pair", "nested"])
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
def test_a_terminating_signal_leaves_no_temporary(tmp_path, case, signum):
    directory = tmp_path / "out"
    directory.mkdir()
    old = {}
    if case in ("single", "pair"):
        names = ["set.csv"] if case == "single" else ["set.data", "set.data.in"]
        for name in names:
            (directory / name).write_text(f"old {name}")
            old[name] = f"old {name}"
    child = _run_child_until_ready(case, directory, tmp_path / "ready")
    child.send_signal(signum)
    try:
        out, err = child.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        child.kill()
        child.communicate()
        pytest.fail("the child ignored the signal")
    assert child.returncode == -signum, err.decode()
    assert b"not interrupted" not in out
    assert sorted(os.listdir(directory)) == sorted(old)
    for name, text in old.items():
        assert (directory / name).read_text() == text
