"""Counts of the code's structural rules, read from the source with :mod:`ast`.

Run ``python3 tests/architecture_rules.py`` to print every count and its offenders;
``tests/test_architecture_rules.py`` requires each to be within its limit.

The rules (docs/architecture.md, "Rules the layout keeps"):

- **import circles**: strongly connected groups of more than one project module in the graph of
  every project import, at module level or inside a function;
- **private cross-module imports**: ``from pkg.mod import _name`` of another module, or
  ``mod._name`` read from a project module imported by name;
- **project imports inside functions**, outside the CLI's command dispatch (the ``cli`` modules,
  where a late import keeps ``finray sense`` starting fast) and but for the modules that wrap an optional
  heavy dependency (``LATE_MODULES``);
- **long functions**: functions with more than ``MAX_FUNCTION_LINES`` lines (blank lines and the
  docstring not counted, comments counted);
- **large validation modules**: modules under ``validation/`` longer than ``MAX_VALIDATION_LINES``.
"""
from __future__ import annotations

import ast
import io
import sys
import tokenize
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("geometry", "corot", "reference_fem", "validation")
MAX_FUNCTION_LINES = 100
MAX_VALIDATION_LINES = 400
#: Project modules that exist to wrap an optional heavy dependency, imported late on purpose: corot's
#: numba kernels (``finray sense`` starts without numba).
LATE_MODULES = {"corot.fast"}


@dataclass(frozen=True)
class Module:
    """One project module: its dotted name, its file and its parsed tree."""

    name: str
    path: Path
    tree: ast.Module
    source: str

    @property
    def is_package(self) -> bool:
        return self.path.name == "__init__.py"

    @property
    def is_cli(self) -> bool:
        parts = self.name.split(".")
        return any(p == "cli" or p.startswith("cli_") for p in parts)


