"""optimize/README.md quotes the kept wheel-type study (optimize/wheel_type_study.json) exactly
as optimize/wheel_type_study.py renders it; its verdict sentences are computed from the kept
numbers (changing a number in a copy changes the sentence); and the study's metric
reproduces the kept worst-phase peaks of the standard thesis wheel live."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest


@pytest.fixture(scope="module")
def study(load_script):
    return load_script("optimize/wheel_type_study.py")


@pytest.fixture(scope="module")
def kept(study):
    return json.loads(study.KEPT.read_text())


def _row(kept, key):
    return next(r for r in kept["compare"] if r["key"] == key)


def _scale_peaks(kept, key, factor):
    r = _row(kept, key)
    r["peaks_m"] = {m: factor * v for m, v in r["peaks_m"].items()}
    r["worst_m"] *= factor


def test_the_quote_equals_the_rendering_of_the_kept_run(study, kept):
    text = study.DOC.read_text()
    assert text.count(study.BEGIN) == 1 and text.count(study.END) == 1
    assert study.quoted(text, kept) == text, "run python optimize/wheel_type_study.py --keep"
    m = kept["meta"]
    assert {"date", "cpus", "command", "wall_s"} <= set(m)
    assert "--keep" in m["command"] and "--no-pareto" not in m["command"]
    assert m["command"] in study.render(kept)


def test_the_kept_run_is_the_study_as_built(study, kept):
    """Every row the study builds is kept, on the motions it names (yaw, roll and pitch at
    least), each row's worst is the maximum of its motions, and the ξ groups are by α."""
    assert [r["key"] for r in kept["compare"]] == [k for k, _, _ in study.rows_spec()]
    names = study.MOTIONS_OF(kept)
    assert names == list(study.MOTIONS) and {"yaw z", "roll x", "pitch y"} <= set(names)
    for r in kept["compare"]:
        assert list(r["peaks_m"]) == names
        assert r["worst_m"] == max(r["peaks_m"].values())
        assert r["peaks_m"][r["worst_motion"]] == r["worst_m"]
    forms = {r["key"]: r["form"] for r in kept["compare"]}
    assert forms["mecanum_eq_4_6"] == "mecanum" and forms["mecanum_ideal"] == "mecanum_geometric"
    assert forms["dual_race"] == "races" and _row(kept, "dual_race")["race_type"] == "dual"
    assert kept["config"]["contact_damping_n_s_per_m"] == study.CONTACT_DAMPING


def test_the_least_vibrating_sentence_names_the_argmin(study, kept):
    first = study.verdicts(kept)[0]
    ranked = sorted(kept["compare"], key=lambda r: r["worst_m"])
    assert first.startswith(f"The least vibrating wheel is the {ranked[0]['label']}:")
    assert first.endswith("least first: " + "; ".join(r["label"] for r in ranked) + ".")
    # make the ideal-roller Mecanum wheel the least vibrating: the sentence follows
    other = copy.deepcopy(kept)
    _scale_peaks(
        other, "mecanum_ideal", 0.5 * ranked[0]["worst_m"] / _row(kept, "mecanum_ideal")["worst_m"]
    )
    label = _row(other, "mecanum_ideal")["label"]
    assert study.verdicts(other)[0].startswith(f"The least vibrating wheel is the {label}:")
    assert study.render(other) != study.render(kept)


def test_the_eq_4_6_sentence_follows_the_ratio(study, kept):
    eq46, ideal = _row(kept, "mecanum_eq_4_6"), _row(kept, "mecanum_ideal")
    ratio = eq46["worst_m"] / ideal["worst_m"]
    word = "overstates" if ratio > 1 else "understates"
    assert study.verdicts(kept)[1].startswith(f"Eq. 4.6 {word} the ideal-roller Mecanum")
    for target, want in ((0.5, "understates"), (2.0, "overstates")):
        other = copy.deepcopy(kept)
        for m in other["compare"]:
            if m["key"] == "mecanum_eq_4_6":
                m["peaks_m"] = {k: target * ideal["peaks_m"][k] for k in m["peaks_m"]}
                m["worst_m"] = target * ideal["worst_m"]
        s = study.verdicts(other)[1]
        assert s.startswith(
            f"Eq. 4.6 {want} the ideal-roller Mecanum wheel's worst peak by a factor 2 "
        )
        assert s.count(" (") and f"{want[:-1]}ment on every motion" in s


