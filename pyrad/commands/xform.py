"""pyrad xform: Radiance's xform (transform, rename and array scene primitives)."""

from __future__ import annotations

import sys

from pyrad.generators.xform import (
    ArgFileComment,
    Job,
    SceneInputs,
    copy_headers,
    locate_scene_file,
    plan,
    split_allow_commands,
    transform_primitives,
)
from pyrad.scene.primitive import Primitive
from pyrad.scene.reader import READER, CommandLine, Comment, iter_scene_items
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


def main(argv: list[str]) -> int:
    words, allow = split_allow_commands(argv)
    inputs = SceneInputs(allow, None, READER, comments=True)
    jobs = plan(words, "xform", inputs.stdin_text)
    write = sys.stdout.write
    for job in jobs:
        if isinstance(job, ArgFileComment):
            write(job.text + "\n")
            continue
        if not job.expand:
            _write_unexpanded(job, inputs)
            continue
        primitives, comments = _split_comments(inputs.primitives(job))
        copies = transform_primitives(job, primitives)
        for header, copy in zip(copy_headers(job), copies):
            write(f"# {header}\n")
            _write_with_comments(copy, comments, write)
    return 0


def _split_comments(items: list) -> tuple[list[Primitive], list[tuple[int, str]]]:
    """The primitives, and each comment with the number of primitives before it."""
    primitives, comments = [], []
    for item in items:
        if isinstance(item, Comment):
            comments.append((len(primitives), item.text))
        else:
            primitives.append(item)
    return primitives, comments


def _write_with_comments(copy: list[Primitive], comments: list[tuple[int, str]], write) -> None:
    """One copy's primitives with the input's comments where they were: Radiance's xform
    copies each comment line as it reads it, for every copy."""
    done = 0
    for position, text in comments:
        write("".join(map(format_primitive, copy[done:position])))
        write(text + "\n")
        done = position
    write("".join(map(format_primitive, copy[done:])))


def _write_unexpanded(job: Job, inputs: SceneInputs) -> None:
    """-c: !command lines pass through, piped into xform -e with this copy's transform."""
    if not job.files:
        chunks = _read_keeping_commands(inputs.stdin_text(), "<stdin>")
    else:
        chunks = []
        for name in job.files:
            path = locate_scene_file(name)
            with open(path, encoding="utf-8", errors="replace") as handle:
                chunks.extend(_read_keeping_commands(handle.read(), path))
    for k, header in enumerate(copy_headers(job)):
        sys.stdout.write(f"# {header}\n")
        words = header.split(" ")
        tail = ["xform", "-e", *(w for w in words[1:] if w != "-c")]
        for chunk in chunks:
            if isinstance(chunk, Comment):
                sys.stdout.write(chunk.text + "\n")
            elif isinstance(chunk, str):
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
    """Primitive runs, '!command' lines and comments, in order (commands kept as text)."""
    chunks: list = []
    run: list[Primitive] = []
    for item in iter_scene_items(text, filename, comments=True):
        if isinstance(item, (CommandLine, Comment)):
            if run:
                chunks.append(run)
                run = []
            chunks.append(item if isinstance(item, Comment) else "!" + item.text)
        else:
            run.append(item)
    if run:
        chunks.append(run)
    return chunks