def project_modules(root: Path = ROOT) -> dict[str, Module]:
    """Every module of the four packages, by dotted name."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            rel = path.relative_to(root).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            source = path.read_text(encoding="utf-8")
            out[".".join(parts)] = Module(".".join(parts), path, ast.parse(source), source)
    return out


def _resolve(module: Module, node: ast.ImportFrom) -> str:
    """The absolute dotted name an ``ImportFrom`` names (relative imports resolved)."""
    if node.level == 0:
        return node.module or ""
    base = module.name.split(".")
    if not module.is_package:
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(module: Module, modules: dict[str, Module]):
    """Yield ``(node, target module, imported names, inside a function)`` for each project import."""
    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            if isinstance(child, ast.Import):
                for alias in child.names:
                    if alias.name in modules:
                        yield child, alias.name, (), in_function
            elif isinstance(child, ast.ImportFrom):
                target = _resolve(module, child)
                for alias in child.names:
                    sub = f"{target}.{alias.name}"
                    if sub in modules:
                        yield child, sub, (), in_function
                    elif target in modules:
                        yield child, target, (alias.name,), in_function
            yield from visit(child, inner)
    yield from visit(module.tree, False)


def import_graph(modules: dict[str, Module]) -> dict[str, set[str]]:
    """Edges module → project module it imports (a package's ``__init__`` counts as a module)."""
    graph = {name: set() for name in modules}
    for name, module in modules.items():
        for _, target, _, _ in _imports(module, modules):
            if target != name:
                graph[name].add(target)
    return graph


def import_circles(modules: dict[str, Module]) -> list[list[str]]:
    """Strongly connected groups of more than one module (Tarjan), each sorted."""
    graph = import_graph(modules)
    index, low, stack, on_stack, groups = {}, {}, [], set(), []
    counter = [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    sys.setrecursionlimit(10000)
    for v in graph:
        if v not in index:
            strong(v)
    return sorted(groups)


def private_imports(modules: dict[str, Module]) -> list[str]:
    """``file:line name`` of each private name taken from another project module."""
    out = []
    for name, module in modules.items():
        aliases = {}
        for node, target, names, _ in _imports(module, modules):
            for imported in names:
                if imported.startswith("_") and target != name:
                    out.append(f"{module.path.relative_to(ROOT)}:{node.lineno} {target}.{imported}")
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name == target:
                        aliases[alias.asname or alias.name] = target
            elif not names:
                for alias in node.names:
                    if target.endswith("." + alias.name):
                        aliases[alias.asname or alias.name] = target
        for node in ast.walk(module.tree):
            if (isinstance(node, ast.Attribute) and node.attr.startswith("_")
                    and not node.attr.startswith("__")
                    and isinstance(node.value, ast.Name) and node.value.id in aliases
                    and aliases[node.value.id] != name):
                out.append(f"{module.path.relative_to(ROOT)}:{node.lineno} "
                           f"{aliases[node.value.id]}.{node.attr}")
    return sorted(set(out))


def function_imports(modules: dict[str, Module]) -> list[str]:
    """``file:line module`` of each project import inside a function, outside the CLI modules."""
    out = []
    for module in modules.values():
        if module.is_cli:
            continue
        for node, target, _, in_function in _imports(module, modules):
            if in_function and target not in LATE_MODULES:
                out.append(f"{module.path.relative_to(ROOT)}:{node.lineno} {target}")
    return sorted(set(out))


def _code_lines(module: Module) -> set[int]:
    """Line numbers that carry a token other than a newline (comments count: they are read too)."""
    lines = set()
    skip = {tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT, tokenize.ENDMARKER}
    for tok in tokenize.generate_tokens(io.StringIO(module.source).readline):
        if tok.type not in skip:
            lines.update(range(tok.start[0], tok.end[0] + 1))
    return lines


def long_functions(modules: dict[str, Module], limit: int = MAX_FUNCTION_LINES) -> list[str]:
    """``file:line name (n lines)`` of each function with more than ``limit`` lines of code."""
    out = []
    for module in modules.values():
        code = _code_lines(module)
        for node in ast.walk(module.tree):
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            span = set(range(node.lineno, node.end_lineno + 1)) & code
            body = node.body
            if (body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                    and isinstance(body[0].value.value, str)):
                span -= set(range(body[0].lineno, body[0].end_lineno + 1))
            if len(span) > limit:
                out.append(f"{module.path.relative_to(ROOT)}:{node.lineno} {node.name} "
                           f"({len(span)} lines)")
    return sorted(out)


def large_validation_modules(modules: dict[str, Module],
                             limit: int = MAX_VALIDATION_LINES) -> list[str]:
    """``file (n lines)`` of each module under ``validation/`` longer than ``limit`` lines."""
    out = []
    for module in modules.values():
        if module.name.split(".")[0] == "validation":
            n = len(module.source.splitlines())
            if n > limit:
                out.append(f"{module.path.relative_to(ROOT)} ({n} lines)")
    return sorted(out)


def report(modules: dict[str, Module] | None = None) -> dict[str, list]:
    """Every rule's offenders, by rule name."""
    modules = modules or project_modules()
    return {
        "import circles": import_circles(modules),
        "private cross-module imports": private_imports(modules),
        "project imports inside functions (outside the CLI)": function_imports(modules),
        f"functions over {MAX_FUNCTION_LINES} lines of code": long_functions(modules),
        f"validation modules over {MAX_VALIDATION_LINES} lines": large_validation_modules(modules),
    }


def main() -> int:
    modules = project_modules()
    sizes = sorted(((len(m.source.splitlines()), str(m.path.relative_to(ROOT)))
                    for m in modules.values() if m.name.startswith("validation")), reverse=True)
    for rule, offenders in report(modules).items():
        print(f"{rule}: {len(offenders)}")
        for item in offenders:
            print(f"    {item}")
    print(f"largest validation module: {sizes[0][1]} ({sizes[0][0]} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
