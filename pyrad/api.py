"""pyrad from Python: load a scene, render it, filter the picture — no files in between.

The three functions are the commands ``pyrad oconv``, ``pyrad rpict`` and ``pyrad pfilt`` as
functions. Their keyword options are the commands' options without the dash, so what works on
the command line works here with the same meaning and the same defaults::

    scene = pyrad.load_scene(["scene.rad"])
    rgb, header = pyrad.render(scene, "-vf camera.vp", x=400, y=400, ab=1, ps=1)
    small, header = pyrad.filter_picture(rgb, header, x="/2", y="/2", r=0.6)

Keyword values are written as they would be typed: numbers, strings ("/3", "+2", "a" for
``vt``), 3-sequences for vectors and colours (``vp=(8, 2.5, -1.5)``, ``av=(.1, .1, .1)``) and
True/False for Radiance's boolean switches (``i=True`` is ``-i+``). ``as`` is a Python keyword:
write ``as_=64`` (a trailing underscore is dropped from every name). Options that name output
files (rpict's -o -z -r -ro -e) have no meaning for a function and are refused, as is anything
the command itself refuses, with the same message.

Pictures are float32 arrays (rows, columns, 3), row 0 the top of the picture, RGB radiance in
Radiance's units; ``header`` is a pyrad.image.Header with the lines the command would write.
render() and filter_picture() return a ``Picture``: the pair (rgb, header), unpacked as
before, which numpy takes as the rgb array and a notebook shows (``_repr_png_``, exposed as
ximage -e auto exposes).
"""

from __future__ import annotations

import os
import shlex
import sys
from collections.abc import Callable, Iterable, Sequence
from typing import NamedTuple, Union

import numpy as np

from pyrad.errors import PyradError, UsageError
from pyrad.image.header import Header
from pyrad.render.progress import ProgressReport
from pyrad.render.view import View
from pyrad.scene.compiled import Scene

PathLike = Union[str, os.PathLike]
ViewSpec = Union[str, View, os.PathLike, None]

# rpict options that only make sense for a process writing files.
_FILE_OPTIONS = {"o": "-o (output file)", "z": "-z (distance file)", "r": "-r (recover)",
                 "ro": "-ro (recover in place)", "e": "-e (error file)"}


ProgressCallback = Callable[[ProgressReport], object]
# Picture files by their name's ending: what write_picture() writes.
HDR_ENDINGS = (".hdr", ".pic", ".rgbe")
EXR_ENDINGS = (".exr",)
LDR_ENDINGS = {".png": "png", ".tif": "tiff", ".tiff": "tiff"}


class Picture(NamedTuple):
    """A rendered or filtered picture: ``rgb`` (float32, rows x columns x 3, top row first)
    and its ``header``. It unpacks as before (``rgb, header = pyrad.render(...)``), numpy
    takes it as ``rgb`` (``np.asarray(picture)``), and a notebook shows it exposed as
    ``ximage -e auto`` would (``_repr_png_``)."""

    rgb: np.ndarray
    header: Header

    def __array__(self, dtype=None, copy=None):
        return np.asarray(self.rgb, dtype=dtype)

    @property
    def shape(self) -> tuple[int, ...]:
        return self.rgb.shape

    def _repr_png_(self) -> bytes:
        from pyrad.image.exposure import auto_exposure
        from pyrad.image.ldr import ldr_bytes
        return ldr_bytes(self.rgb, "png", auto_exposure(self.rgb))

    def write(self, path: PathLike, *, exposure=None, gamma: float | None = None) -> None:
        """write_picture(path, rgb, header, exposure=..., gamma=...)."""
        write_picture(path, self.rgb, self.header, exposure=exposure, gamma=gamma)


