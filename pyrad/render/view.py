"""Views: Radiance's -v options, view files, and the primary rays of each view type.

A view is Radiance's VIEW record (src/common/view.h): type (v perspective, l parallel, a angular
fisheye, h hemispherical fisheye, s planispheric fisheye, c cylindrical panorama), view point,
direction, up vector, horizontal and vertical size, fore/aft clipping distances and the
shift/lift image offsets. ``View.prepared()`` derives the image-plane vectors the way Radiance's
setview() does, and ``rays()`` computes origins and directions for whole arrays of image
positions at once (Radiance's viewray(), vectorized).

Image positions are fractions of the picture: x from 0 at the left to 1 at the right, y from 0
at the bottom to 1 at the top, as Radiance's viewray() takes them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from pyrad.errors import PyradError, UsageError
from pyrad.options import parse_float

FTINY = 1e-6
VIEW_TYPES = {
    "v": "perspective",
    "l": "parallel",
    "a": "angular fisheye",
    "h": "hemispherical fisheye",
    "s": "planispheric fisheye",
    "c": "cylindrical panorama",
}
# Words that mark a line of a view file or header as a view (Radiance's isview()).
VIEW_LINE_PREFIXES = ("VIEW=", "rpict", "rview", "rvu", "rpiece", "pinterp", "rtrace", "pyrad")


def _vec(values) -> np.ndarray:
    return np.array(values, dtype=np.float64)


def _vector(value, name: str) -> np.ndarray:
    """Three numbers (a tuple, a list, an array) as a float array, or a UsageError naming
    the keyword."""
    try:
        vector = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        vector = None
    if vector is None or vector.shape != (3,) or not np.isfinite(vector).all():
        raise UsageError(f"View(): {name} needs 3 numbers, got {value!r}")
    return vector


def _number(value, name: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"View(): {name} needs a number, got {value!r}") from None
    if not math.isfinite(number):
        raise UsageError(f"View(): {name} needs a finite number, got {value!r}")
    return number


# View(...)'s keywords may also be spelled as Radiance's options: View(vp=..., vd=..., vh=60).
VIEW_OPTION_NAMES = {"vt": "type", "vp": "vp", "vd": "vdir", "vu": "vup", "vh": "horiz",
                     "vv": "vert", "vo": "vfore", "va": "vaft", "vs": "hoff", "vl": "voff"}
_VECTORS = ("vp", "vdir", "vup")


@dataclass(init=False)
class View:
    """Radiance's view parameters; the defaults are Radiance's standard view.

    Vectors are anything of three numbers (tuples, lists, arrays), kept as float arrays;
    keywords are the field names or Radiance's option names (``View(vt="a", vp=(8, 2.5,
    -1.5), vd=(-8, -2.5, 1.5), vh=180, vv=180)``)."""

    type: str
    vp: np.ndarray
    vdir: np.ndarray
    vup: np.ndarray
    vdist: float
    horiz: float
    vert: float
    vfore: float
    vaft: float
    hoff: float
    voff: float

    def __init__(self, type: str = "v", vp=(0.0, 0.0, 0.0), vdir=(0.0, 1.0, 0.0),
                 vup=(0.0, 0.0, 1.0), vdist: float = 1.0, horiz: float = 45.0,
                 vert: float = 45.0, vfore: float = 0.0, vaft: float = 0.0, hoff: float = 0.0,
                 voff: float = 0.0, **options):
        values = dict(type=type, vp=vp, vdir=vdir, vup=vup, vdist=vdist, horiz=horiz,
                      vert=vert, vfore=vfore, vaft=vaft, hoff=hoff, voff=voff)
        for name, value in options.items():
            if name not in VIEW_OPTION_NAMES:
                raise UsageError(f"View(): unknown keyword '{name}' (view options: "
                                 f"{', '.join(VIEW_OPTION_NAMES)}, or the field names)")
            values[VIEW_OPTION_NAMES[name]] = value
        if values["type"] not in VIEW_TYPES:
            raise UsageError(f"View(): unknown view type {values['type']!r} (one of "
                             f"{', '.join(VIEW_TYPES)})")
        for name, value in values.items():
            setattr(self, name, value if name in _VECTORS or name == "type"
                    else _number(value, name))

    def __setattr__(self, name: str, value) -> None:
        """A vector set later (``view.vp = (1, 2, 3)``) is made a float array too."""
        object.__setattr__(self, name, _vector(value, name) if name in _VECTORS else value)

    def copy(self) -> "View":
        return dataclasses.replace(self, vp=self.vp.copy(), vdir=self.vdir.copy(),
                                   vup=self.vup.copy())

    # ----- option parsing -------------------------------------------------------------------

    def apply_option(self, words: list[str], i: int) -> int:
        """Apply the view option at words[i] (``-vtv``, ``-vp x y z``, ``-vf file`` ...).

        Returns how many words were consumed (the option and its values), or 0 when words[i] is
        not a view option. Bad or missing values raise UsageError naming the option.
        """
        word = words[i]
        if not word.startswith("-v") or len(word) < 3:
            return 0
        key = word[2]
        if key == "t":
            if len(word) != 4 or word[3] not in VIEW_TYPES:
                raise UsageError(f"unknown view type in '{word}' (expected one of "
                                 f"-vt{', -vt'.join(VIEW_TYPES)})")
            self.type = word[3]
            return 1
        if len(word) != 3:
            return 0
        if key == "f":
            if i + 1 >= len(words):
                raise UsageError("option -vf needs a file name")
            self.update_from_file(words[i + 1])
            return 2
        vector_fields = {"p": "vp", "d": "vdir", "u": "vup"}
        scalar_fields = {"h": "horiz", "v": "vert", "o": "vfore", "a": "vaft",
                         "s": "hoff", "l": "voff"}
        if key in vector_fields:
            if i + 3 >= len(words):
                raise UsageError(f"option {word} needs 3 values")
            values = _vec([parse_float(w, word) for w in words[i + 1:i + 4]])
            setattr(self, vector_fields[key], values)
            if key == "d":
                self.vdist = 1.0
            return 4
        if key in scalar_fields:
            if i + 1 >= len(words):
                raise UsageError(f"option {word} needs a value")
            setattr(self, scalar_fields[key], parse_float(words[i + 1], word))
            return 2
        return 0

    def update_from_string(self, text: str) -> int:
        """Apply every view option found in ``text``, skipping other words (sscanview).

        Returns the number of view options found.
        """
        words = text.split()
        found = 0
        i = 0
        while i < len(words):
            try:
                used = self.apply_option(words, i) if not words[i].startswith("-vf") else 0
            except UsageError:
                used = 0  # a malformed option among other words is skipped, as sscanview does
            if used:
                found += 1
                i += used
            else:
                i += 1
        return found

    def update_from_file(self, path: str) -> None:
        """Apply the views in a view file or picture header (lines starting with a program name
        such as ``rview`` or with ``VIEW=``); Radiance's viewfile()."""
        lines = read_header_lines(path)
        found = 0
        for line in lines:
            stripped = line.strip()
            if stripped.startswith(VIEW_LINE_PREFIXES):
                if stripped.startswith("VIEW="):
                    stripped = stripped[5:]
                found += self.update_from_string(stripped)
        if not found:
            raise PyradError(f"no view in file '{path}'")

    # ----- derived quantities ---------------------------------------------------------------

    def prepared(self) -> "PreparedView":
        """Check the view and compute its image-plane vectors (Radiance's setview())."""
        return PreparedView(self)

    def option_string(self) -> str:
        """All view options, as Radiance's fprintview() writes them (for VIEW= headers)."""
        d = self.vdir * self.vdist
        return (f" -vt{self.type} -vp {_g(self.vp)} -vd {_g(d)} -vu {_g(self.vup)}"
                f" -vh {self.horiz:.6g} -vv {self.vert:.6g}"
                f" -vo {self.vfore:.6g} -va {self.vaft:.6g}"
                f" -vs {self.hoff:.6g} -vl {self.voff:.6g}")


