"""Progress of long fills and writes, shown only when someone is watching.

Library code calls :func:`report` with how much of a task is done; nothing
happens unless a caller installed a reporter with :func:`progress_bar`
(the command line does, when stderr is a terminal).
"""

from __future__ import annotations

import contextlib
import contextvars
import sys
import time
from typing import Callable, Iterator, TextIO

__all__ = ["progress_bar", "report"]

_REPORTER: contextvars.ContextVar[Callable[[str, int, int], None] | None] = contextvars.ContextVar(
    "ase_sph_progress", default=None
)
# A task this short never shows a bar.
_MIN_SECONDS = 0.5


def report(task: str, done: int, total: int) -> None:
    """Tell the installed reporter (if any) that ``done`` of ``total`` is finished."""
    reporter = _REPORTER.get()
    if reporter is not None:
        reporter(task, done, total)


class _Bar:
    def __init__(self, stream: TextIO, width: int = 30):
        self.stream, self.width = stream, width
        self.started: dict[str, float] = {}
        self.shown = False

    def __call__(self, task: str, done: int, total: int) -> None:
        now = time.monotonic()
        start = self.started.setdefault(task, now)
        if now - start < _MIN_SECONDS and done < total:
            return
        fraction = min(done / total, 1.0) if total else 1.0
        filled = int(self.width * fraction)
        self.stream.write(f"\r{task:<8s} [{'#' * filled}{'.' * (self.width - filled)}] {fraction:4.0%}")
        self.shown = True
        if done >= total:
            self.stream.write("\n")
            self.shown = False
        self.stream.flush()

    def close(self) -> None:
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()


@contextlib.contextmanager
def progress_bar(stream: TextIO | None = None, *, force: bool = False) -> Iterator[None]:
    """Show a progress bar on ``stream`` (stderr) while the block runs.

    Only when the stream is a terminal, unless ``force``.
    """
    stream = sys.stderr if stream is None else stream
    if not (force or (hasattr(stream, "isatty") and stream.isatty())):
        yield
        return
    bar = _Bar(stream)
    token = _REPORTER.set(bar)
    try:
        yield
    finally:
        _REPORTER.reset(token)
        bar.close()
