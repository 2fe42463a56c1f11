"""The layout study (optimize/layout_study.py): every wheel free, the wheel count and the wheel
type as outer choices. Checks its candidates' design spaces, its ranking rule and its computed
sentences on synthetic figures, and that the kept run's quote equals its rendering and
follows from the kept numbers."""

import copy
import json
import tomllib
from pathlib import Path

import pytest

import atlasjax as aj

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def study(load_script):
    return load_script("optimize/layout_study.py")


@pytest.mark.parametrize(("wheel_type", "n"), [("standard", 4), ("mecanum", 3)])
def test_the_two_stages_tie_then_free_every_wheel(study, wheel_type, n):
    ring = study.ring_config(wheel_type, n)
    config = aj.config.resolve(json.loads(json.dumps(ring)))
    p = config.params
    assert p.num_wheels == n and p.shape.kind == wheel_type
    # Mecanum wheels run the ideal rollers' envelope, not eq. 4.6 (docs/model.md F21)
    assert p.shape.form == ("geometric" if wheel_type == "standard" else "mecanum_geometric")
    assert p.vibration_model == "coupled" and float(p.gravity[2]) == -9.81
    flagship = aj.optimize.FLAGSHIP["optimize"]
    for table in ("objective", "duty_cycle", "bounds", "variables"):  # the flagship's own
        assert ring["optimize"][table] == flagship[table]
    assert ring["optimize"]["optimizer"]["num_starts"] == 4
    # stage 2 from a written-out design (here the ring itself, with K and C on their
    # bounds to round-off, as a tied optimum leaves them): every variable per wheel
    design = aj.config.dumps_toml(
        {"preset": "atlas", **_params_dict(p, contact=(1e5 * (1 - 1e-15), 1999.9999999999998))}
    )
    stage2 = study.per_wheel_config(tomllib.loads(design), wheel_type, n, steps=7)
    plat = stage2["platform"]
    assert all(1e5 < k < 1e5 * (1 + 2e-6) for k in plat["contact_stiffness_n_per_m"])
    assert all(2000 < c < 2000 * (1 + 2e-6) for c in plat["contact_damping_n_s_per_m"])
    assert stage2["optimize"]["optimizer"]["num_starts"] == 1
    assert stage2["optimize"]["optimizer"]["steps"] == 7
    if wheel_type == "standard":  # the study as built (Mecanum's build costs 18 s more)
        problem, opt, _ = aj.optimize.build_study(aj.config.resolve(stage2))
        names = problem.space.names
        assert len(names) == 5 * n  # azimuth, elevation, tilt, K and C of every wheel
        assert all("," not in name for name in names)  # none tied
        assert opt.method == flagship["optimizer"]["method"]
    with pytest.raises(ValueError, match="at least 3 wheels"):
        study.ring_config(wheel_type, 2)
    with pytest.raises(ValueError, match="unknown wheel type"):
        study.ring_config("omni", n)


def _params_dict(p, contact):
    from atlasjax._config.platform import params_to_dict

    d = params_to_dict(p)
    n = p.num_wheels
    d["platform"]["contact_stiffness_n_per_m"] = [contact[0]] * n
    d["platform"]["contact_damping_n_s_per_m"] = [contact[1]] * n
    d["drive"] = {"mode": "speed", "constant": [0.0] * n}
    return d


def _cand(
    label, peak, start, *, tied=None, sound=True, bounds=(), reason="converged: projected gradient"
):
    tied = peak if tied is None else tied
    n, t = label.split()
    return {
        "label": label,
        "wheel_type": t,
        "num_wheels": int(n),
        "optimum": {
            "worst_phase_peak_m": [peak, 0.5 * peak, 0.9 * peak],
            "worst_motion_peak_m": peak,
        },
        "start": {"worst_phase_peak_m": [start] * 3, "worst_motion_peak_m": start},
        "tied": {"worst_phase_peak_m": [tied] * 3, "worst_motion_peak_m": tied},
        "feasible": True,
        "held_out_worse": [] if sound else [[0.0, 1.0, 0.0]],
        "active_bounds": list(bounds),
        "stopping": {"reason": reason, "step": 40},
        "xi_min": 0.99,
        "isotropy": 1.001,
        "slip_margin_min_n": 12.5,
    }


def test_the_ranking_puts_sound_designs_first_then_the_lowest_peak(study):
    a = _cand("3 standard", 6e-4, 1e-3)
    b = _cand("5 standard", 4e-4, 9e-4)
    c = _cand("4 mecanum", 2e-4, 5e-4, sound=False)  # the lowest peak, worse on held-out
    ranked = study.rank([a, b, c])
    assert [r["label"] for r in ranked] == ["5 standard", "3 standard", "4 mecanum"]
    c2 = copy.deepcopy(c)
    c2["held_out_worse"] = []
    c2["feasible"] = False  # infeasible: also after the sound ones
    assert study.rank([c2, a])[0]["label"] == "3 standard"


