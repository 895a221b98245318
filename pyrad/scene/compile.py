"""Primitive list -> compiled Scene (what Radiance's oconv does, for pyrad's renderer).

Done in one pass over the primitives, in order, with Radiance's semantics (src/common/readobj.c,
modobject.c):

* a modifier name refers to the most recent modifier defined under that name *before* the
  primitive that uses it; a later definition does not relink earlier primitives. Surfaces are
  not modifiers: naming one as a modifier is "undefined modifier", as in oconv. An undefined
  modifier is a SceneError with the primitive's file:line.
* ``mod alias new old`` copies the modifier ``old``; with modifier ``inherit`` (or the same
  modifier as old) it keeps old's modifier, otherwise it takes ``mod``.
* argument counts are checked by pyrad.scene.types (errors and warnings as Radiance gives them);
  the modifier names inside mixtures, illum/mirror alternates and antimatter are resolved the
  same way; file arguments (.cal, data, pictures, fonts) are found on the search path now, so
  a missing file is reported with the primitive's file:line.
* polygons are triangulated (pyrad.geometry.triangulate), grouped by vertex count so the common
  case runs vectorized. As Radiance's face.c: a repeated closing vertex is dropped, a polygon of
  zero area is dropped with a warning, a non-planar one is kept with a warning.
* curved surfaces are normalized as Radiance's cone.c/sphere.c do: negative radii turn a sphere
  into a bubble (cone into cup, cylinder into tube) with a warning; zero radii, zero-length axes
  and bad ring radii are dropped with a warning.
* instance and mesh primitives, which pyrad's tracer cannot place yet, are refused here by
  name with file:line, never dropped. (A modifier the renderer has no model for is refused
  once a surface uses it by pyrad.render.plugins.refuse_unrendered, which oconv runs on the
  compiled scene.)
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Iterable

import numpy as np

from pyrad.diagnostics import warn
from pyrad.errors import SceneError
from pyrad.geometry.triangulate import polygon_area_vectors, triangulate_group
from pyrad.scene import types as T
from pyrad.scene.compiled import SURFACE_TYPE_CODE, ModifierRecord, Scene, empty_array
from pyrad.scene.primitive import Primitive
from pyrad.searchpath import find_file

FTINY = 1e-6      # Radiance's FTINY (double precision build)
VERTEPS = 1e-5    # face.c's allowed vertex error for the planarity check
_WARNINGS_PER_KIND = 20

_FILE_ROLE_WORDS = {"cal": "function file", "data": "data file", "picture": "picture",
                    "font": "font file", "text": "text file", "bsdf": "BSDF file",
                    "octree": "octree", "mesh": "mesh file", "sequence": "probe sequence",
                    "strength": "strength file"}


class _Warnings:
    """Radiance warns once per primitive; for a million polygons pyrad prints the first few of
    each kind and then a count."""

    def __init__(self) -> None:
        self.counts: dict[str, int] = {}

    def add(self, kind: str, where: str, name: str) -> None:
        n = self.counts.get(kind, 0) + 1
        self.counts[kind] = n
        if n <= _WARNINGS_PER_KIND:
            warn(f"{where}: {kind} ({name})")

    def finish(self) -> None:
        for kind, n in self.counts.items():
            if n > _WARNINGS_PER_KIND:
                warn(f"{n - _WARNINGS_PER_KIND} more primitives with: {kind}")


@dataclass
class _Builder:
    modifiers: list[ModifierRecord]
    defined: dict[str, int]
    files: list[str]
    file_index: dict[str, int] = field(default_factory=dict)
    # surface table columns
    s_type: list[int] = field(default_factory=list)
    s_mod: list[int] = field(default_factory=list)
    s_file: list[int] = field(default_factory=list)
    s_line: list[int] = field(default_factory=list)
    s_name: list[str] = field(default_factory=list)
    # polygons grouped by real-argument count: (reals tuples, surface rows)
    polygons: dict[int, tuple[list, list]] = field(default_factory=dict)
    spheres: list = field(default_factory=list)
    cones: list = field(default_factory=list)
    rings: list = field(default_factory=list)
    sources: list = field(default_factory=list)
    volumes: list = field(default_factory=list)
    warnings: _Warnings = field(default_factory=_Warnings)
    polygon_bounds: tuple | None = None     # float64 (min, max) of the polygon vertices

    def __post_init__(self) -> None:
        self.file_index = {name: i for i, name in enumerate(self.files)}


def compile_scene(primitives: Iterable[Primitive], *, base: Scene | None = None,
                  bounds: tuple[list[float], float] | None = None,
                  info: dict | None = None) -> Scene:
    """Compile ``primitives`` (in scene order) into a Scene.

    ``base``: a compiled scene to extend (oconv -i): its modifiers are defined before the new
    primitives and its surfaces come first. ``bounds``: (origin, size) of a cube that must hold
    the scene (oconv -b), else a SceneError."""
    builder = _Builder(modifiers=[] if base is None else list(base.modifiers),
                       defined={} if base is None else _definitions(base),
                       files=[] if base is None else list(base.files))
    first_surface = 0 if base is None else base.surface_count
    _add_all(builder, primitives, first_surface)
    builder.warnings.finish()
    scene = _assemble(builder, first_surface, info or {})
    if base is not None:
        scene = _append(base, scene)
    if bounds is not None:
        _check_bounds(scene, bounds)
    return scene


def _definitions(scene: Scene) -> dict[str, int]:
    return {m.name: i for i, m in enumerate(scene.modifiers)}


# ---------------------------------------------------------------------------------------------
# the pass over the primitives

def _add_all(b: _Builder, primitives: Iterable[Primitive], first_surface: int) -> None:
    """The pass over all primitives. Plain polygons (the bulk of big scenes) take an inlined
    path with local bindings: it is the one Python loop that runs once per polygon."""
    polygon_code = SURFACE_TYPE_CODE["polygon"]
    s_type, s_mod, s_file = b.s_type.append, b.s_mod.append, b.s_file.append
    s_line, s_name = b.s_line.append, b.s_name.append
    defined, polygons, file_index = b.defined, b.polygons, b.file_index
    last_file, last_file_index = object(), -1
    last_mod, last_mod_index = None, -1
    for prim in primitives:
        reals = prim.reals
        n = len(reals)
        if prim.type != "polygon" or n < 9 or n % 3 or prim.strings or prim.ints \
                or prim.file is None:
            _add_primitive(b, prim, first_surface)
            last_mod = None                 # a definition may have changed the names
            continue
        mod = prim.modifier
        if mod is not last_mod:
            if mod == "void":
                last_mod_index = -1
            else:
                found = defined.get(mod)
                last_mod_index = _resolve(b, prim, mod) if found is None else found
            last_mod = mod
        file = prim.file
        if file is not last_file:
            index = file_index.get(file)
            if index is None:
                index = file_index[file] = len(b.files)
                b.files.append(file)
            last_file, last_file_index = file, index
        group = polygons.get(n)
        if group is None:
            group = polygons[n] = ([], [])
        group[0].append(reals)
        group[1].append(first_surface + len(b.s_type))
        s_type(polygon_code)
        s_mod(last_mod_index)
        s_file(last_file_index)
        s_line(-1 if prim.line is None else prim.line)
        s_name(prim.name)


def _add_primitive(b: _Builder, prim: Primitive, first_surface: int) -> None:
    if prim.type == "polygon":
        _add_polygon(b, prim, first_surface)
        return
    info = T.check_arguments(prim)
    if info.kind == T.ALIAS:
        _add_alias(b, prim)
    elif info.is_modifier:
        _add_modifier(b, prim, info)
    else:
        _add_other_surface(b, prim, info, first_surface)


def _resolve(b: _Builder, prim: Primitive, name: str) -> int:
    """Index of the modifier ``name`` as defined so far (-1 for void)."""
    if name == "void":
        return -1
    index = b.defined.get(name)
    if index is None:
        if name == "inherit":
            raise SceneError(f"inappropriate use of 'inherit' modifier ('{prim.name}')",
                             prim.file, prim.line)
        raise SceneError(f"undefined modifier '{name}' (used by {prim.type} '{prim.name}')",
                         prim.file, prim.line)
    return index


def _refuse_volume(prim: Primitive) -> None:
    """instance and mesh: pyrad's renderer traces neither yet, so they are refused, never
    dropped (a scene with its cars or figures missing would look like a finished render)."""
    what = "instances (octrees placed in the scene)" if prim.type == "instance" else \
        "meshes (Radiance's compiled triangle meshes)"
    raise SceneError(f"{prim.type} '{prim.name}': {what} are not supported by pyrad yet",
                     prim.file, prim.line)


def _surface_row(b: _Builder, prim: Primitive, type_name: str, first_surface: int) -> int:
    row = first_surface + len(b.s_type)
    b.s_type.append(SURFACE_TYPE_CODE[type_name])
    b.s_mod.append(_resolve(b, prim, prim.modifier))
    file = prim.file
    if file is None:
        b.s_file.append(-1)
    else:
        index = b.file_index.get(file)
        if index is None:
            index = b.file_index[file] = len(b.files)
            b.files.append(file)
        b.s_file.append(index)
    b.s_line.append(-1 if prim.line is None else prim.line)
    b.s_name.append(prim.name)
    return row


def _add_polygon(b: _Builder, prim: Primitive, first_surface: int) -> None:
    reals = prim.reals
    n = len(reals)
    if n < 9 or n % 3 or prim.strings or prim.ints:
        T.check_arguments(prim)          # raises or warns with the rule
    row = _surface_row(b, prim, "polygon", first_surface)
    group = b.polygons.get(n)
    if group is None:
        group = b.polygons[n] = ([], [])
    group[0].append(reals)
    group[1].append(row)


def _add_alias(b: _Builder, prim: Primitive) -> None:
    target_name = prim.strings[0]
    target = b.defined.get(target_name)
    if target is None:
        raise SceneError(f"bad reference '{target_name}' in alias '{prim.name}' (only a "
                         f"modifier defined earlier can be aliased)", prim.file, prim.line)
    original = b.modifiers[target]
    if prim.modifier == "inherit":
        modifier = original.modifier
    else:
        modifier = _resolve(b, prim, prim.modifier)
    record = ModifierRecord(type=original.type, name=prim.name, kind=original.kind,
                            modifier=modifier, strings=list(original.strings),
                            reals=list(original.reals), file=prim.file, line=prim.line,
                            alias_of=target if original.alias_of is None else original.alias_of,
                            refs=dict(original.refs), paths=dict(original.paths))
    b.defined[prim.name] = len(b.modifiers)
    b.modifiers.append(record)


def _add_modifier(b: _Builder, prim: Primitive, info: T.TypeInfo) -> None:
    record = ModifierRecord(type=prim.type, name=prim.name, kind=info.kind,
                            modifier=_resolve(b, prim, prim.modifier),
                            strings=list(prim.strings), reals=[float(r) for r in prim.reals],
                            file=prim.file, line=prim.line)
    positions = range(len(prim.strings)) if info.modifier_args == "all" else info.modifier_args
    for pos in positions:
        if pos < len(prim.strings):
            record.refs[pos] = _resolve(b, prim, prim.strings[pos])
    record.paths = _find_files(prim, info)
    b.defined[prim.name] = len(b.modifiers)
    b.modifiers.append(record)


def _find_files(prim: Primitive, info: T.TypeInfo) -> dict[int, str]:
    wanted = list(info.file_args)
    if info.text_arg is not None and len(prim.strings) == info.text_arg + 1:
        wanted.append((info.text_arg, "text"))
    relative_to = prim.file if prim.file and not prim.file.startswith("!") else None
    paths = {}
    for pos, role in wanted:
        if pos >= len(prim.strings):
            continue
        name = prim.strings[pos]
        if role == "cal" and name == ".":
            continue
        found = find_file(name, relative_to=relative_to)
        if found is None:
            raise SceneError(f"cannot find {_FILE_ROLE_WORDS[role]} '{name}' named by "
                             f"{prim.type} '{prim.name}' (searched ., RAYPATH and pyrad's "
                             f"cal/ and scenes/)", prim.file, prim.line)
        paths[pos] = str(found)
    return paths


def _add_other_surface(b: _Builder, prim: Primitive, info: T.TypeInfo,
                       first_surface: int) -> None:
    a = [float(r) for r in prim.reals]
    kind = prim.type
    if info.kind == T.VOLUME:
        _refuse_volume(prim)
    if kind in ("sphere", "bubble"):
        inward = kind == "bubble"
        if a[3] < -FTINY:
            b.warnings.add("negative radius", prim.where(), prim.name)
            inward, a[3] = not inward, -a[3]
        elif a[3] <= FTINY:
            b.warnings.add("zero radius, dropped", prim.where(), prim.name)
            return
        b.spheres.append((a[:3], a[3], inward, _surface_row(b, prim, kind, first_surface)))
    elif kind in ("cone", "cup", "cylinder", "tube"):
        cone = _normal_cone(b, prim, a)
        if cone is not None:
            b.cones.append((*cone, _surface_row(b, prim, kind, first_surface)))
    elif kind == "ring":
        ring = _normal_ring(b, prim, a)
        if ring is not None:
            b.rings.append((*ring, _surface_row(b, prim, kind, first_surface)))
    elif kind == "source":
        direction = np.array(a[:3])
        length = float(np.linalg.norm(direction))
        if length == 0.0:
            b.warnings.add("zero source direction, dropped", prim.where(), prim.name)
            return
        b.sources.append((direction / length, a[3], _surface_row(b, prim, kind, first_surface)))


def _normal_cone(b: _Builder, prim: Primitive, a: list[float]):
    """(p0, p1, r0, r1, inward) with radii >= 0, or None when Radiance drops it."""
    inward = prim.type in ("cup", "tube")
    p0, p1 = a[0:3], a[3:6]
    if prim.type in ("cylinder", "tube"):
        r0 = r1 = a[6]
        if r0 < -FTINY:
            b.warnings.add("negative radius", prim.where(), prim.name)
            inward, r0, r1 = not inward, -r0, -r1
        elif r0 <= FTINY:
            b.warnings.add("illegal radii, dropped", prim.where(), prim.name)
            return None
    else:
        r0, r1 = a[6], a[7]
        s0 = (r0 > FTINY) - (r0 < -FTINY)
        s1 = (r1 > FTINY) - (r1 < -FTINY)
        if s0 + s1 == 0:
            b.warnings.add("illegal radii, dropped", prim.where(), prim.name)
            return None
        if s0 < 0 or s1 < 0:
            b.warnings.add("negative radii", prim.where(), prim.name)
            inward = not inward
        r0, r1 = r0 * s0, r1 * s1
    if np.linalg.norm(np.subtract(p1, p0)) == 0.0:
        b.warnings.add("unknown orientation, dropped", prim.where(), prim.name)
        return None
    return p0, p1, r0, r1, inward


def _normal_ring(b: _Builder, prim: Primitive, a: list[float]):
    r0, r1 = a[6], a[7]
    s0 = (r0 > FTINY) - (r0 < -FTINY)
    s1 = (r1 > FTINY) - (r1 < -FTINY)
    # Radiance's getcone: a ring whose radii differ by FTINY or less has no area (raderr)
    if s0 + s1 == 0 or s0 < 0 or s1 < 0 or abs(r1 - r0) <= FTINY:
        b.warnings.add("illegal radii, dropped", prim.where(), prim.name)
        return None
    r0, r1 = abs(r0) * abs(s0), abs(r1) * abs(s1)
    normal = np.array(a[3:6])
    length = float(np.linalg.norm(normal))
    if length == 0.0:
        b.warnings.add("unknown orientation, dropped", prim.where(), prim.name)
        return None
    return a[0:3], normal / length, min(r0, r1), max(r0, r1)


# ---------------------------------------------------------------------------------------------
# polygons -> triangles

def _polygon_arrays(b: _Builder) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Vertex-count -> ((P, n, 3) vertices, (P,) surface rows), closing repeats removed."""
    groups: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
    for count, (reals, rows) in b.polygons.items():
        n = count // 3
        flat = np.fromiter(itertools.chain.from_iterable(reals), dtype=np.float64,
                           count=len(reals) * count)
        verts = flat.reshape(len(reals), n, 3)
        rows = np.asarray(rows, dtype=np.int32)
        if n > 3:        # face.c: a last vertex equal to the first is dropped
            closing = ((verts[:, 0] - verts[:, -1]) ** 2).sum(axis=1) <= FTINY * FTINY
            if closing.any():
                groups.setdefault(n - 1, []).append((verts[closing, :-1], rows[closing]))
                verts, rows = verts[~closing], rows[~closing]
        groups.setdefault(n, []).append((verts, rows))
    return {n: (np.concatenate([v for v, _ in parts]), np.concatenate([r for _, r in parts]))
            for n, parts in groups.items()}


