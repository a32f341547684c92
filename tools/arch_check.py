"""Architecture checks of the stst package: import cycles, private names imported, private reads, module sizes.

Run ``python tools/arch_check.py`` (``--json`` for a machine-readable report). It reads
the sources under ``src/stst`` with :mod:`ast` (nothing is imported) and counts:

* **import cycles**: strongly connected components of more than one module in the
  graph of every ``import`` statement, at module level or inside a function (a lazy
  import is a dependency too), but those under ``if TYPE_CHECKING``; ``from a import b``
  where ``a.b`` is a module is an edge to ``a.b``, otherwise to ``a``;
* **private imports**: ``from stst.x import _name`` in another module than ``stst.x``;
* **private reads**: ``obj._name`` where ``obj`` is not ``self``, ``cls``, ``super()`` or
  ``type(self)``, and ``_name`` not a documented library protocol name
  (:data:`LIBRARY_PROTOCOL_NAMES`). At most :data:`MAX_FRIEND_READS` are allowed, each on a
  line carrying a ``# friend:`` comment that says why;
* **long modules**: more than :data:`MAX_LINES` lines.

It exits 1 when any count is over its limit, so CI fails (``.ci/run``);
``tests/test_architecture.py`` checks the same properties with independent means.
"""

from __future__ import annotations

import argparse
import ast
import json
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "stst"
MAX_LINES = 800
MAX_FRIEND_READS = 5
FRIEND = "# friend:"
# Underscored names that a library's documented protocol has code use on other objects: the
# namedtuple API, and the Enum member's value (``member._value_ = value`` in ``__new__``).
LIBRARY_PROTOCOL_NAMES = {"_asdict", "_replace", "_fields", "_make", "_field_defaults", "_value_"}


def module_name(path: Path) -> str:
    """The dotted name of the module at ``path`` under ``src``."""
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def is_private(name: str) -> bool:
    """One leading underscore, not a dunder."""
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def resolve(current: str, is_package: bool, node: ast.ImportFrom) -> str:
    """The absolute module a ``from … import`` in module ``current`` names."""
    if node.level == 0:
        return node.module or ""
    base = current.split(".")
    if not is_package:
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports(tree: ast.Module):
    """Every import statement, at module level or inside a function, but those under ``if TYPE_CHECKING``."""
    skipped = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skipped.update(id(child) for sub in node.body for child in ast.walk(sub))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import | ast.ImportFrom) and id(node) not in skipped:
            yield node


def _own(value: ast.expr) -> bool:
    """Whether ``value._x`` reads the object's own attribute (self, cls, super(), type(self))."""
    if isinstance(value, ast.Name):
        return value.id in ("self", "cls")
    return isinstance(value, ast.Call) and ast.unparse(value.func) in ("super", "type")


def analyse() -> dict:
    """The import graph and the findings of every module of the package."""
    modules = {module_name(path): path for path in sorted(PACKAGE.rglob("*.py"))}
    graph: dict[str, set[str]] = defaultdict(set)
    found: dict[str, list] = {
        "private_imports": [],
        "private_reads": [],
        "friend_reads": [],
        "long_modules": [],
    }
    for name, path in modules.items():
        text = path.read_text(encoding="utf-8")
        lines = text.splitlines()
        where = path.relative_to(ROOT)
        if len(lines) > MAX_LINES:
            found["long_modules"].append(f"{where}: {len(lines)} lines")
        tree = ast.parse(text)
        is_package = path.name == "__init__.py"
        for node in imports(tree):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                source = resolve(name, is_package, node)
                submodules = [f"{source}.{alias.name}" for alias in node.names]
                targets = [m for m in submodules if m in modules] or [source]
            graph[name].update(t for t in targets if t in modules and t != name)
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                source = resolve(name, is_package, node)
                if source.startswith("stst") and source != name:
                    for alias in node.names:
                        if is_private(alias.name):
                            found["private_imports"].append(f"{where}:{node.lineno}: {source}.{alias.name}")
            elif isinstance(node, ast.Attribute) and is_private(node.attr):
                if node.attr in LIBRARY_PROTOCOL_NAMES or _own(node.value):
                    continue
                kind = "friend_reads" if FRIEND in lines[node.lineno - 1] else "private_reads"
                found[kind].append(f"{where}:{node.lineno}: {ast.unparse(node)}")
    return {"graph": graph, **found}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    components: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    sys.setrecursionlimit(10_000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return components


def report() -> dict:
    """What :func:`main` prints: each finding's list, and whether every count is within its limit."""
    found = analyse()
    result = {
        "import_cycles": cycles(found.pop("graph")),
        **found,
    }
    result["ok"] = (
        not result["import_cycles"]
        and not result["private_imports"]
        and not result["private_reads"]
        and len(result["friend_reads"]) <= MAX_FRIEND_READS
        and not result["long_modules"]
    )
    return result


def main(argv: list[str] | None = None) -> int:
    """Print the report; 0 when every count is within its limit, else 1."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print the report as one JSON object")
    args = parser.parse_args(argv)
    result = report()
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        limits = {"friend_reads": MAX_FRIEND_READS}
        for key, items in result.items():
            if key == "ok":
                continue
            print(f"{key}: {len(items)} (at most {limits.get(key, 0)})")
            for item in items:
                print(f"  {item}")
        print("architecture: ok" if result["ok"] else "architecture: over a limit")
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
