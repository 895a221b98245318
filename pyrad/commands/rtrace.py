"""pyrad rtrace: trace rays read from standard input through a compiled scene.

Radiance's rtrace (src/rt/rtmain.c, rtrace.c) with its options and formats. Rays are read in
batches of whatever input is available (so a program that writes one ray and waits for the
answer gets it at once), traced together, and their records written before the next batch is
read: memory stays bounded whatever the length of the input.
"""

from __future__ import annotations

import datetime
import os
import select
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from pyrad.version import __version__
from pyrad.diagnostics import set_warnings_enabled, warn
from pyrad.errors import PyradError, UsageError
from pyrad.options import check_bool, expand_option_files, parse_int, unknown_option
from pyrad.render import rtrace_output as out
from pyrad.render.interaction import Shading
from pyrad.render.options_help import (RENDER_NOT_SUPPORTED, RENDER_OPTIONS_HELP)
from pyrad.render.option_loop import option_value, read_options
from pyrad.render.params import RenderParams, apply_render_option
from pyrad.render.rays import RayBatch

HELP = f"""\
usage: pyrad rtrace [options] [@file] scene.oct < rays
       pyrad rtrace [options] -defaults

Trace the rays given on standard input (xorg yorg zorg xdir ydir zdir; the direction need
not be unit) through a scene compiled by pyrad oconv, writing one record per ray. A zero
direction asks for a flush: a bogus record (zero values, the previous ray's origin and
direction) is written and the output flushed.

rtrace options:
  -f[adf][adfc]  input/output format: a ascii, f float, d double, c RGBE colour (output,
                 with -ov only; add -x and -y for a valid picture). One letter sets both.
  -oSPEC     output fields: o origin, d direction, v value, V contribution, w weight,
             W coefficient, l effective length, L first distance, c (u,v), p point,
             n perturbed normal, N unperturbed normal, s surface, m modifier, M material,
             ~ a tilde
  -h[+-]     header on output (default on)
  -x res     flush interval; with -y, the x resolution (a resolution line is written)
  -y res     stop after res scanlines of -x rays (0: at end of input)
  -I[+-]     irradiance at each input point, the direction being the surface normal
  -ld[+-]    limit each ray to the length of its input direction
  -n N       tracing threads (pyrad uses threads in one process, not N processes)
  -pRGB      standard RGB output (the default and the only output)
  -e file    append errors and warnings to file
  -w[+-]     warnings
  -defaults  print the option values and exit     -version  print the version
  @file      read options from file

{RENDER_OPTIONS_HELP}(rtrace's defaults differ from rpict's: -defaults prints them.)

Not supported (rejected with a message): -ot, -oT (ray trees), -or, -oR, -ox, -oX (mirrored
and unmirrored parts of the value), -te mod, -ti mod, -tE file, -tI file (trace lists),
-co (spectral output), -pc xr yr xg yg xb yb xw yw, -pXYZ, -pY, -pS, -pM (outputs other than
RGB), -P pfile, -PP pfile (persistent processes),
{RENDER_NOT_SUPPORTED}.
"""

FORMAT_NAMES = {"a": "ascii", "f": "float", "d": "double", "c": "32-bit_rle_rgbe"}
RAY_BYTES = {"f": 24, "d": 48}
READ_TARGET = 1 << 20          # bytes gathered per batch when input keeps coming
ASCII_WORD_LIMIT = 64          # longer words are not numbers (Radiance reads 32-char words)


@dataclass
class Options:
    params: RenderParams = field(default_factory=RenderParams.for_rtrace)
    input_format: str = "a"
    output_format: str = "a"
    spec: str = "v"
    header: bool = True
    xres: int = 0
    yres: int = 0
    immediate_irradiance: bool = False
    limit_distance: bool = False
    threads: int = 2
    warnings: bool = True
    error_file: str | None = None
    defaults: bool = False
    version: bool = False
    octree: str | None = None
    header_args: list[str] = field(default_factory=list)


# ----- options -----------------------------------------------------------------------------

