"""What `rtrace -o SPEC` prints for each ray, and the -f output encodings.

Radiance's rtrace (src/rt/rtrace.c, setrtoutput and the oput* functions) prints, for each input
ray and in the order of the letters of SPEC:

  o origin   d direction (unit)   v value   V contribution (= v for the input ray itself)
  w weight (1 for an input ray)   W coefficient (1 1 1 for an input ray)
  l effective length (Radiance's raydistance)   L distance to the first hit   c (u,v)
  p hit point   n normal with texture perturbation, oriented as the material left it
  N unperturbed normal (Radiance's orientation)   s surface   m modifier   M material   ~ "~"

Geometry comes from the first intersection (Tracer.nearest, then the distant sources for
rays that hit nothing), exactly as Radiance's localhit/sourcehit find it, so it does not
depend on the materials. Letters that need the whole ray tree (t T: ray-tree output; r R x X:
the mirrored/unmirrored split, which Radiance's materials record ray by ray and pyrad's
breadth-first integrator does not keep) are rejected with a message naming them.

What Radiance prints where nothing was hit is kept: distance 1e10 (FHUGE), the origin as the
point (or the point at the -ld limit for a clipped ray), zero normals and '*' for names; a
distant source gives its own names, the normal -direction and distance 1e10.

Encodings: ascii (``%e`` and a tab after every value, names followed by a tab, a newline per
ray), float and double binary (names stay text, as Radiance's fputs writes them), and RGBE
colour (-ffc, only with -ov). Rows are formatted a whole batch at a time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pyrad.errors import PyradError, UsageError
from pyrad.render.interaction import Shading, raynormal
from pyrad.render.rays import RayBatch
from pyrad.scene.chains import find_material
from pyrad.scene.types import TEXTURE, TYPES

FHUGE = 1e10
FTINY = 1e-6
VOIDID = "void"

# How many numbers each letter contributes (Radiance's NCOMP); names count one, '~' none.
COMPONENTS = {"o": 3, "d": 3, "v": 3, "V": 3, "w": 1, "W": 3, "l": 1, "L": 1, "c": 2,
              "p": 3, "n": 3, "N": 3, "s": 1, "m": 1, "M": 1, "~": 0}
NAME_LETTERS = "smM"
# Letters that make Radiance evaluate the ray rather than only cast it (castonly = 0).
EVALUATED = set("vVWlnrRxXtT")
REJECTED = {
    "t": "ray-tree output (-o...t) is not supported by pyrad (it traces breadth first)",
    "T": "ray-tree output with source rays (-o...T) is not supported by pyrad",
    "r": "-or (mirrored contribution) is not supported: pyrad does not split mirror paths",
    "R": "-oR (mirrored ray length) is not supported: pyrad does not split mirror paths",
    "x": "-ox (unmirrored contribution) is not supported: pyrad does not split mirror paths",
    "X": "-oX (unmirrored ray length) is not supported: pyrad does not split mirror paths",
}
LIGHT_MATERIALS = {"light", "glow", "spotlight"}
NORMAL_MATERIALS = {"plastic", "metal"}
MISS, LOCAL, DISTANT, CLIPPED, IRRADIANCE_POINT = 0, 1, 2, 3, 4


def parse_output_spec(spec: str) -> str:
    """Check an -o spec letter by letter; returns it unchanged."""
    if not spec:
        raise UsageError("empty output specification (-o)")
    for letter in spec:
        if letter in REJECTED:
            raise UsageError(f"output letter '{letter}': {REJECTED[letter]}")
        if letter not in COMPONENTS:
            raise UsageError(f"unrecognized output option '{letter}' (-o{spec})")
    return spec


def component_count(spec: str) -> int:
    return sum(COMPONENTS[c] for c in spec)


def cast_only(spec: str) -> bool:
    """Radiance's castonly: no letter needs the ray evaluated."""
    return not (set(spec) & EVALUATED)


# ----- the first intersection -------------------------------------------------------------------

