"""Reproduction items of thesis chapter 3 (dynamics and roller-induced vibration, §3.2)."""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

import atlasjax as aj

from . import _scipy_reference as scipy_ref
from ._common import (
    ETA_ATLAS,
    IL,
    M_S,
    N_STD,
    NL,
    ORIGIN,
    PROTOTYPE_ELASTIC,
    PROTOTYPE_TOTAL_C8500,
    R_B,
    R_CH3,
    THESIS_MODEL,
    W_311,
    Context,
    I,
    N,
    _check,
    _fl,
    _modes_hz,
    _result,
    _run,
    _strong,
    holds_for,
    item,
    pick,
    profile_kw,
)


def _orth(eta, **kw):
    """The §3.2.1 orthogonal platform with the printed eq. 3.11 wheel profile and the
    per-contact vibration model of §3.1.2 (both pinned)."""
    return aj.thesis_orthogonal_params(
        eta=float(eta), **profile_kw(aj.thesis_orthogonal_params), **{**THESIS_MODEL, **kw}
    )


@item(
    "fig_3_3_3_5_perfect_world",
    "“Perfect world”: Ω, q and R_l under constant torques and force",
    3,
    "Figs. 3.3-3.5, §3.2.1",
    {
        "duration_s": (N, "s", "simulated time"),
        "omega_slope_rad_s2": (NL, "rad/s²", "fitted dΩ/dt (x, y, z)"),
        "omega_slope_closed_form_rad_s2": (NL, "rad/s²", "(R/r) Σ Tᵢ Ω̂ᵢ / (I_s + I_w R²/r²)"),
        "omega_slope_max_rel_error": (N, "1", "max |fit − closed form| / |closed form|"),
        "omega_linearity_max_residual_rad_s": (N, "rad/s", "max residual of the linear fit"),
        "final_omega_rad_s": (NL, "rad/s", "Ω at the end of the run"),
        "quaternion_max_abs_error": (N, "1", "max |q − closed form (constant axis)|"),
        "quaternion_norm_max_error": (N, "1", "max ||q| − 1|"),
        "platform_acceleration_m_s2": (NL, "m/s²", "fitted R̈_l (x, y, z)"),
        "platform_acceleration_closed_form_m_s2": (NL, "m/s²", "P / M_T"),
        "platform_position_max_rel_error": (N, "1", "max |R_l − ½ (P/M_T) t²| / max|R_l|"),
        "max_relative_displacement_m": (N, "m", "max |ΔR| (sphere relative to the platform)"),
    },
)
def fig_3_3_3_5_perfect_world(ctx: Context) -> dict:
    st = ctx.settings
    T = np.array([0.1, 0.2, 0.3])
    P = np.array([0.1, 0.2, 0.3])
    p = _orth(0.0, rigid_contact=True, rigid_mount=True)
    drive = aj.constant_torque_drive(tuple(T), platform_force=tuple(P))
    (res,) = _run(ctx, "torque", [p], drive)
    tr = res.trajectory
    t, Om, q, Rl = tr.ts, tr.Omega, tr.q, tr.platform_position
    lay = p.layout
    R, r = float(lay.sphere_radius), float(np.asarray(lay.wheel_radii)[0])
    I_s, I_w = float(np.asarray(p.sphere_inertia)[0, 0]), float(np.asarray(p.wheel_inertias)[0])
    slope_cf = (R / r) * (np.asarray(lay.induced_dirs).T @ T) / (I_s + I_w * R**2 / r**2)
    fit = np.polyfit(t, Om, 1)
    slope = fit[0]
    resid = Om - (np.outer(t, fit[0]) + fit[1])
    u = slope_cf / np.linalg.norm(slope_cf)
    phi = 0.5 * np.linalg.norm(slope_cf) * t**2
    q_cf = np.concatenate([np.cos(phi / 2)[:, None], np.sin(phi / 2)[:, None] * u[None]], 1)
    a_cf = P / float(p.total_mass)
    acc = 2.0 * np.polyfit(t, Rl, 2)[0]
    Rl_cf = 0.5 * np.outer(t**2, a_cf)
    numbers = {
        "duration_s": float(st.t_ch3_s),
        "omega_slope_rad_s2": _fl(slope),
        "omega_slope_closed_form_rad_s2": _fl(slope_cf),
        "omega_slope_max_rel_error": float(
            np.max(np.abs(slope - slope_cf)) / np.max(np.abs(slope_cf))
        ),
        "omega_linearity_max_residual_rad_s": float(np.max(np.abs(resid))),
        "final_omega_rad_s": _fl(Om[-1]),
        "quaternion_max_abs_error": float(np.max(np.abs(q - q_cf))),
        "quaternion_norm_max_error": float(np.max(np.abs(np.linalg.norm(q, axis=1) - 1.0))),
        "platform_acceleration_m_s2": _fl(acc),
        "platform_acceleration_closed_form_m_s2": _fl(a_cf),
        "platform_position_max_rel_error": float(
            np.max(np.abs(Rl - Rl_cf)) / np.max(np.abs(Rl_cf))
        ),
        "max_relative_displacement_m": float(res.peak_displacement_m),
    }
    # integration error of the rigid-body step under constant torques and force: measured
    # below 1e-9 relative on this case (exponential-map attitude, exact for a constant axis)
    tol = 1e-6
    checks = [
        _check(
            "omega_linear",
            "Ω grows linearly (Fig. 3.3)",
            numbers["omega_linearity_max_residual_rad_s"],
            "linear: fit residual 0",
            numbers["omega_linearity_max_residual_rad_s"] < tol * np.max(np.abs(Om)),
            tol,
            source="thesis",
            basis="relative to max |Ω|: rigid-body integration error, measured < 1e-9",
            quote="Both the linear behaviour and the magnitudes behave as predicted",
        ),
        _check(
            "omega_slope",
            "slope equals the energy balance of eqs. 3.39-3.40 (closed form)",
            numbers["omega_slope_max_rel_error"],
            0.0,
            numbers["omega_slope_max_rel_error"] < tol,
            tol,
            source="independent",
            basis="rigid-body integration error, measured < 1e-9",
        ),
        _check(
            "quaternion",
            "q is harmonic, rotation about a constant axis (Fig. 3.4)",
            numbers["quaternion_max_abs_error"],
            "constant axis: closed-form q",
            numbers["quaternion_max_abs_error"] < 1e-5,
            1e-5,
            source="thesis",
            basis="attitude integration error over the run (Ω grows linearly), measured",
            quote="The harmonic plots represent motion about a constant axis",
        ),
        _check(
            "platform",
            "R_l is parabolic, ½ (P/M_T) t² (Fig. 3.5)",
            numbers["platform_position_max_rel_error"],
            "parabolic: ½ (P/M_T) t²",
            numbers["platform_position_max_rel_error"] < tol,
            tol,
            source="thesis",
            basis="rigid-body integration error, measured < 1e-9",
            quote="It is expected to develop in a parabolic fashion",
        ),
        _check(
            "no_relative_motion",
            "no relative motion sphere/platform (η = 0: the wheels are round, no excitation)",
            numbers["max_relative_displacement_m"],
            0.0,
            numbers["max_relative_displacement_m"] == 0.0,
            source="identity",
        ),
    ]
    return _result(
        checks,
        numbers,
        "“Figure 3.3 shows the development of the angular velocity vector components of the "
        "sphere. Both the linear behaviour and the magnitudes behave as predicted [...]. The "
        "harmonic plots represent motion about a constant axis, and the increasing frequency "
        "indicates an increasing angular velocity [Fig. 3.4] [...] [R_l] is expected to develop "
        "in a parabolic fashion [Fig. 3.5] [...] there is no relative linear motion between the "
        "sphere and the linear platform.” (§3.2.1; T = 0.1/0.2/0.3 N·m, P = 0.1/0.2/0.3 N)",
        assumptions=[
            "Orthogonal §3.2.1 platform, η = 0, rigid contact and mount "
            "(aj.thesis_orthogonal_params).",
            f"Duration {st.t_ch3_s:g} s (the thesis does not state it); wheel inertia "
            "I_w = ½ m r² and sphere inertia ⅔ M_s R² (thin shell), docs/model.md F9.",
        ],
        arrays={"t": t, "Omega": Om, "q": q, "Rl": Rl, "q_cf": q_cf},
        headline="Ω linear, q harmonic, R_l parabolic, ΔR ≡ 0 (errors < 1e-6)",
        thesis_headline="linear / harmonic / parabolic, no relative motion",
    )


