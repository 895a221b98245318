"""The package's structure, read from the source with ast: no import cycle between pyrad's
modules (imports inside functions and importlib.import_module with a constant name count;
imports under ``if TYPE_CHECKING:`` do not, they never run), the layers import downward only,
and no module imports another module's private names."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "pyrad"

# A layer may import only the layers after it in this list (and itself); a module belongs to
# the layer naming its longest prefix. The API is the commands' facade for Python (render()
# is rpict's rendering; rview previews through it). The generators make primitives (the
# scene's core) and the scene reader runs them for `!` lines.
LAYERS = [("pyrad.cli", "pyrad.commands", "pyrad.api"), ("pyrad.render.parallel",),
          ("pyrad.materials", "pyrad.patterns"), ("pyrad.render",), ("pyrad.probes",),
          ("pyrad.scene",),
          ("pyrad.generators",), ("pyrad.scene.primitive", "pyrad.scene.reading",
                                  "pyrad.scene.types"), ("pyrad.cal",), ("pyrad.image",)]


def module_names() -> dict[str, Path]:
    names = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names[".".join(parts)] = path
    return names


MODULES = module_names()


def _known(name: str) -> str | None:
    """The pyrad module an import of ``name`` loads (a name inside a module: the module)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _runtime_nodes(tree: ast.AST):
    """Every node except those under ``if TYPE_CHECKING:``."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            stack.extend(node.orelse)
            continue
        yield node
        stack.extend(ast.iter_child_nodes(node))


def imports_of(module: str) -> list[tuple[str, ast.AST]]:
    """(imported pyrad module, the import node) for every import in the module."""
    path = MODULES[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []
    for node in _runtime_nodes(ast.parse(path.read_text())):
        targets = []
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in MODULES else base
                       for alias in node.names]
        elif (isinstance(node, ast.Call) and ast.unparse(node.func).endswith("import_module")
              and node.args and isinstance(node.args[0], ast.Constant)):
            targets = [node.args[0].value]
        for target in targets:
            known = _known(target)
            if known and known != module:
                found.append((known, node))
    return found


def import_graph() -> dict[str, set[str]]:
    return {module: {target for target, _ in imports_of(module)} for module in MODULES}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iteratively)."""
    index, low, on_stack, stack, found, counter = {}, {}, set(), [], [], [0]
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
            elif child not in index:
                index[child] = low[child] = counter[0]
                counter[0] += 1
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(graph[child]))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])
    return found


def test_no_import_cycle():
    assert cycles(import_graph()) == []


def test_the_cycle_finder_finds_cycles():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def _layer(module: str) -> int | None:
    matches = [(len(name), position) for position, layer in enumerate(LAYERS) for name in layer
               if module == name or module.startswith(name + ".")]
    return max(matches)[1] if matches else None


def test_layers_import_downward_only():
    upward = []
    for module in MODULES:
        mine = _layer(module)
        for target, node in imports_of(module):
            theirs = _layer(target)
            if mine is not None and theirs is not None and theirs < mine:
                upward.append(f"{module} imports {target} (line {node.lineno})")
    assert upward == []


def test_no_private_names_imported_across_modules():
    private = []
    for module in MODULES:
        for target, node in imports_of(module):
            if isinstance(node, ast.ImportFrom):
                names = [a.name for a in node.names if a.name.startswith("_")
                         and not a.name.startswith("__")]
                if names and target != module:
                    private.append(f"{module} imports {names} from {target}")
    assert private == []