def parse_options(argv: list[str]) -> Options:
    words = expand_option_files(list(argv))
    opts = Options()
    i = read_options(words, lambda words, i: _apply_option(opts, words, i),
                     done=lambda: opts.version)
    if opts.version:
        return opts
    rest = words[i:]
    opts.header_args = ["rtrace", *words[:i]]
    if opts.defaults:
        return opts
    opts.params.check()   # unsupported render settings (-me ...) are refused before any work
    if not rest:
        raise UsageError("missing octree argument (a scene compiled by pyrad oconv)")
    if len(rest) > 1:
        raise UsageError(f"command line error at '{rest[1]}' (one scene after the options)")
    opts.octree = rest[0]
    _check_consistency(opts)
    return opts


def _apply_option(opts: Options, words: list[str], i: int) -> int:
    """Apply the option at ``words[i]``, in rtmain.c's order; returns the words it took."""
    word = words[i]
    if word == "-version":
        opts.version = True
        return 1
    if word == "-defaults":
        opts.defaults = True
        return 1
    return apply_render_option(opts.params, words, i) or _rtrace_option(opts, words, i)


def _rtrace_option(opts: Options, words: list[str], i: int) -> int:
    """Apply one rtrace-only option; returns the words consumed."""
    word = words[i]
    letter = word[1:2]
    if word in ("-n", "-x", "-y"):
        value = parse_int(option_value(words, i), word)
        if word == "-n":
            if value <= 0:
                raise UsageError("bad number of processes (-n)")
            opts.threads = value
        elif word == "-x":
            opts.xres = value
        else:
            opts.yres = value
        return 2
    if word == "-e":
        opts.error_file = option_value(words, i)
        return 2
    if letter == "w":
        opts.warnings = check_bool(word, 2, opts.warnings)
        return 1
    if word.startswith("-ld"):
        opts.limit_distance = check_bool(word, 3, opts.limit_distance)
        return 1
    if letter == "I":
        opts.immediate_irradiance = check_bool(word, 2, opts.immediate_irradiance)
        return 1
    if letter == "h":
        opts.header = check_bool(word, 2, opts.header)
        return 1
    if letter == "f":
        _format_option(opts, word)
        return 1
    if letter == "o":
        opts.spec = word[2:]
        try:
            out.parse_output_spec(opts.spec)
        except UsageError as exc:
            raise UsageError(f"{word}: {exc}") from None
        return 1
    if word == "-pRGB":
        return 1          # standard RGB output: what pyrad writes
    if letter == "p" and word[2:] in ("XYZ", "Y", "S", "M", "c"):
        raise UsageError(f"{word}: only RGB output is supported (-pRGB)")
    if word.startswith("-co"):
        raise UsageError(f"{word}: spectral output is not supported; pyrad renders in RGB")
    if letter == "t" and word[2:3] in ("i", "I", "e", "E"):
        raise UsageError(f"{word}: trace include/exclude lists apply only to ray-tree output "
                         "(-o...t), which pyrad does not support")
    if letter == "P":
        raise UsageError(f"{word}: persistent rtrace processes are not supported by pyrad")
    raise unknown_option(word)


def _format_option(opts: Options, word: str) -> None:
    if len(word) < 3 or word[2] not in "afd" or len(word) > 4 or \
            (len(word) == 4 and word[3] not in "afdc"):
        raise UsageError(f"bad format option '{word}' (-f[adf][adfc])")
    opts.input_format = word[2]
    opts.output_format = word[3] if len(word) == 4 else word[2]


def _check_consistency(opts: Options) -> None:
    out.parse_output_spec(opts.spec)
    if opts.output_format == "c" and opts.spec != "v":
        raise UsageError("color format (-f?c) only with -ov")
    if (opts.params.irradiance or opts.immediate_irradiance) and out.cast_only(opts.spec):
        raise UsageError("-I+ and -i+ options require some value output")
    if opts.xres < 0 or opts.yres < 0:
        raise UsageError("-x and -y must not be negative")


