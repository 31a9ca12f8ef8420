"""The import graph of vicbench: no circle, no upward arrow between the declared layers (docs/design.md sec. 8).

Every ``import vicbench...`` / ``from vicbench... import ...`` statement of every module (also those inside
functions, which are imports all the same) and every ``importlib.import_module("vicbench...")`` with a literal
name is an arrow, read with :mod:`ast` (nothing is imported). Arrows into the root package ``vicbench`` are not
counted: importing any submodule runs the root first, so they add no dependency; the root's own imports are
checked instead. A plug-in named by a string (``"vicbench.rl.policy:TrainedPolicy"``, resolved on use like a
Gymnasium entry point) is no arrow.
"""

from __future__ import annotations

import ast
import os
from collections.abc import Iterable
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors",),
    ("validation", "options", "physics_version"),
    ("io_atomic", "folder_lock", "config_loading", "envs.interface", "cleaning_task", "lazy_exports", "worker_pool"),
    ("envs.registration",),
    ("episode_record", "kernels"),
    ("robot",),
    ("control", "optimize", "metrics"),
    ("closed_loop", "learning"),
    ("envs",),
    ("teaching", "policies"),
    ("rl",),
    ("benchmark",),
    ("tuning",),
    ("cli",),
    ("__main__",),
)
"""The layers, bottom first: a module may import from its own unit and from units of lower layers only."""

SIMULATION_FREE_ENV_MODULES: dict[str, tuple[str, ...]] = {
    "vicbench.envs.interface": ("*",),
    "vicbench.envs.params": ("vicbench.benchmark.sweep.config",),
    "vicbench.envs.disturbances": (
        "vicbench.benchmark.sweep.config",
        "vicbench.benchmark.sweep.plan",
        "vicbench.benchmark.warmup",
    ),
}
"""What of ``vicbench.envs`` the benchmark may import, and which of its modules may (docs/design.md sec. 7)."""


