"""Architecture rules: components never import a transport, the wall clock or each other."""
import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
FORBIDDEN_EVERYWHERE = {"zenoh", "mcap", "threading", "socket", "time", "random", "asyncio"}
#: Wall-clock reads (datetime itself is fine for parsing ISO times).
WALL_CLOCK_CALLS = {"now", "utcnow", "today", "perf_counter", "monotonic"}
FORBIDDEN_PACKAGES = {
    "flight": {"sim", "ground", "tools"},
    "ground": {"sim", "flight", "tools"},
    "sim": {"flight", "ground", "tools"},
    "interfaces": {"sim", "flight", "ground", "tools"},
}


def _imports(path: pathlib.Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


FILES = [p for pkg in FORBIDDEN_PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))]


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_component_modules_import_no_transport_clock_or_sibling(path):
    pkg = path.relative_to(ROOT).parts[0]
    names = _imports(path)
    bad = names & (FORBIDDEN_EVERYWHERE | FORBIDDEN_PACKAGES[pkg])
    assert not bad, f"{path.relative_to(ROOT)} imports {sorted(bad)}"
    calls = {n.func.attr for n in ast.walk(ast.parse(path.read_text()))
             if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)}
    assert not calls & WALL_CLOCK_CALLS, f"{path.relative_to(ROOT)} reads the wall clock: {calls & WALL_CLOCK_CALLS}"


def _module_name(path: pathlib.Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _project_imports(path: pathlib.Path, known: set[str]) -> set[str]:
    """Project modules imported anywhere in ``path`` (function-level imports included)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            candidates = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            candidates = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        else:
            continue
        found |= {c for c in candidates if c in known}
    return found


def test_no_import_cycle():
    """No module of the project can reach itself through imports (not even lazy ones)."""
    paths = [p for pkg in ("interfaces", "sim", "flight", "ground", "tools") for p in sorted((ROOT / pkg).rglob("*.py"))]
    known = {_module_name(p) for p in paths}
    graph = {_module_name(p): _project_imports(p, known) - {_module_name(p)} for p in paths}
    # A package's __init__ importing its own submodules is not a cycle of behaviour: drop
    # edges from a submodule to its own parent package.
    for mod, deps in graph.items():
        graph[mod] = {d for d in deps if not mod.startswith(d + ".")}
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(mod: str, stack: list[str]) -> None:
        state[mod] = 1
        stack.append(mod)
        for dep in sorted(graph.get(mod, ())):
            if state.get(dep) == 1:
                cycles.append(stack[stack.index(dep):] + [dep])
            elif dep not in state:
                visit(dep, stack)
        stack.pop()
        state[mod] = 2

    for mod in sorted(graph):
        if mod not in state:
            visit(mod, [])
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles[:5])