def _rigid_orthogonal(ctx: Context, etas) -> dict:
    """Rigid (contact and mount) orthogonal runs at ω = (0.1, 1.2, 0.3), cached by η."""
    cache = ctx.cache.setdefault("rigid_orthogonal", {})
    todo = [float(e) for e in etas if float(e) not in cache]
    if todo:
        ps = [_orth(e, rigid_contact=True, rigid_mount=True) for e in todo]
        drive = aj.constant_speed_drive(W_311)
        cache.update(zip(todo, _run(ctx, "rigid", ps, drive)))
    return {float(e): cache[float(e)] for e in etas}


def _gap_runs(x, threshold):
    """Number of excursions of |x| above `threshold` (one per roller gap)."""
    above = np.abs(x) > threshold
    return int(np.sum(above[1:] & ~above[:-1]) + int(above[0]))


@item(
    "fig_3_6_3_9_rigid_displacement",
    "Imperfect wheels, rigid system: ΔR(t) for η = 0.3, 0.4, 0.4485, 0.6",
    3,
    "Figs. 3.6-3.9, eqs. 3.6-3.11",
    {
        "eta": (NL, "1", "roundness ratios of Figs. 3.6-3.9"),
        "peak_displacement_m": (NL, "m", "max |ΔR| per η"),
        "gap_depth_m": (NL, "m", "Δr (eq. 3.6) per η"),
        "peak_over_gap_depth": (NL, "1", "max |ΔR| / Δr (≤ √3 for three wheels)"),
        "gap_passes_wheel_2": (IL, "1", "roller gaps seen in ΔR_y (wheel 2) per η"),
        "gap_passes_expected": (I, "1", "⌊ω₂ t₁ n/2π⌋ + 1"),
        "gap_passing_frequency_hz": (N, "Hz", "n ω₂ / 2π"),
        "duration_s": (N, "s", "simulated time"),
    },
)
def fig_3_6_3_9_rigid_displacement(ctx: Context) -> dict:
    st = ctx.settings
    etas = (0.3, 0.4, 0.4485, 0.6)
    runs = _rigid_orthogonal(ctx, etas)
    peaks = np.array([float(runs[e].peak_displacement_m) for e in etas])
    depth = np.asarray(aj.gap_depth(N_STD, jnp.asarray(etas), R_B, R_CH3))
    passes = [
        _gap_runs(runs[e].trajectory.displacement[:, 1], 1e-6 * d) for e, d in zip(etas, depth)
    ]
    expected = int(math.floor(W_311[1] * st.t_ch3_s * N_STD / (2 * math.pi))) + 1
    numbers = {
        "eta": list(etas),
        "peak_displacement_m": _fl(peaks),
        "gap_depth_m": _fl(depth),
        "peak_over_gap_depth": _fl(peaks / depth),
        "gap_passes_wheel_2": passes,
        "gap_passes_expected": expected,
        "gap_passing_frequency_hz": N_STD * W_311[1] / (2 * math.pi),
        "duration_s": float(st.t_ch3_s),
    }
    grows = bool(np.all(np.diff(peaks) > 0))
    # the 1e-3 slack on the lower bound: a gap's extreme falls between two samples of the
    # 1 ms grid (sampling error (ωn/η · dt)²/2 ≈ 2e-4 at ω = 1.2 rad/s)
    ratio_ok = bool(np.all((peaks / depth >= 1 - 1e-3) & (peaks / depth <= math.sqrt(3))))
    checks = [
        _check(
            "grows_with_eta",
            "max |ΔR| grows with η",
            _fl(peaks),
            "increasing",
            grows,
            source="thesis",
            quote="the magnitude grows with the roundness ratio",
        ),
        _check(
            "same_frequency",
            "no change in the frequency of the peaks",
            passes,
            f"the same count for every η ({expected} expected)",
            all(p == expected for p in passes),
            source="thesis",
            quote="there is no change in the frequency of the peaks observed in the plots",
        ),
        _check(
            "input_magnitude",
            "ΔR has the magnitude of the wheel-shape input (Δr ≤ peak ≤ √3 Δr)",
            _fl(peaks / depth),
            "1 ≤ ratio ≤ √3",
            ratio_ok,
            source="thesis",
            quote="of the same magnitude as the input signal, that is, the shape of the "
            "omnidirectional",
        ),
    ]
    return _result(
        checks,
        numbers,
        "“From Figures 3.6 through 3.9 it is observed that the lower the roundness ratio, the "
        "smoother the motion, as the magnitude grows with the roundness ratio [...]. Looking at "
        "the plots reveals also that there is no change in the frequency of the peaks observed "
        "in the plots.” Expected: relative motion “of the same magnitude as the input signal, "
        "that is, the shape of the omnidirectional wheel”. (§3.2.1)",
        assumptions=[
            "The thesis does not state the wheel speeds of Figs. 3.6-3.9; ω = (0.1, 1.2, 0.3) "
            "rad/s of its non-rigid case (§3.2.1) is used.",
            f"Printed wheel profile (eq. 3.11, a full sine period per gap, docs/model.md F4, "
            "pinned with profile='thesis'); "
            f"14 rollers, r_b = 7.58 cm, R = 1.22 m; {st.t_ch3_s:g} s from θ = 0.",
        ],
        arrays={"etas": etas, "runs": {e: runs[e].trajectory for e in etas}, "depth": depth},
        headline=", ".join(f"{p * 1e3:.3f}" for p in peaks) + " mm",
        thesis_headline="grows with η, same peak frequency",
    )


