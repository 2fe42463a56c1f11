"""Tests of the thesis reproduction report (`atlasjax reproduce`, docs/reproduction.md).

One reduced report runs once per module: every item, at reduced size (`SMALL`: the quick
mode's horizons and steps, small grids). The tests check each item's numbers (against the
thesis, the live independent reference, or recorded values with the tolerance's basis
stated), the sources and quotes of the checks, the generated wording, the schema, the
figures and the CLI.
"""

from __future__ import annotations

import copy
import json
import math
import os
import struct
from pathlib import Path

import numpy as np
import pytest

from atlasjax._reproduce import _chapter2, _chapter3, _chapter4, _common, figures, validate_summary
from atlasjax._reproduce import items as I
from atlasjax._reproduce import report as R
from atlasjax._reproduce.report import run_report, schema_markdown
from atlasjax.cli import main

try:  # works whether or not tests/ is a package
    from . import reference_scipy as ref
except ImportError:
    import reference_scipy as ref

SUBSET = list(I.ITEM_ORDER)
#: Recorded numbers of the reduced run (see `test_chapter_4_sweeps_at_reduced_size`), from
#: `SMALL` with the printed eq. 3.11 profile pinned.
RECORDED: dict = {
    "k10": [0.0804240081, 0.0704551049, 0.0757775894],
    "k11": [0.0621346238, 0.0323720899, 0.0314799648],
    "k12": [0.0737775418, 0.588055644],
    "mount": [-0.339993501, -0.656810655],
    "spread": [0.102091066, 0.0490431423, 0.466102973],
}
#: The reduced size of the default run: the quick mode's 10 s horizons and steps (a 10-s run
#: costs milliseconds; compilation dominates) with small grids. The printed-forcing runs of
#: the full report are checked by `tests/test_simulate.py` and the slow full-mode test here.
SMALL = dict(
    eta_grid=(0.0, 0.2, 0.4485, 0.7, 1.0),
    stiffness_grid=(1e5, 188208.0),
    mount_grid=(2e4, 2e6),
    closure_grid=(0.0, 1e4, 1e5),
    kappa_sets=2,
    kappa_stiffness=(0.0, 188208.0),
    omega_step=1.25,
    elevations_deg=(20.0, 30.0, _common.ORTHONORMAL_ELEVATION, 40.0, 60.0),
    potential_points=30,
)
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
DOCS = Path(__file__).resolve().parents[1] / "docs" / "reproduction.md"


@pytest.fixture(scope="module")
def monkeypatch_module():
    mp = pytest.MonkeyPatch()
    yield mp
    mp.undo()


@pytest.fixture(scope="module")
def report(tmp_path_factory, monkeypatch_module):
    out = tmp_path_factory.mktemp("repro")
    small = I.Context.create(True, **SMALL)
    monkeypatch_module.setattr(R.Context, "create", classmethod(lambda cls, quick: small))
    summary = run_report(out, quick=True, items=SUBSET, progress=False)
    return out, summary


def numbers(summary, item):
    return summary["items"][item]["numbers"]


def png_size(path):
    """(width, height) from the IHDR chunk; asserts the PNG signature."""
    data = Path(path).read_bytes()
    assert data[:8] == PNG_SIGNATURE
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


# ---------------------------------------------------------------- chapter 2
def test_dual_race_peaks_and_the_reading_band(report):
    # docs/model.md F3: Table 2.1 does not say steps or ramps. Recorded values; 1e-5 is far
    # below the effect of the sampling step (1 ms) and above float64 rounding
    n = numbers(report[1], "fig_2_7_dual_race")
    assert n["step_peak_magnitude_error_pct"] == pytest.approx(3.93711, abs=1e-5)
    assert n["linear_peak_magnitude_error_pct"] == pytest.approx(3.59284, abs=1e-5)
    assert n["step_peak_direction_error_deg"] == pytest.approx(3.13312, abs=1e-5)
    assert n["linear_peak_direction_error_deg"] == pytest.approx(3.13504, abs=1e-5)
    assert n["tolerance_pct"] == n["tolerance_deg"] == 0.05  # the printed one-decimal rounding
    checks = {c["id"]: c["agree"] for c in report[1]["items"]["fig_2_7_dual_race"]["checks"]}
    # 3.8 % lies between the readings; 3.2° lies 0.015° above both (beyond the rounding)
    assert checks == {"magnitude_within_readings": True, "direction_within_readings": False}


