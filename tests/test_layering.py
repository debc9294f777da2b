"""Service layering (issue 15): ``app/`` never imports ``worker/``; the worker reaches the
app's queue port, and routes live in ``APIRouter`` modules."""

from __future__ import annotations

import ast
import subprocess
import sys

from tests.conftest import ROOT


def _imports(path, tree=None) -> set[str]:
    """The absolute imports of the file at ``path`` (of ``tree``, its parse, if given)."""
    if tree is None:
        tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def test_no_module_of_app_imports_worker_even_inside_functions():
    offenders = {
        str(p.relative_to(ROOT)): sorted(n for n in _imports(p) if n.split(".")[0] == "worker")
        for p in (ROOT / "app").rglob("*.py")
    }
    assert {k: v for k, v in offenders.items() if v} == {}


CODE = """
import importlib, pkgutil, sys
import app
for m in pkgutil.walk_packages(app.__path__, "app."):
    if not m.name.startswith("app.migrations"):
        importlib.import_module(m.name)
print(",".join(sorted(n for n in sys.modules if n.split(".")[0] == "worker")))
"""


def test_importing_every_app_module_loads_no_worker_module():
    r = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == ""


def test_the_celery_queue_implements_the_port():
    from app.config import Settings
    from app.queue import JobQueue, load_queue

    queue = load_queue(Settings())
    assert isinstance(queue, JobQueue)
    assert type(queue).__module__ == "worker.queue"


def test_routes_come_from_router_modules():
    from app.api import create_app
    from app.routes import batches, health, jobs, metrics, results, schedules, web

    paths = set(create_app(sweep=False).openapi()["paths"])
    modules = (jobs, health, results, metrics, batches, schedules)
    from_modules = {r.path for m in modules for r in m.router.routes}
    assert all(not r.include_in_schema for r in web.router.routes)  # the page, not API
    assert paths == from_modules


def _module_graph(package: str) -> dict[str, set[str]]:
    """Module -> the modules of ``package`` it imports (function-level imports included;
    package ``__init__`` re-exports left out, as they only gather names)."""
    files = {
        ".".join(p.relative_to(ROOT).with_suffix("").parts): p
        for p in (ROOT / package).rglob("*.py")
        if p.name != "__init__.py"
    }
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))  # once per file
        deps = _imports(path, tree)
        for node in ast.walk(tree):  # `from solver.x import y` where y is a module
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                deps |= {f"{node.module}.{a.name}" for a in node.names}
        graph[name] = {d for d in deps if d in files and d != name}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    found, done = [], set()

    def visit(node: str, path: list[str]) -> None:
        for nxt in sorted(graph[node]):
            if nxt in path:
                found.append(path[path.index(nxt) :] + [nxt])
            elif nxt not in done:
                visit(nxt, path + [nxt])
        done.add(node)

    for start in sorted(graph):
        if start not in done:
            visit(start, [start])
    return found


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c", "a"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_between_solver_modules_even_inside_functions():
    """Issue 15: e.g. ``slab_ground/model.py`` imported ``series.py`` inside a property
    while ``series.py`` imported ``model.py``."""
    assert _cycles(_module_graph("solver")) == []
