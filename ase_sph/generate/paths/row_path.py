"""The row path: each lattice row keeps the stretches its intervals allow.

See :mod:`ase_sph.generate.paths` for the nouns (row, stretch, core, run,
window, group).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Iterator, NamedTuple

import numpy as np

from ...progress import report
from ..answers import SLACK, checked_distance, inside_by_rule, missed_points
from ..bounds import inner_pad, is_exact_convex, outer_candidates_out, rounding_margin
from ..points import SLAB_POINTS, LatticePoints, empty_keys, index_ranges
from .rows import (Stretches, check_row_ends, row_candidates, row_points_at, row_stretches,
                   stretch_groups)
from .writer import Runs, write_keys, write_positions

__all__ = ["KeptRuns", "RowPath", "StretchRanges"]

# Candidates tested at each end of a long row to find where it enters and
# leaves an exact convex shape; the rest of the row is then inside. The
# slack's candidates, the chord's first, and one whole step inside it: a row
# the window does not settle (one grazing the boundary) is tested whole.
_WINDOW = SLACK + 2


@dataclass(frozen=True, eq=False)
class RowPath:
    """Row fill: each lattice row along cell[2] keeps the stretches its intervals allow.

    A segment is one stretch of a row (a convex shape has one per row).
    """

    cell: np.ndarray
    domain: object
    eps: float
    cut_hi: np.ndarray | None
    rows: Stretches
    start: np.ndarray  # (3,) int64 lowest cell index of the bounding box
    stop: np.ndarray  # (3,) int64 highest
    n_sites: int
    margin: float  # rounding allowance of the signed distance (length unit)
    # The candidate just outside a convex shape's chord is surely not kept.
    outer_out: bool = False

    @classmethod
    def make(cls, cell, fractions, origin, domain, lo, hi, eps, cut_hi, *,
             max_particles: int | None = None, what: str = "this fill") -> "RowPath":
        """The path of the rows meeting ``domain``, made block by block.

        Refuses ``max_particles`` as soon as the rows made so far surely
        keep more (their cores; without a cut only: a cut may leave a
        core's points out), before the rest are made.

        Raises
        ------
        MemoryLimitError
            If the rows would not fit in memory (counted before any is
            made), or surely keep more than ``max_particles`` particles.
        """
        start, stop = index_ranges(cell, origin, lo, hi)
        margin = rounding_margin(domain, cell, origin, lo, hi)
        outer_out = outer_candidates_out(domain, cell, origin, lo, hi, eps, margin)
        inner = None
        if outer_out and cut_hi is None:
            inner = inner_pad(domain, cell, origin, lo, hi, eps, margin)
        rows = row_stretches(cell, fractions, origin, domain, start, stop, eps, inner,
                             max_particles=max_particles if cut_hi is None else None, what=what)
        return cls(cell, domain, eps, cut_hi, rows, start, stop, len(fractions), margin,
                   outer_out)

    @property
    def upper(self) -> int:
        return int(self.rows.lengths.sum())

    def part(self, start: int, stop: int) -> "RowPath":
        return replace(self, rows=self.rows.select(slice(start, stop)))

    def pieces(self) -> Iterator[LatticePoints]:
        """The points, a group of rows at a time: counted runs where the domain allows.

        Bit for bit the points of :meth:`tested_pieces`, in the same order:
        an exact convex shape or a watertight mesh has each group's runs
        counted exactly and written; other groups are tested candidate by
        candidate.
        """
        rows = self.rows
        for group in stretch_groups(rows.lengths):
            yield self._group_runs(group)
            report("filling", group.stop, rows.lengths.size)

    def tested_pieces(self) -> Iterator[LatticePoints]:
        """The points with every candidate tested by the fill's rule: the reference path."""
        rows = self.rows
        for group in stretch_groups(rows.lengths):
            yield self._group_points(group)

    def _group_runs(self, group: slice) -> LatticePoints:
        part = replace(self, rows=self.rows.select(group))
        ranges = part.runs()
        if ranges is None:
            return self._group_points(group)
        runs = part.kept_runs(ranges)
        out = LatticePoints(np.empty((runs.total, 3)), *empty_keys(runs.total))
        write_positions(self.cell, runs, out.positions, task=None)
        write_keys(runs, out.cell_index, out.site)
        return out

    def _mask(self, columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The fill's rule on candidate points (3, m): (inside, kept) where kept adds the cut."""
        inside = inside_by_rule(self.domain, columns.T, self.eps)
        return inside, self._cut(columns, inside)

    def _cut(self, columns: np.ndarray, inside: np.ndarray) -> np.ndarray:
        if self.cut_hi is None:
            return inside
        return inside & (columns < (self.cut_hi - self.eps)[:, None]).all(axis=0)

    def _group_points(self, group: slice) -> LatticePoints:
        rows = self.rows
        columns, steps, counts = row_candidates(self.cell, rows, group)
        inside, mask = self._mask(columns)
        check_row_ends(self.domain, inside, counts, rows, group)
        kept = np.flatnonzero(mask)
        out = LatticePoints(np.empty((kept.size, 3)), np.empty((kept.size, 3), np.int32),
                            np.empty(kept.size, np.int8))
        out.positions[:] = columns[:, kept].T
        # The row's (n0, n1, site) is shared by its points: repeat it per kept point.
        per_row = np.add.reduceat(mask, np.cumsum(counts) - counts)
        row_keys = np.asarray(rows.keys[group])
        out.cell_index[:, 0] = np.repeat(row_keys[:, 0], per_row)
        out.cell_index[:, 1] = np.repeat(row_keys[:, 1], per_row)
        out.cell_index[:, 2] = steps[kept]
        out.site[:] = np.repeat(row_keys[:, 2], per_row)
        return out

    # --- the fast way: count exactly, then write the runs ----------------

    def runs(self) -> "KeptRuns | None":
        """The kept runs of the fill, counted exactly before any point is made.

        An exact convex shape keeps one run a stretch. A domain with cores
        (a watertight Mesh) keeps its cores whole and has the candidates
        outside them tested. None for other domains: their rows are tested
        candidate by candidate as they are made (:meth:`pieces`), which
        costs no more than counting.
        """
        if not is_exact_convex(self.domain):
            if self.cut_hi is None and bool((self.rows.core_last >= self.rows.core_first).any()):
                return self._cored_runs()
            return None
        ranges = self.inside_ranges()
        if not bool(ranges.single.all()):
            return None
        return KeptRuns(np.arange(ranges.kept.size), ranges.first_in, ranges.kept)

    def kept_runs(self, ranges: "KeptRuns") -> Runs:
        """The runs that :meth:`runs` counted, as rows of points in the order of :meth:`pieces`."""
        rows = self.rows
        k = rows.lengths.size
        if ranges.owner.size == k and bool((ranges.owner == np.arange(k)).all()):
            # One run a stretch (a convex shape): the rows as they are, no copy.
            return Runs(rows.bases, rows.keys, ranges.first, ranges.kept)
        live = np.flatnonzero(ranges.kept > 0)
        owner = ranges.owner[live]
        return Runs(rows.bases[owner], rows.keys[owner], ranges.first[live], ranges.kept[live])

    def _cored_runs(self) -> "KeptRuns":
        """The kept runs of a domain with cores: every candidate outside the cores tested.

        A stretch's candidates before its core and after it (all of them
        where it has none) get the fill's rule; the core's are inside. Kept
        candidates and cores next to each other join into runs.
        """
        rows = self.rows
        has = rows.core_last >= rows.core_first
        last = rows.first + rows.lengths - 1
        head_len = np.where(has, rows.core_first - rows.first, rows.lengths)
        tail_len = np.where(has, last - rows.core_last, 0)
        tested = head_len + tail_len
        # A core that is its whole stretch (a sure one) is a run as it is.
        whole = has & (tested == 0)
        busy = np.flatnonzero(~whole)
        group_runs = []
        for group in stretch_groups(tested[busy], 4 * SLAB_POINTS):
            which = busy[group]
            group_runs.append(self._cored_group(which, has[which], head_len[which], tail_len[which]))
        if whole.any():
            kept = np.flatnonzero(whole)
            group_runs.append(KeptRuns(kept, rows.core_first[kept],
                                   rows.core_last[kept] - rows.core_first[kept] + 1))
        if not group_runs:
            empty = np.empty(0, dtype=np.int64)
            return KeptRuns(empty, empty, empty)
        runs = KeptRuns(*(np.concatenate([p[k] for p in group_runs]) for k in range(3)))
        if len(group_runs) > 1:
            # Rows are busy or whole, never both: their runs in stretch order.
            order = np.argsort(runs.owner, kind="stable")
            runs = KeptRuns(*(a[order] for a in runs))
        return runs

    def _cored_group(self, which: np.ndarray, has: np.ndarray, head_len: np.ndarray,
                     tail_len: np.ndarray) -> "KeptRuns":
        rows = self.rows
        # Head 0, tail 0, head 1, ...: the tested candidates in the fill's order.
        tested_owner = np.repeat(which, 2)
        tested_first = np.column_stack([rows.first[which], rows.core_last[which] + 1]).reshape(-1)
        tested_len = np.column_stack([head_len, tail_len]).reshape(-1)
        total = int(tested_len.sum())
        steps = np.arange(total, dtype=np.int64) + np.repeat(
            tested_first - (np.cumsum(tested_len) - tested_len), tested_len)
        columns = row_points_at(self.cell, rows.bases[tested_owner], steps, tested_len)
        inside, mask = self._mask(columns)
        # The stretch's first and last candidate are tested (a core leaves them out).
        tested_start = np.cumsum(tested_len) - tested_len
        # (A sure stretch may have none tested: its ends are not checked.)
        first_at = tested_start[0::2]
        last_at = np.where(has, tested_start[1::2] + tail_len, tested_start[0::2] + head_len) - 1
        start_checked, end_checked = rows.edge_start[which], rows.edge_end[which]
        if (inside[first_at[start_checked]]).any() or (inside[last_at[end_checked]]).any():
            raise missed_points(self.domain)
        owner = np.repeat(tested_owner, tested_len)
        kept = np.flatnonzero(mask)
        core = which[has]
        # Elements in order: kept candidates (one point each) and cores.
        e_owner = np.concatenate([owner[kept], core])
        e_first = np.concatenate([steps[kept], rows.core_first[core]])
        e_len = np.concatenate([np.ones(kept.size, np.int64),
                                rows.core_last[core] - rows.core_first[core] + 1])
        order = np.lexsort((e_first, e_owner))
        e_owner, e_first, e_len = e_owner[order], e_first[order], e_len[order]
        joined = np.zeros(e_owner.size, dtype=bool)
        joined[1:] = (e_owner[1:] == e_owner[:-1]) & (e_first[1:] == e_first[:-1] + e_len[:-1])
        begin = np.flatnonzero(~joined)
        if begin.size == 0:
            empty = np.empty(0, dtype=np.int64)
            return KeptRuns(empty, empty, empty)
        return KeptRuns(e_owner[begin], e_first[begin], np.add.reduceat(e_len, begin))

    # --- exact counts and ranges without making the points --------------

    def segment_counts(self) -> np.ndarray:
        return self.inside_ranges().kept

    def inside_ranges(self) -> "StretchRanges":
        """Per stretch, the first and last n2 the fill keeps, and how many.

        Where the domain is an exact convex shape (a ChordDomain such as a Sphere:
        exact signed distance, so that inside a row is one stretch), a
        settled stretch (:meth:`_settled`) keeps its core untested; of the
        other long rows only the ``_WINDOW`` candidates at each end are
        tested, the rest of the row being inside when the innermost tested
        points are inside by more than the rounding of the signed distance.
        Every other row (short, grazing, or of another domain) is tested
        candidate by candidate, with the fill's own formula and rule.
        """
        rows = self.rows
        settled = self._settled(rows)
        # Settled stretches keep their cores; the others are tested in groups.
        ranges = StretchRanges(np.where(settled, rows.core_first, 1),
                            np.where(settled, rows.core_last, 0),
                            np.where(settled, rows.core_last - rows.core_first + 1, 0),
                            np.ones(settled.size, dtype=bool))
        busy = np.flatnonzero(~settled)
        for group in stretch_groups(rows.lengths[busy], 8 * SLAB_POINTS):
            which = busy[group]
            for whole, part in zip(ranges, self._ranges_of(rows.select(which))):
                whole[which] = part
        return ranges

    def _ranges_of(self, rows: Stretches) -> "StretchRanges":
        """:meth:`inside_ranges` of some stretches, none of them settled."""
        k = rows.lengths.size
        first_in = np.ones(k, dtype=np.int64)
        last_in = np.zeros(k, dtype=np.int64)
        count = np.zeros(k, dtype=np.int64)
        single = np.ones(k, dtype=bool)
        windowed = np.zeros(k, dtype=bool)
        if is_exact_convex(self.domain):
            windowed = rows.lengths > 2 * _WINDOW + 2
        todo = np.flatnonzero(~windowed)
        if windowed.any():
            done, lo_in, hi_in = self._windows(rows, np.flatnonzero(windowed))
            which = np.flatnonzero(windowed)
            first_in[which[done]], last_in[which[done]] = lo_in[done], hi_in[done]
            count[which[done]] = hi_in[done] - lo_in[done] + 1
            todo = np.union1d(todo, which[~done])
        if todo.size:
            self._full(rows, todo, first_in, last_in, count, single)
        return StretchRanges(first_in, last_in, count, single)

    def _settled(self, rows: Stretches) -> np.ndarray:
        """Stretches of an exact convex shape whose core is their chord's candidates, (k,) bool.

        The candidates of the chord at twice the rule's reach are a
        stretch's candidates but its ``SLACK`` at each end; the core's are
        all kept (:func:`inner_pad`), and those outside the chord are not
        (``outer_out``). Where both hold the same candidates, the core is
        what the fill keeps of the row, untested.
        """
        if not self.outer_out or self.cut_hi is not None:
            return np.zeros(rows.lengths.size, dtype=bool)
        last = rows.first + rows.lengths - 1
        return ((rows.core_first == rows.first + SLACK) & (rows.core_last == last - SLACK)
                & (rows.core_last >= rows.core_first))

    def _tested(self, rows: Stretches, which: np.ndarray, steps: np.ndarray):
        """The fill's rule at steps (w, r) of rows ``which``: (kept, inside, signed distance).

        Each (w, r) array, so that a window's column is one contiguous
        vector; the points are those of :func:`row_points_at`, bit for bit.
        """
        # Components as rows, as in row_points_at: long contiguous loops.
        columns = np.empty((3, *steps.shape))
        fsteps = steps.astype(np.float64)
        bases = rows.bases[which]
        for k in range(3):
            np.multiply(fsteps, self.cell[2, k], out=columns[k])
            columns[k] += bases[:, k]
        flat = columns.reshape(3, -1)
        distance = checked_distance(self.domain, flat.T)
        inside = distance <= self.eps
        kept = self._cut(flat, inside)
        return kept.reshape(steps.shape), inside.reshape(steps.shape), distance.reshape(steps.shape)

    def _windows(self, rows: Stretches, which: np.ndarray):
        """Ends of long rows from a few candidates each; ``done`` where that settles it.

        Row j of each window is the j-th tested candidate from that end of
        the row: a settled end is not kept, then kept, then kept by more
        than the rounding of the signed distance (so the rest of the row is
        inside). Without a cut, only the last slack candidate and the
        chord's first are tested: the kept set of a convex shape is one run,
        so a candidate beyond one that is not kept, on the side away from
        one kept with margin, is not kept either (the signed distance of a
        convex shape is convex along the row). Where the chord is known to be
        right to well within the rule's reach (``outer_out``, see
        :func:`outer_candidates_out`), the chord's first alone is tested.
        """
        if self.cut_hi is not None:
            offsets: tuple[int, ...] = tuple(range(_WINDOW))
        elif self.outer_out:
            offsets = (SLACK,)  # the chord's first alone: the one before is not kept
        else:
            offsets = (SLACK - 1, SLACK)
        w = len(offsets)
        first = rows.first[which]
        last = first + rows.lengths[which] - 1
        step = np.asarray(offsets, dtype=np.int64)[:, None]
        kept, inside, distance = self._tested(rows, which,
                                              np.concatenate((first + step, last - step)))
        if offsets[0] == 0 and ((inside[0] & rows.edge_start[which]).any()
                                or (inside[w] & rows.edge_end[which]).any()):
            raise missed_points(self.domain)
        safe = self.eps - self.margin
        done = kept[w - 1] & kept[2 * w - 1] & (distance[w - 1] < safe) & (
            distance[2 * w - 1] < safe)
        if self.cut_hi is None and not self.outer_out:
            # The candidates further out are left untested: the outermost tested is not kept.
            done &= ~kept[0] & ~kept[w]
        for j in range(w - 1):
            done &= kept[j + 1] >= kept[j]
            done &= kept[w + j + 1] >= kept[w + j]
        # Monotone windows: the first kept candidate follows the ones not kept.
        lo_in = first + offsets[0] + w - np.count_nonzero(kept[:w], axis=0)
        hi_in = last - offsets[0] - w + np.count_nonzero(kept[w:], axis=0)
        return done, lo_in, hi_in

    def _full(self, rows: Stretches, which: np.ndarray, first_in, last_in, count, single) -> None:
        """Every candidate of rows ``which`` tested: exact for any domain."""
        columns, steps, counts = row_candidates(self.cell, rows, which)
        inside, mask = self._mask(columns)
        starts = np.cumsum(counts) - counts
        ends = starts + counts - 1
        if (inside[starts] & rows.edge_start[which]).any() or (
                inside[ends] & rows.edge_end[which]).any():
            raise missed_points(self.domain)
        per_row = np.add.reduceat(mask, starts)
        # Steps rise along a row: its first and last kept are its extremes.
        kept_steps = steps[mask]
        kept_end = np.cumsum(per_row)
        has = per_row > 0
        lo = kept_steps[(kept_end - per_row)[has]]
        hi = kept_steps[kept_end[has] - 1]
        first_in[which[has]], last_in[which[has]] = lo, hi
        count[which] = per_row
        single[which] = ~has
        single[which[has]] = hi - lo + 1 == per_row[has]


class KeptRuns(NamedTuple):
    """The kept points of a row fill as runs of n2, in the fill's order."""

    owner: np.ndarray  # (r,) int64 stretch of each run
    first: np.ndarray  # (r,) int64 first n2
    kept: np.ndarray  # (r,) int64 points


class StretchRanges(NamedTuple):
    first_in: np.ndarray  # (k,) int64 first n2 kept (1 when none)
    last_in: np.ndarray  # (k,) int64 last n2 kept (0 when none)
    kept: np.ndarray  # (k,) int64 points kept
    single: np.ndarray  # (k,) bool: the kept points are one run of n2
