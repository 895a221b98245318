"""genworm: a tube of varying radius along a parametric curve (src/gen/genworm.c).

The curve (x(t), y(t), z(t)) and radius r(t), 0 <= t <= 1, are .cal expressions of t.  At each of
the nseg+1 joints t = i/nseg there is a sphere ``name.s<i>``; between joints a cylinder
``name.c<i>`` when the radii agree (within 1e-6), otherwise a cone whose ends are moved along the
axis and shrunk so the cone touches both spheres tangentially, as Radiance computes it.
All joints are evaluated at once: the .cal functions are called with an array of t.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from pyrad.errors import PyradError, UsageError
from pyrad.scene.primitive import Primitive
from pyrad.scene.reading import SceneReader

_FTINY = 1e-6
# Names the curve functions get; the backquote keeps them out of the user's name space,
# as Radiance's X`SYS` does.
_FUNCS = ("X`SYS`", "Y`SYS`", "Z`SYS`", "R`SYS`")

# Radiance's genworm defines these spline helpers of 5 arguments (4 control values, then t).
_SPLINES = """
hermite(p0,p1,r0,r1,t) = p0*((2*t-3)*t*t+1) + p1*(-2*t+3)*t*t + r0*((t-2)*t+1)*t + r1*(t-1)*t*t;
bezier(p0,p1,p2,p3,t) = p0*(1+t*(-3+t*(3-t))) + p1*3*t*(1+t*(-2+t)) + p2*3*t*t*(1-t) + p3*t*t*t;
bspline(pm,p0,p1,p2,t) = pm*(1/6+t*(-1/2+t*(1/2-1/6*t))) + p0*(2/3+t*t*(-1+1/2*t))
    + p1*(1/6+t*(1/2+t*(1/2-1/2*t))) + p2*(1/6*t*t*t);
