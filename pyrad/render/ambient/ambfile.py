"""Ambient files (-af): the irradiance cache's records on disk, in Radiance 6's own format.

pyrad writes and reads exactly the files Radiance's rpict/rtrace -af write (src/rt/ambio.c,
ambient.c), so Radiance's ``lookamb`` reads pyrad's files and pyrad reuses Radiance's.

File layout
-----------
1. A Radiance information header (text lines, ended by an empty line)::

       #?RADIANCE
       rpict -av 0 0 0 -aw 0 -ab 1 -aa 0.2 -ad 512 -as 128 -ar 64 -dr 1 -ds 0.25 -dt 0.05
             -dc 0.5 -ss 1 -st 0.15 -lr 7 -lw 0.0001 -cw 380 780 -cs 3 scene.oct   (one line)
       SOFTWARE= pyrad 0.1.0
       CAPDATE= 2024:01:31 12:00:00
       GMT= 2024:01:31 12:00:00
       PYRAD_SCENE= sha256:<64 hex digits>        (pyrad only: the scene's fingerprint)
       PYRAD_AMBLIST= -ae name ...                (pyrad only: -ae/-ai list, or "none")
       WAVELENGTH_SPLITS= 780 588 480 380
       NCOMP=3
       FORMAT=Radiance_ambval

   The command line is Radiance's (initambfile): the options that shape records, the
   program name first and the octree (pyrad: compiled scene) name last.
2. The magic number 561 as a 2-byte big-endian integer.
3. Records of 67 bytes each (writambval), all integers big-endian:

   ====== ===== ===============================================================
   offset bytes field
   ====== ===== ===============================================================
   0      1     lvl: ambient level of the parent ray (0..255)
   1      5     weight (float, see below)
   6      15    position x, y, z (3 floats)
   21     4     ndir: the oriented unperturbed normal, encodedir() code (int32)
   25     4     udir: the u axis (first Hessian eigenvector), encodedir() code
   29     10    radius u, v (2 floats)
   39     10    position gradient u, v (2 floats)
   49     10    direction gradient u, v (2 floats)
   59     4     corral: light-leak sector flags (uint32)
   63     4     value: RGBE (Radiance's setcolr)
   ====== ===== ===============================================================

   A "float" is Radiance's portable putflt(): frexp(f) = (m, e); the 4-byte signed integer
   trunc(m x (2^31 - 1)) then the exponent as one signed byte (e > 127 saturates, e < -128
   is zero). Reading gives (l + 0.5 - (l < 0)) / (2^31 - 1) x 2^e (0 stays 0): about 9
   significant digits. Values are first rounded to float32, as Radiance keeps them.
   encodedir() packs a unit vector into 32 bits (max error 0.0058 degrees; 0 = no vector).
   The value is RGBE: 8-bit mantissas sharing an exponent (within 1/256 of the largest).

Precision of a round trip: positions, radii and gradients to float32, directions to the
encodedir() grid, values to RGBE; level, corral exactly.

Checks (pyrad refuses a file that does not fit; Radiance itself only checks the format)
---------------------------------------------------------------------------------------
* FORMAT must be Radiance_ambval, NCOMP 3, WAVELENGTH_SPLITS the RGB default (pyrad renders
  RGB only), and the magic number must follow the header: else "not a usable ambient file";
* the ambient options Radiance records (-av -aw -ab -aa -ad -as -ar) must equal the render's
  (compared as printed with %g): else refused, naming the file and each mismatch;
* the other recorded options (-dr -ds -dt -dc -ss -st -lr -lw) only warn when they differ;
* PYRAD_SCENE must equal the fingerprint of the scene being rendered (a SHA-256 of the
  compiled scene's geometry arrays, modifiers and referenced files' contents): else refused.
  A file without it (written by Radiance) is used with a warning that its scene cannot be
  verified; PYRAD_AMBLIST, when present, must match the -ae/-ai list.

Records that fail Radiance's ambvalOK() tests (non-finite or huge numbers, zero direction
codes, weight outside (0,1], radii not 0 < rad[0] <= rad[1]) end the readable part of a file.

Sharing and crashes
-------------------
Records are appended per batch, as they are made: one write() of whole records under an
exclusive POSIX record lock on the whole file (fcntl.lockf: the same lock Radiance's
aflock() takes with F_SETLKW, so pyrad and Radiance processes exclude each other too).
Before each append the records other processes added since our last look are read (under the
lock) and handed to our cache: Radiance's ambsync(). A tail that is not a whole record, or a
record that fails the checks, is what a killed process leaves: it is reported (warning), cut
off (under the lock, so no live writer is mid-write), and reading goes on with what was
complete. A file that cannot be opened for writing is read once with a warning and then left
alone (Radiance's read-only case). -aa 0 uses no cache, so no file is opened (warning).
POSIX locks are per process: two AmbientFile objects on one file in one process do not
exclude each other (pyrad opens one per render).
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import stat
import time
from dataclasses import dataclass

import numpy as np

from pyrad.diagnostics import warn
from pyrad.errors import PyradError
from pyrad.image.rgbe import float_to_rgbe, rgbe_to_float
from pyrad.render.ambient.records import AmbientRecords

AMBMAGIC = 561
AMBFMT = "Radiance_ambval"
RECORD_SIZE = 67                      # AMBVALSIZ for 3 colour components
RGB_SPLITS = (780.0, 588.0, 480.0, 380.0)
FHUGE = 1e10
FTINY = 1e-6
_FLT_SCALE = 0x7FFFFFFF
DCSCALE = 11584.5                     # encodedir's ((1 << 13) - 0.5) * sqrt(2)
_F1X, _F2Z, _F1SFT, _F2SFT, _FMASK = 0o10, 0o20, 5, 18, 0x1FFF

# Options Radiance writes in the header, in its order: (option, RenderParams field, count).
AMBIENT_OPTIONS = (("-av", "ambient_value", 3), ("-aw", "ambient_value_weight", 1),
                   ("-ab", "ambient_bounces", 1), ("-aa", "ambient_accuracy", 1),
                   ("-ad", "ambient_divisions", 1), ("-as", "ambient_supersamples", 1),
                   ("-ar", "ambient_resolution", 1))
OTHER_OPTIONS = (("-dr", "direct_relays", 1), ("-ds", "direct_sampling", 1),
                 ("-dt", "direct_threshold", 1), ("-dc", "direct_certainty", 1),
                 ("-ss", "specular_sampling", 1), ("-st", "specular_threshold", 1),
                 ("-lr", "max_depth", 1), ("-lw", "min_weight", 1))
_ARITY = {name: count for name, _, count in AMBIENT_OPTIONS + OTHER_OPTIONS}
_ARITY.update({"-cw": 2, "-cs": 1})

# byte layout of one record: field -> (offset, length)
_LAYOUT = {"lvl": (0, 1), "weight": (1, 5), "pos": (6, 15), "ndir": (21, 4), "udir": (25, 4),
           "rad": (29, 10), "gpos": (39, 10), "gdir": (49, 10), "corral": (59, 4),
           "value": (63, 4)}


# ----- Radiance's portable numbers ---------------------------------------------------------------

def put_floats(values: np.ndarray) -> np.ndarray:
    """putflt() for every value: (...,) floats -> (..., 5) bytes."""
    f = np.asarray(values, np.float64)
    mant, exp = np.frexp(f)
    m = np.trunc(mant * _FLT_SCALE).astype(np.int64)          # C's (long) conversion
    over = exp > 127
    m = np.where(over, np.where(m > 0, _FLT_SCALE, -_FLT_SCALE), m)
    exp = np.where(over, 127, exp)
    under = exp < -128
    m = np.where(under, 0, m)
    exp = np.where(under, 0, exp)
    out = np.empty(f.shape + (5,), np.uint8)
    out[..., :4] = _big_endian(m, 4)
    out[..., 4] = (exp.astype(np.int64) & 0xFF).astype(np.uint8)
    return out


def get_floats(data: np.ndarray) -> np.ndarray:
    """getflt() for (..., 5) bytes -> (...,) float64."""
    data = np.asarray(data, np.uint8)
    m = _from_big_endian(data[..., :4], signed=True).astype(np.float64)
    exp = data[..., 4].astype(np.int8).astype(np.int64)
    d = (m + 0.5 - (m < 0)) * (1.0 / _FLT_SCALE)
    return np.where(m == 0, 0.0, np.ldexp(d, exp))


def _big_endian(values: np.ndarray, size: int) -> np.ndarray:
    v = np.asarray(values).astype(np.int64)
    shifts = np.arange(size - 1, -1, -1) * 8
    return ((v[..., None] >> shifts) & 0xFF).astype(np.uint8)


def _from_big_endian(data: np.ndarray, signed: bool) -> np.ndarray:
    data = np.asarray(data, np.uint8).astype(np.int64)
    size = data.shape[-1]
    value = np.zeros(data.shape[:-1], np.int64)
    for i in range(size):
        value = (value << 8) | data[..., i]
    if signed:
        top = 1 << (8 * size - 1)
        value = np.where(value >= top, value - (top << 1), value)
    return value


# ----- encodedir / decodedir -------------------------------------------------------------------

def encode_dirs(vectors: np.ndarray) -> np.ndarray:
    """Radiance's encodedir() for unit vectors (N,3) -> int32 codes (0 for a zero vector)."""
    v = np.asarray(vectors, np.float64).reshape(-1, 3)
    negative = v < 0.0
    cd = np.trunc(np.abs(v) * DCSCALE + 0.5).astype(np.int64)
    dc = (negative[:, 0] * 1) | (negative[:, 1] * 2) | (negative[:, 2] * 4)
    x_first = cd[:, 0] <= cd[:, 1]
    dc = dc | np.where(x_first, _F1X | (cd[:, 0] << _F1SFT), cd[:, 1] << _F1SFT)
    cm = np.where(x_first, cd[:, 1], cd[:, 0])
    z_second = cd[:, 2] <= cm
    dc = dc | np.where(z_second, _F2Z | (cd[:, 2] << _F2SFT), cm << _F2SFT)
    dc = np.where(dc == 0, _F1X, dc)                 # 0 is kept for the zero vector
    dc = np.where((cd == 0).all(axis=1), 0, dc)
    return dc.astype(np.uint32).view(np.int32)


