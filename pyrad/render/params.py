"""The rendering parameters shared by rpict and rtrace, with Radiance's option syntax.

Radiance's getrenderopt() (src/rt/renderopts.c) reads the options common to its renderers;
``apply_render_option`` does the same for pyrad. rpict and rtrace start from different defaults
(``RenderParams.for_rpict()`` / ``for_rtrace()``, the values ``rpict -defaults`` and
``rtrace -defaults`` print in Radiance 6).

``-sj`` is accepted as the old name of ``-ss`` (Radiance 3's tutorial command lines use it).
Options for features pyrad does not have (a participating medium, -me with non-zero
values; -ma, -mg and -ms change nothing without one and are accepted, as rad writes -ms into
every rpict command it makes; photon maps -ap/-am/-ac/-aC, spectral sampling -cs/-cw, .cal definitions -f source and
-e expr) are rejected with a message naming them rather than ignored.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field

from pyrad.errors import UsageError
from pyrad.options import check_bool, parse_float, parse_int


@dataclass
class RenderParams:
    # -u, -bv, -i
    uncorrelated: bool = False
    back_visible: bool = True
    irradiance: bool = False
    # -d*: direct (light source) calculation
    direct_threshold: float = 0.05      # -dt
    direct_certainty: float = 0.5       # -dc
    direct_jitter: float = 0.0          # -dj
    direct_sampling: float = 0.25       # -ds (max source size / distance before subdividing)
    direct_relays: int = 1              # -dr
    direct_pretest: int = 512           # -dp
    direct_visible: bool = True         # -dv
    # -s*: specular
    specular_sampling: float = 1.0      # -ss (-sj)
    specular_threshold: float = 0.15    # -st
    # -l*: limits
    max_depth: int = 7                  # -lr (<= 0: Russian roulette)
    min_weight: float = 1e-4            # -lw
    # -a*: ambient
    ambient_value: tuple[float, float, float] = (0.0, 0.0, 0.0)   # -av
    ambient_value_weight: int = 0       # -aw
    ambient_bounces: int = 0            # -ab
    ambient_accuracy: float = 0.2       # -aa
    ambient_resolution: int = 64        # -ar
    ambient_divisions: int = 512        # -ad
    ambient_supersamples: int = 128     # -as
    ambient_file: str | None = None     # -af
    # -ai/-aI include or -ae/-aE exclude modifiers from the ambient calculation
    ambient_include: bool | None = None   # True: include list, False: exclude list
    ambient_list: list[str] = field(default_factory=list)
    # -m*: participating medium (only the zero medium is supported)
    mist_extinction: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mist_albedo: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mist_eccentricity: float = 0.0
    mist_sampling: float = 0.0
    seed: int = 0                        # pyrad: the random seed (-u draws a fresh one)
    # pyrad: --diffuse-preview sh|voronoi, the ambient light of diffuse hits from the
    # environment's precomputed diffuse data instead of the ambient calculation
    diffuse_preview: str | None = None

    @classmethod
    def for_rpict(cls) -> "RenderParams":
        return cls()

    @classmethod
    def for_rtrace(cls) -> "RenderParams":
        return cls(uncorrelated=True, direct_threshold=0.03, direct_certainty=0.75,
                   direct_sampling=0.2, direct_relays=2, max_depth=-10,
                   ambient_accuracy=0.1, ambient_resolution=256, ambient_divisions=1024,
                   ambient_supersamples=512)

    def draw_seed(self) -> None:
        """-u+: a fresh seed each run (Radiance seeds from the clock); -u-: the same numbers
        every run (seed 0), so repeated runs give identical pictures."""
        self.seed = int.from_bytes(os.urandom(8), "little") if self.uncorrelated else 0

    def copy(self) -> "RenderParams":
        return dataclasses.replace(self, ambient_list=list(self.ambient_list))

    def check(self) -> None:
        """Reject settings for features pyrad does not implement (never ignore them)."""
        # Only an extinction makes a medium: Radiance's rayparticipate() returns at once
        # without one, and albedo, eccentricity and sampling distance act only through it
        # (mist, the other way to one, is refused by oconv).
        if any(self.mist_extinction):
            words = " ".join(f"{v:g}" for v in self.mist_extinction)
            raise UsageError(f"-me {words}: a participating medium is not supported yet (-ma, "
                             f"-mg and -ms are accepted: without one they change nothing)")
        if self.max_depth <= 0 and self.min_weight <= 0:
            raise UsageError("zero ray weight in Russian roulette (-lr <= 0 needs -lw > 0)")
        if self.diffuse_preview is not None:
            if self.diffuse_preview not in DIFFUSE_PREVIEWS:
                raise UsageError(f"--diffuse-preview {self.diffuse_preview}: one of "
                                 f"{', '.join(DIFFUSE_PREVIEWS)}")
            if self.ambient_file:
                raise UsageError("--diffuse-preview makes no ambient values to keep: drop "
                                 f"-af {self.ambient_file}")

    def defaults_text(self) -> str:
        """The render part of `-defaults`, in Radiance's layout."""
        def onoff(flag):
            return "+" if flag else "-"
        lines = [
            f"-i{onoff(self.irradiance)}\t\t\t\t# irradiance calculation "
            f"{'on' if self.irradiance else 'off'}",
            f"-u{onoff(self.uncorrelated)}\t\t\t\t# "
            + ("uncorrelated Monte Carlo sampling" if self.uncorrelated
               else "correlated quasi-Monte Carlo sampling"),
            f"-bv{onoff(self.back_visible)}\t\t\t\t# back face visibility "
            f"{'on' if self.back_visible else 'off'}",
            f"-dt {self.direct_threshold:f}\t\t\t# direct threshold",
            f"-dc {self.direct_certainty:f}\t\t\t# direct certainty",
            f"-dj {self.direct_jitter:f}\t\t\t# direct jitter",
            f"-ds {self.direct_sampling:f}\t\t\t# direct sampling",
            f"-dr {self.direct_relays:<9d}\t\t\t# direct relays",
            f"-dp {self.direct_pretest:<9d}\t\t\t# direct pretest density",
            f"-dv{onoff(self.direct_visible)}\t\t\t\t# direct visibility "
            f"{'on' if self.direct_visible else 'off'}",
            f"-ss {self.specular_sampling:f}\t\t\t# specular sampling",
            f"-st {self.specular_threshold:f}\t\t\t# specular threshold",
            "-av {:f} {:f} {:f}\t# ambient value".format(*self.ambient_value),
            f"-aw {self.ambient_value_weight:<9d}\t\t\t# ambient value weight",
            f"-ab {self.ambient_bounces:<9d}\t\t\t# ambient bounces",
            f"-aa {self.ambient_accuracy:f}\t\t\t# ambient accuracy",
            f"-ar {self.ambient_resolution:<9d}\t\t\t# ambient resolution",
            f"-ad {self.ambient_divisions:<9d}\t\t\t# ambient divisions",
            f"-as {self.ambient_supersamples:<9d}\t\t\t# ambient super-samples",
            f"-lr {self.max_depth:<9d}\t\t\t# limit reflection"
            + (" (Russian roulette)" if self.max_depth <= 0 else ""),
            f"-lw {self.min_weight:.2e}\t\t\t# limit weight",
        ]
        return "\n".join(lines) + "\n"