def _g(v: np.ndarray) -> str:
    return " ".join(f"{float(c):.6g}" for c in v)


def read_header_lines(path: str) -> list[str]:
    """Header lines of a view file or picture: text up to the first blank line (or the end)."""
    try:
        with open(path, "rb") as stream:
            data = stream.read(1 << 16)
    except OSError as exc:
        raise PyradError(f"cannot open view file '{path}': {exc.strerror}") from None
    end = data.find(b"\n\n")
    text = (data if end < 0 else data[:end]).decode("latin-1")
    return text.splitlines()


class PreparedView:
    """A checked view with Radiance's derived vectors: hvec, vvec (scaled), hn2, vn2."""

    def __init__(self, view: View):
        self.view = view
        self.type = view.type
        self._check_clipping(view)
        vdir = np.asarray(view.vdir, dtype=np.float64)
        length = float(np.linalg.norm(vdir))
        if view.vdist <= FTINY:
            raise PyradError("illegal view distance")
        if length == 0.0:
            raise PyradError("zero view direction")
        self.vdist = view.vdist * length
        self.vdir = vdir / length
        vup = np.asarray(view.vup, dtype=np.float64)
        if np.linalg.norm(vup) == 0.0:
            raise PyradError("zero view up vector")
        vup = vup / np.linalg.norm(vup)
        hvec = np.cross(self.vdir, vup)
        hlen = float(np.linalg.norm(hvec))
        if hlen == 0.0:
            raise PyradError("view up parallel to view direction")
        hvec /= hlen
        vvec = np.cross(hvec, self.vdir)
        if view.horiz <= FTINY:
            raise PyradError("illegal horizontal view size")
        if view.vert <= FTINY:
            raise PyradError("illegal vertical view size")
        hn, vn = _image_plane_sizes(view.type, view.horiz, view.vert)
        if view.type not in ("a", "s"):
            if view.type != "c":
                hvec = hvec * hn
            vvec = vvec * vn
        self.hvec, self.vvec = hvec, vvec
        self.hn2, self.vn2 = hn * hn, vn * vn
        self.vp = np.asarray(view.vp, dtype=np.float64)

    @staticmethod
    def _check_clipping(view: View) -> None:
        if view.vfore < -FTINY or view.vaft < -FTINY or (
                view.vaft > FTINY and view.vaft <= view.vfore):
            raise PyradError("illegal fore/aft clipping plane")

    @property
    def aspect(self) -> float:
        """Height over width of the view (Radiance's viewaspect())."""
        return math.sqrt(self.vn2 / self.hn2)

    def rays(self, x: np.ndarray, y: np.ndarray):
        """Origins (N,3), unit directions (N,3) and maximum distances (N,) for image positions.

        A maximum distance of 0 means unlimited; a negative one marks a position outside the
        view (the corners of a fisheye), whose ray must not be traced.
        """
        v = self.view
        x = np.asarray(x, dtype=np.float64) + v.hoff - 0.5
        y = np.asarray(y, dtype=np.float64) + v.voff - 0.5
        tracer = _RAY_MAKERS[self.type]
        origins, directions, maxdist = tracer(self, x, y)
        return origins, directions, maxdist

    def _aft_limit(self, scale=1.0):
        v = self.view
        return (v.vaft - v.vfore) * scale if v.vaft > FTINY else 0.0 * scale

    def _combine(self, z, x, y):
        return (z[:, None] * self.vdir + x[:, None] * self.hvec + y[:, None] * self.vvec)


