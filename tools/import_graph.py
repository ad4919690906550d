"""Print which package of ``sumoshield/`` imports which (module-level and in functions).

Reads the source with :mod:`ast` (imports inside functions count too), folds
modules into their first-level package (``games``, ``shield``, ``sim``,
``abstraction``, ``runtime``, ...), prints every arrow with the number of import
statements behind it, and checks the layering: the game core (``games``,
``shield``) reaches nothing on the SUMO side, and there is no cycle between
packages. Exit status 1 if a check fails.

    uv run python tools/import_graph.py
"""

from __future__ import annotations

import ast
import sys
from collections import Counter
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "sumoshield"
CORE = {"games", "shield"}
SUMO_SIDE = {
    "sim", "abstraction", "runtime", "record", "sweep", "gridworld", "envs", "commands", "cli"
}  # fmt: skip


def package_of(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "sumoshield":
        return None
    return parts[1] if len(parts) > 1 else "sumoshield"


def _runtime_nodes(tree: ast.AST) -> list[ast.AST]:
    """Every node but those under ``if TYPE_CHECKING:`` (imports for annotations only)."""
    found: list[ast.AST] = []
    todo: list[ast.AST] = [tree]
    while todo:
        node = todo.pop()
        found.append(node)
        if isinstance(node, ast.If) and ast.unparse(node.test) in (
            "TYPE_CHECKING",
            "typing.TYPE_CHECKING",
        ):
            todo.extend(node.orelse)
            continue
        todo.extend(ast.iter_child_nodes(node))
    return found


def module_imports() -> dict[str, set[str]]:
    """Every sumoshield module and the sumoshield modules it imports."""
    paths = sorted(PACKAGE.rglob("*.py"))
    names = {
        ".".join(p.relative_to(PACKAGE.parent).with_suffix("").parts).removesuffix(".__init__"): p
        for p in paths
    }
    out: dict[str, set[str]] = {}
    for src, path in names.items():
        found = out.setdefault(src, set())
        for node in _runtime_nodes(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                found.update(a.name for a in node.names if a.name.startswith("sumoshield."))
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                if not node.module.startswith("sumoshield"):
                    continue
                # ``from pkg import module`` imports the module, not the package's namespace.
                subs = [f"{node.module}.{a.name}" for a in node.names]
                found.update(m for m in subs if m in names)
                if not all(m in names for m in subs):
                    found.add(node.module)
    return out


def edges(modules: dict[str, set[str]]) -> Counter[tuple[str, str]]:
    out: Counter[tuple[str, str]] = Counter()
    for src_mod, targets in modules.items():
        src = package_of(src_mod)
        for t in targets:
            dst = package_of(t)
            if dst is not None and dst not in (src, "sumoshield", "errors"):
                out[(str(src), dst)] += 1
    return out


def cycles(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    """Pairs of packages that reach each other."""

    def reach(a: str) -> set[str]:
        seen, todo = set(), [a]
        while todo:
            for b in graph.get(todo.pop(), ()):
                if b not in seen:
                    seen.add(b)
                    todo.append(b)
        return seen

    r = {a: reach(a) for a in graph}
    pairs = {(min(a, b), max(a, b)) for a in graph for b in r[a] if a != b and a in r.get(b, set())}
    return sorted(pairs)


def main() -> int:
    modules = module_imports()
    e = edges(modules)
    graph: dict[str, set[str]] = {}
    for (a, b), n in sorted(e.items()):
        graph.setdefault(a, set()).add(b)
        print(f"{a:12s} -> {b:12s} ({n} imports)")
    bad = [(a, b) for (a, b) in e if a in CORE and b in SUMO_SIDE]
    loops = cycles(graph)
    print(f"game core -> SUMO side: {bad or 'none'}")
    print(f"package cycles: {loops or 'none'}")
    module_loops = cycles({m: {t for t in ts if t in modules} for m, ts in modules.items()})
    print(f"module cycles: {module_loops or 'none'}")
    return 1 if bad or loops or module_loops else 0


if __name__ == "__main__":
    sys.exit(main())
