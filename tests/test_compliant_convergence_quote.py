"""docs/validation.md quotes the kept measurements behind the compliant validation's MuJoCo
step and its undamped cases exactly as docs/scripts/compliant_convergence.py renders them,
and the rule the validation uses is the one those measurements support. Nothing here runs
MuJoCo."""

from __future__ import annotations

import copy
import json

import pytest


@pytest.fixture(scope="module")
def cc(load_script):
    return load_script("docs/scripts/compliant_convergence.py")


@pytest.fixture(scope="module")
def kept(cc):
    return json.loads(cc.KEPT.read_text())


def test_the_quote_equals_the_rendering_of_the_kept_run(cc, kept):
    text = cc.DOC.read_text()
    assert text.count(cc.BEGIN) == 1 and text.count(cc.END) == 1
    assert cc.quoted(text, kept) == text, "run docs/scripts/compliant_convergence.py again"


def test_a_changed_number_changes_the_quote(cc, kept):
    other = copy.deepcopy(kept)
    other["run"]["steps"][-1]["mujoco_p2p_axis_m"][0] *= 1.01
    assert cc.render(other) != cc.render(kept)
    other = copy.deepcopy(kept)
    other["run"]["resonance"]["atlasjax_dominant_hz"][0] *= 1.05
    assert cc.render(other) != cc.render(kept)


def test_the_validation_step_rule_is_resolved_by_the_kept_steps(kept):
    """The coarsest kept step that `_design.DAMPING_ACCURACY` allows (C dt/m ≤ ε) gives MuJoCo
    within a quarter of the validation's 3 % target of the finest kept step, so the step
    error the rule leaves is small against the target; the coarsest kept step (the
    stability limit's regime) is further off than that."""
    from atlasjax._validate._compare import TARGETS
    from atlasjax._validate._design import DAMPING_ACCURACY

    rows = sorted(kept["run"]["steps"], key=lambda r: r["damping_accuracy"])
    finest = rows[0]["mujoco_p2p_axis_m"][0]
    allowed = [r for r in rows if r["damping_accuracy"] <= DAMPING_ACCURACY]
    assert len(allowed) >= 2  # a step the rule allows, and a finer one to judge it by
    chosen = allowed[-1]["mujoco_p2p_axis_m"][0]
    assert abs(chosen / finest - 1) < 0.25 * TARGETS["p2p_displacement_error_pct"] / 100
    worst = rows[-1]["mujoco_p2p_axis_m"][0]
    assert abs(worst / finest - 1) > 0.25 * TARGETS["p2p_displacement_error_pct"] / 100
