"""The package's floors, read from its import graph (every module parsed with `ast`,
imports inside functions included): one way down, no cycles, and the studies never
import the schema (docs/testing.md, "How the package is layered").

Nothing here imports the modules it checks or compiles anything.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "atlasjax"

#: The study packages: they take built objects (params, layouts, drives, study objects)
#: and never read a config file.
STUDIES = ("_optimize", "_montecarlo", "_robust", "_validate", "_design")
#: The runners: each joins the schema to the physics or a study for one command.
RUNNERS = (
    "_simulation_case",
    "_optimize_case",
    "_montecarlo_case",
    "_check_case",
    "_design_case",
)

#: Floors from the bottom: a unit (a top-level module or a subpackage of `atlasjax`)
#: imports only from its own floor or below, and the imports within a floor form no
#: cycle. Units not named here are the physics core, floor 0. `atlasjax` is the package's
#: `__init__` and, beside it, its public sub-namespaces (`aj.optimize`, ...): the public
#: surface; `_reproduce` is a runner over that public surface, and the CLI (with
#: `__main__`) is the top floor.
FLOORS = {
    "_io": 1,
    "_export": 1,
    "_config": 2,
    **dict.fromkeys(STUDIES, 2),
    **dict.fromkeys(RUNNERS, 3),
    "atlasjax": 4,
    **dict.fromkeys(
        ("config", "optimize", "montecarlo", "robust", "validate", "presets", "design"), 4
    ),
    "_reproduce": 5,
    "cli": 5,
    "__main__": 5,
}

#: The imports of an `atlasjax` module that stay inside a function, each for start-up
#: time (a heavy third-party import behind it), never to dodge a cycle; a new one must be
#: added here with its reason.
DEFERRED = {
    ("atlasjax._simulation_case", "atlasjax._io.plots"),  # matplotlib
    ("atlasjax.cli._cmd_reproduce", "atlasjax._reproduce.items"),  # 1.4 s of imports
    ("atlasjax.cli._cmd_reproduce", "atlasjax._reproduce.report"),
}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph(root: Path = PKG) -> tuple[set, dict]:
    """`(modules, edges)`: every module of the package under `root`, and for each module
    the `{imported module: inside a function?}` of its imports of package modules
    (relative imports resolved; `from pkg import sub` counts as an import of `sub`)."""
    paths = {module_name(p): p for p in root.rglob("*.py")}
    edges: dict = defaultdict(dict)
    for name, path in paths.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        tree = ast.parse(path.read_text(), str(path))
        deferred = _inside_functions(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = package.rsplit(".", node.level - 1)[0] if node.level else ""
                mod = ".".join(x for x in (base, node.module or "") if x)
                targets = [
                    f"{mod}.{a.name}" if f"{mod}.{a.name}" in paths else mod for a in node.names
                ]
            else:
                continue
            for t in targets:
                while t not in paths and "." in t:
                    t = t.rpartition(".")[0]
                if t in paths and t != name:
                    edges[name][t] = edges[name].get(t, True) and id(node) in deferred
    return set(paths), edges


def _inside_functions(tree: ast.Module) -> set[int]:
    """The ids of the nodes that run when a function is called, not at import time."""
    funcs = (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)
    return {
        id(n) for f in ast.walk(tree) if isinstance(f, funcs) for n in ast.walk(f) if n is not f
    }


def unit(module: str) -> str:
    """The floor's unit of a module: `atlasjax` itself, or its first component below it."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def floor(module: str) -> int:
    return FLOORS.get(unit(module), 0)