def test_six_wheel_slip_factor_eq_2_110(report):
    n = numbers(report[1], "six_wheel_slip")
    assert n["slip_factor"] == pytest.approx(0.52, abs=0.005)  # thesis rounds to 2 decimals
    np.testing.assert_allclose(n["slip_ratios"], n["slip_ratios_eq_2_108"], atol=1e-12)
    assert n["jacobian_ls_max_abs_error"] < 1e-12  # eq. 2.107
    assert n["master_slave_slip_factor"] < 1e-12  # eq. 2.109
    np.testing.assert_allclose(n["master_slave_speeds_rad_s"], [1.0] * 6, atol=1e-12)


def test_singularity_closed_forms(report):
    n = numbers(report[1], "singularity_maps")
    assert n["eq_2_48_max_abs_error"] < 1e-12
    assert n["eq_2_127_max_abs_error"] < 1e-10  # |cot³α| ~ 1.3e3 at α = 5°
    assert n["eq_2_132_max_rel_error"] < 1e-12
    assert abs(n["eq_2_48_det_at_0deg"]) < 1e-12 and abs(n["eq_2_48_det_at_90deg"]) < 1e-12
    assert n["eq_2_48_min_abs_det_interior"] > 1e-4
    assert n["eq_2_48_argmax_deg"] == pytest.approx(math.degrees(math.atan(math.sqrt(2))), abs=0.5)
    assert n["eq_2_127_zero_crossings_deg"] == pytest.approx([45.0], abs=0.5)
    assert abs(n["eq_2_127_det_at_45deg"]) < 1e-12
    assert n["eq_2_132_min_abs_det_regular"] > 1e-6


def test_triple_race_collinear_conditions(report):
    n = numbers(report[1], "triple_race_collinear")
    assert n["contact_dirs_max_abs_error"] < 1e-12 and n["induced_dirs_max_abs_error"] < 1e-12
    assert abs(n["det_contact_dirs"]) < 1e-12 and abs(n["det_rows"]) > 0.5
    assert n["collinear_no_slip"] and not n["orthogonal_no_slip"] and not n["atlas_no_slip"]
    assert n["slip_factor_consistent_speeds"] < 1e-9
    assert n["slip_factor_generic_speeds"] > 1e-3


# ---------------------------------------------------------------- chapter 3
def test_perfect_world_linear_harmonic_parabolic(report):
    n = numbers(report[1], "fig_3_3_3_5_perfect_world")
    assert n["omega_slope_max_rel_error"] < 1e-6
    assert n["omega_linearity_max_residual_rad_s"] < 1e-6 * max(map(abs, n["final_omega_rad_s"]))
    assert n["quaternion_max_abs_error"] < 1e-5
    assert n["quaternion_norm_max_error"] < 1e-9
    assert n["platform_position_max_rel_error"] < 1e-6
    np.testing.assert_allclose(
        n["platform_acceleration_m_s2"], n["platform_acceleration_closed_form_m_s2"], rtol=1e-6
    )
    assert n["max_relative_displacement_m"] == 0.0


def test_rigid_peak_grows_with_eta(report):
    n = numbers(report[1], "fig_3_10_peak_vs_eta")
    peaks, depth = np.array(n["peak_displacement_m"]), np.array(n["gap_depth_m"])
    assert n["eta"][0] == 0.0 and peaks[0] == 0.0
    assert np.all(np.diff(peaks) > 0)
    # rigid: ΔR is the vector sum of the three wheel shapes, between Δr and √3 Δr
    assert np.all(peaks[1:] >= depth[1:] * (1 - 1e-3))
    assert np.all(peaks[1:] <= math.sqrt(3) * depth[1:])
    assert n["increasing_steps"] == n["grid_steps"]


# ---------------------------------------------------------------- chapter 4
def test_mecanum_excitation_below_standard(report):
    n = numbers(report[1], "fig_4_4_4_6_excitation")
    for q in ("position", "velocity", "acceleration"):
        assert 0 < n[f"ratio_{q}"] < 0.2
    assert n["sampled_max_rel_error"] < 1e-3
    assert n["mecanum_roller_pass_hz"] > n["standard_roller_pass_hz"]


