"""False colour: a picture's luminance as colours with a legend (Radiance's falsecolor).

What falsecolor.pl computes through pcomb, pcompos and psign, as array operations:

- v = map(luminance * mult / scale / exposure): the luminance as pcomb's li() (Radiance's RGB
  brightness, or Y of an XYZE picture), the picture's EXPOSURE divided out (le(1)); map is
  the identity, or with ``decades`` > 0 log10(x)/decades + 1 above 10^-decades and 0 below;
- a pixel's colour is the palette at v, clipped to [0, 1]. Contour lines (``-cl``) colour only
  pixels where floor(ndivs v) changes between the left and right or upper and lower
  neighbours, contour bands (``-cb``) only where frac(ndivs v) is below .1 or above .9, both
  for v within (1/2n, 1 + 1/2n) and with the palette at (v - 1/n) n/(n - 1); elsewhere the
  background picture (``-p``/``-ip``) or black. Posterizing (``-cp``) takes the palette at the
  centre of each division;
- the legend is ``legend_width`` pixels wide at the left: a colour strip of
  floor(legend_height/ndivs) pixels a division, with the unit label above and ndivs + 1 values
  (ndivs with contours) at the divisions, white text with a dark shadow, drawn with pyrad's own
  bitmap font (pyrad.image.glyphs) where Radiance uses psign's vector font;
- ``extrema`` marks the darkest and brightest pixels with their luminance (pextrem's).

Palettes: Radiance's 'def' (22 steps interpolated), 'spec', 'pm3d', 'hot' and 'eco'.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from pyrad.errors import PyradError
from pyrad.image.glyphs import text_mask
from pyrad.image.pfilt_base import brightness

# falsecolor.pl's def palette: 23 samples over v in [0, 1] (1/22 apart), linear in between.
_DEF_RED = (0.18848, 0.05468174, 0.00103547, 8.311144e-08, 7.449763e-06, 0.0004390987,
            0.001367254, 0.003076, 0.01376382, 0.06170773, 0.1739422, 0.2881156, 0.3299725,
            0.3552663, 0.372552, 0.3921184, 0.4363976, 0.6102754, 0.7757267, 0.9087369, 1, 1,
            0.9863)
_DEF_GRN = (0.0009766, 2.35501e-05, 0.0008966244, 0.0264977, 0.1256843, 0.2865799, 0.4247083,
            0.4739468, 0.4402732, 0.3671876, 0.2629843, 0.1725325, 0.1206819, 0.07316644,
            0.03761026, 0.01612362, 0.004773749, 6.830967e-06, 0.00803605, 0.1008085,
            0.3106831, 0.6447838, 0.9707)
_DEF_BLU = (0.2666, 0.3638662, 0.4770437, 0.5131397, 0.5363797, 0.5193677, 0.4085123,
            0.1702815, 0.05314236, 0.05194055, 0.08564082, 0.09881395, 0.08324373,
            0.06072902, 0.0391076, 0.02315354, 0.01284458, 0.005184709, 0.001691774,
            2.432735e-05, 1.212949e-05, 0.006659406, 0.02539)
_DEF_STEP = 0.0454545          # falsecolor.pl's spacing of the samples (about 1/22)
GAMMA = 2.2


def _def_channel(table, x: np.ndarray) -> np.ndarray:
    """interp_arr(x/0.0454545 + 1, table): the first sample at or below position 1, the last
    at or beyond 23, linear between."""
    samples = np.asarray(table, dtype=np.float64)
    pos = x / _DEF_STEP + 1.0
    low = np.clip(np.floor(pos), 1, len(samples) - 1).astype(np.int64)
    frac = pos - low
    value = (1.0 - frac) * samples[low - 1] + frac * samples[np.minimum(low, len(samples) - 1)]
    value = np.where(pos > 1.0, value, samples[0])
    return np.where(pos < len(samples), value, samples[-1])


def _clip(x):
    return np.clip(x, 0.0, 1.0)


PALETTES = {
    "def": lambda x: (_def_channel(_DEF_RED, x), _def_channel(_DEF_GRN, x),
                      _def_channel(_DEF_BLU, x)),
    "spec": lambda x: (1.6 * x - 0.6, np.where(x > 0.375, 1.6 - 1.6 * x, 8 / 3 * x),
                       1 - 8 / 3 * x),
    "pm3d": lambda x: (np.sqrt(_clip(x)) ** GAMMA, _clip(x * x * x) ** GAMMA,
                       _clip(np.sin(2 * np.pi * _clip(x))) ** GAMMA),
    "hot": lambda x: (_clip(3 * x) ** GAMMA, _clip(3 * x - 1) ** GAMMA,
                      _clip(3 * x - 2) ** GAMMA),
    "eco": lambda x: (_clip(2 * x) ** GAMMA, _clip(2 * (x - 0.5)) ** GAMMA,
                      _clip(2 * (0.5 - x)) ** GAMMA),
}
CONTOURS = ("", "lines", "bands")


@dataclass
class FalseColorSettings:
    """falsecolor's options, with its defaults."""

    scale: float = 1000.0         # -s: the top of the scale
    mult: float = 179.0           # -m: W/sr/m2 to cd/m2
    label: str = "cd/m2"          # -l
    ndivs: int = 8                # -n
    decades: float = 0.0          # -log (0: linear)
    contour: str = ""             # -cl "lines", -cb "bands"
    posterize: bool = False       # -cp
    palette: str = "def"          # -pal
    legend_width: int = 100       # -lw
    legend_height: int = 200      # -lh
    digits: int = 3               # -d: decimals kept in the legend's numbers
    extrema: bool = False         # -e

    def check(self) -> None:
        if self.palette not in PALETTES:
            raise PyradError(f"unknown palette '{self.palette}' (pyrad has "
                             f"{', '.join(PALETTES)}; Radiance's 'tbo' is not supported)")
        if self.contour not in CONTOURS:
            raise PyradError(f"unknown contour kind '{self.contour}'")
        if self.ndivs < 1 or (self.ndivs < 2 and (self.contour or self.posterize)):
            raise PyradError(f"-n {self.ndivs}: contours and posterizing need 2 divisions "
                             f"or more, a legend 1 or more")
        if not self.scale > 0 or not math.isfinite(self.scale):
            raise PyradError(f"-s {self.scale}: the scale must be a positive number")

    @property
    def has_zero(self) -> bool:
        """The legend shows 0 (the bottom of the scale) for plain false colour only."""
        return not self.contour and not self.posterize

    @property
    def has_legend(self) -> bool:
        return self.legend_width > 20 and self.legend_height > 40


