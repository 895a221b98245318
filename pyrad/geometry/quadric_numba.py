"""Compiled (numba) twins of the quadric intersections and of the quadric BVH traversal.

The numpy code in sphere.py, cone.py, ring.py and quadric_bvh.py is the reference; every
function here repeats its arithmetic operation for operation, in the same order (dot products
as (x + y) + z, like quadratic.dot3), so the compiled path gives bit-identical distances and
normals (tests/test_quadrics.py checks it).  What differs is only the traversal: one ray at a
time, depth first, nearer child first, stopping a box as soon as it lies beyond the best hit
so far, without the numpy version's temporary arrays; and the GIL is released (nogil), so the
Tracer's worker threads run these kernels in parallel.

Tie rule (both backends): when primitives give exactly the same t (coincident surfaces), the
one listed first wins (spheres before cones before rings, then by row), whatever the visiting
order.

Importing this module imports numba but compiles nothing: each kernel compiles on its first
call (cache=True stores the machine code under __pycache__, so that happens once per machine).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from pyrad.geometry.quadratic import FTINY

# error_model="numpy": float division by zero gives inf/nan as in numpy, never an exception.
JIT = dict(cache=True, nogil=True, error_model="numpy")
STACK_SIZE = 128   # depth-first stack: the tree's depth is at most 48 SAH levels + log2(count)
SPHERE_FAMILY, CONE_FAMILY, RING_FAMILY = 0, 1, 2


# The kernels see the primitives as one float64 table in the tree's leaf order (leaf_data,
# built by QuadricIndex.kernel_arguments): a leaf's primitives are adjacent in memory and each
# test reads one row.  Columns:
#   sphere: cx cy cz r          cone: p0 (3) axis (3) length r0 r1          ring: c (3) n (3) r0 r1
LEAF_COLUMNS = 9


# ---- scalar intersections (mirrors of the numpy tables' intersect) -------------------------
@njit(**JIT)
def _roots(a, h, c, disc):
    """half_quadratic_roots for one equation: (near, far, real)."""
    sq = math.sqrt(0.0 if disc < 0.0 else disc)   # NaN stays NaN, as np.maximum keeps it
    q = -(h + math.copysign(sq, h))
    r0 = q / a
    r1 = c / q
    if abs(a) <= 1e-14 * (abs(h) + abs(c)):       # linear: parallel to the axis or side line
        r0 = -c / (2.0 * h)
        r1 = r0
        real = math.isfinite(r0)
    else:
        real = disc >= 0.0
    real = real and math.isfinite(r0) and math.isfinite(r1)
    if r1 < r0:
        r0, r1 = r1, r0
    return r0, r1, real


@njit(**JIT)
def sphere_t(data, j, o0, o1, o2, d0, d1, d2, tmin, tmax):
    """Spheres.intersect: nearest t in (tmin, tmax], inf on a miss."""
    oc0, oc1, oc2 = o0 - data[j, 0], o1 - data[j, 1], o2 - data[j, 2]
    r = data[j, 3]
    a = d0 * d0 + d1 * d1 + d2 * d2
    h = d0 * oc0 + d1 * oc1 + d2 * oc2
    c = oc0 * oc0 + oc1 * oc1 + oc2 * oc2 - r * r
    s = h / a
    q0, q1, q2 = oc0 - s * d0, oc1 - s * d1, oc2 - s * d2
    qlen = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
    disc = a * (r - qlen) * (r + qlen)
    near, far, real = _roots(a, h, c, disc)
    if real and near > tmin and near <= tmax:
        return near
    if real and far > tmin and far <= tmax:
        return far
    return np.inf


@njit(**JIT)
def cone_t(data, j, o0, o1, o2, d0, d1, d2, tmin, tmax):
    """Cones.intersect (the side between the end planes)."""
    a0, a1, a2 = data[j, 3], data[j, 4], data[j, 5]
    length, r0 = data[j, 6], data[j, 7]
    slope = (data[j, 8] - r0) / length
    w0, w1, w2 = o0 - data[j, 0], o1 - data[j, 1], o2 - data[j, 2]
    wz = w0 * a0 + w1 * a1 + w2 * a2
    dz = d0 * a0 + d1 * a1 + d2 * a2
    wr0, wr1, wr2 = w0 - wz * a0, w1 - wz * a1, w2 - wz * a2
    dr0, dr1, dr2 = d0 - dz * a0, d1 - dz * a1, d2 - dz * a2
    big_a = r0 + slope * wz
    big_b = slope * dz
    qa = dr0 * dr0 + dr1 * dr1 + dr2 * dr2 - big_b * big_b
    qh = wr0 * dr0 + wr1 * dr1 + wr2 * dr2 - big_a * big_b
    qc = wr0 * wr0 + wr1 * wr1 + wr2 * wr2 - big_a * big_a
    near, far, real = _roots(qa, qh, qc, qh * qh - qa * qc)
    if not real:
        return np.inf
    z = wz + near * dz
    if near > tmin and near <= tmax and z >= 0 and z <= length:
        return near
    z = wz + far * dz
    if far > tmin and far <= tmax and z >= 0 and z <= length:
        return far
    return np.inf


@njit(**JIT)
def ring_t(data, j, o0, o1, o2, d0, d1, d2, tmin, tmax):
    """Rings.intersect (crossing of the plane inside the annulus)."""
    n0, n1, n2 = data[j, 3], data[j, 4], data[j, 5]
    dn = d0 * n0 + d1 * n1 + d2 * n2
    c0, c1, c2 = data[j, 0], data[j, 1], data[j, 2]
    t = ((c0 - o0) * n0 + (c1 - o1) * n1 + (c2 - o2) * n2) / dn
    f0, f1, f2 = o0 + t * d0 - c0, o1 + t * d1 - c1, o2 + t * d2 - c2
    rr = f0 * f0 + f1 * f1 + f2 * f2
    r0, r1 = data[j, 6], data[j, 7]
    if abs(dn) > FTINY and t > tmin and t <= tmax and rr >= r0 * r0 and rr <= r1 * r1:
        return t
    return np.inf


# ---- scalar normals (mirrors of the tables' normals) ---------------------------------------
@njit(**JIT)
def quadric_normal(family, row, inward, p0, p1, p2, out):
    """Unit normal at point p of the leaf_data row of that family, written into out[0:3]."""
    if family == RING_FAMILY:
        out[0], out[1], out[2] = row[3], row[4], row[5]
        return
    if family == SPHERE_FAMILY:
        r = row[3]
        n0, n1, n2 = (p0 - row[0]) / r, (p1 - row[1]) / r, (p2 - row[2]) / r
    else:
        a0, a1, a2 = row[3], row[4], row[5]
        slope = (row[8] - row[7]) / row[6]
        w0, w1, w2 = p0 - row[0], p1 - row[1], p2 - row[2]
        wz = w0 * a0 + w1 * a1 + w2 * a2
        x0, x1, x2 = w0 - wz * a0, w1 - wz * a1, w2 - wz * a2
        rlen = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
        if rlen > 0:
            x0, x1, x2 = x0 / rlen, x1 / rlen, x2 / rlen
        else:   # a cone's apex: the normal points back along the axis
            x0, x1, x2 = 0.0, 0.0, 0.0
        n0, n1, n2 = x0 - slope * a0, x1 - slope * a1, x2 - slope * a2
    size = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    n0, n1, n2 = n0 / size, n1 / size, n2 / size
    if inward:
        n0, n1, n2 = -n0, -n1, -n2
    out[0], out[1], out[2] = n0, n1, n2


# ---- traversal ----------------------------------------------------------------------------
@njit(inline="always", **JIT)
def _box_entry(box, node, o0, o1, o2, i0, i1, i2, n0, n1, n2, tmin, limit):
    """Entry t of the ray into box (lo xyz, hi xyz), or inf when it misses the box or the box
    lies outside (tmin, limit].  n0, n1, n2: the columns of the planes the ray meets first on
    each axis (``near_columns``), so no slab needs its two distances sorted (choosing by the
    direction's sign: 6% less time per ray on the IBL scene's hemisphere rays).  A NaN slab
    (origin in the plane of a face, direction parallel to it) constrains nothing, which keeps
    the test conservative.  No rounding slack is needed: the boxes are padded by BOX_PAD
    (1e-5 of the coordinates) around their primitives, so a hit, or a tie with the best hit
    so far, always lies well inside (dropping the 1e-9 slack made the traversal 8% faster)."""
    t_enter = (box[node, n0] - o0) * i0
    t_exit = (box[node, 3 - n0] - o0) * i0
    if not t_enter > -np.inf:     # comparisons with NaN are false: a NaN slab is skipped
        t_enter = -np.inf
    if not t_exit < np.inf:
        t_exit = np.inf
    ta, tb = (box[node, n1] - o1) * i1, (box[node, 5 - n1] - o1) * i1
    if ta > t_enter:
        t_enter = ta
    if tb < t_exit:
        t_exit = tb
    ta, tb = (box[node, n2] - o2) * i2, (box[node, 7 - n2] - o2) * i2
    if ta > t_enter:
        t_enter = ta
    if tb < t_exit:
        t_exit = tb
    if t_enter <= t_exit and t_exit > tmin and t_enter <= limit:
        return t_enter
    return np.inf


@njit(inline="always", **JIT)
def near_columns(i0, i1, i2):
    """The box columns (lo 0-2, hi 3-5) of the faces a ray with inverse direction i meets
    first: lo where it travels up the axis, hi where it travels down (1/-0 is -inf)."""
    return 3 if i0 < 0 else 0, 4 if i1 < 0 else 1, 5 if i2 < 0 else 2


@njit(**JIT)
def traverse_rays(tree, origins, dirs, tmin, limit, any_hit, out_t, out_j):
    """For each ray i, (t, j) of the nearest quadric hit with t in (tmin[i], limit[i]] (with
    any_hit: the first hit found) into out_t[i], out_j[i], j its position in leaf order;
    (inf, -1) for none.  A ray whose limit is not above its tmin is not traced.

    One function with the loop over the rays inside: the same traversal written as a
    per-ray function inlined into its callers took half as long again (0.25 against 0.17 us
    a ray, on the IBL scene's hemisphere rays)."""
    box, left, right, first, count, data, family, row = tree[:8]
    stack = np.empty(STACK_SIZE, np.int64)
    stack_t = np.empty(STACK_SIZE, np.float64)
    for i in range(origins.shape[0]):
        out_t[i], out_j[i] = np.inf, -1
        lim, t_min = limit[i], tmin[i]
        if box.shape[0] == 0 or not lim > t_min:
            continue
        o0, o1, o2 = origins[i, 0], origins[i, 1], origins[i, 2]
        d0, d1, d2 = dirs[i, 0], dirs[i, 1], dirs[i, 2]
        i0, i1, i2 = 1.0 / d0, 1.0 / d1, 1.0 / d2
        n0, n1, n2 = near_columns(i0, i1, i2)
        entry = _box_entry(box, 0, o0, o1, o2, i0, i1, i2, n0, n1, n2, t_min, lim)
        if entry == np.inf:
            continue
        best_t, best = np.inf, -1
        stack[0], stack_t[0], top = 0, entry, 1
        while top > 0:
            top -= 1
            node = stack[top]
            if stack_t[top] > lim:
                continue                 # a nearer hit was found since this box was pushed
            if count[node] > 0:
                for j in range(first[node], first[node] + count[node]):
                    kind = family[j]
                    if kind == SPHERE_FAMILY:
                        t = sphere_t(data, j, o0, o1, o2, d0, d1, d2, t_min, lim)
                    elif kind == CONE_FAMILY:
                        t = cone_t(data, j, o0, o1, o2, d0, d1, d2, t_min, lim)
                    else:
                        t = ring_t(data, j, o0, o1, o2, d0, d1, d2, t_min, lim)
                    if t < best_t or (best >= 0 and t == best_t and (
                            kind < family[best] or (kind == family[best] and row[j] < row[best]))):
                        best_t, best, lim = t, j, t
                        if any_hit:
                            top = 0              # the first hit will do: stop this ray
                            break
                continue
            a, b = left[node], right[node]
            ta = _box_entry(box, a, o0, o1, o2, i0, i1, i2, n0, n1, n2, t_min, lim)
            tb = _box_entry(box, b, o0, o1, o2, i0, i1, i2, n0, n1, n2, t_min, lim)
            if tb < ta:                  # visit the nearer child first: push it last
                a, b, ta, tb = b, a, tb, ta
            if tb != np.inf:
                stack[top], stack_t[top] = b, tb
                top += 1
            if ta != np.inf:
                stack[top], stack_t[top] = a, ta
                top += 1
        out_t[i], out_j[i] = best_t, best


@njit(**JIT)
def nearest_quadrics(tree, origins, dirs, tmin, limit, any_hit, out_t, out_family, out_row):
    """QuadricIndex.nearest for a batch (results into out_*); tree is kernel_arguments()."""
    family, row = tree[6], tree[7]
    j_of = np.empty(origins.shape[0], np.int64)
    traverse_rays(tree, origins, dirs, tmin, limit, any_hit, out_t, j_of)
    for i in range(origins.shape[0]):
        j = j_of[i]
        if j >= 0:
            out_family[i], out_row[i] = family[j], row[j]
