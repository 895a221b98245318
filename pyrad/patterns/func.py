"""Procedural patterns and textures: brightfunc, colorfunc, texfunc (Radiance's p_func.c,
t_func.c and the function set-up of func.c).

    mod brightfunc id   2+ refl funcfile transform          0   n A1 ..
    mod colorfunc id    4+ red green blue funcfile transform  0   n A1 ..
    mod texfunc id      4+ xpert ypert zpert funcfile transform  0  n A1 ..

The first strings are .cal EXPRESSIONS (usually a variable name) evaluated in the context of
funcfile ('.' for none) after pyrad's rayinit.cal; the real arguments are arg(1)..arg(n). The
transform words place the function in the scene (see pyrad.patterns.calenv). Everything is
compiled once, when the model is created for its modifier record; a batch of hits is then one
vectorized evaluation.

A value that is not finite (a .cal dividing by a variable that reaches 0, an overflow) makes
Radiance report "compute error" and leave that ray's pattern or texture out: pyrad does the
same, with one warning per modifier.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pyrad.cal import CalContext, RayEnv
from pyrad.diagnostics import warn
from pyrad.errors import SceneError
from pyrad.render.context import ShadingContext
from pyrad.render.interaction import Shading
from pyrad.scene.types import implements
from pyrad.patterns.calenv import FunctionFrame, frame_from_words, ray_variables, \
    transform_start
from pyrad.searchpath import find_file

EXPRESSION_PREFIX = "pyrad.sarg"     # names of the definitions made from string arguments


class FunctionModifier:
    """What every function modifier shares: its .cal context, its compiled expressions, its
    transform, its real arguments, and errors located at the primitive.

    ``file_position`` is the string holding the function file; ``expression_positions`` the
    strings that are expressions. Radiance's getfunc() looks for the transform after both."""

    file_position: int = 0
    expression_positions: tuple[int, ...] = ()

    def __init__(self, record, ctx: ShadingContext):
        self.record = record
        self._warned = False
        strings = list(record.strings)
        needed = max(self.file_position, *self.expression_positions) + 1
        if len(strings) < needed:
            raise self.error(f"bad # arguments ({len(strings)} strings, at least {needed} "
                             "needed)")
        self.args = tuple(float(a) for a in record.reals)
        self.cal = self._load_context(record)
        self.expressions = self._compile_expressions(strings)
        first = max(self.file_position, *self.expression_positions) + 1
        start = transform_start(strings, first)
        if start > first:
            # Radiance's getfunc() passes over them without a word; pyrad says so once
            warn(f"{record.where()}: {record.type} '{record.name}': string arguments "
                 f"{' '.join(strings[first:start])!r} before the transform are not used")
        self.frame: FunctionFrame = frame_from_words(strings[start:], record)

    # ----- set-up -----------------------------------------------------------------------------

    def error(self, message: str) -> SceneError:
        r = self.record
        return SceneError(f"{r.type} '{r.name}': {message}", r.file, r.line)

    def named_file(self, position: int, what: str) -> str:
        """The file string ``position`` names: where oconv found it, else looked up again
        (a compiled scene moved since); missing, an error naming ``what`` it should be."""
        record = self.record
        name = record.strings[position]
        path = record.paths.get(position)
        if path is None or not Path(path).is_file():
            found = find_file(name, record.file if record.file and
                              not record.file.startswith("!") else None)
            path = None if found is None else str(found)
        if path is None:
            raise self.error(f"cannot find {what} \"{name}\"")
        return path

    def _load_context(self, record) -> CalContext:
        cal = CalContext()
        if record.strings[self.file_position] == ".":
            return cal
        path = self.named_file(self.file_position, "function file")
        try:
            cal.load_file(path)
        except SceneError as err:
            raise self.error(str(err)) from None
        return cal

    def _compile_expressions(self, strings: list[str]) -> list:
        """Each expression string becomes a definition of its own, compiled now, so unknown
        names and syntax errors are reported before any ray is shaded."""
        names = []
        for position in self.expression_positions:
            text = strings[position]
            if ";" in text or not text.strip():
                raise self.error(f"bad expression '{text}' in string argument {position + 1}")
            name = f"{EXPRESSION_PREFIX}{position + 1}"
            try:
                self.cal.load_text(f"{name} = {text};",
                                   filename=f"{self.record.where()} (string {position + 1})",
                                   keep=True)
            except SceneError as err:
                raise self.error(f"bad expression '{text}': {err.bare_message}") from None
            names.append(name)
        try:
            return [self.cal.compile(name) for name in names]
        except SceneError as err:
            raise self.error(str(err)) from None

    # ----- evaluation -------------------------------------------------------------------------

    def environment(self, shading: Shading) -> RayEnv:
        return RayEnv(ray_variables(shading, self.frame), args=self.args)

    def evaluate(self, shading: Shading) -> tuple[RayEnv, list[np.ndarray]]:
        """The ray environment and the value of every expression, (N,) each."""
        env = self.environment(shading)
        try:
            return env, [f(env) for f in self.expressions]
        except SceneError as err:        # e.g. "missing real argument 4"
            raise self.error(str(err)) from None

    def usable(self, *values: np.ndarray) -> np.ndarray:
        """Rows where every value is finite; warns once per modifier about the others (where
        Radiance's "compute error" leaves the pattern out)."""
        ok = np.ones(len(values[0]), bool)
        for value in values:
            ok &= np.isfinite(value)
        if not ok.all() and not self._warned:
            self._warned = True
            r = self.record
            warn(f"{r.where()}: {r.type} '{r.name}': compute error (value not finite) on "
                 f"{int((~ok).sum())} rays; pattern left out there")
        return ok


@implements("brightfunc")
class BrightFunc(FunctionModifier):
    """pcol *= refl (one expression)."""

    file_position = 1
    expression_positions = (0,)

    def apply(self, ctx: ShadingContext, shading: Shading) -> None:
        if not len(shading):
            return
        _, (value,) = self.evaluate(shading)
        factor = np.where(self.usable(value), value, 1.0)
        shading.pcol = shading.pcol * factor[:, None]


@implements("colorfunc")
class ColorFunc(FunctionModifier):
    """pcol *= (red, green, blue) (three expressions)."""

    file_position = 3
    expression_positions = (0, 1, 2)

    def apply(self, ctx: ShadingContext, shading: Shading) -> None:
        if not len(shading):
            return
        _, values = self.evaluate(shading)
        ok = self.usable(*values)
        factor = np.where(ok[:, None], np.stack(values, axis=1), 1.0)
        shading.pcol = shading.pcol * factor


@implements("texfunc")
class TexFunc(FunctionModifier):
    """pert += the (xpert, ypert, zpert) displacement, brought from the function's
    coordinates back into the world (t_func.c: forward matrix, divided by its scale)."""

    file_position = 3
    expression_positions = (0, 1, 2)

    def apply(self, ctx: ShadingContext, shading: Shading) -> None:
        if not len(shading):
            return
        _, values = self.evaluate(shading)
        ok = self.usable(*values)
        displacement = np.where(ok[:, None], np.stack(values, axis=1), 0.0)
        shading.pert = shading.pert + self.frame.to_world(displacement)
