"""Tests of the thesis reproduction report (`atlasjax reproduce`, docs/reproduction.md).

A reduced report (quick mode, the items that need no elastic simulation) runs once per module;
the tests check its summary.json against the thesis statements with stated tolerances, the
schema, the figures and the CLI. The elastic items are checked against the independent scipy
reference in the `slow` tests.
"""

from __future__ import annotations

import copy
import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest

from atlasjax._reproduce import figures, run_report, validate_summary
from atlasjax._reproduce import items as I
from atlasjax._reproduce.report import schema_markdown
from atlasjax.cli import main

try:  # works whether or not tests/ is a package
    from . import reference_scipy as ref
except ImportError:
    import reference_scipy as ref

SUBSET = [
    "fig_2_7_dual_race",
    "singularity_maps",
    "six_wheel_slip",
    "triple_race_collinear",
    "fig_3_3_3_5_perfect_world",
    "fig_3_10_peak_vs_eta",
    "fig_4_4_4_6_excitation",
    "fig_4_7_transmission",
    "fig_4_8_4_9_natural_frequency",
    "fig_4_16_4_18_excitation_potential",
]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
DOCS = Path(__file__).resolve().parents[1] / "docs" / "reproduction.md"


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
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
def test_dual_race_peaks_within_a_few_tenths_of_the_thesis(report):
    # NOTES item 3: Table 2.1 does not say steps or ramps; expect a few tenths, not digits.
    n = numbers(report[1], "fig_2_7_dual_race")
    for interp in ("step", "linear"):
        assert n[f"{interp}_peak_magnitude_error_pct"] == pytest.approx(3.8, abs=0.3)
        assert n[f"{interp}_peak_direction_error_deg"] == pytest.approx(3.2, abs=0.3)
    # the two readings of the table differ, so the item is not insensitive to it
    assert abs(n["step_peak_magnitude_error_pct"] - n["linear_peak_magnitude_error_pct"]) > 0.1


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
    # jobs=2 computes the chapter 4 item in a second Python process
    ids = ["six_wheel_slip", "fig_4_7_transmission"]
    s = run_report(tmp_path, quick=True, items=ids, progress=False, jobs=2)
    assert validate_summary(s) == []
    assert list(s["items"]) == ids
    for iid in ids:
        assert s["items"][iid]["numbers"] == report[1]["items"][iid]["numbers"]
        for f in s["items"][iid]["figures"]:
            png_size(tmp_path / f["file"])


# ---------------------------------------------------------------- slow: elastic items
@pytest.mark.slow
def test_non_rigid_elastic_part_matches_the_scipy_reference(tmp_path):
    s = run_report(tmp_path, quick=True, items=["fig_3_11_3_13_non_rigid"], progress=False)
    assert validate_summary(s) == []
    n = numbers(s, "fig_3_11_3_13_non_rigid")
    assert n["eq_3_3_total_peak_m"] is None  # quick mode skips the printed-forcing runs
    N = ref.orthogonal_normals()
    for i, C in enumerate(n["damping_n_s_per_m"]):
        ex = ref.simulate_exact(N, (0.1, 1.2, 0.3), 10.0, C=C)
        # quick mode: 1 ms steps; the peak converges as dt² (5e-5 at dt = 1e-3 on the total)
        assert n["total_peak_m"][i] == pytest.approx(ex["peak_abs_m"], rel=1e-3)
        assert n["elastic_peak_m"][i] == pytest.approx(ex["peak_elastic_m"], rel=2e-2)
    ex = ref.simulate_exact(N, (0.1, 1.2, 0.3), 10.0, C=8500.0, rigid_mount=True)
    assert n["rigid_mount_elastic_peak_m"][1] == pytest.approx(ex["peak_elastic_m"], rel=2e-2)
    ex = ref.simulate_exact(N, (0.1, 1.2, 0.3), 10.0, C=8500.0)
    # the quoted reference values (4 digits) are those of the independent implementation
    assert n["scipy_reference_elastic_peak_c8500_m"] == pytest.approx(
        ex["peak_elastic_m"], rel=2e-3
    )
    assert n["scipy_reference_total_peak_c8500_m"] == pytest.approx(ex["peak_abs_m"], rel=2e-4)
    # the overdamped rigid-mount estimate M_s Δv / C explains the rigid-mount value
    assert n["rigid_mount_elastic_peak_m"][1] == pytest.approx(
        n["estimate_rigid_mount_elastic_m"][0], rel=0.05
    )


@pytest.mark.slow
def test_printed_forcing_reproduces_the_notes_prototype(tmp_path):
    # full mode runs the printed eq. 3.3 forcing (excitation_form="eq_3_3")
    s = run_report(tmp_path, quick=False, items=["fig_3_11_3_13_non_rigid"], progress=False)
    assert validate_summary(s) == []
    n = numbers(s, "fig_3_11_3_13_non_rigid")
    assert n["eq_3_3_total_peak_m"][1] == pytest.approx(0.7172e-3, rel=1e-4)
    # NOTES quotes 2 significant digits: 0.018 / 0.009 / 0.005 mm
    np.testing.assert_allclose(
        n["eq_3_3_rigid_mount_elastic_peak_m"], [18e-6, 9e-6, 5e-6], atol=0.5e-6
    )
    # the kinematic (default) form keeps the gap-edge impulses: a larger elastic part
    assert n["elastic_peak_m"][1] > 2 * n["eq_3_3_elastic_peak_m"][1]
    assert s["items"]["fig_3_11_3_13_non_rigid"]["checks"][-1]["agree"] is True


@pytest.mark.slow
def test_issue_7_matches_notes_item_13(tmp_path):
    s = run_report(tmp_path, quick=True, items=["issue_7_thesis_vs_coupled"], progress=False)
    n = numbers(s, "issue_7_thesis_vs_coupled")
    np.testing.assert_allclose(
        n["ours_at_notes_thesis_peak_m"], n["notes_thesis_peak_m"], atol=0.005e-3
    )
    np.testing.assert_allclose(
        n["ours_at_notes_coupled_peak_m"], n["notes_coupled_peak_m"], atol=0.005e-3
    )
    assert n["orthonormal_max_rel_difference"] < 1e-9
    for e in n["notes_elevation_deg"]:
        i = n["elevation_deg"].index(e)
        N = ref.atlas_normals(math.radians(e))
        for model, key in (("thesis", "thesis_peak_m"), ("coupled", "coupled_peak_m")):
            exact = ref.rigid_excitation_peak(N, (0.1, 1.2, 0.9), 10.0, dt=1e-4, model=model)
            assert n[key][i] == pytest.approx(exact, rel=2e-3)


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
