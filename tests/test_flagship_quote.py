"""README.md and optimize/README.md quote the kept flagship run exactly as
`python optimize/flagship_atlas.py --keep` renders it, and the kept run is of the flagship
as it is now (a change of the flagship's study without a new kept run fails here)."""

from __future__ import annotations

import copy
import json

import pytest


@pytest.fixture(scope="module")
def fa(load_script):
    return load_script("optimize/flagship_atlas.py")


@pytest.fixture(scope="module")
def kept(fa):
    return json.loads(fa.KEPT.read_text())


def test_every_quote_equals_the_rendering_of_the_kept_run(fa, kept):
    block = fa.render(kept).strip()
    for path in fa.QUOTED_IN:
        text = path.read_text()
        assert text.count(fa.BEGIN) == 1 and text.count(fa.END) == 1, path
        a, b = text.index(fa.BEGIN) + len(fa.BEGIN), text.index(fa.END)
        assert text[a:b].strip() == block, f"{path.name} quotes another run: --keep again"


def test_the_kept_run_is_of_the_current_flagship(kept):
    from atlasjax._config.optimize import merge_study

    now = json.loads(json.dumps(merge_study(None)))
    assert kept["result"]["config"]["optimize"] == now


def test_the_rendering_follows_the_numbers(fa, kept):
    text = fa.render(kept)
    r = kept["result"]
    st = r["stopping"]
    assert f"{st['reason']} after {st['step']} steps" in text
    assert r["held_out"]["sentence"] in text
    for v in r["variables"].values():
        assert f"{v['after']:.5g}" in text
    other = copy.deepcopy(kept)
    k = next(iter(other["result"]["terms"]))
    other["result"]["terms"][k]["after"] *= 2.0
    assert fa.render(other) != text
    # the flagship the README promises: converged by its own rule, no duty motion worse
    assert st["reason"].startswith("converged"), st
    assert r["held_out"]["duty_no_worse"], r["held_out"]["sentence"]


def test_the_per_wheel_comparison_is_quoted_and_follows_its_numbers(load_script):
    """optimize/README.md's per-wheel block is the rendering of the kept
    optimize/per_wheel_flagship.json; its tied row is the kept flagship's optimum (the same
    study), and the verdict sentence changes with the numbers."""
    pw = load_script("optimize/per_wheel_flagship.py")
    kept = json.loads(pw.KEPT.read_text())
    text = pw.DOCS.read_text()
    assert pw.quoted(text, kept) == text, "run python optimize/per_wheel_flagship.py --keep"
    tied, direct, refined = kept["rows"]
    assert tied["variables"] == 4 and direct["variables"] == refined["variables"] == 14
    flagship = json.loads((pw.ROOT / "optimize" / "flagship_result.json").read_text())
    assert tied["loss"] == pytest.approx(flagship["result"]["objective"]["after"], rel=1e-6)
    # the verdict is computed: a refinement 5 % lower in the worst-phase peak and no worse
    # held out would read as a better design
    other = copy.deepcopy(kept)
    other["rows"][2]["true_peak_m"] = 0.95 * tied["true_peak_m"]
    other["rows"][2]["held_out_worst_change_pct"] = -3.0
    assert "buys a better design" in pw.render(other)
    verdict_better = refined["true_peak_m"] < 0.99 * tied["true_peak_m"] and (
        refined["held_out_worst_change_pct"] <= 0
    )
    assert ("Untying the wheels buys a better design" in text) == verdict_better
