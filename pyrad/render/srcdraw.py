"""Small light sources painted into rpict's picture: Radiance's drawsources (src/rt/srcdraw.c).

Pixel samples can miss a source smaller than their spacing, so rpict draws such sources into
the picture after sampling. Before rendering (Radiance's init_drawsources) every source but an
illum gets an image polygon: the four corners sloc +- U +- V of a flat or distant source, or
the hexagonal outline of the cube sloc +- U +- V +- W of any other (sphere, cylinder), projected
with the view (``view_location``: Radiance's viewloc for every view type) and made convex.
A source is left out when a corner does not project inside the picture (in front of the view,
behind it or outside the frame), when a flat source faces away from the view point, when a
distant source is 0.05 radians in radius or more or the view is parallel, and when the
polygon's least width is more than -ps pixels (the sampling will not miss it).

Then, for every band of scanlines rpict finishes (Radiance's drawsources), the polygon is
clipped to the band and to each pixel of its bounding box. From the centre (vertex average) of
each piece a SHADOW ray aimed at the source is traced through the view (occluders block it,
glass and other transmitters pass it, a different source gives nothing). Where it brings light
(largest channel above 1e-6) the piece's share w of the pixel's area sets the pixel:
  pixel = w * source + (1 - w) * pixel,
except when the pixel already has the source's colour within 7% per channel (Radiance's
bigdiff): then pixel = w * pixel. With a -z distance file a source nearer than 0.99 times the
pixel's distance always blends and sets the distance.

Radiance calls drawsources once per bar of scanlines between two sampled ones (ystep rows from
the bottom sampled line up, the picture's first computed scanline is never drawn). pyrad
clips to those same bars, but draws each block of finished rows after the sampler is done with
it. With -ps 1 that is the same; with -ps > 1 Radiance's sampler later reads a drawn pixel of a
sampled scanline as the top end of the bar below, which can change which pixels of that bar are
traced or interpolated; pyrad's sampler sees the undrawn values. Sources seen in mirrors
(Radiance's virtual sources) are drawn by Radiance too; pyrad has no virtual sources yet, so
only sources seen directly (or through transmitting surfaces) are drawn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pyrad.render.rays import SHADOW, RayBatch
from pyrad.render.source_shapes import DISTANT, FLAT
from pyrad.render.view import PreparedView

FTINY = 1e-6
FHUGE = 1e10                 # Radiance's distance of rays that hit nothing
MATCH_LIMIT = 0.07           # a pixel "already shows the source" within this (bigdiff)
MAX_DISTANT_RADIUS = 0.05    # distant sources at least this big are never missed


# ---------------------------------------------------------------------------------------------
# the view's forward projection (Radiance's viewloc)
def view_location(pv: PreparedView, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Image positions (N,3) of world points (N,3) and whether each is usable (Radiance's
    VL_GOOD: a valid position, in front of the fore plane, inside the picture (strictly),
    before the aft plane). ip[:, 0:2] are picture fractions (x right, y up), ip[:, 2] the
    distance beyond the fore plane."""
    v = pv.view
    disp = np.asarray(points, np.float64).reshape(-1, 3) - pv.vp
    n = len(disp)
    ip = np.zeros((n, 3))
    valid = np.ones(n, bool)
    beyond = np.zeros(n, bool)
    aft = v.vaft > FTINY
    kind = pv.type
    if kind in ("l", "v", "h"):
        if kind == "l":
            ip[:, 2] = disp @ pv.vdir - v.vfore
            beyond = aft & (ip[:, 2] >= v.vaft - v.vfore)
            planar = disp
        elif kind == "v":
            ip[:, 2], planar, valid, beyond = _perspective_depth(pv, disp)
        else:
            length = np.linalg.norm(disp, axis=1)
            planar = disp / np.where(length > 0, length, 1.0)[:, None]
            valid = length > 0
            ip[:, 2] = np.where(planar @ pv.vdir < 0.0, -length, length) - v.vfore
            beyond = aft & (ip[:, 2] >= v.vaft - v.vfore)
        ip[:, 0] = planar @ pv.hvec / pv.hn2 + 0.5 - v.hoff
        ip[:, 1] = planar @ pv.vvec / pv.vn2 + 0.5 - v.voff
    elif kind == "c":
        across = disp @ pv.hvec
        ahead = disp @ pv.vdir
        ip[:, 0] = math.degrees(1.0) * np.arctan2(across, ahead) / v.horiz + 0.5 - v.hoff
        radial2 = across * across + ahead * ahead
        valid = radial2 > FTINY * FTINY
        beyond = aft & (radial2 >= v.vaft * v.vaft)
        inv = 1.0 / np.sqrt(np.where(valid, radial2, 1.0))
        ip[:, 1] = disp @ pv.vvec * inv / pv.vn2 + 0.5 - v.voff
        ip[:, 2] = np.linalg.norm(disp, axis=1) * (1.0 - v.vfore * inv)
    elif kind in ("a", "s"):
        length = np.linalg.norm(disp, axis=1)
        valid = length > 0
        unit = disp / np.where(valid, length, 1.0)[:, None]
        ip[:, 0] = 0.5 - v.hoff
        ip[:, 1] = 0.5 - v.voff
        ip[:, 2] = length - v.vfore
        cosine = unit @ pv.vdir
        ahead = cosine >= 1.0 - FTINY
        behind = cosine <= -(1.0 - FTINY)
        side = ~ahead & ~behind
        with np.errstate(divide="ignore", invalid="ignore"):
            if kind == "a":
                ip[behind, 0] += 180.0 / v.horiz
                scale = np.where(side, np.degrees(np.arccos(np.clip(cosine, -1, 1)))
                                 / np.sqrt(np.maximum(1.0 - cosine * cosine, 0.0)), 0.0)
                ip[:, 0] += np.where(side, unit @ pv.hvec * scale / v.horiz, 0.0)
                ip[:, 1] += np.where(side, unit @ pv.vvec * scale / v.vert, 0.0)
            else:
                valid &= ~behind
                denominator = np.where(side, 1.0 + cosine, 1.0)
                ip[:, 0] += np.where(side, unit @ pv.hvec / (denominator * math.sqrt(pv.hn2)),
                                     0.0)
                ip[:, 1] += np.where(side, unit @ pv.vvec / (denominator * math.sqrt(pv.vn2)),
                                     0.0)
        beyond = aft & (ip[:, 2] >= v.vaft - v.vfore)
    else:
        valid[:] = False
    behind_fore = ip[:, 2] <= 0.0
    outside = ((ip[:, 0] <= 0.0) | (ip[:, 0] >= 1.0) | (ip[:, 1] <= 0.0) | (ip[:, 1] >= 1.0))
    return ip, valid & ~behind_fore & ~outside & ~beyond