def test_the_verdict_is_computed_from_the_figures(study):
    bound = {
        "name": "contact_stiffness[1]",
        "kind": "contact_stiffness",
        "side": "lower",
        "binding": True,
        "relax_gain": 0.0123,
        "relax_step": "÷1.1",
    }
    ranked = study.rank(
        [
            _cand("3 standard", 6e-4, 1e-3, tied=6.6e-4),
            _cand("5 standard", 4e-4, 9e-4, tied=5e-4, bounds=[bound]),
        ]
    )
    text = " ".join(study.sentences(ranked, ["yaw", "roll", "pitch"]))
    assert "The layout with 5 standard wheels wins" in text
    assert "0.4000 mm (yaw sets it), against 0.9000 mm at its own start (-55.6 %)" in text
    assert "the winner is 33.3 % lower" in text
    assert (
        "Untying its wheels bought 20.0 % on the winner (its tied optimum peaks at 0.5000" in text
    )
    assert "over all candidates, 9.1 % to 20.0 %." in text
    assert "Against the best three-wheel standard layout (0.6000 mm)" in text
    assert "1 variable(s) sit on binding bounds (contact_stiffness)" in text
    assert "by 0.0123 to first order, if contact_stiffness[1]'s lower bound" in text
    assert "Every candidate's run converged by the stopping rule." in text
    capped = study.rank([_cand("3 standard", 6e-4, 1e-3, reason="max_steps")])
    assert "1 candidate run(s) ended at the step cap: 3 standard." in " ".join(
        study.sentences(capped, ["yaw", "roll", "pitch"])
    )
    unsound = study.rank([_cand("3 standard", 6e-4, 1e-3, sound=False)])
    assert " ".join(study.sentences(unsound, ["yaw", "roll", "pitch"])).startswith(
        "No candidate is sound"
    )


def test_the_kept_study_is_quoted_exactly_and_its_verdict_follows_from_its_numbers(study):
    kept = json.loads((ROOT / "optimize" / "layout_study.json").read_text())
    text = (ROOT / "optimize" / "README.md").read_text()
    a = text.index(study.BEGIN) + len(study.BEGIN)
    b = text.index(study.END)
    assert text[a:b].strip() == study.render(kept).strip()
    cands = kept["candidates"]
    # the default study: both wheel types, three to six wheels; a candidate not run is
    # named in the quote
    grid = {(t, n) for t in ("standard", "mecanum") for n in (3, 4, 5, 6)}
    have = {(c["wheel_type"], c["num_wheels"]) for c in cands}
    assert have <= grid and len(have) >= 6
    for t, n in sorted(grid - have):
        assert f"{n} {t}" in study.missing(kept) and f"{n} {t}" in text[a:b]
    assert [c["label"] for c in study.rank(cands)] == [c["label"] for c in cands]
    check = kept.get("mujoco_check")
    assert check is not None, "the kept study carries its MuJoCo check"
    best_standard = next(c for c in cands if c["wheel_type"] == "standard")
    assert check["candidate"] == best_standard["label"]
    for m in check["motions"].values():  # each verdict follows from its own numbers
        assert m["confirmed"] == (abs(m["relative_difference"]) <= check["tolerance"])
    assert check["all_confirmed"] == all(m["confirmed"] for m in check["motions"].values())
    for c in cands:  # the ranking figure is the worst over the duty motions
        assert c["optimum"]["worst_motion_peak_m"] == max(c["optimum"]["worst_phase_peak_m"])
        assert c["start"]["worst_motion_peak_m"] == max(c["start"]["worst_phase_peak_m"])


def test_the_mujoco_check_is_stated_from_its_numbers(study):
    check = {
        "candidate": "4 standard",
        "preload_n": 250.0,
        "settle_s": 0.55,
        "t_end_s": 1.55,
        "tolerance": 0.1,
        "all_confirmed": False,
        "wall_s": 55.0,
        "motions": {
            "yaw": {
                "ratio_mujoco": 0.924,
                "ratio_atlasjax": 0.870,
                "ratio_as_given": 0.79,
                "relative_difference": 0.062,
                "confirmed": True,
            },
            "pitch": {
                "ratio_mujoco": 1.243,
                "ratio_atlasjax": 1.120,
                "ratio_as_given": 0.73,
                "relative_difference": 0.110,
                "confirmed": False,
            },
        },
    }
    text = " ".join(study.check_sentences(check))
    assert "yaw 0.924× against 0.870× (+6.2 %, confirmed)" in text
    assert "pitch 1.243× against 1.120× (+11.0 %, not confirmed)" in text
    assert "Not every motion is confirmed within 10 %." in text
    assert "MuJoCo finds the design worse than its start on yaw" in text
    assert "predicts 0.790×, 0.730×" in text
    assert study.check_sentences(None)[0].startswith("No MuJoCo check")