# ---------------------------------------------------------------------------------------------
def load_scene(paths: PathLike | Iterable[PathLike] | None = None, *, text: str | None = None,
               name: str = "<text>", allow_commands: bool = False) -> Scene:
    """Read Radiance scene files (.rad) and compile them, as ``pyrad oconv FILES`` does.

    ``paths`` is one path or a list of them, read in order; a single compiled scene (the output
    of ``pyrad oconv``) is loaded as it is. ``text`` is scene text read after them (or alone),
    its errors naming ``name`` and the line (``<text>:4: plastic needs 5 real arguments``).
    Files the scene names (.cal files, pictures) are looked up as oconv looks them up: current
    directory, beside the scene file, RAYPATH. ``allow_commands`` lets inline ``!commands``
    that are not pyrad generators run as programs (oconv's --allow-commands). Errors raise
    pyrad.errors.SceneError with file and line.
    """
    from pyrad.render.plugins import refuse_unrendered
    from pyrad.scene.compile import compile_scene
    from pyrad.scene.compiled import is_compiled_scene, load
    from pyrad.scene.reader import read_scene_files, read_scene_text

    if paths is None:
        names = []
    elif isinstance(paths, (str, os.PathLike)):
        names = [os.fspath(paths)]
    else:
        names = [os.fspath(p) for p in paths]
    if text is not None and not isinstance(text, str):
        raise UsageError(f"load_scene(text=...) needs a string, got {type(text).__name__}")
    if not names and text is None:
        raise UsageError("load_scene() needs at least one scene file, or text=")
    if len(names) == 1 and text is None and is_compiled_scene(names[0]):
        return load(names[0])
    primitives = read_scene_files(names, allow_commands=allow_commands) if names else []
    if text is not None:
        primitives += read_scene_text(text, name, allow_commands=allow_commands)
    command = "oconv " + " ".join(names + ([name] if text is not None else []))
    scene = compile_scene(primitives, info={"command": command})
    refuse_unrendered(scene)
    return scene


# ---------------------------------------------------------------------------------------------
def option_words(options: dict[str, object], prefix: str = "-") -> list[str]:
    """Keyword options -> command-line words: ``x=400`` -> ['-x', '400'], ``i=True`` -> ['-i+'],
    ``vp=(1, 2, 3)`` -> ['-vp', '1', '2', '3'], ``vt="a"`` -> ['-vta'], ``as_=64`` -> ['-as', '64'].
    """
    words: list[str] = []
    for key, value in options.items():
        name = prefix + key.rstrip("_")
        if value is None:
            continue
        if isinstance(value, (bool, np.bool_)):
            words.append(name + ("+" if value else "-"))
        elif key == "vt":
            words.append(name + str(value))
        elif isinstance(value, (str, int, float, np.number)):
            words += [name, _word(value)]
        elif isinstance(value, (Sequence, np.ndarray)):
            words += [name, *(_word(v) for v in value)]
        else:
            raise UsageError(f"option {key}={value!r}: expected a number, a string, a sequence "
                             "of numbers or True/False")
    return words


def _word(value: object) -> str:
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return str(value)


def _view_words(view: ViewSpec) -> list[str]:
    if view is None:
        return []
    if isinstance(view, View):
        return view.option_string().split()
    text = os.fspath(view)
    words = shlex.split(text)
    if words and not words[0].startswith("-"):
        if len(words) != 1:
            raise UsageError(f"view {text!r}: give view options ('-vf camera.vp -vh 40') or one "
                             "view file name")
        return ["-vf", words[0]]
    return words


def _checked_words(options: dict[str, object], parse: Callable[[list[str]], object],
                   caller: str) -> list[str]:
    """The options' words, each keyword checked alone by the command's parser first, so an
    unknown or malformed one is refused by its keyword (``render(): ab=True: unknown option
    '-ab+'``)."""
    words: list[str] = []
    for key, value in options.items():
        try:
            these = option_words({key: value})
            parse(list(these))
        except UsageError as exc:
            raise UsageError(f"{caller}: {key}={value!r}: {exc}") from None
        words += these
    return words


def render(scene: Scene | PathLike | Iterable[PathLike], view: ViewSpec = None, *,
           progress: ProgressCallback | bool | None = None, **options: object) -> Picture:
    """Render a picture of ``scene`` as ``pyrad rpict`` would; returns Picture(rgb, header).

    ``scene``: a compiled Scene (from load_scene) or what load_scene accepts.
    ``view``: rpict's view options as one string (``"-vf camera.vp -vh 40"``), a view file
    name, or a pyrad View; keyword view options (``vp=..., vt="a"``) are applied after it.
    ``options``: rpict's options without the dash, rpict's defaults (``x=512, y=512``, -ps 4,
    -ab 0, ...); e.g. ``x=400, y=400, ab=1, ar=5000, aa=0.08, as_=64, ps=1``. ``t=N`` writes
    rpict's -t reports to stderr every N seconds. An option rpict does not have, or a value it
    does not take, is refused with a UsageError naming the keyword.
    ``progress``: a function called with a pyrad.ProgressReport (fraction 0 to 1, rays,
    seconds, scanlines) every second (every ``t`` seconds when given) while the picture is
    made, from inside its long phases, and once at the end; an exception it raises stops the
    render. ``progress=True``: a progress bar on stderr.

    ``rgb`` is float32 (height, width, 3), top row first (float values, not RGBE-rounded);
    the size follows rpict's rules (the view's aspect fits within x by y). ``header`` has the
    lines rpict writes (its options, VIEW=, FORMAT ...).
    """
    from pyrad.render.rpict_options import parse_rpict_args

    refused = [_FILE_OPTIONS[k] for k in options if k in _FILE_OPTIONS]
    if refused:
        raise UsageError("render() returns the picture: " + ", ".join(refused)
                         + " is for the command line (pyrad rpict)")
    if not (progress is None or isinstance(progress, bool) or callable(progress)):
        raise UsageError(f"render(): progress={progress!r}: expected a function, True or None")
    words = _checked_words(options, parse_rpict_args, "render()")
    compiled = scene if isinstance(scene, Scene) else load_scene(scene)
    return render_words(compiled, _view_words(view) + words, progress=progress)


