"""colorpict: a Radiance picture as a colour pattern (Radiance's p_pdata in p_data.c, with the
picture loading and interpolation of data.c).

    mod colorpict id
    7+ rfunc gfunc bfunc pictfile funcfile u v transform
    0
    m A1 A2 .. Am

u and v are .cal expressions (evaluated in funcfile's context, like brightfunc's) giving the
picture coordinates: the picture's shorter side spans 0..1 and the longer 0..ratio, with the
pixel aspect ratio of the header taken into account (500x338 pixels: u in 0..1.48, v in 0..1),
u to the right and v up. The value there is interpolated from the pixels, then each channel goes
through rfunc/gfunc/bfunc: a function of one argument gets its own channel, a function of three
(e.g. rayinit.cal's red(r,g,b)) the three. The result multiplies the pattern colour.

Interpolation follows data.c's datavalue(), dimension by dimension (rows, then columns): pixel
k of n sits at coordinate k/(n-1) of the side (the first and last pixel on the edges), values
are linear between neighbours, extrapolated linearly up to one pixel spacing beyond the edge,
and beyond that taper off harmonically towards 0. Pixels are used as stored (raw RGBE values:
no exposure or colour correction applied), as Radiance does.

Each picture is read once per RenderContext (shared by the colorpicts naming it).
"""

from __future__ import annotations

import sys
import weakref
from dataclasses import dataclass

import numpy as np

from pyrad.errors import PyradError, SceneError
from pyrad.image import read_picture
from pyrad.render.context import ShadingContext
from pyrad.render.interaction import Shading
from pyrad.scene.types import implements
from pyrad.patterns.func import FunctionModifier

FTINY = 1e-6
_PICTURES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()   # ctx -> {path: data}


