"""The package's shape: the spec imports no processing code, short functions and modules, no
import cycles, no private names reached across modules."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "drake_masonry"
MAX_FUNCTION_LINES = 80
MAX_MODULE_LINES = 600


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _resolve(module: str, node: ast.ImportFrom) -> str:
    """The absolute module an ``ImportFrom`` names (relative imports resolved)."""
    if node.level == 0:
        return node.module or ""
    package = module.split(".")
    if MODULES[module].name != "__init__.py":
        package = package[:-1]
    package = package[: len(package) - node.level + 1]
    return ".".join(package + ([node.module] if node.module else []))


def _imports(module: str) -> set[str]:
    """Package modules imported anywhere in ``module`` (top level or inside functions)."""
    tree = ast.parse(MODULES[module].read_text())
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(module, node)
            found.add(target)
            found |= {f"{target}.{a.name}" for a in node.names}
    return {m for m in found if m in MODULES and m != module}


def test_loading_a_cell_or_wall_imports_no_processing_code():
    code = (
        "import sys\n"
        "from drake_masonry import PLANNING_DIR\n"
        "from drake_masonry.spec.cell import Workcell\n"
        "from drake_masonry.spec.wall import WallDesign\n"
        "from drake_masonry.spec.tolerance import load_config\n"
        "Workcell.load(PLANNING_DIR / 'cells' / 'ur10e_cell.yaml')\n"
        "WallDesign.load(PLANNING_DIR / 'walls' / 'nonstandard_28.yaml')\n"
        "load_config(None)\n"
        "bad = [m for m in ('trimesh', 'PIL', 'scipy.ndimage', 'matplotlib', 'pydrake.geometry',\n"
        "                   'drake_masonry.scene.diagram', 'drake_masonry.sensing.projector')\n"
        "       if m in sys.modules]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == ""


def test_no_function_or_module_too_long():
    long_functions, long_modules = [], []
    for name, path in MODULES.items():
        text = path.read_text()
        n_lines = len(text.splitlines())
        if n_lines > MAX_MODULE_LINES:
            long_modules.append(f"{name}: {n_lines}")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1
                if length > MAX_FUNCTION_LINES:
                    long_functions.append(f"{name}.{node.name}: {length}")
    assert long_modules == []
    assert long_functions == []


def test_no_import_cycles():
    graph = {m: _imports(m) for m in MODULES}
    # A package's __init__ is imported by its children: ignore edges into parents.
    graph = {m: {d for d in deps if not m.startswith(d + ".")} for m, deps in graph.items()}
    state: dict[str, int] = {}
    cycles = []

    def visit(m, stack):
        state[m] = 1
        stack.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == 1:
                cycles.append(" -> ".join(stack[stack.index(d):] + [d]))
            elif d not in state:
                visit(d, stack)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])
    assert cycles == []


def test_no_private_names_across_modules():
    offences = []
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text())
        aliases: set[str] = set()
        for node in ast.walk(tree):
            if (isinstance(node, ast.ImportFrom)
                    and _resolve(name, node).startswith("drake_masonry")):
                offences += [f"{name}: from {node.module} import {a.name}"
                             for a in node.names if a.name.startswith("_")
                             and a.name != "__version__"]
                aliases |= {a.asname or a.name for a in node.names}
            elif isinstance(node, ast.Import):
                aliases |= {a.asname or a.name for a in node.names
                            if a.name.startswith("drake_masonry")}
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and node.attr.startswith("_")
                    and not node.attr.startswith("__") and isinstance(node.value, ast.Name)
                    and node.value.id in aliases):
                offences.append(f"{name}: {node.value.id}.{node.attr}")
    assert offences == []


@pytest.mark.parametrize("name", sorted(MODULES))
def test_every_module_opens_with_a_docstring(name):
    assert ast.get_docstring(ast.parse(MODULES[name].read_text())), name
