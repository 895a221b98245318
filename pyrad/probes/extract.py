"""Light sources pulled out of an angular-map environment (pyrad mksource).

The concentrated bright regions of an environment become distant sources (direction, solid
angle, radiance) and the rest stays a picture, the residual. Radiance's mksource
(src/gen/mksource.c) does this on geodesic ray samples of an octree; pyrad works on the pixels
of the angular map itself (pyrad.probes.angular_pixels: a direction and a solid angle each),
so nothing is resampled and the sums are the picture's own. The rules follow mksource's:

- threshold: -t, else the radiance above which the brightest 2% of the sphere lies (mksource's
  "top 2 percentile" of uniform sphere samples: here the solid-angle weighted quantile);
- a source starts at the brightest pixel not yet taken and grows as a cap (a disc on the
  sphere) around the radiance-weighted mean direction of what it holds, out to the first
  pixel at or below max(threshold, 0.15 x its first pixel) -- mksource's own local
  threshold, which keeps the sun from swallowing the bright sky around it -- with its
  diameter within -a (default 15 degrees); the pixels next to the cap above 0.01 x its first
  pixel join it (a sun smaller than a pixel is spread over its neighbours);
- everything inside the cap belongs to the source: its direction is the radiance-weighted mean
  of the pixel directions, its solid angle the sum of the pixel solid angles, its radiance the
  sum of radiance x solid angle over that solid angle;
- a candidate holding less than 0.05 x threshold x the largest source's solid angle stays in
  the residual (mksource drops such "lost light" unless a later source absorbs it).

The residual keeps every other pixel as it was; the pixels of a cap are replaced by the mean
of the ring of pixels just outside it, so a view of the residual shows sky where the sun was.
What a render sees inside a source's cone is the source (it hides the environment behind it
from every ray, see pyrad.commands.mksource), so the energy of a cap is all in the source and
the replaced pixels are never counted twice: ``seen_residual`` is the residual without the
caps, and seen_residual + sources is the original environment exactly (``irradiance``).

A probe sequence (SequenceSources) is done around sources found once, by the same rules, on
the sequence's envelope (each pixel's brightest value over the probes): a distant source has
one direction for every probe. Then each probe keeps its own energy in each source's cap
(split_probe), relative to the strongest probe's: the source's strength along the path, which
pyrad mksource writes for the probesource pattern; and its own residual. Per probe, source
plus residual is that probe's energy exactly; where a probe sees only part of the source (a
penumbra) the visible part's centroid is off the source's one direction, which moves a
little light between directions (up to 1.6% on an axis-normal's irradiance in the probe-
sequence ground truth).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pyrad.probes.angular_pixels import angular_pixel_grid

TOP_FRACTION = 0.02        # mksource's default threshold: the brightest 2 % of the sphere
LOCAL_FRACTION = 0.15      # mksource: a source grows while its mean is above 0.15 x its seed
FRINGE_FRACTION = 0.01     # a source's fringe: pixels next to it above 0.01 x its seed
LOST_FRACTION = 0.05       # mksource: sources below 0.05 x thresh x maxomega are dropped
DEFAULT_MAX_ANGLE = 15.0   # degrees, mksource's -a default
MAX_SOURCES = 100          # mksource's MAXITER: attempts without a source before giving up
RING_PIXELS = 2.0          # the fill ring's width, in pixel spacings beyond the cap


def brightness(rgb: np.ndarray) -> np.ndarray:
    """Radiance's bright(): the luminance weights of its standard primaries."""
    rgb = np.asarray(rgb, np.float64)
    return 0.265 * rgb[..., 0] + 0.670 * rgb[..., 1] + 0.065 * rgb[..., 2]


@dataclass(frozen=True)
class Source:
    """One extracted distant source: unit direction, solid angle (sr), RGB radiance."""

    direction: np.ndarray
    solid_angle: float
    radiance: np.ndarray
    pixels: int

    @property
    def angle(self) -> float:
        """The cone's full angle in degrees, as the `source` primitive's fourth real wants it
        (solid angle = 2 pi (1 - cos(angle/2)))."""
        cos_half = 1.0 - self.solid_angle / (2.0 * np.pi)
        return float(np.degrees(2.0 * np.arccos(np.clip(cos_half, -1.0, 1.0))))


