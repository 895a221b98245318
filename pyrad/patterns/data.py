"""brightdata and colordata: patterns interpolated from data files (Radiance's p_bdata and
p_cdata in p_data.c; file format and interpolation from data.c).

    mod brightdata id   3+n+ func datafile funcfile x1 .. xn transform     0  m A1 ..
    mod colordata id    7+n+ rfunc gfunc bfunc rdatafile gdatafile bdatafile
                             funcfile x1 .. xn transform                    0  m A1 ..

A data file holds an n-dimensional grid (1 <= n <= 5), '#' starting a comment to the end of
a line:

    n
    beg1 end1 count1          (evenly spaced), or
    0 0 count1 p1 p2 ..       (the coordinates of each point, monotonic)
    ...
    values, the last dimension changing fastest

The .cal expressions x1..xn give the point to look up; the interpolated value goes through
func (one argument; colordata: a function of three parameters gets the three colours). The
interpolation is data.c's datavalue(), the same as colorpict's (see pyrad.patterns.picture):
linear between grid points, linear one spacing beyond the ends, then a harmonic taper.
"""

from __future__ import annotations

import re
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pyrad.errors import SceneError
from pyrad.render.context import ShadingContext
from pyrad.render.interaction import Shading
from pyrad.scene.types import implements
from pyrad.patterns.func import FunctionModifier
from pyrad.patterns.picture import datavalue_step
from pyrad.searchpath import find_file

MAX_DIMENSIONS = 5           # Radiance's MAXDDIM
_COMMENT = re.compile(r"#[^\n]*")
_INTEGER = re.compile(r"[+-]?\d+")
_DATA: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()   # ctx -> {path: array}