def _check_polygons(b: _Builder, verts: np.ndarray, rows: np.ndarray,
                    area_vectors: np.ndarray, first_surface: int) -> np.ndarray:
    """Mask of polygons to keep; warns about zero-area and non-planar ones."""
    area = np.linalg.norm(area_vectors, axis=1)
    extent = np.abs(verts - verts[:, :1]).max(axis=(1, 2))
    keep = area > 1e-14 * extent * extent
    for row in rows[~keep]:
        b.warnings.add("zero area, dropped", _where(b, row - first_surface),
                       b.s_name[row - first_surface])
    if verts.shape[1] > 3 and keep.any():
        unit = area_vectors[keep] / area[keep, None]
        offsets = np.einsum("pnk,pk->pn", verts[keep], unit)
        mean = offsets.mean(axis=1, keepdims=True)
        tolerance = np.where(np.abs(mean) <= VERTEPS, VERTEPS, VERTEPS * np.abs(mean))
        bent = (np.abs(offsets - mean) > tolerance).any(axis=1)
        for row in rows[keep][bent]:
            b.warnings.add("non-planar vertex", _where(b, row - first_surface),
                           b.s_name[row - first_surface])
    return keep


def _where(b: _Builder, local_row: int) -> str:
    f = b.s_file[local_row]
    if f < 0:
        return "<generated>"
    line = b.s_line[local_row]
    return f"{b.files[f]}:{line}" if line >= 0 else b.files[f]