# ---------------------------------------------------------------------------------------------
# values and colours
def mapped_values(luminance: np.ndarray, s: FalseColorSettings, exposure: float = 1.0):
    """v of every pixel: luminance * mult / scale / exposure, log-mapped with -log."""
    x = np.asarray(luminance, dtype=np.float64) * (s.mult / s.scale / exposure)
    if s.decades > 0:
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.where(x > 10.0 ** -s.decades, np.log10(np.maximum(x, 1e-300)) / s.decades
                         + 1.0, 0.0)
    return x


def palette_colours(v: np.ndarray, s: FalseColorSettings) -> np.ndarray:
    """(..., 3) colours of values v: the palette at v, or at the contour / posterized value."""
    n = s.ndivs
    if s.contour:
        x = (v - 1.0 / n) * n / (n - 1)
    elif s.posterize:
        x = ((np.floor(v * n) + 0.5) / n - 1.0 / n) * n / (n - 1)
    else:
        x = v
    red, green, blue = PALETTES[s.palette](np.asarray(x, dtype=np.float64))
    return _clip(np.stack(np.broadcast_arrays(red, green, blue), axis=-1))


def _in_range(v: np.ndarray, n: int) -> np.ndarray:
    return (v > 1.0 / n / 2) & (v < 1.0 + 1.0 / n / 2)