@dataclass
class Axis:
    origin: float
    extent: float                      # end - beginning (negative when decreasing)
    count: int
    points: np.ndarray | None = None   # uneven spacing: every coordinate

    def position(self, coordinate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(cell index i in 0..count-2, position x in grid units) as datavalue() finds them."""
        if self.points is None:
            x = (coordinate - self.origin) / self.extent * (self.count - 1)
            i = np.clip(np.trunc(x), 0, self.count - 2).astype(np.intp)
            return i, x
        i = self._bisect(coordinate)
        p = self.points
        return i, i + (coordinate - p[i]) / (p[i + 1] - p[i])

    def _bisect(self, coordinate: np.ndarray) -> np.ndarray:
        """datavalue()'s bisection, run on all rows at once until every row has settled."""
        n = len(coordinate)
        lower = np.full(n, 0 if self.extent > 0 else self.count, np.intp)
        upper = np.full(n, self.count if self.extent > 0 else 0, np.intp)
        while True:
            i = (lower + upper) >> 1
            at_or_above = coordinate >= self.points[np.minimum(i, self.count - 1)]
            lower = np.where(at_or_above, i, lower)
            upper = np.where(at_or_above, upper, i)
            if np.array_equal(i, (lower + upper) >> 1):
                return np.minimum(i, self.count - 2)


@dataclass
class DataArray:
    axes: list[Axis]
    values: np.ndarray                 # shape (count1, count2, ...)

    def lookup(self, point: list[np.ndarray]) -> np.ndarray:
        """Interpolated values (N,) at the point (one (N,) array per dimension)."""
        cells = [axis.position(c) for axis, c in zip(self.axes, point)]
        return self._corner(cells, 0, ())[:, 0]

    def _corner(self, cells, level: int, index: tuple) -> np.ndarray:
        if level == len(cells):
            return self.values[index][:, None]
        i, x = cells[level]
        low = self._corner(cells, level + 1, index + (i,))
        high = self._corner(cells, level + 1, index + (i + 1,))
        return datavalue_step(low, high, i, x)


def parse_data_file(text: str, name: str) -> DataArray:
    """A Radiance data file; SceneError "bad format"/"unexpected EOF" as data.c reports."""
    words = _COMMENT.sub(" ", text).split()
    position = 0

    def take(integer: bool = False) -> float:
        nonlocal position
        if position >= len(words):
            raise SceneError(f"unexpected EOF in data file \"{name}\"")
        word = words[position]
        position += 1
        try:
            if integer:
                if not _INTEGER.fullmatch(word):
                    raise ValueError
                return int(word)
            return float(word)
        except ValueError:
            raise SceneError(f"bad format in data file \"{name}\" at '{word}'") from None

    dimensions = take(integer=True)
    if not 1 <= dimensions <= MAX_DIMENSIONS:
        raise SceneError(f"bad number of dimensions for \"{name}\"")
    axes = []
    for _ in range(dimensions):
        begin, end, count = take(), take(), take(integer=True)
        if count < 2:
            raise SceneError(f"bad format in data file \"{name}\" (fewer than 2 points)")
        if end - begin != 0:
            axes.append(Axis(begin, end - begin, count))
            continue
        points = np.array([take() for _ in range(count)])
        steps = np.sign(np.diff(points))
        if not (np.all(steps > 0) or np.all(steps < 0)):
            raise SceneError(f"bad format in data file \"{name}\" (coordinates not monotonic)")
        axes.append(Axis(points[0], points[-1] - points[0], count, points))
    size = int(np.prod([a.count for a in axes]))
    if len(words) - position < size:
        raise SceneError(f"unexpected EOF in data file \"{name}\"")
    values = np.array([take() for _ in range(size)])
    return DataArray(axes, values.reshape([a.count for a in axes]))


def load_data(ctx: ShadingContext, record, position: int) -> DataArray:
    name = record.strings[position]
    path = record.paths.get(position)
    if path is None or not Path(path).is_file():
        found = find_file(name, record.file if record.file and
                          not record.file.startswith("!") else None)
        path = None if found is None else str(found)
    where = f"{record.type} '{record.name}': "
    if path is None:
        raise SceneError(f"{where}cannot find data file \"{name}\"", record.file, record.line)
    cache = _DATA.setdefault(ctx, {}) if ctx is not None else {}
    data = cache.get(path)
    if data is None:
        try:
            data = parse_data_file(Path(path).read_text(errors="replace"), name)
        except SceneError as err:
            raise SceneError(where + err.bare_message, record.file, record.line) from None
        except OSError as err:
            raise SceneError(f"{where}cannot open data file \"{name}\": {err.strerror}",
                             record.file, record.line) from None
        cache[path] = data
    return data


class DataPattern(FunctionModifier):
    """Shared by brightdata and colordata: the data arrays come first (their dimension tells
    how many coordinate expressions follow the function file)."""

    data_positions: tuple[int, ...] = ()
    function_count = 1

    def __init__(self, record, ctx: ShadingContext):
        if len(record.strings) <= max(self.data_positions) + 1:
            raise SceneError(f"{record.type} '{record.name}': bad # arguments",
                             record.file, record.line)
        self.arrays = [load_data(ctx, record, p) for p in self.data_positions]
        dims = len(self.arrays[0].axes)
        if any(len(a.axes) != dims for a in self.arrays):
            raise SceneError(f"{record.type} '{record.name}': dimension error",
                             record.file, record.line)
        self.file_position = max(self.data_positions) + 1
        self.expression_positions = tuple(range(self.file_position + 1,
                                                self.file_position + 1 + dims))
        super().__init__(record, ctx)
        self.functions = []
        for k in range(self.function_count):
            name = record.strings[k]
            if not self.cal.is_function(name):
                raise self.error(f"undefined function {name}")
            try:
                self.functions.append((self.cal.compile_function(name),
                                       self.cal.arity(name) >= 3))
            except SceneError as err:
                raise self.error(str(err)) from None

    def colour(self, shading: Shading) -> tuple[np.ndarray, np.ndarray]:
        """(N, function_count) values and the rows where everything was finite."""
        env, point = self.evaluate(shading)
        ok = self.usable(*point)
        point = [np.where(ok, c, 0.0) for c in point]
        raw = [array.lookup(point) for array in self.arrays]
        values = []
        try:
            for k, (function, takes_three) in enumerate(self.functions):
                args = raw if takes_three and len(raw) == 3 else [raw[k]]
                values.append(function(args, env))
        except SceneError as err:
            raise self.error(str(err)) from None
        ok &= self.usable(*values)
        return np.stack(values, axis=1), ok


@implements("brightdata")
class BrightData(DataPattern):
    data_positions = (1,)
    function_count = 1

    def apply(self, ctx: ShadingContext, shading: Shading) -> None:
        if not len(shading):
            return
        value, ok = self.colour(shading)
        shading.pcol = shading.pcol * np.where(ok[:, None], value, 1.0)


@implements("colordata")
class ColorData(DataPattern):
    data_positions = (3, 4, 5)
    function_count = 3

    def apply(self, ctx: ShadingContext, shading: Shading) -> None:
        if not len(shading):
            return
        value, ok = self.colour(shading)
        shading.pcol = shading.pcol * np.where(ok[:, None], value, 1.0)
