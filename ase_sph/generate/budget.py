"""The memory budget of a fill: counts estimated, bounded and refused before allocating."""

from __future__ import annotations

import math
import os

import numpy as np

from ..errors import MemoryLimitError

__all__ = ["BYTES_PER_PARTICLE", "PLAN_BYTES_PER_ROW", "check_count", "check_rows",
           "estimate_count"]

#: Memory a filled set takes per particle: positions, (n, 3) float64, the
#: cell index, (n, 3) int32, and the site, int8. The other per-particle
#: arrays of a filled set are broadcast views of scalars.
BYTES_PER_PARTICLE = 24 + 12 + 1

#: Bytes a row path's plan holds at its peak per candidate lattice row (its
#: stretches, their counts and running sums, the tasks' parts): measured
#: 137-139 B per segment for balls of 7.4e5 to 4.7e7 fcc particles, rounded up.
PLAN_BYTES_PER_ROW = 160


def estimate_count(volume: float, volume_per_particle: float) -> float:
    """The expected particle count of a domain, ``volume / V_p`` (may be inf)."""
    with np.errstate(over="ignore"):
        return float(np.ceil(np.float64(volume) / np.float64(volume_per_particle)))


def _physical_memory() -> int | None:
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, OSError, ValueError):
        return None


def check_count(count: float, max_particles: int, what: str, *, exact: bool,
                at_least: bool = False) -> None:
    """Refuse a fill of ``count`` particles above ``max_particles`` or the machine's memory.

    ``exact`` counts are named as they are, others as "about"; with
    ``at_least``, ``count`` is a lower bound on the fill's count (the
    particles found so far), named as such.

    Raises
    ------
    MemoryLimitError
        Naming the count, its memory and the limit.
    """
    gib = count * BYTES_PER_PARTICLE / 2**30
    size = f"{count:.0f}" if exact and math.isfinite(count) else f"about {count:.3g}"
    if at_least:
        size = f"at least {size}"
    if count > max_particles:
        raise MemoryLimitError(
            f"{what} would make {size} particles ({gib:.3g} GiB), above "
            f"max_particles={max_particles}; pass a larger max_particles"
        )
    memory = _physical_memory()
    if memory is not None and count * BYTES_PER_PARTICLE > 0.8 * memory:
        raise MemoryLimitError(
            f"{what} would make {size} particles ({gib:.3g} GiB), more than this "
            f"machine's memory ({memory / 2**30:.3g} GiB) can hold"
        )


def check_rows(rows: float, what: str, *, upper: bool = False,
               plan: str = "a row path") -> None:
    """Refuse ``plan`` of ``rows`` lattice rows that would not fit in memory.

    ``rows`` is counted before any row is made (``upper``: a bound from
    the bounding box, named "up to"); each takes :data:`PLAN_BYTES_PER_ROW`.

    Raises
    ------
    MemoryLimitError
        If the rows would take more than 0.8 of this machine's memory;
        names their number and memory.
    """
    memory = _physical_memory()
    if memory is not None and rows * PLAN_BYTES_PER_ROW > 0.8 * memory:
        raise MemoryLimitError(
            f"{what} would make {plan} of {'up to ' if upper else ''}{rows:.3g} lattice "
            f"rows ({rows * PLAN_BYTES_PER_ROW / 2**30:.3g} GiB), more than this machine's "
            f"memory ({memory / 2**30:.3g} GiB) can hold")
