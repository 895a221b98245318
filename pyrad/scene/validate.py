"""Checks of a compiled scene, field by field, before anything uses it.

A compiled scene is plain JSON plus raw arrays, so it is untrusted input like any scene file:
whoever hands one to rtrace or rpict could have written anything in it. ``check_scene`` looks at
every field the renderer reads — indices in range, numbers finite, strings without control
characters, records of the right shape — and raises ``InvalidScene`` naming the first field that
is wrong. The same checks run before oconv writes a scene, so every scene pyrad writes loads.
The array checks are vectorized: a scene of two million spheres is checked in a fraction of the
time it takes to load.
"""

from __future__ import annotations

import math

import numpy as np

from pyrad.errors import has_control_character, printable
from pyrad.scene import types as T

_MODIFIER_FIELDS = {"type", "name", "kind", "modifier", "strings", "reals", "file", "line",
                    "alias_of", "refs", "paths"}
_VOLUME_FIELDS = {"type", "name", "modifier", "path", "transform", "surface", "file", "line"}


class InvalidScene(Exception):
    """A field of a compiled scene that the renderer cannot trust; the message says which."""


# Plain values ------------------------------------------------------------------------------------


def check_text(value, what: str) -> str:
    if not isinstance(value, str):
        raise InvalidScene(f"{what} is not a string")
    if has_control_character(value):
        raise InvalidScene(f"{what} '{printable(value)}' contains a control character")
    return value


def _optional_text(value, what: str) -> None:
    if value is not None:
        check_text(value, what)