def defaults_text(opts: Options) -> str:
    lines = []
    if opts.immediate_irradiance:
        lines.append("-I+\t\t\t\t# immediate irradiance on")
    lines += [
        f"-n {opts.threads:<2d}\t\t\t\t# number of tracing threads",
        f"-x {opts.xres:<9d}\t\t\t# "
        + ("x resolution" if opts.xres and opts.yres else "flush interval"),
        f"-y {opts.yres:<9d}\t\t\t# y resolution",
        "-ld+\t\t\t\t# limit distance on" if opts.limit_distance
        else "-ld-\t\t\t\t# limit distance off",
        f"-h{'+' if opts.header else '-'}\t\t\t\t# "
        + ("output header" if opts.header else "no header"),
        f"-f{opts.input_format}{opts.output_format}\t\t\t\t# format input/output = "
        f"{_format_label(opts.input_format)}/{_format_label(opts.output_format)}",
        f"-o{opts.spec:<9s}\t\t\t# output",
        "-w+\t\t\t\t# warning messages on" if opts.warnings
        else "-w-\t\t\t\t# warning messages off",
    ]
    return "\n".join(lines) + "\n" + opts.params.defaults_text()


def _format_label(letter: str) -> str:
    return FORMAT_NAMES[letter]


# ----- input -------------------------------------------------------------------------------

class RayReader:
    """Reads input rays in batches: (m, 6) float64 records, plus any error met after them.

    Each batch holds what is available now (at most about READ_TARGET bytes), so an
    interactive writer is answered without waiting for more input. A short record at the
    end of the input or a word that is not a number is an error naming the ray."""

    def __init__(self, stream, fmt: str):
        self.fd = stream.fileno()
        self.fmt = fmt
        self.pending = b""
        self.records_read = 0
        self.eof = False

    def _read_available(self) -> bytes:
        data = os.read(self.fd, READ_TARGET)
        chunks = [data]
        total = len(data)
        while data and total < READ_TARGET and _readable_now(self.fd):
            data = os.read(self.fd, READ_TARGET - total)
            chunks.append(data)
            total += len(data)
        if not data:
            self.eof = True
        return b"".join(chunks)

    def batches(self):
        while not self.eof:
            data = self.pending + self._read_available()
            if self.fmt == "a":
                records, error = self._ascii(data)
            else:
                records, error = self._binary(data)
            if len(records) or error:
                yield records, error
                if error:
                    return

    def _binary(self, data: bytes):
        size = RAY_BYTES[self.fmt]
        whole = len(data) // size * size
        self.pending = data[whole:]
        dtype = "<f4" if self.fmt == "f" else "<f8"
        dtype = np.dtype(dtype).newbyteorder("=")
        records = np.frombuffer(data[:whole], dtype).reshape(-1, 6).astype(np.float64)
        error = None
        bad = ~np.isfinite(records).all(axis=1)
        if bad.any():
            first = int(np.argmax(bad))
            error = PyradError(f"input ray {self.records_read + first + 1}: not a finite number")
            records = records[:first]
        elif self.eof and self.pending:
            error = PyradError(f"input ends inside ray {self.records_read + len(records) + 1}: "
                               f"{len(self.pending)} bytes left over (a -f{self.fmt} ray is "
                               f"{size} bytes)")
        self.records_read += len(records)
        return records, error

    def _ascii(self, data: bytes):
        if not self.eof and data and not data[-1:].isspace():
            cut = max(data.rfind(b) for b in (b" ", b"\n", b"\t", b"\r"))
            self.pending, data = data[cut + 1:], data[:cut + 1]
        else:
            self.pending = b""
        words = data.split()
        whole = len(words) // 6 * 6
        self.pending = b" ".join(words[whole:]) + b" " + self.pending \
            if whole < len(words) else self.pending
        values, error = _parse_numbers(words[:whole], self.records_read)
        records = values.reshape(-1, 6)
        if error is None and self.eof and words[whole:]:
            leftover = len(words) - whole
            error = PyradError(f"input ends inside ray {self.records_read + len(records) + 1}: "
                               f"{leftover} of its 6 numbers given")
        self.records_read += len(records)
        return records, error