def decode_dirs(codes: np.ndarray) -> np.ndarray:
    """Radiance's decodedir(): int32 codes -> (N,3) unit vectors (zeros for code 0)."""
    dc = np.asarray(codes).astype(np.int64).reshape(-1) & 0xFFFFFFFF
    d1 = ((dc >> _F1SFT) & _FMASK) * (1.0 / DCSCALE)
    d2 = ((dc >> _F2SFT) & _FMASK) * (1.0 / DCSCALE)
    der = np.sqrt(np.maximum(1.0 - d1 * d1 - d2 * d2, 0.0))
    # which axis gets d1, d2 and the derived component (decodedir's itab)
    itab = np.array([[1, 0, 2], [0, 1, 2], [1, 2, 0], [0, 2, 1]])
    ndx = ((dc & _F2Z) != 0) * 2 + ((dc & _F1X) != 0)
    out = np.zeros((len(dc), 3))
    rows = np.arange(len(dc))
    out[rows, itab[ndx, 0]] = d1
    out[rows, itab[ndx, 1]] = d2
    out[rows, itab[ndx, 2]] = der
    for axis in range(3):
        out[(dc >> axis) & 1 == 1, axis] *= -1.0
    out[dc == 0] = 0.0
    return out


# ----- records <-> bytes -------------------------------------------------------------------------

