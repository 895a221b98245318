"""pfilt: anti-alias, resize and expose a Radiance picture, computed as Radiance's pfilt does.

Everything here works on pictures in FILE scanline order, as Radiance's pfilt does: ``xres`` is
the scanline length, ``yres`` the number of scanlines, row 0 the first scanline in the file. The
command (pyrad/commands/pfilt.py) reads and writes the file; this module is pure numpy.

The steps (Radiance's src/px/pfilt.c, pf2.c, pf3.c):

1. output size: ``-x``/``-y`` (absolute, or the input size divided by ``/N``, rounded), then
   fitted to the pixel aspect ratio ``-p`` by shrinking one of the two sizes
   (:func:`output_size`);
2. exposure: the ``-e`` multipliers; with two passes (the default) also scaled so that the mean
   brightness of the picture, hot pixels (brightness >= ``-h``) left out unless ``-a``, becomes
   0.5 (:func:`pass_one_exposure`);
3. star patterns (``-n``, two passes only): every hot pixel gets one randomly chosen star point
   direction, drawn with the C library's ``lrand48`` sequence as Radiance draws it, and spreads
   its value along that line (pfilt_stars.py);
4. the filter, each output pixel from the input pixels around its centre: box (default),
   Gaussian ``-r`` (pfilt_filters.py) or the influence-limited Gaussian ``-m`` (pfilt_thresh.py).

Output pixels are the exposed, filtered input pixels; the command adds the header lines pfilt
adds (its command line, PIXASPECT, EXPOSURE, COLORCORR) from :class:`PfiltResult`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pyrad.errors import PyradError
from pyrad.image.pfilt_base import CIE_RGB_BRIGHT, FTINY, Geometry, brightness, rgb_bright

AVERAGE_LEVEL = 0.5  # pf2.c AVGLVL: two passes expose the mean brightness to this


@dataclass
class PfiltSettings:
    """pfilt's options, with Radiance's defaults."""

    ncols: int = 0  # -x N (0: from x_ratio)
    nrows: int = 0  # -y N
    x_ratio: float = 1.0  # -x /N gives 1/N
    y_ratio: float = 1.0
    out_aspect: float = 0.0  # -p
    correct_aspect: bool = False  # -c
    exposure: np.ndarray = field(default_factory=lambda: np.ones(3, dtype=np.float32))
    single_pass: bool = False  # -1
    average_hot: bool = False  # -a
    hot_level: float = 100.0  # -h
    star_points: int = 0  # -n N gives N // 2 (Radiance's "half number of points")
    spread: float = 1e-4  # -s
    radius: float = 0.0  # -r (0: box filter)
    threshold: float = 0.0  # -m (0: no influence limit)

    def scale_exposure(self, factor: float, channel: int | None = None) -> None:
        """-e/-er/-eg/-eb: multiply (pfilt keeps its exposure in single precision)."""
        if channel is None:
            self.exposure = (self.exposure * factor).astype(np.float32)
        else:
            self.exposure[channel] = np.float32(self.exposure[channel] * factor)


@dataclass
class PictureInfo:
    """What pfilt takes from the input header and resolution line."""

    xres: int  # scanline length
    yres: int  # number of scanlines
    ymajor: bool = True  # scanlines run along x (standard pictures)
    pixaspect: float = 1.0  # product of PIXASPECT= lines
    exposure: float = 1.0  # product of EXPOSURE= lines (scales the hot level)
    xyz: bool = False  # XYZE picture: brightness is the Y channel
    wrap: bool = False  # 360 degree cylindrical view: filter wraps around horizontally


def view_wraps(view: str | None, ymajor: bool) -> bool:
    """A 360-degree cylindrical view (-vtc -vh 360) filters around the horizontal seam."""
    if not view or not ymajor:
        return False
    words = view.split()
    vtype, horiz = "v", 45.0
    for k, word in enumerate(words):
        if word.startswith("-vt") and len(word) == 4:
            vtype = word[3]
        elif word == "-vh" and k + 1 < len(words):
            try:
                horiz = float(words[k + 1])
            except ValueError:
                pass
    return vtype == "c" and horiz >= 360.0 - 1e-6


@dataclass
class PfiltResult:
    """The filtered picture (file order) and the header values pfilt writes."""

    pixels: np.ndarray
    exposure: np.ndarray  # final per-channel exposure (float32, like pfilt's COLOR)
    header_lines: list[str]


def output_size(settings: PfiltSettings, info: PictureInfo) -> tuple[int, int]:
    """(ncols, nrows) exactly as pfilt.c computes them, aspect fitting and truncation included."""
    xres, yres = info.xres, info.yres
    inpaspect = info.pixaspect if info.ymajor else 1.0 / info.pixaspect
    ncols = settings.ncols if settings.ncols > 0 else int(settings.x_ratio * xres + 0.5)
    nrows = settings.nrows if settings.nrows > 0 else int(settings.y_ratio * yres + 0.5)
    if settings.out_aspect > 0.01:
        d = inpaspect * yres / xres / settings.out_aspect
        if d * ncols > nrows:
            ncols = int(nrows / d)
        else:
            nrows = int(ncols * d)
    if ncols <= 0 or nrows <= 0:
        raise PyradError(f"output resolution {ncols}x{nrows} is empty (input {xres}x{yres})")
    return ncols, nrows


def pass_one_exposure(pixels: np.ndarray, settings: PfiltSettings, hot_level: float,
                      xyz: bool) -> np.ndarray:
    """The exposure after pass one: -e times AVGLVL over the mean brightness (pf2.c)."""
    bright = brightness(pixels, xyz)
    counted = bright > 0
    if not settings.average_hot:
        counted &= bright < hot_level
    npix = int(np.count_nonzero(counted))
    return exposure_from_average(settings, float(bright[counted].sum()), npix)


def exposure_from_average(settings: PfiltSettings, total: float, npix: int) -> np.ndarray:
    """-e times AVGLVL over the mean of ``npix`` brightnesses summing to ``total``."""
    if npix == 0:
        raise PyradError("picture too dark or too bright (no pixel to set the exposure from)")
    average = total / npix
    return (settings.exposure * (AVERAGE_LEVEL / average)).astype(np.float32)


def _feq(a: float, b: float, tolerance: float = 0.02) -> bool:
    return (1.0 - tolerance) * b <= a <= (1.0 + tolerance) * b


def header_lines(geometry: Geometry, exposure: np.ndarray, settings: PfiltSettings,
                 ymajor: bool) -> list[str]:
    """PIXASPECT, EXPOSURE and COLORCORR lines as pfilt's scan2init writes them."""
    lines = []
    if not settings.correct_aspect:
        d = geometry.x_c / geometry.y_r if ymajor else geometry.y_r / geometry.x_c
        # Radiance 6 writes PIXASPECT beyond 0.5% (measured), EXPOSURE/COLORCORR beyond 2%.
        if not _feq(d, 1.0, 0.005):
            lines.append(f"PIXASPECT={d:f}")
    d = rgb_bright(exposure)
    if not _feq(d, 1.0):
        lines.append(f"EXPOSURE={d:.4e}")
    corr = [float(np.float32(float(e) * (1.0 / d))) for e in exposure]
    if not _feq(corr[0], corr[1]) or not _feq(corr[1], corr[2]):
        lines.append(f"COLORCORR= {corr[0]:f} {corr[1]:f} {corr[2]:f}")
    return lines


