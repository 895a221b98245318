"""Voronoi down-sampling of light probes (Khoury 2009, section 3.2.2): a fixed set of sample
directions splits the sphere into regions, each pixel belonging to the sample direction
nearest its own; a region's value is the mean radiance of its pixels weighted by their solid
angle, and the region keeps its solid angle. So sum over regions of radiance x solid angle is
the probe's total (the integral of L over the sphere) exactly, and the irradiance on a
normal n is approximated by sum_s L_s W_s max(n . d_s, 0).

The sample directions are the vertices of an icosahedron subdivided ``level`` times (12, 42,
162, 642, ... directions: near-uniform regions, the thesis' better choice), the same for every
probe of a sequence, as the thesis requires.
"""

from __future__ import annotations

import functools

import numpy as np

from pyrad.probes.angular_pixels import PixelGrid

CHUNK = 1 << 16          # pixels compared with every sample direction at once


@functools.lru_cache(maxsize=8)
def icosphere(level: int) -> np.ndarray:
    """Unit vertices (10 4^level + 2, 3) of an icosahedron subdivided ``level`` times."""
    g = (1 + 5 ** 0.5) / 2
    vertices = [(-1, g, 0), (1, g, 0), (-1, -g, 0), (1, -g, 0), (0, -1, g), (0, 1, g),
                (0, -1, -g), (0, 1, -g), (g, 0, -1), (g, 0, 1), (-g, 0, -1), (-g, 0, 1)]
    faces = np.array([(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9),
                      (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2),
                      (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10),
                      (8, 6, 7), (9, 8, 1)])
    points = _unit(np.array(vertices, np.float64))
    for _ in range(level):
        points, faces = _subdivide(points, faces)
    points.setflags(write=False)
    return points


def _subdivide(points: np.ndarray, faces: np.ndarray):
    """Each triangle into four; the midpoints of shared edges made once (np.unique)."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges.sort(axis=1)
    unique, inverse = np.unique(edges, axis=0, return_inverse=True)
    middle = _unit(points[unique[:, 0]] + points[unique[:, 1]])
    mid = len(points) + inverse.reshape(3, -1)           # (3, F): edges 01, 12, 20
    a, b, c = faces.T
    new_faces = np.concatenate([np.stack([a, mid[0], mid[2]], 1), np.stack([b, mid[1], mid[0]], 1),
                                np.stack([c, mid[2], mid[1]], 1),
                                np.stack([mid[0], mid[1], mid[2]], 1)])
    return np.concatenate([points, middle]), new_faces


def regions(grid: PixelGrid, samples: np.ndarray) -> np.ndarray:
    """The index of the nearest sample direction for each used pixel of ``grid`` (M,)."""
    directions = grid.flat_directions()
    out = np.empty(len(directions), np.intp)
    for first in range(0, len(directions), CHUNK):        # bounded memory: CHUNK x S
        part = directions[first:first + CHUNK]
        out[first:first + CHUNK] = np.argmax(part @ samples.T, axis=1)
    return out


def region_solid_angles(grid: PixelGrid, samples: np.ndarray, region: np.ndarray) -> np.ndarray:
    return np.bincount(region, weights=grid.flat_solid_angle(), minlength=len(samples))


def downsample_stack(pixels: np.ndarray, grid: PixelGrid, samples: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(radiance (N, S, 3), solid angle (S,)) of the regions of ``samples`` (S, 3) in each
    probe of a stack (N, rows, cols, 3); an empty region (a small probe, many samples) has
    radiance 0 and solid angle 0."""
    region = regions(grid, samples)
    solid = grid.flat_solid_angle()
    area = region_solid_angles(grid, samples, region)
    safe = np.where(area > 0, area, 1.0)
    out = np.empty((len(pixels), len(samples), 3))
    for k, probe in enumerate(pixels):
        values = grid.flat_pixels(probe) * solid[:, None]
        for c in range(3):
            out[k, :, c] = np.bincount(region, weights=values[:, c], minlength=len(samples))
        out[k] /= safe[:, None]
    return out, area


def irradiance(radiance: np.ndarray, solid_angle: np.ndarray, samples: np.ndarray,
               normals: np.ndarray) -> np.ndarray:
    """sum_s L_s W_s max(n . d_s, 0): irradiance (N, 3) at unit normals (N, 3) from regions'
    radiance (S, 3), or one set per normal (N, S, 3)."""
    cosine = np.maximum(np.asarray(normals, np.float64) @ samples.T, 0.0) * solid_angle  # (N,S)
    radiance = np.asarray(radiance, np.float64)
    if radiance.ndim == 2:
        return cosine @ radiance
    return np.einsum("ns,nsc->nc", cosine, radiance)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)