def encode_records(records: AmbientRecords) -> bytes:
    """writambval() for every record: len(records) x 67 bytes."""
    n = len(records)
    out = np.zeros((n, RECORD_SIZE), np.uint8)

    def put(name, columns):
        start, size = _LAYOUT[name]
        out[:, start:start + size] = columns.reshape(n, size)

    f32 = lambda a: np.asarray(a, np.float32).astype(np.float64)   # Radiance keeps floats
    put("lvl", (records.level.astype(np.int64) & 0xFF).astype(np.uint8))
    put("weight", put_floats(f32(records.weight)))
    put("pos", put_floats(f32(records.position)))
    put("ndir", _big_endian(encode_dirs(records.normal), 4))
    put("udir", _big_endian(encode_dirs(records.udir), 4))
    put("rad", put_floats(f32(records.radius)))
    put("gpos", put_floats(f32(records.gpos)))
    put("gdir", put_floats(f32(records.gdir)))
    put("corral", _big_endian(records.corral.astype(np.int64), 4))
    put("value", float_to_rgbe(records.value))
    return out.tobytes()


def decode_records(data: bytes) -> tuple[AmbientRecords, int]:
    """readambval() over whole records: (the records before the first bad one, their count).

    A record is bad when it fails Radiance's ambvalOK() tests."""
    n = len(data) // RECORD_SIZE
    raw = np.frombuffer(data, np.uint8, n * RECORD_SIZE).reshape(n, RECORD_SIZE)

    def get(name):
        start, size = _LAYOUT[name]
        return raw[:, start:start + size]

    level = get("lvl")[:, 0].astype(np.int16)
    weight = get_floats(get("weight"))
    position = get_floats(get("pos").reshape(n, 3, 5))
    ndir = _from_big_endian(get("ndir"), signed=True)
    udir = _from_big_endian(get("udir"), signed=True)
    radius = get_floats(get("rad").reshape(n, 2, 5))
    gpos = get_floats(get("gpos").reshape(n, 2, 5))
    gdir = get_floats(get("gdir").reshape(n, 2, 5))
    corral = _from_big_endian(get("corral"), signed=False).astype(np.uint32)
    value = rgbe_to_float(np.ascontiguousarray(get("value"))).astype(np.float64)
    ok = _ambval_ok(position, ndir, udir, weight, radius, gpos, gdir, value)
    good = n if ok.all() else int(np.argmin(ok))
    keep = slice(0, good)
    with np.errstate(all="ignore"):
        records = AmbientRecords(position=position[keep], normal=decode_dirs(ndir[keep]),
                                 udir=decode_dirs(udir[keep]), level=level[keep],
                                 weight=weight[keep], radius=radius[keep], gpos=gpos[keep],
                                 gdir=gdir[keep], corral=corral[keep], value=value[keep])
    return records, good


