"""Link .cal definitions and compile them to Python functions over numpy arrays.

Each definition becomes one generated Python function (source text, compiled once per link):
a variable ``u`` becomes ``def V3(env)`` whose value is cached in the evaluation environment (as
calcomp caches a variable once per ray), a function ``f(x, y)`` becomes ``def F7(env, x, y)``.
Arrays flow through unchanged, so one call evaluates a whole batch of rays.

Linking resolves every name when the definition is compiled, not when a ray is evaluated: an
undefined variable or function is a SceneError naming the file and line of the reference.

Constant folding follows calexpr.c (the renderer parses with E_RCONST): numbers combined with
numbers are computed once, ``e/N`` becomes ``e*(1/N)``, ``e*0``, ``0*e``, ``0/e`` and ``0^e`` are
0, ``e^0`` and ``1^e`` are 1, ``e^1`` is e, and references to ':' constants and calls of ':'
functions with constant arguments are evaluated at compile time. An error while folding is fatal
as in calcomp: "bad constant expression", "divide by zero constant", or "ray parameter used in
constant expression".

Conditionals: calcomp evaluates function arguments lazily, which is what lets a recursive
function such as rayinit.cal's turbulence() stop. Here both branches of if()/select() are
computed for all elements (cheap, and errors are already harmless), except where a branch can
reach the function being defined again or can call arg(): that branch is computed only on the
elements that chose it (``lazy_choice``), so recursion ends where calcomp's does, and a missing
real argument is an error only where a chosen branch asks for it, as in calcomp.
"""

from __future__ import annotations

import math

import numpy as np

from pyrad.cal import library
from pyrad.cal.parser import Bin, Call, Chan, Definition, Neg, Num, Var, iter_nodes
from pyrad.errors import SceneError, format_location

# Ray variables: $1..$27 in Radiance's func.c order, and the ones materials set by name.
RAY_CHANNELS = ("Dx", "Dy", "Dz", "Nx", "Ny", "Nz", "Px", "Py", "Pz", "T", "Rdot", "S",
                "Tx", "Ty", "Tz", "Ix", "Iy", "Iz", "Jx", "Jy", "Jz", "Kx", "Ky", "Kz",
                "Ts", "Lu", "Lv")
MATERIAL_VARIABLES = ("NxP", "NyP", "NzP", "RdotP", "CrP", "CgP", "CbP", "DxA", "DyA", "DzA")
RAY_VARIABLES = frozenset(RAY_CHANNELS + MATERIAL_VARIABLES)


# The file name of every generated code object: fixed, so no input text reaches compile().
GENERATED_FILENAME = "<pyrad cal>"


class RayInConstant(Exception):
    """A ':' constant expression asked for a ray variable."""


# Evaluation environments -------------------------------------------------------------------------


def take(value, index):
    """The elements ``index`` of a batch value; scalars stay scalars."""
    return value if np.ndim(value) == 0 else value[index]


class EvalEnv:
    """What one evaluation sees: ray variables (flattened to 1-D, or scalars), the primitive's
    real arguments, and the cache of variable values for this batch."""

    def __init__(self, values: dict, args: tuple, source: str | None = None):
        self.values = values
        self.args = args
        self.source = source
        self.cache = {}

    def ray(self, name: str):
        try:
            return self.values[name]
        except KeyError:
            raise SceneError(f"ray variable {name} is not available in this evaluation",
                             self.source) from None

    def real_args(self) -> tuple:
        return self.args

    def subset(self, index) -> "EvalEnv":
        return SubsetEnv(self, index)


class _SubsetCache(dict):
    """A variable cache for a subset of a batch: values already computed for the whole batch
    are reused (indexed), others are computed on the subset only."""

    def __init__(self, parent_cache, index):
        super().__init__()
        self.parent_cache = parent_cache
        self.index = index

    def get(self, key, default=None):
        if key in self:
            return self[key]
        value = self.parent_cache.get(key)
        if value is None:
            return default
        value = take(value, self.index)
        self[key] = value
        return value


class SubsetEnv(EvalEnv):
    def __init__(self, parent: EvalEnv, index):
        self.parent = parent
        self.index = index
        self.source = parent.source
        self.values = {}
        self.cache = _SubsetCache(parent.cache, index)

    def ray(self, name: str):
        value = self.values.get(name)
        if value is None:
            value = self.values[name] = take(self.parent.ray(name), self.index)
        return value

    def real_args(self) -> tuple:
        return tuple(take(a, self.index) for a in self.parent.real_args())