def _triangles(b: _Builder, first_surface: int) -> dict[str, np.ndarray]:
    vertices, triangles, tri_surface, tri_normal = [], [], [], []
    base = 0
    for n, (verts, rows) in sorted(_polygon_arrays(b).items()):
        area_vectors = polygon_area_vectors(verts)
        keep = _check_polygons(b, verts, rows, area_vectors, first_surface)
        if not keep.all():
            verts, rows, area_vectors = verts[keep], rows[keep], area_vectors[keep]
        if len(verts) == 0:
            continue
        local = triangulate_group(verts, area_vectors)           # (P, n-2, 3)
        starts = base + n * np.arange(len(verts), dtype=np.int64)
        triangles.append((local + starts[:, None, None]).reshape(-1, 3))
        vertices.append(verts.reshape(-1, 3))
        tri_surface.append(np.repeat(rows, n - 2))
        unit = area_vectors / np.linalg.norm(area_vectors, axis=1, keepdims=True)
        tri_normal.append(np.repeat(unit, n - 2, axis=0))
        base += n * len(verts)
    if base >= 2**31:
        raise SceneError("scene has more than 2**31 polygon vertices (embree's index limit)")
    if not vertices:
        return {}
    # the exact (float64) extent, before the vertices are stored as float32: the scene's cube
    # is oconv's, computed from the scene file's numbers
    b.polygon_bounds = (np.min([v.min(axis=0) for v in vertices], axis=0),
                        np.max([v.max(axis=0) for v in vertices], axis=0))
    return {"vertices": np.concatenate(vertices).astype(np.float32),
            "triangles": np.concatenate(triangles).astype(np.int32),
            "triangle_surface": np.concatenate(tri_surface).astype(np.int32),
            "triangle_normal": np.concatenate(tri_normal).astype(np.float32)}