def _boundary(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    return np.abs(np.floor(n * a) - np.floor(n * b)) > 1e-7


def contour_mask(v: np.ndarray, s: FalseColorSettings,
                 neighbours: tuple[np.ndarray, ...] | None = None) -> np.ndarray:
    """Where a contour picture shows colour (falsecolor.pl's isconta / iscontb)."""
    n = s.ndivs
    if s.contour == "bands":
        frac = n * v - np.floor(n * v)
        return _in_range(v, n) & ((frac < 0.1) | (frac > 0.9))
    left, right, above, below = neighbours
    return _in_range(v, n) & (_boundary(left, right, n) | _boundary(above, below, n))


def _neighbour_values(v: np.ndarray) -> tuple[np.ndarray, ...]:
    """pcomb's li(1,-1,0), li(1,1,0), li(1,0,1), li(1,0,-1): neighbours, clamped at edges."""
    padded = np.pad(v, 1, mode="edge")
    return (padded[1:-1, :-2], padded[1:-1, 2:], padded[:-2, 1:-1], padded[2:, 1:-1])


def colour_picture(v: np.ndarray, s: FalseColorSettings,
                   background: np.ndarray | None = None) -> np.ndarray:
    """The false-colour picture of values v (rows top first), without legend."""
    colours = palette_colours(v, s)
    if not s.contour:
        return colours.astype(np.float32)
    show = contour_mask(v, s, _neighbour_values(v) if s.contour == "lines" else None)
    back = np.zeros_like(colours) if background is None else np.asarray(background, np.float64)
    return np.where(show[..., None], colours, back).astype(np.float32)


# ---------------------------------------------------------------------------------------------
# the legend
def legend_number(value: float, digits: int) -> str:
    """A legend value as falsecolor.pl prints it: Perl's default number format (15
    significant digits), the decimals cut (not rounded) to ``digits``."""
    text = f"{value:.15g}"
    return re.sub(r"(\.[0-9]{%d})[0-9]*" % digits, r"\1", text, count=1)


def legend_values(s: FalseColorSettings) -> list[str]:
    """The numbers beside the strip, top first."""
    labels = []
    for i in range(s.ndivs + (1 if s.has_zero else 0)):
        fraction = (s.ndivs - i) / s.ndivs
        value = s.scale * (10.0 ** ((fraction - 1) * s.decades) if s.decades > 0 else fraction)
        labels.append(legend_number(value, s.digits))
    return labels


@dataclass(frozen=True)
class LegendLayout:
    """Sizes and positions of the legend, in falsecolor.pl's arithmetic (y up from the
    bottom of the output, as pcompos places pictures)."""

    step: int              # pixels per division of the strip
    text_height: int
    strip_height: int      # rows of the colour strip
    strip_bottom: int      # y of the strip's lowest row (negative: partly below the picture)
    label_centres: tuple[float, ...]     # y of each text line's middle: unit label first

    @property
    def top(self) -> int:
        """Rows the legend needs above y = 0 (the strip and the unit label)."""
        return max(self.strip_bottom + self.strip_height,
                   text_bottom(self.label_centres[0], self.text_height) + self.text_height)


def text_bottom(centre_y: float, height: int) -> int:
    """The lowest row of a text line whose middle is at centre_y: pcompos places a picture by
    its middle ("=-0") at the whole part of the position given, less half its height."""
    return int(centre_y) - height // 2


def legend_layout(s: FalseColorSettings) -> LegendLayout:
    step = s.legend_height // s.ndivs
    text_height = min(step, int(s.legend_width / (8 / 1.67)))
    strip_height = int(step * s.ndivs * (1 + 1.5 / s.ndivs) + 0.5)    # pcomb -y rounds
    lines = s.ndivs + (1 if s.has_zero else 0)
    centres = [step * lines + step * 0.5] + [step * (lines - i - 1) + step * 0.5
                                             for i in range(lines)]
    if s.has_zero:
        bottom = -(s.legend_height // s.ndivs // 2)
    else:
        bottom = -int(math.floor(s.legend_height / s.ndivs * 1.5))
    return LegendLayout(step, text_height, strip_height, bottom, tuple(centres))


def legend_strip(s: FalseColorSettings, layout: LegendLayout) -> np.ndarray:
    """The colour strip (rows top first): pcomb -x legend_width -y strip_height with
    v = (y + .5 - step) / (yres / (1 + 1.5/ndivs)), y up from its bottom row: v = 0 one
    division above the bottom, 1 half a division below the top."""
    rows = layout.strip_height
    y = np.arange(rows - 1, -1, -1, dtype=np.float64)
    # pcomb's yres variable is the -y value as given, step * ndivs * (1 + 1.5/ndivs) (237.5
    # by default); its picture has that many rows rounded
    per = float(layout.step * s.ndivs)
    v = (y + 0.5 - layout.step) / per
    colours = palette_colours(v, s)
    if s.contour == "lines":
        above, below = (y + 1.5 - layout.step) / per, (y - 0.5 - layout.step) / per
        show = _in_range(v, s.ndivs) & _boundary(above, below, s.ndivs)
        colours = np.where(show[:, None], colours, 0.0)
    elif s.contour == "bands":
        colours = np.where(contour_mask(v, s)[:, None], colours, 0.0)
    return np.repeat(colours[:, None, :], s.legend_width, axis=1)


def _draw_text(canvas: np.ndarray, text: str, left: int, centre_y: float, height: int,
               colour: float, out_height: int) -> None:
    """Draw text whose left-middle is at (left, centre_y) (y up), clipped to the canvas."""
    mask = text_mask(text, height)
    top_row = out_height - (text_bottom(centre_y, height) + mask.shape[0])
    rows, cols = mask.shape
    r0, c0 = max(top_row, 0), max(left, 0)
    r1, c1 = min(top_row + rows, canvas.shape[0]), min(left + cols, canvas.shape[1])
    if r0 >= r1 or c0 >= c1:
        return
    part = mask[r0 - top_row:r1 - top_row, c0 - left:c1 - left]
    canvas[r0:r1, c0:c1][part] = colour


def draw_legend(canvas: np.ndarray, s: FalseColorSettings, layout: LegendLayout) -> None:
    """Paint the legend into the left legend_width columns of canvas (rows top first)."""
    height = canvas.shape[0]
    area = canvas[:, :s.legend_width]
    strip = legend_strip(s, layout)
    top_row = height - (layout.strip_bottom + layout.strip_height)
    r0, r1 = max(top_row, 0), min(top_row + strip.shape[0], height)
    if r0 < r1:
        area[r0:r1] = strip[r0 - top_row:r1 - top_row]
    texts = [s.label] + legend_values(s)
    for text, centre in zip(texts, layout.label_centres):
        _draw_text(area, text, 2, centre - 1, layout.text_height, 0.0, height)   # shadow
        _draw_text(area, text, 0, centre, layout.text_height, 1.0, height)


# ---------------------------------------------------------------------------------------------
def picture_luminance(rgb: np.ndarray, xyz: bool = False) -> np.ndarray:
    """pcomb's li(): Radiance's brightness of each pixel (Y for XYZE pictures)."""
    return brightness(np.asarray(rgb, dtype=np.float32), xyz).astype(np.float64)


def falsecolor(picture: np.ndarray, settings: FalseColorSettings | None = None, *,
               exposure: float = 1.0, xyz: bool = False, background: np.ndarray | None = None,
               luminance: np.ndarray | None = None) -> np.ndarray:
    """The false-colour picture with its legend at the left, float32 (rows, columns, 3), rows
    top first. ``exposure``: the picture's EXPOSURE (divided out, as falsecolor does);
    ``background``: the picture shown where contours leave gaps (-p, -ip); ``luminance``:
    values to map instead of the picture's own luminance."""
    s = settings or FalseColorSettings()
    s.check()
    pixels = np.asarray(picture, dtype=np.float32)
    if pixels.ndim != 3 or pixels.shape[2] != 3:
        raise PyradError(f"falsecolor needs a (height, width, 3) picture, got {pixels.shape}")
    lum = picture_luminance(pixels, xyz) if luminance is None else np.asarray(luminance)
    if background is not None and np.asarray(background).shape != pixels.shape:
        raise PyradError(f"the background picture is {np.asarray(background).shape[1]}x"
                         f"{np.asarray(background).shape[0]}, the picture "
                         f"{pixels.shape[1]}x{pixels.shape[0]}")
    coloured = colour_picture(mapped_values(lum, s, exposure), s, background)
    if s.extrema:
        _mark_extrema(coloured, pixels / np.float32(exposure), lum, s)
    if not s.has_legend:
        return coloured
    layout = legend_layout(s)
    height = max(pixels.shape[0], layout.top)
    out = np.zeros((height, s.legend_width + pixels.shape[1], 3), dtype=np.float32)
    draw_legend(out, s, layout)
    out[height - pixels.shape[0]:, s.legend_width:] = coloured
    return out


def _mark_extrema(coloured: np.ndarray, original: np.ndarray, lum: np.ndarray,
                  s: FalseColorSettings) -> None:
    """Label the darkest and the brightest pixel (pextrem's) with its luminance, falsecolor's
    (.27 R + .67 G + .06 B) * mult of the unexposed values, black on white with the label's
    lower-left corner at the pixel, as falsecolor -e does."""
    flat = lum.reshape(-1)
    height = coloured.shape[0]
    for index in (int(np.argmin(flat)), int(np.argmax(flat))):
        row, col = divmod(index, lum.shape[1])
        r, g, b = (float(c) for c in original[row, col])
        text = legend_number((0.27 * r + 0.67 * g + 0.06 * b) * s.mult, s.digits)
        mask = text_mask(text, 16)
        box = np.ones(mask.shape + (3,), dtype=np.float32)
        box[mask] = 0.0
        top = max(0, row - mask.shape[0] + 1)
        r1 = min(height, top + mask.shape[0])
        c1 = min(coloured.shape[1], col + mask.shape[1])
        coloured[top:r1, col:c1] = box[:r1 - top, :c1 - col]