@item(
    "fig_3_10_peak_vs_eta",
    "Peak displacement against the roundness ratio (rigid system)",
    3,
    "Fig. 3.10",
    {
        "eta": (NL, "1", "η grid"),
        "peak_displacement_m": (NL, "m", "max |ΔR| per η (rigid, ω = (0.1, 1.2, 0.3) rad/s)"),
        "gap_depth_m": (NL, "m", "Δr (eq. 3.6) per η"),
        "peak_at_eta_0_m": (N, "m", "max |ΔR| for a perfectly round wheel"),
        "increasing_steps": (I, "1", "grid steps where the peak increases"),
        "grid_steps": (I, "1", "number of grid steps"),
    },
)
def fig_3_10_peak_vs_eta(ctx: Context) -> dict:
    etas = tuple(float(e) for e in ctx.settings.eta_grid)
    runs = _rigid_orthogonal(ctx, etas)
    peaks = np.array([float(runs[e].peak_displacement_m) for e in etas])
    depth = np.asarray(aj.gap_depth(N_STD, jnp.asarray(etas), R_B, R_CH3))
    inc = int(np.sum(np.diff(peaks) > 0))
    numbers = {
        "eta": list(etas),
        "peak_displacement_m": _fl(peaks),
        "gap_depth_m": _fl(depth),
        "peak_at_eta_0_m": float(peaks[0]),
        "increasing_steps": inc,
        "grid_steps": len(etas) - 1,
    }
    checks = [
        _check(
            "monotonic",
            "max |ΔR| increases with η over the grid",
            inc,
            f"increasing at every step ({len(etas) - 1})",
            inc == len(etas) - 1,
            source="thesis",
            quote="increasing the roundness ratio increases the maximal magnitude of the "
            "vibratory motion of the centre of the sphere",
        ),
        _check(
            "round_wheel",
            "a perfectly round wheel (η = 0) gives no vibration (no excitation by construction)",
            float(peaks[0]),
            0.0,
            float(peaks[0]) == 0.0,
            source="identity",
        ),
    ]
    return _result(
        checks,
        numbers,
        "“[...] it was shown, as expected, that increasing the roundness ratio increases the "
        "maximal magnitude of the vibratory motion of the centre of the sphere.” (§3.2.1 "
        "Discussion; Fig. 3.10: “Maximum magnitude of ΔR as a function of η”)",
        assumptions=["As Figs. 3.6-3.9 (rigid, ω = (0.1, 1.2, 0.3) rad/s, printed profile)."],
        arrays={"eta": np.array(etas), "peak": peaks, "depth": depth},
        headline=f"{peaks[0] * 1e3:.2f} → {peaks[-1] * 1e3:.2f} mm, increasing",
        thesis_headline="increasing with η",
    )


