"""The ``ase-sph`` command line: ``main(argv) -> int`` and its one error policy.

- Bad input (ase_sph's errors, a usage error), a file that cannot be read or
  written (``OSError``), a missing extra (``ImportError``) and memory that
  cannot be had (``MemoryError``): one line on stderr, exit code 2.
- Anything else is a bug in ase_sph: one line "internal error: ... (rerun
  with --debug for the traceback)", exit code 1; ``--debug`` shows the
  traceback.
- Warnings raised on the way are printed one line each after a successful
  run; a failing run prints its error line alone.

This module imports almost nothing at start-up, so that Ctrl-C during the
imports of numpy and ASE ends quietly too: ``main`` installs its own SIGINT
handler first, and does every other import under it.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from .usage import UsageError

if TYPE_CHECKING:
    from typing import Sequence

__all__ = ["EXIT_INTERNAL", "EXIT_USAGE", "UsageError", "main"]

EXIT_USAGE = 2
EXIT_INTERNAL = 1
EXIT_INTERRUPTED = 130


def _one_line(exc: BaseException) -> str:
    # Some libraries' messages span several lines.
    return " ".join(str(exc).split()) or type(exc).__name__


def _run(argv: list[str]) -> int:
    # The parser names the command; the commands' table runs it. Neither
    # imports the other, and both load only here (see the module's note).
    from .commands import COMMANDS
    from .parser import build_parser

    parser = build_parser()
    if not argv:
        # Bare ase-sph: what it can do, not a usage error.
        parser.print_help()
        return 0
    args = parser.parse_args(argv)
    return int(COMMANDS[args.command](args))


class _Interrupts:
    """SIGINT raises KeyboardInterrupt, as Python's own handler does, and is remembered.

    A Ctrl-C during the import of a compiled module does not always arrive
    as KeyboardInterrupt: numpy's C initialisation turns it into an
    ImportError ("PyCapsule_Import could not import module 'datetime'"),
    which would be reported as a broken install. The record tells them apart.
    """

    def __init__(self) -> None:
        self.received = False
        self._previous: object = None

    def _handle(self, signum: int, frame: object) -> None:
        self.received = True
        raise KeyboardInterrupt

    def __enter__(self) -> "_Interrupts":
        import signal
        import threading

        # Only the main thread may set handlers; elsewhere (main() called from
        # a thread) the process's own SIGINT handling stays.
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            import signal

            signal.signal(signal.SIGINT, self._previous)  # type: ignore[arg-type]


def _interrupted() -> int:
    print("ase-sph: interrupted", file=sys.stderr)
    return EXIT_INTERRUPTED


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``ase-sph`` with ``argv`` (default: ``sys.argv[1:]``); return the exit code."""
    try:
        with _Interrupts() as interrupts:
            return _main(argv, interrupts)
    except KeyboardInterrupt:  # also one arriving while an error line is printed
        return _interrupted()


def _main(argv: Sequence[str] | None, interrupts: _Interrupts) -> int:
    import traceback
    import warnings

    from ..errors import AseSphError

    #: What bad input or a bad environment raises: one line, exit 2.
    user_errors = (UsageError, AseSphError, OSError, ImportError, MemoryError)
    words = list(sys.argv[1:] if argv is None else argv)
    # --debug anywhere on the line, before or after the subcommand.
    debug = "--debug" in words
    words = [word for word in words if word != "--debug"]
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            code = _run(words)
        for warning in caught:
            print(f"ase-sph: warning: {_one_line(Exception(warning.message))}", file=sys.stderr)
        return code
    except SystemExit as exc:  # --help and --version
        return exc.code if isinstance(exc.code, int) else 0
    except user_errors as exc:
        if interrupts.received and isinstance(exc, ImportError):
            return _interrupted()  # a Ctrl-C that an import turned into ImportError
        if debug:
            traceback.print_exc()
        print(f"ase-sph: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return _interrupted()
    except Exception as exc:  # anything else is a bug: say so, in one line
        if debug:
            traceback.print_exc()
        hint = "" if debug else " (rerun with --debug for the traceback)"
        print(f"ase-sph: internal error: {type(exc).__name__}: {_one_line(exc)}{hint}",
              file=sys.stderr)
        return EXIT_INTERNAL


def build_parser():
    """The argument parser of ``ase-sph`` (see :mod:`ase_sph.cli.parser`)."""
    from .parser import build_parser as build

    return build()
