"""docs/validation.md quotes the kept run of `atlasjax validate --design` on the flagship
optimum exactly as docs/scripts/validate_flagship.py renders it, the kept run is of the kept
flagship optimum and its start, with the check's defaults, and its verdicts follow from its
own numbers. Nothing here runs MuJoCo."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def vf(load_script):
    return load_script("docs/scripts/validate_flagship.py")


@pytest.fixture(scope="module")
def kept(vf):
    return json.loads(vf.KEPT.read_text())


def test_the_quote_equals_the_rendering_of_the_kept_run(vf, kept):
    text = vf.DOC.read_text()
    assert text.count(vf.BEGIN) == 1 and text.count(vf.END) == 1
    assert vf.quoted(text, kept) == text, "run docs/scripts/validate_flagship.py on a new run"


def test_the_kept_run_is_of_the_kept_flagship_optimum(kept):
    from atlasjax._config.platform import load_config

    flagship = json.loads((ROOT / "optimize" / "flagship_result.json").read_text())
    var = flagship["result"]["variables"]
    s = kept["summary"]
    design, start = s["platforms"]["design"], s["platforms"]["start"]
    for label, p, key in (("after", design, "after"), ("before", start, "before")):
        el = math.degrees(math.asin(-p["contact_dirs"][0][2]))
        assert el == pytest.approx(var["elevation[0,1,2]"][key], abs=1e-9), label
        np.testing.assert_allclose(
            p["contact_stiffness_n_per_m"], var["contact_stiffness[0,1,2]"][key], rtol=1e-12
        )
        np.testing.assert_allclose(
            p["contact_damping_n_s_per_m"], var["contact_damping[0,1,2]"][key], rtol=1e-12
        )
    atlas = load_config(None, preset="atlas").params
    np.testing.assert_allclose(start["contact_dirs"], np.asarray(atlas.layout.contact_dirs))
    np.testing.assert_allclose(start["actuation_dirs"], np.asarray(atlas.layout.actuation_dirs))
    # the check's defaults, as the docs' command runs it
    assert s["preload_source"] == "auto" and s["settle_source"] == "auto"
    assert s["start"] == "atlas" and s["design"].endswith("design.toml")


def test_the_verdicts_follow_from_the_numbers(vf, kept):
    s = kept["summary"]
    for name, runs in s["motions"].items():
        v = runs["verdict"]
        for eng, key in (("mujoco", "ratio_mujoco"), ("atlasjax", "ratio_atlasjax")):
            a, b = (runs[k][eng]["displacement"]["peak_m"] for k in ("start", "design"))
            assert v[key] == pytest.approx(a / b, rel=1e-12)
        rel = v["ratio_mujoco"] / v["ratio_atlasjax"] - 1
        assert v["relative_difference"] == pytest.approx(rel, rel=1e-12)
        pressed = all(runs[k]["contacts_pressed"] for k in ("start", "design"))
        assert v["confirmed"] == (pressed and abs(rel) <= s["tolerance"])
        assert v["sentence"].startswith(name)
        for k in ("start", "design"):  # pressed: as the check defines it
            r = runs[k]
            assert r["contacts_pressed"] == (
                min(r["mujoco"]["contact_fraction"]) >= 0.999
                and min(r["atlasjax"]["min_normal_force_n"]) > 0
            )
            assert r["preload_effect_m"] < 1e-9  # the prediction does not move with P
    assert s["all_confirmed"] == all(v["confirmed"] for v in s["verdicts"])
    text = vf.render(kept)
    other = copy.deepcopy(kept)
    other["summary"]["motions"]["about_x"]["verdict"]["ratio_mujoco"] *= 1.5
    assert vf.render(other) != text
