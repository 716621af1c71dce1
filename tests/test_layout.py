"""The layout, checked from the imports themselves (docs/architecture.md).

- ``core/`` is the model and one run of it: it imports nothing of ``app/`` (statically, and
  importing every core module in a fresh interpreter loads no ``app`` module), uses no
  process pools, progress bars, file stores, web or UI libraries.
- No module imports another in a circle, counting late (function-level) imports too: a late
  import must not be a way around a cycle (imports under ``if TYPE_CHECKING`` do not count).
- No module of ``core/`` or ``app/`` is longer than MAX_LINES.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("core", "app")
MAX_LINES = 460
# The one module of core/ that names app/: the deprecated forwarder of the old runner (0.3.0
# removes it). It imports app.lab only when an old name is asked for (module __getattr__).
DEPRECATED_FORWARDERS = {"core.experiments"}
# What the model may not use (orchestration, storage, UI and web layers).
FORBIDDEN_LIBRARIES = ("tqdm", "fastapi", "starlette", "sqlmodel", "sqlalchemy", "viser", "matplotlib", "dask",
                       "distributed", "uvicorn", "pydantic")
FORBIDDEN_IN_CORE = ("app", "concurrent", "multiprocessing", "sqlite3", "threading") + FORBIDDEN_LIBRARIES


def _modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in sorted((REPO / package).rglob("*.py")):
            rel = path.relative_to(REPO).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or \
        (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(module: str, top_level_only: bool) -> set[str]:
    """Names imported by ``module``: for ``from X import Y`` the module X.Y if it exists, else X."""
    path = MODULES[module]
    tree = ast.parse(path.read_text(), str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()

    def visit(nodes, nested: bool) -> None:
        for node in nodes:
            if isinstance(node, ast.If) and _is_type_checking(node):
                continue
            if isinstance(node, ast.Import):
                found.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parent = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(parent + ([base] if base else []))
                for alias in node.names:
                    candidate = f"{base}.{alias.name}"
                    found.add(candidate if candidate in MODULES else base)
            if top_level_only and isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                continue
            visit(ast.iter_child_nodes(node), nested)

    visit(tree.body, False)
    return found


def _root(name: str) -> str:
    return name.split(".")[0]


def test_core_imports_nothing_of_app_nor_orchestration_libraries():
    offenders = []
    for module in MODULES:
        if _root(module) != "core" or module in DEPRECATED_FORWARDERS:
            continue
        for name in _imports(module, top_level_only=False):
            if _root(name) in FORBIDDEN_IN_CORE:
                offenders.append(f"{module} imports {name}")
    assert not offenders, offenders


def test_the_deprecated_forwarder_only_forwards():
    text = MODULES["core.experiments"].read_text()
    assert "def __getattr__" in text and "DeprecationWarning" in text
    assert "class " not in text  # no code of its own: names come from core.run, core.stats, app.lab


def test_importing_the_model_loads_nothing_of_app():
    core_modules = sorted(m for m in MODULES if _root(m) == "core" and m not in DEPRECATED_FORWARDERS)
    code = ("import sys\n" + "".join(f"import {m}\n" for m in core_modules) +
            "from core.config import Scenario\nfrom core.simulation import Simulation\n"
            "Simulation(Scenario(grid=(1, 1), duration_s=2)).run()\n"
            "bad = sorted(m for m in sys.modules if m == 'app' or m.startswith('app.') or m.split('.')[0] in "
            f"{FORBIDDEN_LIBRARIES!r})\nprint(bad)\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_no_module_imports_another_in_a_circle():
    graph = {m: {n for n in _imports(m, top_level_only=False) if n in MODULES and n != m} for m in MODULES}
    cycles = []
    state: dict[str, int] = {}
    stack: list[str] = []

    def walk(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                cycles.append(stack[stack.index(n):] + [n])
            elif n not in state:
                walk(n)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            walk(m)
    assert not cycles, [" → ".join(c) for c in cycles]


@pytest.mark.parametrize("module", sorted(MODULES))
def test_modules_stay_small(module):
    lines = len(MODULES[module].read_text().splitlines())
    assert lines <= MAX_LINES, f"{MODULES[module].relative_to(REPO)} has {lines} lines (split it by concern)"