@dataclass
class FirstHit:
    """The first surface each ray meets, as Radiance's raycast/raytrace leave the RAY."""

    kind: np.ndarray        # MISS, LOCAL, DISTANT, CLIPPED, IRRADIANCE_POINT
    t: np.ndarray           # Radiance's rot (FHUGE where nothing was hit)
    point: np.ndarray       # rop
    normal: np.ndarray      # ron, unperturbed (zero where ro is NULL)
    surface: np.ndarray     # surface index (-1: none)

    def subset(self, index) -> "FirstHit":
        return FirstHit(self.kind[index], self.t[index], self.point[index],
                        self.normal[index], self.surface[index])

    @classmethod
    def nothing(cls, origin: np.ndarray) -> "FirstHit":
        n = len(origin)
        return cls(np.full(n, MISS, np.int8), np.full(n, FHUGE), np.array(origin, np.float64),
                   np.zeros((n, 3)), np.full(n, -1, np.int64))


def first_hit(ctx, origin: np.ndarray, direction: np.ndarray, tmax: np.ndarray) -> FirstHit:
    """Nearest local hit, else the distant source seen, else nothing (or clipped by -ld)."""

    result = FirstHit.nothing(origin)
    hits = ctx.tracer.nearest(origin, direction, tmax)
    local = hits.hit
    result.kind[local] = LOCAL
    result.t[local] = hits.t[local]
    result.point[local] = hits.point[local]
    result.normal[local] = hits.normal[local]
    result.surface[local] = hits.surface[local]
    limited = np.isfinite(tmax)
    clipped = ~local & limited
    # Radiance: a ray with a distance limit meets the aft clipping plane, not distant sources;
    # rop stays at the limit.
    result.kind[clipped] = CLIPPED
    result.point[clipped] = origin[clipped] + tmax[clipped, None] * direction[clipped]
    free = np.flatnonzero(~local & ~limited)
    if len(free):
        seen = ctx.sources.distant_hit(RayBatch.primary(origin[free], direction[free]))
        rows = free[seen >= 0]
        result.kind[rows] = DISTANT
        result.surface[rows] = seen[seen >= 0]
        result.normal[rows] = -direction[rows]
    return result


# ----- modifier chains -------------------------------------------------------------------------

def material_name(scene, material: int) -> str:
    if material < 0:
        return VOIDID
    record = scene.modifiers[material]
    # an alias of a material names the original (findmaterial follows the alias)
    if record.alias_of is not None:
        return scene.modifiers[record.alias_of].name
    return record.name


def _surface_modifiers(scene, surface: np.ndarray) -> np.ndarray:
    mods = np.full(len(surface), -1, np.int64)
    has = surface >= 0
    mods[has] = scene.arrays["surface_modifier"][surface[has]]
    return mods


def name_column(ctx, hit: FirstHit, letter: str) -> np.ndarray:
    """Names (s, m, M) of each row's first hit, each followed by a tab; '*' where none."""
    scene = ctx.scene
    out = np.full(len(hit.kind), "*\t", dtype=object)
    surface = hit.surface
    rows = np.flatnonzero(surface >= 0)
    if not len(rows):
        return out
    unique, inverse = np.unique(surface[rows], return_inverse=True)
    names = []
    for s in unique.tolist():          # one name per distinct surface, not per ray
        modifier = int(scene.arrays["surface_modifier"][s])
        if letter == "s":
            names.append(scene.surface_name(s))
        elif letter == "m":
            names.append(scene.modifiers[modifier].name if modifier >= 0 else VOIDID)
        else:
            names.append(material_name(scene, find_material(scene.modifiers, modifier)))
    table = np.array([f"{name}\t" for name in names], dtype=object)
    out[rows] = table[inverse]
    return out


# ----- perturbed normal (-on) ------------------------------------------------------------------