def _ambval_ok(position, ndir, udir, weight, radius, gpos, gdir, value) -> np.ndarray:
    """Radiance's ambvalOK() per record."""
    def bad(a):
        return ((a < -FHUGE) | (a > FHUGE) | ~np.isfinite(a)).any(axis=tuple(range(1, a.ndim)))
    ok = ~bad(position) & (ndir != 0) & (udir != 0)
    ok &= (weight > 0.0) & (weight <= 1.0)
    ok &= ((radius > 0.0) & (radius < FHUGE)).all(axis=1)
    ok &= radius[:, 0] <= radius[:, 1] + FTINY
    ok &= ~bad(gpos) & ~bad(gdir)
    ok &= ((value >= 0.0) & (value < FHUGE)).all(axis=1)
    return ok


# ----- the header ------------------------------------------------------------------------------

def _g(value) -> str:
    return "%g" % value


def _option_words(params) -> list[str]:
    words = []
    for option, name, count in AMBIENT_OPTIONS + OTHER_OPTIONS:
        value = getattr(params, name)
        values = list(value) if count > 1 else [value]
        words += [option] + [_g(v) for v in values]
    return words


def ambient_list_words(params) -> str:
    """The -ae/-ai list as one header value ("none" without one)."""
    if params.ambient_include is None:
        return "none"
    return " ".join(["-ai" if params.ambient_include else "-ae"] + list(params.ambient_list))