"""


def make_context(exprs: Sequence[tuple[str, str]] = ()):
    """A CalContext with genworm's helpers, then -e expressions and -f files in order
    (``exprs`` holds ("-e", text) and ("-f", path) pairs)."""
    from pyrad.cal import CalContext  # the .cal engine (pyrad/cal)
    from pyrad.searchpath import find_file

    ctx = CalContext()
    # genworm's own curves replace rayinit.cal's (Radiance's genworm has no rayinit.cal)
    ctx.load_text(_SPLINES, filename="<genworm>", warn_redefinitions=False)
    for kind, value in exprs:
        if kind == "-e":
            ctx.load_text(value, filename="<genworm -e>")
        else:
            path = find_file(value)
            if path is None:
                raise PyradError(f"genworm: cannot find file '{value}'")
            ctx.load_file(str(path))
    return ctx


def _evaluate(ctx, func: str, t: np.ndarray) -> np.ndarray:
    values = np.broadcast_to(np.asarray(ctx.call(func, [t]), dtype=float), t.shape)
    return np.array(values)


def count_segments(ctx, expr: str) -> int:
    """nseg is itself an expression (genworm rounds its value to the nearest integer)."""
    ctx.load_text(f"N`SYS`(t)={expr};", filename="<genworm nseg>")
    value = float(np.asarray(ctx.call("N`SYS`", [np.zeros(1)]), dtype=float).ravel()[0])
    if not np.isfinite(value) or int(value + 0.5) <= 0:
        raise UsageError(f"genworm: the number of segments '{expr}' must be positive")
    return int(value + 0.5)


def genworm(material: str, name: str, x: str, y: str, z: str, r: str, nseg: str,
            exprs: Sequence[tuple[str, str]] = ()) -> list[Primitive]:
    """The primitives of ``genworm material name x(t) y(t) z(t) r(t) nseg [-e expr] [-f file]``."""
    ctx = make_context(exprs)
    for func, label, body in zip(_FUNCS, ("x(t)", "y(t)", "z(t)", "r(t)"), (x, y, z, r)):
        ctx.load_text(f"{func}(t)={body};", filename=f"<genworm {label}>")
    n = count_segments(ctx, nseg)
    t = np.arange(n + 1) / n
    points = np.stack([_evaluate(ctx, f, t) for f in _FUNCS[:3]], axis=1)
    radii = _evaluate(ctx, _FUNCS[3], t)
    _check(points, radii, t)
    return worm_primitives(material, name, points, radii)


def _check(points: np.ndarray, radii: np.ndarray, t: np.ndarray) -> None:
    bad = ~np.isfinite(points).all(axis=1) | ~np.isfinite(radii)
    if bad.any():
        raise PyradError(f"genworm: the curve or radius is not a finite number at t={t[bad][0]:g}")
    if (radii < 0).any():
        k = int(np.argmax(radii < 0))
        raise PyradError(f"genworm: negative radius {radii[k]:g} at t={t[k]:g}")
    step = np.einsum("ij,ij->i", np.diff(points, axis=0), np.diff(points, axis=0))
    cones = np.abs(np.diff(radii)) > _FTINY
    if (cones & (step == 0)).any():
        k = int(np.argmax(cones & (step == 0))) + 1
        raise PyradError(f"genworm: the radius changes while the curve stands still at t={t[k]:g}")


def worm_primitives(material: str, name: str, points: np.ndarray,
                    radii: np.ndarray) -> list[Primitive]:
    """Spheres at the joints, cylinders or cones between them (joint i follows segment i)."""
    p0, p1 = points[:-1], points[1:]
    r0, r1 = radii[:-1], radii[1:]
    delta = p1 - p0
    dist2 = np.einsum("ij,ij->i", delta, delta)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(dist2 > 0, (r0 - r1) / np.where(dist2 > 0, dist2, 1.0), 0.0)
    end0 = p0 + (f * r0)[:, None] * delta
    end1 = p1 + (f * r1)[:, None] * delta
    shrink = 1.0 - (r0 - r1) * f
    shrink = np.where(shrink <= 0.0, 0.0, np.sqrt(np.maximum(shrink, 0.0)))
    is_cylinder = (r0 <= r1 + _FTINY) & (r0 >= r1 - _FTINY)
    pts, rads = points.tolist(), radii.tolist()
    cone_args = np.column_stack([end0, end1, shrink * r0, shrink * r1]).tolist()
    prims = [Primitive(material, "sphere", f"{name}.s0", (), (), (*pts[0], rads[0]))]
    for i in range(1, len(pts)):
        if is_cylinder[i - 1]:
            prims.append(Primitive(material, "cylinder", f"{name}.c{i}", (), (),
                                   (*pts[i - 1], *pts[i], rads[i])))
        else:
            prims.append(Primitive(material, "cone", f"{name}.c{i}", (), (),
                                   tuple(cone_args[i - 1])))
        prims.append(Primitive(material, "sphere", f"{name}.s{i}", (), (), (*pts[i], rads[i])))
    return prims


_USAGE = "usage: genworm material name x(t) y(t) z(t) r(t) nseg [-e expr] [-f file]"


def generate(argv: list[str], input: list[Primitive] | None = None,
             reader: SceneReader | None = None) -> list[Primitive]:
    """The primitives of ``genworm ARGV`` (``argv`` without the program name); the -f files
    are .cal files, found on the RAYPATH, so no scene reader is needed."""
    if len(argv) < 7:
        raise UsageError(_USAGE)
    definitions = []
    rest = argv[7:]
    i = 0
    while i < len(rest):
        if rest[i] not in ("-e", "-f"):
            raise UsageError(f"genworm: unexpected argument '{rest[i]}'\n{_USAGE}")
        if i + 1 >= len(rest):
            raise UsageError(f"option {rest[i]} needs a value")
        definitions.append((rest[i], rest[i + 1]))
        i += 2
    return genworm(*argv[:7], exprs=definitions)