class ConstEnv(EvalEnv):
    """The environment of compile-time constant folding: no ray, no primitive."""

    def __init__(self):
        super().__init__({}, ())

    def ray(self, name):
        raise RayInConstant(name)

    def real_args(self):
        raise SceneError("bad call to arg(n) - illegal constant in .cal file?")


def lazy_choice(env, choice, branches, local_values):
    """Evaluate branch ``choice[i]`` for element i only (choice -1 gives 0). ``branches`` are
    numbers or functions ``f(env, *local_values)``."""

    def run(branch, sub_env, values):
        return branch if isinstance(branch, float) else branch(sub_env, *values)

    if np.ndim(choice) == 0:
        k = int(choice)
        return 0.0 if k < 0 else run(branches[k], env, local_values)
    if choice.size == 0 or choice.min() == choice.max():
        present = choice.ravel()[:1]   # one branch for all: no sort, no subsets
    else:
        present = np.unique(choice)
    if len(present) == 1:
        k = int(present[0])
        return 0.0 if k < 0 else run(branches[k], env, local_values)
    result = np.zeros(choice.shape)
    for k in present:
        if k < 0:
            continue
        index = np.flatnonzero(choice == k)
        values = tuple(take(v, index) for v in local_values)
        result[index] = run(branches[int(k)], env.subset(index), values)
    return result


def if_choice(condition):
    return np.where(np.greater(condition, 0.0), 0, 1)


def select_choice(first, count):
    index = library.select_index(first)
    return np.where(index > count, -1, index).astype(np.int64)


# Linking and code generation ---------------------------------------------------------------------