def _integer(value, what: str, low: int, high: int | None = None) -> int:
    """An int (not a bool) with low <= value < high."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise InvalidScene(f"{what} is not an integer")
    if value < low or (high is not None and value >= high):
        limit = "" if high is None else f" and below {high}"
        raise InvalidScene(f"{what} {value} is out of range (at least {low}{limit})")
    return value


def _optional_integer(value, what: str, low: int, high: int | None = None) -> None:
    if value is not None:
        _integer(value, what, low, high)


def _finite(value, what: str) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value):
        raise InvalidScene(f"{what} is not a finite number")


def _list(value, what: str) -> list:
    if not isinstance(value, list):
        raise InvalidScene(f"{what} is not a list")
    return value


# Records -----------------------------------------------------------------------------------------


def check_modifier(fields: dict, index: int, count: int) -> None:
    """One modifier record's fields (a ModifierRecord's or its JSON dict), ``count`` in all."""
    if not isinstance(fields, dict) or set(fields) != _MODIFIER_FIELDS:
        raise InvalidScene(f"modifier {index} does not have the fields of a modifier record")
    _optional_text(fields["file"], f"modifier {index}'s file")
    _optional_integer(fields["line"], f"modifier {index}'s line", 0)
    name = check_text(fields["name"], f"modifier {index}'s name")
    where = "" if fields["file"] is None else \
        f"{fields['file']}:{fields['line']}: " if fields["line"] is not None else \
        f"{fields['file']}: "
    what = f"{where}modifier '{name}'"
    type_name = check_text(fields["type"], f"{what}'s type")
    info = T.TYPES.get(type_name)
    if info is None or not info.is_modifier or info.kind == T.ALIAS:
        raise InvalidScene(f"{what} has type '{type_name}', not a modifier type")
    if fields["kind"] != info.kind:
        raise InvalidScene(f"{what} is a {type_name} but has kind "
                           f"'{printable(str(fields['kind']))}'")
    _integer(fields["modifier"], f"{what}'s modifier", -1, index)
    strings = _list(fields["strings"], f"{what}'s strings")
    for position, string in enumerate(strings):
        check_text(string, f"{what}'s string {position + 1}")
    reals = _list(fields["reals"], f"{what}'s reals")
    for position, real in enumerate(reals):
        _finite(real, f"{what}'s real {position + 1}")
    for rule, values, kind in ((info.strings, strings, "string"), (info.reals, reals, "real")):
        if rule.check(len(values)) == "error":
            raise InvalidScene(f"{what} has {len(values)} {kind} arguments ({rule.text} "
                               f"expected)")
    _optional_integer(fields["alias_of"], f"{what}'s alias_of", 0, count)
    _check_positions(fields["refs"], len(strings), f"{what}'s refs",
                     lambda v, w: _integer(v, w, -1, count))
    _check_positions(fields["paths"], len(strings), f"{what}'s paths", check_text)


def _check_positions(mapping, string_count: int, what: str, check_value) -> None:
    """refs and paths: string positions (ints after loading, digit strings in JSON)."""
    if not isinstance(mapping, dict):
        raise InvalidScene(f"{what} is not a mapping")
    for key, value in mapping.items():
        position = int(key) if isinstance(key, str) and key.isdigit() else key
        _integer(position, f"{what} position", 0, string_count)
        check_value(value, f"{what} value")


def check_volume(volume, index: int, modifier_count: int, surface_count: int) -> None:
    what = f"volume {index}"
    if not isinstance(volume, dict) or set(volume) != _VOLUME_FIELDS:
        raise InvalidScene(f"{what} does not have the fields of an instance or mesh")
    if volume["type"] not in ("instance", "mesh"):
        raise InvalidScene(f"{what} has type '{printable(str(volume['type']))}'")
    check_text(volume["name"], f"{what}'s name")
    _integer(volume["modifier"], f"{what}'s modifier", -1, modifier_count)
    check_text(volume["path"], f"{what}'s path")
    for position, word in enumerate(_list(volume["transform"], f"{what}'s transform")):
        check_text(word, f"{what}'s transform word {position + 1}")
    _integer(volume["surface"], f"{what}'s surface", 0, surface_count)
    _optional_text(volume["file"], f"{what}'s file")
    _optional_integer(volume["line"], f"{what}'s line", 0)


def check_info(info) -> None:
    """The info block (the oconv command line) is printed into output headers."""
    if not isinstance(info, dict):
        raise InvalidScene("info is not a mapping")
    for key, value in info.items():
        check_text(key, "info key")
        check_text(value, f"info '{key}'")


def check_bounds(bounds) -> None:
    if bounds is None:
        return
    if len(bounds) != 2 or any(not isinstance(corner, (list, tuple)) or len(corner) != 3
                               for corner in bounds):
        raise InvalidScene("bounds are not two points")
    for corner in bounds:
        for value in corner:
            # infinite is possible (a sphere of radius 1e308 reaches past the float range)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    math.isnan(value):
                raise InvalidScene("a bounds coordinate is not a number")


# Arrays ------------------------------------------------------------------------------------------


def _same_length(arrays: dict, names: tuple[str, ...]) -> int:
    lengths = {len(arrays[name]) for name in names}
    if len(lengths) != 1:
        raise InvalidScene(f"arrays {', '.join(names)} differ in length")
    return lengths.pop()


def _indices_in(array: np.ndarray, name: str, low: int, high: int) -> None:
    if array.size and (int(array.min()) < low or int(array.max()) >= high):
        raise InvalidScene(f"{name} holds an index outside {low}..{high - 1}")


def _all_finite(arrays: dict, names: tuple[str, ...]) -> None:
    for name in names:
        if not np.isfinite(arrays[name]).all():
            raise InvalidScene(f"{name} holds a number that is not finite")


def _non_negative(arrays: dict, names: tuple[str, ...]) -> None:
    for name in names:
        if (arrays[name] < 0).any():
            raise InvalidScene(f"{name} holds a negative radius")


def check_surface_names(blob: np.ndarray, surface_count: int, where) -> None:
    """One UTF-8 name per surface, newline-separated; ``where(i)`` locates surface i."""
    separators = int(np.count_nonzero(blob == 10))
    if separators != max(surface_count - 1, 0):
        raise InvalidScene("surface_names does not hold one name per surface")
    try:
        text = bytes(blob).decode("utf-8")
    except UnicodeDecodeError:
        raise InvalidScene("surface_names is not UTF-8 text") from None
    if not has_control_character(text.replace("\n", " ")):
        return
    for index, name in enumerate(text.split("\n")):
        if has_control_character(name):
            raise InvalidScene(f"{where(index)}: surface name '{printable(name)}' contains "
                               f"a control character")


_FAMILY_TYPES = {"sphere": ("sphere", "bubble"), "cone": ("cone", "cup", "cylinder", "tube"),
                 "ring": ("ring",), "source": ("source",)}


def check_families(arrays: dict, surface_types: tuple[str, ...]) -> None:
    """Each quadric surface is listed once in its family's table and each table lists only
    its own kinds; triangles belong to polygons (the renderer looks surfaces up both ways)."""
    types = arrays["surface_type"]
    for family, names in _FAMILY_TYPES.items():
        codes = [surface_types.index(n) for n in names]
        rows = arrays[f"{family}_surface"]
        if not np.isin(types[rows], codes).all():
            raise InvalidScene(f"{family}_surface lists a surface of another kind")
        ordered = np.sort(rows)      # (np.unique's first call imports numpy.ma: 20 ms)
        if bool((ordered[1:] == ordered[:-1]).any()) or \
                int(np.count_nonzero(np.isin(types, codes))) != len(rows):
            raise InvalidScene(f"the {family} table does not list each {family} surface once")
    polygon = surface_types.index("polygon")
    if (types[arrays["triangle_surface"]] != polygon).any():
        raise InvalidScene("triangle_surface lists a surface that is not a polygon")


def check_arrays(arrays: dict, modifier_count: int, file_count: int,
                 surface_types: tuple[str, ...], where) -> None:
    surfaces = _same_length(arrays, ("surface_type", "surface_modifier", "surface_file",
                                     "surface_line"))
    _indices_in(arrays["surface_type"], "surface_type", 0, len(surface_types))
    _indices_in(arrays["surface_modifier"], "surface_modifier", -1, modifier_count)
    _indices_in(arrays["surface_file"], "surface_file", -1, file_count)
    _indices_in(arrays["surface_line"], "surface_line", -1, 2**31 - 1)
    check_surface_names(arrays["surface_names"], surfaces, where)
    _same_length(arrays, ("triangles", "triangle_surface", "triangle_normal"))
    _indices_in(arrays["triangles"], "triangles", 0, len(arrays["vertices"]))
    _all_finite(arrays, ("vertices", "triangle_normal"))
    families = {
        "sphere": (("sphere_center", "sphere_radius", "sphere_inward"), ("sphere_radius",)),
        "cone": (("cone_p0", "cone_p1", "cone_r0", "cone_r1", "cone_inward"),
                 ("cone_r0", "cone_r1")),
        "ring": (("ring_center", "ring_normal", "ring_r0", "ring_r1"), ("ring_r0", "ring_r1")),
        "source": (("source_direction", "source_angle"), ()),
    }
    for family, (columns, radii) in families.items():
        _same_length(arrays, (*columns, f"{family}_surface"))
        _all_finite(arrays, tuple(c for c in columns if not c.endswith("_inward")))
        _non_negative(arrays, radii)
    for name in ("triangle_surface", "sphere_surface", "cone_surface", "ring_surface",
                 "source_surface"):
        _indices_in(arrays[name], name, 0, surfaces)
    if (arrays["ring_r0"] > arrays["ring_r1"]).any():
        raise InvalidScene("ring_r0 exceeds ring_r1")
    check_families(arrays, surface_types)


def check_scene(scene, surface_types: tuple[str, ...]) -> None:
    """Every field of a Scene (pyrad.scene.compiled), or InvalidScene."""
    if not isinstance(scene.files, list):
        raise InvalidScene("files is not a list")
    for name in scene.files:
        check_text(name, "scene file name")
    count = len(scene.modifiers)
    for index, record in enumerate(scene.modifiers):
        check_modifier(vars(record), index, count)
    check_arrays(scene.arrays, count, len(scene.files), surface_types, scene.surface_where)
    if not isinstance(scene.volumes, list):
        raise InvalidScene("volumes is not a list")
    for index, volume in enumerate(scene.volumes):
        check_volume(volume, index, count, scene.surface_count)
        if surface_types[int(scene.arrays["surface_type"][volume["surface"]])] != \
                volume["type"]:
            raise InvalidScene(f"volume {index}'s surface is not an {volume['type']}")
    check_bounds(scene.bounds)
    check_info(scene.info)


def check_metadata(meta, array_specs: dict) -> None:
    """The JSON block of a compiled scene file, before any record is built from it:
    ``array_specs`` is compiled.ARRAYS (name -> dtype, trailing shape)."""
    if not isinstance(meta, dict):
        raise InvalidScene("the metadata is not a mapping")
    for key in ("arrays", "modifiers", "volumes", "files"):
        if key not in meta:
            raise InvalidScene(f"the metadata has no '{key}'")
    directory = meta["arrays"]
    if not isinstance(directory, dict):
        raise InvalidScene("the array directory is not a mapping")
    for name, entry in directory.items():
        if name not in array_specs:
            continue
        if not isinstance(entry, dict) or set(entry) != {"shape", "offset"}:
            raise InvalidScene(f"array {name}'s directory entry is damaged")
        shape = _list(entry["shape"], f"array {name}'s shape")
        for extent in shape:
            _integer(extent, f"array {name}'s shape", 0)
        if tuple(shape[1:]) != array_specs[name][1] or not shape:
            raise InvalidScene(f"array {name} has shape {shape}")
        _integer(entry["offset"], f"array {name}'s offset", 0)
    modifiers = _list(meta["modifiers"], "modifiers")
    for index, fields in enumerate(modifiers):
        check_modifier(fields, index, len(modifiers))
    _list(meta["volumes"], "volumes")
    for name in _list(meta["files"], "files"):
        check_text(name, "scene file name")
    check_info(meta.get("info", {}))
    bounds = meta.get("bounds")
    if bounds is not None:
        check_bounds(_list(bounds, "bounds"))