def pfilt(pixels: np.ndarray, settings: PfiltSettings, info: PictureInfo) -> PfiltResult:
    """Filter ``pixels`` (float32, (yres, xres, 3) in file order) as Radiance's pfilt does."""
    from pyrad.image import pfilt_filters, pfilt_stars, pfilt_thresh

    pixels = np.asarray(pixels, dtype=np.float32)
    yres, xres = pixels.shape[:2]
    ncols, nrows = output_size(settings, info)
    geometry = Geometry(xres, yres, ncols, nrows, wrap=info.wrap)
    hot_level = settings.hot_level * info.exposure

    if settings.single_pass:
        exposure = settings.exposure.astype(np.float32)
        exposed = pixels * exposure
    else:
        exposure = pass_one_exposure(pixels, settings, hot_level, info.xyz)
        if settings.star_points > 0:
            sprdfact = (settings.spread / (hot_level * rgb_bright(exposure))
                        * (float(xres) * xres + float(yres) * yres) / 4.0)
            stars = pfilt_stars.star_patterns(pixels, brightness(pixels, info.xyz), hot_level,
                                              settings.star_points, sprdfact)
            exposed = (pixels + stars) * exposure
        else:
            exposed = pixels * exposure

    radius = filter_radius(settings, geometry)
    if settings.threshold > FTINY:
        out = pfilt_thresh.threshold_filter(exposed, geometry, radius, settings.threshold,
                                            info.xyz)
    elif radius > FTINY:
        out = pfilt_filters.gaussian_filter(exposed, geometry, radius)
    else:
        out = pfilt_filters.box_filter(exposed, geometry)
    lines = header_lines(geometry, exposure, settings, info.ymajor)
    return PfiltResult(out, exposure, lines)