def _perspective_depth(pv: PreparedView, disp: np.ndarray):
    """viewloc's perspective case: (depth, displacement scaled to the image plane, valid,
    beyond the aft plane). Points behind the eye fold through it with a negative depth."""
    v = pv.view
    ahead = disp @ pv.vdir
    beyond = (v.vaft > FTINY) & (ahead >= v.vaft)
    depth = np.linalg.norm(disp, axis=1)
    back = ahead < -FTINY
    valid = back | (ahead > FTINY)
    depth = np.where(back, -depth, depth)
    along = np.where(back, -ahead, ahead)
    inv = 1.0 / np.where(valid, along, 1.0)
    planar = disp * inv[:, None]
    signed_inv = np.where(depth < 0.0, -inv, inv)
    return depth * (1.0 - v.vfore * signed_inv), planar, valid, beyond


# ---------------------------------------------------------------------------------------------
# polygons in the picture plane, many at once: (P, M, 2) vertices, the first count[p] valid
def clip_half_plane(verts: np.ndarray, count: np.ndarray, axis: int, value: np.ndarray,
                    keep_above: bool) -> tuple[np.ndarray, np.ndarray]:
    """Clip each polygon to one side of the line coordinate[axis] = value[p] (Sutherland-
    Hodgman, as Radiance's hp_clip_poly: keep_above keeps coordinate >= value, otherwise
    coordinate < value). Returns the new vertices and counts."""
    p, m = verts.shape[:2]
    value = np.broadcast_to(np.asarray(value, np.float64), (p,))
    if m == 0:
        return verts, count
    j = np.arange(m)
    prev = np.where(j[None, :] == 0, count[:, None] - 1, j[None, :] - 1)
    prev = np.maximum(prev, 0)
    cur = verts
    before = np.take_along_axis(verts, prev[:, :, None], axis=1)
    live = j[None, :] < count[:, None]
    if keep_above:
        in_cur = cur[:, :, axis] >= value[:, None]
        in_before = before[:, :, axis] >= value[:, None]
    else:
        in_cur = cur[:, :, axis] < value[:, None]
        in_before = before[:, :, axis] < value[:, None]
    other = 1 - axis
    span = cur[:, :, axis] - before[:, :, axis]
    with np.errstate(divide="ignore", invalid="ignore"):
        fraction = (value[:, None] - before[:, :, axis]) / np.where(span != 0, span, 1.0)
    crossing = np.empty_like(cur)
    crossing[:, :, axis] = value[:, None]
    crossing[:, :, other] = before[:, :, other] + fraction * (cur[:, :, other] -
                                                               before[:, :, other])
    # per edge (before -> cur): the crossing point first, then the vertex itself
    candidates = np.stack([crossing, cur], axis=2).reshape(p, 2 * m, 2)
    wanted = np.stack([live & (in_cur != in_before), live & in_cur], axis=2).reshape(p, 2 * m)
    order = np.argsort(~wanted, axis=1, kind="stable")
    packed = np.take_along_axis(candidates, order[:, :, None], axis=1)
    new_count = wanted.sum(axis=1)
    width = max(int(new_count.max()) if p else 0, 1)
    return packed[:, :width], new_count


def clip_box(verts, count, x0, x1, y0, y1):
    """Radiance's box_clip_poly: bottom (keep y >= y0), top (y < y1), left, right."""
    verts, count = clip_half_plane(verts, count, 1, y0, True)
    verts, count = clip_half_plane(verts, count, 1, y1, False)
    verts, count = clip_half_plane(verts, count, 0, x0, True)
    return clip_half_plane(verts, count, 0, x1, False)


def _padded(verts: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Vertices with every unused slot holding the polygon's last vertex (adds nothing to a
    fan of triangles)."""
    m = verts.shape[1]
    last = np.maximum(count - 1, 0)
    index = np.minimum(np.arange(m)[None, :], last[:, None])
    return np.take_along_axis(verts, index[:, :, None], axis=1)


def polygon_area(verts: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Area of each polygon from the fan around its first vertex (Radiance's poly_area)."""
    if verts.shape[1] < 3:
        return np.zeros(len(verts))
    filled = _padded(verts, count)
    rel = filled - filled[:, :1]
    cross = rel[:, 1:-1, 0] * rel[:, 2:, 1] - rel[:, 1:-1, 1] * rel[:, 2:, 0]
    return 0.5 * np.abs(cross.sum(axis=1))


def vertex_centre(verts: np.ndarray, count: np.ndarray) -> np.ndarray:
    """The average of each polygon's vertices (Radiance's convex_center)."""
    live = np.arange(verts.shape[1])[None, :] < count[:, None]
    total = (verts * live[:, :, None]).sum(axis=1)
    return total / np.maximum(count, 1)[:, None]


def convex_outline(points: np.ndarray) -> np.ndarray:
    """Drop vertices whose removal does not shrink the polygon (Radiance's convex_hull):
    visits the vertices in order, re-checking the same position after a removal."""
    poly = [np.asarray(p, np.float64) for p in points]
    area = _area_of(poly)
    i = 0
    while i < len(poly):
        without = poly[:i] + poly[i + 1:]
        smaller = _area_of(without)
        if smaller >= area:
            poly, area = without, smaller
        else:
            i += 1
    return np.array(poly).reshape(-1, 2)


def _area_of(poly: list[np.ndarray]) -> float:
    if len(poly) < 3:
        return 0.0
    arr = np.array(poly)
    return float(polygon_area(arr[None], np.array([len(arr)]))[0])


def least_width2(poly: np.ndarray, aspect2: float) -> float:
    """Square of the polygon's least width, y scaled by sqrt(aspect2) (Radiance's minw2):
    for each edge the farthest vertex from its line, the smallest of those."""
    nv = len(poly)
    best = math.inf
    for i in range(nv):
        p0, p1 = poly[i - 1], poly[i]
        edge = p1 - p0
        length2 = edge[0] * edge[0] + edge[1] * edge[1] * aspect2
        widest = 0.0
        for k in range(1, nv - 1):
            p2 = poly[(i + k) % nv]
            cross = edge[0] * (p2[1] - p0[1]) - edge[1] * (p2[0] - p0[0])
            with np.errstate(divide="ignore", invalid="ignore"):
                height2 = cross * cross * aspect2 / length2 if length2 > 0 else math.inf
            widest = max(widest, height2)
        best = min(best, widest)
    return best


# ---------------------------------------------------------------------------------------------
# which sources to draw (init_drawsources)
def _cube_outline_order(far: int) -> list[int]:
    """The six silhouette corners of a cube seen from the octant opposite corner ``far``
    (corner bits: 1 = +U, 2 = +V, 4 = +W), in order around the outline: every step flips one
    bit; the corner nearest the eye and the farthest one are inside the outline."""
    return [far ^ 1, far ^ 3, far ^ 2, far ^ 6, far ^ 4, far ^ 5]


def source_outline(pv: PreparedView, shape) -> np.ndarray | None:
    """The source's polygon in the picture (picture fractions), or None (Radiance's
    sourcepoly)."""
    u, v, w = shape.ss
    if shape.flags & (DISTANT | FLAT):
        if shape.flags & DISTANT:
            if pv.type == "l" or shape.srad >= MAX_DISTANT_RADIUS:
                return None
        if shape.flags & FLAT and float((shape.sloc - pv.vp) @ shape.snorm) >= 0.0:
            return None                     # faces away from the view point
        corners = np.array([shape.sloc - u - v, shape.sloc + u - v, shape.sloc + u + v,
                            shape.sloc - u + v])
        if shape.flags & DISTANT:
            corners = corners * (1.0 + pv.view.vfore) + pv.vp
        ip, good = view_location(pv, corners)
        return ip[:, :2].copy() if good.all() else None
    toward = shape.sloc - pv.vp
    far = int(toward @ u > 0.0) | int(toward @ v > 0.0) << 1 | int(toward @ w > 0.0) << 2
    signs = lambda corner, bit: 1.0 if corner & bit else -1.0     # noqa: E731
    corners = np.array([shape.sloc + signs(c, 1) * u + signs(c, 2) * v + signs(c, 4) * w
                        for c in _cube_outline_order(far)])
    ip, good = view_location(pv, corners)
    return convex_outline(ip[:, :2]) if good.all() else None


@dataclass
class DrawnSource:
    index: int               # in ctx.sources.sources (Radiance's source number)
    outline: np.ndarray      # (nv, 2) picture fractions, convex, inside the picture