def render_words(scene: Scene, words: list[str],
                 progress: ProgressCallback | bool | None = None) -> Picture:
    """render() for rpict's option words as typed (``['-vf', 'camera.vp', '-x', '400']``),
    no scene word; used by render() and by pyrad rview."""
    from pyrad.commands.rpict import Rpict
    from pyrad.render.progress import RenderProgress, attach_meter, process_counts
    from pyrad.render.rpict_options import parse_rpict_args

    opts = parse_rpict_args(list(words))
    if opts.print_defaults or opts.print_version:
        raise UsageError("render(): -defaults and -version are command-line options")
    if opts.scene is not None:
        raise UsageError(f"render(): '{opts.scene}' is not an option (pass the scene itself)")
    for name, value in (("-o", opts.output), ("-z", opts.zfile), ("-r", opts.recover),
                        ("-e", opts.error_file)):
        if value is not None:
            raise UsageError(f"render() returns the picture: {name} is for pyrad rpict")
    rpict = Rpict(opts)                      # rpict's own checks (-ab, -pm, -pd, ...)
    picture_view, hres, vres, pixel_aspect = rpict.picture_geometry()
    header = rpict.header(scene, picture_view, pixel_aspect)
    if hres <= 0 or vres <= 0:
        return Picture(np.zeros((max(vres, 0), max(hres, 0), 3), np.float32), header)
    with rpict.integrators(scene, picture_view, hres, vres) as (ctx, farm):
        reporter = RenderProgress(vres, process_counts(ctx, farm),
                                  interval=opts.report_interval, bar=progress is True,
                                  callback=progress if callable(progress) else None,
                                  stream=sys.stderr, program="render")
        attach_meter(reporter.meter, ctx, farm)
        blocks = []
        try:
            reporter.start(0)
            for block in rpict.blocks(ctx, picture_view, hres, vres, 0, farm):
                blocks.append(block.rgb)
                reporter.update(block.rows_done)
            reporter.finish()
        finally:
            reporter.stop()
    rgb = np.concatenate(blocks).astype(np.float32)
    return Picture(rgb, header)


# ---------------------------------------------------------------------------------------------
def _pixels_and_header(picture, header, caller: str):
    """A Picture's or an array's float32 (height, width, 3) pixels, and the header to use."""
    if isinstance(picture, Picture):
        picture, header = picture.rgb, header if header is not None else picture.header
    pixels = np.asarray(picture, dtype=np.float32)
    if pixels.ndim != 3 or pixels.shape[2] != 3:
        raise PyradError(f"{caller} needs a (height, width, 3) array, got shape "
                         f"{pixels.shape}")
    return pixels, header


