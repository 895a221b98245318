"""Argument-count rules of every primitive type (doc/ray.html, Radiance's own checks)."""

from __future__ import annotations

import pytest

from pyrad.errors import SceneError
from pyrad.scene import types as T
from pyrad.scene.primitive import Primitive

# Every type name of Radiance's otypes.h (INIT_OTYPE) must be known.
RADIANCE_TYPES = """polygon cone sphere texfunc ring cylinder instance cup bubble tube mesh alias
plastic metal glass trans dielectric plastic2 metal2 trans2 interface plasfunc metfunc brightfunc
brightdata brighttext colorpict glow source light illum spotlight mist mirror transfunc BRTDfunc
BSDF aBSDF plasdata metdata transdata colorfunc antimatter colordata colortext texdata mixfunc
mixdata mixtext mixpict prism1 prism2 ashik2""".split()

KINDS = {"polygon": T.SURFACE, "instance": T.VOLUME, "mesh": T.VOLUME, "plastic": T.MATERIAL,
         "light": T.MATERIAL, "texfunc": T.TEXTURE, "texdata": T.TEXTURE,
         "colorpict": T.PATTERN, "brightfunc": T.PATTERN, "mixfunc": T.MIXTURE,
         "mixtext": T.MIXTURE, "alias": T.ALIAS, "source": T.SURFACE, "antimatter": T.MATERIAL}


def prim(type_, strings=(), reals=(), ints=()):
    return Primitive("void", type_, "x", tuple(strings), tuple(ints), tuple(reals), "a.rad", 7)


PYRAD_TYPES = {"probeseq", "probesource"}      # pyrad's own types, beyond Radiance's


def test_every_radiance_type_is_registered():
    assert sorted(RADIANCE_TYPES) == sorted(set(T.TYPES) - PYRAD_TYPES)
    assert len(RADIANCE_TYPES) == 53          # NUMOTYPE in otypes.h


@pytest.mark.parametrize("name,kind", sorted(KINDS.items()))
def test_kinds(name, kind):
    assert T.TYPES[name].kind == kind


@pytest.mark.parametrize("type_,strings,reals", [
    ("sphere", 0, 4), ("bubble", 0, 4), ("source", 0, 4), ("polygon", 0, 9), ("polygon", 0, 12),
    ("cone", 0, 8), ("cup", 0, 8), ("ring", 0, 8), ("cylinder", 0, 7), ("tube", 0, 7),
    ("plastic", 0, 5), ("metal", 0, 5), ("trans", 0, 7), ("light", 0, 3), ("glow", 0, 4),
    ("spotlight", 0, 7), ("illum", 0, 3), ("illum", 1, 3), ("mirror", 1, 3), ("mirror", 0, 3),
    ("dielectric", 0, 5), ("interface", 0, 8), ("glass", 0, 3), ("glass", 0, 4),
    ("plastic2", 4, 6), ("metal2", 5, 6), ("trans2", 4, 8), ("ashik2", 4, 8),
    ("plasfunc", 2, 4), ("transfunc", 2, 6), ("BRTDfunc", 10, 9), ("plasdata", 4, 4),
    ("transdata", 4, 6), ("BSDF", 6, 0), ("BSDF", 6, 9), ("aBSDF", 5, 3), ("mist", 0, 0),
    ("mist", 2, 7), ("antimatter", 1, 0), ("prism1", 5, 0), ("prism2", 9, 2),
    ("texfunc", 4, 0), ("texdata", 8, 0), ("colorfunc", 4, 2), ("brightfunc", 2, 0),
    ("colordata", 8, 0), ("brightdata", 4, 0), ("colorpict", 7, 0), ("colortext", 2, 15),
    ("brighttext", 2, 11), ("mixfunc", 4, 0), ("mixdata", 6, 0), ("mixpict", 7, 0),
    ("mixtext", 4, 9), ("instance", 1, 0), ("mesh", 3, 0), ("alias", 1, 0),
])
def test_accepted_counts(type_, strings, reals):
    T.check_arguments(prim(type_, ["s"] * strings, [1.0] * reals))


