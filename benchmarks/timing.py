"""What the benchmarks share: the best wall time of a few runs.

The scripts run as ``python benchmarks/bench_*.py``, which puts this folder
on ``sys.path``, so they import it as ``timing``.
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable


def best_of(function: Callable[[], Any], repeat: int = 3) -> tuple[float, Any]:
    """Best wall time (s) of ``repeat`` runs of ``function``, and its last result."""
    best, result = math.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return best, result
