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
