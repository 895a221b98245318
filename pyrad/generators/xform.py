"""xform: transform, rename and array scene primitives (src/gen/xform.c).

How Radiance's xform treats its arguments, reproduced here:

* ``-f argfile``: every non-comment line of the file is a set of arguments put in place of
  ``-f argfile``; copy k is named with ``-n i<k>`` (or ``<name>.<k>`` when the line or command has
  ``-n name``).
* ``-a N``: N copies; copy k replaces ``-a N`` with ``-i k`` (the transforms that follow are
  applied k times) and is named ``a<k>`` (or ``<name>.<k>``).  Several ``-a`` nest, the first
  outermost, names joined by dots (``a3.7``).  Radiance re-runs itself per copy; here all copies
  are one stack of matrices and every primitive's coordinates are transformed for all copies in
  one numpy operation.
* ``-n`` prefixes surface names (several ``-n`` join with '.'), ``-m`` replaces surface modifiers,
  ``-I`` turns surfaces inside out (sphere <-> bubble, cone <-> cup, cylinder <-> tube, polygon
  vertex order reversed, ring normal negated); a mirroring transform reverses polygons too.
* ``-c`` leaves ``!command`` lines unexpanded, appending ``| xform -e <transform>``; ``-e``
  (the default) expands them.
* Types whose string arguments take a transform (patterns, textures, mixtures, function
  materials, instance, mesh) get xform's transform words appended to their strings.
"""

from __future__ import annotations

import gc
import itertools
import re
import shlex
import sys
from dataclasses import dataclass, field
from typing import Callable, Sequence, Union

import numpy as np

from pyrad.errors import PyradError, UsageError
from pyrad.generators.transform import ArrayIndex, compose_segments, parse_segments
from pyrad.scene.primitive import Primitive
from pyrad.scene.reading import SceneReader
from pyrad.scene.types import TYPES
from pyrad.searchpath import find_file


# ---------------------------------------------------------------- argument planning


@dataclass(frozen=True)
class CopyName:
    """Placeholder for the name a copy of array ``which`` gets (``a<k>`` or ``<old>.<k>``)."""
    which: int
    old: Union[str, "CopyName", None]


Word = Union[str, ArrayIndex, CopyName]


@dataclass
class Job:
    """One run of xform's main(): options, a stack of transforms (one per copy), input files."""
    array_sizes: list[int]
    header_words: list[Word]           # what Radiance prints after '# ' (program name first)
    xf_words: list[Word]               # the transform words (added to function strings)
    prefixes: list[Word]               # -n values in order
    modifier: str | None
    invert: bool
    expand: bool
    files: list[str]
    matrices: np.ndarray = field(default=None, repr=False)  # (n_copies, 4, 4)
    scales: np.ndarray = field(default=None, repr=False)    # (n_copies,) signed

    @property
    def n_copies(self) -> int:
        return len(self.scales)

    def copy_indices(self) -> list[tuple[int, ...]]:
        return list(itertools.product(*(range(n) for n in self.array_sizes)))

    def resolve(self, word: Word, index: tuple[int, ...]) -> str:
        if isinstance(word, str):
            return word
        if isinstance(word, ArrayIndex):
            return str(index[word.which])
        k = index[word.which]
        if word.old is None:
            return f"a{k}"
        return f"{self.resolve(word.old, index)}.{k}"

    def resolved(self, words: Sequence[Word]) -> list[list[str]]:
        """``words`` written out for every copy (shared lists where nothing varies)."""
        if all(isinstance(w, str) for w in words):
            return [list(words)] * self.n_copies
        columns = [self.values(w) for w in words]
        return [list(row) for row in zip(*columns)]

    def values(self, word: Word) -> list[str]:
        """The value ``word`` takes in every copy (copies in order, first array outermost)."""
        n = self.n_copies
        if isinstance(word, str):
            return [word] * n
        which = word.which
        inner = int(np.prod(self.array_sizes[which + 1:], dtype=np.int64))
        outer = n // (inner * self.array_sizes[which])
        digits = [str(k) for k in range(self.array_sizes[which])]
        index = [d for d in digits for _ in range(inner)] * outer
        if isinstance(word, ArrayIndex):
            return index
        if word.old is None:
            return ["a" + d for d in index]
        return [f"{o}.{d}" for o, d in zip(self.values(word.old), index)]


