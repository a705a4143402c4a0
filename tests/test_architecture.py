"""The package's layers stay layers: no import circle, and no module imports a layer above its own.

Imports are read from the source (top-level and function-local alike), so a lazy import that
reaches upward counts too.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"

# Lowest first. A module may import its own layer and those below it, never one above.
LAYERS: list[tuple[str, ...]] = [
    ("olaf.errors", "olaf.files", "olaf.config", "olaf.signals", "olaf.registry", "olaf.seeds", "olaf.stats"),
    ("olaf.data",),
    ("olaf.envs",),
    ("olaf.policies", "olaf.users", "olaf.critic"),
    ("olaf.collect", "olaf.train", "olaf.evaluate", "olaf.interact", "olaf.relabel", "olaf.pretrain",
     "olaf.retrain", "olaf.serve"),
    ("olaf.experiments",),
    ("olaf.cli", "olaf.demo"),
]


def _modules() -> dict[str, Path]:
    mods = {}
    for path in (SRC / "olaf").rglob("*.py"):
        name = ".".join(path.relative_to(SRC).with_suffix("").parts)
        mods[name.removesuffix(".__init__")] = path
    return mods


def _graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports (a submodule importing its own package is left out)."""
    mods = _modules()

    def resolve(name: str) -> str | None:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name or None

    graph: dict[str, set[str]] = {m: set() for m in mods}
    for module, path in mods.items():
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text())):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = package.split(".")
                    base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
                targets = [base] + [f"{base}.{alias.name}" for alias in node.names]
            for target in targets:
                found = resolve(target)
                if found and found not in (module, "olaf") and not module.startswith(found + "."):
                    graph[module].add(found)
    return graph


def _layer(module: str) -> int:
    for i, layer in enumerate(LAYERS):
        if any(module == top or module.startswith(top + ".") for top in layer):
            return i
    raise AssertionError(f"{module} belongs to no layer: add it to LAYERS in {__file__}")


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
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
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_checker_sees_circles_and_layers() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _layer("olaf.data.hdf5") < _layer("olaf.envs.can") < _layer("olaf.critic.scene") < _layer("olaf.relabel")
    graph = _graph()
    assert "olaf.data.hdf5" in graph["olaf.data.interactions"]  # it reads imports at all
    assert "olaf.relabel" in graph["olaf.experiments.config"]


def test_no_import_circle_in_the_package() -> None:
    assert _cycles(_graph()) == []


def test_no_module_imports_a_layer_above_its_own() -> None:
    upward = [f"{module} -> {dep}" for module, deps in _graph().items() for dep in deps
              if _layer(dep) > _layer(module)]
    assert upward == []


def _package_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """Subpackage -> the other subpackages its modules import (olaf.users.keyboard -> olaf.critic counts
    as olaf.users -> olaf.critic); a top-level module stands for itself."""
    def package(module: str) -> str:
        return ".".join(module.split(".")[:2])

    out: dict[str, set[str]] = {}
    for module, deps in graph.items():
        out.setdefault(package(module), set()).update(package(d) for d in deps if package(d) != package(module))
    return out


def test_the_package_checker_sees_a_loop_between_subpackages() -> None:
    graph = {"olaf.users.keyboard": {"olaf.critic.readback"}, "olaf.critic.separation": {"olaf.users.phrases"},
             "olaf.users.phrases": set(), "olaf.critic.readback": set()}
    assert _cycles(graph) == []  # no loop between files ...
    assert _cycles(_package_graph(graph)) == [["olaf.critic", "olaf.users"]]  # ... but one between packages


def test_no_import_loop_between_subpackages() -> None:
    assert _cycles(_package_graph(_graph())) == []
