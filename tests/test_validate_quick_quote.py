"""docs/validation.md quotes the kept run of `atlasjax validate --quick` exactly as
docs/scripts/validate_quick.py renders it, and the kept run's verdicts follow from its own
numbers against the targets the validation states. Nothing here runs MuJoCo."""

from __future__ import annotations

import copy
import json

import pytest


@pytest.fixture(scope="module")
def vq(load_script):
    return load_script("docs/scripts/validate_quick.py")


@pytest.fixture(scope="module")
def kept(vq):
    return json.loads(vq.KEPT.read_text())


@pytest.fixture(scope="module", params=["quick", "full"])
def either(vq, request):
    """The kept quick run and the kept full run."""
    return json.loads((vq.KEPT if request.param == "quick" else vq.KEPT_FULL).read_text())


def test_the_quote_equals_the_rendering_of_the_kept_run(vq, kept):
    text = vq.DOC.read_text()
    assert text.count(vq.BEGIN) == 1 and text.count(vq.END) == 1
    assert vq.quoted(text, kept) == text, "run docs/scripts/validate_quick.py on a new run"
    assert kept["summary"]["quick"] is True


def test_the_full_quote_equals_the_rendering_of_the_kept_full_run(vq):
    full = json.loads(vq.KEPT_FULL.read_text())
    text = vq.DOC.read_text()
    assert text.count(vq.BEGIN_FULL) == 1 and text.count(vq.END_FULL) == 1
    assert vq.quoted(text, full) == text, "run docs/scripts/validate_quick.py on a new full run"
    assert full["summary"]["quick"] is False and full["meta"]["command"] == vq.COMMAND_FULL


def test_the_kept_verdicts_follow_from_the_kept_numbers(either):
    """Each verdict's value is the case's own figure, and `passed` is |value| ≤ target (and,
    for the compliant cases, every contact pressed)."""
    s = either["summary"]
    for v in s["verdicts"]:
        pressed = v.get("contacts_pressed", True)
        assert v["passed"] == (abs(v["value"]) <= v["target"] and pressed)
        c = s["cases"][v["case"]]
        k = c["profiles"][v["profile"]]["comparison"] if v.get("profile") else None
        if v["metric"] == "peak_displacement_error_pct":
            assert v["value"] == k["peak_error_pct"]
        elif v["metric"] == "p2p_displacement_error_pct":
            assert v["value"] == k["p2p_worst_error_pct"]
        elif v["metric"] == "mean_rate_error_pct":
            assert v["value"] == pytest.approx(c["mujoco_rate"]["mean_rate_error_pct"])
    assert s["all_targets_met"] == all(v["passed"] for v in s["verdicts"])


def test_a_changed_number_changes_the_quote(vq, kept):
    other = copy.deepcopy(kept)
    case = next(iter(other["summary"]["cases"].values()))
    e = next(iter(case["profiles"].values()))
    e["comparison"]["peak_error_pct"] += 1.0
    assert vq.render(other) != vq.render(kept)
    other["summary"]["verdicts"][0]["passed"] = False
    assert "Targets missed: " + other["summary"]["verdicts"][0]["sentence"] in vq.render(other)


def test_the_readme_sentences_are_rendered_from_the_kept_run(vq, kept):
    text = vq.README.read_text()
    assert text.count(vq.BEGIN_SHORT) == 1 and text.count(vq.END_SHORT) == 1
    assert vq.quoted_short(text, kept) == text, "run docs/scripts/validate_quick.py again"
    short = vq.render_short(kept)
    met = sum(v["passed"] for v in kept["summary"]["verdicts"])
    assert f"meets {met} of its {len(kept['summary']['verdicts'])} targets" in short