DIFFUSE_PREVIEWS = ("sh", "voronoi")


def _values(words: list[str], i: int, count: int) -> list[str]:
    if i + count >= len(words):
        raise UsageError(f"option {words[i]} needs {count} value{'s' if count > 1 else ''}")
    return words[i + 1:i + 1 + count]


def _float_option(attr):
    def apply(p, words, i):
        setattr(p, attr, parse_float(_values(words, i, 1)[0], words[i]))
        return 2
    return apply


def _int_option(attr):
    def apply(p, words, i):
        setattr(p, attr, parse_int(_values(words, i, 1)[0], words[i]))
        return 2
    return apply


def _color_option(attr):
    def apply(p, words, i):
        setattr(p, attr, tuple(parse_float(w, words[i]) for w in _values(words, i, 3)))
        return 4
    return apply


def _bool_option(attr, name):
    def apply(p, words, i):
        setattr(p, attr, check_bool(words[i], len(name), getattr(p, attr)))
        return 1
    return apply


def _ambient_list_option(include: bool, from_file: bool):
    def apply(p, words, i):
        value = _values(words, i, 1)[0]
        if p.ambient_include is not include:
            p.ambient_include = include
            p.ambient_list = []
        if from_file:
            p.ambient_list.extend(_read_word_file(value, words[i]))
        else:
            p.ambient_list.append(value)
        return 2
    return apply


