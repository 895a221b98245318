"""The compiled scene: what `pyrad oconv` writes and the renderer loads.

Radiance's oconv writes an octree; pyrad's renderer traces triangles with Embree and the curved
surfaces exactly, so pyrad's "octree" file holds ready-made arrays instead. Everything is a
structure of arrays, indexed the same way everywhere:

surfaces (one row per surface primitive, in input order)
    ``surface_type``      int16, index into SURFACE_TYPES ("polygon", "sphere", ...)
    ``surface_modifier``  int32, index into ``modifiers`` (-1: void)
    ``surface_file``      int32, index into ``files`` (-1: generated, no file)
    ``surface_line``      int32 (-1: unknown)
    ``surface_name(i)``   the identifier (kept as one newline-separated byte blob)
triangles (every polygon, triangulated; ready for embreex TriangleMesh(scene, vertices, triangles))
    ``vertices``          float32 (V, 3)
    ``triangles``         int32 (T, 3), counter-clockwise seen from the front like the polygon
    ``triangle_surface``  int32 (T,), the polygon's surface row
    ``triangle_normal``   float32 (T, 3), the polygon's unit normal (Radiance shades a polygon
                          with its own plane normal, not a per-triangle one)
quadrics, float64, each with ``*_surface`` int32 rows back into the surface table
    spheres   ``sphere_center`` (N,3) ``sphere_radius`` ``sphere_inward`` (bubbles: True)
    cones     ``cone_p0`` ``cone_p1`` (N,3) ``cone_r0`` ``cone_r1`` ``cone_inward``
              (cone, cup, cylinder, tube: cylinders have r0 == r1; cups and tubes inward;
              negative radii already folded in as Radiance does, radii >= 0)
    rings     ``ring_center`` ``ring_normal`` (unit) (N,3) ``ring_r0`` <= ``ring_r1``
    sources   ``source_direction`` (unit) (N,3) ``source_angle`` (degrees)
modifiers: a list of ModifierRecord (materials, patterns, textures, mixtures), in definition
    order. ``modifier`` is the index of its own modifier (-1: void), so a surface's chain is
    surface_modifier -> modifiers[m].modifier -> ... -> -1; Radiance applies the innermost
    (the one nearest void) first. Aliases are resolved: an alias is a full copy of what it
    names, with ``alias_of`` recording the original. ``refs`` maps the string positions that
    name modifiers (mixture foreground/background, illum/mirror alternates, antimatter) to
    indices (-1: void), resolved as Radiance does: the latest definition before this one.
    ``paths`` maps the string positions that name files (.cal, data, pictures, fonts) to the
    file found on the search path; ``strings`` keeps every string as given.
volumes: instance and mesh primitives, as dicts (type, name, modifier, path, transform, surface).

File layout (FORMAT_VERSION): a Radiance information header, as oconv writes for an octree
(``#?RADIANCE``, the oconv command line, ``FORMAT=pyrad_scene``, an empty line), so Radiance's
and pyrad's getinfo print it; then, as after an octree's header, two bytes starting with 1 and
the bounding cube as four NUL-ended numbers (Radiance's oconv cube, which ``getinfo -d``
prints); then the line ``PYRAD_SCENE FORMAT_VERSION=<n> META_BYTES=<m>``, m bytes of JSON
metadata (array directory, modifiers, volumes, files, bounds), padding to a 64-byte boundary,
then the raw little-endian arrays at the offsets the directory gives.
``load`` memory-maps the arrays, so opening even a large scene costs one small read.
"""

from __future__ import annotations

import json
import math
import mmap
import os
from dataclasses import asdict, dataclass, field
from typing import BinaryIO

import numpy as np

from pyrad.errors import PyradError, printable
from pyrad.scene import validate

MAGIC = b"#?RADIANCE\n"
FORMAT_LINE = b"FORMAT=pyrad_scene\n"
SCENE_LINE = b"PYRAD_SCENE "
OLD_MAGIC = b"#?PYRAD_SCENE\n"      # format 1, before the Radiance header
FORMAT_VERSION = 2
OMARGIN = 1e-5                      # oconv's margin around the scene's cube (10*FTINY)
_ALIGN = 64