def filter_radius(settings: PfiltSettings, g: Geometry) -> float:
    """The Gaussian radius (0: box): in output pixels, or in input pixels when enlarging."""
    radius = settings.radius
    if radius > FTINY and g.nrows >= g.yres and g.ncols >= g.xres:
        radius *= (g.y_r + g.x_c) / 2.0
    return radius


def needs_whole_picture(settings: PfiltSettings) -> bool:
    """Star patterns and -m spread input pixels over the picture: no band-by-band filtering."""
    return settings.threshold > FTINY or (not settings.single_pass and settings.star_points > 0)


def pfilt_colrs(colrs: np.ndarray, settings: PfiltSettings, info: PictureInfo,
                writer=None) -> PfiltResult:
    """:func:`pfilt` for the raw pixels of a picture (uint8 (yres, xres, 4), file order).

    Box and Gaussian filters run compiled (pfilt_jit.py) for pictures of at least
    rgbe.COMPILED_MIN_PIXELS pixels, in numpy (pfilt_numpy.py: the same sums in the same order,
    identical results) below that, converting to exposed float rows only the band of input rows
    each band of output rows needs, so memory stays near the size of the raw pixels. Stars and
    -m need the whole float picture and go through :func:`pfilt`.
    """
    from pyrad.image import pfilt_filters
    from pyrad.image.rgbe import compiled_for, kernels, mantissa_steps, rgbe_to_float

    if needs_whole_picture(settings):
        result = pfilt(rgbe_to_float(colrs), settings, info)
        if writer is not None:          # stars and -m: the whole picture, then written
            writer.begin(result.header_lines, result.pixels.shape[1], result.pixels.shape[0])
            writer.band(0, result.pixels)
        return result
    colrs = np.ascontiguousarray(colrs, dtype=np.uint8)
    yres, xres = colrs.shape[:2]
    if compiled_for(xres * yres):
        from pyrad.image import pfilt_jit as filters
    else:
        from pyrad.image import pfilt_numpy as filters
    coder = kernels(xres * yres)
    ncols, nrows = output_size(settings, info)
    geometry = Geometry(xres, yres, ncols, nrows, wrap=info.wrap)
    steps = mantissa_steps()
    if settings.single_pass:
        exposure = settings.exposure.astype(np.float32)
    else:
        total, npix = filters.brightness_sum(
            colrs, steps, np.array(CIE_RGB_BRIGHT, dtype=np.float64), info.xyz,
            float(settings.hot_level * info.exposure), settings.average_hot)
        exposure = exposure_from_average(settings, float(total), int(npix))

    def rows(lo: int, hi: int) -> np.ndarray:
        band = np.empty((hi - lo, xres, 3), dtype=np.float32)
        coder.colrs_to_float(colrs[lo:hi], steps, exposure, band)
        return band

    radius = filter_radius(settings, geometry)
    lines = header_lines(geometry, exposure, settings, info.ymajor)
    sink = None
    if writer is not None:    # ``writer.begin(lines, ncols, nrows)``, then ``.band(r0, rows)``
        writer.begin(lines, ncols, nrows)
        sink = writer.band
    if radius > FTINY:
        out = pfilt_filters.compiled_gaussian_filter(rows, geometry, radius, sink, filters)
    else:
        out = pfilt_filters.compiled_box_filter(rows, geometry, sink, filters)
    return PfiltResult(out, exposure, lines)
