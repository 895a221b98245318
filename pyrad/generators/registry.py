"""The generators a scene's ``!`` line runs in-process (pyrad/scene/inline.py), by name.

Each is ``generate(argv, input, reader)`` in its own module here: ``argv`` without the program
name, ``input`` the previous pipeline stage's primitives (None for the first), ``reader`` the scene
reader for the files a generator reads (pyrad/scene/reading.py). The `pyrad <name>` commands
wrap the same functions. A generator's module is imported when a scene first names it: genworm
brings the .cal compiler, gensky the solar tables, and most scenes use neither.
"""

from __future__ import annotations

from typing import Callable, Optional

from pyrad.scene.primitive import Primitive
from pyrad.scene.reading import SceneReader

Generator = Callable[[list[str], Optional[list[Primitive]], Optional[SceneReader]],
                     list[Primitive]]


def _genbox() -> Generator:
    from pyrad.generators.genbox import generate
    return generate


def _genworm() -> Generator:
    from pyrad.generators.genworm import generate
    return generate


def _gensky() -> Generator:
    from pyrad.generators.gensky import generate
    return generate


def _xform() -> Generator:
    from pyrad.generators.xform import generate
    return generate


# name -> a function that imports the generator and returns its generate().
INLINE_GENERATORS: dict[str, Callable[[], Generator]] = {
    "genbox": _genbox, "genworm": _genworm, "gensky": _gensky, "xform": _xform,
}


def inline_generator(name: str) -> Generator | None:
    """The generate() of the generator called ``name``; None when pyrad has no such generator."""
    load = INLINE_GENERATORS.get(name)
    return None if load is None else load()
