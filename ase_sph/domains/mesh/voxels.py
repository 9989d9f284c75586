"""The classification grid: voxels far from a mesh's surface, inside or outside as a whole.

Part of :mod:`ase_sph.domains.mesh`. A voxel grid over the bounds (about
:data:`GRID_VOXELS` voxels): voxels that a triangle may touch (found by
sampling every triangle finer than a voxel) and their neighbours are
*near*; the others form connected regions that no surface crosses, each
inside or outside as a whole (one exact winding number per region). A far
voxel also knows whether it lies within the distance band of the surface.
Each voxel holds one *voxel code* (:data:`_OUT`, :data:`_IN`,
:data:`_OUT_BAND`, :data:`_IN_BAND`, :data:`_NEAR`); bit 0 of a far code
is "inside".

Lengths in the mesh's unit.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .cleaning import _cap_reach, _Caps, _require

FloatArray = NDArray[np.float64]

#: Voxels of the classification grid (about; fewer for a small mesh).
GRID_VOXELS = 2**22

# Voxel codes: far outside / inside beyond the band, within the band, near.
_OUT, _IN, _OUT_BAND, _IN_BAND, _NEAR = 0, 1, 2, 3, 4
# Triangles are sampled this finely, in voxel sizes: under one voxel, so that
# the voxel of any triangle point neighbours the voxel of a sample.
_SAMPLING = 0.9
# A point of a near voxel is at most this many voxel sizes from the surface:
# two voxel diagonals (the dilation) plus the sampling's spacing.
_NEAR_REACH = 2.0 * math.sqrt(3.0) + 1.0


class _Grid(NamedTuple):
    lo: FloatArray  # (3,) corner of voxel (0, 0, 0)
    step: float  # voxel size
    code: NDArray[np.uint8]  # (nx, ny, nz) voxel codes
    reach: float  # largest distance of a near point from the surface


def _grid_shape(lo: FloatArray, hi: FloatArray, band: float, voxels: int):
    """Voxel size and grid corner: about ``voxels`` voxels over the bounds grown by the band."""
    extent = np.maximum(hi - lo, 1e-9 * float(np.max(hi - lo)))
    step = float(np.prod(extent) / voxels) ** (1.0 / 3.0)
    step = max(step, float(extent.max()) / 1024.0)
    margin = band + (_NEAR_REACH + 2.0) * step
    corner = lo - margin
    shape = np.ceil((hi + margin - corner) / step).astype(np.int64) + 1
    return corner, step, tuple(int(s) for s in shape)


def _surface_samples(vertices: FloatArray, faces: NDArray[np.int64], spacing: float):
    """Points on every triangle, each triangle point within ``spacing`` of one; in chunks."""
    tri = vertices[faces]
    lengths = np.linalg.norm(tri[:, [1, 2, 0]] - tri[:, [2, 0, 1]], axis=2)  # edge opposite k
    apex = np.argmin(lengths, axis=1)  # the vertex opposite the shortest edge
    rows = np.arange(len(faces))
    a = tri[rows, apex]
    p = tri[rows, (apex + 1) % 3]
    q = tri[rows, (apex + 2) % 3]
    n_s = np.ceil(np.maximum(np.linalg.norm(p - a, axis=1), np.linalg.norm(q - a, axis=1))
                  / spacing).astype(np.int64)
    n_t = np.ceil(lengths[rows, apex] / spacing).astype(np.int64)
    counts = (n_s + 1) * (n_t + 1)
    start = 0
    while start < len(faces):
        stop = int(np.searchsorted(np.cumsum(counts[start:]), 1 << 22, "right")) + start + 1
        stop = min(stop, len(faces))
        block = slice(start, stop)
        per = counts[block]
        owner = np.repeat(np.arange(stop - start), per)
        local = np.arange(int(per.sum())) - np.repeat(np.cumsum(per) - per, per)
        width = n_t[block][owner] + 1
        s = (local // width) / n_s[block][owner]
        t = (local % width) / n_t[block][owner].clip(min=1)
        ab = a[block][owner]
        along = (p[block][owner] - ab) + t[:, None] * (q[block][owner] - p[block][owner])
        yield ab + s[:, None] * along
        start = stop


def _build_grid(vertices: FloatArray, faces: NDArray[np.int64], caps: _Caps | None,
                band: float, voxels: int) -> _Grid:
    """Classify the voxels of the (capped) mesh; see the module's description."""
    ndimage = _require("scipy.ndimage")
    igl = _require("igl")
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    corner, step, shape = _grid_shape(lo, hi, band, voxels)
    surface = np.zeros(shape, dtype=bool)
    # Every triangle point lies within 0.9 step of a sample, so its voxel is
    # next to (or is) the sample's: the dilation below marks it near.
    for samples in _surface_samples(vertices, faces, _SAMPLING * step):
        index = np.floor((samples - corner) / step).astype(np.int64)
        surface[index[:, 0], index[:, 1], index[:, 2]] = True
    near = ndimage.binary_dilation(surface, structure=np.ones((3, 3, 3), dtype=bool))
    if caps is not None:
        reach = _cap_reach(len(caps.radii))
        for centre, radius in zip(caps.centres, caps.radii):
            _mark_ball(near, corner, step, centre, reach * radius + math.sqrt(3.0) * step)
    labels, count = ndimage.label(~near)
    code = np.full(shape, _NEAR, dtype=np.uint8)
    if count:
        flat = labels.reshape(-1)
        _, first = np.unique(flat, return_index=True)
        first = first[flat[first] > 0]
        centres = corner + (np.column_stack(np.unravel_index(first, shape)) + 0.5) * step
        winding = igl.winding_number(vertices, faces, np.ascontiguousarray(centres))
        state = np.zeros(count + 1, dtype=np.uint8)
        state[flat[first]] = winding >= 0.5
        # Within the band: Chebyshev distance to a surface voxel of at most K voxels.
        k = int(math.ceil(band / step + 2.0))
        in_band = ndimage.maximum_filter(surface.view(np.uint8), size=2 * k + 1).view(bool)
        far = labels > 0
        code[far] = state[labels[far]] + 2 * in_band[far]
    return _Grid(corner, step, code, _NEAR_REACH * step)


