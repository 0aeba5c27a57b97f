"""No import circle inside the package, except the one the start-up hook needs.

The graph is read from the source with ``ast``: every ``import`` and ``from ... import`` anywhere in a module (at the
top, inside functions, under ``TYPE_CHECKING``), relative imports resolved, ``from pkg import name`` counted as an
import of ``pkg.name`` when that is a module. Imports by string (``importlib.import_module``, the command discovery of
``akkf_plugin.commands``) are not edges.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parents[1]

# registry.register_ultralytics imports integrations.ultralytics_trackers to put the classes into Ultralytics'
# TRACKER_MAP; ultralytics_trackers imports registry.register_ultralytics at its end, because importing Ultralytics'
# tracker package from it can fire the start-up hook (_akkf_plugin_startup.py) before its classes exist.
STARTUP_HOOK_CYCLE = frozenset({"akkf_plugin.registry", "akkf_plugin.integrations.ultralytics_trackers"})


def module_files(root: Path, package: str) -> dict[str, tuple[Path, bool]]:
    """``{dotted module name: (file, is_package)}`` of every ``.py`` file of ``root/package``."""
    out = {}
    for f in sorted((root / package).rglob("*.py")):
        parts = list(f.relative_to(root).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        out[".".join(parts[:-1] if is_package else parts)] = (f, is_package)
    return out


def import_graph(root: Path, package: str) -> dict[str, set[str]]:
    """``{module: modules of the same package it imports}`` (itself left out)."""
    modules = module_files(root, package)
    graph = {}
    for name, (path, is_package) in modules.items():
        here = name.split(".") if is_package else name.split(".")[:-1]  # the package relative imports start from
        targets = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = here[:len(here) - node.level + 1]
                    module = ".".join(base + ([node.module] if node.module else []))
                else:
                    module = node.module or ""
                targets.add(module)
                targets.update(f"{module}.{alias.name}" for alias in node.names)
        graph[name] = {t for t in targets if t in modules and t != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components with more than one module (each holds at least one import circle)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found = []

    def visit(v: str) -> None:  # Tarjan's algorithm
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(frozenset(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_only_import_circle_in_the_package_is_the_start_up_hooks():
    graph = import_graph(PACKAGE_ROOT, "akkf_plugin")
    assert len(graph) > 40 and graph["akkf_plugin.commands.track"]  # the source was found and read
    assert cycles(graph) == [STARTUP_HOOK_CYCLE], "import circles inside akkf_plugin besides the start-up hook's"


def test_the_shared_pieces_are_imported_one_way():
    graph = import_graph(PACKAGE_ROOT, "akkf_plugin")
    assert "akkf_plugin.commands._data" in graph["akkf_plugin.commands.track"]
    assert "akkf_plugin.commands.track" not in graph["akkf_plugin.commands._data"]
    assert "akkf_plugin.eval.video" in graph["akkf_plugin.eval.evaluate"]
    assert "akkf_plugin.eval.evaluate" not in graph["akkf_plugin.eval.video"]
    assert "akkf_plugin.eval.backends" in graph["akkf_plugin.eval.video"]  # run_jobs lives there now


def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    return tmp_path


def test_relative_lazy_and_from_package_imports_are_edges(tmp_path):
    root = _package(tmp_path, {
        "pkg/__init__.py": "",
        "pkg/a.py": "def f():\n    from .sub import b\n",  # lazy, and a module named by from-import
        "pkg/sub/__init__.py": "from .. import a\n",  # relative to a package's __init__
        "pkg/sub/b.py": "import pkg.c\nfrom ..c import X\nimport os\n",  # absolute; outside modules are no edges
        "pkg/c.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg.a import f\n",
    })
    graph = import_graph(root, "pkg")
    assert graph == {"pkg": set(), "pkg.a": {"pkg.sub", "pkg.sub.b"}, "pkg.sub": {"pkg", "pkg.a"},
                     "pkg.sub.b": {"pkg.c"}, "pkg.c": {"pkg.a"}}
    assert cycles(graph) == [frozenset({"pkg.a", "pkg.sub", "pkg.sub.b", "pkg.c"})]


def test_a_module_importing_only_itself_or_a_chain_is_no_circle(tmp_path):
    root = _package(tmp_path, {"pkg/__init__.py": "", "pkg/a.py": "from . import a\nfrom .b import x\n",
                               "pkg/b.py": "from .c import y\n", "pkg/c.py": ""})
    graph = import_graph(root, "pkg")
    assert graph["pkg.a"] == {"pkg", "pkg.b"} and cycles(graph) == []
