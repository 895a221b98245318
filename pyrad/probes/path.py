"""Which probes of a sequence light a point: the point of the path for a ray, and its weights.

The path is the polyline through the probe positions P_0 .. P_{n-1}. A point of it is given as
(segment j, parameter t in [0, 1]): P_j + t (P_{j+1} - P_j), lit by probes j and j + 1 with
weights 1 - t and t (linear interpolation; they sum to 1). Three ways to choose it:

nearest (Khoury 2009, 3.1.3)
    the point of the path closest to the shaded point p (the ray's origin); beyond the ends
    the end probe (t is clamped to the segment).
projection (3.1.4, eq. 3.3 and appendix C, generalised to every segment)
    the point of the path closest to the ray's line p + s d: for each segment, the pair of
    closest points between the line and the segment (s free, t clamped to [0, 1]); the
    segment of least distance wins. Two segments at the same distance (a bent path crossed
    twice by the line) are decided by |s|: the crossing nearer the shaded point, whose light
    is the likelier to be the same (the virtual objects stand off the path). A ray parallel
    to a segment (or a segment of zero length) has no single closest pair: for that segment
    the nearest point to p is used instead, never dividing by zero.
reprojection (3.1.5, eq. 3.4)
    probes captured as orthographic pictures of a mirror sphere of radius R, the camera in
    direction a from the sphere: the light the picture shows for direction d left the
    sphere's surface on a ray that crosses the sphere's axis (through its centre along a) at
    distance R / (2 cos(theta / 2)) from the centre, cos theta = d . a (the paraxial focus
    R/2 for theta = 0). So in direction d each probe saw from its position shifted by
    o(d) = a R / (2 cos(theta / 2)); projection is done with the ray's origin shifted by
    -o(d). Directions behind the sphere (theta near pi) are limited to MAX_SHIFT R.

The searches run in compiled kernels (path_kernels.py) over blocks of segments, each block
bounded by a capsule (the points within a radius of the segment from the block's first vertex
to its last): a block whose capsule lies farther than the best segment found is skipped. On a
straight stretch the capsule is the stretch itself, so a ray visits one or two blocks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NEAREST, PROJECTION, REPROJECTION = 0, 1, 2
METHODS = {NEAREST: "nearest", PROJECTION: "projection", REPROJECTION: "reprojection"}
MAX_SHIFT = 10.0          # the longest reprojection shift, in sphere radii
BLOCK = 8                 # segments per bounding sphere


@dataclass
class ProbePath:
    """The polyline through the probe positions, with its blocks of segments."""

    vertices: np.ndarray          # (n, 3)
    block_start: np.ndarray       # (B, 3) each block's first vertex
    block_end: np.ndarray         # (B, 3) and last
    block_radius: np.ndarray      # (B,) how far its vertices stray from start..end

    @classmethod
    def through(cls, positions) -> "ProbePath":
        vertices = np.ascontiguousarray(positions, np.float64).reshape(-1, 3)
        if len(vertices) < 2:
            raise ValueError("a probe path needs at least 2 positions")
        segments = len(vertices) - 1
        starts, ends, radii = [], [], []
        for first in range(0, segments, BLOCK):
            points = vertices[first:min(first + BLOCK, segments) + 1]
            starts.append(points[0])
            ends.append(points[-1])
            radii.append(_stray(points, points[0], points[-1]))
        return cls(vertices, np.array(starts), np.array(ends), np.array(radii))

    @property
    def segments(self) -> int:
        return len(self.vertices) - 1

    def nearest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(segment (N,), t (N,)) of the path's point closest to each point."""
        from pyrad.probes import path_kernels
        return path_kernels.nearest(self.vertices, self.block_start, self.block_end,
                                    self.block_radius, BLOCK, _rows(points))

    def projection(self, origins: np.ndarray, directions: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
        """(segment, t) of the path's point closest to each line origin + s direction
        (unit directions)."""
        from pyrad.probes import path_kernels
        return path_kernels.projection(self.vertices, self.block_start, self.block_end,
                                       self.block_radius, BLOCK, _rows(origins),
                                       _rows(directions))

    def reprojection(self, origins, directions, radius: float, camera: np.ndarray):
        """projection() for probes captured as mirror-sphere pictures (see the module text)."""
        return self.projection(_rows(origins) - reprojection_shift(directions, radius, camera),
                               directions)

    def weights(self, segment: np.ndarray, t: np.ndarray):
        """(first probe, second probe, weight of the second) of each path point."""
        return segment, segment + 1, t


def reprojection_shift(directions: np.ndarray, radius: float, camera: np.ndarray) -> np.ndarray:
    """o(d) = a R / (2 cos(theta / 2)) for each direction (N,3)."""
    camera = np.asarray(camera, np.float64)
    cos_theta = _rows(directions) @ camera
    cos_half = np.sqrt(np.clip(0.5 * (1.0 + cos_theta), 0.0, 1.0))
    distance = radius / (2.0 * np.maximum(cos_half, 1.0 / (2.0 * MAX_SHIFT)))
    return distance[:, None] * camera[None, :]


def _stray(points: np.ndarray, start: np.ndarray, end: np.ndarray) -> float:
    """The largest distance of ``points`` from the segment start..end (a little more, for
    rounding)."""
    axis = end - start
    length2 = float(axis @ axis)
    t = np.clip((points - start) @ axis / length2, 0.0, 1.0) if length2 > 0 else \
        np.zeros(len(points))
    gap = np.linalg.norm(points - (start + t[:, None] * axis), axis=1).max()
    return float(gap) * (1.0 + 1e-9) + 1e-12 * (1.0 + float(np.abs(points).max()))


def _rows(array) -> np.ndarray:
    return np.ascontiguousarray(array, np.float64).reshape(-1, 3)