# ---------------------------------------------------------------------------------------------
# tables

def _columns(records: list, names: list[str]) -> dict[str, np.ndarray]:
    """Structure-of-arrays from a list of tuples (one column per name)."""
    if not records:
        return {name: empty_array(name) for name in names}
    return {name: np.asarray([r[i] for r in records]).astype(empty_array(name).dtype)
            for i, name in enumerate(names)}


def _assemble(b: _Builder, first_surface: int, info: dict) -> Scene:
    arrays = _triangles(b, first_surface)
    names = "\n".join(b.s_name).encode()
    arrays.update({
        "surface_type": np.asarray(b.s_type, dtype=np.int16),
        "surface_modifier": np.asarray(b.s_mod, dtype=np.int32),
        "surface_file": np.asarray(b.s_file, dtype=np.int32),
        "surface_line": np.asarray(b.s_line, dtype=np.int32),
        "surface_names": np.frombuffer(names, dtype=np.uint8).copy(),
    })
    arrays.update(_columns(b.spheres, ["sphere_center", "sphere_radius", "sphere_inward",
                                       "sphere_surface"]))
    arrays.update(_columns(b.cones, ["cone_p0", "cone_p1", "cone_r0", "cone_r1",
                                     "cone_inward", "cone_surface"]))
    arrays.update(_columns(b.rings, ["ring_center", "ring_normal", "ring_r0", "ring_r1",
                                     "ring_surface"]))
    arrays.update(_columns(b.sources, ["source_direction", "source_angle", "source_surface"]))
    scene = Scene(arrays=arrays, modifiers=b.modifiers, volumes=b.volumes, files=b.files,
                  info=info)
    scene.bounds = scene_bounds(scene, b.polygon_bounds)
    return scene