def _hf_rms(x, dt, f_cut=15.0):
    """RMS of the part of x (T, 3) above `f_cut` Hz (the secondary vibration: the 22 Hz and
    200 Hz modes, well above the ≤ 6 Hz wheel-shape excitation)."""
    X = np.fft.rfft(x - x.mean(0), axis=0)
    f = np.fft.rfftfreq(x.shape[0], dt)
    X[f < f_cut] = 0.0
    xh = np.fft.irfft(X, n=x.shape[0], axis=0)
    return float(np.sqrt(np.mean(np.sum(xh**2, axis=1))))


@item(
    "fig_3_11_3_13_non_rigid",
    "Non-rigid sphere: total and elastic sphere-centre displacement for C = 0, 8500, 20000",
    3,
    "Figs. 3.11-3.13, eqs. 3.41-3.42",
    {
        "damping_n_s_per_m": (NL, "N s/m", "contact damping C of Figs. 3.11-3.13"),
        "total_peak_m": (NL, "m", "max |ΔR| total (Δ + δ + r_w − r_b) per C"),
        "elastic_peak_m": (NL, "m", "max |elastic part| (Δ + δ) per C"),
        "rigid_peak_m": (N, "m", "max |ΔR| of the rigid system (Fig. 3.8)"),
        "total_over_rigid": (NL, "1", "total peak / rigid peak"),
        "elastic_over_rigid": (NL, "1", "elastic peak / rigid peak"),
        "orders_of_magnitude_elastic": (NL, "1", "log10(rigid peak / elastic peak)"),
        "high_frequency_rms_m": (NL, "m", "RMS of the elastic part above 15 Hz per C"),
        "rigid_mount_elastic_peak_m": (NL, "m", "elastic peak with a rigid mount (Δ ≡ 0) per C"),
        "rigid_mount_total_peak_m": (NL, "m", "total peak with a rigid mount per C"),
        "mode_frequencies_hz": (NL, "Hz", "distinct natural frequencies (compliant mount)"),
        "rigid_mount_mode_frequency_hz": (N, "Hz", "natural frequency with a rigid mount"),
        "velocity_jump_m_per_s": (NL, "m/s", "slope jump ωᵢ Δr n/η at a gap edge, per wheel"),
        "estimate_rigid_mount_elastic_m": (NL, "m", "M_s Δv₂ / C for C > 0 (overdamped contact)"),
        "estimate_compliant_elastic_m": (N, "m", "Δv₂ / (2π f_low), undamped upper estimate"),
        "eq_3_3_total_peak_m": (
            NL + "|null",
            "m",
            "total peak with the printed eq. 3.3 forcing per C (null in quick mode)",
        ),
        "eq_3_3_elastic_peak_m": (
            NL + "|null",
            "m",
            "elastic peak, printed eq. 3.3 forcing, per C (null in quick mode)",
        ),
        "eq_3_3_rigid_mount_elastic_peak_m": (
            NL + "|null",
            "m",
            "elastic peak, printed eq. 3.3 forcing, rigid mount, per C (null in quick mode)",
        ),
        "prototype_elastic_peak_m": (
            NL,
            "m",
            "prototype figures (printed forcing, rigid mount) per C, docs/model.md F14",
        ),
        "prototype_total_peak_c8500_m": (N, "m", "prototype figure, total peak, C = 8500"),
        "reference_total_peak_m": (
            NL,
            "m",
            "independent NumPy/SciPy solution (exact discretisation) computed in this run, "
            "total peak per C",
        ),
        "reference_elastic_peak_m": (NL, "m", "same, elastic peak per C"),
        "reference_rigid_mount_elastic_peak_m": (N, "m", "same, rigid mount, C = 8500"),
        "reference_sample_step_s": (N, "s", "sampling step of the independent solution"),
        "total_rel_difference": (NL, "1", "|ours / reference − 1|, total peak per C"),
        "elastic_rel_difference": (NL, "1", "|ours / reference − 1|, elastic peak per C"),
        "gap_passing_frequency_hz": (N, "Hz", "roller gaps per second of the fastest wheel"),
        "in_gap_frequency_hz": (N, "Hz", "frequency of the in-gap sine (eq. 3.11), fastest wheel"),
        "duration_s": (N, "s", "simulated time"),
        "time_step_s": (N, "s", "vibration time step"),
    },
)
def fig_3_11_3_13_non_rigid(ctx: Context) -> dict:
    st = ctx.settings
    Cs = (0.0, 8500.0, 20000.0)
    drive = aj.constant_speed_drive(W_311)
    ps = [_orth(ETA_ATLAS, contact_damping=C) for C in Cs]
    res = _run(ctx, "nonrigid", ps, drive)
    pm = [_orth(ETA_ATLAS, contact_damping=C, rigid_mount=True) for C in Cs]
    res_m = _run(ctx, "sweep", pm, drive)
    # the thesis' printed forcing −M_s r̈_w with r̈_w from eq. 3.3 (no gap-edge impulses);
    # full report only (two more compiled configurations)
    tot_p = el_p = el_pm = None
    if st.printed_forcing:
        pp = [_orth(ETA_ATLAS, contact_damping=C, excitation_form="eq_3_3") for C in Cs]
        ppm = [
            _orth(ETA_ATLAS, contact_damping=C, rigid_mount=True, excitation_form="eq_3_3")
            for C in Cs
        ]
        res_p, res_pm = _run(ctx, "sweep", pp, drive), _run(ctx, "sweep", ppm, drive)
        tot_p = np.array([float(r.peak_displacement_m) for r in res_p])
        el_p = np.array([float(r.peak_elastic_displacement_m) for r in res_p])
        el_pm = np.array([float(r.peak_elastic_displacement_m) for r in res_pm])
    rigid = float(_rigid_orthogonal(ctx, (ETA_ATLAS,))[ETA_ATLAS].peak_displacement_m)
    tot = np.array([float(r.peak_displacement_m) for r in res])
    el = np.array([float(r.peak_elastic_displacement_m) for r in res])
    el_m = np.array([float(r.peak_elastic_displacement_m) for r in res_m])
    tot_m = np.array([float(r.peak_displacement_m) for r in res_m])
    h = st.nonrigid_dt_s * st.nonrigid_substeps
    hf = np.array([_hf_rms(r.trajectory.elastic_displacement, h) for r in res])
    f_modes = np.unique(np.round(np.asarray(_modes_hz(_strong(ps[1]))[0]), 6))
    f_rm = float(np.asarray(_modes_hz(_strong(pm[1]))[0])[0])
    v_unit = float(np.asarray(aj.peak_excitation(ps[1].shape, R_CH3).velocity)[0])
    dv = v_unit * np.array(W_311)
    est_rm = [M_S * dv.max() / C for C in Cs[1:]]
    est_c = float(dv.max() / (2 * math.pi * f_modes[0]))
    # the independent NumPy/SciPy solution of the same cases, computed now (exact piecewise
    # matrix exponential, sampled every `reference_dt_s`; it imports nothing of the fast path)
    N_orth = scipy_ref.orthogonal_normals()
    ref_runs = [
        scipy_ref.simulate_exact(N_orth, W_311, st.t_ch3_s, C=C, dt_eval=st.reference_dt_s)
        for C in Cs
    ]
    ref_rm = scipy_ref.simulate_exact(
        N_orth, W_311, st.t_ch3_s, C=Cs[1], rigid_mount=True, dt_eval=st.reference_dt_s
    )
    ref_tot = np.array([r["peak_abs_m"] for r in ref_runs])
    ref_el = np.array([r["peak_elastic_m"] for r in ref_runs])
    numbers = {
        "damping_n_s_per_m": list(Cs),
        "total_peak_m": _fl(tot),
        "elastic_peak_m": _fl(el),
        "rigid_peak_m": rigid,
        "total_over_rigid": _fl(tot / rigid),
        "elastic_over_rigid": _fl(el / rigid),
        "orders_of_magnitude_elastic": _fl(np.log10(rigid / el)),
        "high_frequency_rms_m": _fl(hf),
        "rigid_mount_elastic_peak_m": _fl(el_m),
        "rigid_mount_total_peak_m": _fl(tot_m),
        "mode_frequencies_hz": _fl(f_modes),
        "rigid_mount_mode_frequency_hz": f_rm,
        "velocity_jump_m_per_s": _fl(dv),
        "estimate_rigid_mount_elastic_m": _fl(est_rm),
        "estimate_compliant_elastic_m": est_c,
        "eq_3_3_total_peak_m": None if tot_p is None else _fl(tot_p),
        "eq_3_3_elastic_peak_m": None if el_p is None else _fl(el_p),
        "eq_3_3_rigid_mount_elastic_peak_m": None if el_pm is None else _fl(el_pm),
        "prototype_elastic_peak_m": list(PROTOTYPE_ELASTIC),
        "prototype_total_peak_c8500_m": PROTOTYPE_TOTAL_C8500,
        "reference_total_peak_m": _fl(ref_tot),
        "reference_elastic_peak_m": _fl(ref_el),
        "reference_rigid_mount_elastic_peak_m": float(ref_rm["peak_elastic_m"]),
        "reference_sample_step_s": float(st.reference_dt_s),
        "total_rel_difference": _fl(np.abs(tot / ref_tot - 1.0)),
        "elastic_rel_difference": _fl(np.abs(el / ref_el - 1.0)),
        "gap_passing_frequency_hz": N_STD * max(W_311) / (2 * math.pi),
        "in_gap_frequency_hz": N_STD / ETA_ATLAS * max(W_311) / (2 * math.pi),
        "duration_s": float(st.t_ch3_s),
        "time_step_s": float(st.nonrigid_dt_s),
    }
    checks = nonrigid_checks(numbers, st)
    return _result(
        checks,
        numbers,
        "“Comparing with the previous examples that had a completely rigid sphere, we can see "
        "that the magnitude of the vibration is orders of magnitude lower than that of the rigid "
        "system.” (Fig. 3.11) “[...] adding damping to the system, shows a noticeable but very "
        "slight reduction in the magnitude of the vibration. It does appear, however to dampen "
        "the secondary higher frequency vibration.” (Figs. 3.12-3.13, §3.2.1)",
        reason=nonrigid_reason(numbers),
        assumptions=[
            "Orthogonal §3.2.1 platform, η = 0.4485, K = 188208 N/m, ω = (0.1, 1.2, 0.3) rad/s "
            f"(Fig. 3.11), {st.t_ch3_s:g} s from rest; printed eq. 3.11 profile (pinned).",
            "Mount k = 2·10⁵ N/m, c = 50 N s/m, K' = 0 (not in the thesis; the prototype's "
            "choice, docs/model.md F9); per-contact model of §3.1.2; physical closure sign.",
            f"Vibration time step {st.nonrigid_dt_s:g} s; rigid-mount and printed-forcing "
            f"(excitation_form='eq_3_3') runs at {st.sweep_dt_s:g} s; the independent solution "
            f"is sampled every {st.reference_dt_s:g} s.",
        ],
        arrays={"C": Cs, "runs": [r.trajectory for r in res], "rigid": rigid},
        headline=f"total {tot[1] * 1e3:.3f} mm, elastic {el[1] * 1e3:.4f} mm (C = 8500)",
        thesis_headline="“orders of magnitude lower” than rigid",
    )


