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
imports of numpy and ASE ends quietly too.
"""

from __future__ import annotations

import sys
import traceback
import warnings
from typing import Sequence

from ..errors import AseSphError
from .usage import UsageError

__all__ = ["EXIT_INTERNAL", "EXIT_USAGE", "UsageError", "main"]

EXIT_USAGE = 2
EXIT_INTERNAL = 1
EXIT_INTERRUPTED = 130


#: What bad input or a bad environment raises: one line, exit 2.
USER_ERRORS = (UsageError, AseSphError, OSError, ImportError, MemoryError)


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


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``ase-sph`` with ``argv`` (default: ``sys.argv[1:]``); return the exit code."""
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
    except USER_ERRORS as exc:
        if debug:
            traceback.print_exc()
        print(f"ase-sph: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("ase-sph: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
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
