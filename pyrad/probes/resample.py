"""A light probe redrawn from one mapping into another (what `pyrad probemap` does).

Pixels are areas: pixel (column i, row j from the top) of a picture H rows high covers
u in [i/H, (i+1)/H] and v in [1-(j+1)/H, 1-j/H], its centre at ((i+0.5)/H, 1-(j+0.5)/H), as
rpict's pixels do (a -vta or -vtl picture's pixel centres sit at (k+0.5)/n of the view).
Each output pixel is the mean of k x k stratified samples over its area, each interpolated
bilinearly between the four input pixels around it; k is chosen pixel by pixel from how many
input pixels the output pixel spans, so shrinking a probe averages instead of aliasing and
only the pixels that need many samples pay for them. Samples outside
the output mapping's picture area (the corners of a ball or angular map) are left out of the
mean; a pixel with none inside is 0.
"""

from __future__ import annotations

import numpy as np

from pyrad.probes.mappings import Mapping

MAX_SUPERSAMPLING = 16          # samples per pixel side; 256 a pixel at most
SAMPLES_PER_BLOCK = 1 << 19     # bounds the temporary arrays (about 100 MB) whatever the size


def pixel_coordinates(columns, rows, height: int) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) of positions given in pixels (fractional columns and rows from the top-left
    corner) of a picture ``height`` rows high."""
    return np.asarray(columns) / height, 1.0 - np.asarray(rows) / height


def picture_position(u, v, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Fractional (column, row) index of (u, v), pixel centres at whole numbers."""
    return np.asarray(u) * height - 0.5, (1.0 - np.asarray(v)) * height - 0.5


def sample_bilinear(pixels: np.ndarray, column: np.ndarray, row: np.ndarray,
                    wraps: bool) -> np.ndarray:
    """(N, 3) values at fractional pixel indices; edges clamped, or columns wrapped around."""
    rows, columns = pixels.shape[:2]
    r0, r1, fr = _neighbours(row, rows, wraps=False)
    c0, c1, fc = _neighbours(column, columns, wraps)
    flat = pixels.reshape(rows * columns, 3)
    r0 *= columns
    r1 *= columns
    fc = fc[:, None]
    fr = fr[:, None]
    # np.take on the flat array: several times faster than indexing with two index arrays
    top = np.take(flat, r0 + c0, axis=0) * (1.0 - fc) + np.take(flat, r0 + c1, axis=0) * fc
    bottom = np.take(flat, r1 + c0, axis=0) * (1.0 - fc) + np.take(flat, r1 + c1, axis=0) * fc
    return top * (1.0 - fr) + bottom * fr


def _neighbours(position: np.ndarray, count: int, wraps: bool):
    """The two pixel indices around each fractional index, and the second one's weight."""
    if wraps:
        lower = np.floor(position)
        first = lower.astype(np.int64) % count
        return first, (first + 1) % count, position - lower
    position = np.clip(position, 0.0, count - 1.0)
    first = np.minimum(np.floor(position).astype(np.int64), max(count - 2, 0))
    return first, np.minimum(first + 1, count - 1), position - first