def test_transfer_ratio_standard_above_mecanum_everywhere(report):
    n = numbers(report[1], "fig_4_7_transmission")
    assert n["min_difference_off_diagonal"] > 0  # strictly higher off ω₁ = ω₂ = ω₃
    assert n["max_abs_difference_diagonal"] < 1e-12  # equal on it
    assert n["worst_standard_minus_best_mecanum"] > -1e-12
    assert n["xi_standard_min"] > n["xi_mecanum_min"]


def test_closure_trend_printed_and_physical_are_opposite(report):
    n = numbers(report[1], "fig_4_8_4_9_natural_frequency")
    assert n["printed_trend_hz_per_n_per_m"] < 0 < n["physical_trend_hz_per_n_per_m"]
    assert np.all(np.diff(n["printed_high_hz"]) < 0)
    assert np.all(np.diff(n["physical_high_hz"]) > 0)
    assert n["fig_4_8_increasing_in_K"] and n["fig_4_8_increasing_in_k"]
    assert n["modal_vs_eq_4_9_max_rel_error"] < 1e-9
    assert n["printed_unstable_with_closure"]
    lo, hi = n["thesis_case_frequencies_hz"]
    assert lo == pytest.approx(22.03, abs=0.01) and hi == pytest.approx(199.5, abs=0.1)


def test_excitation_potential(report):
    n = numbers(report[1], "fig_4_16_4_18_excitation_potential")
    assert 0 < n["eta_crossing_velocity"] < n["eta_crossing_position"] < 0.1
    assert n["mecanum_max_acceleration_m_s2"] < n["standard_min_acceleration_m_s2"]
    assert n["mecanum_position_at_16_m"] < n["standard_position_at_0_4485_m"]
    # r_r = π r_b / (√2 N) at N = 16
    assert n["mecanum_roller_radius_16_m"] == pytest.approx(math.pi * 0.0758 / (16 * 2**0.5))


# ---------------------------------------------------------------- summary, schema, report
def test_summary_json_validates_against_the_documented_schema(report):
    out, summary = report
    on_disk = json.loads((out / "summary.json").read_text())
    assert validate_summary(on_disk) == []
    assert list(on_disk["items"]) == SUBSET
    for rec in on_disk["items"].values():
        flags = [c["agree"] for c in rec["checks"] if c["agree"] != "n/a"]
        assert rec["agreement"] == (all(flags) if flags else "n/a")
        assert rec["thesis_statement"].count("“") >= 1  # a quotation
        assert rec["agreement"] is True or rec["reason"]
    counts = on_disk["agreement_counts"]
    assert sum(counts.values()) == len(SUBSET)


def test_validator_reports_missing_and_undocumented_keys(report):
    bad = copy.deepcopy(report[1])
    n = bad["items"]["six_wheel_slip"]["numbers"]
    del n["slip_factor"]
    n["surprise"] = 1.0
    bad["items"]["fig_4_7_transmission"]["numbers"]["num_points"] = "many"
    bad["items"]["fig_2_7_dual_race"]["checks"][0]["agree"] = "maybe"
    errors = validate_summary(bad)
    assert any("missing key 'slip_factor'" in e for e in errors)
    assert any("undocumented key 'surprise'" in e for e in errors)
    assert any("num_points: expected integer" in e for e in errors)
    assert any("agree: 'maybe'" in e for e in errors)


def test_docs_schema_is_in_sync_with_the_code():
    text = DOCS.read_text()
    begin, end = "<!-- schema:begin -->\n", "\n<!-- schema:end -->"
    block = text[text.index(begin) + len(begin) : text.index(end)]
    assert block == schema_markdown()
    for iid, spec in I.ITEMS.items():
        assert f"`{iid}`" in text
        for key in spec.numbers:
            assert f"`{key}`" in block


def test_report_md_quotes_thesis_and_links_existing_figures(report):
    out, summary = report
    md = (out / "report.md").read_text()
    for iid, rec in summary["items"].items():
        assert rec["title"] in md
        assert rec["figures"], iid
        for f in rec["figures"]:
            assert f"]({f['file']})" in md
            w, h = png_size(out / f["file"])
            assert w >= 500 and h >= 300
            assert (out / f["file"]).stat().st_size > 10_000
    assert "Figure 2.7 (reproduced)" in md and "Figure 4.7 (reproduced)" in md


