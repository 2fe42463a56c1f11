"""MuJoCo against atlasjax on short runs: the geometric envelope (rigid contact and mount)
reproduces the roller-level model's displacement, and MuJoCo's mean rate is J ω (eq. 2.15);
the report's verdict sentence follows the number."""

import math

import numpy as np
import pytest

import atlasjax as aj
from atlasjax._export.mjcf import mjcf_info
from atlasjax._validate import TARGETS, verdict
from atlasjax._validate._atlasjax import run_atlasjax
from atlasjax._validate._cases import RIGID, with_profile
from atlasjax._validate._compare import compare, rate_metrics
from atlasjax._validate._mujoco import geometric_radius, run_mujoco

pytest.importorskip("mujoco")

T_END = 1.5
DT = 2.0e-4


@pytest.fixture(scope="module")
def atlas_runs():
    p = with_profile(aj.thesis_atlas_params(elevation_deg=40.0, **RIGID), "geometric")
    w = np.array([1.0, math.sqrt(2.0), math.pi / 2.0])
    info = mjcf_info(p, timestep=DT)
    mj = run_mujoco(p, w, T_END, timestep=DT)
    return p, w, info, mj


def test_mujoco_follows_the_sharp_corner_geometry(atlas_runs):
    """Independent of the simulator: the quasi-static rigid displacement [R̂]⁻ᵀ (r_b − r_w)
    with the corner geometry (eq. 3.6 at the gap centre) matches MuJoCo's trace."""
    p, w, info, mj = atlas_runs
    rw = geometric_radius(14.0, 0.4485, 0.0758, 1.22, mj.wheel_angles)
    x = (0.0758 - rw) @ np.linalg.inv(np.asarray(p.layout.contact_dirs)).T
    c = compare(mj.t, mj.position, mj.t, x)
    assert abs(c["peak_error_pct"]) < TARGETS["peak_displacement_error_pct"]
    assert np.max(np.abs(c["p2p_axis_error_pct"])) < TARGETS["p2p_displacement_error_pct"]
    assert np.max(c["rms_difference_m"]) < 0.02 * float(info.depth[0])


def test_atlasjax_geometric_profile_meets_the_targets(atlas_runs):
    p, w, info, mj = atlas_runs
    if p.shape.profile != "geometric":
        pytest.skip("this atlasjax has no geometric profile")
    res = run_atlasjax(p, w, info.reference_angles, T_END, DT)
    c = compare(mj.t, mj.position + res.displacement[0], res.t, res.displacement)
    assert abs(c["peak_error_pct"]) <= TARGETS["peak_displacement_error_pct"]
    assert abs(c["p2p_worst_error_pct"]) <= TARGETS["p2p_displacement_error_pct"]
    r = rate_metrics(mj.omega, np.broadcast_to(res.omega_kinematic[0], mj.omega.shape))
    assert r["mean_rate_error_pct"] <= TARGETS["mean_rate_error_pct"]
    # MuJoCo's wheels really turn at the commanded speeds (velocity servos)
    np.testing.assert_allclose(np.mean(mj.wheel_speeds, 0), w, rtol=1e-4)


def test_printed_profile_is_far_from_mujoco(atlas_runs):
    """The printed eq. 3.11 (a dip, then a bump above r_b) overshoots MuJoCo's
    peak-to-peak by far more than the target: the comparison can fail."""
    p, w, info, mj = atlas_runs
    q = with_profile(p, "thesis")
    res = run_atlasjax(q, w, info.reference_angles, T_END, DT)
    c = compare(mj.t, mj.position, res.t, res.displacement)
    assert abs(c["p2p_worst_error_pct"]) > 10 * TARGETS["p2p_displacement_error_pct"]


def test_verdict_sentence_follows_the_number():
    ok, s = verdict("peak", 1.2, 3.0)
    bad, t = verdict("peak", -3.2, 3.0)
    assert ok and not bad
    assert "+1.2 %" in s and "meets" in s and "NOT" not in s
    assert "-3.2 %" in t and "does NOT meet" in t
    assert not verdict("peak", float("nan"), 3.0)[0]