def perturbed_normals(ctx, hit: FirstHit, origin, direction) -> np.ndarray:
    """Radiance's raynormal() after shading: textures' perturbation, orientation fix, and the
    flip a material makes for back-side hits."""
    # Radiance adds the perturbation (+0 without textures) even then, so -0 becomes +0
    normal = hit.normal + 0.0
    rows = np.flatnonzero(hit.kind == LOCAL)
    if not len(rows):
        return normal
    scene = ctx.scene
    modifiers = _surface_modifiers(scene, hit.surface[rows])
    geometric = hit.normal[rows]
    rod = -np.einsum("ij,ij->i", direction[rows], geometric)
    result = geometric + 0.0
    for modifier in np.unique(modifiers).tolist():
        sel = np.flatnonzero(modifiers == modifier)
        chain = ctx.chain(modifier).patterns
        if any(scene.modifiers[i].kind == TEXTURE for i in chain):
            shading = Shading(RayBatch.primary(origin[rows[sel]], direction[rows[sel]]),
                              hit.point[rows[sel]], geometric[sel], hit.t[rows[sel]],
                              hit.surface[rows[sel]], np.zeros((len(sel), 2)))
            for index in chain:
                ctx.model(index).apply(ctx, shading)
            result[sel] = raynormal(geometric[sel], shading.pert, direction[rows[sel]],
                                    rod[sel])[0]
        if _flips_back_side(ctx, modifier):
            back = sel[rod[sel] < 0]
            result[back] = -result[back]
    normal[rows] = result
    return normal


def _flips_back_side(ctx, modifier: int) -> bool:
    material = find_material(ctx.scene.modifiers, modifier)
    if material < 0:
        return False
    info = TYPES[ctx.scene.modifiers[material].type]
    if ctx.params.irradiance:
        # -i shades primary hits on opaque, non-emitting surfaces with plastic (which flips)
        return not info.light and not info.transparent
    return info.flips_surface and ctx.params.back_visible


# ----- effective length (-ol) ------------------------------------------------------------------

MAX_PASSES = 64


def effective_lengths(ctx, hit: FirstHit, direction, tmax) -> np.ndarray:
    """Radiance's raydistance for input rays whose first surfaces reflect nothing specularly.

    Light sources and diffuse plastic/metal stop the ray: the length is the hit distance.
    Surfaces without a material (and back faces with -bv-) pass the ray on, adding their
    distance to the next one's (raytrans). Mirror-like and transmitting materials would need
    the mirrored/transmitted split pyrad does not track: they are rejected naming the
    material."""
    length = np.where(hit.kind == IRRADIANCE_POINT, hit.t, FHUGE)
    rows = np.flatnonzero(hit.kind == LOCAL)
    current = hit.subset(rows)
    accumulated = np.zeros(len(rows))
    for _ in range(MAX_PASSES):
        if not len(rows):
            return length
        stops, passes = _length_rule(ctx, current, direction[rows])
        length[rows[stops]] = accumulated[stops] + current.t[stops]
        accumulated = accumulated[passes] + current.t[passes]
        rows, point = rows[passes], current.point[passes]
        current = first_hit(ctx, point, direction[rows], tmax[rows] - accumulated)
        ended = current.kind != LOCAL
        length[rows[ended]] = accumulated[ended] + FHUGE
        current, rows, accumulated = current.subset(~ended), rows[~ended], accumulated[~ended]
    raise PyradError(f"-ol: a ray passed through more than {MAX_PASSES} surfaces without "
                     "a material")


def _length_rule(ctx, hit: FirstHit, direction):
    """(stops, passes) masks: does each surface hit end the ray's effective length?"""
    rod = -np.einsum("ij,ij->i", direction, hit.normal)
    modifiers = _surface_modifiers(ctx.scene, hit.surface)
    stops = np.zeros(len(modifiers), bool)
    passes = np.zeros(len(modifiers), bool)
    for modifier in np.unique(modifiers).tolist():
        sel = modifiers == modifier
        rule = _material_length_rule(ctx, modifier)
        if rule == "stop":
            stops |= sel
        elif rule == "pass":
            passes |= sel
        else:   # "stop-front": back faces pass when back faces are invisible (-bv-)
            back = sel & (rod < 0) & (not ctx.params.back_visible)
            passes |= back
            stops |= sel & ~back
    return stops, passes