def test_figure_renders_to_png_without_a_display(tmp_path, monkeypatch):
    import matplotlib

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    ctx = I.Context.create(quick=True)
    result = I.ITEMS["six_wheel_slip"].func(ctx)
    ((name, caption),) = figures.render("six_wheel_slip", result, tmp_path, dpi=100)
    assert matplotlib.get_backend().lower() == "agg"
    w, h = png_size(tmp_path / name)
    assert w == 600 and h > 300  # 6 in at 100 dpi
    assert (tmp_path / name).stat().st_size > 10_000
    assert "2.110" in caption


def test_cli_reproduce_json(tmp_path, capsys):
    rc = main(
        [
            "reproduce",
            "--quick",
            "--out",
            str(tmp_path),
            "--items",
            "six_wheel_slip",
            "--json",
            "--no-progress",
        ]
    )
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert validate_summary(summary) == []
    assert summary["mode"] == "quick" and list(summary["items"]) == ["six_wheel_slip"]
    assert (tmp_path / "report.md").exists() and (tmp_path / "summary.json").exists()


def test_cli_rejects_unknown_item(tmp_path, capsys):
    rc = main(["reproduce", "--out", str(tmp_path), "--items", "fig_9_9", "--no-progress"])
    assert rc == 2
    assert "unknown item" in capsys.readouterr().err


def test_cli_schema_flag(capsys):
    assert main(["reproduce", "--schema"]) == 0
    assert capsys.readouterr().out.strip() == schema_markdown().strip()


def test_helper_process_gives_the_same_records(report, tmp_path):
    # jobs=2 computes the chapter 4 item in a second Python process (at quick size)
    ids = ["six_wheel_slip", "fig_4_4_4_6_excitation"]  # no size-dependent settings
    s = run_report(tmp_path, quick=True, items=ids, progress=False, jobs=2)
    assert validate_summary(s) == []
    assert list(s["items"]) == ids
    for iid in ids:
        assert s["items"][iid]["numbers"] == report[1]["items"][iid]["numbers"]
        for f in s["items"][iid]["figures"]:
            png_size(tmp_path / f["file"])


# ---------------------------------------------------------------- elastic and sweep items
def _checks(summary, item):
    return {c["id"]: c for c in summary["items"][item]["checks"]}


def test_rigid_displacement_matches_the_independent_closed_form(report):
    n = numbers(report[1], "fig_3_6_3_9_rigid_displacement")
    for eta, peak in zip(n["eta"], n["peak_displacement_m"]):
        exact = ref.rigid_excitation_peak(
            ref.orthogonal_normals(), (0.1, 1.2, 0.3), n["duration_s"], dt=1e-3, eta=eta
        )
        # both evaluate the closed-form profile at the same times (every dt = 1 ms): float64
        assert peak == pytest.approx(exact, rel=1e-9)
    assert all(c["agree"] for c in _checks(report[1], "fig_3_6_3_9_rigid_displacement").values())


def test_non_rigid_against_the_live_independent_solution(report):
    rec = report[1]["items"]["fig_3_11_3_13_non_rigid"]
    n = rec["numbers"]
    ex = ref.simulate_exact(ref.orthogonal_normals(), (0.1, 1.2, 0.3), n["duration_s"], C=8500.0)
    # the report computed its reference in the run (same implementation, same sampling)
    assert n["reference_total_peak_m"][1] == pytest.approx(ex["peak_abs_m"], rel=1e-12)
    assert n["reference_elastic_peak_m"][1] == pytest.approx(ex["peak_elastic_m"], rel=1e-12)
    # quick steps (1 ms, 10 substeps): measured 5.1e-4 (total) and 3.5e-3 (elastic)
    assert max(n["total_rel_difference"]) < 1e-3
    assert max(n["elastic_rel_difference"]) < 7e-3
    c = _checks(report[1], "fig_3_11_3_13_non_rigid")
    assert c["independent_total"]["agree"] and c["independent_elastic"]["agree"]
    assert c["independent_rigid_mount"]["agree"]
    # the thesis' “orders of magnitude lower” fails for both quantities, and the words say so
    assert c["orders_total"]["agree"] is False and c["orders_elastic"]["agree"] is False
    assert "holds for neither here" in rec["reason"]
    # quick mode skips the printed forcing: its reference checks are "n/a", not counted
    assert n["eq_3_3_total_peak_m"] is None
    assert c["prototype_total_printed_forcing"]["source"] == "reference"
    assert c["prototype_total_printed_forcing"]["agree"] == "n/a"
    # the rigid-mount elastic part: the overdamped estimate M_s Δv / C explains it
    assert n["rigid_mount_elastic_peak_m"][1] == pytest.approx(
        n["estimate_rigid_mount_elastic_m"][0], rel=0.05
    )  # measured 2 %: the estimate ignores the mount's 50 N s/m and the sampling