def test_four_wheels_need_the_rolling_inertia():
    """Four wheels on compliant mounts (the validation case, 1 s): with the rolling added
    mass atlasjax meets the displacement targets against MuJoCo; without it the lateral
    peak-to-peak falls short by more than the target (docs/model.md F20)."""
    from atlasjax._validate._cases import NO_ROLLING_INERTIA, build_cases

    case = next(c for c in build_cases(quick=True) if c.name.startswith("four"))
    t_end = 1.0
    info = mjcf_info(case.params, timestep=DT, **case.extra)
    mj = run_mujoco(case.params, case.wheel_speeds, t_end, timestep=DT, **case.extra)
    errs = {}
    for prof in ("geometric", NO_ROLLING_INERTIA):
        res = run_atlasjax(
            with_profile(case.params, prof), case.wheel_speeds, info.reference_angles, t_end, DT
        )
        c = compare(mj.t, mj.position + res.displacement[0], res.t, res.displacement)
        errs[prof] = (c["peak_error_pct"], c["p2p_worst_error_pct"])
    peak, p2p = errs["geometric"]
    assert abs(peak) <= TARGETS["peak_displacement_error_pct"]
    assert abs(p2p) <= TARGETS["p2p_displacement_error_pct"]
    assert abs(errs[NO_ROLLING_INERTIA][1]) > TARGETS["p2p_displacement_error_pct"]
    assert abs(errs[NO_ROLLING_INERTIA][1]) > 2.0 * abs(p2p)


def test_ideal_mecanum_rollers_meet_the_targets_and_eq_4_6_does_not():
    """Mecanum wheels whose rollers are the ideal profile of docs/model.md F21, exported as
    meshes and run in MuJoCo (1 s): atlasjax's geometric Mecanum envelope meets the
    displacement and rate targets. Eq. 4.6 against the same rollers (both measured from the
    roller middle) has nearly the same swing (2 Δr = 66 µm against the 68 µm depth) but a
    sine for a cusp: it misses the worst-axis peak-to-peak by more than twice the target and
    its traces differ by over ten times as much, so the comparison can fail."""
    from atlasjax._validate._cases import build_cases, is_target

    case = next(c for c in build_cases(quick=True) if c.name == "mecanum40_ideal_s1")
    assert case.profiles == ("geometric",) and is_target("mecanum", "geometric")
    assert not is_target("mecanum", "mecanum") and not is_target("mecanum", "thesis")
    t_end = 1.0  # 1.0 s: about 40 roller hand-overs per wheel at these speeds
    info = mjcf_info(case.params, timestep=DT)
    mj = run_mujoco(case.params, case.wheel_speeds, t_end, timestep=DT)
    res = run_atlasjax(case.params, case.wheel_speeds, info.reference_angles, t_end, DT)
    np.testing.assert_allclose(res.displacement[0], 0.0, atol=1e-15)  # on roller middles
    c = compare(mj.t, mj.position, res.t, res.displacement)
    assert abs(c["peak_error_pct"]) <= TARGETS["peak_displacement_error_pct"]
    assert abs(c["p2p_worst_error_pct"]) <= TARGETS["p2p_displacement_error_pct"]
    r = rate_metrics(mj.omega, np.broadcast_to(res.omega_kinematic[0], mj.omega.shape))
    assert r["mean_rate_error_pct"] <= TARGETS["mean_rate_error_pct"]
    thesis = eqx_replace_shape(case.params, aj.WheelShape.mecanum(16.0, 9e-3, 0.0758, num_wheels=3))
    res46 = run_atlasjax(thesis, case.wheel_speeds, info.reference_angles, t_end, DT)
    c46 = compare(mj.t, mj.position + res46.displacement[0], res46.t, res46.displacement)
    assert abs(c46["p2p_worst_error_pct"]) > 2 * TARGETS["p2p_displacement_error_pct"]
    assert np.max(c46["rms_difference_m"]) > 10 * np.max(c["rms_difference_m"])


def test_mecanum_case_title_is_read_from_its_wheels():
    """The Mecanum case's title states the wheels it runs, read from their shape: the
    thesis wheel (16 rollers, r_r = 9 mm), and another roller count and radius when the
    shape changes (a typed title would go on saying 16 and 9 mm)."""
    from atlasjax._validate._cases import build_cases, mecanum_label

    case = next(c for c in build_cases(quick=True) if c.params.shape.kind == "mecanum")
    assert "Mecanum wheels (α = 45°, 16 rollers, r_r = 9 mm)" in case.title
    p = aj.thesis_atlas_params(elevation_deg=40.0, wheel="mecanum", **RIGID)
    other = aj.WheelShape.mecanum([12.0, 12.0, 14.0], 0.011, 0.0758)
    p2 = eqx_replace_shape(p, other)
    assert mecanum_label(p2) == "Mecanum wheels (α = 45°, 12/14 rollers, r_r = 11 mm)"