SURFACE_TYPES = ("polygon", "sphere", "bubble", "cone", "cup", "cylinder", "tube", "ring",
                 "source", "instance", "mesh")
SURFACE_TYPE_CODE = {name: code for code, name in enumerate(SURFACE_TYPES)}

# name -> (dtype, trailing shape); every array of the scene, in file order.
ARRAYS: dict[str, tuple[str, tuple[int, ...]]] = {
    "surface_type": ("<i2", ()), "surface_modifier": ("<i4", ()),
    "surface_file": ("<i4", ()), "surface_line": ("<i4", ()), "surface_names": ("u1", ()),
    "vertices": ("<f4", (3,)), "triangles": ("<i4", (3,)), "triangle_surface": ("<i4", ()),
    "triangle_normal": ("<f4", (3,)),
    "sphere_center": ("<f8", (3,)), "sphere_radius": ("<f8", ()), "sphere_inward": ("?", ()),
    "sphere_surface": ("<i4", ()),
    "cone_p0": ("<f8", (3,)), "cone_p1": ("<f8", (3,)), "cone_r0": ("<f8", ()),
    "cone_r1": ("<f8", ()), "cone_inward": ("?", ()), "cone_surface": ("<i4", ()),
    "ring_center": ("<f8", (3,)), "ring_normal": ("<f8", (3,)), "ring_r0": ("<f8", ()),
    "ring_r1": ("<f8", ()), "ring_surface": ("<i4", ()),
    "source_direction": ("<f8", (3,)), "source_angle": ("<f8", ()),
    "source_surface": ("<i4", ()),
}


@dataclass
class ModifierRecord:
    type: str
    name: str
    kind: str
    modifier: int
    strings: list[str]
    reals: list[float]
    file: str | None = None
    line: int | None = None
    alias_of: int | None = None
    refs: dict[int, int] = field(default_factory=dict)
    paths: dict[int, str] = field(default_factory=dict)

    def where(self) -> str:
        if self.file is None:
            return "<generated>"
        return f"{self.file}:{self.line}" if self.line is not None else self.file

    @classmethod
    def from_json(cls, record: dict) -> "ModifierRecord":
        record = dict(record)
        record["refs"] = {int(k): v for k, v in record.get("refs", {}).items()}
        record["paths"] = {int(k): v for k, v in record.get("paths", {}).items()}
        return cls(**record)


def empty_array(name: str) -> np.ndarray:
    dtype, shape = ARRAYS[name]
    return np.zeros((0, *shape), dtype=dtype)


@dataclass
class Scene:
    arrays: dict[str, np.ndarray]
    modifiers: list[ModifierRecord] = field(default_factory=list)
    volumes: list[dict] = field(default_factory=list)
    files: list[str] = field(default_factory=list)
    bounds: tuple[list[float], list[float]] | None = None   # (min, max) of all but sources
    info: dict = field(default_factory=dict)                # e.g. the command line
    _name_starts: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        for name in ARRAYS:
            if name not in self.arrays:
                self.arrays[name] = empty_array(name)

    def __getattr__(self, name: str) -> np.ndarray:
        arrays = self.__dict__.get("arrays")
        if arrays is not None and name in arrays:
            return arrays[name]
        raise AttributeError(name)

    @property
    def surface_count(self) -> int:
        return len(self.arrays["surface_type"])

    def surface_name(self, index: int) -> str:
        """Identifier of surface ``index`` (names are stored newline-separated)."""
        blob = self.arrays["surface_names"]
        if self._name_starts is None:
            ends = np.flatnonzero(blob == 10)
            self._name_starts = np.concatenate([[0], ends + 1]).astype(np.int64)
        start = int(self._name_starts[index])
        end = int(self._name_starts[index + 1]) - 1 if index + 1 < len(self._name_starts) \
            else len(blob)
        return bytes(blob[start:end]).decode()

    def surface_where(self, index: int) -> str:
        """'file:line' of surface ``index``, for messages."""
        f = int(self.arrays["surface_file"][index])
        if f < 0:
            return "<generated>"
        line = int(self.arrays["surface_line"][index])
        return f"{self.files[f]}:{line}" if line >= 0 else self.files[f]

    def modifier_index(self, name: str) -> int | None:
        """Index of the latest modifier defined under ``name``."""
        for i in range(len(self.modifiers) - 1, -1, -1):
            if self.modifiers[i].name == name:
                return i
        return None