def test_coupled_vs_vector_sum_against_reference_and_prototype(report):
    n = numbers(report[1], "coupled_vs_vector_sum")
    c = _checks(report[1], "coupled_vs_vector_sum")
    assert all(x["agree"] for x in c.values()), c
    assert n["reference_max_rel_difference"] < 1e-9  # same sample times: float64 rounding
    # the prototype's table, quoted to 2 decimals in mm (±0.005 mm)
    np.testing.assert_allclose(
        n["ours_at_prototype_thesis_peak_m"], n["prototype_thesis_peak_m"], atol=0.005e-3
    )
    np.testing.assert_allclose(
        n["ours_at_prototype_coupled_peak_m"], n["prototype_coupled_peak_m"], atol=0.005e-3
    )
    assert n["orthonormal_max_rel_difference"] < 1e-9
    assert c["prototype_table"]["source"] == "reference"


def test_chapter_4_sweeps_at_reduced_size(report):
    s = report[1]
    n10 = numbers(s, "fig_4_10_4_11_peak_vs_stiffness")
    n12 = numbers(s, "eq_4_12_kappa_sweep")
    n13 = numbers(s, "fig_4_12_4_15_mount_closure")
    # recorded values of this reduced run (float64, deterministic fast path); 1e-6 relative
    # admits the run-to-run rounding of XLA:CPU reductions and nothing a model change gives
    got = {
        "k10": n10["fig_4_10_kappa_total"],
        "k11": n10["fig_4_11_kappa_total"],
        "k12": [n12["kappa_total_min"], n12["kappa_total_max"]],
        "mount": [
            n13["mount_relative_change_standard_total"],
            n13["mount_relative_change_standard_elastic"],
        ],
        "spread": n13["closure_small_relative_spread"],
    }
    for key, want in RECORDED.items():
        np.testing.assert_allclose(got[key], want, rtol=1e-6, err_msg=key)
    assert n10["contact_stiffness_n_per_m"][0] == 0.0  # K = 0 is the rigid sphere (F6)


# ---------------------------------------------------------------- sources, quotes, wording
def _norm(text: str) -> str:
    """Letters and digits only, LaTeX and Unicode spellings mapped to one form."""
    t = text.lower()
    for a, b in (
        ("κ", "kappa"), ("η", "eta"), ("θ", "theta"), ("α", "alpha"), ("ω", "omega"),
        ("≠", "neq"), ("±", "pm"), ("°", "circ"), ("′", "prime"), ("ᵢ", "i"), ("%", ""),
        ("-\n", ""),
    ):  # fmt: skip
        t = t.replace(a, b)
    return "".join(ch for ch in t if ch.isalnum())


def _numbers_in(x):
    if isinstance(x, bool):
        return []
    if isinstance(x, (int, float)):
        return [x]
    if isinstance(x, list):
        return [v for y in x for v in _numbers_in(y)]
    return []


def test_every_check_names_its_source_and_thesis_values_are_quoted(report):
    for iid, rec in report[1]["items"].items():
        for c in rec["checks"]:
            assert c["source"] in ("thesis", "reference", "independent", "identity"), iid
            if c["tolerance"] is not None:
                assert c["basis"], (iid, c["id"])
            if c["source"] == "reference":
                assert c["origin"] and "/work/shared" not in c["origin"], (iid, c["id"])
                assert "NOTES" not in c["origin"]
            if c["source"] != "thesis":
                continue
            for v in _numbers_in(c["expected"]):
                assert f"{v:g}" in c["quote"], (iid, c["id"], v)


#: The one way the thesis-quote test finds the thesis: the path of its plain text
#: (docs/testing.md, "The thesis-quote test").
THESIS_TEXT_VAR = "ATLASJAX_THESIS_TEXT"


@pytest.fixture
def thesis_text() -> str:
    """The thesis as plain text, read from the file `ATLASJAX_THESIS_TEXT` names; skips
    the test, saying why, when the variable is unset or names no file (before the
    report is built)."""
    path = os.environ.get(THESIS_TEXT_VAR)
    if not path:
        pytest.skip(
            f"{THESIS_TEXT_VAR} is not set: set it to the path of the thesis as plain text "
            "to check the quotes (docs/testing.md)"
        )
    if not Path(path).is_file():
        pytest.skip(f"{THESIS_TEXT_VAR}={path} names no file (docs/testing.md)")
    return Path(path).read_text()