@dataclass(frozen=True)
class Extraction:
    sources: list[Source]
    residual: np.ndarray          # (rows, cols, 3) float32, top row first like the input
    claimed: np.ndarray           # (rows, cols) bool: pixels inside a source's cap
    threshold: float
    caps: tuple = ()              # flat pixel indices of each source's cap


def pixel_grid(rows: int, columns: int) -> tuple[np.ndarray, np.ndarray]:
    """Directions (rows, cols, 3) and solid angles (rows, cols) of a picture's pixels in
    display order (top row first; angular_pixels keeps rows from the bottom)."""
    grid = angular_pixel_grid(rows, columns)
    return grid.directions[::-1], grid.solid_angle[::-1]


def default_threshold(bright: np.ndarray, omega: np.ndarray) -> float:
    """The radiance above which TOP_FRACTION of the sphere's solid angle lies."""
    order = np.argsort(bright, axis=None)[::-1]
    covered = np.cumsum(omega.ravel()[order])
    k = int(np.searchsorted(covered, TOP_FRACTION * covered[-1]))
    return float(bright.ravel()[order[min(k, len(order) - 1)]])


def extract_sources(picture: np.ndarray, threshold: float | None = None,
                    max_angle: float = DEFAULT_MAX_ANGLE) -> Extraction:
    """Sources and residual of an angular map (rows, cols, 3), top row first."""
    rgb = np.asarray(picture, np.float64)
    rows, cols = rgb.shape[:2]
    dirs, omega = pixel_grid(rows, cols)
    flat_dirs, flat_omega = dirs.reshape(-1, 3), omega.ravel()
    flat_rgb = rgb.reshape(-1, 3)
    bright = brightness(flat_rgb)
    if threshold is None:
        threshold = default_threshold(bright, flat_omega)
    max_omega = 2.0 * np.pi * (1.0 - np.cos(np.radians(min(max_angle, 180.0)) / 2.0))
    spacing = np.pi / max(min(rows, cols) - 1, 1) * 2.0     # angle between pixel centres
    taken = np.zeros(len(bright), bool)       # in a source's cap
    tried = flat_omega <= 0                    # seeds already used (and pixels off the map)
    sources: list[Source] = []
    fills: list[tuple[np.ndarray, np.ndarray]] = []
    failures = 0
    while failures < MAX_SOURCES and threshold > 0:
        candidates = np.flatnonzero(~tried & ~taken & (bright > threshold))
        if len(candidates) == 0:
            break
        seed = candidates[np.argmax(bright[candidates])]
        tried[seed] = True
        cap = _grow_cap(seed, dirs, omega, bright, taken,
                        max(threshold, LOCAL_FRACTION * bright[seed]),
                        max(threshold, FRINGE_FRACTION * bright[seed]), max_omega, spacing)
        energy = (flat_rgb[cap] * flat_omega[cap, None]).sum(axis=0)
        if brightness(energy) < LOST_FRACTION * threshold * max_omega:
            failures += 1
            continue
        failures = 0
        taken[cap] = True
        sources.append(_source(cap, flat_dirs, flat_omega, flat_rgb, energy))
        fills.append((cap, _ring_fill(cap, flat_dirs, sources[-1], flat_rgb, taken, bright,
                                      threshold, spacing)))
    residual = flat_rgb.copy()
    for cap, fill in fills:
        residual[cap] = fill
    return Extraction(sources, residual.reshape(rgb.shape).astype(np.float32),
                      taken.reshape(rows, cols), float(threshold),
                      tuple(cap for cap, _ in fills))