@dataclass
class ArgFileComment:
    """A comment or blank line of a -f argument file (xform echoes it to its output)."""
    text: str


def _atoi(word: str) -> int:
    m = re.match(r"\s*[+-]?\d+", word)
    return int(m.group()) if m else 0


def plan(argv: Sequence[str], program: str = "xform", stdin_text: Callable[[], str] | None = None
         ) -> list[Job | ArgFileComment]:
    """Turn xform's arguments (without the program name) into jobs, as main/doargf/doarray do."""
    words = list(argv)
    if "-f" in words:
        return _plan_argfile(words, program, stdin_text)
    return [_plan_arrays(words, program)]


def _read_argfile(name: str, stdin_text) -> list[str]:
    if name == "-":
        if stdin_text is None:
            raise UsageError("-f - needs standard input")
        return stdin_text().splitlines()
    try:
        with open(name) as handle:
            lines = handle.read().splitlines()
    except OSError:
        raise PyradError(f"cannot open argument file \"{name}\"") from None
    if not any(line and not line.startswith("#") for line in lines):
        raise PyradError(f"empty argument file \"{name}\"")
    return lines


def _argfile_words(line: str) -> list[str]:
    text = line[1:] if line.startswith("!") else line
    if text.startswith("xform "):
        text = text[6:]
    try:
        return shlex.split(text)
    except ValueError as exc:
        raise UsageError(f"bad argument line '{line}': {exc}") from None


def _plan_argfile(words: list[str], program: str, stdin_text) -> list[Job | ArgFileComment]:
    at = words.index("-f")
    if at + 1 >= len(words) or (words[at + 1].startswith("-") and words[at + 1] != "-"):
        raise UsageError("missing file for -f option")
    before, after = words[:at], words[at + 2:]
    out: list[Job | ArgFileComment] = []
    k = 0
    for line in _read_argfile(words[at + 1], stdin_text):
        if not line or line.startswith("#"):
            out.append(ArgFileComment(line))
            continue
        new = before + _argfile_words(line) + after
        if "-n" in new[:-1]:
            where = new.index("-n") + 1
            new[where] = f"{new[where]}.{k}"
        else:
            new = ["-n", f"i{k}"] + new
        out.extend(plan(new, program, stdin_text))
        k += 1
    return out


def _plan_arrays(words: list[Word], program: str) -> Job:
    sizes: list[int] = []
    while "-a" in words:
        at = words.index("-a")
        count = _atoi(words[at + 1]) if at + 1 < len(words) and isinstance(words[at + 1], str) else 0
        if count <= 0:
            raise UsageError("missing count for -a option")
        which = len(sizes)
        sizes.append(count)
        old = None
        new_words: list[Word] = []
        for i, w in enumerate(words):
            if i > 0 and words[i - 1] == "-n":
                old = w
                new_words.append(None)  # filled below, once the last -n value is known
            else:
                new_words.append(w)
        name = CopyName(which, old)
        new_words = [name if w is None else w for w in new_words]
        new_words[at] = "-i"
        new_words[at + 1] = ArrayIndex(which)
        if old is None:
            new_words = ["-n", name] + new_words
        words = new_words
    return _plan_main(words, sizes, program)


def _plan_main(words: list[Word], sizes: list[int], program: str) -> Job:
    modifier, prefixes, invert, expand = None, [], False, True
    a = 0
    while a < len(words):
        w = words[a]
        if not isinstance(w, str) or not w.startswith("-") or len(w) != 2:
            break
        if w == "-m" and a + 1 < len(words):
            modifier = modifier if modifier is not None else words[a + 1]
            a += 2
        elif w == "-n" and a + 1 < len(words):
            prefixes.append(words[a + 1])
            a += 2
        elif w == "-c":
            expand, a = False, a + 1
        elif w == "-e":
            expand, a = True, a + 1
        elif w == "-I":
            invert, a = not invert, a + 1
        else:
            break
    xf_start = a
    segments, used = parse_segments(words[a:])
    a += used
    if a < len(words) and isinstance(words[a], str) and words[a].startswith("-") \
            and words[a] != "-":
        raise UsageError(f"command line error at '{words[a]}'")
    if any(not isinstance(w, str) for w in words[a:]):
        raise UsageError("command line error (misplaced -a or -n)")
    matrices, scales = compose_segments(segments, sizes)
    if not sizes:
        matrices, scales = matrices[None], np.array([scales])
    if not np.isfinite(matrices).all():
        raise UsageError("the transform is not finite")
    return Job(sizes, [program, *words[:a]], list(words[xf_start:a]), prefixes, modifier,
               invert, expand, [str(f) for f in words[a:]], matrices, scales)


