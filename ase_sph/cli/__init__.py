"""The ``ase-sph`` command line: ``main(argv) -> int`` and its one error policy.

- Bad input (ase_sph's errors, a usage error), a file that cannot be read or
  written (``OSError``), a missing extra (``ImportError``) and memory that
  cannot be had (``MemoryError``): one line on stderr, exit code 2.
- Anything else is a bug in ase_sph: one line "internal error: ... (rerun
  with --debug for the traceback)", exit code 1; ``--debug`` shows the
  traceback.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from typing import Callable, Sequence

from ..errors import AseSphError
from .commands import UsageError
from .parser import build_parser

__all__ = ["EXIT_INTERNAL", "EXIT_USAGE", "build_parser", "main"]

EXIT_USAGE = 2
EXIT_INTERNAL = 1

#: What bad input or a bad environment raises: one line, exit 2.
USER_ERRORS = (UsageError, AseSphError, OSError, ImportError, MemoryError)


def _one_line(exc: BaseException) -> str:
    # Some libraries' messages span several lines.
    return " ".join(str(exc).split()) or type(exc).__name__


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``ase-sph`` with ``argv`` (default: ``sys.argv[1:]``); return the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    # --debug anywhere on the line, before or after the subcommand.
    debug = "--debug" in argv
    argv = [word for word in argv if word != "--debug"]
    try:
        args = build_parser().parse_args(argv)
        run: Callable[[argparse.Namespace], int] = args.run
        return run(args)
    except SystemExit as exc:  # --help and --version
        return exc.code if isinstance(exc.code, int) else 0
    except USER_ERRORS as exc:
        if debug:
            traceback.print_exc()
        print(f"ase-sph: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("ase-sph: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # anything else is a bug: say so, in one line
        if debug:
            traceback.print_exc()
            print(f"ase-sph: internal error: {type(exc).__name__}: {_one_line(exc)}",
                  file=sys.stderr)
        else:
            print(f"ase-sph: internal error: {type(exc).__name__}: {_one_line(exc)} "
                  "(rerun with --debug for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL
