"""rpict's pixel sampling: Radiance's adaptive subdivision of the image plane, vectorized.

Radiance's render() (src/rt/rpict.c) works down the picture from the top. It samples every
``hstep`` pixels of a scanline (staggered by half a step on every other scanline, a quincunx
pattern), scanlines ``ystep`` apart, with hstep = (ps*140+49)/99 and ystep = (ps*99+70)/140.
Between two samples it takes the midpoint (fillsample): traced when the two ends differ by more
than -pt in any colour channel (bigdiff; with -z, also when their distances differ by more than
-pt relative to their mean) or when sampling is "forced", else interpolated linearly; then it
recurses into both halves. Scanlines are filled first (fillscanline), then the columns of the
bar of scanlines between two sampled scanlines (fillscanbar).

Forcing carries evidence of detail to neighbours: along a scanline the forcing level of an
interval comes from how many midpoints the previous scanline traced there (the sampdens array),
and along the columns of a bar from how many the previous column traced. Those are sequential
chains. pyrad keeps Radiance's exact decisions while working on whole batches: it solves each
chain by fixed-point iteration over a band of scanlines: guess the forcing levels, bisect every
interval of the band at once (one batch of rays per subdivision level; a traced pixel is cached,
so it is never traced twice), recompute the levels from the counts, and repeat until they no
longer change. Because each chain is triangular (a level depends only on earlier intervals), the
fixed point is the sequential answer, reached after as many rounds as the longest run of
changes, usually a handful.

With -ps 1 every pixel is traced and the picture is made a band of scanlines at a time.

``PixelTracer`` makes the pixels' primary rays (Radiance's pixvalue: jitter -pj, viewray) and
traces them through the integrator; ``render_rows`` yields the finished scanlines top first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterator, Protocol, runtime_checkable

import numpy as np

from pyrad.render.progress import NULL_METER
from pyrad.render.rays import RayBatch, distinct
from pyrad.render.view import PreparedView

FTINY = 1e-6
FHUGE = 1e10                  # Radiance's distance for rays that hit nothing
BAND_PIXELS = 1 << 16         # pixels of the picture held per band (bounds memory)
BAND_SHARE_BEFORE_DONE = 0.99  # progress: the most a band's known pixels count for

SampleFunction = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


@runtime_checkable
class AheadSampler(Protocol):
    """A pixel sampler that takes requests ahead: ``submit(x, y)`` starts a request and
    returns a ticket, ``collect(ticket)`` its (rgb (N,3), distance (N,)); calling it is both
    at once. pyrad.render.parallel's farms and deferred-ambient sampler are such samplers;
    a plain SampleFunction (PixelTracer) is answered at once."""

    def submit(self, x: np.ndarray, y: np.ndarray): ...

    def collect(self, ticket) -> tuple[np.ndarray, np.ndarray]: ...

    def __call__(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


def sample_steps(pixel_sample: int) -> tuple[int, int]:
    """Radiance's quincunx spacing (hstep, ystep) for -ps."""
    return (pixel_sample * 140 + 49) // 99, (pixel_sample * 99 + 70) // 140


# ---------------------------------------------------------------------------------------------
# rays of pixels
class PixelTracer:
    """Traces pixel samples: (x, y) integer pixels -> (rgb (N,3), distance (N,)).

    Pixel (x, y) counts y from the bottom, as Radiance does. The image position of a sample is
    ((x + 0.5 + pj*(0.5 - u)) / hres, (y + ...) / vres) with u uniform (Radiance's pixjitter).
    Samples outside the view (fisheye corners) are black at distance 0. Non-finite values are
    replaced (NaN by 0, infinities by the largest float32) and reported once through warn().
    """

    def __init__(self, ctx, view: PreparedView, hres: int, vres: int, jitter: float,
                 want_distance: bool = False, seed: int = 0, warn=None):
        self.ctx = ctx
        self.view = view
        self.hres, self.vres = hres, vres
        self.jitter = jitter
        self.want_distance = want_distance
        self.rng = np.random.default_rng(seed + 0x5eed)
        self.warn = warn
        self.samples = 0
        self._warned = False

    def __call__(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rgb, distance = self.trace(x, y)
        return self.finite(rgb), distance

    def trace(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rgb (N,3), distance (N,)) of the samples, non-finite values not yet replaced.
        The primary rays' slots are the samples' rows (terms deferred to later, such as the
        ambient light of pyrad.render.parallel.deferred, are added to the right pixel)."""
        n = len(x)
        self.samples += n
        distance = np.zeros(n)
        if n == 0:
            return np.zeros((0, 3)), distance
        hpos = (x + self._offsets(n)) / self.hres
        vpos = (y + self._offsets(n)) / self.vres
        origins, directions, maxdist = self.view.rays(hpos, vpos)
        inside = maxdist >= -FTINY
        rows = np.flatnonzero(inside)
        if len(rows) < n:
            origins, directions, maxdist = origins[rows], directions[rows], maxdist[rows]
        batch = RayBatch.primary(origins, directions, tmax=maxdist, slot=rows)
        rgb = self.ctx.trace(batch, slots=n)
        if self.want_distance:
            distance[rows] = self._first_hit_distance(origins, directions, batch.tmax)
        return rgb, distance

    def _offsets(self, n: int) -> np.ndarray:
        if self.jitter == 0.0:
            return np.full(n, 0.5)
        return 0.5 + self.jitter * (0.5 - self.rng.random(n))

    def _first_hit_distance(self, origins, directions, tmax) -> np.ndarray:
        hits = self.ctx.tracer.nearest(origins, directions, tmax)
        return np.where(hits.hit, hits.t, FHUGE)

    def finite(self, values: np.ndarray) -> np.ndarray:
        bad = ~np.isfinite(values)
        if bad.any():
            if not self._warned and self.warn is not None:
                self.warn(f"{int(bad.any(axis=1).sum())} pixel value(s) were not finite "
                          "(NaN or infinite) and were clamped")
            self._warned = True
            values = np.nan_to_num(values, nan=0.0, posinf=float(np.finfo(np.float32).max),
                                   neginf=0.0)
        return values


# ---------------------------------------------------------------------------------------------
# the picture, a band at a time
@dataclass
class RowBlock:
    """Finished scanlines: rgb (rows, hres, 3) and distance (rows, hres), top row first."""

    rgb: np.ndarray
    distance: np.ndarray
    rows_done: int          # scanlines finished so far, counting from the top


def render_rows(sample: SampleFunction, hres: int, vres: int, pixel_sample: int,
                threshold: float, use_distance: bool = False,
                first_row: int = 0, meter=NULL_METER) -> Iterator[RowBlock]:
    """Yield the picture's scanlines from display row ``first_row`` down to the bottom.
    ``meter`` (pyrad.render.progress) is told how far each band is, in scanlines."""
    if first_row >= vres:
        return
    if pixel_sample <= 1:
        yield from _every_pixel(sample, hres, vres, first_row, meter)
    else:
        yield from AdaptiveSampler(sample, hres, vres, pixel_sample, threshold,
                                   use_distance, meter).rows(first_row)


def _every_pixel(sample: SampleFunction, hres: int, vres: int, first_row: int,
                 meter=NULL_METER):
    """-ps 1: every pixel, a band of scanlines at a time. A sampler that can take requests
    ahead (``submit``/``collect``, pyrad.render.parallel) gets the next band before the
    current one is collected, so its workers never wait for this process."""
    rows_per_band = max(1, BAND_PIXELS // max(hres, 1))
    starts = list(range(first_row, vres, rows_per_band))
    if isinstance(sample, AheadSampler):
        submit, collect = sample.submit, sample.collect
    else:
        submit, collect = (lambda x, y: (x, y)), (lambda request: sample(*request))

    def finish(row, count, request) -> RowBlock:
        with meter.phase(1, weight=count):
            rgb, distance = collect(request)
        return RowBlock(rgb.reshape(count, hres, 3), distance.reshape(count, hres), row + count)

    pending = []
    for row in starts:
        count = min(rows_per_band, vres - row)
        y = vres - 1 - (row + np.arange(count))
        pending.append((row, count, submit(np.tile(np.arange(hres), count), np.repeat(y, hres))))
        if len(pending) > 1:
            yield finish(*pending.pop(0))
    while pending:
        yield finish(*pending.pop(0))


def _bigdiff(a: np.ndarray, b: np.ndarray, limit: float) -> np.ndarray:
    """Radiance's bigdiff per row: some channel differs by more than limit times the other."""
    return ((a - b > limit * b) | (b - a > limit * a)).any(axis=1)


class _Band:
    """Pixel buffers of one band, display rows top first, with the cache of traced pixels."""

    def __init__(self, y_top: int, rows: int, hres: int, sample: SampleFunction,
                 meter=NULL_METER):
        self.y_top, self.rows, self.hres = y_top, rows, hres
        n = rows * hres
        self.rgb = np.zeros((n, 3))
        self.dist = np.zeros(n)
        self.cache_rgb = np.zeros((n, 3))
        self.cache_dist = np.zeros(n)
        self.have = np.zeros(n, bool)
        self.known = np.zeros(n, bool)      # pixels with a value, traced or interpolated
        self.sample = sample
        self.meter = meter
        self.progress = None                # the band's phase while it is filled

    def mark_known(self, index: np.ndarray) -> None:
        """Progress: these pixels have their values (the band's share done is the share of
        its pixels that have)."""
        if self.progress is not None:
            self.known[index] = True
            # a known pixel may still be traced (the forcing levels settle in rounds): the
            # band is done when its scanlines are, not before
            self.progress.done = min(int(np.count_nonzero(self.known)),
                                     BAND_SHARE_BEFORE_DONE * self.progress.total)

    def flat(self, x, y) -> np.ndarray:
        return (self.y_top - np.asarray(y)) * self.hres + np.asarray(x)

    def ensure(self, index: np.ndarray) -> None:
        """Trace the pixels at flat indices that are not cached yet."""
        missing = distinct(index[~self.have[index]])
        if len(missing):
            y = self.y_top - missing // self.hres
            x = missing % self.hres
            with self.meter.phase(1, weight=len(missing)):
                rgb, dist = self.sample(x, y)
            self.cache_rgb[missing] = rgb
            self.cache_dist[missing] = dist
            self.have[missing] = True

    def take(self, index: np.ndarray) -> None:
        """Set pixels to their traced values (tracing them if needed)."""
        self.ensure(index)
        self.rgb[index] = self.cache_rgb[index]
        self.dist[index] = self.cache_dist[index]
        self.mark_known(index)

    def bisect(self, lo: np.ndarray, length: np.ndarray, stride: np.ndarray,
               force: np.ndarray, threshold: float, use_distance: bool) -> np.ndarray:
        """Radiance's fillsample for many intervals at once; returns each one's traced count.

        Interval i runs from flat index lo[i] to lo[i] + length[i]*stride[i]; force[i] is the
        forcing level fillsample receives. Works level by level: the midpoints of one level
        are independent of each other, and the halves of an interval share only its midpoint.
        """
        count = np.zeros(len(lo), np.int64)
        owner = np.arange(len(lo))
        lo, length, stride, force = (np.asarray(a, np.int64) for a in (lo, length, stride, force))
        while True:
            live = length > 1
            if not live.any():
                return count
            lo, length, stride, force, owner = (a[live] for a in (lo, length, stride, force,
                                                                   owner))
            half = length >> 1
            mid = lo + half * stride
            hi = lo + length * stride
            traced = (force > 0) | _bigdiff(self.rgb[lo], self.rgb[hi], threshold)
            if use_distance:
                z0, z1 = self.dist[lo], self.dist[hi]
                traced |= 2.0 * np.abs(z0 - z1) > threshold * (z0 + z1)
            if traced.any():
                self.take(mid[traced])
            blend = ~traced
            if blend.any():
                m, a, b = mid[blend], lo[blend], hi[blend]
                ratio = (half[blend] / length[blend])
                self.rgb[m] = self.rgb[b] * ratio[:, None] + self.rgb[a] * (1.0 - ratio)[:, None]
                self.dist[m] = self.dist[b] * ratio + self.dist[a] * (1.0 - ratio)
                self.mark_known(m)
            count += np.bincount(owner, weights=traced, minlength=len(count)).astype(np.int64)
            # children: [lo, mid] with (force-1)/2 and [mid, hi] with force/2 (C division)
            lo = np.concatenate([lo, mid])
            length = np.concatenate([half, length - half])
            stride = np.concatenate([stride, stride])
            force = np.concatenate([np.maximum(force - 1, 0) // 2, force // 2])
            owner = np.concatenate([owner, owner])


class AdaptiveSampler:
    """Radiance's render()/fillscanline()/fillscanbar() for -ps > 1 (see the module text)."""

    def __init__(self, sample: SampleFunction, hres: int, vres: int, pixel_sample: int,
                 threshold: float, use_distance: bool, meter=NULL_METER):
        self.sample = sample
        self.meter = meter
        self.hres, self.vres = hres, vres
        self.hstep, self.ystep = sample_steps(pixel_sample)
        self.threshold = threshold
        self.use_distance = use_distance
        self.density = None
        if self.hstep > 2:
            # Radiance allocates hres/hstep+2 entries and may read one past them on staggered
            # scanlines (whatever the heap holds); pyrad reads zeros there.
            self.density = np.zeros(hres // self.hstep + 4, np.int64)
            self.density[:hres // self.hstep + 2] = self.hstep
        self.calls = 0                 # fillscanline's call counter (staggers the pattern)

    # ----- which scanlines are sampled -----------------------------------------------------
    def _scanline_ys(self, y0: int) -> tuple[list[int], list[int]]:
        """Sampled scanlines from y0 down, and the height of the bar above each after the first."""
        ys, steps = [y0], []
        step = self.ystep
        y = y0 - step
        while y > -step:
            if y < 0:
                step += y
                y = 0
            ys.append(y)
            steps.append(step)
            y -= step
        return ys, steps

    def rows(self, first_row: int) -> Iterator[RowBlock]:
        hres = self.hres
        ys, steps = self._scanline_ys(self.vres - 1 - first_row)
        bars_per_band = max(1, BAND_PIXELS // max(hres * self.ystep, 1))
        carried = None               # (rgb row, distance row) of the last sampled scanline
        index = 0                    # next scanline of ys to fill
        while index < len(ys):
            top = ys[index - 1] if carried is not None else ys[0]
            new = ys[index:index + bars_per_band] if carried is not None else \
                ys[:bars_per_band + 1]
            band = _Band(top, top - new[-1] + 1, hres, self.sample, self.meter)
            lines = ([top] if carried is not None else []) + new
            # the band stands for the scanlines it finishes (its last goes with the next)
            finishes = band.rows - 1 if index + len(new) < len(ys) else band.rows
            with self.meter.phase(band.rows * hres, weight=max(finishes, 1)) as progress:
                band.progress = progress if self.meter.active else None
                if carried is not None:
                    row = band.flat(np.arange(hres), np.full(hres, top))
                    band.rgb[row], band.dist[row] = carried
                    band.mark_known(row)
                self._fill_scanlines(band, new)
                self._fill_bars(band, lines)
                band.progress = None
            index += len(new)
            done_rows = band.rows - 1          # the last scanline goes with the next band
            rgb = band.rgb.reshape(band.rows, hres, 3)
            dist = band.dist.reshape(band.rows, hres)
            carried = (rgb[-1].copy(), dist[-1].copy())
            if done_rows:
                yield RowBlock(rgb[:done_rows], dist[:done_rows],
                               self.vres - 1 - lines[-1])
        if carried is not None:
            yield RowBlock(carried[0][None], carried[1][None], self.vres)

    # ----- scanlines (fillscanline) --------------------------------------------------------
    def _positions(self, odd: bool) -> np.ndarray:
        """Sample positions of a scanline: 0, then every hstep from hstep (or hstep/2)."""
        hres, step = self.hres, self.hstep
        start = step if odd else step // 2
        xs = np.arange(start, hres - 1 + step, step)
        xs = np.minimum(xs, hres - 1)
        return np.concatenate([[0], xs]).astype(np.int64)

    def _fill_scanlines(self, band: _Band, ys: list[int]) -> None:
        layouts = []
        for y in ys:
            self.calls += 1
            odd = bool(self.calls & 1)
            pos = self._positions(odd)
            layouts.append((y, odd, pos))
        grid = np.concatenate([band.flat(pos, np.full(len(pos), y)) for y, _, pos in layouts])
        band.take(grid)
        if self.density is None:
            return            # hstep <= 2: intervals of one pixel, nothing in between
        lo = np.concatenate([band.flat(pos[:-1], np.full(len(pos) - 1, y))
                             for y, _, pos in layouts])
        length = np.concatenate([np.diff(pos) for _, _, pos in layouts])
        counts = [len(pos) - 1 for _, _, pos in layouts]
        stride = np.ones(len(lo), np.int64)
        bounds = np.cumsum([0] + counts)
        force = np.zeros(len(lo), np.int64)
        first = self.density
        force[:counts[0]] = np.maximum(first[:counts[0]], first[1:counts[0] + 1]) // 2
        for _ in range(len(ys) + 2):
            ncut = band.bisect(lo, length, stride, force, self.threshold, self.use_distance)
            density = self.density.copy()
            new_force = np.empty_like(force)
            for s, (_, odd, _) in enumerate(layouts):
                a, b = bounds[s], bounds[s + 1]
                new_force[a:b] = np.maximum(density[:b - a], density[1:b - a + 1]) // 2
                self._update_density(density, ncut[a:b], odd)
            if np.array_equal(new_force, force):
                self.density = density
                return
            force = new_force
        raise AssertionError("scanline sampling did not settle")  # cannot happen: triangular

    def _update_density(self, density: np.ndarray, ncut: np.ndarray, odd: bool) -> None:
        """How fillscanline records this scanline's counts for the next one (sampdens)."""
        k = len(ncut)
        if odd:
            density[0] = self.hstep
            density[1:k + 1] = ncut
        else:
            density[:k] = ncut

    # ----- bars between scanlines (fillscanbar) --------------------------------------------
    def _fill_bars(self, band: _Band, lines: list[int]) -> None:
        hres = self.hres
        if len(lines) < 2:
            return
        bottoms = np.array(lines[1:], np.int64)
        heights = np.array(lines[:-1], np.int64) - bottoms
        if heights.max() <= 1:
            return
        columns = np.arange(hres)
        lo = band.flat(np.tile(columns, len(bottoms)), np.repeat(bottoms, hres))
        length = np.repeat(heights, hres)
        stride = np.full(len(lo), -hres, np.int64)       # up the picture: the row above
        first_column = (np.arange(len(lo)) % hres) == 0
        start = length // 2                               # fillscanbar starts with b = ysize
        force = np.where(first_column, start, 0)
        for _ in range(hres + 2):
            ncut = band.bisect(lo, length, stride, force, self.threshold, self.use_distance)
            new_force = np.where(first_column, start, np.roll(ncut, 1) // 2)
            if np.array_equal(new_force, force):
                return
            force = new_force
        raise AssertionError("bar sampling did not settle")   # cannot happen: triangular


def report_fraction(rows_done: int, vres: int) -> float:
    return 100.0 * rows_done / vres if vres else 100.0


__all__ = ["PixelTracer", "AdaptiveSampler", "RowBlock", "render_rows", "sample_steps",
           "FHUGE", "report_fraction", "math"]
