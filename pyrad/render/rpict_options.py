"""rpict's command line, read the way Radiance's rpmain.c reads it.

Order of recognition is Radiance's: render options first (getrenderopt, pyrad.render.params),
then view options (getviewopt, -vf included), then rpict's own (-x -y -p* -o -z -r -ro -t -e -w).
Options end at the first word that does not start with '-' (the loop rtrace and rview share,
option_loop.py); that word, if any, is the compiled scene and must be the last word (no scene:
standard input).

Features pyrad does not have are rejected with a message naming them, never ignored:
-pm/-pd with non-zero values (motion blur, depth of field), -S/-P/-PP (sequences and persistent
processes), colour outputs other than RGB (-pXYZ -pY -pS -pM -pc), -features, '$EVAR' words.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pyrad.errors import UsageError
from pyrad.options import check_bool, expand_option_files, parse_float, parse_int, unknown_option
from pyrad.render.option_loop import option_value, read_options
from pyrad.render.params import RenderParams, apply_render_option
from pyrad.render.view import View, VIEW_TYPES

MAXDIV = 16   # Radiance's largest pixel sample spacing (-ps)


@dataclass
class RpictOptions:
    view: View = field(default_factory=View)
    params: RenderParams = field(default_factory=RenderParams.for_rpict)
    xres: int = 512                 # -x
    yres: int = 512                 # -y
    pixel_aspect: float = 1.0       # -pa
    pixel_jitter: float = 0.67      # -pj
    pixel_motion: float = 0.0       # -pm
    pixel_dof: float = 0.0          # -pd
    pixel_sample: int = 4           # -ps
    pixel_threshold: float = 0.05   # -pt
    report_interval: int = 0        # -t
    warnings: bool = True           # -w
    error_file: str | None = None   # -e
    output: str | None = None       # -o
    zfile: str | None = None        # -z
    recover: str | None = None      # -r / -ro
    scene: str | None = None        # the compiled scene (None: standard input)
    print_defaults: bool = False    # -defaults
    print_version: bool = False     # -version
    options: list[str] = field(default_factory=list)   # the option words, for the header

    def check(self) -> None:
        """Reject what pyrad cannot do, naming the option (Radiance would do it)."""
        if self.pixel_motion != 0.0:
            raise UsageError(f"-pm {self.pixel_motion:g}: motion blur is not supported "
                             "(it needs -S view sequences)")
        if self.pixel_dof != 0.0:
            raise UsageError(f"-pd {self.pixel_dof:g}: depth of field is not supported")
        self.params.check()

    def defaults_text(self) -> str:
        """What `rpict -defaults` prints, in Radiance 6's layout."""
        v = self.view
        names = {"v": "perspective", "l": "parallel", "h": "hemispherical", "a": "angular",
                 "c": "cylindrical", "s": "planisphere"}
        lines = [
            f"-vt{v.type}\t\t\t\t# view type {names[v.type]}",
            "-vp {:f} {:f} {:f}\t# view point".format(*v.vp),
            "-vd {:f} {:f} {:f}\t# view direction".format(*(v.vdir * v.vdist)),
            "-vu {:f} {:f} {:f}\t# view up".format(*v.vup),
            f"-vh {v.horiz:f}\t\t\t# view horizontal size",
            f"-vv {v.vert:f}\t\t\t# view vertical size",
            f"-vo {v.vfore:f}\t\t\t# view fore clipping plane",
            f"-va {v.vaft:f}\t\t\t# view aft clipping plane",
            f"-vs {v.hoff:f}\t\t\t# view shift",
            f"-vl {v.voff:f}\t\t\t# view lift",
            f"-x  {self.xres:<9d}\t\t\t# x resolution",
            f"-y  {self.yres:<9d}\t\t\t# y resolution",
            "-pRGB\t\t\t\t# standard RGB color output",
            f"-pa {self.pixel_aspect:f}\t\t\t# pixel aspect ratio",
            f"-pj {self.pixel_jitter:f}\t\t\t# pixel jitter",
            f"-pm {self.pixel_motion:f}\t\t\t# pixel motion",
            f"-pd {self.pixel_dof:f}\t\t\t# pixel depth-of-field",
            f"-ps {self.pixel_sample:<9d}\t\t\t# pixel sample",
            f"-pt {self.pixel_threshold:f}\t\t\t# pixel threshold",
            f"-t  {self.report_interval:<9d}\t\t\t# time between reports",
            "-w+\t\t\t\t# warning messages on" if self.warnings
            else "-w-\t\t\t\t# warning messages off",
        ]
        return "\n".join(lines) + "\n" + _render_defaults(self.params)