class SourceDrawer:
    """Radiance's init_drawsources + drawsources for one picture.

    ``draw(rgb, rows, distance)`` paints the listed sources into finished scanlines in place.
    """

    def __init__(self, ctx, view: PreparedView, hres: int, vres: int, pixel_sample: int,
                 first_row: int = 0):
        self.ctx, self.view, self.hres, self.vres = ctx, view, hres, vres
        self.pixel_sample = pixel_sample
        self.ystep = max((pixel_sample * 99 + 70) // 140, 1)
        self.top = vres - 1 - first_row      # the first computed scanline: never drawn
        self.sources = self._small_sources() if hres > 0 and vres > 0 else []

    def _small_sources(self) -> list[DrawnSource]:
        found = []
        models = self.ctx.scene.modifiers
        limit = (self.pixel_sample / self.hres) ** 2
        aspect2 = self.view.vn2 / self.view.hn2
        for index, source in enumerate(self.ctx.sources.sources):
            if models[source.material].type == "illum":
                continue                       # illums are drawn as their alternates
            outline = source_outline(self.view, source.shape)
            if outline is None:
                continue
            verts, count = clip_box(outline[None], np.array([len(outline)]), 0.0, 1.0,
                                    0.0, 1.0)
            if count[0] < 3:
                continue
            outline = verts[0, :count[0]]
            if least_width2(outline, aspect2) > limit:
                continue                       # pixel sampling finds it
            found.append(DrawnSource(index, outline))
        return found

    # ----- per block of finished scanlines --------------------------------------------------
    def draw(self, rgb: np.ndarray, first_row: int, distance: np.ndarray | None = None) -> None:
        """Paint into rgb (rows, hres, 3), display rows first_row.. (top first), in place;
        distance (rows, hres), when given, is the -z distance of each pixel."""
        if not self.sources:
            return
        rows = rgb.shape[0]
        block_top = self.vres - 1 - first_row                # y of rgb's first row
        y_low, y_high = block_top - rows + 1, min(block_top, self.top - 1)
        # source by source (a pixel lies in one bar, so this is Radiance's order per pixel),
        # only over the bars the source's rows meet
        for drawn in self.sources:
            low = max(y_low, int(drawn.outline[:, 1].min() * self.vres) - 1)
            high = min(y_high, int(drawn.outline[:, 1].max() * self.vres) + 1)
            bands = np.array(list(self._bands(low, high)), np.int64).reshape(-1, 2)
            if len(bands):
                self._draw_source(drawn, bands, y_low, y_high, block_top, rgb, distance)

    def _bands(self, y_low: int, y_high: int):
        """Radiance's bars (ypos, size) that meet the rows y_low..y_high: render() steps
        ypos = top - k*ystep (k = 1, 2, ...) down from the first computed scanline, the last
        bar shortened to end at row 0."""
        step = self.ystep
        if y_high < y_low or y_high >= self.top or y_high < 0:
            return
        first = -(-(self.top - y_high) // step)            # bar of the highest row
        last = -(-(self.top - max(y_low, 0)) // step)
        for k in range(first, last + 1):
            ypos = self.top - k * step
            yield (ypos, step) if ypos >= 0 else (0, step + ypos)

    def _draw_source(self, drawn, bands, y_low, y_high, block_top, rgb, distance):
        """One source in the bars ``bands`` (B,2: ypos, size), all bars at once: its outline
        clipped to each bar, then to each pixel of that bar's bounding box."""
        hres, vres = self.hres, self.vres
        nv = len(drawn.outline)
        polys, count = clip_box(np.broadcast_to(drawn.outline, (len(bands), nv, 2)).copy(),
                                np.full(len(bands), nv), 0.0, 1.0, bands[:, 0] / vres,
                                (bands[:, 0] + bands[:, 1]) / vres)
        x_lo, x_hi, y_lo, y_hi = self._pixel_boxes(polys, count, bands)
        y_lo, y_hi = np.maximum(y_lo, y_low), np.minimum(y_hi, y_high)
        xs, ys, owner = [], [], []
        for b in np.flatnonzero((count > 0) & (x_lo <= x_hi) & (y_lo <= y_hi)).tolist():
            gx, gy = np.meshgrid(np.arange(x_lo[b], x_hi[b] + 1),
                                 np.arange(y_lo[b], y_hi[b] + 1))
            xs.append(gx.ravel())
            ys.append(gy.ravel())
            owner.append(np.full(gx.size, b))
        if not xs:
            return
        xs, ys, owner = np.concatenate(xs), np.concatenate(ys), np.concatenate(owner)
        pieces, piece_count = clip_box(polys[owner], count[owner], xs / hres,
                                       (xs + 1.0) / hres, ys / vres, (ys + 1.0) / vres)
        some = piece_count > 0
        if not some.any():
            return
        pieces, piece_count, xs, ys = pieces[some], piece_count[some], xs[some], ys[some]
        centre = vertex_centre(pieces, piece_count)
        share = polygon_area(pieces, piece_count) * hres * vres
        value, reach, seen = self._source_values(drawn.index, centre)
        if not seen.any():
            return
        xs, ys, share, value, reach = xs[seen], ys[seen], share[seen], value[seen], reach[seen]
        row = block_top - ys                # rgb rows run top first
        self._blend(rgb, distance, row, xs, share, value, reach)

    def _pixel_boxes(self, polys, count, bands):
        """drawsources' pixel bounding box of each bar's polygon, FTINY rounding included.
        Radiance updates the box vertex by vertex; that ends at the extreme vertices' values
        (int() of a monotone function), bounded by the bar's initial box."""
        hres, vres = self.hres, self.vres
        live = np.arange(polys.shape[1])[None, :] < count[:, None]
        px, py = polys[:, :, 0], polys[:, :, 1]
        x_min = np.where(live, px, np.inf).min(axis=1)
        x_max = np.where(live, px, -np.inf).max(axis=1)
        y_min = np.where(live, py, np.inf).min(axis=1)
        y_max = np.where(live, py, -np.inf).max(axis=1)
        empty = count == 0                   # no box: callers skip these bars
        x_min, x_max, y_min, y_max = (np.where(empty, 0.0, v) for v in (x_min, x_max, y_min,
                                                                      y_max))
        top = bands[:, 0] + bands[:, 1]
        x_lo = np.minimum(hres, np.trunc(x_min * hres + FTINY).astype(np.int64))
        x_hi = np.maximum(0, np.trunc(x_max * hres - FTINY).astype(np.int64))
        y_lo = np.minimum(top, np.trunc(y_min * vres + FTINY).astype(np.int64))
        y_hi = np.maximum(bands[:, 0], np.trunc(y_max * vres - FTINY).astype(np.int64))
        return x_lo, x_hi, y_lo, y_hi

    def _source_values(self, index: int, centre: np.ndarray):
        """Trace SHADOW rays aimed at source ``index`` through the view at picture positions
        centre (K,2): (values (K,3), distance to the source (K,), which brought light)."""
        origins, directions, maxdist = self.view.rays(centre[:, 0], centre[:, 1])
        k = len(centre)
        value = np.zeros((k, 3))
        reach = np.full(k, FHUGE)
        inside = maxdist >= -FTINY
        if not inside.any():
            return value, reach, np.zeros(k, bool)
        rows = np.flatnonzero(inside)
        batch = RayBatch.primary(origins[rows], directions[rows], tmax=maxdist[rows])
        batch.rtype[:] = SHADOW
        batch.crtype[:] = SHADOW            # Radiance: rayorigin(SHADOW) with no parent
        batch.source[:] = index
        value[rows] = self.ctx.evaluate(batch)
        reach[rows] = self._distance_to_source(index, batch)
        seen = np.zeros(k, bool)
        seen[rows] = value[rows].max(axis=1) > FTINY
        return value, reach, seen

    def _distance_to_source(self, index: int, batch: RayBatch) -> np.ndarray:
        """How far along each ray its source is (Radiance's rxt for straight paths)."""
        from pyrad.render.source_shapes import aim
        shape = self.ctx.sources.sources[index].shape
        if shape.flags & DISTANT:
            return np.full(len(batch), FHUGE)
        hit, t, _, _ = aim(shape, batch.origin, batch.direction)
        return np.where(hit & np.isfinite(t), t, FHUGE)

    @staticmethod
    def _blend(rgb, distance, row, col, share, value, reach):
        pixel = rgb[row, col]
        closer = np.zeros(len(row), bool)
        if distance is not None:
            closer = reach < 0.99 * distance[row, col]
            distance[row[closer], col[closer]] = reach[closer]
        same = ~closer & ~_bigdiff(value, pixel, MATCH_LIMIT)
        blended = share[:, None] * value + (1.0 - share)[:, None] * pixel
        rgb[row, col] = np.where(same[:, None], share[:, None] * pixel, blended)


def _bigdiff(a: np.ndarray, b: np.ndarray, limit: float) -> np.ndarray:
    """Radiance's bigdiff per row: some channel of a and b differs by more than limit times
    the other's value."""
    return ((a - b > limit * b) | (b - a > limit * a)).any(axis=1)


def source_drawer(ctx, view: PreparedView, hres: int, vres: int, pixel_sample: int,
                  first_row: int = 0) -> SourceDrawer | None:
    """rpict's drawer of small sources, or None when Radiance would not draw (-dv-)."""
    if not ctx.params.direct_visible:
        return None
    return SourceDrawer(ctx, view, hres, vres, pixel_sample, first_row)
