"""Parse .cal text into definitions whose bodies are small expression trees.

The grammar is cal.lark. Nested { } comments are removed here first (a regular lexer cannot
match nested braces); each comment is replaced by spaces with its newlines kept, so the line
numbers lark reports are the lines of the original file. Every syntax error becomes a SceneError
naming the file, the line and what was expected there.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

from pyrad.errors import SceneError

if TYPE_CHECKING:
    import lark

_GRAMMAR_FILE = Path(__file__).with_name("cal.lark")

# Expression nodes ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Num:
    value: float


@dataclass(frozen=True)
class Var:
    name: str
    line: int


@dataclass(frozen=True)
class Chan:
    """$N: an input channel (in a renderer's .cal file these are the ray variables)."""
    number: int
    line: int


@dataclass(frozen=True)
class Call:
    name: str
    args: tuple
    line: int


@dataclass(frozen=True)
class Bin:
    op: str            # one of + - * / ^
    left: object
    right: object


@dataclass(frozen=True)
class Neg:
    operand: object


def iter_nodes(node):
    """Every node of an expression tree, the node itself first (depth first)."""
    stack = [node]
    while stack:
        current = stack.pop()
        yield current
        if isinstance(current, Call):
            stack.extend(reversed(current.args))
        elif isinstance(current, Bin):
            stack.extend((current.right, current.left))
        elif isinstance(current, Neg):
            stack.append(current.operand)


@dataclass
class Definition:
    """One statement: ``name = body;``, ``name : body;`` or ``name(p1, p2) = body;``.

    ``params`` is None for a variable, a tuple of names for a function. ``constant`` marks the
    ':' form (calcomp folds references to it at compile time). A channel assignment ``$N = e``
    (rcalc's output) is kept with name ``$N``.
    """
    name: str
    params: tuple | None
    body: object
    constant: bool
    file: str
    line: int
    uses: dict = field(default_factory=dict)   # parameter name -> {"value", "function"}

    @property
    def is_function(self) -> bool:
        return self.params is not None


OPERATORS = frozenset("+-*/^")
# the classes a parse is made of, as pyrad.disk_cache's unpickler may build them
PARSE_CLASSES = frozenset([(__name__, cls) for cls in
                           ("Num", "Var", "Chan", "Call", "Bin", "Neg", "Definition")]
                          + [("builtins", "set")])


def valid_definitions(value) -> bool:
    """Whether a parse read back from pyrad's disk cache has exactly parse_text's shapes: its
    operators and numbers reach the compiler's generated source, so an entry someone else
    wrote must hold nothing else (names are only looked up, never written into it)."""
    if not isinstance(value, tuple):
        return False
    for d in value:
        if not (type(d) is Definition and type(d.name) is str and type(d.file) is str
                and type(d.line) is int and type(d.constant) is bool
                and type(d.uses) is dict and _valid_params(d.params)
                and all(_valid_node(node) for node in iter_nodes(d.body))):
            return False
    return True


def _valid_params(params) -> bool:
    return params is None or (type(params) is tuple and all(type(p) is str for p in params))


def _valid_node(node) -> bool:
    kind = type(node)
    if kind is Num:
        return type(node.value) is float
    if kind is Var:
        return type(node.name) is str and type(node.line) is int
    if kind is Chan:
        return type(node.number) is int and type(node.line) is int
    if kind is Call:
        return type(node.name) is str and type(node.args) is tuple and type(node.line) is int
    if kind is Bin:
        return type(node.op) is str and node.op in OPERATORS
    return kind is Neg


# Comments --------------------------------------------------------------------------------------


def strip_comments(text: str, filename: str) -> str:
    """Blank out nested { } comments, keeping newlines. An unterminated comment is an error at
    the line where it opens (calcomp reports "'}' expected")."""
    out = []
    depth = 0
    open_lines = []
    line = 1
    for ch in text:
        if ch == "{":
            depth += 1
            open_lines.append(line)
            out.append(" ")
        elif ch == "}" and depth:
            depth -= 1
            open_lines.pop()
            out.append(" ")
        elif depth:
            out.append("\n" if ch == "\n" else " ")
        else:
            out.append(ch)
        if ch == "\n":
            line += 1
    if depth:
        raise SceneError(f"unterminated comment: '}}' expected (comment opened on line "
                         f"{open_lines[-1]})", filename, open_lines[-1])
    return "".join(out)


# Tree building ---------------------------------------------------------------------------------


@lru_cache(maxsize=1)
def _lark_parser() -> lark.Lark:
    # lark is imported the first time a .cal text is parsed (not by every command that
    # imports the .cal machinery: oconv and the picture commands start faster without it)
    import lark

    return lark.Lark(_GRAMMAR_FILE.read_text(), parser="lalr", propagate_positions=True,
                     maybe_placeholders=False)


@lru_cache(maxsize=1)
def _ast_builder() -> type:
    """The lark Transformer class building expression trees (made when lark is first used)."""
    import lark

    return type("_ToAst", (_AstMethods, lark.Transformer), {})


class _AstMethods:
    """The methods of the Transformer that turns lark's parse tree into expression nodes."""

    def __init__(self, filename: str):
        super().__init__()
        self.filename = filename

    def number(self, items):
        return Num(float(items[0]))

    def channel(self, items):
        return Chan(int(items[0][1:]), items[0].line)

    def var(self, items):
        return Var(str(items[0]), items[0].line)

    def call(self, items):
        return Call(str(items[0]), tuple(items[1:]), items[0].line)

    def _bin(op):
        def build(self, items):
            return Bin(op, items[0], items[1])
        return build

    add, sub, mul, div, pow = _bin("+"), _bin("-"), _bin("*"), _bin("/"), _bin("^")

    def neg(self, items):
        return Neg(items[0])

    def params(self, items):
        names = tuple(str(t) for t in items)
        for token in items:
            if "`" in token:
                raise SceneError(f"illegal parameter name '{token}'", self.filename, token.line)
        if len(set(names)) != len(names):
            raise SceneError("repeated parameter name", self.filename, items[0].line)
        return names

    def _definition(params_given, constant):
        def build(self, items):
            name = items[0]
            params = items[1] if params_given else None
            return Definition(str(name), params, items[-1], constant, self.filename, name.line)
        return build

    vardef = _definition(False, False)
    constdef = _definition(False, True)
    fundef = _definition(True, False)
    constfundef = _definition(True, True)

    def chandef(self, items):
        return Definition(str(items[0]), None, items[1], False, self.filename, items[0].line)

    def start(self, items):
        return list(items)


_TOKEN_WORDS = {
    "NAME": "a name", "NUMBER": "a number", "CHANNEL": "a $channel", "_SEMI": "';'",
    "EQUAL": "'='", "COLON": "':'", "LPAR": "'('", "RPAR": "')'", "COMMA": "','",
    "PLUS": "'+'", "MINUS": "'-'", "STAR": "'*'", "SLASH": "'/'", "CIRCUMFLEX": "'^'",
    "$END": "end of input",
}


def _describe_expected(expected) -> str:
    words = sorted({_TOKEN_WORDS.get(name, name) for name in expected})
    if not words:
        return "something else"
    if len(words) == 1:
        return words[0]
    return ", ".join(words[:-1]) + " or " + words[-1]


def _syntax_error(err, text: str, filename: str) -> SceneError:
    import lark

    line = getattr(err, "line", None)
    if isinstance(err, lark.exceptions.UnexpectedToken):
        token = err.token
        found = "end of input" if token.type == "$END" else repr(str(token))
        return SceneError(f"syntax error at {found}: expected "
                          f"{_describe_expected(err.expected)}", filename,
                          None if line in (None, -1) else line)
    if isinstance(err, lark.exceptions.UnexpectedCharacters):
        char = text[err.pos_in_stream] if err.pos_in_stream < len(text) else "?"
        return SceneError(f"syntax error: unexpected character {char!r}; expected "
                          f"{_describe_expected(err.allowed)}", filename, line)
    return SceneError("syntax error: unexpected end of input", filename, line)


def parse_text(text: str, filename: str = "<string>") -> list[Definition]:
    """Parse a whole .cal text into its definitions, in order."""
    import lark

    clean = strip_comments(text, filename)
    try:
        tree = _lark_parser().parse(clean)
    except lark.exceptions.UnexpectedEOF as err:
        last_line = clean.count("\n") + 1
        raise SceneError(f"syntax error: unexpected end of input, expected "
                         f"{_describe_expected(err.expected)}", filename, last_line) from None
    except lark.exceptions.UnexpectedInput as err:
        raise _syntax_error(err, clean, filename) from None
    try:
        definitions = _ast_builder()(filename).transform(tree)
    except lark.exceptions.VisitError as err:
        if isinstance(err.orig_exc, SceneError):
            raise err.orig_exc from None
        raise
    for definition in definitions:
        definition.uses = parameter_uses(definition)
    return definitions


def parameter_uses(definition: Definition) -> dict:
    """How a function's body uses each parameter: as a value ("value") and/or called as a
    function ("function"), as calcomp allows passing function names as arguments."""
    if not definition.params:
        return {}
    uses = {p: set() for p in definition.params}
    for node in iter_nodes(definition.body):
        if isinstance(node, Var) and node.name in uses:
            uses[node.name].add("value")
        elif isinstance(node, Call) and node.name in uses:
            uses[node.name].add("function")
    return uses


def format_expr(node) -> str:
    """Print an expression tree back as .cal text (fully parenthesised)."""
    if isinstance(node, Num):
        return repr(node.value) if node.value >= 0 else f"({node.value!r})"
    if isinstance(node, Var):
        return node.name
    if isinstance(node, Chan):
        return f"${node.number}"
    if isinstance(node, Call):
        return f"{node.name}({', '.join(format_expr(a) for a in node.args)})"
    if isinstance(node, Bin):
        return f"({format_expr(node.left)} {node.op} {format_expr(node.right)})"
    if isinstance(node, Neg):
        return f"-({format_expr(node.operand)})"
    raise TypeError(node)