def scene_bounds(scene: Scene, polygon_bounds=None) -> tuple[list[float], list[float]] | None:
    """Axis-aligned (min, max) of every surface except distant sources; ``polygon_bounds``
    is the polygons' exact extent when known (scene.vertices are float32)."""
    lows, highs = [], []
    v = scene.vertices
    if polygon_bounds is not None:
        lows.append(polygon_bounds[0])
        highs.append(polygon_bounds[1])
    elif len(v):
        lows.append(v.min(axis=0))
        highs.append(v.max(axis=0))
    if len(scene.sphere_radius):
        r = scene.sphere_radius[:, None]
        lows.append((scene.sphere_center - r).min(axis=0))
        highs.append((scene.sphere_center + r).max(axis=0))
    if len(scene.cone_r0):
        r = np.maximum(scene.cone_r0, scene.cone_r1)[:, None]
        ends = np.concatenate([scene.cone_p0, scene.cone_p1])
        rr = np.concatenate([r, r])
        lows.append((ends - rr).min(axis=0))
        highs.append((ends + rr).max(axis=0))
    if len(scene.ring_r1):
        r = scene.ring_r1[:, None]
        lows.append((scene.ring_center - r).min(axis=0))
        highs.append((scene.ring_center + r).max(axis=0))
    if not lows:
        return None
    return (np.min(lows, axis=0).tolist(), np.max(highs, axis=0).tolist())