def _image_plane_sizes(vtype: str, horiz: float, vert: float) -> tuple[float, float]:
    """Image-plane width and height factors (Radiance's hn2/vn2 before squaring)."""
    h = math.radians(horiz)
    vv = math.radians(vert)
    if vtype == "l":
        return horiz, vert
    if vtype == "v":
        if horiz >= 180.0 - FTINY:
            raise PyradError("illegal horizontal view size")
        if vert >= 180.0 - FTINY:
            raise PyradError("illegal vertical view size")
        return 2.0 * math.tan(h / 2), 2.0 * math.tan(vv / 2)
    if vtype == "c":
        if horiz > 360.0 + FTINY:
            raise PyradError("illegal horizontal view size")
        if vert >= 180.0 - FTINY:
            raise PyradError("illegal vertical view size")
        return h, 2.0 * math.tan(vv / 2)
    if vtype == "a":
        if horiz > 360.0 + FTINY:
            raise PyradError("illegal horizontal view size")
        if vert > 360.0 + FTINY:
            raise PyradError("illegal vertical view size")
        return h, vv
    if vtype == "h":
        if horiz > 180.0 + FTINY:
            raise PyradError("illegal horizontal view size")
        if vert > 180.0 + FTINY:
            raise PyradError("illegal vertical view size")
        return 2.0 * math.sin(h / 2), 2.0 * math.sin(vv / 2)
    if vtype == "s":
        if horiz >= 360.0 - FTINY:
            raise PyradError("illegal horizontal view size")
        if vert >= 360.0 - FTINY:
            raise PyradError("illegal vertical view size")
        return (2.0 * math.sin(h / 2) / (1.0 + math.cos(h / 2)),
                2.0 * math.sin(vv / 2) / (1.0 + math.cos(vv / 2)))
    raise PyradError(f"unknown view type '{vtype}'")


