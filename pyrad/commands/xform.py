"""pyrad xform: Radiance's xform (transform, rename and array scene primitives)."""

from __future__ import annotations

import sys
from typing import Sequence

from pyrad.errors import PyradError
from pyrad.generators.xform import ArgFileComment, Job, copy_headers, plan, transform_primitives
from pyrad.scene.primitive import Primitive
from pyrad.scene.writer import format_primitive

HELP = """\
usage: pyrad xform [-c|-e][-I][-m mod][-n name][-a N][transforms] [file ...]
       pyrad xform [options] -f argfile [file ...]

Transforms scene files (standard input when none is named) as Radiance's xform does.
  -t x y z      translate            -rx/-ry/-rz deg  rotate about an axis
  -s f          scale                -mx/-my/-mz      mirror in a coordinate plane
  -i N          repeat the transforms since the previous -i N times
  -a N          array of N copies: copy k applies the following transforms k times
                (copies named a<k>, nested arrays a<k>.<j>)
  -n name       prefix surface names with name.    -m mod   give surfaces modifier mod
  -I            turn surfaces inside out           -c / -e  keep / expand !commands (-e default)
  -f argfile    one set of arguments per line (copies named i<k>); '-f -' reads them from
                standard input
  --allow-commands   let !commands in the input run programs other than pyrad's generators

Not supported (rejected with a message): none (every xform option is accepted).
"""


def _split_allow(argv: Sequence[str]) -> tuple[list[str], bool]:
    words = [w for w in argv if w != "--allow-commands"]
    return words, len(words) != len(argv)


class _Inputs:
    """Reads each input once (xform reads a file again for every copy; we reuse it)."""

    def __init__(self, allow_commands: bool, given: list[Primitive] | None):
        self.allow = allow_commands
        self.given = given
        self.cache: dict[str, list[Primitive]] = {}
        self.stdin_cache: str | None = None

    def stdin_text(self) -> str:
        if self.stdin_cache is None:
            self.stdin_cache = sys.stdin.read()
        return self.stdin_cache

    def primitives(self, job: Job) -> list[Primitive]:
        from pyrad.scene.reader import read_scene_file, read_scene_text
        if not job.files:
            if self.given is not None:
                return self.given
            if "<stdin>" not in self.cache:
                self.cache["<stdin>"] = read_scene_text(self.stdin_text(), "<stdin>",
                                                        allow_commands=self.allow)
            return self.cache["<stdin>"]
        prims: list[Primitive] = []
        for name in job.files:
            if name not in self.cache:
                self.cache[name] = read_scene_file(_locate(name), allow_commands=self.allow)
            prims.extend(self.cache[name])
        return prims


def _locate(name: str) -> str:
    from pyrad.searchpath import find_file
    path = find_file(name)
    if path is None:
        raise PyradError(f"cannot find file \"{name}\"")
    return str(path)


def generate(argv: list[str], input: list[Primitive] | None = None, *,
             allow_commands: bool = False) -> list[Primitive]:
    """The primitives of ``xform ARGV``; ``input`` stands for standard input (a pipeline's
    previous stage).  -c has no effect here: commands are always expanded by the reader."""
    words, allow = _split_allow(argv)
    inputs = _Inputs(allow or allow_commands, input)
    out: list[Primitive] = []
    for job in plan(words, "xform", inputs.stdin_text):
        if isinstance(job, ArgFileComment):
            continue
        for copy in transform_primitives(job, inputs.primitives(job)):
            out.extend(copy)
    return out


def main(argv: list[str]) -> int:
    words, allow = _split_allow(argv)
    inputs = _Inputs(allow, None)
    jobs = plan(words, "xform", inputs.stdin_text)
    write = sys.stdout.write
    for job in jobs:
        if isinstance(job, ArgFileComment):
            write(job.text + "\n")
            continue
        if not job.expand:
            _write_unexpanded(job, inputs)
            continue
        copies = transform_primitives(job, inputs.primitives(job))
        for header, copy in zip(copy_headers(job), copies):
            write(f"# {header}\n")
            write("".join(map(format_primitive, copy)))
    return 0


def _write_unexpanded(job: Job, inputs: _Inputs) -> None:
    """-c: !command lines pass through, piped into xform -e with this copy's transform."""
    if not job.files:
        chunks = _read_keeping_commands(inputs.stdin_text(), "<stdin>")
    else:
        chunks = []
        for name in job.files:
            path = _locate(name)
            with open(path, encoding="utf-8", errors="replace") as handle:
                chunks.extend(_read_keeping_commands(handle.read(), path))
    for k, header in enumerate(copy_headers(job)):
        sys.stdout.write(f"# {header}\n")
        words = header.split(" ")
        tail = ["xform", "-e", *(w for w in words[1:] if w != "-c")]
        for chunk in chunks:
            if isinstance(chunk, str):
                piped = f" | {' '.join(tail)}" if len(words) > 1 else ""
                sys.stdout.write(f"\n{chunk}{piped}\n")
            else:
                copy = transform_primitives(_single_copy(job, k), chunk)[0]
                sys.stdout.write("".join(map(format_primitive, copy)))


def _single_copy(job: Job, k: int) -> Job:
    from dataclasses import replace
    index = job.copy_indices()[k]
    fixed = [job.resolve(w, index) for w in job.header_words]
    return replace(job, array_sizes=[], header_words=fixed,
                   xf_words=[job.resolve(w, index) for w in job.xf_words],
                   prefixes=[job.resolve(w, index) for w in job.prefixes],
                   matrices=job.matrices[k:k + 1], scales=job.scales[k:k + 1])


def _read_keeping_commands(text: str, filename: str) -> list:
    """Primitive runs and '!command' lines, in order (commands kept as text)."""
    from pyrad.scene.reader import CommandLine, iter_scene_items
    chunks: list = []
    run: list[Primitive] = []
    for item in iter_scene_items(text, filename):
        if isinstance(item, CommandLine):
            if run:
                chunks.append(run)
                run = []
            chunks.append("!" + item.text)
        else:
            run.append(item)
    if run:
        chunks.append(run)
    return chunks
