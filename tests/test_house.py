"""The package's shape, as issue 27 left it: short functions, kernels with few arguments, no
import cycle, no ``assert`` for a runtime check. Read from the source, so a change that breaks
one of these fails here with the place named."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "g2g_build"
FILES = {".".join(p.relative_to(PACKAGE.parent).with_suffix("").parts).removesuffix(".__init__"): p
         for p in sorted(PACKAGE.rglob("*.py"))}


def _functions():
    for name, path in FILES.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                yield name, node


def _is_kernel(node) -> bool:
    return any("jit" in ast.unparse(d) for d in node.decorator_list)


def _makes_kernels(node) -> bool:
    """A factory of numba kernels (``_kernels._make_sssp``): its body is the kernel it returns."""
    return any(isinstance(n, ast.FunctionDef) and _is_kernel(n) for n in ast.walk(node) if n is not node)


def test_no_function_outside_the_kernels_is_over_60_lines():
    long = [f"{m}.{f.name}: {f.end_lineno - f.lineno + 1} lines" for m, f in _functions()
            if f.end_lineno - f.lineno + 1 > 60 and not _is_kernel(f) and not _makes_kernels(f)]
    assert not long


def test_no_kernel_takes_more_than_8_arguments():
    many = [f"{m}.{f.name}: {len(f.args.args)}" for m, f in _functions() if _is_kernel(f) and len(f.args.args) > 8]
    assert not many


def test_no_assert_checks_anything_at_run_time():
    found = [f"{m}:{n.lineno}" for m, p in FILES.items() for n in ast.walk(ast.parse(p.read_text()))
             if isinstance(n, ast.Assert)]
    assert not found


def _imports(name: str, path: Path) -> set:
    """The package's modules ``name`` imports at its top level (not inside functions)."""
    out = set()
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("g2g_build"):
            out |= {f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in FILES else node.module
                    for a in node.names}
        elif isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name in FILES}
    return out - {name}


def test_no_module_imports_itself_back():
    graph = {name: _imports(name, path) for name, path in FILES.items()}
    state = {}

    def visit(name, trail):
        state[name] = "open"
        for dep in graph.get(name, ()):
            if state.get(dep) == "open":
                pytest.fail("import cycle: " + " -> ".join(trail[trail.index(dep):] + [dep]))
            if dep not in state:
                visit(dep, trail + [dep])
        state[name] = "done"
    for name in graph:
        if name not in state:
            visit(name, [name])
