"""The numpy reference of the compiled ambient Hessian (sampling_kernels.hessian_and_gradient).

Radiance 6's ambHessian over whole arrays: every edge of the sample grid of every hemisphere
at once, with (g, ns, ns, 3, 3) temporaries. The kernel repeats this arithmetic per hemisphere
and triangle; tests/test_ambient.py checks that both agree. Nothing in a render imports this
module.
"""

from __future__ import annotations

import numpy as np


def _dot(a, b):
    return np.einsum("...i,...i->...", a, b)


def hessian_and_gradient(points, origin, onrm, single, recip):
    """ambHessian's sums over the triangles of the sample grid: Hessian (g,3,3) and
    displacement gradient (g,3). points (g,ns,ns,3); single (g,ns,ns) the one-channel values."""
    r = points - origin[:, None, None, :]
    nrm = onrm[:, None, None, :]
    horiz = _edge_terms(r[:, :, :-1], r[:, :, 1:])       # (i,j)->(i,j+1)
    vert = _edge_terms(r[:, :-1, :], r[:, 1:, :])        # (i,j)->(i+1,j)
    diag = _edge_terms(r[:, :-1, 1:], r[:, 1:, :-1])     # (i,j+1)->(i+1,j)
    hh, hv, hd = (_edge_hessian(t, nrm) for t in (horiz, vert, diag))
    gh, gv, gd = (_edge_gradient(t, nrm) for t in (horiz, vert, diag))
    g_idx = np.arange(len(points))[:, None, None]
    ns = points.shape[1]
    i = np.arange(ns - 1)[None, :, None]
    j = np.arange(ns - 1)[None, None, :]
    # triangle A: (i,j) (i,j+1) (i+1,j);  triangle B: (i+1,j+1) (i+1,j) (i,j+1)
    back_a = _farthest(single, recip, (g_idx, i, j), (g_idx, i, j + 1), (g_idx, i + 1, j))
    back_b = _farthest(single, recip, (g_idx, i + 1, j + 1), (g_idx, i + 1, j),
                       (g_idx, i, j + 1))
    tri_a_h = hh[:, :-1, :] + hd - hv[:, :, :-1]
    tri_b_h = -hh[:, 1:, :] - hd + hv[:, :, 1:]
    tri_a_g = gh[:, :-1, :] + gd - gv[:, :, :-1]
    tri_b_g = -gh[:, 1:, :] - gd + gv[:, :, 1:]
    hess = (np.einsum("gij,gijab->gab", back_a, tri_a_h)
            + np.einsum("gij,gijab->gab", back_b, tri_b_h))
    grad = (np.einsum("gij,gija->ga", back_a, tri_a_g)
            + np.einsum("gij,gija->ga", back_b, tri_b_g))
    return hess, grad


def _edge_terms(r0, r1):
    """Radiance's comp_fftri over arrays of edges: r0, r1 (...,3) from the sample origin."""
    e = r1 - r0
    rcp = np.cross(r0, r1)
    rdot_cp = 1.0 / _dot(rcp, rcp)
    dot_e = _dot(e, e)
    dot_er = _dot(e, r0)
    rdot_r = 1.0 / _dot(r0, r0)
    rdot_r1 = 1.0 / _dot(r1, r1)
    cosang = np.clip(_dot(r0, r1) * np.sqrt(rdot_r * rdot_r1), -1.0, 1.0)
    i1 = np.arccos(cosang) * np.sqrt(rdot_cp)
    i2 = (_dot(e, r1) * rdot_r1 - dot_er * rdot_r + dot_e * i1) * 0.5 * rdot_cp
    j2 = (0.5 * (rdot_r - rdot_r1) - dot_er * i2) / dot_e
    ri2ej2 = i2[..., None] * r0 + j2[..., None] * e
    return dict(r0=r0, r1=r1, e=e, rcp=rcp, i1=i1, i2=i2, ri2ej2=ri2ej2)


def _compose(va, vb):
    """Radiance's compose_matrix: va vb^T + vb va^T (...,3,3)."""
    return va[..., :, None] * vb[..., None, :] + vb[..., :, None] * va[..., None, :]


def _edge_hessian(t, nrm):
    """Radiance's comp_hessian (...,3,3); nrm broadcastable (...,3)."""
    d1 = 1.0 / _dot(t["r0"], t["r0"])
    d2 = 1.0 / _dot(t["r1"], t["r1"])
    d3 = 1.0 / _dot(t["e"], t["e"])
    d4 = _dot(t["e"], t["r0"])
    i3 = (_dot(t["e"], t["r1"]) * d2 * d2 - d4 * d1 * d1 + 3.0 / d3 * t["i2"]) / \
        (4.0 * _dot(t["rcp"], t["rcp"]))
    j3 = 0.25 * d3 * (d1 * d1 - d2 * d2) - d4 * d3 * i3
    k3 = d3 * (t["i2"] - i3 / d1 - 2.0 * d4 * j3)
    ncp = np.cross(nrm, t["e"])
    m1 = _compose(ncp, t["ri2ej2"])
    m2 = _compose(t["r0"], t["r0"])
    m3 = _compose(t["e"], t["e"])
    m4 = _compose(t["r0"], t["e"])
    nd = _dot(nrm, t["rcp"])
    dd2 = -nd * t["i2"]
    dd1 = 2.0 * nd
    x = lambda a: a[..., None, None]          # noqa: E731
    hess = m1 + x(dd1) * (x(i3) * m2 + x(k3) * m3 + 2.0 * x(j3) * m4)
    hess = hess + x(dd2) * np.eye(3)
    return hess * (-1.0 / np.pi)


def _edge_gradient(t, nrm):
    """Radiance's comp_gradient (...,3)."""
    f1 = 2.0 * _dot(nrm, t["rcp"])
    ncp = np.cross(nrm, t["e"])
    return (0.5 / np.pi) * (t["i1"][..., None] * ncp + f1[..., None] * t["ri2ej2"])


def _farthest(vals, recip, a, b, c):
    """back_ambval: the value of the farthest (smallest reciprocal distance) of 3 samples."""
    ra, rb, rc = recip[a], recip[b], recip[c]
    va, vb, vc = vals[a], vals[b], vals[c]
    return np.where(ra <= rb, np.where(ra <= rc, va, vc), np.where(rb <= rc, vb, vc))
