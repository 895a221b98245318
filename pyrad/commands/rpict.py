"""pyrad rpict: render a picture of a compiled scene (Radiance's rpict).

The command line is Radiance's (pyrad.render.rpict_options); the pixels are sampled the way
rpict samples them (pyrad.render.picture_sampler) and traced through the integrator a band of
scanlines at a time, so memory stays bounded whatever the resolution. Finished scanlines are
written as they come.

Output and recovery follow Radiance: -o refuses to overwrite an existing picture, and claims
its name (O_EXCL) before the first scanline, so a second render to the same name fails; -r FILE
copies the complete scanlines of an interrupted render (and its view and size) and renders the
rest; -ro FILE does that in place. Scanlines are written into the -o picture as they are
finished, as Radiance writes them, so a run stopped by any signal (SIGKILL and the OOM killer
included) leaves exactly what -r/-ro recover; only a failed run (an error) removes the picture.
The -z file is written beside its name and renamed (pyrad.streams.SafeOutput).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import time
from glob import escape as glob_escape
from pathlib import Path

import numpy as np

from pyrad.version import __version__
from pyrad.diagnostics import set_warnings_enabled, warn, warnings_enabled
from pyrad.errors import PyradError
from pyrad.image import Header, open_picture
from pyrad.image.header import PIXSTANDARD, RGBE_FORMAT, Resolution
from pyrad.image.rgbe import encode_scanlines, float_to_rgbe
from pyrad.render.options_help import (RENDER_NOT_SUPPORTED, RENDER_OPTIONS_HELP,
                                      VIEW_OPTIONS_HELP)
from pyrad.render.picture_sampler import render_rows
from pyrad.render.progress import (RenderProgress, attach_meter, process_counts,
                                   stderr_is_terminal)
from pyrad.render.parallel.deferred import DeferredAmbientSampler, defers_ambient
from pyrad.render.parallel.farm import LocalFarm, start_farm
from pyrad.render.parallel.tasks import (ChunkTracer, PictureRecipe, WorkerStart,
                                         for_worker_process)
from pyrad.render.rpict_options import MAXDIV, RpictOptions, parse_rpict_args
from pyrad.render.srcdraw import source_drawer
from pyrad.render.view import View, fit_resolution
from pyrad.streams import SafeOutput, claim_new_file

HELP = f"""\
usage: pyrad rpict [options] [@file] [scene.oct] > picture.hdr
       pyrad rpict [options] -defaults

Render a picture of a compiled scene (made by pyrad oconv) with Radiance's rpict options.
No scene named: read it from standard input.

{VIEW_OPTIONS_HELP}
picture options:
  -x res        maximum x resolution          -y res  maximum y resolution
  -pa rat       pixel aspect ratio, height over width (0: exactly -x by -y)
  -ps N         pixel sample spacing for adaptive sampling (1: trace every pixel)
  -pt frac      pixel sample tolerance: pixels between samples differing more are traced
  -pj frac      pixel sample jitter (0: pixel centres)
  -pm 0, -pd 0  no motion blur, no depth of field (the only values accepted)
  -pRGB         standard RGB output (the default and the only output)

{RENDER_OPTIONS_HELP}
output and reports:
  -o file       write the picture to file (an existing file is never overwritten)
  -z file       write pixel distances to file (one float32 per pixel)
  -r file       recover an interrupted picture into the output; -ro file: in place
  -t sec        report progress on stderr every sec seconds
  -e file       append error messages and reports to file
  -w[+-]        warnings     -defaults  print the option values    -version  print the version
  @file         read options from file

Environment: PYRAD_PROCESSES=N worker processes (default: one per CPU, at most 8; 1: none).
With a shared ambient cache (-ab with -aa > 0) the pixels use one process; at -ab 1 (no -aw)
the workers sample the new ambient records' hemispheres.

