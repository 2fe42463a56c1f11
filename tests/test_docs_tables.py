"""Tables in docs/ that a script claims to regenerate are that script's rendering of a kept
run, and the kept run is what the library computes (the latter in the slow set)."""

from __future__ import annotations

import json

import pytest


@pytest.fixture(scope="module")
def table_coupled(load_script):
    return load_script("docs/scripts/table_coupled.py")


def test_coupled_table_in_the_model_page_is_the_rendering_of_the_kept_run(table_coupled):
    mod = table_coupled
    kept = json.loads(mod.KEPT.read_text())
    text = mod.DOC.read_text()
    a, b = text.index(mod.BEGIN) + len(mod.BEGIN), text.index(mod.END)
    assert text[a:b] == mod.render(kept)
    assert [r["elevation_deg"] for r in kept["rows"]] == list(mod.ELEVATIONS_DEG)
    # the finding the table supports (docs/model.md F13): the vector sum is within ±10 % of
    # the coupled model only around 30-50° and misses the blow-up towards both ends
    rigid = {r["elevation_deg"]: r["rigid_coupled_peak_m"] / r["rigid_thesis_peak_m"] for r in
             kept["rows"]}  # fmt: skip
    assert all(abs(rigid[e] - 1) < 0.10 for e in (30, 40, 50))
    assert rigid[10] > 2.0 and rigid[80] > 2.0
    assert rigid[20] > 1.2 and rigid[60] > 1.2


@pytest.mark.slow
@pytest.mark.parametrize("case", ["rigid", "compliant"])
def test_a_row_of_the_kept_coupled_table_is_what_the_library_computes(table_coupled, case):
    """The 40° row recomputed (4 runs of 10 s): the kept run is not stale."""
    mod = table_coupled
    kept = {r["elevation_deg"]: r for r in json.loads(mod.KEPT.read_text())["rows"]}[40]
    for model in mod.MODELS:
        assert mod.peak_m(40, model, case) == pytest.approx(
            kept[f"{case}_{model}_peak_m"], rel=1e-9
        )