# ---------------------------------------------------------------- primitive transforms


@dataclass
class Copies:
    """Everything a type handler needs about the copies being made."""
    job: Job
    sca: np.ndarray        # (n,) positive scale factors
    reverse: np.ndarray    # (n,) reverse surface orientation (mirror xor -I)
    xf_strings: list[tuple[str, ...]]   # per copy, words added to function strings
    mist_prefix: list[str | None]       # per copy, -n prefix (for mist's source names)

    def points(self, p: np.ndarray) -> np.ndarray:
        """(k, 3) points -> (n, k, 3)."""
        m = self.job.matrices
        return np.einsum("kj,nji->nki", p, m[:, :3, :3]) + m[:, None, 3, :3]

    def vectors(self, v: np.ndarray) -> np.ndarray:
        return np.einsum("kj,nji->nki", v, self.job.matrices[:, :3, :3])


class BadPrimitive(Exception):
    pass


def _reals(prim: Primitive, n: int | None = None, *, strings_ok: bool = False,
           at_least: int | None = None) -> np.ndarray:
    if prim.strings and not strings_ok:
        raise BadPrimitive()
    if n is not None and len(prim.reals) != n:
        raise BadPrimitive()
    if at_least is not None and len(prim.reals) < at_least:
        raise BadPrimitive()
    return np.asarray(prim.reals, dtype=float)


def _flat(arr: np.ndarray, n: int) -> list[tuple[float, ...]]:
    return list(map(tuple, arr.reshape(n, -1).tolist()))


def _round6(values: np.ndarray) -> np.ndarray:
    """Radiance prints these with %12.6g: keep exactly what it prints."""
    return np.vectorize(lambda v: float(f"{v:.6g}"), otypes=[float])(values)


def _same(prim: Primitive, c: Copies):
    return None, prim.reals  # the same strings and reals for every copy


def _source(prim, c):
    f = _reals(prim, 4)
    d = c.vectors(f[None, :3])[:, 0]
    return None, _flat(np.column_stack([d, np.full(len(d), f[3])]), len(d))


def _sphere(prim, c):
    f = _reals(prim, 4)
    p = c.points(f[None, :3])[:, 0]
    return None, _flat(np.column_stack([p, f[3] * c.sca]), len(p))


def _polygon(prim, c):
    f = _reals(prim)
    if len(f) % 3:
        raise BadPrimitive()
    verts = f.reshape(-1, 3)
    out = c.points(verts)
    if c.reverse.any():
        out[c.reverse] = out[c.reverse][:, ::-1]
    return None, _flat(out, len(out))


def _cone(prim, c):
    f = _reals(prim, 8)
    p = c.points(f[:6].reshape(2, 3)).reshape(-1, 6)
    return None, _flat(np.column_stack([p, f[6] * c.sca, f[7] * c.sca]), len(p))


def _cylinder(prim, c):
    f = _reals(prim, 7)
    p = c.points(f[:6].reshape(2, 3)).reshape(-1, 6)
    return None, _flat(np.column_stack([p, f[6] * c.sca]), len(p))


def _ring(prim, c):
    f = _reals(prim, 8)
    p = c.points(f[None, :3])[:, 0]
    d = c.vectors(f[None, 3:6])[:, 0]
    if c.job.invert:
        d = -d
    return None, _flat(np.column_stack([p, d, f[6] * c.sca, f[7] * c.sca]), len(p))


def _glow(prim, c):
    f = _reals(prim, 4)
    n = len(c.sca)
    return None, _flat(np.column_stack([np.tile(f[:3], (n, 1)), f[3] * c.sca]), n)


def _spot(prim, c):
    f = _reals(prim, 7)
    d = c.vectors(f[None, 4:7])[:, 0]
    return None, _flat(np.column_stack([np.tile(f[:4], (len(d), 1)), d]), len(d))


