"""CalContext: a set of .cal definitions (pyrad's rayinit.cal plus what is loaded) evaluated
over numpy arrays.

    ctx = CalContext()
    ctx.load_file("angmap.cal")
    u = ctx.value("u", {"Dx": dx, "Dy": dy, "Dz": dz})
    x = ctx.call("x", [t])
    uv = ctx.compile("u");  uv(env)   # reuse in a render loop

Later definitions of a name replace earlier ones, as in calcomp. Inputs broadcast against each
other; results are float64 arrays of the broadcast shape.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from pyrad.cal import library
from pyrad.cal.compiler import GENERATED_FILENAME, RAY_VARIABLES, EvalEnv, Linker
from pyrad.cal.parser import PARSE_CLASSES, Definition, parse_text, valid_definitions
from pyrad.disk_cache import cached
from pyrad.errors import SceneError
from pyrad.searchpath import find_file

RAYINIT = "rayinit.cal"
PARSER_SOURCES = ("cal/cal.lark", "cal/parser.py")     # what a parsed file depends on


class RayEnv:
    """Ray variables for one batch (``Dx``, ``Nx``, ``Px``, ``T``, ...: arrays or scalars that
    broadcast together) and the real arguments of the primitive whose function is evaluated
    (``args``, each a number or a per-ray array)."""

    def __init__(self, variables: Mapping | None = None, args: Sequence = (), **more):
        self.variables = dict(variables or {})
        self.variables.update(more)
        self.args = tuple(args)
        self._flat = None           # (shape, _FlatVariables, flat args): made on first use

    def flattened(self):
        """The variables' and arguments' broadcast shape, the variables flattened on first
        reading and the arguments flattened, computed once: a pattern evaluates several
        expressions (colorpict: u, v and three channel functions) in one environment."""
        if self._flat is None:
            shape, flat_vars, flat_args, _ = _flatten_inputs(self.variables, self.args)
            self._flat = (shape, flat_vars, flat_args)
        return self._flat


@lru_cache(maxsize=64)
def _parse_cached(text: str, filename: str) -> tuple[Definition, ...]:
    return tuple(parse_text(text, filename))


@lru_cache(maxsize=64)
def _parse_file_cached(text: str, filename: str) -> tuple[Definition, ...]:
    """A function file's definitions, parsed once per text and parser (kept on disk:
    pyrad.disk_cache); other texts given inline are parsed again by every process."""
    key = [s.encode("utf-8", "surrogatepass") for s in (filename, text)]
    return cached("cal", PARSER_SOURCES, key, lambda: _parse_cached(text, filename),
                  valid_definitions, PARSE_CLASSES)


def _flatten_inputs(variables: Mapping, args: Sequence, extra: Sequence = ()):
    """Find the inputs' broadcast shape; the arguments become float64 arrays flattened to
    1-D of that size (the compiled code indexes flat batches), and so does each ray variable
    when the code first reads it (a function reads a few of the thirty)."""
    arg_arrays = [np.asarray(a, dtype=np.float64) for a in args]
    extra_arrays = [np.asarray(a, dtype=np.float64) for a in extra]
    try:
        shape = np.broadcast_shapes(*(np.shape(v) for v in variables.values()),
                                    *(a.shape for a in [*arg_arrays, *extra_arrays]))
    except ValueError as err:
        raise SceneError(f"ray variables and arguments do not broadcast together: {err}") \
            from None
    return (shape, _FlatVariables(variables, shape),
            tuple(_flat(a, shape) for a in arg_arrays), [_flat(a, shape) for a in extra_arrays])


def _with_call_args(env: RayEnv, call_args: Sequence):
    """_flatten_inputs for a RayEnv: its own inputs as flattened once (RayEnv.flattened),
    the function's arguments flattened to their shape (they must match it, or broadcast to
    it, as one array of rays does)."""
    shape, flat_vars, flat_args = env.flattened()
    call_arrays = [np.asarray(a, dtype=np.float64) for a in call_args]
    if all(a.shape == shape or a.ndim == 0 for a in call_arrays):
        # the usual case (colorpict's channels, one value per ray): nothing to broadcast;
        # checking it first saves broadcast_shapes, a third of a small batch's evaluation
        return shape, flat_vars, flat_args, [_flat(a, shape) for a in call_arrays]
    try:
        full = np.broadcast_shapes(shape, *(a.shape for a in call_arrays))
    except ValueError as err:
        raise SceneError(f"ray variables and arguments do not broadcast together: {err}") \
            from None
    if full != shape:               # arguments larger than the rays: flatten everything anew
        return _flatten_inputs(env.variables, env.args, call_args)
    return shape, flat_vars, flat_args, [_flat(a, shape) for a in call_arrays]


def _flat(a: np.ndarray, shape):
    if a.ndim == 0:
        return a[()]
    if a.ndim == 1 and a.shape == shape:
        return a                # already a flat batch (the compiled code never writes inputs)
    return np.broadcast_to(a, shape).reshape(-1)


class _FlatVariables(Mapping):
    """Ray variables as float64, flattened to the batch's 1-D size on first reading."""

    def __init__(self, variables: Mapping, shape):
        self._variables, self._shape, self._flat = variables, shape, {}

    def __getitem__(self, name: str):
        value = self._flat.get(name)
        if value is None:
            value = self._flat[name] = _flat(np.asarray(self._variables[name], np.float64),
                                             self._shape)
        return value

    def __iter__(self):
        return iter(self._variables)

    def __len__(self) -> int:
        return len(self._variables)