def _mark_ball(mask: np.ndarray, corner: FloatArray, step: float, centre: FloatArray,
               radius: float) -> None:
    """Set the voxels whose centre lies within ``radius`` of ``centre``."""
    first = np.maximum(np.floor((centre - radius - corner) / step).astype(np.int64), 0)
    last = np.minimum(np.ceil((centre + radius - corner) / step).astype(np.int64),
                      np.array(mask.shape) - 1)
    if (last < first).any():
        return
    axes = [corner[k] + (np.arange(first[k], last[k] + 1) + 0.5) * step - centre[k] for k in range(3)]
    inside = (axes[0][:, None, None] ** 2 + axes[1][None, :, None] ** 2
              + axes[2][None, None, :] ** 2) <= radius**2
    view = mask[first[0]:last[0] + 1, first[1]:last[1] + 1, first[2]:last[2] + 1]
    view |= inside


def _lookup(grid: _Grid, points: FloatArray) -> NDArray[np.uint8]:
    """Code of each point's voxel; points off the grid are far outside."""
    shape = grid.code.shape
    strides = (shape[1] * shape[2], shape[2], 1)
    # One flat voxel number a point, component by component (long loops).
    flat = np.zeros(len(points), dtype=np.int64)
    on = np.ones(len(points), dtype=bool)
    for k in range(3):
        index = np.floor((points[:, k] - grid.lo[k]) / grid.step)
        on &= (index >= 0) & (index < shape[k])
        np.clip(index, 0, shape[k] - 1, out=index)
        flat += index.astype(np.int64) * strides[k]
    codes = np.take(grid.code.reshape(-1), flat)
    codes[~on] = _OUT
    return codes
