"""Every primitive type of Radiance's scene language, with its kind and argument rules.

The registry ``TYPES`` maps a type name (``"plastic"``, ``"polygon"``, ...) to a ``TypeInfo``:
everything pyrad knows about the type. Its kind (surface, material, pattern, texture, mixture,
volume or alias, as otypes.h classifies it), the rules for its three argument counts, the
positions of its string arguments that name files or other modifiers, Radiance's flags (light
source, virtual source, function or data, transparent, flips its surface to face the ray), and
its implementation: the renderer's model factory, attached by the module that implements the
type (``@implements("plastic", "metal")``; pyrad.render.plugins imports those modules). The
reader, oconv, xform, the integrator, the sources, the ambient cache and rtrace's output all read
this one table, as Radiance's code reads otypes.h and initotypes.c.

The counts follow doc/ray.html and, where they differ, what Radiance's code actually does
(src/rt/*.c, src/common/face.c, cone.c): a count Radiance rejects is a SceneError with the
primitive's file:line and the rule ("plastic needs 5 real arguments, got 4"); a count Radiance
accepts silently although ray.html documents another one (a sphere with string arguments, mist
with 4 reals) is a warning. No type takes integer arguments (Radiance is built without IARGS).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

from pyrad.diagnostics import warn
from pyrad.errors import SceneError
from pyrad.scene.primitive import Primitive

SURFACE = "surface"
MATERIAL = "material"
PATTERN = "pattern"
TEXTURE = "texture"
MIXTURE = "mixture"
VOLUME = "volume"  # instance and mesh: compound surfaces from another file
ALIAS = "alias"

MODIFIER_KINDS = frozenset({MATERIAL, PATTERN, TEXTURE, MIXTURE, ALIAS})
MAXSET = 511  # Radiance's maximum object set size (antimatter's modifier list)


@dataclass(frozen=True)
class Count:
    """An argument-count rule: ``accepts`` is what Radiance takes, ``documented`` what ray.html
    shows (defaults to ``accepts``); ``text`` describes the documented rule for messages."""

    accepts: Callable[[int], bool]
    text: str
    documented: Callable[[int], bool] | None = None

    def check(self, n: int) -> str | None:
        """None when fine, 'error' when Radiance rejects n, 'warning' when only undocumented."""
        if not self.accepts(n):
            return "error"
        if self.documented is not None and not self.documented(n):
            return "warning"
        return None


def exactly(n: int) -> Count:
    return Count(lambda k: k == n, str(n))


def at_least(n: int) -> Count:
    return Count(lambda k: k >= n, f"at least {n}")


def one_of(*values: int) -> Count:
    words = ", ".join(map(str, values[:-1])) + f" or {values[-1]}"
    return Count(lambda k: k in values, words)


def between(lo: int, hi: int) -> Count:
    return Count(lambda k: lo <= k <= hi, f"{lo} to {hi}")


def lenient(documented: Count, accepted: Callable[[int], bool] = lambda k: True) -> Count:
    """Radiance accepts more than it documents: violations of ``documented`` only warn."""
    return Count(accepted, documented.text, documented.accepts)


ANY = Count(lambda k: True, "any number of")
POLYGON_REALS = Count(lambda k: k >= 9 and k % 3 == 0, "a multiple of 3 (at least 9)")
NONE = exactly(0)
NONE_DOCUMENTED = lenient(exactly(0))  # ray.html says 0; Radiance ignores extras


@dataclass
class TypeInfo:
    """One primitive type.

    ``file_args``: string positions naming files, as (position, role) with role one of 'cal',
    'data', 'picture', 'font', 'text', 'bsdf', 'octree', 'mesh', 'sequence', 'strength'; a
    'cal' argument of '.' means no file. ``modifier_args``: string positions naming other modifiers ('void'
    allowed); the value ``"all"`` means every string (antimatter). ``text_arg``: position of
    a text file that is a file only when it is the last string (colortext 'fontfile
    textfile').

    Flags, as Radiance's otypes.h and otspecial.h set them: ``light`` (T_L: a light source
    material), ``virtual_light`` (T_LV: mirror and prisms make virtual sources), ``function``
    (T_F, T_D or T_I: .cal functions, data or a picture, so xform appends its transform to
    the strings), ``transparent`` (T_TRANSP: istransp(), rays may pass through), and
    ``flips_surface`` (the material turns the surface to face the ray before shading,
    flipsurface in normal.c and its kin). ``impl``: the renderer's factory(record, ctx) ->
    model (pyrad.render.context), None until a module implements the type."""

    name: str
    kind: str
    strings: Count = NONE_DOCUMENTED
    reals: Count = NONE_DOCUMENTED
    light: bool = False
    file_args: tuple[tuple[int, str], ...] = ()
    modifier_args: tuple[int, ...] | str = ()
    text_arg: int | None = None
    virtual_light: bool = False
    function: bool = False
    transparent: bool = False
    flips_surface: bool = False
    impl: Any = field(default=None, compare=False)

    @property
    def is_surface(self) -> bool:
        return self.kind == SURFACE

    @property
    def is_modifier(self) -> bool:
        return self.kind in MODIFIER_KINDS


TYPES: dict[str, TypeInfo] = {}


def register(info: TypeInfo) -> TypeInfo:
    """Add (or replace) a type in the registry."""
    TYPES[info.name] = info
    return info


def implements(*type_names: str):
    """Class or function decorator: the renderer's factory(record, ctx) -> model for these
    types. A module of pyrad/materials or pyrad/patterns that uses it is all it takes to
    render a type (pyrad.render.plugins finds the module)."""
    def attach(factory):
        for name in type_names:
            info = TYPES.get(name)
            if info is None:
                raise ValueError(f"implements({name!r}): not a type of the scene language")
            if info.impl is not None and info.impl is not factory:
                raise ValueError(f"implements({name!r}): already implemented by {info.impl}")
            info.impl = factory
        return factory
    return attach


def _surface(name: str, reals: Count) -> None:
    register(TypeInfo(name, SURFACE, reals=reals))


for _name in ("sphere", "bubble", "source"):
    _surface(_name, exactly(4))
_surface("polygon", POLYGON_REALS)
for _name in ("cone", "cup", "ring"):
    _surface(_name, exactly(8))
for _name in ("cylinder", "tube"):
    _surface(_name, exactly(7))
register(TypeInfo("instance", VOLUME, strings=at_least(1), file_args=((0, "octree"),)))
register(TypeInfo("mesh", VOLUME, strings=at_least(1), file_args=((0, "mesh"),)))
register(TypeInfo(ALIAS, ALIAS, strings=exactly(1)))


def _material(name: str, strings: Count = NONE_DOCUMENTED, reals: Count = NONE_DOCUMENTED,
              **extra: Any) -> None:
    register(TypeInfo(name, MATERIAL, strings=strings, reals=reals, **extra))


_material("plastic", reals=exactly(5))
_material("metal", reals=exactly(5))
_material("trans", reals=exactly(7))
_material("dielectric", reals=exactly(5))
_material("interface", reals=exactly(8))
_material("glass", reals=one_of(3, 4))
_material("light", reals=exactly(3), light=True)
_material("glow", reals=exactly(4), light=True)
_material("spotlight", reals=exactly(7), light=True)
_material("illum", strings=lenient(one_of(0, 1)), reals=exactly(3), light=True,
          modifier_args=(0,))
_material("mirror", strings=one_of(0, 1), reals=exactly(3), modifier_args=(0,))
# mist: source names, then 0|3|6|7 reals; Radiance rejects only more than 7.
_material("mist", strings=ANY, reals=lenient(one_of(0, 3, 6, 7), lambda k: k <= 7))
_material("antimatter", strings=between(1, MAXSET), modifier_args="all")
for _name in ("plastic2", "metal2"):
    _material(_name, strings=at_least(4), reals=exactly(6), file_args=((3, "cal"),))
_material("trans2", strings=at_least(4), reals=exactly(8), file_args=((3, "cal"),))
_material("ashik2", strings=at_least(4), reals=exactly(8), file_args=((3, "cal"),))
for _name in ("plasfunc", "metfunc"):
    _material(_name, strings=at_least(2), reals=at_least(4), file_args=((1, "cal"),))
_material("transfunc", strings=at_least(2), reals=at_least(6), file_args=((1, "cal"),))
_material("BRTDfunc", strings=at_least(10), reals=at_least(9), file_args=((9, "cal"),))
for _name in ("plasdata", "metdata"):
    _material(_name, strings=at_least(4), reals=at_least(4),
              file_args=((1, "data"), (2, "cal")))
_material("transdata", strings=at_least(4), reals=at_least(6),
          file_args=((1, "data"), (2, "cal")))
_material("BSDF", strings=at_least(6), reals=one_of(0, 3, 6, 9),
          file_args=((1, "bsdf"), (5, "cal")))
_material("aBSDF", strings=at_least(5), reals=one_of(0, 3, 6, 9),
          file_args=((0, "bsdf"), (4, "cal")))
_material("prism1", strings=at_least(5), reals=ANY, file_args=((4, "cal"),))
_material("prism2", strings=at_least(9), reals=ANY, file_args=((8, "cal"),))


def _modifier(kind: str, name: str, strings: Count, reals: Count = ANY, **extra: Any) -> None:
    register(TypeInfo(name, kind, strings=strings, reals=reals, **extra))


_modifier(TEXTURE, "texfunc", at_least(4), file_args=((3, "cal"),))
_modifier(TEXTURE, "texdata", at_least(8),
          file_args=((3, "data"), (4, "data"), (5, "data"), (6, "cal")))
_modifier(PATTERN, "colorfunc", at_least(4), file_args=((3, "cal"),))
_modifier(PATTERN, "brightfunc", at_least(2), file_args=((1, "cal"),))
_modifier(PATTERN, "colordata", at_least(8),
          file_args=((3, "data"), (4, "data"), (5, "data"), (6, "cal")))
_modifier(PATTERN, "brightdata", at_least(4), file_args=((1, "data"), (2, "cal")))
_modifier(PATTERN, "colorpict", at_least(7), file_args=((3, "picture"), (4, "cal")))
# pyrad's own: a sequence of light probes along a path (pyrad/patterns/probeseq.py)
_modifier(PATTERN, "probeseq", at_least(7), exactly(1), file_args=((3, "sequence"), (4, "cal")))
# pyrad's own: a distant source's strength along a probe path (pyrad/patterns/probesource.py)
_modifier(PATTERN, "probesource", at_least(1), exactly(3), file_args=((0, "strength"),))
_modifier(PATTERN, "colortext", at_least(2), at_least(15), file_args=((0, "font"),),
          text_arg=1)
_modifier(PATTERN, "brighttext", at_least(2), at_least(11), file_args=((0, "font"),),
          text_arg=1)
_modifier(MIXTURE, "mixfunc", at_least(4), file_args=((3, "cal"),), modifier_args=(0, 1))
_modifier(MIXTURE, "mixdata", at_least(6), file_args=((3, "data"), (4, "cal")),
          modifier_args=(0, 1))
_modifier(MIXTURE, "mixpict", at_least(7), file_args=((3, "picture"), (4, "cal")),
          modifier_args=(0, 1))
_modifier(MIXTURE, "mixtext", at_least(4), at_least(9), file_args=((2, "font"),),
          text_arg=3, modifier_args=(0, 1))



def _flag(flag: str, *names: str) -> None:
    for name in names:
        setattr(TYPES[name], flag, True)


# Radiance's flags: otypes.h's INIT_OTYPE (T_LV; T_F, T_D, T_I: hasfunc), otspecial.h's
# T_TRANSP as initotypes.c sets it (transfunc and transdata are T_OPAQUE there), and the
# materials whose shading calls flipsurface (normal.c, aniso.c, ashikhmin.c, glass.c,
# m_brdf.c, m_bsdf.c).
_flag("virtual_light", "mirror", "prism1", "prism2")
_flag("function", "texfunc", "texdata", "plastic2", "metal2", "trans2", "plasfunc", "metfunc",
      "brightfunc", "brightdata", "colorpict", "transfunc", "BRTDfunc", "BSDF", "aBSDF",
      "plasdata", "metdata", "transdata", "colorfunc", "colordata", "mixfunc", "mixdata",
      "mixpict", "prism1", "prism2", "ashik2", "probeseq", "probesource")
_flag("transparent", "trans", "trans2", "dielectric", "interface", "mist", "glass", "aBSDF")
_flag("flips_surface", "plastic", "metal", "trans", "plastic2", "metal2", "trans2", "ashik2",
      "glass", "BRTDfunc", "plasfunc", "metfunc", "transfunc", "plasdata", "metdata",
      "transdata", "BSDF", "aBSDF")

def type_info(prim: Primitive) -> TypeInfo:
    """The TypeInfo of a primitive's type; an unknown type is a SceneError naming it."""
    info = TYPES.get(prim.type)
    if info is None:
        raise SceneError(f"unknown type '{prim.type}' of primitive '{prim.name}'",
                         prim.file, prim.line)
    return info


def _plural(word: str, count: Count) -> str:
    singular = count.text in ("1", "at least 1")
    return f"{word} argument" + ("" if singular else "s")


def check_arguments(prim: Primitive, info: TypeInfo | None = None) -> TypeInfo:
    """Check a primitive's argument counts against its type's rules; return the TypeInfo."""
    info = info or type_info(prim)
    if prim.ints:
        raise SceneError(f"{prim.type} takes no integer arguments, got {len(prim.ints)}",
                         prim.file, prim.line)
    for word, count, args in (("string", info.strings, prim.strings),
                              ("real", info.reals, prim.reals)):
        verdict = count.check(len(args))
        if verdict is None:
            continue
        message = (f"{prim.type} needs {count.text} {_plural(word, count)}, got {len(args)}"
                   f" ('{prim.name}')")
        if verdict == "error":
            raise SceneError(message, prim.file, prim.line)
        warn(f"{prim.where()}: {message}; Radiance accepts it, so pyrad does too")
    return info