class Linker:
    """Compiles definitions on demand into one namespace of generated functions.

    ``lookup(name)`` returns the user/rayinit Definition of that name or None.
    """

    def __init__(self, lookup):
        self.lookup = lookup
        self.namespace = {
            "np": np, "_pow": library.power,
            "_fin": library.finite_or_zero, "_lazy": lazy_choice, "_if_choice": if_choice,
            "_select_choice": select_choice, "_inf": math.inf,
        }
        for name, builtin in library.BUILTINS.items():
            self.namespace[self._builtin_name(name)] = builtin.impl
        # _div(a, b, site): site indexes self.sites (a generated number, never input text)
        self.namespace["_div"] = self._divide_at
        self.sites: list[Definition] = []
        self._site_index: dict[int, int] = {}
        self._warned_sites: set[int] = set()
        self.names = {}          # id(definition) -> generated function name
        self.origins = {}        # generated function name -> its Definition (for debugging)
        self.done = set()        # ids whose code has been executed
        self.in_progress = set()
        self._deps = {}

    @staticmethod
    def _builtin_name(name):
        return "B_" + name

    # -- public -------------------------------------------------------------------------------

    def function_for(self, definition: Definition):
        """The generated callable for a definition (compiling it and its dependencies)."""
        name = self.ensure(definition)
        return self.namespace[name]

    def ensure(self, definition: Definition) -> str:
        key = id(definition)
        if key in self.names:
            return self.names[key]
        prefix = "F" if definition.is_function else "V"
        pyname = f"{prefix}{len(self.names)}"
        self.names[key] = pyname
        self.in_progress.add(key)
        try:
            body = self.fold(definition.body, definition)
            source = self._generate(definition, body, pyname)
            # The source and its code object's file name hold nothing from the input (names
            # and files could carry newlines and so code); ``origins`` maps back to them.
            code = compile(source, GENERATED_FILENAME, "exec")
            exec(code, self.namespace)
            self.origins[pyname] = definition
        except BaseException:
            del self.names[key]
            raise
        finally:
            self.in_progress.discard(key)
        self.done.add(key)
        return pyname

    # -- run-time warnings ----------------------------------------------------------------------

    def _site(self, definition: Definition) -> int:
        key = id(definition)
        if key not in self._site_index:
            self._site_index[key] = len(self.sites)
            self.sites.append(definition)
        return self._site_index[key]

    def _divide_at(self, a, b, site: int):
        """library.divide, warning once per definition where a ray divides by zero (calcomp
        warns "Division by zero" at each one; the result is 0 in both)."""
        result = library.divide(a, b)
        if site not in self._warned_sites and np.any(np.equal(b, 0.0)):
            self._warned_sites.add(site)
            definition = self.sites[site]
            from pyrad.diagnostics import warn
            warn(f"{format_location(definition.file, definition.line)}{definition.name}: "
                 f"division by zero (the value is 0, as in Radiance)")
        return result

    # -- constant folding (calexpr.c's E_RCONST rules) ----------------------------------------

    def fold(self, node, scope: Definition):
        if isinstance(node, Bin):
            return self._fold_binary(node, self.fold(node.left, scope),
                                     self.fold(node.right, scope), scope)
        if isinstance(node, Neg):
            operand = self.fold(node.operand, scope)
            if isinstance(operand, Num):
                return Num(-operand.value)
            if isinstance(operand, Neg):
                return operand.operand
            return Neg(operand)
        if isinstance(node, Var):
            return self._fold_variable(node, scope)
        if isinstance(node, Call):
            args = tuple(self.fold(a, scope) for a in node.args)
            call = Call(node.name, args, node.line)
            return self._fold_call(call, scope)
        return node

    def _fold_binary(self, node, left, right, scope):
        op = node.op
        line = _first_line(node) or scope.line
        if isinstance(left, Num) and isinstance(right, Num):
            return Num(self._constant(lambda: _apply(op, left.value, right.value), scope, line))
        if op == "/" and isinstance(right, Num):
            if right.value == 0:
                raise SceneError("divide by zero constant", scope.file, line)
            return Bin("*", left, Num(1.0 / right.value))
        if op in "*/":
            if op == "*" and isinstance(right, Num) and right.value == 0:
                return right
            if isinstance(left, Num) and left.value == 0:
                return left
        if op == "^":
            if isinstance(left, Num) and left.value == 0:
                return left
            if (isinstance(right, Num) and right.value == 0) or \
                    (isinstance(left, Num) and left.value == 1):
                return Num(1.0)
            if isinstance(right, Num) and right.value == 1:
                return left
        return Bin(op, left, right)

    def _fold_variable(self, node: Var, scope):
        if scope.params and node.name in scope.params:
            return node
        definition = self.lookup(node.name)
        if definition is None or not definition.constant or definition.is_function:
            return node
        if id(definition) in self.in_progress:
            return node            # a constant defined through itself: left to run time
        value = self._constant(lambda: self._evaluate_constant(definition, ()), scope,
                               node.line)
        return node if value is None else Num(value)

    def _fold_call(self, call: Call, scope):
        if not all(isinstance(a, Num) for a in call.args):
            return call
        if scope.params and call.name in scope.params:
            return call
        definition = self.lookup(call.name)
        if definition is not None:
            if not (definition.constant and definition.is_function) or \
                    id(definition) in self.in_progress:
                return call
            if len(call.args) < len(definition.params):
                return call        # reported when the call is compiled
            args = tuple(a.value for a in call.args[:len(definition.params)])
            value = self._constant(lambda: self._evaluate_constant(definition, args), scope,
                                   call.line)
            return call if value is None else Num(value)
        builtin = library.BUILTINS.get(call.name)
        if builtin is None or not builtin.constant or len(call.args) < builtin.min_args:
            return call
        args = [np.float64(a.value) for a in call.args]
        if builtin.max_args is not None:
            args = args[:builtin.max_args]
        return Num(self._constant(lambda: builtin.impl(ConstEnv(), *args), scope, call.line))

    def _evaluate_constant(self, definition: Definition, args):
        try:
            function = self.function_for(definition)
        except RecursionError:
            return None
        try:
            return function(ConstEnv(), *args)
        except NameError:
            return None            # depends on a definition still being compiled: run time

    def _constant(self, compute, scope, line):
        try:
            with np.errstate(all="ignore"), library.strict_errors():
                value = compute()
        except library.ConstantError as err:      # e.g. "bad constant expression: division by zero"
            raise SceneError(f"bad constant expression: {err}", scope.file, line) from None
        except RayInConstant as err:
            raise SceneError(f"ray parameter {err.args[0]} used in constant expression",
                             scope.file, line) from None
        return None if value is None else float(value)

    # -- code generation -----------------------------------------------------------------------

    def _generate(self, definition: Definition, body, pyname: str) -> str:
        """Python source for one definition. Everything in it is made here: generated names
        (F3, a0, B_sin), numbers printed by repr(float) and the fixed ray-variable names;
        never a name, a file name or any other text from the input."""
        if definition.is_function:
            params = ", ".join(_local(i) for i in range(len(definition.params)))
            expr = self._expr(body, definition)
            return f"def {pyname}(env, {params}):\n    return {expr}\n"
        expr = self._expr(body, definition)
        key = repr(pyname)
        return (f"def {pyname}(env):\n"
                         f"    r = env.cache.get({key})\n"
                         f"    if r is None:\n"
                         f"        r = env.cache[{key}] = {expr}\n"
                         f"    return r\n")

    def _expr(self, node, scope: Definition) -> str:
        if isinstance(node, Num):
            return _number(node.value)
        if isinstance(node, Bin):
            left, right = self._expr(node.left, scope), self._expr(node.right, scope)
            if node.op == "/":
                return f"_div({left}, {right}, {self._site(scope)})"
            if node.op == "^":
                return f"_pow({left}, {right})"
            return f"({left} {node.op} {right})"
        if isinstance(node, Neg):
            return f"(-{self._expr(node.operand, scope)})"
        if isinstance(node, Chan):
            if not 1 <= node.number <= len(RAY_CHANNELS):
                raise SceneError(f"illegal channel number ${node.number}", scope.file, node.line)
            return f"env.ray({RAY_CHANNELS[node.number - 1]!r})"
        if isinstance(node, Var):
            return self._variable(node, scope)
        if isinstance(node, Call):
            return self._call(node, scope)
        raise TypeError(node)

    def _param_index(self, name, scope):
        if scope.params and name in scope.params:
            return scope.params.index(name)
        return None

    def _variable(self, node: Var, scope) -> str:
        index = self._param_index(node.name, scope)
        if index is not None:
            return _local(index)
        definition = self.lookup(node.name)
        if definition is not None:
            if definition.is_function:
                raise SceneError(f"function {node.name} used as a variable (defined at "
                                 f"{definition.file}:{definition.line})", scope.file, node.line)
            return f"{self.ensure(definition)}(env)"
        if node.name in RAY_VARIABLES:
            return f"env.ray({node.name!r})"
        if node.name in library.BUILTINS:
            raise SceneError(f"library function {node.name} used as a variable", scope.file,
                             node.line)
        raise SceneError(f"undefined variable {node.name}", scope.file, node.line)

    def _call(self, node: Call, scope) -> str:
        index = self._param_index(node.name, scope)
        if index is not None:           # calling a function passed as an argument
            args = ", ".join(self._expr(a, scope) for a in node.args)
            return f"{_local(index)}(env, {args})"
        definition = self.lookup(node.name)
        if definition is not None and definition.is_function:
            return self._user_call(node, definition, scope)
        builtin = library.BUILTINS.get(node.name)
        if builtin is None:
            if definition is not None:
                raise SceneError(f"{node.name} is a variable, not a function (defined at "
                                 f"{definition.file}:{definition.line})", scope.file, node.line)
            raise SceneError(f"undefined function {node.name}", scope.file, node.line)
        return self._builtin_call(node, builtin, scope)

    def _user_call(self, node: Call, definition: Definition, scope) -> str:
        pieces = []
        for i, param in enumerate(definition.params):
            uses = definition.uses.get(param, set())
            if i >= len(node.args):
                if uses:
                    raise SceneError(f"{node.name}: too few arguments ({len(node.args)} given, "
                                     f"{len(definition.params)} expected)", scope.file,
                                     node.line)
                pieces.append("None")
            elif "function" in uses:
                pieces.append(self._function_reference(node.args[i], node, i, scope))
            elif not uses:
                pieces.append("None")   # never evaluated, as calcomp never evaluates it
            else:
                pieces.append(self._expr(node.args[i], scope))
        target = self.ensure(definition)
        return f"{target}(env, {', '.join(pieces)})"

    def _function_reference(self, arg, call: Call, position: int, scope) -> str:
        """An argument passed where the callee calls it: it must name a function."""
        if isinstance(arg, Var):
            index = self._param_index(arg.name, scope)
            if index is not None:
                return _local(index)
            definition = self.lookup(arg.name)
            if definition is not None and definition.is_function:
                return self.ensure(definition)
            if definition is None and arg.name in library.BUILTINS:
                return self._builtin_name(arg.name)
        raise SceneError(f"{call.name}: argument {position + 1} must be a function name",
                         scope.file, call.line)

    def _builtin_call(self, node: Call, builtin, scope) -> str:
        count = len(node.args)
        if count < builtin.min_args:
            raise SceneError(f"{node.name}: too few arguments ({count} given, "
                             f"{builtin.min_args} needed)", scope.file, node.line)
        args = node.args
        if builtin.max_args is not None and count > builtin.max_args:
            args = args[:builtin.max_args]     # calcomp never looks at the extra ones
        if node.name in ("if", "select") and self._needs_lazy(args[1:], scope):
            return self._lazy_call(node.name, args, scope)
        pieces = ", ".join(self._expr(a, scope) for a in args)
        return f"{self._builtin_name(node.name)}(env, {pieces})"

    def _lazy_call(self, name, args, scope) -> str:
        value_params = [i for i, p in enumerate(scope.params or ())
                        if "value" in scope.uses.get(p, set())]
        lambda_params = ", ".join(["env"] + [_local(i) for i in value_params])
        locals_tuple = "(" + "".join(_local(i) + ", " for i in value_params) + ")"
        branches = [f"(lambda {lambda_params}: {self._expr(a, scope)})" for a in args[1:]]
        first = self._expr(args[0], scope)
        if name == "if":
            choice = f"_if_choice({first})"
        else:
            choice = f"_select_choice({first}, {len(branches)})"
            branches.insert(0, _number(float(len(branches))))
        return f"_fin(_lazy(env, {choice}, ({', '.join(branches)},), {locals_tuple}))"

    # -- recursion analysis --------------------------------------------------------------------

    def _needs_lazy(self, branches, scope: Definition) -> bool:
        """Whether a branch must be computed only where it is chosen: when it can lead back
        to the definition being compiled (recursion), or can ask for a real argument (arg(n)
        may name an argument the primitive lacks, an error only where that branch is taken:
        Radiance's skybright.cal reads the sun direction A5..A7 in branches an overcast sky
        with three arguments never takes)."""
        for branch in branches:
            if self._calls_arg(branch, scope):
                return True
            for target in self._referenced(branch, scope):
                if target is scope or self._reaches(target, scope):
                    return True
        return False

    def _calls_arg(self, node, scope: Definition) -> bool:
        """Whether evaluating ``node`` in ``scope`` can call the library's arg()."""
        if self._direct_arg_call(node, scope):
            return True
        seen = set()
        stack = list(self._referenced(node, scope))
        while stack:
            current = stack.pop()
            if id(current) in seen:
                continue
            seen.add(id(current))
            if self._arg_in_body(current):
                return True
            stack.extend(self._dependencies(current))
        return False

    def _arg_in_body(self, definition: Definition) -> bool:
        key = ("arg", id(definition))
        if key not in self._deps:
            self._deps[key] = self._direct_arg_call(definition.body, definition)
        return self._deps[key]

    def _direct_arg_call(self, node, scope) -> bool:
        stack = [node]
        while stack:
            n = stack.pop()
            if isinstance(n, Call):
                if (n.name == "arg" and self._param_index("arg", scope) is None
                        and self.lookup("arg") is None):
                    return True
                stack.extend(n.args)
            elif isinstance(n, Bin):
                stack.extend([n.left, n.right])
            elif isinstance(n, Neg):
                stack.append(n.operand)
        return False

    def _referenced(self, node, scope):
        found = []
        for n in iter_nodes(node):
            if isinstance(n, (Var, Call)) and self._param_index(n.name, scope) is None:
                definition = self.lookup(n.name)
                if definition is not None:
                    found.append(definition)
        return found

    def _dependencies(self, definition):
        key = id(definition)
        if key not in self._deps:
            self._deps[key] = self._referenced(definition.body, definition)
        return self._deps[key]

    def _reaches(self, start: Definition, goal: Definition) -> bool:
        seen = set()
        stack = [start]
        while stack:
            current = stack.pop()
            if id(current) in seen:
                continue
            seen.add(id(current))
            for dep in self._dependencies(current):
                if dep is goal:
                    return True
                stack.append(dep)
        return False


def _apply(op, a, b):
    a, b = np.float64(a), np.float64(b)
    if op == "+":
        return a + b
    if op == "-":
        return a - b
    if op == "*":
        return a * b
    if op == "/":
        return library.divide(a, b)
    return library.power(a, b)


def _first_line(node):
    """A line number for an operator node: the first name or call in it."""
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, (Var, Call, Chan)):
            return n.line
        if isinstance(n, Bin):
            stack.extend([n.right, n.left])
        elif isinstance(n, Neg):
            stack.append(n.operand)
    return None


def _local(index: int) -> str:
    return f"a{index}"


def _number(value: float) -> str:
    if math.isfinite(value):
        text = repr(float(value))
        return f"({text})" if value < 0 else text
    if math.isnan(value):
        return "np.nan"
    return "_inf" if value > 0 else "(-_inf)"