def to_probe(directions: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """World directions in a probe's own axes (frame's rows are those axes in the world)."""
    if np.array_equal(frame, np.eye(3)):
        return directions
    # three multiply-adds per axis: numpy's matmul with a 3-long inner axis is slow
    return np.stack([directions[..., 0] * axis[0] + directions[..., 1] * axis[1]
                     + directions[..., 2] * axis[2] for axis in frame], axis=-1)


def source_positions(target: Mapping, source: Mapping, frame: np.ndarray, u, v,
                     source_height: int):
    """Where output coordinates (u, v) of ``target`` fall in the ``source`` picture:
    (column, row, inside the target's picture area)."""
    directions, inside = target.to_direction(u, v)
    probe_directions = to_probe(directions, frame)
    su, sv = source.from_direction(probe_directions)
    column, row = picture_position(su, sv, source_height)
    return column, row, inside


def supersampling_levels(source: Mapping, source_shape, target: Mapping, width: int,
                         height: int, frame: np.ndarray, first: int, last: int) -> np.ndarray:
    """Samples per pixel side for output rows first..last-1: how many input pixels each
    output pixel spans, measured along its four edges (its corners mapped into the input).

    Only where an output pixel covers many input pixels does it need many samples: shrinking
    a probe, or near a direction the input spreads over many pixels (a mirror ball's rim
    holds all of -z); elsewhere one sample a pixel is bilinear interpolation.
    """
    rows, columns = np.meshgrid(np.arange(first, last + 1, dtype=np.float64),
                                np.arange(width + 1, dtype=np.float64), indexing="ij")
    column, row, inside = source_positions(target, source, frame,
                                           *pixel_coordinates(columns, rows, height),
                                           source_shape[0])

    def edge_lengths(axis: int) -> np.ndarray:
        step_c = np.diff(column, axis=axis)
        if source.wraps:       # the short way round: columns 0 and W-1 are neighbours
            step_c = (step_c + source_shape[1] / 2) % source_shape[1] - source_shape[1] / 2
        # a corner outside the target (a ball's or angular map's corner) maps nowhere real
        both_inside = np.delete(inside, -1, axis=axis) & np.delete(inside, 0, axis=axis)
        return np.where(both_inside, np.hypot(step_c, np.diff(row, axis=axis)), 0.0)

    across = edge_lengths(1)       # (rows+1, width): top and bottom edges of each pixel
    down = edge_lengths(0)         # (rows, width+1): left and right edges
    span = np.maximum(np.maximum(across[:-1], across[1:]), np.maximum(down[:, :-1], down[:, 1:]))
    corners_inside = inside[:-1, :-1] | inside[:-1, 1:] | inside[1:, :-1] | inside[1:, 1:]
    corners_outside = ~(inside[:-1, :-1] & inside[:-1, 1:] & inside[1:, :-1] & inside[1:, 1:])
    # a pixel across the target's edge gets at least 2 x 2 samples: an anti-aliased rim
    span = np.where(corners_inside & corners_outside, np.maximum(span, 2.0), span)
    return np.clip(np.ceil(span - 1e-9), 1, MAX_SUPERSAMPLING).astype(np.int64)


def remap(pixels: np.ndarray, source: Mapping, target: Mapping, width: int, height: int,
          frame: np.ndarray | None = None, supersampling: int | None = None) -> np.ndarray:
    """``pixels`` (H, W, 3 display order, laid out as ``source``) redrawn as ``target``:
    a float32 (height, width, 3) picture. ``frame`` rotates world directions into the
    source probe's (mappings.capture_frame); ``supersampling`` (samples per pixel side,
    the same for every pixel) is chosen pixel by pixel when None."""
    frame = np.eye(3) if frame is None else np.asarray(frame, np.float64)
    # float32 as read: half the memory of a large probe; the weights are float64
    pixels = np.nan_to_num(np.asarray(pixels, np.float32), nan=0.0, posinf=0.0, neginf=0.0)
    out = np.zeros((height, width, 3), np.float32)
    rows_per_block = max(1, SAMPLES_PER_BLOCK // (4 * width))
    for first in range(0, height, rows_per_block):
        last = min(height, first + rows_per_block)
        if supersampling:
            levels = np.full((last - first, width), supersampling, np.int64)
        else:
            levels = supersampling_levels(source, pixels.shape, target, width, height, frame,
                                          first, last)
        for k in np.unique(levels):
            block_rows, block_columns = np.nonzero(levels == k)
            pixels_per_chunk = max(1, SAMPLES_PER_BLOCK // (k * k))
            for start in range(0, len(block_rows), pixels_per_chunk):
                chunk = slice(start, start + pixels_per_chunk)
                rows, columns = block_rows[chunk] + first, block_columns[chunk]
                out[rows, columns] = _mean_of_samples(pixels, source, target, height, frame,
                                                      rows, columns, int(k))
    return out


def _mean_of_samples(pixels, source, target, height, frame, rows, columns, k):
    """(N, 3): each pixel's mean over its k x k stratified samples inside the target area."""
    offsets = (np.arange(k) + 0.5) / k
    sample_rows = rows[:, None, None] + offsets[None, :, None]
    sample_columns = columns[:, None, None] + offsets[None, None, :]
    sample_rows, sample_columns = np.broadcast_arrays(sample_rows, sample_columns)
    u, v = pixel_coordinates(sample_columns.ravel(), sample_rows.ravel(), height)
    column, row, inside = source_positions(target, source, frame, u, v, pixels.shape[0])
    values = sample_bilinear(pixels, column, row, source.wraps) * inside[:, None]
    total = values.reshape(len(rows), k * k, 3).sum(axis=1)
    count = inside.reshape(len(rows), k * k).sum(axis=1)[:, None]
    return (total / np.maximum(count, 1)).astype(np.float32)