def module_files(package: Path) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` under ``package`` (following the committed links)."""
    out = {}
    for folder, _dirs, files in os.walk(package, followlinks=True):
        rel = Path(folder).relative_to(package.parent)
        if "__pycache__" in rel.parts:
            continue
        for name in files:
            if name.endswith(".py"):
                parts = [*rel.parts, name[:-3]]
                if parts[-1] == "__init__":
                    parts.pop()
                out[".".join(parts)] = Path(folder) / name
    return out


def _imported_names(tree: ast.AST, top: str) -> Iterable[str]:
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names if a.name.split(".")[0] == top)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module.split(".")[0] == top:
                yield node.module
                yield from (f"{node.module}.{a.name}" for a in node.names)
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
            and node.args[0].value.split(".")[0] == top
        ):
            yield node.args[0].value


def import_graph(package: Path) -> dict[str, set[str]]:
    """Module -> the package's modules it imports.

    ``from pkg.mod import name`` is an arrow to ``pkg.mod``, and to ``pkg.mod.name`` when that is a module.
    Arrows into the module's own parent packages are dropped: they run before the module anyway.
    """
    files = module_files(package)
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        found = _imported_names(ast.parse(path.read_text(encoding="utf-8")), package.name)
        graph[name] = {t for t in found if t in files and t != name and not name.startswith(t + ".")}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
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
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def unit(module: str, layers: tuple[tuple[str, ...], ...] = LAYERS) -> str:
    """The layer unit of ``pkg.a.b...``: the longest declared dotted prefix after the package name."""
    rest = module.partition(".")[2]
    declared = {u for layer in layers for u in layer}
    parts = rest.split(".")
    for i in range(len(parts), 0, -1):
        if ".".join(parts[:i]) in declared:
            return ".".join(parts[:i])
    return parts[0]


def upward_arrows(graph: dict[str, set[str]], layers: tuple[tuple[str, ...], ...] = LAYERS) -> list[str]:
    """``"a -> b (unit a, layer i -> unit b, layer j)"`` for every arrow that does not point strictly down."""
    level = {u: i for i, layer in enumerate(layers) for u in layer}
    bad = []
    for src, targets in sorted(graph.items()):
        if "." not in src:
            continue  # the root package: checked on its own
        for dst in sorted(targets):
            if "." not in dst:
                continue  # arrows into the root add nothing (it runs first anyway)
            a, b = unit(src, layers), unit(dst, layers)
            if a == b:
                continue
            if a not in level or b not in level:
                bad.append(f"{src} -> {dst}: unit {a if a not in level else b!r} is in no declared layer")
            elif level[a] <= level[b]:
                bad.append(f"{src} -> {dst} ({a}, layer {level[a]} -> {b}, layer {level[b]})")
    return bad


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    return import_graph(ROOT / "vicbench")


def test_the_graph_sees_the_whole_package(graph: dict[str, set[str]]) -> None:
    for module in ("vicbench.envs.table_cleaning", "vicbench.benchmark.sweep.run", "vicbench.kernels.exact_qp"):
        assert module in graph
    assert "vicbench.benchmark.runner" in graph["vicbench.benchmark.sweep.run"]
    assert "vicbench.kernels.tiers" in graph["vicbench.optimize.exact_solver"]  # the kernels through their tier


def test_vicbench_imports_in_no_circle(graph: dict[str, set[str]]) -> None:
    found = cycles({m: {t for t in ts if "." in t} for m, ts in graph.items() if "." in m})
    assert not found, f"import circles: {found}"


def test_no_arrow_points_up_the_declared_layers(graph: dict[str, set[str]]) -> None:
    bad = upward_arrows(graph)
    assert not bad, "\n".join(bad)


def test_the_root_package_imports_only_the_bottom_of_the_stack(graph: dict[str, set[str]]) -> None:
    # Every submodule import runs vicbench/__init__.py first, so what it imports eagerly sits under everything.
    assert graph["vicbench"] == {
        "vicbench.errors",
        "vicbench.envs.interface",
        "vicbench.envs.registration",
        "vicbench.lazy_exports",
    }
    assert graph["vicbench.lazy_exports"] == set()
    assert graph["vicbench.envs.interface"] <= {"vicbench.errors", "vicbench.options", "vicbench.validation"}
    assert graph["vicbench.envs.registration"] <= {"vicbench.envs.interface"}


def test_the_benchmark_never_imports_the_simulation(graph: dict[str, set[str]]) -> None:
    """docs/design.md sec. 7: episodes make their env through gym.make; what of vicbench.envs it may read."""
    for src, targets in sorted(graph.items()):
        if not src.startswith("vicbench.benchmark"):
            continue
        for dst in targets:
            if dst == "vicbench.envs" or dst.startswith("vicbench.envs."):
                allowed = SIMULATION_FREE_ENV_MODULES.get(dst, ())
                assert "*" in allowed or src in allowed, f"{src} imports {dst}"


def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    pkg = tmp_path / "pkg"
    for name, text in {"__init__.py": "", **files}.items():
        path = pkg / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return pkg


def test_the_checks_find_a_circle_through_a_lazy_import_and_an_upward_arrow(tmp_path: Path) -> None:
    pkg = _package(
        tmp_path,
        {
            "low/__init__.py": "",
            "low/a.py": "from pkg.low import b\n",
            "low/b.py": "def f():\n    from pkg.low.a import g  # lazy, still an arrow\n",
            "high/__init__.py": "",
            "high/c.py": "import importlib\nimportlib.import_module('pkg.low.a')\n",
            "low/d.py": "from pkg.high.c import h\n",
        },
    )
    graph = import_graph(pkg)
    assert graph["pkg.low.a"] == {"pkg.low.b"} and graph["pkg.low.b"] == {"pkg.low.a"}
    assert cycles(graph) == [["pkg.low.a", "pkg.low.b"]]
    layers = (("low",), ("high",))
    assert upward_arrows(graph, layers) == ["pkg.low.d -> pkg.high.c (low, layer 0 -> high, layer 1)"]
    assert graph["pkg.high.c"] == {"pkg.low.a"}  # import_module with a literal name is an arrow
    undeclared = upward_arrows(graph, (("low",),))
    assert undeclared == [
        "pkg.high.c -> pkg.low.a: unit 'high' is in no declared layer",
        "pkg.low.d -> pkg.high.c: unit 'high' is in no declared layer",
    ]