def _readable_now(fd: int) -> bool:
    try:
        ready, _, _ = select.select([fd], [], [], 0)
    except (OSError, ValueError):
        return False
    return bool(ready)


def _parse_numbers(words: list[bytes], ray_offset: int):
    """Floats of whole records; on a bad word, the records before its ray and an error."""
    if not words:
        return np.zeros(0), None
    try:
        values = np.array(words).astype(np.float64)
        if np.isfinite(values).all() and max(map(len, words)) <= ASCII_WORD_LIMIT:
            return values, None
    except ValueError:
        pass
    for k, word in enumerate(words):   # error path only: find the first bad word
        try:
            ok = len(word) <= ASCII_WORD_LIMIT and np.isfinite(float(word))
        except ValueError:
            ok = False
        if not ok:
            ray = k // 6
            text = word[:40].decode("latin-1")
            error = PyradError(f"input ray {ray_offset + ray + 1}: '{text}' is not a number")
            return np.array(words[:ray * 6]).astype(np.float64), error
    raise AssertionError("unreachable")


# ----- header ------------------------------------------------------------------------------

def header_bytes(opts: Options, scene) -> bytes:
    from pyrad.image.header import format_command
    lines = ["#?RADIANCE"]
    command = scene.info.get("command") if isinstance(scene.info, dict) else None
    if command:
        lines.append(command)
    lines.append(format_command(opts.header_args))
    lines.append(f"SOFTWARE= pyrad {__version__}")
    now = time.time()
    lines.append("CAPDATE= " + time.strftime("%Y:%m:%d %H:%M:%S", time.localtime(now)))
    lines.append("GMT= " + datetime.datetime.fromtimestamp(now, datetime.timezone.utc)
                 .strftime("%Y:%m:%d %H:%M:%S"))
    ncomp = out.component_count(opts.spec)
    if ncomp > 0:
        lines.append(f"NCOMP={ncomp}")
    if opts.output_format in "fd":
        lines.append(f"BigEndian={int(sys.byteorder == 'big')}")
    lines.append(f"FORMAT={FORMAT_NAMES[opts.output_format]}")
    return ("\n".join(lines) + "\n\n").encode("latin-1", "replace")


# ----- tracing a batch -----------------------------------------------------------------------

@dataclass
class RayState:
    """The last traced ray (Radiance's static thisray): a flush record repeats its origin
    and direction."""

    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    direction: np.ndarray = field(default_factory=lambda: np.zeros(3))