# Discretisation error of the fast path on this case, measured against the independent
# exact solution (10 s, C = 0 / 8500 / 20000 N s/m, largest over the three). Each tolerance
# is about 2x the largest error measured at that step (docs/reproduction.md, "Tolerances").
NONRIGID_TOLERANCE = {
    # vibration step dt [s] -> (total, elastic) relative tolerance, about 2x the measured error
    1e-3: (1e-3, 7e-3),  # quick mode (10 substeps per macro step): measured 5.1e-4, 3.5e-3
    2.5e-4: (2e-5, 5e-4),  # full mode (4 substeps per macro step): measured 9.7e-6, 2.5e-4
}
#: rigid-mount runs at the sweep step (dt = 1 ms, 10 substeps) in both modes: measured 3.2e-3
RIGID_MOUNT_TOLERANCE = 7e-3


def nonrigid_tolerance(st) -> tuple:
    h = st.nonrigid_dt_s
    fine = min(NONRIGID_TOLERANCE, key=lambda k: abs(math.log(k / h)))
    if abs(math.log(fine / h)) > 1e-6:
        raise ValueError(f"no measured tolerance for the vibration step dt = {h:g} s")
    return NONRIGID_TOLERANCE[fine]


def nonrigid_checks(n, st) -> list:
    tot, el = np.array(n["total_peak_m"]), np.array(n["elastic_peak_m"])
    rigid = n["rigid_peak_m"]
    hf = np.array(n["high_frequency_rms_m"])
    damped_change = (tot[1:] - tot[0]) / tot[0]
    tol_t, tol_e = nonrigid_tolerance(st)
    d_t, d_e = np.array(n["total_rel_difference"]), np.array(n["elastic_rel_difference"])
    el_m, ref_rm = n["rigid_mount_elastic_peak_m"][1], n["reference_rigid_mount_elastic_peak_m"]
    h = st.nonrigid_dt_s
    basis = f"about 2x the measured discretisation error of the fast path at dt = {h:g} s"
    tot_p, el_pm = n["eq_3_3_total_peak_m"], n["eq_3_3_rigid_mount_elastic_peak_m"]
    have_p = tot_p is not None
    q_orders = (
        "the magnitude of the vibration is orders of magnitude lower than that of the rigid system"
    )
    checks = [
        _check(
            "orders_total",
            "total ΔR orders of magnitude below the rigid system",
            _fl(tot / rigid),
            "≤ 0.1",
            bool(np.all(tot / rigid <= 0.1)),
            0.1,
            source="thesis",
            basis="reading of “orders of magnitude”: at least one (a factor 10)",
            quote=q_orders,
        ),
        _check(
            "orders_elastic",
            "elastic part orders of magnitude below the rigid system",
            _fl(el / rigid),
            "≤ 0.1",
            bool(np.all(el / rigid <= 0.1)),
            0.1,
            source="thesis",
            basis="reading of “orders of magnitude”: at least one (a factor 10)",
            quote=q_orders,
        ),
        _check(
            "damping_slight",
            "damping: noticeable but very slight reduction of the total",
            _fl(damped_change),
            "−20 % < change < 0",
            bool(np.all((damped_change < 0) & (damped_change > -0.2))),
            0.2,
            source="thesis",
            basis="reading of “very slight”: a reduction of less than 20 %",
            quote="adding damping to the system, shows a noticeable but very slight reduction "
            "in the magnitude of the vibration",
        ),
        _check(
            "damping_high_frequency",
            "damping removes the secondary high-frequency vibration (content above 15 Hz)",
            _fl(hf),
            "at least halved by C",
            bool(hf[1] < 0.5 * hf[0] and hf[2] < 0.5 * hf[0]),
            0.5,
            source="thesis",
            basis="reading of “dampen”: the RMS above 15 Hz at least halved",
            quote="It does appear, however to dampen the secondary higher frequency vibration",
        ),
        _check(
            "independent_total",
            "total peaks equal the independent exact solution (C = 0, 8500, 20000)",
            _fl(d_t),
            0.0,
            bool(np.all(d_t <= tol_t)),
            tol_t,
            source="independent",
            basis=basis,
        ),
        _check(
            "independent_elastic",
            "elastic peaks equal the independent exact solution (C = 0, 8500, 20000)",
            _fl(d_e),
            0.0,
            bool(np.all(d_e <= tol_e)),
            tol_e,
            source="independent",
            basis=basis,
        ),
        _check(
            "independent_rigid_mount",
            "rigid-mount elastic peak (C = 8500) equals the independent exact solution",
            abs(el_m / ref_rm - 1.0),
            0.0,
            abs(el_m / ref_rm - 1.0) <= RIGID_MOUNT_TOLERANCE,
            RIGID_MOUNT_TOLERANCE,
            source="independent",
            basis=f"measured discretisation error of the {st.sweep_dt_s:g} s sweep step "
            f"({st.sweep_substeps} substeps)",
        ),
        _check(
            "prototype_total_printed_forcing",
            "printed eq. 3.3 forcing reproduces the prototype's total peak (C = 8500)",
            float(tot_p[1]) if have_p else None,
            PROTOTYPE_TOTAL_C8500,
            bool(abs(tot_p[1] / PROTOTYPE_TOTAL_C8500 - 1) < 1e-4) if have_p else "n/a",
            1e-4,
            source="reference",
            basis="relative: rounding of the quoted 4 digits (7e-5) plus the measured error "
            "of the sweep step (5e-5 at 1 ms)",
            origin=ORIGIN["printed_forcing"],
        ),
        _check(
            "prototype_elastic_printed_forcing",
            "printed forcing, rigid mount: the prototype's elastic peaks",
            el_pm if have_p else None,
            list(PROTOTYPE_ELASTIC),
            bool(np.max(np.abs(np.array(el_pm) - np.array(PROTOTYPE_ELASTIC))) <= 0.5e-6)
            if have_p
            else "n/a",
            0.5e-6,
            source="reference",
            basis="absolute: rounding of the quoted 2 significant digits (±0.5 µm)",
            origin=ORIGIN["printed_forcing"],
        ),
    ]
    return checks