def test_the_kappa_and_roundness_sentences_follow_the_numbers(study, kept):
    thesis = _row(kept, f"standard_eta_{study.THESIS_ETA:g}")
    ideal = _row(kept, "mecanum_ideal")
    kappa = ideal["worst_m"] / thesis["worst_m"]
    s = study.verdicts(kept)[2]
    assert f"{study._f(kappa)} with ideal rollers" in s
    assert ("still vibrates less" in s) == (kappa < 1)
    other = copy.deepcopy(kept)
    _scale_peaks(other, "mecanum_ideal", 2.0 / kappa)
    assert "no longer vibrates less" in study.verdicts(other)[2]
    # the roundness threshold: the largest swept η below the ideal-roller Mecanum peak
    std = [r for r in kept["compare"] if r["key"].startswith("standard_")]
    below = [r["eta"] for r in std if r["worst_m"] < ideal["worst_m"]]
    if below and len(below) < len(std):
        assert f"η ≤ {max(below):g} vibrate less" in study.verdicts(kept)[3]
    other = copy.deepcopy(kept)
    _scale_peaks(other, "mecanum_ideal", 1e6)
    assert study.verdicts(other)[3].startswith("Every standard wheel of the sweep vibrates less")


def test_the_slope_sentence_names_the_least_steep_envelope(study, kept):
    key = "excitation_slope_m_per_rad"
    s = study.verdicts(kept)[4]
    least = min(kept["compare"], key=lambda r: r[key])
    assert s.endswith(
        f"the least steep envelope is that of the {least['label']}, {study._um(least[key])} µm/rad."
    )
    other = copy.deepcopy(kept)
    _row(other, "mecanum_ideal")[key] = 1e-3 * least[key]
    s = study.verdicts(other)[4]
    assert f"that of the {_row(other, 'mecanum_ideal')['label']}," in s
    assert "below every standard wheel's of the sweep" in s
    _row(other, "mecanum_ideal")[key] = 1.0
    assert "above every standard wheel's of the sweep" in study.verdicts(other)[4]


def test_the_xi_sentence_groups_by_roller_angle(study, kept):
    s = study.verdicts(kept)[5]
    assert s.startswith("ξ depends on the roller angle only")
    best = max(kept["compare"], key=lambda r: r["xi_mean"])
    assert f"The α = {best['alpha_deg']:g}° wheels transmit best" in s
    other = copy.deepcopy(kept)
    _row(other, "mecanum_ideal")["xi_mean"] = 10.0
    s = study.verdicts(other)[5]
    assert s.startswith("ξ differs within an angle") and "The α = 45° wheels transmit best" in s


def test_the_pareto_sentence_follows_the_front(study, kept):
    s = study.pareto_verdict(kept)
    al = [r["alpha_deg"] for r in kept["pareto"]]
    assert f"α = {study._range(min(al), max(al), '.1f')}°" in s
    dom = study.dominated(kept["pareto"])
    assert ("trace a trade-off front" in s) == (not dom)
    # a strict front (ξ and the peak both falling with w_v): no design is beaten
    front = copy.deepcopy(kept)
    for i, r in enumerate(front["pareto"]):
        r["xi_mean"], r["vibration_smooth_m"] = 1.0 - 0.01 * i, 1e-5 * (1.0 - 0.1 * i)
    assert "they trace a trade-off front" in study.pareto_verdict(front)
    # the last weight's design made worse on both: it is named as beaten
    worse = copy.deepcopy(front)
    last = worse["pareto"][-1]
    last["xi_mean"], last["vibration_smooth_m"] = 0.5, 1.0
    assert f"of w_v = {last['w_vibration']:g} is beaten" in study.pareto_verdict(worse)


def test_the_metric_reproduces_the_kept_thesis_row(study, kept):
    """The study's metric on the standard thesis wheel gives the kept worst-phase peaks of
    every motion (a few seconds: the compile of one `worst_phase_vibration` vmap). The kept
    run was compiled with XLA's default options, this one with the suite's (conftest.py:
    optimisation level 0, the older fusion emitters), which round fused expressions
    differently by a few ulp; the peak is a maximum of continuous functions of those values,
    so it moves by rounding only (observed: a few 1e-15 relative), and 1e-9 leaves room while
    still catching any change to the model or the metric."""
    row = _row(kept, f"standard_eta_{study.THESIS_ETA:g}")
    peaks = np.asarray(
        study.worst_phase_peaks(study.standard(study.THESIS_ETA), study.motion_omegas())
    )
    np.testing.assert_allclose(peaks, list(row["peaks_m"].values()), rtol=1e-9, atol=0)
