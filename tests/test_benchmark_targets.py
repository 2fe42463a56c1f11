"""One home for the speed targets: `TARGETS` in benchmarks/targets.py is the only place a
target's value is written; the benchmark modules take theirs from it, the kept runs were
measured against it (a changed target with a stale kept run fails here), and the docs quote
it through `python -m benchmarks.quote --write`."""

from __future__ import annotations

import ast
import copy
import json
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks import targets  # noqa: E402
from benchmarks.quote import TARGET_FILES, stale_targets  # noqa: E402
from benchmarks.targets import TARGETS  # noqa: E402

BENCH = ROOT / "benchmarks"
LATEST = json.loads((BENCH / "latest.json").read_text())


def _has_number(node: ast.AST) -> bool:
    return any(
        isinstance(n, ast.Constant) and type(n.value) in (int, float) for n in ast.walk(node)
    )


def _names(node: ast.AST) -> list[str]:
    """What an assignment binds, as text: names, attributes and string subscripts."""
    if isinstance(node, ast.Name):
        return [node.id]
    if isinstance(node, ast.Attribute):
        return [node.attr]
    if isinstance(node, ast.Subscript):
        key = node.slice
        return [key.value] if isinstance(key, ast.Constant) and isinstance(key.value, str) else []
    if isinstance(node, (ast.Tuple, ast.List)):
        return [n for e in node.elts for n in _names(e)]
    return []


def target_literals(source: str) -> list[str]:
    """Where `source` writes a target itself instead of reading benchmarks/targets.py: a name
    (or dict key) mentioning "target" bound to a number, a name mentioning TARGET imported from
    elsewhere, a `target=` argument that is a number, or a `Case` whose positional target (its
    7th argument) is anything but None."""
    found = []
    for node in ast.walk(ast.parse(source)):
        where = f"line {getattr(node, 'lineno', '?')}"
        own = ("targets", "benchmarks.targets")
        if isinstance(node, ast.ImportFrom) and node.module not in own:
            for a in node.names:
                module = a.name == "targets" and node.module in (None, "benchmarks")
                if "target" in (a.asname or a.name).lower() and not module:
                    found.append(f"{where}: {a.name} imported from {node.module}")
        if isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
            bound = node.targets if isinstance(node, ast.Assign) else [node.target]
            names = [n for b in bound for n in _names(b) if "target" in n.lower()]
            if names and node.value is not None and _has_number(node.value):
                found.append(f"{where}: {', '.join(names)} bound to a number")
        if isinstance(node, ast.Call):
            for kw in node.keywords:
                if kw.arg == "target" and _has_number(kw.value):
                    found.append(f"{where}: target={ast.unparse(kw.value)}")
            func = node.func
            is_case = (isinstance(func, ast.Name) and func.id == "Case") or (
                isinstance(func, ast.Attribute) and func.attr == "Case"
            )
            if is_case and len(node.args) >= 7:
                arg = node.args[6]
                if not (isinstance(arg, ast.Constant) and arg.value is None):
                    found.append(f"{where}: Case(..., {ast.unparse(arg)}) as its target")
    return found


def test_no_benchmark_module_writes_a_target_of_its_own():
    modules = sorted(p for p in BENCH.glob("*.py") if p.name != "targets.py")
    assert len(modules) > 5
    found = {p.name: target_literals(p.read_text()) for p in modules}
    assert not {k: v for k, v in found.items() if v}, found


def test_the_scan_finds_the_literals_it_is_meant_to():
    """The scanner itself: each way of typing a target outside the table is reported."""
    planted = {
        "TARGET_MIN = 5.0": "bound to a number",
        "TARGETS = {'optimize': 1 / 3}": "bound to a number",
        "row['target_warm_over_cold'] = 0.33": "bound to a number",
        "Case('g', 'n', '', '', '', r, 100.0)": "as its target",
        "Case('g', 'n', '', '', '', r, target=5.0)": "target=5.0",
        "from .simulation import COMPILE_TARGETS": "imported from simulation",
        "from . import other_targets": "imported from None",
    }
    for source, what in planted.items():
        assert any(what in f for f in target_literals(source)), source
    clean = (
        "from .targets import TARGETS\n"
        "from . import targets\n"
        "STUDY = TARGETS['montecarlo_default_study']\n"
        "TARGET_KEYS = {'optimize': 'optimize_warm_over_cold'}\n"
        "Case('g', 'n', '', '', '', r, None)\n"
        "Case('g', 'n', '', '', '', r, **TARGETS['robust_step'].fields())\n"
        "need = base_s / c.target\n"
    )
    assert target_literals(clean) == []