def _dielectric(prim, c, count=5, colours=((0, 3),)):
    f = _reals(prim, count)
    n = len(c.sca)
    out = np.tile(f, (n, 1))
    for lo, hi in colours:
        out[:, lo:hi] = f[lo:hi][None, :] ** (1.0 / c.sca)[:, None]
    if not np.isfinite(out).all():
        raise BadPrimitive()
    return None, _flat(_round6(out), n)


def _interface(prim, c):
    return _dielectric(prim, c, 8, ((0, 3), (4, 7)))


def _mist(prim, c):
    f = _reals(prim, strings_ok=True)
    if len(f) > 7:
        raise BadPrimitive()
    n = len(c.sca)
    out = np.tile(f, (n, 1))
    if len(f) > 2:
        out[:, :3] = f[None, :3] / c.sca[:, None]
    reals = _flat(_round6(out), n)
    strings = [tuple(_mist_names(s, p) for s in prim.strings) for p in c.mist_prefix]
    return strings, reals


def _mist_names(word: str, prefix: str | None) -> str:
    """mist's source names get the -n prefix; Radiance prefixes each '>'-separated part."""
    if prefix is None:
        return word
    parts = re.findall(r"[^>]*>|[^>]+$", word)
    return "".join(f"{prefix}.{part}" for part in parts)


def _text(prim, c):
    f = _reals(prim, strings_ok=True, at_least=9)
    n = len(c.sca)
    anchor = c.points(f[None, :3])[:, 0]
    axes = c.vectors(f[3:9].reshape(2, 3)).reshape(-1, 6)
    return None, _flat(np.column_stack([anchor, axes, np.tile(f[9:], (n, 1))]), n)


def _with_transform(prim, c):
    strings = [prim.strings + extra for extra in c.xf_strings]
    return strings, prim.reals


# Radiance's xform appends its transform to every type with functions, data or a picture
# (hasfunc), and to instances and meshes.
_FUNCTION_TYPES = (*(name for name, info in TYPES.items() if info.function), "instance", "mesh")
_PLAIN_MODIFIERS = ("plastic", "metal", "glass", "trans", "light", "illum", "mirror",
                    "antimatter", "alias")

HANDLERS: dict[str, Callable] = {
    "source": _source, "sphere": _sphere, "bubble": _sphere, "polygon": _polygon,
    "cone": _cone, "cup": _cone, "cylinder": _cylinder, "tube": _cylinder, "ring": _ring,
    "glow": _glow, "spotlight": _spot, "dielectric": _dielectric, "interface": _interface,
    "mist": _mist, "brighttext": _text, "colortext": _text, "mixtext": _text,
    **{t: _with_transform for t in _FUNCTION_TYPES},
    **{t: _same for t in _PLAIN_MODIFIERS},
}
# Surfaces (and instance/mesh) take the new modifier, name prefix and -I inversion.
INSIDE_OUT = {"polygon": "polygon", "source": "source", "cone": "cup", "cup": "cone",
              "sphere": "bubble", "bubble": "sphere", "ring": "ring", "cylinder": "tube",
              "tube": "cylinder", "instance": "instance", "mesh": "mesh"}


def _copies(job: Job) -> Copies:
    sca = np.abs(job.scales)
    reverse = (job.scales < 0) ^ job.invert
    xf_words = job.resolved(job.xf_words)
    reset = bool(job.xf_words) and job.xf_words[0] != "-i"
    xf_strings = [tuple((["-i", "1"] if reset else []) + w) for w in xf_words]
    prefix = _prefixes(job)
    return Copies(job, sca, reverse, xf_strings, prefix)


def _prefixes(job: Job) -> list[str | None]:
    if not job.prefixes:
        return [None] * job.n_copies
    return [".".join(words) for words in job.resolved(job.prefixes)]


def transform_primitives(job: Job, prims: Sequence[Primitive]) -> list[list[Primitive]]:
    """The primitives of every copy (copy order as Radiance writes them)."""
    # Millions of new objects would trigger Python's cycle collector over and over (it scans
    # all live containers each time); none of these objects form cycles, so pause it.
    paused = gc.isenabled()
    gc.disable()
    try:
        return _transform_all(job, prims)
    finally:
        if paused:
            gc.enable()