def test_every_thesis_quote_is_in_the_thesis_text(thesis_text, report):
    seed = _norm(thesis_text)
    missing = [
        (iid, c["id"], c["quote"])
        for iid, rec in report[1]["items"].items()
        for c in rec["checks"]
        if c["source"] == "thesis" and _norm(c["quote"]) not in seed
    ]
    assert not missing


def test_identity_checks_are_shown_but_not_counted(report):
    s = report[1]
    ident = {
        (iid, c["id"]) for iid, r in s["items"].items() for c in r["checks"]
        if c["source"] == "identity"
    }  # fmt: skip
    assert {
        ("six_wheel_slip", "eq_2_109"),
        ("triple_race_collinear", "eq_2_99_2_100"),
        ("fig_3_3_3_5_perfect_world", "no_relative_motion"),
        ("fig_3_10_peak_vs_eta", "round_wheel"),
        ("fig_4_4_4_6_excitation", "higher_frequency"),
    } <= ident
    assert sum(s["check_counts"]["identity"].values()) == len(ident)
    rec = copy.deepcopy(s["items"]["six_wheel_slip"]["checks"])
    rec[-1]["agree"] = False  # a failing identity check does not change the verdict
    assert _common._overall(rec) is True


def test_default_closure_sign_disagrees_with_the_thesis(report):
    rec = report[1]["items"]["fig_4_8_4_9_natural_frequency"]
    c = {x["id"]: x for x in rec["checks"]}
    assert c["fig_4_9_physical"]["agree"] is False and c["fig_4_9_printed"]["agree"] is True
    assert rec["agreement"] is False
    assert "disagrees with the thesis' claim" in rec["reason"]


def test_wording_follows_the_numbers(report):
    s = report[1]
    # Figs. 3.11-3.13: flip the total peaks below a tenth of the rigid one
    n = copy.deepcopy(numbers(s, "fig_3_11_3_13_non_rigid"))
    assert "holds for neither here" in _chapter3.nonrigid_reason(n)
    n["total_peak_m"] = [0.01 * x for x in n["total_peak_m"]]
    assert "holds for the total displacement only" in _chapter3.nonrigid_reason(n)
    n["elastic_peak_m"] = [0.01 * x for x in n["elastic_peak_m"]]
    assert "holds for both here" in _chapter3.nonrigid_reason(n)
    # Fig. 4.12: the sign of the mount trend
    n = copy.deepcopy(numbers(s, "fig_4_12_4_15_mount_closure"))
    before = _chapter4.mount_closure_reason(n)
    n["mount_relative_change_standard_total"] *= -1
    n["mount_relative_change_standard_elastic"] *= -1
    assert _chapter4.mount_closure_reason(n) != before
    for word in ("grows with k", "falls as k grows"):
        assert (word in before) != (word in _chapter4.mount_closure_reason(n))
    # Figs. 4.10-4.11: the reduction of the total
    n = copy.deepcopy(numbers(s, "fig_4_10_4_11_peak_vs_stiffness"))
    assert "holds for the elastic part only" in _chapter4.stiffness_reason(n)
    n["fig_4_10_standard_total_over_rigid"] = [0.1] * len(n["fig_4_10_standard_total_over_rigid"])
    assert "holds for both" in _chapter4.stiffness_reason(n)
    # Fig. 4.9: the default sign's trend
    n = copy.deepcopy(numbers(s, "fig_4_8_4_9_natural_frequency"))
    assert "disagrees with" in _chapter4.closure_sign_reason(n)
    n["physical_trend_hz_per_n_per_m"] = -abs(n["physical_trend_hz_per_n_per_m"])
    flipped = _chapter4.closure_sign_reason(n)
    assert "so the default model agrees with" in flipped and "disagrees" not in flipped
    # Fig. 2.7: a thesis value outside the band of the readings
    n = copy.deepcopy(numbers(s, "fig_2_7_dual_race"))
    assert "3.8 %; the thesis value lies between" in _chapter2.fig_2_7_reason(n)
    n["thesis_peak_magnitude_error_pct"] = 4.5
    assert "4.5 %; the thesis value lies 0.51 % outside" in _chapter2.fig_2_7_reason(n)
    assert _chapter2.fig_2_7_checks(n)[0]["agree"] is False