class BatchTracer:
    def __init__(self, ctx, opts: Options):
        self.ctx = ctx
        self.opts = opts
        self.state = RayState()
        self.needs_values = bool(set(opts.spec) & set("vV"))

    def records(self, rays: np.ndarray) -> bytes:
        """The output of one batch of input records (m, 6)."""
        m = len(rays)
        direction = rays[:, 3:]
        length, unit = radiance_normalize(direction)
        flush = length == 0.0
        live = np.flatnonzero(~flush)
        origin_in = rays[live, :3]
        unit = unit[live]
        tmax = length[live] if self.opts.limit_distance else np.full(len(live), np.inf)
        if self.opts.immediate_irradiance:
            ray_origin, ray_dir, values, hit = self._irradiance(origin_in, unit)
        else:
            ray_origin, ray_dir = origin_in, unit
            values = self._values(origin_in, unit, tmax)
            hit = self._geometry(origin_in, unit, tmax)
        columns = self._columns(m, live, ray_origin, ray_dir, tmax, values, hit)
        return self._encode(columns, m)

    def _values(self, origin, direction, tmax) -> np.ndarray | None:
        if not self.needs_values or not len(origin):
            return np.zeros((len(origin), 3)) if self.needs_values else None
        from pyrad.render.rays import RayBatch
        batch = RayBatch.primary(origin, direction, tmax)
        return self.ctx.trace(batch, slots=len(origin))

    def _geometry(self, origin, direction, tmax):
        geometric = set(self.opts.spec) & set("lLpnNsmM")
        if not geometric:
            return None
        return out.first_hit(self.ctx, origin, direction, tmax)

    def _irradiance(self, point, normal):
        """-I: Radiance's rayirrad. The ray starts 1.1e-4 above the point looking down the
        normal and "hits" a white Lambertian surface 1e-5 along, facing the normal."""
        ray_origin = point + 1.1e-4 * normal
        ray_dir = -normal
        values = immediate_irradiance(self.ctx, ray_origin, ray_dir)
        hit = out.FirstHit.nothing(ray_origin + 1e-5 * ray_dir)
        hit.kind[:] = out.IRRADIANCE_POINT
        hit.t[:] = 1e-5
        return ray_origin, ray_dir, values, hit

    def _columns(self, m, live, ray_origin, ray_dir, tmax, values, hit):
        """All output fields for the m records; flush records get Radiance's bogus ray."""
        origin, direction = self._repeat_last_ray(m, live, ray_origin, ray_dir)
        if hit is not None:
            full = out.FirstHit.nothing(origin)
            for name in ("kind", "t", "point", "normal", "surface"):
                getattr(full, name)[live] = getattr(hit, name)
        columns = []
        for letter in self.opts.spec:
            columns.append(self._column(letter, m, live, origin, direction, tmax, values,
                                        hit, full if hit is not None else None))
        return columns

    def _repeat_last_ray(self, m, live, ray_origin, ray_dir):
        origin = np.empty((m, 3))
        direction = np.empty((m, 3))
        last = np.full(m, -1, np.int64)
        last[live] = np.arange(len(live))
        last = np.maximum.accumulate(last)
        before = last < 0
        origin[before], direction[before] = self.state.origin, self.state.direction
        origin[~before] = ray_origin[last[~before]]
        direction[~before] = ray_dir[last[~before]]
        if len(live):
            self.state = RayState(ray_origin[-1].copy(), ray_dir[-1].copy())
        return origin, direction

    def _column(self, letter, m, live, origin, direction, tmax, values, hit, full):
        C = out.Column
        if letter == "o":
            return C(origin)
        if letter == "d":
            return C(direction)
        if letter in "vV":
            column = np.zeros((m, 3))
            column[live] = values.astype(np.float32)     # Radiance's colours are floats
            return C(column)
        if letter == "w":
            return C(np.ones((m, 1)))
        if letter == "W":
            return C(np.ones((m, 3)))
        if letter == "c":
            self._check_no_meshes()
            return C(np.zeros((m, 2)))
        if letter == "~":
            return C(np.full(m, "~\t", dtype=object), text=True)
        if letter == "L":
            return C(full.t[:, None])
        if letter == "p":
            return C(full.point)
        if letter == "N":
            return C(full.normal)
        if letter in out.NAME_LETTERS:
            return C(out.name_column(self.ctx, full, letter), text=True)
        if letter == "n":
            normal = np.zeros((m, 3))
            if len(live):
                normal[live] = out.perturbed_normals(self.ctx, hit, origin[live],
                                                     direction[live])
            return C(normal)
        if letter == "l":
            length = np.full(m, out.FHUGE)
            if len(live):
                length[live] = out.effective_lengths(self.ctx, hit, direction[live], tmax)
            return C(length[:, None])
        raise AssertionError(letter)

    def _check_no_meshes(self) -> None:
        if any(v.get("type") == "mesh" for v in self.ctx.scene.volumes):
            raise PyradError("-oc: (u,v) coordinates of meshes are not supported by pyrad yet")

    def _encode(self, columns, m) -> bytes:
        fmt = self.opts.output_format
        if fmt == "a":
            return out.encode_ascii(columns, m)
        if fmt == "c":
            return out.encode_rgbe(columns[0].values)
        return out.encode_binary(columns, m, np.float32 if fmt == "f" else np.float64)