def _transform_all(job: Job, prims: Sequence[Primitive]) -> list[list[Primitive]]:
    c = _copies(job)
    n = job.n_copies
    columns = []  # one column per input primitive: its n copies
    for prim in prims:
        handler = HANDLERS.get(prim.type)
        if handler is None:
            raise PyradError(f"{prim.where()}: cannot transform unknown object type "
                             f"\"{prim.type}\"")
        try:
            strings, reals = handler(prim, c)
        except BadPrimitive:
            raise PyradError(f"{prim.where()}: bad {prim.type} \"{prim.name}\"") \
                from None
        columns.append(_column(prim, strings, reals, job, c, n))
    if not columns:
        return [[] for _ in range(n)]
    return [list(row) for row in zip(*columns)]


def _column(prim: Primitive, strings, reals, job: Job, c: Copies, n: int) -> list[Primitive]:
    """The n copies of one primitive; what does not vary is decided once, outside the loop."""
    modifier, typ = prim.modifier, prim.type
    names = [prim.name] * n
    if typ in INSIDE_OUT:
        if job.modifier is not None:
            modifier = job.modifier
        if job.invert:
            typ = INSIDE_OUT[typ]
        if c.mist_prefix[0] is not None:
            names = [f"{p}.{prim.name}" for p in c.mist_prefix]
    strings = [prim.strings] * n if strings is None else strings
    reals = [reals] * n if isinstance(reals, tuple) else reals
    file, line = prim.file, prim.line
    return [Primitive(modifier, typ, name, s, (), r, file, line)
            for name, s, r in zip(names, strings, reals)]


def copy_headers(job: Job) -> list[str]:
    """The '# xform ...' comment Radiance prints before each copy."""
    return [" ".join(words) for words in job.resolved(job.header_words)]


# ---------------------------------------------------------------- inputs and generate()


def split_allow_commands(argv: Sequence[str]) -> tuple[list[str], bool]:
    """xform's words without pyrad's --allow-commands, and whether it was there."""
    words = [w for w in argv if w != "--allow-commands"]
    return words, len(words) != len(argv)


class SceneInputs:
    """Reads each input once (xform reads a file again for every copy; we reuse it).

    ``given`` stands for standard input (a pipeline's previous stage); ``reader`` reads the
    files (pyrad.scene.reader's READER, handed down: see pyrad/scene/reading.py)."""

    def __init__(self, allow_commands: bool, given: list[Primitive] | None, reader: SceneReader,
                 comments: bool = False):
        self.allow = allow_commands
        self.given = given
        self.reader = reader
        self.comments = comments        # the files' comments stay in place among primitives
        self.cache: dict[str, list[Primitive]] = {}
        self.stdin_cache: str | None = None

    def stdin_text(self) -> str:
        if self.stdin_cache is None:
            self.stdin_cache = sys.stdin.read()
        return self.stdin_cache

    def primitives(self, job: Job) -> list[Primitive]:
        if not job.files:
            if self.given is not None:
                return self.given
            if "<stdin>" not in self.cache:
                self.cache["<stdin>"] = self.reader.read_text(self.stdin_text(), "<stdin>",
                                                              allow_commands=self.allow,
                                                              comments=self.comments)
            return self.cache["<stdin>"]
        prims: list[Primitive] = []
        for name in job.files:
            if name not in self.cache:
                self.cache[name] = self.reader.read_file(locate_scene_file(name),
                                                         allow_commands=self.allow,
                                                         comments=self.comments)
            prims.extend(self.cache[name])
        return prims


def locate_scene_file(name: str) -> str:
    """The path of an input file xform names, searched for as pyrad finds files (searchpath.py)."""
    path = find_file(name)
    if path is None:
        raise PyradError(f"cannot find file \"{name}\"")
    return str(path)


def generate(argv: list[str], input: list[Primitive] | None, reader: SceneReader, *,
             allow_commands: bool = False) -> list[Primitive]:
    """The primitives of ``xform ARGV``; ``input`` stands for standard input (a pipeline's
    previous stage), ``reader`` reads the files.  -c has no effect here: commands are always
    expanded by the reader."""
    words, allow = split_allow_commands(argv)
    inputs = SceneInputs(allow or allow_commands, input, reader)
    out: list[Primitive] = []
    for job in plan(words, "xform", inputs.stdin_text):
        if isinstance(job, ArgFileComment):
            continue
        for copy in transform_primitives(job, inputs.primitives(job)):
            out.extend(copy)
    return out
