"""docs/robust.md quotes the kept run of the robust design study
(`python optimize/robust_atlas.py --keep`, optimize/robust_atlas.json): the quote is its
rendering, the run is of the current flagship study, and the verdict follows the numbers."""

from __future__ import annotations

import copy
import json

import pytest


@pytest.fixture(scope="module")
def ra(load_script):
    return load_script("optimize/robust_atlas.py")


@pytest.fixture(scope="module")
def kept(ra):
    return json.loads(ra.KEPT.read_text())


def test_the_quote_equals_the_rendering_of_the_kept_run(ra, kept):
    text = ra.DOCS.read_text()
    assert ra.quoted(text, kept) == text, "run python optimize/robust_atlas.py --keep"


def test_the_kept_run_is_of_the_current_flagship(ra, kept):
    """Stage 1 is the flagship's own optimisation (its method and starts) and ends where the
    kept flagship ends: the same start and the same stage-1 optimum."""
    flagship = json.loads((ra.ROOT / "optimize" / "flagship_result.json").read_text())
    s1 = kept["optimiser"]["nominal_stage_1"]
    opt = flagship["result"]["config"]["optimize"]["optimizer"]
    assert s1["method"] == opt["method"] and s1["starts"] == opt["num_starts"]
    assert s1["reason"] == flagship["result"]["reason"]
    assert s1["loss"] == pytest.approx(flagship["result"]["objective"]["after"], rel=1e-6)
    # both designs of stage 2 had the same steps
    o = kept["optimiser"]
    assert o["nominal"]["steps"] == o["robust"]["steps"] == kept["optimisation_steps"]["stage_2"]


def test_the_verdict_follows_the_numbers(ra, kept):
    """The significance sentence is computed from the paired interval: an interval that
    excludes 0 reads as significant, one that contains it does not."""
    other = copy.deepcopy(kept)
    d = other["scores"]["difference"]
    d["low"], d["high"] = -2.0, -1.0
    assert "significant)." in ra.render(other) and "not significant" not in ra.render(other)
    d["low"], d["high"] = -1.0, 1.0
    assert "not significant on this sample" in ra.render(other)
    # the kept run's interval lies below 0 (the last test), so its rendering says otherwise
    assert ra.render(other) != ra.render(kept)


def test_the_kept_run_supports_what_the_page_says(kept):
    """docs/robust.md and README.md say that at the default 128 parts per step the robust
    design beats the nominal one on the independent parts: the kept run is at 128 parts and
    its paired interval of the robust-objective difference lies below 0."""
    assert kept["optimisation_samples"] == 128
    d = kept["scores"]["difference"]
    assert d["low"] <= d["difference"] <= d["high"] < 0.0
    assert kept["scores"]["robust"]["tail"] < kept["scores"]["nominal"]["tail"]
