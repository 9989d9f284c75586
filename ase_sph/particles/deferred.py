"""Columns made on first read: a fill's lattice keys.

A fill writes its positions; the lattice keys of its particles
(``cell_index`` and ``site``, 13 bytes a particle against the positions'
24) follow from the rows it filled, which take a few bytes a row. They are
made from those rows the first time they are read, so that a set that is
only written to a solver's file or plotted does not pay for them twice,
and a set whose keys are never read does not hold them at all.

A :class:`ColumnMap` is the mapping behind :attr:`ParticleSet.columns
<ase_sph.ParticleSet.columns>`: reading a deferred column makes it once,
read-only, and keeps it. The values are those an eager fill would have
written, bit for bit; only the moment they are made differs.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Mapping

import numpy as np

__all__ = ["ColumnMap", "DeferredColumn"]


@dataclass(frozen=True, eq=False)
class DeferredColumn:
    """A column of known dtype and shape whose values ``make()`` returns on demand.

    Parameters
    ----------
    dtype : numpy dtype
        The column's dtype.
    shape : tuple of int
        Its shape, ``(n, ...)``.
    make : callable
        Returns the values, an array of that dtype and shape. Called at most
        once per column (a lock keeps two threads from making it twice).
    """

    dtype: np.dtype
    shape: tuple[int, ...]
    make: Callable[[], np.ndarray]
    _made: list = field(default_factory=list, repr=False)
    _lock: Any = field(default_factory=threading.Lock, repr=False)

    def value(self) -> np.ndarray:
        """The values, made on the first call and kept read-only."""
        with self._lock:
            if not self._made:
                array = self.make()
                if array.dtype != self.dtype or array.shape != self.shape:
                    raise AssertionError(
                        f"a deferred column made {array.dtype}{array.shape}, "
                        f"not the {self.dtype}{self.shape} it declared")
                array.flags.writeable = False
                self._made.append(array)
            return self._made[0]

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        array = self.value()
        return array if dtype is None else array.astype(dtype, copy=False)


class ColumnMap(Mapping):
    """Named columns, some of them deferred until first read."""

    def __init__(self, columns: Mapping[str, Any]):
        self._columns = dict(columns)

    def __getitem__(self, name: str) -> np.ndarray:
        value = self._columns[name]
        return value.value() if isinstance(value, DeferredColumn) else value

    def __iter__(self) -> Iterator[str]:
        return iter(self._columns)

    def __len__(self) -> int:
        return len(self._columns)

    def __contains__(self, name: object) -> bool:
        # A name is held whether or not its values are made yet: asking makes nothing.
        return name in self._columns

    def __reversed__(self) -> Iterator[str]:
        return reversed(self._columns)

    def copy(self) -> dict[str, np.ndarray]:
        """A dict of the columns (deferred ones made), as ``dict.copy`` gives."""
        return dict(self)

    def __or__(self, other: Mapping) -> dict:
        return {**self, **other}

    def __ror__(self, other: Mapping) -> dict:
        return {**other, **self}

    def __repr__(self) -> str:
        def shown(value: Any) -> str:
            if isinstance(value, DeferredColumn) and not value._made:
                return f"<{value.dtype} {value.shape}, made when first read>"
            return repr(value.value() if isinstance(value, DeferredColumn) else value)

        return "{" + ", ".join(f"{name!r}: {shown(v)}" for name, v in self._columns.items()) + "}"

    def stored(self, name: str) -> Any:
        """Column ``name`` as held: a :class:`DeferredColumn` stays one (nothing is made)."""
        return self._columns[name]

    def is_deferred(self, name: str) -> bool:
        """Whether column ``name`` is still to be made."""
        value = self._columns[name]
        return isinstance(value, DeferredColumn) and not value._made


def shared(make: Callable[[], tuple[np.ndarray, ...]]) -> Callable[[int], np.ndarray]:
    """``make`` called once for several columns made together; ``part(k)`` is its k-th array.

    ``make`` is let go once called, and with it what it holds (a fill's rows).
    """
    lock = threading.Lock()
    maker: list = [make]
    made: list = []

    def part(k: int) -> np.ndarray:
        with lock:
            if not made:
                made.append(maker[0]())
                maker.clear()
            arrays = made[0]
        return arrays[k]

    return part