def make_header(params, fingerprint: str, program: str = "pyrad",
                octname: str | None = None) -> bytes:
    """The header and magic number Radiance's initambfile(1) writes, plus pyrad's lines."""
    from pyrad.version import __version__
    command = [program] + _option_words(params) + ["-cw", "380", "780", "-cs", "3"]
    if octname:
        command.append(octname)
    now = time.time()
    lines = ["#?RADIANCE", " ".join(command),
             f"SOFTWARE= pyrad {__version__}",
             "CAPDATE= " + time.strftime("%Y:%m:%d %H:%M:%S", time.localtime(now)),
             "GMT= " + time.strftime("%Y:%m:%d %H:%M:%S", time.gmtime(now)),
             f"PYRAD_SCENE= {fingerprint}",
             f"PYRAD_AMBLIST= {ambient_list_words(params)}",
             "WAVELENGTH_SPLITS= " + " ".join(_g(w) for w in RGB_SPLITS),
             "NCOMP=3", f"FORMAT={AMBFMT}"]
    return ("\n".join(lines) + "\n\n").encode() + AMBMAGIC.to_bytes(2, "big")


@dataclass
class Header:
    lines: list[str]
    size: int                   # bytes up to and including the magic number

    def value(self, key: str) -> str | None:
        for line in self.lines:
            if line.startswith(key):
                return line[len(key):].strip()
        return None

    def options(self) -> dict[str, list[str]]:
        """The recorded command line's options (the first line with -ab in it)."""
        for line in self.lines:
            words = line.split()
            if "-ab" not in words:
                continue
            found = {}
            i = 1
            while i < len(words):
                count = _ARITY.get(words[i])
                if count is None:
                    i += 1
                    continue
                found[words[i]] = words[i + 1:i + 1 + count]
                i += 1 + count
            return found
        return {}


def parse_header(data: bytes, path: str) -> Header:
    """Radiance's getheader() + hasambmagic(): the header lines or a clear error."""
    end = data.find(b"\n\n")
    if not data[:1].isascii() or not data[:1].decode("latin-1").isprintable() or end < 0:
        raise PyradError(f'ambient file "{path}": not a Radiance ambient file (no header)')
    lines = data[:end].decode("latin-1").split("\n")
    size = end + 2 + 2
    if len(data) < size or int.from_bytes(data[end + 2:size], "big") != AMBMAGIC:
        raise PyradError(f'ambient file "{path}": not a Radiance ambient file '
                         f'(bad magic number after the header)')
    header = Header(lines, size)
    fmt = header.value("FORMAT=")
    if fmt != AMBFMT:
        raise PyradError(f'ambient file "{path}": format "{fmt}" is not {AMBFMT}')
    ncomp = header.value("NCOMP=")
    if ncomp is not None and ncomp != "3":
        raise PyradError(f'ambient file "{path}": {ncomp} spectral components; pyrad '
                         f'renders RGB (3) only')
    splits = header.value("WAVELENGTH_SPLITS=")
    if splits is not None:
        try:
            values = tuple(float(w) for w in splits.split())
        except ValueError:
            values = ()
        if values != RGB_SPLITS:
            raise PyradError(f'ambient file "{path}": wavelength splits {splits} differ '
                             f'from pyrad\'s RGB {" ".join(_g(w) for w in RGB_SPLITS)}')
    return header


def check_header(header: Header, params, fingerprint: str, path: str) -> None:
    """Refuse a file made for another scene or other ambient options (see module notes)."""
    recorded = header.options()
    mismatches, others = [], []
    for group, out in ((AMBIENT_OPTIONS, mismatches), (OTHER_OPTIONS, others)):
        for option, name, count in group:
            value = getattr(params, name)
            ours = [_g(v) for v in (list(value) if count > 1 else [value])]
            theirs = recorded.get(option)
            if theirs is None:
                if group is AMBIENT_OPTIONS:
                    out.append(f"{option} not recorded")
                continue
            if not _same_numbers(theirs, ours):
                out.append(f"{option} {' '.join(theirs)} in the file, {' '.join(ours)} now")
    if mismatches:
        raise PyradError(f'ambient file "{path}" was made with other ambient options: '
                         + "; ".join(mismatches))
    if others:
        warn(f'ambient file "{path}" was made with other settings (records reused): '
             + "; ".join(others))
    scene = header.value("PYRAD_SCENE=")
    if scene is None:
        warn(f'ambient file "{path}" has no pyrad scene fingerprint (made by Radiance?): '
             f'its scene cannot be verified')
    elif scene != fingerprint:
        raise PyradError(f'ambient file "{path}" was made for another scene (its scene '
                         f'fingerprint {scene[:19]}... differs from this scene\'s '
                         f'{fingerprint[:19]}...)')
    amblist = header.value("PYRAD_AMBLIST=")
    if amblist is not None and amblist != ambient_list_words(params):
        raise PyradError(f'ambient file "{path}" was made with other ambient options: '
                         f'-ae/-ai "{amblist}" in the file, "{ambient_list_words(params)}" now')