def _append(base: Scene, new: Scene) -> Scene:
    """``base`` followed by ``new`` (whose modifier and surface indices already count base's
    modifiers and surfaces; only the vertex indices need shifting)."""
    arrays = {}
    for name in base.arrays:
        extra = new.arrays[name]
        if name == "triangles":
            extra = extra + np.int32(len(base.vertices))
        arrays[name] = np.concatenate([np.asarray(base.arrays[name]), extra])
    names_base, names_new = np.asarray(base.surface_names), new.surface_names
    if len(names_base) and base.surface_count and new.surface_count:
        arrays["surface_names"] = np.concatenate([names_base, [10], names_new]).astype(np.uint8)
    elif base.surface_count:
        arrays["surface_names"] = names_base.copy()
    scene = Scene(arrays=arrays, modifiers=new.modifiers, volumes=base.volumes + new.volumes,
                  files=new.files, info=new.info)
    known = [bounds for bounds in (base.bounds, new.bounds) if bounds is not None]
    scene.bounds = None if not known else (np.min([lo for lo, _ in known], axis=0).tolist(),
                                           np.max([hi for _, hi in known], axis=0).tolist())
    return scene


def _check_bounds(scene: Scene, bounds: tuple[list[float], float]) -> None:
    origin, size = np.asarray(bounds[0], dtype=float), float(bounds[1])
    if scene.bounds is None:
        return
    low, high = np.asarray(scene.bounds[0]), np.asarray(scene.bounds[1])
    if (low < origin - FTINY).any() or (high > origin + size + FTINY).any():
        raise SceneError(f"boundary does not encompass scene (scene spans {low.tolist()} to "
                         f"{high.tolist()}; -b cube is {origin.tolist()} size {size:g})")