def _grow_cap(seed, dirs, omega, bright, taken, local_threshold, fringe_threshold,
              max_omega, spacing):
    """Flat indices of the pixels of the source grown from ``seed`` (a flat index).

    The core is the region of pixels above ``local_threshold`` connected to the seed (mksource
    grows its disc while the perimeter is bright), no larger than ``max_omega`` (the pixels
    farthest from the seed are left out). Then the pixels next to the core above
    ``fringe_threshold`` join it: a sun smaller than a pixel is spread over the pixels around
    its direction (by the capture's filtering, and by colorpict's interpolation when it is
    rendered), and that spread belongs to it. The work is done in the window of pixels that
    can be within max_omega's radius of the seed."""
    rows, cols = omega.shape
    angle = np.arccos(np.clip(dirs.reshape(-1, 3) @ dirs.reshape(-1, 3)[seed], -1.0, 1.0))
    radius = np.arccos(1.0 - max_omega / (2.0 * np.pi))
    r_in, c_in = np.nonzero((angle <= radius + 2.0 * spacing).reshape(rows, cols))
    window = (slice(r_in.min(), r_in.max() + 1), slice(c_in.min(), c_in.max() + 1))
    free = ~taken.reshape(rows, cols)[window] & (omega[window] > 0)
    light = bright.reshape(rows, cols)[window]
    w_omega, w_angle = omega[window], angle.reshape(rows, cols)[window]
    region = np.zeros(free.shape, bool)
    region[np.unravel_index(seed, (rows, cols))[0] - window[0].start,
           np.unravel_index(seed, (rows, cols))[1] - window[1].start] = True
    allowed = free & (light > local_threshold)
    while True:
        grown = _dilate(region) & allowed | region
        if (grown == region).all() or w_omega[grown].sum() > max_omega:
            break
        region = grown
    region |= _dilate(region) & free & (light > fringe_threshold)
    if w_omega[region].sum() > max_omega:
        region &= w_angle <= _angle_limit(region, w_angle, w_omega, max_omega)
    r, c = np.nonzero(region)
    return (r + window[0].start) * cols + (c + window[1].start)


def _dilate(mask: np.ndarray) -> np.ndarray:
    """A boolean picture grown by one pixel in all eight directions."""
    padded = np.pad(mask, 1)
    out = np.zeros_like(mask)
    h, w = mask.shape
    for dr in (0, 1, 2):
        for dc in (0, 1, 2):
            out |= padded[dr:dr + h, dc:dc + w]
    return out


def _angle_limit(mask, angle, omega, max_omega) -> float:
    """The angle from the seed within which the pixels of ``mask`` hold max_omega."""
    order = np.argsort(angle[mask])
    cum = np.cumsum(omega[mask][order])
    k = max(int(np.searchsorted(cum, max_omega, side="right")) - 1, 0)
    return float(angle[mask][order][k])


def _source(cap, dirs, omega, rgb, energy) -> Source:
    weights = brightness(rgb[cap]) * omega[cap]
    direction = (dirs[cap] * weights[:, None]).sum(axis=0)
    direction /= np.linalg.norm(direction)
    solid = float(omega[cap].sum())
    return Source(direction, solid, energy / solid, len(cap))


def _ring_fill(cap, dirs, source: Source, rgb, taken, bright, threshold, spacing):
    """The mean colour of the pixels in a ring just outside the cap (not in any source and
    not above the threshold): what the residual shows in the cap's place."""
    half = np.radians(source.angle) / 2.0
    angles = np.arccos(np.clip(dirs @ source.direction, -1.0, 1.0))
    ring = (angles > half) & (angles <= half + RING_PIXELS * spacing) & ~taken
    ring &= bright <= threshold
    if not ring.any():
        return np.zeros(3)
    return rgb[ring].mean(axis=0)


def irradiance(normals: np.ndarray, picture: np.ndarray | None = None,
               sources: list[Source] = (), mask: np.ndarray | None = None) -> np.ndarray:
    """RGB irradiance on unit ``normals`` (N, 3) from an angular map (its pixels where
    ``mask`` is false) and distant sources: sum of L x solid angle x max(0, cos)."""
    normals = np.asarray(normals, np.float64)
    total = np.zeros((len(normals), 3))
    if picture is not None:
        rows, cols = picture.shape[:2]
        dirs, omega = pixel_grid(rows, cols)
        weight = omega if mask is None else np.where(mask, 0.0, omega)
        cosines = np.clip(dirs.reshape(-1, 3) @ normals.T, 0.0, None)     # (pixels, N)
        power = np.asarray(picture, np.float64).reshape(-1, 3) * weight.reshape(-1, 1)
        total += cosines.T @ power
    for src in sources:
        cosines = np.clip(normals @ src.direction, 0.0, None)
        total += cosines[:, None] * (src.radiance * src.solid_angle)[None, :]
    return total