def _same_numbers(theirs: list[str], ours: list[str]) -> bool:
    try:
        return len(theirs) == len(ours) and all(
            float(_g(float(a))) == float(b) for a, b in zip(theirs, ours))
    except ValueError:
        return False


# ----- the scene's fingerprint ---------------------------------------------------------------

_NOT_LIGHTING = {"surface_file", "surface_line", "surface_names"}   # where, not what


def scene_fingerprint(scene) -> str:
    """SHA-256 of what shapes light in a compiled scene: its geometry arrays, modifiers
    (types, names, arguments, references) and the contents of the files they use."""
    h = hashlib.sha256(b"pyrad scene fingerprint 1\n")
    for name in sorted(scene.arrays):
        if name in _NOT_LIGHTING:
            continue
        a = np.ascontiguousarray(scene.arrays[name])
        h.update(f"{name} {a.dtype.str} {a.shape}\n".encode())
        h.update(a.tobytes())
    for m in scene.modifiers:
        h.update(json.dumps([m.type, m.name, m.kind, m.modifier, list(m.strings),
                             [float(r) for r in m.reals], sorted((str(k), v) for k, v in
                                                                 (m.refs or {}).items())],
                            default=str).encode())
        for _, path in sorted((str(k), v) for k, v in (m.paths or {}).items()):
            h.update(_file_digest(path))
    h.update(json.dumps(scene.volumes, sort_keys=True, default=str).encode())
    return "sha256:" + h.hexdigest()


def _file_digest(path) -> bytes:
    try:
        with open(path, "rb") as f:
            return hashlib.sha256(f.read()).digest()
    except OSError:
        return str(path).encode()


# ----- the shared file -----------------------------------------------------------------------

class AmbientFile:
    """One open -af file: records loaded at start-up, appends under the lock, syncs."""

    def __init__(self, path: str, fd: int | None, end: int, loaded: AmbientRecords):
        self.path = path
        self._fd = fd               # None: read-only file, already closed
        self._end = end             # the file offset up to which we have read/written
        self._loaded = loaded
        self.records_written = 0
        self.records_read = len(loaded)

    @property
    def writable(self) -> bool:
        return self._fd is not None

    @classmethod
    def open(cls, path: str, scene, params, program: str = "pyrad",
             octname: str | None = None) -> "AmbientFile":
        """Open or create ``path`` for ``scene`` rendered with ``params`` (initambfile)."""
        fingerprint = scene_fingerprint(scene)
        readonly = False
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError:
            try:
                fd = os.open(path, os.O_RDONLY)
                readonly = True
            except OSError as exc:
                raise PyradError(f'cannot open ambient file "{path}": '
                                 f'{exc.strerror}') from None
        if not stat.S_ISREG(os.fstat(fd).st_mode):     # a directory opens read-only
            os.close(fd)
            raise PyradError(f'cannot open ambient file "{path}": not a regular file')
        try:
            _lock(fd, shared=readonly)
            data = _read_all(fd)
            if not data and not readonly:           # a new file: we write its header
                header_bytes = make_header(params, fingerprint, program, octname)
                _write_at(fd, header_bytes, 0)
                return cls(path, fd, len(header_bytes), AmbientRecords.empty())
            header = parse_header(data, path)
            check_header(header, params, fingerprint, path)
            records, good = decode_records(data[header.size:])
            end = header.size + good * RECORD_SIZE
            if end != len(data):
                _report_damage(path, len(data) - end, end)
                if not readonly:
                    os.ftruncate(fd, end)
            if readonly:
                warn(f'loaded {len(records)} values from read-only ambient file "{path}"')
                os.close(fd)
                fd = None
            return cls(path, fd, end, records)
        except BaseException:
            if fd is not None:
                os.close(fd)
            raise
        finally:
            if fd is not None:
                try:
                    _unlock(fd)
                except OSError:
                    pass

    def take_loaded(self) -> AmbientRecords:
        """The records the file held at start-up (handed over once)."""
        loaded, self._loaded = self._loaded, AmbientRecords.empty()
        return loaded

    def save(self, records: AmbientRecords) -> AmbientRecords:
        """Append ``records``; returns the records other processes added meanwhile."""
        if self._fd is None:
            return AmbientRecords.empty()
        data = encode_records(records) if len(records) else b""
        _lock(self._fd, shared=False)
        try:
            others = self._read_new(repair=True)
            if data:
                _write_at(self._fd, data, self._end)
                self._end += len(data)
                self.records_written += len(records)
        finally:
            _unlock(self._fd)
        return others

    def sync(self) -> AmbientRecords:
        """The records other processes appended since our last look."""
        return self.save(AmbientRecords.empty())

    def _read_new(self, repair: bool) -> AmbientRecords:
        size = os.fstat(self._fd).st_size
        if size <= self._end:
            return AmbientRecords.empty()
        data = os.pread(self._fd, size - self._end, self._end)
        records, good = decode_records(data)
        new_end = self._end + good * RECORD_SIZE
        if new_end != size:
            _report_damage(self.path, size - new_end, new_end)
            if repair:
                os.ftruncate(self._fd, new_end)
        self._end = new_end
        self.records_read += good
        return records

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def _report_damage(path: str, nbytes: int, offset: int) -> None:
    whole = nbytes // RECORD_SIZE
    warn(f'ambient file "{path}" corrupted near character {offset}: ignoring its last '
         f'{nbytes} bytes ({whole} values{" and a partial one" if nbytes % RECORD_SIZE else ""})')