def _read_word_file(name: str, option: str) -> list[str]:
    from pyrad.searchpath import find_file
    path = find_file(name)
    if path is None:
        kind = "include" if option == "-aI" else "exclude"
        raise UsageError(f"cannot open ambient {kind} file '{name}' ({option})")
    return path.read_text().split()


def _string_option(attr):
    def apply(p, words, i):
        setattr(p, attr, _values(words, i, 1)[0])
        return 2
    return apply


def _photon_map_option(p, words, i):
    raise UsageError(f"photon mapping ({words[i]}) is not supported")


def _cal_file_option(p, words, i):
    raise UsageError(f"-f {_values(words, i, 1)[0]}: loading .cal definitions into the "
                     "renderer (-f source) is not supported")


def _spectral_option(p, words, i):
    raise UsageError(f"{words[i]}: spectral sampling (-cs, -cw) is not supported; pyrad "
                     "renders in RGB")


def _is_cal_expression(words: list[str], i: int) -> bool:
    """Radiance's getrenderopt takes '-e WORD' as a .cal expression when WORD holds '=' or
    ':'; any other -e is left to the program (its error file)."""
    return words[i] == "-e" and i + 1 < len(words) and any(c in words[i + 1] for c in "=:")


# The option name (without its boolean suffix) -> how to apply it.
_BOOLEAN_OPTIONS = {
    "-u": _bool_option("uncorrelated", "-u"),
    "-bv": _bool_option("back_visible", "-bv"),
    "-i": _bool_option("irradiance", "-i"),
    "-dv": _bool_option("direct_visible", "-dv"),
}
_VALUE_OPTIONS = {
    "-dt": _float_option("direct_threshold"),
    "-dc": _float_option("direct_certainty"),
    "-dj": _float_option("direct_jitter"),
    "-ds": _float_option("direct_sampling"),
    "-dr": _int_option("direct_relays"),
    "-dp": _int_option("direct_pretest"),
    "-ss": _float_option("specular_sampling"),
    "-sj": _float_option("specular_sampling"),
    "-st": _float_option("specular_threshold"),
    "-lr": _int_option("max_depth"),
    "-lw": _float_option("min_weight"),
    "-av": _color_option("ambient_value"),
    "-aw": _int_option("ambient_value_weight"),
    "-aa": _float_option("ambient_accuracy"),
    "-ar": _int_option("ambient_resolution"),
    "-ad": _int_option("ambient_divisions"),
    "-as": _int_option("ambient_supersamples"),
    "-ab": _int_option("ambient_bounces"),
    "-af": _string_option("ambient_file"),
    "--diffuse-preview": _string_option("diffuse_preview"),
    "-ai": _ambient_list_option(True, False),
    "-aI": _ambient_list_option(True, True),
    "-ae": _ambient_list_option(False, False),
    "-aE": _ambient_list_option(False, True),
    "-me": _color_option("mist_extinction"),
    "-ma": _color_option("mist_albedo"),
    "-mg": _float_option("mist_eccentricity"),
    "-ms": _float_option("mist_sampling"),
    "-ap": _photon_map_option,
    "-am": _photon_map_option,
    "-apD": _photon_map_option,
    "-apo": _photon_map_option,
    "-apP": _photon_map_option,
    "-apm": _photon_map_option,
    "-apC": _photon_map_option,
    "-ac": _photon_map_option,
    "-aC": _photon_map_option,
    "-f": _cal_file_option,
    "-cs": _spectral_option,
    "-cw": _spectral_option,
}


def apply_render_option(params: RenderParams, words: list[str], i: int) -> int:
    """Apply the render option at words[i]; return the words consumed, 0 if not one of ours."""
    word = words[i]
    if _is_cal_expression(words, i):
        raise UsageError(f"-e {words[i + 1]}: .cal definitions on the command line (-e expr) "
                         "are not supported")
    if word in _VALUE_OPTIONS:
        return _VALUE_OPTIONS[word](params, words, i)
    for name in sorted(_BOOLEAN_OPTIONS, key=len, reverse=True):
        if word.startswith(name) and (len(word) == len(name) or word[len(name)] in "+-yYtTnNfF01"):
            if len(word) <= len(name) + 1:
                return _BOOLEAN_OPTIONS[name](params, words, i)
    return 0