def _split_env(env) -> tuple[dict, tuple]:
    if env is None:
        return {}, ()
    if isinstance(env, RayEnv):
        return env.variables, env.args
    if isinstance(env, Mapping):
        variables = {k: v for k, v in env.items() if k != "args"}
        return variables, tuple(env.get("args", ()))
    raise TypeError(f"env must be a RayEnv or a mapping, not {type(env).__name__}")


def _shape_result(value, shape) -> np.ndarray:
    value = np.asarray(value, dtype=np.float64)
    size = int(np.prod(shape, dtype=np.int64))
    if value.ndim == 0:
        return np.full(shape, float(value))
    # a copy: the value may be an input array or a cached intermediate
    if value.shape == (size,):
        return value.reshape(shape).copy()
    return np.array(np.broadcast_to(value, (size,)).reshape(shape))


class CalContext:
    """Definitions from .cal files and text, compiled to numpy functions on demand."""

    def __init__(self, rayinit: bool = True):
        self._definitions: dict[str, Definition] = {}
        self._linker: Linker | None = None
        self._files_loaded: list[str] = []
        if rayinit:
            self.load_file(RAYINIT)

    # -- loading -------------------------------------------------------------------------------

    def load_file(self, name, relative_to=None) -> None:
        """Load a .cal file found through pyrad's search path (like Radiance's RAYPATH)."""
        path = find_file(name, relative_to)
        if path is None or not Path(path).is_file():
            raise SceneError(f"cannot find function file \"{name}\"")
        try:
            text = Path(path).read_text(encoding="utf-8", errors="replace")
        except OSError as err:
            raise SceneError(f"cannot read function file \"{name}\": {err.strerror}") from None
        self._add(_parse_file_cached(text, str(path) if name != RAYINIT else RAYINIT))
        self._files_loaded.append(str(path))

    def load_text(self, text: str, filename: str = "<string>", *,
                  warn_redefinitions: bool = True, keep: bool = False) -> None:
        """Load definitions given as text (e.g. a generator's -e expressions). ``keep``: the
        text comes back in every render of a scene (a pattern's expressions): its parse is
        kept on disk, as a function file's is."""
        parse = _parse_file_cached if keep else _parse_cached
        self._add(parse(text, filename), warn_redefinitions)

    def _add(self, definitions, warn_redefinitions: bool = True) -> None:
        for definition in definitions:
            if warn_redefinitions:
                _warn_redefinition(self._definitions.get(definition.name), definition)
            self._definitions[definition.name] = definition
        self._linker = None        # recompile on next use: any name may have changed meaning

    # -- queries -------------------------------------------------------------------------------

    def defines(self, name: str) -> bool:
        """True when ``name`` is defined by a loaded definition or is a library function."""
        return name in self._definitions or name in library.BUILTINS

    def is_function(self, name: str) -> bool:
        definition = self._definitions.get(name)
        if definition is not None:
            return definition.is_function
        return name in library.BUILTINS

    def arity(self, name: str) -> int:
        """The number of parameters of function ``name`` (Radiance's fundefined()): a
        library function's least number, 0 for a name not defined."""
        definition = self._definitions.get(name)
        if definition is not None:
            return len(definition.params)
        builtin = library.BUILTINS.get(name)
        return builtin.min_args if builtin is not None else 0

    @property
    def files(self) -> list[str]:
        return list(self._files_loaded)

    # -- evaluation ----------------------------------------------------------------------------

    def _get_linker(self) -> Linker:
        if self._linker is None:
            self._linker = Linker(self._definitions.get)
        return self._linker

    def _definition(self, name: str, want_function: bool) -> Definition:
        definition = self._definitions.get(name)
        if definition is None:
            kind = "function" if want_function else "variable"
            raise SceneError(f"undefined {kind} {name}")
        if definition.is_function != want_function:
            kind = "a function" if definition.is_function else "a variable"
            raise SceneError(f"{name} is {kind} (defined at {definition.file}:"
                             f"{definition.line})")
        return definition

    def compile(self, name: str) -> Callable:
        """A reusable evaluator ``f(env) -> ndarray`` for the variable ``name``. All names it
        uses are resolved now; unknown ones raise SceneError (file:line of the reference)."""
        if name in RAY_VARIABLES and name not in self._definitions:
            return lambda env=None: self._evaluate(lambda e: e.ray(name), env)
        definition = self._definition(name, want_function=False)
        function = self._get_linker().function_for(definition)

        def evaluate(env=None) -> np.ndarray:
            return self._evaluate(function, env, definition)

        return evaluate

    def value(self, name: str, env=None) -> np.ndarray:
        """The value of variable ``name`` for the ray variables in ``env``."""
        return self.compile(name)(env)

    def compile_function(self, name: str) -> Callable:
        """A reusable evaluator ``f(args, env=None) -> ndarray`` for the function ``name``."""
        definition = self._definitions.get(name)
        if definition is None and name in library.BUILTINS:
            builtin = library.BUILTINS[name]
            impl = builtin.impl

            def call_builtin(args, env=None):
                if len(args) < builtin.min_args:
                    raise SceneError(f"{name}: too few arguments")
                return self._evaluate(lambda e, *a: impl(e, *a), env, None, args)

            return call_builtin
        definition = self._definition(name, want_function=True)
        function = self._get_linker().function_for(definition)
        needed = [p for p in definition.params if definition.uses.get(p)]

        def call(args, env=None) -> np.ndarray:
            if len(args) < len(definition.params) and \
                    any(definition.params.index(p) >= len(args) for p in needed):
                raise SceneError(f"{name}: {len(definition.params)} arguments expected, "
                                 f"{len(args)} given", definition.file, definition.line)
            padded = list(args[:len(definition.params)])
            padded += [0.0] * (len(definition.params) - len(padded))
            return self._evaluate(function, env, definition, padded)

        return call

    def call(self, name: str, args: Sequence, env=None) -> np.ndarray:
        """The function ``name`` applied to ``args`` (arrays or numbers, broadcast)."""
        return self.compile_function(name)(list(args), env)

    def _recursing_definition(self, err: RecursionError) -> Definition | None:
        """The definition whose generated function fills the traceback of ``err``."""
        if self._linker is None:
            return None
        counts: dict[str, int] = {}
        frame = err.__traceback__
        while frame is not None:
            code = frame.tb_frame.f_code
            if code.co_filename == GENERATED_FILENAME:
                counts[code.co_name] = counts.get(code.co_name, 0) + 1
            frame = frame.tb_next
        if not counts:
            return None
        return self._linker.origins.get(max(counts, key=counts.get))

    def _evaluate(self, function, env, definition=None, call_args=()) -> np.ndarray:
        if isinstance(env, RayEnv):
            shape, flat_vars, flat_args, flat_call = _with_call_args(env, call_args)
        else:
            variables, real_args = _split_env(env)
            shape, flat_vars, flat_args, flat_call = _flatten_inputs(variables, real_args,
                                                                     call_args)
        source = None if definition is None else definition.file
        eval_env = EvalEnv(flat_vars, flat_args, source)
        try:
            with np.errstate(all="ignore"):
                result = function(eval_env, *flat_call)
        except RecursionError as err:
            culprit = self._recursing_definition(err) or definition
            if culprit is None:
                raise SceneError("recursion too deep") from None
            kind = "function" if culprit.is_function else "variable"
            raise SceneError(f"recursion too deep in {kind} {culprit.name}", culprit.file,
                             culprit.line) from None
        return _shape_result(result, shape)


def _warn_redefinition(old: Definition | None, new: Definition) -> None:
    """calcomp's E_REDEFW warnings (Radiance's renderers have it on): a name given another
    definition, or a function definition hiding a library function."""
    from pyrad.diagnostics import warn
    where = f"{new.file}:{new.line}: " if new.file else ""
    if old is not None:
        if (old.params, old.constant) != (new.params, new.constant) or \
                _shape(old.body) != _shape(new.body):
            what = "redefined constant expression" if old.constant else "redefined"
            warn(f"{where}{new.name}: {what}")
    elif new.is_function and new.name in library.BUILTINS:
        warn(f"{where}{new.name}: definition hides library function")


def _shape(node):
    """An expression tree without its line numbers (calcomp's epcmp compares structure)."""
    if isinstance(node, (tuple, list)):
        return tuple(_shape(n) for n in node)
    fields = getattr(node, "__dataclass_fields__", None)
    if fields is None:
        return node
    return (type(node).__name__,) + tuple(_shape(getattr(node, f)) for f in fields
                                          if f != "line")