AXES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)


# --- a probe sequence ------------------------------------------------------------------------
@dataclass(frozen=True)
class SequenceSources:
    """The sources of a probe sequence (pyrad mksource on a sequence): found once, on the
    envelope of the probes (each pixel's largest value over the sequence), so every probe
    shares their directions and cones (a distant source is in the same direction from every
    point); what varies along the path is how much of each one a probe sees.

    ``energy[k, s]`` (RGB) is the radiance x solid angle probe k holds in source s's cap: the
    sun in full, half of it behind a slat's edge, or the slat itself in its shadow. Each
    source's light is the strongest probe's (``strongest[s]``), and ``strength[k, s]`` is
    probe k's energy relative to it, the values the probesource pattern interpolates."""

    sources: list[Source]
    caps: tuple
    threshold: float
    energy: np.ndarray            # (probes, sources, 3)

    @property
    def strongest(self) -> np.ndarray:
        """The probe whose view of each source is the brightest (sources,)."""
        return np.argmax(brightness(self.energy), axis=0)

    @property
    def lights(self) -> list[Source]:
        """Each source with the strongest probe's radiance: what its `light` is."""
        out = []
        for s, (src, k) in enumerate(zip(self.sources, self.strongest)):
            out.append(Source(src.direction, src.solid_angle,
                              self.energy[k, s] / src.solid_angle, src.pixels))
        return out

    @property
    def strength(self) -> np.ndarray:
        """(probes, sources, 3): each probe's energy over its source's light's (per channel;
        0 in a channel the strongest probe has none of)."""
        reference = self.energy[self.strongest, np.arange(len(self.sources))]   # (S, 3)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(reference > 0, self.energy / np.where(reference > 0, reference,
                                                                   1.0), 0.0)


def sequence_envelope(pictures) -> np.ndarray:
    """Each pixel's brightest value over the pictures (an iterable of (rows, cols, 3)): the
    colour of the probe where it is brightest (not each channel's largest, which would make
    a pixel of white sky in one probe and of a red wall in another brighter than both)."""
    envelope, best = None, None
    for rgb in pictures:
        rgb = np.asarray(rgb, np.float64)
        light = brightness(rgb)
        if envelope is None:
            envelope, best = rgb.copy(), light
            continue
        brighter = light > best
        envelope[brighter] = rgb[brighter]
        best = np.where(brighter, light, best)
    return envelope


def find_sequence_sources(envelope: np.ndarray, threshold: float | None = None,
                          max_angle: float = DEFAULT_MAX_ANGLE) -> Extraction:
    """The sources of the sequence whose envelope this is (extract_sources' rules on it)."""
    return extract_sources(envelope, threshold, max_angle)


def split_probe(picture: np.ndarray, found: Extraction) -> tuple[np.ndarray, np.ndarray]:
    """One probe of the sequence: (the energy (sources, 3) its pixels hold in each source's
    cap, its residual (rows, cols, 3) float32: the caps replaced by the mean of the ring of
    this probe's pixels just outside them, as extract_sources does)."""
    rgb = np.asarray(picture, np.float64)
    rows, cols = rgb.shape[:2]
    dirs, omega = pixel_grid(rows, cols)
    flat_dirs, flat_omega, flat_rgb = dirs.reshape(-1, 3), omega.ravel(), rgb.reshape(-1, 3)
    bright = brightness(flat_rgb)
    taken = found.claimed.ravel()
    spacing = np.pi / max(min(rows, cols) - 1, 1) * 2.0
    energy = np.zeros((len(found.sources), 3))
    residual = flat_rgb.copy()
    for s, (src, cap) in enumerate(zip(found.sources, found.caps)):
        energy[s] = (flat_rgb[cap] * flat_omega[cap, None]).sum(axis=0)
        residual[cap] = _ring_fill(cap, flat_dirs, src, flat_rgb, taken, bright,
                                   found.threshold, spacing)
    return energy, residual.reshape(rgb.shape).astype(np.float32)
