"""The packages have no import cycles and twin's packages form layers (every import, module level
or deferred, is an edge)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("twin", "controllers")


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _graph() -> dict[str, set[str]]:
    files = [p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")]
    modules = {_module_name(p): p for p in files}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges = set()
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + [base]).strip(".")
                targets = [base] + [f"{base}.{a.name}" for a in node.names]
            for t in targets:
                if t in modules and t != name:
                    edges.add(t)
        graph[name] = edges
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph[n]):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state and (found := visit(m)):
                return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state and (found := visit(n)):
            return found
    return None


def test_the_import_graph_of_twin_and_controllers_has_no_cycle():
    graph = _graph()
    assert "twin.config.capabilities" in graph["twin.config.scenario"] and "twin.sim.compiled" in graph
    cycle = _cycle(graph)
    assert cycle is None, " -> ".join(cycle)


def _package_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """The graph of twin's subpackages (twin.sim, twin.io, ...) and controllers, from the module graph."""
    def package(module: str) -> str:
        parts = module.split(".")
        return ".".join(parts[:2]) if parts[0] == "twin" else parts[0]
    packages: dict[str, set[str]] = {}
    for module, targets in graph.items():
        edges = packages.setdefault(package(module), set())
        edges.update(package(t) for t in targets if package(t) != package(module))
    return packages


def test_the_package_graph_of_twin_has_no_cycle():
    packages = _package_graph(_graph())
    assert {"twin.core", "twin.config", "twin.plant", "twin.sim", "twin.pipeline"} <= set(packages)
    cycle = _cycle(packages)
    assert cycle is None, " -> ".join(cycle)


def test_the_import_linter_contracts_of_pyproject_are_kept():
    """pyproject.toml's [tool.importlinter]: twin's packages form layers, controllers stay pure numpy."""
    code = ("import sys; from importlinter.cli import lint_imports; "
            "sys.exit(lint_imports(config_filename='pyproject.toml', no_logo=True, cache_dir=None))")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "KEPT" in done.stdout and "BROKEN" not in done.stdout


def test_controllers_import_no_mujoco_and_no_twin():
    for path in (ROOT / "controllers").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            assert not any(n.split(".")[0] in ("mujoco", "twin") for n in names), path.name