def nonrigid_reason(n) -> str:
    """The findings of Figs. 3.11-3.13 in words; every verdict clause follows a comparison
    of the numbers `n` (a test flips the numbers and checks that the words flip)."""
    tot, el = np.array(n["total_peak_m"]), np.array(n["elastic_peak_m"])
    rigid = n["rigid_peak_m"]
    hf = np.array(n["high_frequency_rms_m"])
    f_modes, dv = n["mode_frequencies_hz"], max(n["velocity_jump_m_per_s"])
    est_c, est_rm = n["estimate_compliant_elastic_m"], n["estimate_rigid_mount_elastic_m"][0]
    el_m = n["rigid_mount_elastic_peak_m"]
    ref_t, ref_e = n["reference_total_peak_m"][1], n["reference_elastic_peak_m"][1]
    tot_p, el_p, el_pm = (
        n["eq_3_3_total_peak_m"],
        n["eq_3_3_elastic_peak_m"],
        n["eq_3_3_rigid_mount_elastic_peak_m"],
    )
    pt, pe = n["prototype_total_peak_c8500_m"], n["prototype_elastic_peak_m"]
    orders_t = bool(np.all(tot / rigid <= 0.1))
    orders_e = bool(np.all(el / rigid <= 0.1))
    which = holds_for([("the total displacement", orders_t), ("the elastic part", orders_e)])
    el_orders = float(np.log10(rigid / el[1]))  # at C = 8500 N s/m
    slow = n["in_gap_frequency_hz"] < f_modes[0]
    damped = (tot[1] - tot[0]) / tot[0]
    hf_cut = 1 - hf[1] / hf[0]
    out = (
        f"“Orders of magnitude lower” holds for {which} here. The total sphere-centre "
        f"displacement (Δ + δ + r_w) is {tot[1] * 1e3:.3f} mm at C = 8500 against "
        f"{rigid * 1e3:.3f} mm rigid (ratio {tot[1] / rigid:.2f}; the independent exact "
        f"solution of this run gives {ref_t * 1e3:.4f} mm"
        + pick(orders_t, ")", "), ")
        + pick(
            orders_t,
            ". ",
            pick(
                slow,
                "because the excitation (gap passes ≤ "
                f"{n['gap_passing_frequency_hz']:.1f} Hz, in-gap sine ≤ "
                f"{n['in_gap_frequency_hz']:.1f} Hz) lies below the {f_modes[0]:.0f} Hz and "
                f"{f_modes[-1]:.0f} Hz modes, so the sphere follows the wheel shape "
                "(docs/model.md F7). ",
                "although the excitation reaches the lowest mode. ",
            ),
        )
        + f"The elastic part (Δ + δ) is {el[1] * 1e3:.4f} mm at C = 8500 (independent "
        f"solution {ref_e * 1e3:.4f} mm), "
        + pick(
            el_orders >= 2,
            f"{el_orders:.1f} orders of magnitude below the rigid peak. ",
            pick(
                el_orders >= 1,
                "about one order below the rigid peak. ",
                f"less than one order ({el_orders:.2f}) below the rigid peak. ",
            ),
        )
        + "The printed profile's slope jumps at both gap edges (docs/model.md F4) impose "
        f"velocity jumps Δv = ω Δr n/η (up to {dv * 1e3:.1f} mm/s) on the contact, which excite "
        f"the modes (estimate Δv/(2π f) = {est_c * 1e3:.3f} mm). With a rigid mount the contact "
        f"is an overdamped sphere-on-spring and the elastic part is {el_m[1] * 1e3:.4f} mm "
        f"(estimate M_s Δv/C = {est_rm * 1e3:.4f} mm). "
    )
    if tot_p is not None:
        match_t = abs(tot_p[1] / pt - 1) < 1e-4
        match_e = bool(np.max(np.abs(np.array(el_pm) - np.array(pe))) <= 0.5e-6)
        out += (
            "With the thesis' printed forcing (−M_s r̈_w with r̈_w from eq. 3.3, which drops the "
            f"gap-edge impulses; excitation_form='eq_3_3') the total is {tot_p[1] * 1e3:.4f} mm "
            f"at C = 8500 (prototype {pt * 1e3:.4f} mm: "
            + pick(match_t, "reproduced", "not reproduced")
            + ") and, with the mount held rigid, the elastic part is "
            f"{', '.join(f'{x * 1e3:.4f}' for x in el_pm)} mm for C = 0/8500/20000 (prototype "
            f"{'/'.join(f'{x * 1e3:.3f}' for x in pe)} mm: "
            + pick(match_e, "reproduced", "not reproduced")
            + f"); with the compliant mount it is {el_p[1] * 1e3:.4f} mm. "
        )
    else:
        out += "The full report also runs the printed eq. 3.3 forcing against the prototype. "
    out += (
        "Damping "
        + pick(
            damped < 0,
            f"lowers the total by {-damped * 100:.1f} %",
            f"raises the total by {damped * 100:.1f} %",
        )
        + f" (C = 0 → 8500), changes it by {(tot[2] / tot[1] - 1) * 100:+.1f} % (8500 → 20000), "
        + pick(
            hf_cut > 0,
            f"and removes {hf_cut * 100:.0f} % of the content above 15 Hz",
            f"and adds {-hf_cut * 100:.0f} % to the content above 15 Hz",
        )
        + pick(
            damped < 0 and damped > -0.2 and hf[1] < 0.5 * hf[0],
            ", as the thesis says.",
            ", which differs from the thesis' description.",
        )
    )
    return out
