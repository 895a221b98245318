"""Compiled (numba) kernel of the irradiance cache's node search (AmbientCache._visited_nodes).

The numpy version (AmbientCache._visited_nodes_numpy) builds a (queries, 64, 3) array of
candidate cells per tree depth, which at deep -ab levels (hundreds of thousands of queries per
round) was the largest stage of the lookup. This kernel visits the same candidates in the
same order (query, then offsets dx, dy, dz from -2 to 1) with the same arithmetic, so both
give identical (query, node key) lists; tests/test_ambient.py checks it.

Imported on first use; the kernel compiles on first call (cached on disk).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

JIT = dict(cache=True, nogil=True)


@njit(**JIT)
def _exists(sorted_keys, key):
    pos = np.searchsorted(sorted_keys, key)
    return pos < len(sorted_keys) and sorted_keys[pos] == key


@njit(**JIT)
def nodes_at_depth(point, origin, s, cells, depth, tree_keys):
    """(query index, node key) of the existing tree nodes at ``depth`` (cube size ``s``,
    ``cells`` per axis) whose cube widened by ``s`` on each side holds the query point."""
    n = point.shape[0]
    q_out = np.empty(n * 64, np.int64)
    k_out = np.empty(n * 64, np.int64)
    m = 0
    top = np.int64(depth) << 57
    for i in range(n):
        b0 = np.int64(math.floor((point[i, 0] - origin[0]) / s))
        b1 = np.int64(math.floor((point[i, 1] - origin[1]) / s))
        b2 = np.int64(math.floor((point[i, 2] - origin[2]) / s))
        for d0 in range(-2, 2):
            c0 = b0 + d0
            lo0 = origin[0] + c0 * s
            if c0 < 0 or c0 >= cells or point[i, 0] < lo0 - s or point[i, 0] > lo0 + 2.0 * s:
                continue
            for d1 in range(-2, 2):
                c1 = b1 + d1
                lo1 = origin[1] + c1 * s
                if (c1 < 0 or c1 >= cells or point[i, 1] < lo1 - s
                        or point[i, 1] > lo1 + 2.0 * s):
                    continue
                for d2 in range(-2, 2):
                    c2 = b2 + d2
                    lo2 = origin[2] + c2 * s
                    if (c2 < 0 or c2 >= cells or point[i, 2] < lo2 - s
                            or point[i, 2] > lo2 + 2.0 * s):
                        continue
                    key = top | (c0 << 38) | (c1 << 19) | c2
                    if _exists(tree_keys, key):
                        q_out[m] = i
                        k_out[m] = key
                        m += 1
    return q_out[:m].copy(), k_out[:m].copy()