def cycles(nodes, succ) -> list[list]:
    """The strongly connected components of more than one node (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in succ.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(nodes):
        if v not in index:
            visit(v)
    return out


@pytest.fixture(scope="module")
def graph():
    return import_graph()


def test_the_import_graph_goes_one_way_down(graph):
    """No upward import between floors, no cycle between units (top-level modules and
    subpackages) or between modules, the study packages never import the schema nor the
    schema a study, and no import of a package module sits inside a function except the
    deferred ones listed with their reason."""
    modules, edges = graph
    assert len(modules) > 80 and {"atlasjax._config.schema", "atlasjax._optimize_case"} <= modules
    pairs = [(a, b, inside) for a, bs in edges.items() for b, inside in bs.items()]
    upward = sorted((a, b) for a, b, _ in pairs if floor(a) < floor(b))
    assert upward == []
    units = defaultdict(set)
    for a, b, _ in pairs:
        if unit(a) != unit(b):
            units[unit(a)].add(unit(b))
    assert cycles({unit(m) for m in modules}, units) == []
    assert cycles(modules, {a: set(bs) for a, bs in edges.items()}) == []
    schema_study = sorted(
        (a, b)
        for a, b, _ in pairs
        if {unit(a), unit(b)} & {"_config"} and {unit(a), unit(b)} & set(STUDIES)
    )
    assert schema_study == []
    deferred = {(a, b) for a, b, inside in pairs if inside}
    assert deferred <= DEFERRED, sorted(deferred - DEFERRED)


def test_the_checks_see_what_they_look_for(graph):
    """Each check of the test above fails on the fault it guards against."""
    modules, edges = graph
    assert floor("atlasjax._optimize.run") == 2 and floor("atlasjax._kinematics") == 0
    assert floor("atlasjax._optimize_case") == 3 and floor("atlasjax.cli._cmd_optimize") == 5
    assert cycles({"a", "b", "c"}, {"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a", "b"}, {"a": {"b"}}) == []
    # a runner's imports are seen, at module level and inside functions
    assert edges["atlasjax._optimize_case"]["atlasjax._config.optimize"] is False
    assert edges["atlasjax._simulation_case"]["atlasjax._io.plots"] is True
    assert edges["atlasjax._montecarlo.run"]["atlasjax._montecarlo.model"] is False


def test_the_library_never_imports_the_cli_and_the_scripts_use_the_public_api(graph):
    """No module of the library outside `atlasjax/cli/` (and the `python -m` entry point)
    imports `atlasjax.cli`; the `optimize/` scripts import `atlasjax` only, no private
    module."""
    modules, edges = graph
    lib = [m for m in modules if unit(m) not in ("cli", "__main__")]
    assert len(lib) > 40
    assert {
        m: sorted(b for b in edges[m] if unit(b) == "cli")
        for m in lib
        if any(unit(b) == "cli" for b in edges[m])
    } == {}
    assert any(unit(b) == "cli" for b in edges["atlasjax.__main__"])
    scripts = {module_name(p): p for p in (ROOT / "optimize").glob("*.py")}
    assert scripts
    private = {}
    for name, path in scripts.items():
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            if hits := [n for n in names if n.startswith("atlasjax.")]:
                private[name] = hits
    assert private == {}


#: The benchmark modules' imports of private atlasjax modules, each because the benchmark
#: measures that internal itself, not a capability the public API offers; a new one must be
#: added here with its reason.
BENCHMARK_INTERNALS = {
    # the compiled-loop baseline re-implements the simulator's exact discretisation and must
    # read the same matrices and gap-profile constants (not timed)
    ("benchmarks._numba_loop", "atlasjax._vibration"),
    ("benchmarks._numba_loop", "atlasjax._wheel_shape"),
    # the bounds table analyses the blocked recurrence's chunk plan and operation count
    ("benchmarks.simulation", "atlasjax._recurrence"),
    # the independent SciPy solution of the thesis case (the live reference; it shares no
    # code with the library, which is why it is not part of the public API)
    ("benchmarks.simulation", "atlasjax._reproduce"),
}


def test_the_benchmarks_use_the_public_api_apart_from_the_internals_they_measure():
    found = set()
    for path in sorted((ROOT / "benchmarks").glob("*.py")):
        mod = f"benchmarks.{path.stem}"
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            for n in names:
                parts = n.split(".")
                if parts[0] == "atlasjax" and len(parts) > 1 and parts[1].startswith("_"):
                    found.add((mod, ".".join(parts[:2])))
    assert found == BENCHMARK_INTERNALS