Not supported (rejected with a message): -pm frac (motion blur, when non-zero), -pd dia (depth
of field, when non-zero), -pc xr yr xg yg xb yb xw yw (other primaries), -pXYZ (XYZ output),
-S seqstart (view sequences), -P pfile, -PP pfile (persistent processes),
{RENDER_NOT_SUPPORTED}.
"""

SOFTWARE = f"pyrad {__version__}"
STANDARD_PRIMARIES = "PRIMARIES= 0.6400 0.3300 0.2900 0.6000 0.1500 0.0600 0.3333 0.3333"


class RenderInterrupted(Exception):
    """A signal asked us to stop; complete scanlines are kept for recovery."""

    def __init__(self, name: str):
        super().__init__(name)
        self.name = name


def main(argv: list[str]) -> int:
    opts = parse_rpict_args(argv)
    if opts.print_version:
        print(SOFTWARE)
        return 0
    if opts.print_defaults:
        sys.stdout.write(opts.defaults_text())
        return 0
    with _error_file(opts, argv) as errors:
        try:
            set_warnings_enabled(opts.warnings)
            return Rpict(opts).run()
        except PyradError as exc:
            if errors is None:
                raise
            print(f"pyrad rpict: error: {exc}", file=errors)
            return exc.exit_status
        finally:
            set_warnings_enabled(True)


@contextlib.contextmanager
def _error_file(opts: RpictOptions, argv: list[str]):
    """-e: messages go to the end of a file, after a line naming the process (as Radiance)."""
    if opts.error_file is None:
        yield None
        return
    try:
        stream = open(opts.error_file, "a")
    except OSError as exc:
        raise PyradError(f"cannot open error file '{opts.error_file}': {exc.strerror}") from None
    saved = sys.stderr
    stream.write(f"**************\n*** PID {os.getpid():5d}: rpict {' '.join(argv)}\n")
    stream.flush()
    sys.stderr = stream
    try:
        yield stream
    finally:
        sys.stderr = saved
        stream.close()


# ---------------------------------------------------------------------------------------------
class Rpict:
    def __init__(self, opts: RpictOptions):
        self.opts = opts
        opts.check()
        if opts.pixel_sample > MAXDIV:
            warn(f"pixel sampling reduced from {opts.pixel_sample} to {MAXDIV}")
            opts.pixel_sample = MAXDIV

    def run(self) -> int:
        opts = self.opts
        from pyrad.scene.compiled import load
        scene = load(opts.scene if opts.scene is not None else "-")
        recover = _prepare_recovery(opts)
        try:
            return self._render(scene, recover)
        except BaseException:
            if recover is not None:
                recover.restore()     # -ro: put the picture being recovered back
            raise

    def _render(self, scene, recover: "Recovery | None") -> int:
        opts = self.opts
        if opts.output is not None and Path(opts.output).exists():
            raise PyradError(f"cannot open output file '{opts.output}': it exists (rpict never "
                             f"overwrites a picture; remove it or recover it with -ro)")
        view, hres, vres, pixel_aspect = self.picture_geometry(recover)
        started = time.time()
        with self.integrators(scene, view, hres, vres) as (ctx, farm):
            from pyrad.render.ambient.ambfile import open_for_render
            open_for_render(ctx, "rpict", opts.scene)   # -af: a wrong file is refused now
            header = self.header(scene, view, pixel_aspect)
            progress = RenderProgress(vres, process_counts(ctx, farm),
                                      interval=opts.report_interval,
                                      bar=stderr_is_terminal(), stream=sys.stderr,
                                      started=started)
            attach_meter(progress.meter, ctx, farm)
            with _SignalsAsInterrupts(progress), Outputs(opts, header, hres, vres) as out:
                try:
                    first_row = out.salvage(recover)
                    if hres > 0 and vres > 0:
                        progress.start(first_row)
                        for block in self.blocks(ctx, view, hres, vres, first_row, farm):
                            out.write(block.rgb, block.distance)
                            progress.update(block.rows_done)
                    progress.finish()
                except (KeyboardInterrupt, RenderInterrupted) as exc:
                    out.interrupted = True
                    name = exc.name if isinstance(exc, RenderInterrupted) else "Interrupt"
                    progress.stop()
                    print(f"pyrad rpict: {name}: stopped after {out.rows} of {vres} scanlines"
                          + (f"; recover with -ro {opts.output}" if opts.output else ""),
                          file=sys.stderr)
                except BaseException:
                    progress.stop()
                    raise
        if recover is not None:
            recover.remove()
        return 3 if out.interrupted else 0

    @contextlib.contextmanager
    def integrators(self, scene, view: View, hres: int, vres: int):
        """(this process's integrator, worker processes or None) for a picture.

        The integrator is made first (its quadric tree, sources and compiled kernels are
        then shared with the workers, not rebuilt in each), the workers forked from it
        before this process builds Embree or starts a thread (pyrad.render.parallel.farm says
        when a picture gets workers); each worker builds its own Embree scene."""
        from pyrad.render.integrator import RenderContext
        ctx = RenderContext(scene, self.opts.params.copy())
        fresh = WorkerStart(scene, self.opts.params.copy(),
                            self.recipe(ctx, view, hres, vres), warnings_enabled())
        farm = start_farm(lambda: self.chunk_tracer(for_worker_process(ctx), view, hres, vres),
                          ctx.params, hres * vres, prepare=ctx.tracer.load_kernels,
                          fresh_start=fresh)
        if farm is not None and defers_ambient(ctx.params):
            ctx.ambient.run_record_chunks_with(farm)    # the records' hemispheres too
        try:
            yield ctx, farm
        finally:
            if farm is not None:
                farm.close()

    def recipe(self, ctx, view: View, hres: int, vres: int) -> PictureRecipe:
        opts = self.opts
        return PictureRecipe(view.copy(), hres, vres, opts.pixel_jitter, opts.zfile is not None,
                             opts.params.seed, defers_ambient(ctx.params))

    def chunk_tracer(self, ctx, view: View, hres: int, vres: int) -> ChunkTracer:
        return self.recipe(ctx, view, hres, vres).chunk_tracer(ctx, warn)

    def blocks(self, ctx, view: View, hres: int, vres: int, first_row: int = 0,
               farm: LocalFarm | None = None):
        """The picture's scanlines in finished blocks, top first, from ``first_row`` on,
        traced by ``farm`` (worker processes) or in this process with ``ctx``.

        Radiance's drawsources is applied to each block: light sources smaller than the -ps
        spacing are painted in (pyrad.render.srcdraw; nothing with -dv-)."""
        opts = self.opts
        want_distance = opts.zfile is not None
        local = self.chunk_tracer(ctx, view, hres, vres)
        sample = farm if farm is not None else LocalFarm(local)
        sample.meter = ctx.meter
        if defers_ambient(ctx.params):        # the pixels' ambient light computed here
            sample = DeferredAmbientSampler(ctx, sample, local.pixels)
        drawer = source_drawer(ctx, view.prepared(), hres, vres, opts.pixel_sample, first_row)
        for block in render_rows(sample, hres, vres, opts.pixel_sample, opts.pixel_threshold,
                                 want_distance, first_row, meter=ctx.meter):
            if drawer is not None:
                drawer.draw(block.rgb, block.rows_done - len(block.rgb),
                            block.distance if want_distance else None)
            yield block

    def picture_geometry(self, recover: "Recovery | None" = None):
        """The view and picture size (Radiance: a recovered file's own view and size win)."""
        opts = self.opts
        view = opts.view.copy()
        hres, vres, aspect = opts.xres, opts.yres, opts.pixel_aspect
        if recover is not None and recover.view is not None:
            view = recover.view
            hres, vres, aspect = recover.width, recover.height, 0.0
        prepared = view.prepared()
        if hres <= 0 or vres <= 0:
            warn("empty output picture")
            return view, max(hres, 0), max(vres, 0), aspect or 1.0
        hres, vres, aspect = fit_resolution(prepared.aspect, hres, vres, aspect)
        return view, hres, vres, aspect

    def header(self, scene, view: View, pixel_aspect: float) -> Header:
        header = Header()
        command = scene.info.get("command") if isinstance(scene.info, dict) else None
        if command:
            header.add_line(command)
        header.add_command(["rpict", *self.opts.options])
        header.add_line(f"SOFTWARE= {SOFTWARE}")
        header.add_line("VIEW=" + view.option_string())
        if pixel_aspect < 0.99 or pixel_aspect > 1.01:
            header.add_line(f"PIXASPECT={pixel_aspect:f}")
        now = time.time()
        header.add_line("CAPDATE= " + time.strftime("%Y:%m:%d %H:%M:%S", time.localtime(now)))
        header.add_line("GMT= " + time.strftime("%Y:%m:%d %H:%M:%S", time.gmtime(now)))
        header.add_line(STANDARD_PRIMARIES)
        header.set_format(RGBE_FORMAT)
        return header


# ---------------------------------------------------------------------------------------------
# recovery (-r, -ro)
class Recovery:
    """An interrupted picture to continue: its view, size and complete scanlines."""

    def __init__(self, path: Path, remove_after: bool, original: Path | None = None):
        self.path = path
        self.original = original      # -ro: where the picture was before we renamed it
        self.remove_after = remove_after
        self.view: View | None = None
        self.width = self.height = 0
        self.colrs: np.ndarray | None = None
        self._read()

    def _read(self) -> None:
        try:
            picture = open_picture(self.path, truncated_ok=True)
        except PyradError as exc:
            warn(f"bad recover file '{self.path}' - not removed ({exc})")
            self.remove_after = False
            return
        view = View()
        try:
            view.update_from_file(str(self.path))
            self.view = view
        except PyradError:
            warn(f"cannot recover view parameters from '{self.path}'")
        self.width, self.height = picture.width, picture.height
        if picture.flags != PIXSTANDARD:
            raise PyradError(f"recover file '{self.path}' is not in standard scanline order")
        rows = []
        for _ in range(picture.nscans):
            try:
                rows.append(picture.read_colrs(1))
            except PyradError:
                break            # the scanline being written when the render stopped
        self.colrs = np.concatenate(rows) if rows else np.zeros((0, picture.width, 4), np.uint8)

    def remove(self) -> None:
        if self.remove_after:
            with contextlib.suppress(OSError):
                self.path.unlink()
        self.original = None

    def restore(self) -> None:
        """Undo -ro's rename when the run fails before a new picture is in place."""
        if self.original is not None and not self.original.exists():
            with contextlib.suppress(OSError):
                os.replace(self.path, self.original)


def _prepare_recovery(opts: RpictOptions) -> Recovery | None:
    if opts.recover is None:
        return None
    source = Path(opts.recover)
    if opts.output is not None and Path(opts.output) == source:
        leftover = _adopt_leftover_part(source)
        if leftover is not None:
            return Recovery(leftover, remove_after=True)
        if not source.exists():
            warn(f"new output file '{source}'")
            return None
        import tempfile     # only for -ro: its import costs every render ~20 ms
        fd, name = tempfile.mkstemp(prefix="rf", dir=str(source.parent or "."))
        os.close(fd)
        os.replace(source, name)       # never write over what we are recovering from
        return Recovery(Path(name), remove_after=True, original=source)
    if not source.exists():
        warn(f"cannot open recover file '{source}'")
        return None
    return Recovery(source, remove_after=True)


def _adopt_leftover_part(target: Path) -> Path | None:
    """Earlier pyrads wrote -o pictures to ``.NAME.XXXXXX.part`` and renamed them when done,
    so a killed run left its scanlines there. When NAME is missing, the newest such file is
    what -ro recovers; the others (of processes no longer running) are removed."""
    directory = target.parent if str(target.parent) else Path(".")
    try:
        parts = sorted((p for p in directory.glob(f".{glob_escape(target.name)}.*.part")
                        if p.is_file() and not _written_by_live_process(p)),
                       key=lambda p: p.stat().st_mtime)
    except OSError:
        return None
    adopt = parts.pop() if parts and not (target.exists() or target.is_symlink()) else None
    for old in parts:
        with contextlib.suppress(OSError):
            old.unlink()
    if adopt is not None:
        warn(f"recovering '{target}' from the unfinished '{adopt.name}'")
    return adopt


def _written_by_live_process(part: Path) -> bool:
    """SafeOutput's temporary names carry the writer's process id after the target's name."""
    pid = part.name.rsplit(".", 3)[-3] if part.name.count(".") >= 4 else ""
    if not pid.isdigit():
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


# ---------------------------------------------------------------------------------------------
# output files
class _ClaimedPicture:
    """The -o picture: its name is claimed before the first scanline (O_EXCL, as Radiance's
    rpict opens it), and scanlines are written into it as they are finished, so a run killed
    by any signal leaves exactly what -ro recovers. Only an error removes it."""

    def __init__(self, target: str):
        self.target = Path(target)
        self.stream = claim_new_file(target)

    def commit(self) -> None:
        self.stream.close()

    def discard(self) -> None:
        with contextlib.suppress(OSError):
            self.stream.close()
        with contextlib.suppress(OSError):
            self.target.unlink()


class Outputs:
    """The picture (and -z distance file) being written, scanline blocks top first."""

    def __init__(self, opts: RpictOptions, header: Header, hres: int, vres: int):
        self.opts, self.header, self.hres, self.vres = opts, header, hres, vres
        self.rows = 0
        self.interrupted = False
        self._files: list = []          # _ClaimedPicture and SafeOutput

    def __enter__(self) -> "Outputs":
        if self.opts.output is not None:
            self._files.append(_ClaimedPicture(self.opts.output))
            self.picture = self._files[-1].stream
        else:
            self.picture = sys.stdout.buffer
        self.zstream = self._open(self.opts.zfile) if self.opts.zfile is not None else None
        self.picture.write(self.header.to_bytes()
                           + Resolution(PIXSTANDARD, self.hres, self.vres).line().encode())
        return self

    def _open(self, path: str):
        try:
            pending = SafeOutput(path)
        except BaseException:
            self.__exit__(PyradError, None, None)   # the claimed picture goes too
            raise
        self._files.append(pending)
        return pending.stream

    def __exit__(self, kind, value, tb) -> bool:
        try:
            self.picture.flush()
        except OSError:
            pass
        if kind is None or self.interrupted:
            for pending in self._files:
                pending.commit()
        else:
            for pending in self._files:
                pending.discard()
        return False

    def salvage(self, recover: Recovery | None) -> int:
        """Copy a recovered picture's complete scanlines; returns how many."""
        if recover is None or recover.colrs is None:
            return 0
        if (recover.width, recover.height) != (self.hres, self.vres):
            raise PyradError(f"resolution mismatch in recover file '{recover.path}'")
        rows = len(recover.colrs)
        if rows:
            self.picture.write(encode_scanlines(recover.colrs))
            self.picture.flush()
        if self.zstream is not None and rows:
            self.zstream.write(self._old_distances(rows))
        self.rows = rows
        return rows

    def _old_distances(self, rows: int) -> bytes:
        """The distances of recovered scanlines from the existing -z file (zeros if none)."""
        size = rows * self.hres * 4
        pending = self._files[-1]
        with contextlib.suppress(OSError):
            with open(pending.target, "rb") as old:
                data = old.read(size)
                if len(data) == size:
                    return data
        warn(f"no distances to recover in '{pending.target}'; recovered rows are 0")
        return bytes(size)

    def write(self, rgb: np.ndarray, distance: np.ndarray) -> None:
        self.picture.write(encode_scanlines(float_to_rgbe(rgb)))
        self.picture.flush()
        if self.zstream is not None:
            self.zstream.write(np.ascontiguousarray(distance, np.float32).tobytes())
        self.rows += len(rgb)


# ---------------------------------------------------------------------------------------------
# signals
class _SignalsAsInterrupts:
    """SIGTERM and SIGHUP stop the render like Ctrl-C, keeping what is complete; SIGCONT
    asks for a progress report at once (Radiance: "when the process receives a continue
    signal")."""

    NAMES = {"SIGTERM": "Terminate", "SIGHUP": "Hangup"}

    def __init__(self, progress: RenderProgress | None = None):
        self.progress = progress

    def __enter__(self):
        self.saved = {}
        handlers = [(name, self._handler(text)) for name, text in self.NAMES.items()]
        if self.progress is not None and self.progress.interval > 0:
            handlers.append(("SIGCONT", self._report_soon))
        for name, handler in handlers:
            signum = getattr(signal, name, None)
            if signum is None:
                continue
            try:
                self.saved[signum] = signal.signal(signum, handler)
            except ValueError:        # not the main thread: leave signals alone
                pass
        return self

    def _report_soon(self, signum, frame):
        self.progress.report_soon()     # at the next tick: not in the middle of a write

    @staticmethod
    def _handler(text: str):
        def raise_interrupt(signum, frame):
            raise RenderInterrupted(text)
        return raise_interrupt

    def __exit__(self, *exc) -> bool:
        for signum, handler in self.saved.items():
            signal.signal(signum, handler)
        return False