def _material_length_rule(ctx, modifier: int) -> str:
    scene = ctx.scene
    material = find_material(scene.modifiers, modifier)
    if material < 0:
        return "pass"
    record = scene.modifiers[material]
    kind = record.type
    if ctx.params.irradiance and not TYPES[kind].light:
        return "pass" if TYPES[kind].transparent else "stop"
    if kind in LIGHT_MATERIALS:
        return "stop"
    if kind in NORMAL_MATERIALS and len(record.reals) >= 5:
        specular, roughness = record.reals[3], record.reals[4]
        if specular <= FTINY or roughness > FTINY:
            return "stop-front"
    raise PyradError(f"-ol: the effective length through {kind} '{record.name}' "
                     f"({record.where()}) needs mirrored/transmitted distances, which pyrad "
                     "does not track; use -oL")


# ----- encodings --------------------------------------------------------------------------------

@dataclass
class Column:
    """One output field for every row: numbers (n, k) or text (n,) object array."""

    values: np.ndarray
    text: bool = False


def encode_ascii(columns: list[Column], n: int) -> bytes:
    """Rows as Radiance's puta writes them: '%e' and a tab per value, a newline per ray."""
    if n == 0:
        return b""
    parts, row_format = [], []
    for col in columns:
        if col.text:
            parts.append(col.values.reshape(n, 1))
            row_format.append("%s")
        else:
            k = col.values.shape[1]
            parts.append(np.asarray(col.values, np.float64).astype(object).reshape(n, k))
            row_format.append("%e\t" * k)
    fmt = "".join(row_format) + "\n"
    if not parts:
        return b"\n" * n
    table = np.concatenate(parts, axis=1) if len(parts) > 1 else parts[0]
    return ((fmt * n) % tuple(table.ravel().tolist())).encode("latin-1", "replace")


def encode_binary(columns: list[Column], n: int, dtype) -> bytes:
    """Rows of binary numbers (float32 or float64); names stay text followed by a tab."""
    if n == 0:
        return b""
    pieces = []    # (bytes per row (n,), row-major data (n, width) or (table, codes))
    for col in columns:
        if col.text:
            unique, codes = np.unique(col.values.astype(str), return_inverse=True)
            encoded = [u.encode("latin-1", "replace") for u in unique.tolist()]
            widths = np.array([len(e) for e in encoded], np.int64)
            table = np.zeros((len(encoded), max(int(widths.max()), 1)), np.uint8)
            for i, e in enumerate(encoded):
                table[i, :len(e)] = np.frombuffer(e, np.uint8)
            pieces.append((widths[codes], (table, codes)))
        else:
            data = np.ascontiguousarray(col.values, dtype).view(np.uint8).reshape(n, -1)
            pieces.append((np.full(n, data.shape[1], np.int64), data))
    if all(not isinstance(p[1], tuple) for p in pieces):
        return np.concatenate([p[1] for p in pieces], axis=1).tobytes()
    return _scatter_rows(pieces, n)


def _scatter_rows(pieces, n: int) -> bytes:
    """Concatenate variable-width fields row by row without a loop over rows."""
    lengths = np.stack([p[0] for p in pieces], axis=1)             # (n, fields)
    row_len = lengths.sum(axis=1)
    row_start = np.concatenate([[0], np.cumsum(row_len)[:-1]])
    field_start = row_start[:, None] + np.concatenate(
        [np.zeros((n, 1), np.int64), np.cumsum(lengths, axis=1)[:, :-1]], axis=1)
    out = np.zeros(int(row_len.sum()), np.uint8)
    for f, (widths, data) in enumerate(pieces):
        total = int(widths.sum())
        if total == 0:
            continue
        first = np.concatenate([[0], np.cumsum(widths)[:-1]])
        within = np.arange(total) - np.repeat(first, widths)
        target = np.repeat(field_start[:, f], widths) + within
        if isinstance(data, tuple):
            table, codes = data
            out[target] = table[np.repeat(codes, widths), within]
        else:
            out[target] = data.reshape(-1)
    return out.tobytes()


def encode_rgbe(values: np.ndarray) -> bytes:
    """-ffc: one 4-byte RGBE colour per ray (Radiance's setcolr), no run-length coding."""
    from pyrad.image.rgbe import float_to_rgbe
    return float_to_rgbe(np.asarray(values, np.float64)).tobytes()
