"""Compiled (numba) kernel of the ambient Hessian: Radiance 6's ambHessian over the sample grid.

pyrad.render.ambient.sampling_reference.hessian_and_gradient is the reference; this repeats its
arithmetic per hemisphere and triangle (comp_fftri, comp_hessian, comp_gradient, back_ambval)
without the (g, ns, ns, 3, 3) temporaries the array version builds, which made it one of the
largest stages of a cached ambient calculation. tests/test_ambient.py checks both agree.

Nothing compiles at import of the ambient package: this module is imported on first use and
its kernel compiles on first call (cached on disk).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# error_model "numpy": a degenerate edge gives inf/nan as in the array version, not an exception
JIT = dict(cache=True, nogil=True, error_model="numpy")


@njit(**JIT)
def _edge(r0x, r0y, r0z, r1x, r1y, r1z, nx, ny, nz, hess, grad):
    """comp_fftri + comp_hessian + comp_gradient of the edge r0 -> r1 (scalars, no
    temporaries): writes hess (3,3) and grad (3)."""
    ex, ey, ez = r1x - r0x, r1y - r0y, r1z - r0z
    cx = r0y * r1z - r0z * r1y                 # rcp = r0 x r1
    cy = r0z * r1x - r0x * r1z
    cz = r0x * r1y - r0y * r1x
    cp2 = cx * cx + cy * cy + cz * cz
    rdot_cp = 1.0 / cp2
    dot_e = ex * ex + ey * ey + ez * ez
    dot_er = ex * r0x + ey * r0y + ez * r0z
    dot_e1 = ex * r1x + ey * r1y + ez * r1z
    rdot_r = 1.0 / (r0x * r0x + r0y * r0y + r0z * r0z)
    rdot_r1 = 1.0 / (r1x * r1x + r1y * r1y + r1z * r1z)
    cosang = (r0x * r1x + r0y * r1y + r0z * r1z) * math.sqrt(rdot_r * rdot_r1)
    cosang = min(max(cosang, -1.0), 1.0)
    i1 = math.acos(cosang) * math.sqrt(rdot_cp)
    i2 = (dot_e1 * rdot_r1 - dot_er * rdot_r + dot_e * i1) * 0.5 * rdot_cp
    j2 = (0.5 * (rdot_r - rdot_r1) - dot_er * i2) / dot_e
    rx, ry, rz = i2 * r0x + j2 * ex, i2 * r0y + j2 * ey, i2 * r0z + j2 * ez    # ri2ej2
    # comp_hessian
    d1, d2, d3, d4 = rdot_r, rdot_r1, 1.0 / dot_e, dot_er
    i3 = (dot_e1 * d2 * d2 - d4 * d1 * d1 + 3.0 / d3 * i2) / (4.0 * cp2)
    j3 = 0.25 * d3 * (d1 * d1 - d2 * d2) - d4 * d3 * i3
    k3 = d3 * (i2 - i3 / d1 - 2.0 * d4 * j3)
    px = ny * ez - nz * ey                     # ncp = nrm x e
    py = nz * ex - nx * ez
    pz = nx * ey - ny * ex
    nd = nx * cx + ny * cy + nz * cz
    dd2 = -nd * i2
    dd1 = 2.0 * nd
    ncp = (px, py, pz)
    ri = (rx, ry, rz)
    r0 = (r0x, r0y, r0z)
    e = (ex, ey, ez)
    for p in range(3):
        for q in range(3):
            m1 = ncp[p] * ri[q] + ri[p] * ncp[q]
            m2 = 2.0 * r0[p] * r0[q]
            m3 = 2.0 * e[p] * e[q]
            m4 = r0[p] * e[q] + e[p] * r0[q]
            h = m1 + dd1 * (i3 * m2 + k3 * m3 + 2.0 * j3 * m4)
            if p == q:
                h = h + dd2
            hess[p, q] = h * (-1.0 / np.pi)
    # comp_gradient
    f1 = 2.0 * nd
    for p in range(3):
        grad[p] = (0.5 / np.pi) * (i1 * ncp[p] + f1 * ri[p])


@njit(**JIT)
def _farthest(single, recip, ia, ja, ib, jb, ic, jc):
    ra, rb, rc = recip[ia, ja], recip[ib, jb], recip[ic, jc]
    if ra <= rb:
        return single[ia, ja] if ra <= rc else single[ic, jc]
    return single[ib, jb] if rb <= rc else single[ic, jc]


@njit(**JIT)
def hessian_and_gradient(points, origin, onrm, single, recip):
    """Hessian (g,3,3) and displacement gradient (g,3) of g hemispheres; points (g,ns,ns,3),
    origin and onrm (g,3), single and recip (g,ns,ns) as the numpy reference takes them."""
    g, ns = points.shape[0], points.shape[1]
    hess = np.zeros((g, 3, 3))
    grad = np.zeros((g, 3))
    r = np.empty((ns, ns, 3))
    hh = np.empty((ns, ns - 1, 3, 3))       # (i,j) -> (i,j+1)
    gh = np.empty((ns, ns - 1, 3))
    hv = np.empty((ns - 1, ns, 3, 3))       # (i,j) -> (i+1,j)
    gv = np.empty((ns - 1, ns, 3))
    hd = np.empty((ns - 1, ns - 1, 3, 3))   # (i,j+1) -> (i+1,j)
    gd = np.empty((ns - 1, ns - 1, 3))
    for k in range(g):
        nx, ny, nz = onrm[k, 0], onrm[k, 1], onrm[k, 2]
        for i in range(ns):
            for j in range(ns):
                for c in range(3):
                    r[i, j, c] = points[k, i, j, c] - origin[k, c]
        for i in range(ns):
            for j in range(ns - 1):
                _edge(r[i, j, 0], r[i, j, 1], r[i, j, 2], r[i, j + 1, 0], r[i, j + 1, 1],
                      r[i, j + 1, 2], nx, ny, nz, hh[i, j], gh[i, j])
        for i in range(ns - 1):
            for j in range(ns):
                _edge(r[i, j, 0], r[i, j, 1], r[i, j, 2], r[i + 1, j, 0], r[i + 1, j, 1],
                      r[i + 1, j, 2], nx, ny, nz, hv[i, j], gv[i, j])
        for i in range(ns - 1):
            for j in range(ns - 1):
                _edge(r[i, j + 1, 0], r[i, j + 1, 1], r[i, j + 1, 2], r[i + 1, j, 0],
                      r[i + 1, j, 1], r[i + 1, j, 2], nx, ny, nz, hd[i, j], gd[i, j])
        sk = single[k]
        rk = recip[k]
        for i in range(ns - 1):
            for j in range(ns - 1):
                # triangle A: (i,j) (i,j+1) (i+1,j);  triangle B: (i+1,j+1) (i+1,j) (i,j+1)
                ba = _farthest(sk, rk, i, j, i, j + 1, i + 1, j)
                bb = _farthest(sk, rk, i + 1, j + 1, i + 1, j, i, j + 1)
                for p in range(3):
                    for q in range(3):
                        ta = hh[i, j, p, q] + hd[i, j, p, q] - hv[i, j, p, q]
                        tb = -hh[i + 1, j, p, q] - hd[i, j, p, q] + hv[i, j + 1, p, q]
                        hess[k, p, q] += ba * ta + bb * tb
                    ta = gh[i, j, p] + gd[i, j, p] - gv[i, j, p]
                    tb = -gh[i + 1, j, p] - gd[i, j, p] + gv[i, j + 1, p]
                    grad[k, p] += ba * ta + bb * tb
    return hess, grad
