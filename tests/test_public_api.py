"""The public surface: names that explain themselves (no renamed re-exports), the
study-level APIs in their sub-namespaces, and docs/api.md, the index generated from the
live package by docs/scripts/api_index.py. Nothing here compiles."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import atlasjax as aj

ROOT = Path(__file__).resolve().parents[1]
NAMESPACE_FILES = ["__init__.py"] + [f"{ns}.py" for ns in ("config", "presets", "optimize")]
NAMESPACE_FILES += [f"{ns}.py" for ns in ("montecarlo", "robust", "design", "validate")]


@pytest.fixture(scope="module")
def api_index(load_script):
    return load_script("docs/scripts/api_index.py")


def test_api_index_is_current(api_index):
    """docs/api.md is what `python docs/scripts/api_index.py` writes from the package."""
    index = api_index
    assert (ROOT / "docs" / "api.md").read_text() == index.render(), (
        "run PYTHONPATH=. python docs/scripts/api_index.py"
    )


def test_every_public_name_says_what_it_is(api_index):
    """Every public name of the index has a docstring (or, a constant, a `#:` comment)."""
    index = api_index
    text = index.render()
    assert "| (a `" not in text
    for module in [aj] + [getattr(aj, ns) for ns in index.NAMESPACES]:
        names = index.public_names(module)
        assert names
        prefix = "aj." if module is aj else f"aj.{module.__name__.split('.')[-1]}."
        for n in names:
            assert f"| `{prefix}{n}` |" in text, (prefix, n)


def test_no_public_name_is_renamed_on_its_way_out():
    """`from ._x import a as b` with b != a is how a badly chosen name hides: none left in
    `atlasjax/__init__.py` or the public sub-namespaces."""
    renamed = {}
    for f in NAMESPACE_FILES:
        tree = ast.parse((ROOT / "atlasjax" / f).read_text())
        for node in tree.body:
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                bad = [(a.name, a.asname) for a in node.names if a.asname and a.asname != a.name]
                if bad:
                    renamed.setdefault(f, []).extend(bad)
    assert renamed == {}


def test_study_apis_live_in_their_namespaces():
    assert aj.optimize.optimize.__module__ == "atlasjax._optimize.run"
    assert aj.optimize.Problem.__name__ == "Problem"
    assert aj.montecarlo.Scenario.__name__ == "Scenario"
    assert aj.robust.evaluate_design.__name__ == "evaluate_design"
    assert aj.config.load_config.__name__ == "load_config"
    assert callable(aj.validate.run_validation)
    assert aj.presets.atlas is aj.preset.__globals__["atlas"]
    # the renamed top-level names are gone, not kept beside the new ones
    for old in ("LayoutProblem", "MonteCarloScenario", "run_optimize_study", "FLAGSHIP_STUDY"):
        assert not hasattr(aj, old), old


def test_findings_index_lists_every_finding():
    """docs/model.md's index by topic names every finding defined below it, and no other."""
    import re

    text = (ROOT / "docs" / "model.md").read_text()
    defined = set(re.findall(r'<a id="(f\d+)"></a>', text))
    head, _, _ = text.partition('<a id="f1"></a>')
    listed = set(re.findall(r"\]\(#(f\d+)\)", head))
    assert defined and listed == defined, sorted(defined ^ listed)