def radiance_normalize(vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lengths, unit vectors) computed as Radiance's normalize() does, bit for bit: the
    squared length left to right; within 1e-6 of 1 a first-order approximation."""
    v = np.asarray(vectors, np.float64)
    square = v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1] + v[:, 2] * v[:, 2]
    near_one = (square <= 1.0 + 1e-6) & (square >= 1.0 - 1e-6)
    with np.errstate(divide="ignore"):
        root = np.sqrt(square)
        length = np.where(near_one, 0.5 + 0.5 * square, root)
        factor = np.where(near_one, 2.0 - length, 1.0 / np.where(square == 0, 1.0, root))
    length[square == 0] = 0.0
    return length, v * factor[:, None]


def immediate_irradiance(ctx, ray_origin: np.ndarray, ray_dir: np.ndarray) -> np.ndarray:
    """Irradiance at ray_origin + 1e-5 ray_dir on a surface facing -ray_dir (rtrace -I),
    shaded with the integrator's white Lambertian (Radiance's Lamb: plastic, reflectance pi)."""
    n = len(ray_origin)
    if n == 0:
        return np.zeros((0, 3))
    batch = RayBatch.primary(ray_origin, ray_dir)
    shading = Shading(batch, ray_origin + 1e-5 * ray_dir, -ray_dir, np.full(n, 1e-5),
                      np.full(n, -1, np.int64), np.zeros((n, 2)))
    return ctx.shade_hits(shading, ctx.lambertian().shade)


# ----- the command ---------------------------------------------------------------------------

def _open_error_file(opts: Options) -> None:
    try:
        stream = open(opts.error_file, "a", buffering=1)
    except OSError as exc:
        raise PyradError(f"cannot open error file '{opts.error_file}': {exc.strerror}") from None
    from pyrad.image.header import format_command
    stream.write(f"**************\n*** PID {os.getpid():5d}: "
                 f"{format_command(opts.header_args + [opts.octree or ''])}\n")
    sys.stderr = stream


def make_context(opts: Options, scene):
    from pyrad.render.integrator import RenderContext
    opts.params.draw_seed()
    ctx = RenderContext(scene, opts.params, threads=opts.threads)
    from pyrad.render.ambient.ambfile import open_for_render
    open_for_render(ctx, "rtrace", opts.octree)   # -af: a wrong file is refused now
    return ctx


def main(argv: list[str]) -> int:
    opts = parse_options(argv)
    if opts.version:
        print(f"pyrad {__version__} rtrace")
        return 0
    if opts.defaults:
        sys.stdout.write(defaults_text(opts))
        return 0
    set_warnings_enabled(opts.warnings)
    if opts.error_file:
        _open_error_file(opts)
    from pyrad.scene.compiled import load
    scene = load(opts.octree)
    ctx = make_context(opts, scene)
    stdout = sys.stdout.buffer
    if opts.header:
        stdout.write(header_bytes(opts, scene))
    if opts.xres > 0 and opts.yres > 0:
        from pyrad.image.header import PIXSTANDARD, Resolution
        stdout.write(Resolution(PIXSTANDARD, opts.xres, opts.yres).line().encode())
    stdout.flush()
    run(ctx, opts, sys.stdin.buffer, stdout)
    return 0


def run(ctx, opts: Options, source, sink) -> None:
    """Trace every input ray (until -x * -y records when both are set, -y with -x <= 1)."""
    remaining = opts.xres * opts.yres if opts.xres > 1 else opts.yres
    tracer = BatchTracer(ctx, opts)
    reader = RayReader(source, opts.input_format)
    for records, error in reader.batches():
        if remaining:
            records = records[:remaining]
        if len(records):
            sink.write(tracer.records(records))
            sink.flush()
        if error is not None and not (remaining and len(records) == remaining):
            raise error
        if remaining:
            remaining -= len(records)
            if remaining == 0:
                return
    if remaining:
        warn("unexpected EOF on input")