def test_no_product_name_mentions_a_tracker_number():
    for iid in I.ITEM_ORDER:
        assert "issue" not in iid
    root = Path(I.__file__).parent
    assert not [p.name for p in root.glob("*.py") if "issue" in p.name]


@pytest.mark.slow
def test_vmapped_runner_matches_the_loop():
    import atlasjax as aj

    ps = [
        aj.thesis_orthogonal_params(eta=e, rigid_contact=True, rigid_mount=True)
        for e in (0.2, 0.4485, 0.7)
    ]
    drive = aj.constant_speed_drive((0.1, 1.2, 0.3))
    loop = I.SimRunner(None).run(ps, drive, 2.0, dt=1e-3, substeps=2)
    vm = I.SimRunner(2).run(ps, drive, 2.0, dt=1e-3, substeps=2)
    for a, b in zip(loop, vm):
        assert float(a.peak_displacement_m) == pytest.approx(
            float(b.peak_displacement_m), rel=1e-12
        )


@pytest.mark.slow
def test_full_mode_non_rigid_within_its_measured_tolerance(tmp_path):
    # full mode runs the printed eq. 3.3 forcing (excitation_form="eq_3_3") too
    s = run_report(tmp_path, quick=False, items=["fig_3_11_3_13_non_rigid"], progress=False)
    assert validate_summary(s) == []
    c = _checks(s, "fig_3_11_3_13_non_rigid")
    for cid in (
        "independent_total",
        "independent_elastic",
        "prototype_total_printed_forcing",
        "prototype_elastic_printed_forcing",
    ):
        assert c[cid]["agree"] is True, cid
    n = numbers(s, "fig_3_11_3_13_non_rigid")
    assert n["eq_3_3_total_peak_m"][1] == pytest.approx(0.7172e-3, rel=1e-4)
    # the kinematic (default) form keeps the gap-edge impulses: a larger elastic part
    assert n["elastic_peak_m"][1] > 2 * n["eq_3_3_elastic_peak_m"][1]


# ---------------------------------------------------------------- roller geometry
def test_roller_geometry_item(report):
    """The printed profile against the roller-level envelope (docs/model.md F19)."""
    rec = report[1]["items"]["roller_geometry_vs_printed_profile"]
    n = rec["numbers"]
    # the envelope's cusp is eq. 3.6's depth (two formulas, float64 rounding)
    assert n["cusp_depth_m"] == pytest.approx(n["gap_depth_eq_3_6_m"], rel=1e-12)
    assert n["gap_depth_eq_3_6_m"] == pytest.approx(4.0733833e-4, rel=1e-6)
    # rollers never lift the sphere above r_b; the printed bump does, by Δr
    assert n["max_excursion_above_rim_m"] <= 0.0
    assert n["printed_bump_m"] == pytest.approx(n["gap_depth_eq_3_6_m"], rel=1e-6)
    # the cusp slope is ≈ 2/π of the printed k Δr (small-angle closed forms; the gap half
    # angle 0.1 rad makes the exact ratio differ from 2/π by ~(θ_s/2)² ≈ 1 %)
    ratio = n["slope_geometric_m_per_rad"] / n["slope_printed_m_per_rad"]
    assert ratio == pytest.approx(2 / np.pi, rel=0.02)
    # rigid Atlas 40° (measured 1.65-2.55×): the printed profile moves the sphere far more
    assert min(n["atlas_p2p_ratio"]) > 1.4
    assert n["atlas_peak_printed_m"] > 1.2 * n["atlas_peak_geometric_m"]
    # Fig. 3.10's trend holds with the envelope, which stays below the printed peaks
    pg, pp = np.array(n["peak_geometric_m"]), np.array(n["peak_printed_m"])
    assert pg[0] == 0.0 and np.all(np.diff(pg) > 0)
    assert np.all(pg[1:-1] < pp[1:-1])
    checks = {c["id"]: (c["source"], c["agree"]) for c in rec["checks"]}
    assert checks == {
        "cusp_depth_is_eq_3_6": ("independent", True),
        "envelope_never_above_rim": ("identity", True),
        "monotonic_in_eta_with_the_envelope": ("thesis", True),
    }
    assert "holds with the envelope" in rec["explanation"]
