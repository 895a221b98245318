"""pyrad oconv: compile scene files into the scene file pyrad's renderers load.

Radiance's oconv builds an octree; pyrad's renderer traces an Embree BVH over triangles plus exact
quadrics, so pyrad writes its own compiled scene (pyrad.scene.compiled). The options are oconv's.
"""

from __future__ import annotations

import sys

from pyrad.diagnostics import set_warnings_enabled, warn
from pyrad.errors import UsageError
from pyrad.options import ArgReader, unknown_option
from pyrad.render.plugins import refuse_unrendered
from pyrad.scene.compile import compile_scene
from pyrad.scene.compiled import load, write_scene
from pyrad.streams import atomic_output

HELP = """\
usage: pyrad oconv [-i scene.oct | -b xmin ymin zmin size] [-n objlim] [-r maxres] [-f] [-w]
                   [--allow-commands] [-] [files ...] > scene.oct

Read Radiance scene files (and '!command' lines in them) and write a compiled scene to standard
output. A lone '-' reads the scene from standard input (and, as in oconv, ends the options); an
argument starting with '!' is a command whose output is read as a scene file
('!xform -m gold vase.rad'), run as '!' lines are (pyrad generators in-process).

  -i scene.oct     start from an existing pyrad compiled scene and add the files to it
  -b x y z size    the scene must fit in this cube (else an error, as in oconv); with -i,
                   not allowed
  -n objlim        accepted for compatibility: octree voxel set size; pyrad builds a BVH,
                   which has no such limit (a warning says so)
  -r maxres        accepted for compatibility: octree resolution; ignored with a warning for
                   the same reason
  -f               frozen octree: pyrad always stores the whole scene in the file (surfaces,
                   materials, resolved file paths), so -f changes nothing
  -w               no warnings
  --allow-commands run inline '!commands' that are not pyrad generators as real programs

Errors name the scene file and line (undefined modifier, wrong argument count, unknown type,
missing .cal or picture file). What pyrad's renderer cannot render yet is refused the same way,
never left out: instance and mesh primitives, and materials or patterns it has no model for
(trans, mirror, mixfunc, ...) once a surface uses them; unused definitions are accepted.

Not supported (rejected with a message): none (every oconv option is accepted).
"""


def _parse(argv: list[str]) -> dict:
    args = ArgReader(argv)
    opts = {"input": None, "bounds": None, "allow_commands": False, "files": []}
    while args.has_more():
        word = args.peek()
        if not word.startswith("-") or word == "-":
            break
        word = args.next_word()
        if word == "-i":
            opts["input"] = args.value(word)
        elif word == "-b":
            values = args.values_float(word, 4)
            if values[3] <= 0:
                raise UsageError(f"option -b needs a positive cube size, got {values[3]:g}")
            opts["bounds"] = (values[:3], values[3])
        elif word in ("-n", "-r"):
            value = args.value_int(word)
            what = "voxel object limit" if word == "-n" else "octree resolution"
            warn(f"{word} {value}: pyrad builds a BVH, which needs no {what}; ignored")
        elif word == "-f":
            pass                       # always frozen: see HELP
        elif word == "-w":
            set_warnings_enabled(False)
        elif word == "--allow-commands":
            opts["allow_commands"] = True
        else:
            raise unknown_option(word)
    opts["files"] = args.rest()
    if opts["input"] is not None and opts["bounds"] is not None:
        raise UsageError("only one of '-b' or '-i'")
    return opts


def main(argv: list[str]) -> int:
    opts = _parse(argv)
    from pyrad.scene.reader import read_scene_files

    base = load(opts["input"]) if opts["input"] is not None else None
    files = opts["files"] or (["-"] if base is None else [])
    primitives = read_scene_files(files, allow_commands=opts["allow_commands"])
    info = {"command": "oconv " + " ".join(argv)}
    scene = compile_scene(primitives, base=base, bounds=opts["bounds"], info=info)
    refuse_unrendered(scene)            # accepted means rendered
    with atomic_output(None) as stream:
        write_scene(scene, stream)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