def filter_picture(picture: np.ndarray | PathLike, header: Header | None = None, *,
                   passes: int = 2, **options: object) -> Picture:
    """Filter, resize and expose a picture as ``pyrad pfilt`` would; returns
    Picture(rgb, header).

    ``picture``: a float array (height, width, 3), top row first, or a picture file name (then
    ``header`` is read from it). ``passes``: 1 is pfilt's -1 (the exposure is exactly ``e``),
    2 its -2 (the default: the mean brightness is exposed to 0.5).
    ``options``: pfilt's options without the dash: ``x``/``y`` (a size, or "/N" to divide),
    ``e`` (a multiplier, or "+N"/"-N" f-stops), ``er eg eb``, ``r`` (Gaussian radius), ``m``,
    ``p``, ``h``, ``n``, ``s``, and the switches ``a=True``, ``c=True``, ``b=True``.
    """
    from pyrad.commands.pfilt import parse_args
    from pyrad.image import read_picture
    from pyrad.image.header import XYZE_FORMAT
    from pyrad.image.pfilt import PictureInfo, pfilt, view_wraps

    if passes not in (1, 2):
        raise UsageError(f"passes={passes!r}: pfilt makes 1 or 2 passes")
    if isinstance(picture, (str, os.PathLike)):
        picture, header = read_picture(picture)
    pixels, header = _pixels_and_header(picture, header, "filter_picture()")
    header = header.copy() if header is not None else Header()

    def parse_alone(words):
        return parse_args([f"-{passes}", *words])
    values = {k: v for k, v in options.items() if not isinstance(v, bool)}
    words = _checked_words(values, parse_alone, "filter_picture()")
    switches = []
    for key, value in options.items():
        if isinstance(value, bool):
            switch = f"-{key.rstrip('_')}"
            try:
                parse_alone([switch])
            except UsageError as exc:
                raise UsageError(f"filter_picture(): {key}={value!r}: {exc}") from None
            if value:
                switches.append(switch)
    settings, command, _ = parse_args([f"-{passes}", *switches, *words])
    info = PictureInfo(xres=pixels.shape[1], yres=pixels.shape[0], ymajor=True,
                       pixaspect=header.pixaspect, exposure=header.exposure,
                       xyz=header.format == XYZE_FORMAT, wrap=view_wraps(header.view, True))
    result = pfilt(pixels, settings, info)
    if not np.all(np.isfinite(result.pixels)):
        raise PyradError("filtering produced non-finite values (picture values overflow)")
    header.format_in_place = True
    header.add_command(command)
    for line in result.header_lines:
        header.add_line(line)
    return Picture(result.pixels.astype(np.float32), header)


# ---------------------------------------------------------------------------------------------
def _picture_and_header(picture, header):
    from pyrad.image import read_picture

    if isinstance(picture, (str, os.PathLike)):
        return read_picture(picture)
    if isinstance(picture, Picture):
        return picture.rgb, header if header is not None else picture.header
    pixels = np.asarray(picture, dtype=np.float32)
    if pixels.ndim != 3 or pixels.shape[2] != 3:
        raise PyradError(f"a picture is a (height, width, 3) array, got shape {pixels.shape}")
    return pixels, header if header is not None else Header()


def falsecolor(picture: np.ndarray | PathLike, header: Header | None = None, *,
               scale: float = 1000.0, mult: float = 179.0, label: str = "cd/m2",
               ndivs: int = 8, decades: float = 0.0, contour: str | None = None,
               posterize: bool = False, palette: str = "def", legend: bool = True,
               legend_width: int = 100, legend_height: int = 200, digits: int = 3,
               extrema: bool = False, background: np.ndarray | PathLike | None = None
               ) -> np.ndarray:
    """A false-colour luminance map with its legend, as ``pyrad falsecolor`` draws it:
    float32 (rows, legend_width + width, 3), values in [0, 1] to show as they are.

    ``picture``: a float array (top row first) or a picture file; ``header`` gives its
    EXPOSURE (divided out, as Radiance's falsecolor does). The keywords are falsecolor's
    options: ``scale`` (-s), ``mult`` (-m), ``label`` (-l), ``ndivs`` (-n), ``decades`` (-log),
    ``contour="lines"`` (-cl) or ``"bands"`` (-cb), ``posterize`` (-cp), ``palette`` (-pal),
    ``legend_width``/``legend_height`` (-lw/-lh; ``legend=False`` for none), ``digits`` (-d),
    ``extrema`` (-e), ``background`` (-p: a picture shown between contours).
    """
    from pyrad.image.falsecolor import FalseColorSettings
    from pyrad.image.falsecolor import falsecolor as draw
    from pyrad.image.header import XYZE_FORMAT

    pixels, header = _picture_and_header(picture, header)
    back = None if background is None else _picture_and_header(background, None)[0]
    settings = FalseColorSettings(scale=float(scale), mult=float(mult), label=str(label),
                                  ndivs=int(ndivs), decades=float(decades),
                                  contour=contour or "", posterize=bool(posterize),
                                  palette=palette, legend_width=int(legend_width) if legend
                                  else 0, legend_height=int(legend_height) if legend else 0,
                                  digits=int(digits), extrema=bool(extrema))
    return draw(pixels, settings, exposure=header.exposure, xyz=header.format == XYZE_FORMAT,
                background=back)