def _render_defaults(params: RenderParams) -> str:
    """RenderParams' -defaults lines plus the medium and photon-map lines Radiance 6 prints."""
    p = params
    medium = ("-me {:.2e} {:.2e} {:.2e}\t# mist extinction coefficient\n".format(
                  *p.mist_extinction)
              + "-ma {:f} {:f} {:f}\t# mist scattering albedo\n".format(*p.mist_albedo)
              + f"-mg {p.mist_eccentricity:f}\t\t\t# mist scattering eccentricity\n"
              + f"-ms {p.mist_sampling:f}\t\t\t# mist sampling distance\n")
    text = p.defaults_text()
    head, sep, tail = text.partition("-lr ")
    text = head + medium + sep + tail if sep else text + medium
    return text + "-am 0.0\t\t\t\t# max photon search radius\n"


_COLOUR_OUTPUTS = ("-pXYZ", "-pY", "-pS", "-pM", "-pc")


def parse_rpict_args(argv: list[str]) -> RpictOptions:
    """Read rpict's arguments (after @file expansion) into RpictOptions."""
    words = expand_option_files(list(argv))
    opts = RpictOptions()
    i = read_options(words, lambda words, i: apply_rpict_option(opts, words, i),
                     done=lambda: opts.print_defaults or opts.print_version)
    if opts.print_defaults or opts.print_version:
        return opts
    opts.options = words[:i]
    rest = words[i:]
    if len(rest) > 1:
        raise UsageError(f"command line error at '{rest[1]}' (the compiled scene must be the "
                         f"last argument)")
    opts.scene = rest[0] if rest and rest[0] != "-" else None
    if opts.pixel_sample < 1:
        opts.pixel_sample = 1
    opts.params.draw_seed()
    return opts


def apply_rpict_option(opts: RpictOptions, words: list[str], i: int) -> int:
    """Apply the option at ``words[i]``, in rpmain.c's order; returns the words it took."""
    word = words[i]
    if word == "-defaults":
        opts.print_defaults = True
        return 1
    if word == "-version":
        opts.print_version = True
        return 1
    used = apply_render_option(opts.params, words, i)
    if used:
        return used
    used = opts.view.apply_option(words, i)
    if used:
        return used
    return _apply_rpict_option(opts, words, i)


def _apply_rpict_option(opts: RpictOptions, words: list[str], i: int) -> int:
    word = words[i]
    pixel_options = {"-ps": ("pixel_sample", parse_int), "-pt": ("pixel_threshold", parse_float),
                     "-pj": ("pixel_jitter", parse_float), "-pa": ("pixel_aspect", parse_float),
                     "-pm": ("pixel_motion", parse_float), "-pd": ("pixel_dof", parse_float),
                     "-x": ("xres", parse_int), "-y": ("yres", parse_int),
                     "-t": ("report_interval", parse_int)}
    if word in pixel_options:
        attr, parse = pixel_options[word]
        setattr(opts, attr, parse(option_value(words, i), word))
        return 2
    file_options = {"-o": "output", "-z": "zfile", "-e": "error_file", "-r": "recover"}
    if word in file_options:
        setattr(opts, file_options[word], option_value(words, i))
        return 2
    if word == "-ro":
        opts.recover = opts.output = option_value(words, i)
        return 2
    if word == "-pRGB":
        return 1          # standard RGB output: what pyrad writes
    if word in _COLOUR_OUTPUTS:
        raise UsageError(f"{word}: only RGB pictures are supported (-pRGB)")
    if word.startswith("-w") and len(word) <= 3:
        opts.warnings = check_bool(word, 2, opts.warnings)
        return 1
    if word in ("-S", "-P", "-PP"):
        what = "view sequences" if word == "-S" else "persistent rpict processes"
        raise UsageError(f"{word}: {what} are not supported")
    if word.startswith("-vt") and len(word) == 4 and word[3] not in VIEW_TYPES:
        raise UsageError(f"unknown view type in '{word}'")
    raise unknown_option(word)