def test_the_table_is_well_formed():
    for key, t in TARGETS.items():
        assert key == t.key and re.fullmatch(r"[a-z][a-z0-9_]*", key), key
        assert t.sense in (">=", "<=") and t.unit in ("x", "s", "ms", "min", "%"), key
        assert t.value > 0 and t.description and "\n" not in t.description, key
        assert "{" not in t.description, key
        # product names only: no tracker references in a key or its text
        assert not re.search(r"#\d|\bissue\b", key + " " + t.description, re.I), key
        assert t.met(t.value), key
    with pytest.raises(ValueError, match="sense"):
        targets.Target("k", 1.0, "<", "x", "what")
    assert targets.power_of_ten(10**6) == "10⁶" and targets.power_of_ten(5000) == "5000"


def test_every_target_of_the_kept_run_is_the_tables():
    """Each row of benchmarks/latest.json with a target names its key, and the table holds
    the same value, sense and unit for it: change a target and this fails until the run is
    redone and quoted again."""
    assert stale_targets(LATEST) == []
    used = {}
    for c in LATEST["cases"]:
        key = c.get("target_key")
        assert (key is None) == (c["target"] is None), c["name"]
        if key is None:
            continue
        t = TARGETS[key]
        assert (c["target"], c["sense"], c["unit"]) == (t.value, t.sense, t.unit), c["name"]
        assert c["passed"] == (None if c["ratio"] is None else t.met(c["ratio"])), c["name"]
        if t.size:  # the row is named after the workload the target is stated for
            assert f"{t.size:.0e} samples" in c["name"], c["name"]
        used.setdefault(key, []).append(c["name"])
    suite = {k for k, t in TARGETS.items() if t.bench == "benchmarks"}
    assert set(used) == suite, f"suite targets the kept run did not measure: {suite - set(used)}"


def test_a_changed_target_makes_the_kept_run_stale():
    for key in ("batch_per_core", "compile_simulate", "montecarlo_default_study"):
        run = copy.deepcopy(LATEST)
        c = next(c for c in run["cases"] if c.get("target_key") == key)
        c["target"] = 2 * c["target"]
        assert any(repr(c["name"]) in s for s in stale_targets(run)), key
    run = copy.deepcopy(LATEST)
    c = next(c for c in run["cases"] if c["target"] is not None)
    c["target_key"] = None
    assert stale_targets(run), "a row with a target and no key"
    run = copy.deepcopy(LATEST)
    next(c for c in run["cases"] if c["target"] is not None)["target_key"] = "no_such_target"
    assert any("not in benchmarks/targets.py" in s for s in stale_targets(run))


def test_the_kept_cold_warm_run_was_measured_against_the_table():
    from benchmarks import cold_warm

    kept = json.loads(cold_warm.KEPT.read_text())
    with_target = {n: r for n, r in kept["commands"].items() if "target_warm_over_cold" in r}
    assert set(with_target) == set(cold_warm.TARGET_KEYS)
    for name, r in with_target.items():
        t = TARGETS[cold_warm.TARGET_KEYS[name]]
        assert r["target_key"] == t.key
        assert (r["target_warm_over_cold"], t.sense, t.unit) == (t.value, "<=", "x")
        assert r["passed"] == t.met(r["warm_over_cold"])


def test_the_optimiser_methods_quote_states_the_tables_targets():
    """benchmarks/optimize_methods.json records no target: its quote renders them from the
    table (tests/test_benchmark_report.py checks the quote equals the rendering)."""
    from benchmarks import optimize_methods as om

    text = om.QUOTED_IN.read_text()
    block = text[text.index(om.BEGIN) : text.index(om.END)]
    assert f"target of {TARGETS['optimizer_time_ratio'].text()}." in block
    assert f"(target {TARGETS['optimizer_loss_gap'].text()})" in block


def test_the_docs_quote_the_table_of_targets():
    """README.md and benchmarks/README.md quote `TARGETS` between the targets markers, as
    `python -m benchmarks.quote --write` renders it; no bar is typed in benchmarks/README.md's
    tables of rows (their target column names the key)."""
    block = targets.render()
    for t in TARGETS.values():
        assert f"| `{t.key}` | {t.text()} |" in block
    for path in TARGET_FILES:
        text = path.read_text()
        a, b = text.index(targets.BEGIN) + len(targets.BEGIN), text.index(targets.END)
        assert text[a:b].strip() == block, path
    readme = (BENCH / "README.md").read_text()
    for line in readme.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("| ") and len(cells) == 3 and cells[2].startswith(("≥", "≤")):
            pytest.fail(f"a bar typed in benchmarks/README.md: {line[:80]}")