def compare_pictures(reference: np.ndarray | PathLike, test: np.ndarray | PathLike, *,
                     rel_min: float = 0.007, reduce: bool = False):
    """radcompare's measure of two pictures (arrays or files): a Comparison with ``max``,
    ``rms`` and ``count`` (two values per pixel) and ``passes(rms_limit, max_limit)``.
    ``reduce``: compare the 128x128 reductions (pfilt -1 -r 1 -x 128 -y 128 -pa 1), the rule
    pyrad's tests and Radiance's render tests use (with rel_min 0.007, -rms 0.1 -max 1.5)."""
    from pyrad.image.compare import compare_arrays, reduce_128

    (ref, ref_header), (tst, tst_header) = (_picture_and_header(p, None)
                                            for p in (reference, test))
    if reduce:
        ref, tst = reduce_128(ref, ref_header), reduce_128(tst, tst_header)
    if ref.shape != tst.shape:
        raise PyradError(f"the pictures differ in size ({ref.shape[1]}x{ref.shape[0]} and "
                         f"{tst.shape[1]}x{tst.shape[0]}): compare them with reduce=True")
    return compare_arrays(ref, tst, rel_min)


# ---------------------------------------------------------------------------------------------
def read_picture(path) -> Picture:
    """A Radiance picture (RGBE/XYZE) or OpenEXR file: Picture(rgb float32, header)."""
    from pyrad.image import read_picture as read

    return Picture(*read(path))


def write_picture(path, rgb, header: Header | None = None, *, exposure=None,
                  gamma: float | None = None) -> None:
    """Write a picture in the format its name ends with: .hdr .pic .rgbe as Radiance RGBE,
    .exr as OpenEXR (float radiance, as they are), .png .tif .tiff as 8-bit sRGB exposed by
    ``exposure`` as ra_png/ra_tiff's -e: "auto" (the mean brightness to 0.5, ximage -e auto),
    "+N"/"-N" f-stops, or a multiplier (default 1); ``gamma`` a power instead of sRGB.
    Another ending is refused by name. ``rgb`` may be a Picture (its header is written). A
    stream or "-" gets RGBE."""
    from pyrad.image import write_bytes, write_picture as write_hdr
    from pyrad.image.exposure import exposure_factor
    from pyrad.image.ldr import ldr_bytes

    pixels, header = _pixels_and_header(rgb, header, "write_picture()")
    if not isinstance(path, (str, os.PathLike)) or os.fspath(path) == "-":
        _refuse_exposure(exposure, gamma, "a stream (RGBE)")
        return write_hdr(path, pixels, header)
    ending = os.path.splitext(os.fspath(path))[1].lower()
    if ending in LDR_ENDINGS:
        factor = exposure_factor(exposure, pixels, "write_picture(): exposure")
        write_bytes(os.fspath(path), ldr_bytes(pixels, LDR_ENDINGS[ending], factor, gamma))
        return None
    if ending in HDR_ENDINGS or ending in EXR_ENDINGS:
        _refuse_exposure(exposure, gamma, ending)
        return write_hdr(path, pixels, header)
    known = " ".join(HDR_ENDINGS + EXR_ENDINGS + tuple(LDR_ENDINGS))
    raise UsageError(f"write_picture(): cannot tell the format of '{os.fspath(path)}' from "
                     f"its ending '{ending or '(none)'}' (known: {known})")


def _refuse_exposure(exposure, gamma, what: str) -> None:
    if exposure is not None or gamma is not None:
        raise UsageError(f"write_picture(): exposure= and gamma= are for 8-bit pictures (.png, "
                         f".tif); {what} keeps the radiance values (filter_picture(e=...) "
                         "exposes them)")


def expose(rgb, exposure="auto", gamma: float | None = None) -> np.ndarray:
    """Display values of a picture: float32 in [0, 1] (rows, columns, 3), exposed and encoded
    as write_picture writes a PNG (sRGB, or ``gamma``), for matplotlib's imshow and the
    like. ``exposure``: "auto" (ximage -e auto: the mean brightness to 0.5), "+N"/"-N"
    f-stops, or a multiplier."""
    from pyrad.image.exposure import exposure_factor
    from pyrad.image.ldr import display_values

    pixels = np.asarray(rgb.rgb if isinstance(rgb, Picture) else rgb, dtype=np.float64)
    if pixels.ndim != 3 or pixels.shape[-1] != 3:
        raise PyradError(f"expose() needs a (height, width, 3) array, got shape {pixels.shape}")
    if gamma is not None and not gamma > 0:
        raise UsageError(f"expose(): gamma={gamma!r}: expected a positive number")
    factor = exposure_factor(exposure, pixels, "expose(): exposure")
    return display_values(pixels, factor, gamma).astype(np.float32)


__all__ = ["load_scene", "render", "filter_picture", "falsecolor", "compare_pictures",
           "option_words", "View", "Picture", "ProgressReport", "read_picture",
           "write_picture", "expose"]