@pytest.mark.parametrize("type_,strings,reals,message", [
    ("plastic", 0, 4, "plastic needs 5 real arguments, got 4"),
    ("light", 0, 4, "light needs 3 real arguments, got 4"),
    ("glow", 0, 3, "glow needs 4 real arguments, got 3"),
    ("dielectric", 0, 4, "dielectric needs 5 real arguments, got 4"),
    ("sphere", 0, 3, "sphere needs 4 real arguments, got 3"),
    ("polygon", 0, 10, "polygon needs a multiple of 3 (at least 9) real arguments, got 10"),
    ("polygon", 0, 6, "polygon needs a multiple of 3 (at least 9) real arguments, got 6"),
    ("glass", 0, 5, "glass needs 3 or 4 real arguments, got 5"),
    ("colorpict", 5, 0, "colorpict needs at least 7 string arguments, got 5"),
    ("plastic2", 3, 6, "plastic2 needs at least 4 string arguments, got 3"),
    ("mirror", 2, 3, "mirror needs 0 or 1 string arguments, got 2"),
    ("BSDF", 6, 4, "BSDF needs 0, 3, 6 or 9 real arguments, got 4"),
    ("mist", 0, 8, "mist needs 0, 3, 6 or 7 real arguments, got 8"),
    ("antimatter", 0, 0, "antimatter needs 1 to 511 string arguments, got 0"),
    ("colortext", 2, 14, "colortext needs at least 15 real arguments, got 14"),
    ("cylinder", 0, 8, "cylinder needs 7 real arguments, got 8"),
    ("instance", 0, 0, "instance needs at least 1 string argument, got 0"),
])
def test_rejected_counts_name_file_line_and_rule(type_, strings, reals, message):
    with pytest.raises(SceneError) as err:
        T.check_arguments(prim(type_, ["s"] * strings, [1.0] * reals))
    assert str(err.value).startswith(f"a.rad:7: {message}")


def test_integer_arguments_rejected():
    with pytest.raises(SceneError, match=r"a.rad:7: plastic takes no integer arguments, got 1"):
        T.check_arguments(prim("plastic", [], [1.0] * 5, ints=[3]))


def test_unknown_type_named():
    with pytest.raises(SceneError, match=r"a.rad:7: unknown type 'plastik'"):
        T.check_arguments(prim("plastik"))


def test_documented_but_not_enforced_counts_warn(capsys):
    # Radiance's sphere ignores string arguments and mist takes up to 7 reals: warn, not fail.
    T.check_arguments(prim("sphere", ["s"], [1.0] * 4))
    T.check_arguments(prim("mist", [], [1.0] * 4))
    err = capsys.readouterr().err
    assert "sphere needs 0 string arguments, got 1" in err
    assert "mist needs 0, 3, 6 or 7 real arguments, got 4" in err


def test_implementations_attach_to_their_types():
    from pyrad.materials.normal import NormalMaterial
    from pyrad.render.plugins import implementation
    assert implementation("plastic") is NormalMaterial is T.TYPES["metal"].impl
    assert implementation("plastic2") is None          # declared, not rendered


def test_implements_refuses_unknown_and_second_implementations():
    with pytest.raises(ValueError, match="not a type"):
        T.implements("plastik")(object)
    from pyrad.render.plugins import load_implementations
    load_implementations()
    with pytest.raises(ValueError, match="already implemented"):
        T.implements("plastic")(object)


def test_flags_follow_radiance():
    """otspecial.h's istransp() as initotypes.c sets it, otypes.h's T_L and T_LV."""
    transparent = {n for n, t in T.TYPES.items() if t.transparent}
    assert transparent == {"trans", "trans2", "dielectric", "interface", "mist", "glass",
                           "aBSDF"}
    assert {n for n, t in T.TYPES.items() if t.light} == {"light", "glow", "spotlight",
                                                          "illum"}
    assert {n for n, t in T.TYPES.items() if t.virtual_light} == {"mirror", "prism1",
                                                                  "prism2"}
    assert all(T.TYPES[n].function for n in ("colorpict", "brightdata", "texfunc"))
    assert not any(T.TYPES[n].function for n in ("plastic", "colortext", "instance"))