def eqx_replace_shape(params, shape):
    import equinox as eqx

    return eqx.tree_at(lambda q: q.shape, params, shape)


def test_worst_axis_judges_the_axes_that_move():
    """The worst-axis peak-to-peak error is taken over the axes whose MuJoCo peak-to-peak is
    at least a tenth of the largest: a planar motion's third axis (micrometres of noise
    against hundreds) is reported per axis but not judged; with every axis moving, the
    worst is the largest error in magnitude."""
    from atlasjax._validate._compare import SIGNIFICANT_AXIS_SHARE

    t = np.linspace(0.0, 1.0, 2001)
    wave = np.sin(2 * np.pi * 7 * t)
    mj = np.stack([600e-6 * wave, 8e-6 * wave, 400e-6 * wave], -1)
    aj = np.stack([612e-6 * wave, 0.0 * wave, 398e-6 * wave], -1)
    c = compare(t, mj, t, aj)
    assert c["p2p_axes_judged"].tolist() == [True, False, True]
    assert c["p2p_axis_error_pct"][1] == pytest.approx(-100.0)
    assert c["p2p_worst_error_pct"] == pytest.approx(2.0, rel=1e-9)
    # the third axis at the threshold is judged, and then it is the worst
    mj[:, 1] = SIGNIFICANT_AXIS_SHARE * 600e-6 * wave
    c = compare(t, mj, t, aj)
    assert c["p2p_axes_judged"].all() and c["p2p_worst_error_pct"] == pytest.approx(-100.0)


def test_compliant_step_keeps_the_dashpot_accurate():
    """`mujoco_timestep(..., damping_accuracy=ε)`: the longest round fraction of 0.2 ms with
    C dt/m ≤ ε on every contact (MuJoCo integrates the dashpot explicitly); without ε only
    the stability limits apply; an undamped contact is limited by its stiffness only."""
    from atlasjax._validate._design import MJ_DT, mujoco_timestep

    p = aj.thesis_atlas_params(rigid_contact=False, rigid_mount=True, contact_damping=8500.0)
    dt = mujoco_timestep(p, damping_accuracy=0.02)
    k = round(MJ_DT / dt)
    assert abs(k * dt - MJ_DT) < 1e-18
    assert 8500.0 * dt / 5.0 <= 0.02 < 8500.0 * (MJ_DT / (k - 1)) / 5.0
    assert mujoco_timestep(p) > 2 * dt  # stability alone allows far longer steps
    p0 = aj.thesis_atlas_params(rigid_contact=False, rigid_mount=True, contact_damping=0.0)
    assert mujoco_timestep(p0, damping_accuracy=0.02) == mujoco_timestep(p0)
    with pytest.raises(ValueError, match="damping_accuracy"):
        mujoco_timestep(p, damping_accuracy=0.0)


def test_untuned_compliant_contact_meets_the_targets():
    """The thesis Atlas with its own contact stiffness and damping (K = 188 208 N/m,
    C = 8500 N s/m, the quick set's compliant case: roll at 1 rad/s, where the sphere also
    moves sideways and its rolling added mass acts), exported with the same springs and
    dashpots, on a short window (0.3 s after the settle time; the validation's window is
    1 s): atlasjax's peak |ΔR| and worst-axis peak-to-peak are within the targets of
    MuJoCo's, with every contact pressed."""
    from atlasjax._validate._compliant import LABEL, build_compliant_cases, run_compliant_case
    from atlasjax._validate._design import DAMPING_ACCURACY

    (case,) = build_compliant_cases(quick=True)
    assert case.damping == 8500.0 and not case.params.rigid_contact
    entry, _ = run_compliant_case(case, DAMPING_ACCURACY, window_s=0.3)
    c = entry["profiles"][LABEL]["comparison"]
    assert entry["contacts_pressed"]
    assert abs(c["peak_error_pct"]) <= TARGETS["peak_displacement_error_pct"]
    assert abs(c["p2p_worst_error_pct"]) <= TARGETS["p2p_displacement_error_pct"]
    # the motion is sideways and vertical: x and z are judged, y (noise) is not
    assert c["p2p_axes_judged"].tolist() == [True, False, True]