def _lock(fd: int, shared: bool) -> None:
    while True:
        try:
            fcntl.lockf(fd, fcntl.LOCK_SH if shared else fcntl.LOCK_EX)
            return
        except InterruptedError:
            continue
        except OSError as exc:
            raise PyradError(f"cannot lock ambient file: {exc.strerror}") from None


def _unlock(fd: int) -> None:
    fcntl.lockf(fd, fcntl.LOCK_UN)


def _read_all(fd: int) -> bytes:
    size = os.fstat(fd).st_size
    return os.pread(fd, size, 0) if size else b""


def _write_at(fd: int, data: bytes, offset: int) -> None:
    view = memoryview(data)
    while len(view):
        written = os.pwrite(fd, view, offset)
        view = view[written:]
        offset += written


# ----- the hooks the renderer calls ----------------------------------------------------------

def open_for_render(ctx, program: str = "pyrad", octname: str | None = None):
    """Open the -af file of a render context at start-up (rpict/rtrace call this so a wrong
    file is refused before rendering); the ambient engine picks it up. None without -af."""
    existing = getattr(ctx, "ambient_file", None)
    if existing is not None:
        return existing
    params = ctx.params
    if not params.ambient_file:
        return None
    if params.ambient_accuracy <= FTINY:
        warn(f'zero ambient accuracy so "{params.ambient_file}" not opened')
        return None
    ctx.ambient_file = AmbientFile.open(params.ambient_file, ctx.scene, params, program,
                                        octname)
    return ctx.ambient_file


def attach_ambient_file(ctx, cache) -> AmbientFile | None:
    """The engine's start-up hook: open the file (if not yet) and load its records."""
    ambient_file = open_for_render(ctx)
    if ambient_file is not None:
        cache.add_records(_storable(ambient_file.take_loaded()))
    return ambient_file


def save_records(ambient_file: AmbientFile | None, cache, records: AmbientRecords) -> None:
    """The engine's hook where records are made: append them, take in others' new ones."""
    if ambient_file is None:
        return
    others = _storable(ambient_file.save(records))
    if len(others):
        cache.add_records(others)


def _storable(records: AmbientRecords) -> AmbientRecords:
    """Records the cache takes: Radiance's makeambient never stores a radius <= FTINY
    (ambvalOK lets tiny ones through, the cache does not)."""
    keep = records.radius[:, 0] > FTINY
    return records if keep.all() else records.subset(keep)