def _metadata(scene: Scene) -> tuple[dict, list[tuple[int, np.ndarray]]]:
    directory, chunks, offset = {}, [], 0
    for name in ARRAYS:
        array = np.ascontiguousarray(scene.arrays[name], dtype=ARRAYS[name][0])
        directory[name] = {"shape": list(array.shape), "offset": offset}
        chunks.append((offset, array))
        offset += -(-array.nbytes // _ALIGN) * _ALIGN
    meta = {
        "format_version": FORMAT_VERSION,
        "arrays": directory,
        "modifiers": [asdict(m) for m in scene.modifiers],
        "volumes": scene.volumes,
        "files": scene.files,
        "bounds": scene.bounds,
        "info": scene.info,
    }
    return meta, chunks


def write_scene(scene: Scene, stream: BinaryIO) -> None:
    """Write ``scene`` to a binary stream (a file or standard output: no seeking needed).
    It is checked as a loaded scene is, so pyrad never writes a scene it would refuse."""
    try:
        validate.check_scene(scene, SURFACE_TYPES)
    except validate.InvalidScene as err:
        raise PyradError(f"cannot compile the scene: {err}") from None
    meta, chunks = _metadata(scene)
    meta_bytes = json.dumps(meta, separators=(",", ":")).encode()
    head = _information_header(scene) + b"\x01\x00" + _cube_strings(scene.bounds)
    head += SCENE_LINE + f"FORMAT_VERSION={FORMAT_VERSION} META_BYTES={len(meta_bytes)}\n".encode()
    head += meta_bytes
    data_start = -(-len(head) // _ALIGN) * _ALIGN
    stream.write(head + b"\0" * (data_start - len(head)))
    position = 0
    for offset, array in chunks:
        if offset > position:
            stream.write(b"\0" * (offset - position))
            position = offset
        stream.write(memoryview(array).cast("B") if array.nbytes else b"")
        position += array.nbytes


def save(scene: Scene, path: str | os.PathLike) -> None:
    from pyrad.streams import atomic_output
    with atomic_output(path) as stream:
        write_scene(scene, stream)


def _information_header(scene: Scene) -> bytes:
    """The header Radiance's oconv writes, with pyrad's format name."""
    command = " ".join(str(scene.info.get("command", "oconv")).splitlines())
    return MAGIC + command.encode("utf-8", "replace") + b"\n" + FORMAT_LINE + b"\n"


def _cube_strings(bounds) -> bytes:
    """oconv's bounding cube (the bounding box with OMARGIN, its largest side, centred) as
    writeoct writes it: "%.12g" numbers, each ended by a NUL; zeros for an empty scene."""
    origin, size = [0.0, 0.0, 0.0], 0.0
    if bounds is not None:
        low = [v - OMARGIN for v in bounds[0]]
        high = [v + OMARGIN for v in bounds[1]]
        size = max(h - lo for lo, h in zip(low, high))
        origin = [(h + lo - size) * 0.5 for lo, h in zip(low, high)]
    return b"".join(b"%.12g\0" % v for v in (*origin, size))


def _reject_foreign(head: bytes, header_end: int, source: str) -> None:
    if head.startswith(OLD_MAGIC):
        raise PyradError(f"{printable(source)}: compiled by an older pyrad (scene format 1, this pyrad "
                         f"reads {FORMAT_VERSION}); run pyrad oconv on it again")
    if head.startswith(MAGIC) and header_end >= 0:
        header = head[:header_end + 1]
        if b"\n" + FORMAT_LINE in header:
            return
        if b"FORMAT=Radiance_octree" in header:
            raise PyradError(f"{printable(source)}: this is a Radiance octree; make it with pyrad oconv")
        raise PyradError(f"{printable(source)}: this is a Radiance file (a picture?), not a compiled "
                         f"scene; make one with pyrad oconv")
    raise PyradError(f"{printable(source)}: not a compiled scene (make one with pyrad oconv)")


def _parse_header(buffer, source: str) -> tuple[int, int]:
    """(metadata start, metadata length) from a compiled scene's bytes."""
    header_end = buffer.find(b"\n\n")
    head = bytes(buffer[:header_end + 2] if header_end >= 0 else buffer[:256])
    _reject_foreign(head, header_end, source)
    start = buffer.find(SCENE_LINE, header_end + 2)
    line_end = buffer.find(b"\n", start)
    try:
        if start < 0 or line_end < 0:
            raise ValueError
        fields = dict(word.split("=", 1) for word in
                      bytes(buffer[start + len(SCENE_LINE):line_end]).decode("ascii").split())
        version, meta_len = int(fields["FORMAT_VERSION"]), int(fields["META_BYTES"])
    except (ValueError, KeyError, UnicodeDecodeError):
        raise PyradError(f"{printable(source)}: damaged compiled scene header") from None
    if version < FORMAT_VERSION:
        raise PyradError(f"{printable(source)}: compiled by an older pyrad (scene format {version}, this "
                         f"pyrad reads {FORMAT_VERSION}); run pyrad oconv on it again")
    if version > FORMAT_VERSION:
        raise PyradError(f"{printable(source)}: compiled by a newer pyrad (scene format {version}, this "
                         f"pyrad reads {FORMAT_VERSION}); update pyrad or run oconv again")
    return line_end + 1, meta_len


def scene_from_buffer(buffer, source: str = "scene") -> Scene:
    """A Scene viewing ``buffer`` (bytes or an mmap) without copying its arrays; every field
    is checked first (pyrad.scene.validate): a compiled scene is untrusted input."""
    meta_start, meta_len = _parse_header(buffer, source)
    try:
        meta = json.loads(bytes(buffer[meta_start:meta_start + meta_len]))
    except (ValueError, UnicodeDecodeError, RecursionError):
        raise PyradError(f"{printable(source)}: damaged compiled scene metadata") from None
    try:
        validate.check_metadata(meta, ARRAYS)
        scene = _scene_from_metadata(buffer, meta, meta_start + meta_len, source)
        validate.check_scene(scene, SURFACE_TYPES)
    except validate.InvalidScene as err:
        raise PyradError(f"{printable(source)}: damaged compiled scene: {err}") from None
    return scene


def _scene_from_metadata(buffer, meta: dict, meta_end: int, source: str) -> Scene:
    data_start = -(-meta_end // _ALIGN) * _ALIGN
    arrays = {}
    for name, (dtype, _) in ARRAYS.items():
        entry = meta["arrays"].get(name)
        if entry is None:
            continue
        shape = tuple(entry["shape"])
        count = math.prod(shape) if shape else 0   # Python ints: no overflow
        offset = data_start + entry["offset"]
        if offset + count * np.dtype(dtype).itemsize > len(buffer):
            raise PyradError(f"{printable(source)}: compiled scene is truncated")
        arrays[name] = np.frombuffer(buffer, dtype=dtype, count=count,
                                     offset=offset).reshape(shape)
    bounds = meta.get("bounds")
    return Scene(arrays=arrays,
                 modifiers=[ModifierRecord.from_json(m) for m in meta["modifiers"]],
                 volumes=meta["volumes"], files=meta["files"],
                 bounds=tuple(bounds) if bounds else None, info=meta.get("info", {}))


def load(path: str | os.PathLike) -> Scene:
    """Load a compiled scene, memory-mapped ('-' reads standard input into memory)."""
    if str(path) == "-":
        import sys
        return scene_from_buffer(sys.stdin.buffer.read(), "standard input")
    try:
        with open(path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            if size == 0:
                raise PyradError(f"{path}: empty file, not a compiled scene")
            buffer = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
    except OSError as exc:
        raise PyradError(f"cannot open compiled scene '{path}': {exc.strerror}") from None
    return scene_from_buffer(buffer, str(path))


def is_compiled_scene(path: str | os.PathLike) -> bool:
    try:
        with open(path, "rb") as f:
            head = f.read(1 << 16)
    except OSError:
        return False
    end = head.find(b"\n\n")
    return head.startswith(MAGIC) and end >= 0 and b"\n" + FORMAT_LINE in head[:end + 1]


__all__ = ["Scene", "ModifierRecord", "MAGIC", "FORMAT_VERSION", "SURFACE_TYPES",
           "SURFACE_TYPE_CODE", "write_scene", "save", "load", "scene_from_buffer",
           "is_compiled_scene"]