@dataclass
class PictureData:
    """A picture as Radiance's getpict() stores it: rows from the BOTTOM of the image up."""

    pixels: np.ndarray     # (rows, columns, 3) float64
    height: float          # extent of v (rows)
    width: float           # extent of u (columns)

    @classmethod
    def from_picture(cls, rgb: np.ndarray, pixel_aspect: float) -> "PictureData":
        rows, columns = rgb.shape[:2]
        if columns <= rows * pixel_aspect:
            height, width = pixel_aspect * rows / columns, 1.0
        else:
            height, width = 1.0, columns / rows / pixel_aspect
        pixels = np.ascontiguousarray(rgb[::-1], dtype=np.float64)
        # one pixel along a side: Radiance would read outside its array; pyrad repeats it
        if rows == 1:
            pixels = np.concatenate([pixels, pixels], axis=0)
        if columns == 1:
            pixels = np.concatenate([pixels, pixels], axis=1)
        return cls(pixels, height, width)

    def lookup(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Interpolated (N,3) values at picture coordinates (u, v) (finite inputs): compiled
        (picture_kernels), or in numpy (the same numbers) while too few values have been
        looked up to pay for loading numba (see _compiled_lookup)."""
        u = np.ascontiguousarray(u, np.float64)
        v = np.ascontiguousarray(v, np.float64)
        if _compiled_lookup(len(u)):
            return self.lookup_compiled(u, v)
        return self.lookup_numpy(u, v)

    def lookup_compiled(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """lookup() by the numba kernel (lookup_numpy is its reference, tests/test_patterns.py
        holds the two equal)."""
        from pyrad.patterns import picture_kernels
        return picture_kernels.lookup(self.pixels, float(self.height), float(self.width),
                                      np.ascontiguousarray(u, np.float64),
                                      np.ascontiguousarray(v, np.float64))

    def lookup_numpy(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """lookup() in numpy: the kernel's arithmetic, four neighbours gathered per value and
        every branch of datavalue()'s step evaluated, the one that applies kept."""
        u = np.asarray(u, np.float64)
        v = np.asarray(v, np.float64)
        rows, columns = self.pixels.shape[:2]
        iy, y = _grid_position(v, self.height, rows)
        ix, x = _grid_position(u, self.width, columns)
        p = self.pixels
        below = datavalue_step(p[iy, ix], p[iy, ix + 1], ix, x)
        above = datavalue_step(p[iy + 1, ix], p[iy + 1, ix + 1], ix, x)
        return datavalue_step(below, above, iy, y)


# A process that has loaded no compiled kernel yet looks pictures up in numpy until it has
# looked up this many values, each call counting COMPILED_QUERY_VALUES more (numpy's fixed
# cost a call): importing numba and loading its first kernel costs about 0.6 s, which a small
# picture never earns back (rpict's 8x8 start-up picture of the tutorial's IBL scene looks up
# a few hundred values and then imports nothing of numba). Both paths give identical numbers.
COMPILED_SWITCH_VALUES = 100_000
COMPILED_QUERY_VALUES = 250
# any of these loaded: numba's start-up is paid, the kernel costs a few milliseconds
_KERNEL_MODULES = ("pyrad.patterns.picture_kernels", "pyrad.render.trace_kernels")
_numpy_effort = 0


def _compiled_lookup(n: int) -> bool:
    global _numpy_effort
    if any(name in sys.modules for name in _KERNEL_MODULES):
        return True
    _numpy_effort += n + COMPILED_QUERY_VALUES
    return _numpy_effort >= COMPILED_SWITCH_VALUES


def _grid_position(coordinate: np.ndarray, extent: float, count: int):
    """Cell index i (0..count-2, C's truncation then clamping) and position x in pixel units
    (picture_kernels.cell for arrays)."""
    x = coordinate / extent * (count - 1)
    i = np.clip(np.trunc(x), 0, count - 2).astype(np.intp)
    return i, x


def datavalue_step(y0: np.ndarray, y1: np.ndarray, i: np.ndarray, x: np.ndarray) -> np.ndarray:
    """datavalue()'s step between neighbours y0 (at i) and y1 (at i+1), rows (N,3)."""
    i = i[:, None].astype(np.float64)
    x = x[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        linear = y0 * ((i + 1) - x) + y1 * (x - i)
        beyond_high = (2 * y1 - y0) / (x - (i - 1))
        beyond_low = (2 * y0 - y1) / (i - x)
    return np.where(x > i + 2, beyond_high, np.where(x < i - 1, beyond_low, linear))


def load_picture_data(ctx: ShadingContext, path: str, name: str, record) -> PictureData:
    """The picture at ``path``, read once per render context."""
    cache = _PICTURES.setdefault(ctx, {}) if ctx is not None else {}
    data = cache.get(path)
    if data is None:
        try:
            rgb, header = read_picture(path)
        except (PyradError, OSError) as err:
            raise SceneError(f"{record.type} '{record.name}': bad picture file \"{name}\": "
                             f"{err}", record.file, record.line) from None
        aspect = header.pixaspect
        if not aspect > FTINY or rgb.shape[0] < 1 or rgb.shape[1] < 1:
            raise SceneError(f"{record.type} '{record.name}': bad picture file \"{name}\"",
                             record.file, record.line)
        data = PictureData.from_picture(rgb, aspect)
        cache[path] = data
    return data


@implements("colorpict")
class ColorPict(FunctionModifier):
    file_position = 4
    expression_positions = (5, 6)

    def __init__(self, record, ctx: ShadingContext):
        super().__init__(record, ctx)
        self.channel_functions = [self._channel_function(record.strings[k]) for k in range(3)]
        self._load_picture(record, ctx)

    def _load_picture(self, record, ctx: ShadingContext) -> None:
        path = self.named_file(3, "picture file")
        self.picture = load_picture_data(ctx, path, record.strings[3], record)

    def raw_values(self, shading: Shading, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The picture's interpolated values (N,3) at (u, v), before the channel functions."""
        return self.picture.lookup(u, v)

    def _channel_function(self, name: str):
        """(compiled function, whether it takes all three channels): p_data.c calls a function
        of fewer than three parameters with its own channel only."""
        if not self.cal.is_function(name):
            if self.cal.defines(name):
                raise self.error(f"{name} is a variable, a function is needed")
            raise self.error(f"undefined function {name}")
        try:
            compiled = self.cal.compile_function(name)
        except SceneError as err:
            raise self.error(str(err)) from None
        return compiled, self.cal.arity(name) >= 3

    def apply(self, ctx: ShadingContext, shading: Shading) -> None:
        if not len(shading):
            return
        env, (u, v) = self.evaluate(shading)
        ok = self.usable(u, v)
        u = np.where(ok, u, 0.0)
        v = np.where(ok, v, 0.0)
        raw = self.raw_values(shading, u, v)
        channels = [raw[:, k] for k in range(3)]
        values = []
        try:
            for k, (function, takes_three) in enumerate(self.channel_functions):
                values.append(function(channels if takes_three else [channels[k]], env))
        except SceneError as err:
            raise self.error(str(err)) from None
        ok &= self.usable(*values)
        factor = np.where(ok[:, None], np.stack(values, axis=1), 1.0)
        shading.pcol = shading.pcol * factor