def _normalize_rows(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    length = np.linalg.norm(d, axis=1)
    safe = np.where(length > 0, length, 1.0)
    return d / safe[:, None], length


def _parallel_rays(pv: PreparedView, x, y):
    n = x.shape[0]
    origins = pv.vp + pv.view.vfore * pv.vdir + x[:, None] * pv.hvec + y[:, None] * pv.vvec
    directions = np.broadcast_to(pv.vdir, (n, 3)).copy()
    return origins, directions, np.full(n, pv._aft_limit())


def _perspective_rays(pv: PreparedView, x, y):
    d = pv.vdir + x[:, None] * pv.hvec + y[:, None] * pv.vvec
    origins = pv.vp + pv.view.vfore * d
    directions, length = _normalize_rows(d)
    return origins, directions, pv._aft_limit(length)


def _hemispherical_rays(pv: PreparedView, x, y):
    z2 = 1.0 - x * x * pv.hn2 - y * y * pv.vn2
    outside = z2 < 0.0
    z = np.sqrt(np.where(outside, 0.0, z2))
    d = pv._combine(z, x, y)
    origins = pv.vp + pv.view.vfore * d
    maxdist = np.full(x.shape[0], pv._aft_limit())
    maxdist[outside] = -1.0
    directions, _ = _normalize_rows(d)
    return origins, directions, maxdist


def _cylindrical_rays(pv: PreparedView, x, y):
    angle = x * math.radians(pv.view.horiz)
    d = pv._combine(np.cos(angle), np.sin(angle), y)
    origins = pv.vp + pv.view.vfore * d
    directions, length = _normalize_rows(d)
    return origins, directions, pv._aft_limit(length)


def _angular_rays(pv: PreparedView, x, y):
    x = x * (pv.view.horiz / 180.0)
    y = y * (pv.view.vert / 180.0)
    r2 = x * x + y * y
    outside = r2 > 1.0
    r = np.sqrt(np.minimum(r2, 1.0))
    z = np.cos(np.pi * r)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(r <= FTINY, np.pi, np.sqrt(np.maximum(1.0 - z * z, 0.0)) / r)
    d = pv._combine(z, x * scale, y * scale)
    origins = pv.vp + pv.view.vfore * d
    maxdist = np.full(x.shape[0], pv._aft_limit())
    maxdist[outside] = -1.0
    directions, _ = _normalize_rows(d)
    return origins, directions, maxdist


def _planispheric_rays(pv: PreparedView, x, y):
    x = x * math.sqrt(pv.hn2)
    y = y * math.sqrt(pv.vn2)
    r2 = x * x + y * y
    z = (1.0 - r2) / (1.0 + r2)
    d = pv._combine(z, x * (1.0 + z), y * (1.0 + z))
    origins = pv.vp + pv.view.vfore * d
    directions, _ = _normalize_rows(d)
    return origins, directions, np.full(x.shape[0], pv._aft_limit())


_RAY_MAKERS = {
    "l": _parallel_rays,
    "v": _perspective_rays,
    "h": _hemispherical_rays,
    "c": _cylindrical_rays,
    "a": _angular_rays,
    "s": _planispheric_rays,
}


def fit_resolution(aspect: float, xres: int, yres: int, pixel_aspect: float) -> tuple[int, int, float]:
    """Radiance's normaspect(): fit the resolution (or the pixel aspect) to the view's aspect.

    With pixel_aspect > 0 the larger of xres/yres is reduced so pixels have that aspect (rpict's
    -pa); with pixel_aspect 0 the resolution is kept and the pixel aspect computed. Returns
    (xres, yres, pixel_aspect).
    """
    if pixel_aspect <= FTINY:
        return xres, yres, aspect * xres / yres
    if aspect * xres > pixel_aspect * yres:
        xres = int(yres / aspect * pixel_aspect + 0.5)
    else:
        yres = int(xres * aspect / pixel_aspect + 0.5)
    return xres, yres, pixel_aspect


def parse_view_words(words: list[str], view: View | None = None) -> View:
    """A View from a list of view options only (e.g. the API's ``view="-vf camera.vp"``)."""
    view = (view or View()).copy()
    i = 0
    while i < len(words):
        used = view.apply_option(words, i)
        if not used:
            raise UsageError(f"'{words[i]}' is not a view option")
        i += used
    return view


