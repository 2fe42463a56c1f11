"""Reproduction items of thesis chapter 4: wheel types, transmission, natural frequency,
stiffness, mount and closure."""

from __future__ import annotations

import itertools
import math

import jax
import jax.numpy as jnp
import numpy as np

import atlasjax as aj

from ._chapter3 import (
    _orth,
)
from ._common import (
    ATLAS_ELEVATION,
    ETA_ATLAS,
    K_CH3,
    KAPPA_410,
    KAPPA_411,
    KAPPA_412,
    M_S,
    M_W,
    N_MEC,
    N_STD,
    NL,
    R_B,
    R_CH3,
    R_R_MEC,
    THESIS_MODEL,
    W_410,
    W_411,
    B,
    Context,
    I,
    N,
    _check,
    _f,
    _fl,
    _modes_hz,
    _result,
    _run,
    _span,
    _strong,
    holds_for,
    item,
    pick,
    profile_kw,
)

Q_CLOSURE = (
    "the maximum magnitude of the vibration of the centre of the sphere remains the same, "
    "regardless of the value of K′"
)
Q_REDUCTION = (
    "the significant reduction of the maximum magnitude for various stiffness coefficients "
    "for the sphere"
)
Q_KAPPA_410 = "The values for κ for this case, were all in the range of 0.04 < κ < 0.11"
Q_KAPPA_411 = "the ratio κ for this case was in the range of 0.06 < κ < 0.12"


def _profile(shape_fn, theta):
    """(e, e', e'') of a one-wheel shape over the angles `theta` (one pseudo-wheel each)."""
    f = jax.jit(lambda th: aj.radius_profile(shape_fn(th.shape[0]), th, R_CH3))
    r, dr, d2r = (np.asarray(x) for x in f(jnp.asarray(theta)))
    return r - R_B, dr, d2r


def _std_shape(n, eta=ETA_ATLAS):
    """The chapter 3/4 standard wheel with the printed eq. 3.11 profile (pinned)."""
    return aj.WheelShape.standard(
        N_STD, eta, R_B, num_wheels=n, **profile_kw(aj.WheelShape.standard)
    )


def _mec_shape(n, rr=R_R_MEC):
    return aj.WheelShape.mecanum(N_MEC, rr, R_B, num_wheels=n)


@item(
    "fig_4_4_4_6_excitation",
    "Excitation position, velocity and acceleration: standard against Mecanum",
    4,
    "Figs. 4.4-4.6, eqs. 3.11, 4.4-4.6",
    {
        "standard_peak_position_m": (N, "m", "max |e| (= Δr), standard wheel"),
        "standard_peak_velocity_m_s": (N, "m/s", "max |de/dt| at 1 rad/s, standard"),
        "standard_peak_acceleration_m_s2": (N, "m/s²", "max |d²e/dt²| at 1 rad/s (smooth part)"),
        "mecanum_peak_position_m": (N, "m", "max |e|, Mecanum wheel"),
        "mecanum_peak_velocity_m_s": (N, "m/s", "max |de/dt| at 1 rad/s, Mecanum"),
        "mecanum_peak_acceleration_m_s2": (N, "m/s²", "max |d²e/dt²| at 1 rad/s, Mecanum"),
        "ratio_position": (N, "1", "Mecanum / standard, position"),
        "ratio_velocity": (N, "1", "Mecanum / standard, velocity"),
        "ratio_acceleration": (N, "1", "Mecanum / standard, acceleration"),
        "sampled_max_rel_error": (N, "1", "max |sampled peak − closed form| / closed form"),
        "standard_roller_pass_hz": (N, "Hz", "roller passes per second at 1 rad/s (14/2π)"),
        "mecanum_roller_pass_hz": (N, "Hz", "roller passes per second at 1 rad/s (16/2π)"),
        "mecanum_roller_radius_m": (N, "m", "assumed Mecanum roller radius"),
    },
)
def fig_4_4_4_6_excitation(ctx: Context) -> dict:
    t = np.linspace(0.0, 1.0, 4001)  # θ = t at unit wheel speed
    es, vs, acs = _profile(_std_shape, t)
    em, vm, acm = _profile(_mec_shape, t)
    ps, pm = aj.peak_excitation(_std_shape(1), R_CH3), aj.peak_excitation(_mec_shape(1), R_CH3)
    cs = [_f(ps.position[0]), _f(ps.velocity[0]), _f(ps.acceleration[0])]
    cm = [_f(pm.position[0]), _f(pm.velocity[0]), _f(pm.acceleration[0])]
    sampled = [np.max(np.abs(x)) for x in (es, vs, acs, em, vm, acm)]
    rel = float(np.max(np.abs(np.array(sampled) - np.array(cs + cm)) / np.array(cs + cm)))
    numbers = {
        "standard_peak_position_m": cs[0],
        "standard_peak_velocity_m_s": cs[1],
        "standard_peak_acceleration_m_s2": cs[2],
        "mecanum_peak_position_m": cm[0],
        "mecanum_peak_velocity_m_s": cm[1],
        "mecanum_peak_acceleration_m_s2": cm[2],
        "ratio_position": cm[0] / cs[0],
        "ratio_velocity": cm[1] / cs[1],
        "ratio_acceleration": cm[2] / cs[2],
        "sampled_max_rel_error": rel,
        "standard_roller_pass_hz": N_STD / (2 * math.pi),
        "mecanum_roller_pass_hz": N_MEC / (2 * math.pi),
        "mecanum_roller_radius_m": R_R_MEC,
    }
    lower = [cm[i] < cs[i] for i in range(3)]
    checks = [
        _check(
            "lower_excitation",
            "Mecanum excitation significantly lower (e, ė, ë)",
            [numbers["ratio_position"], numbers["ratio_velocity"], numbers["ratio_acceleration"]],
            "< 1",
            all(lower),
            source="thesis",
            quote="The excitation magnitudes resulting from the shape of the Mecanum wheels are "
            "significantly lower than the excitation magnitudes resulting from the shape of "
            "the standard omnidirectional wheels",
        ),
        _check(
            "higher_frequency",
            "Mecanum roller-pass frequency slightly higher",
            [numbers["mecanum_roller_pass_hz"], numbers["standard_roller_pass_hz"]],
            "Mecanum > standard",
            N_MEC > N_STD,
            source="identity",
        ),
        _check(
            "closed_form",
            "sampled peaks equal aj.peak_excitation",
            rel,
            0.0,
            rel < 1e-3,
            1e-3,
            source="independent",
            basis="sampling: 4001 points per radian, the sampled peak within 1e-3 of the closed "
            "form (measured ~1e-5)",
        ),
    ]
    return _result(
        checks,
        numbers,
        "“The excitation magnitudes resulting from the shape of the Mecanum wheels are "
        "significantly lower than the excitation magnitudes resulting from the shape of the "
        "standard omnidirectional wheels. The drawback is that the excitation frequency is "
        "slightly higher due to the fact that one may fit more rollers on the circumference of "
        "a Mecanum wheel.” (§4.1, Figs. 4.4-4.6)",
        assumptions=[
            "Standard wheel: 14 rollers, η = 0.4485, r_b = 7.58 cm; Mecanum: 16 rollers, same "
            "diameter; sphere R = 1.22 m (the wheel dimensions are only in the missing Figs. "
            "4.1-4.2, docs/model.md F8).",
            f"Mecanum roller radius r_r = {R_R_MEC * 1e3:g} mm (aj.thesis_atlas_params default, "
            "docs/model.md F8).",
            "Accelerations are the smooth part (eq. 3.3); the standard profile's gap-edge "
            "impulses are not drawn.",
        ],
        arrays={"t": t, "std": (es, vs, acs), "mec": (em, vm, acm)},
        headline=f"Mecanum/standard = {cm[0] / cs[0]:.3f} (e), {cm[1] / cs[1]:.3f} (ė), "
        f"{cm[2] / cs[2]:.3f} (ë)",
        thesis_headline="Mecanum significantly lower",
    )


@item(
    "fig_4_7_transmission",
    "Transfer ratio ι and transmission effectiveness ξ: standard against Mecanum",
    4,
    "Fig. 4.7, eqs. 4.7-4.8",
    {
        "grid_step_rad_s": (N, "rad/s", "step of the ωᵢ grid over 0-2.5 rad/s"),
        "num_points": (I, "1", "grid points (ω ≠ 0)"),
        "iota_standard_min": (N, "1", "min ι, standard wheels"),
        "iota_standard_max": (N, "1", "max ι, standard wheels"),
        "iota_mecanum_min": (N, "1", "min ι, Mecanum wheels"),
        "iota_mecanum_max": (N, "1", "max ι, Mecanum wheels"),
        "xi_standard_min": (N, "1", "min ξ, standard"),
        "xi_standard_max": (N, "1", "max ξ, standard"),
        "xi_mecanum_min": (N, "1", "min ξ, Mecanum"),
        "xi_mecanum_max": (N, "1", "max ξ, Mecanum"),
        "min_difference_off_diagonal": (N, "1", "min (ι_std − ι_mec) where not ω₁ = ω₂ = ω₃"),
        "max_abs_difference_diagonal": (N, "1", "max |ι_std − ι_mec| on ω₁ = ω₂ = ω₃"),
        "worst_standard_minus_best_mecanum": (N, "1", "min ι_std − max ι_mec"),
    },
)
def fig_4_7_transmission(ctx: Context) -> dict:
    step = ctx.settings.omega_step
    g = np.arange(0.0, 2.5 + 1e-9, step)
    W = np.array([w for w in itertools.product(g, g, g) if np.linalg.norm(w) > 0])
    el = math.radians(ATLAS_ELEVATION)
    std = aj.presets.atlas(el, sphere_radius=R_CH3, wheel_radius=R_B)
    mec = aj.presets.atlas(el, sphere_radius=R_CH3, wheel_radius=R_B, roller_angle=math.pi / 4)
    f = jax.jit(
        jax.vmap(
            lambda lay, w: (aj.transfer_ratio(lay, w), aj.transmission_effectiveness(lay, w)),
            in_axes=(None, 0),
        )
    )
    i_s, x_s = (np.asarray(a) for a in f(std, jnp.asarray(W)))
    i_m, x_m = (np.asarray(a) for a in f(mec, jnp.asarray(W)))
    diag = (W[:, 0] == W[:, 1]) & (W[:, 1] == W[:, 2])
    d = i_s - i_m
    numbers = {
        "grid_step_rad_s": float(step),
        "num_points": int(W.shape[0]),
        "iota_standard_min": float(i_s.min()),
        "iota_standard_max": float(i_s.max()),
        "iota_mecanum_min": float(i_m.min()),
        "iota_mecanum_max": float(i_m.max()),
        "xi_standard_min": float(x_s.min()),
        "xi_standard_max": float(x_s.max()),
        "xi_mecanum_min": float(x_m.min()),
        "xi_mecanum_max": float(x_m.max()),
        "min_difference_off_diagonal": float(d[~diag].min()),
        "max_abs_difference_diagonal": float(np.abs(d[diag]).max()),
        "worst_standard_minus_best_mecanum": float(i_s.min() - i_m.max()),
    }
    tol = 1e-12
    checks = [
        _check(
            "higher_everywhere",
            "standard ι > Mecanum ι off ω₁ = ω₂ = ω₃ (equal on it)",
            [numbers["min_difference_off_diagonal"], numbers["max_abs_difference_diagonal"]],
            ["> 0 off the diagonal", "= 0 on it"],
            numbers["min_difference_off_diagonal"] > 0
            and numbers["max_abs_difference_diagonal"] < tol,
            tol,
            source="thesis",
            basis="float64 rounding of ι",
            quote="consistently have higher transmission ratio and transmission effectiveness",
        ),
        _check(
            "worst_vs_best",
            "worst standard ι is the upper limit of the Mecanum ι",
            numbers["worst_standard_minus_best_mecanum"],
            "≥ 0",
            numbers["worst_standard_minus_best_mecanum"] >= -tol,
            tol,
            source="thesis",
            basis="float64 rounding of ι",
            quote="the worst results for regular omnidirectional wheels are the upper limit "
            "for the Mecanum wheels",
        ),
        _check(
            "xi_higher",
            "ξ ordered as ι (same wheel radius)",
            float((x_s - x_m)[~diag].min()),
            "> 0",
            float((x_s - x_m)[~diag].min()) > 0,
            source="thesis",
            quote="consistently have higher transmission ratio and transmission effectiveness",
        ),
    ]
    return _result(
        checks,
        numbers,
        "“[Figure 4.7] clearly shows that regular omnidirectional wheels, i.e., with α = 90° "
        "consistently have higher transmission ratio and transmission effectiveness, where the "
        "worst results for regular omnidirectional wheels are the upper limit for the Mecanum "
        "wheels.” (§4.2, ωᵢ in 0-2.5 rad/s)",
        reason=(
            "Equality holds exactly for equal wheel speeds (rotation about the vertical axis: "
            "the cot α v̂ᵢ terms of eq. 2.118 cancel), which is both the worst case of the "
            "standard wheels and the best case of the Mecanum wheels."
        ),
        assumptions=[
            "Atlas layout at 40°, R = 1.22 m, r = 7.58 cm for both wheel types (“same "
            "diameter”); Mecanum α = 45°.",
            f"Grid ωᵢ ∈ {{0, {step:g}, ..., 2.5}} rad/s, all combinations except ω = 0.",
        ],
        arrays={"norm": np.linalg.norm(W, axis=1), "iota": (i_s, i_m), "xi": (x_s, x_m)},
        headline=f"ι_std ∈ [{i_s.min():.4f}, {i_s.max():.4f}], ι_mec ∈ [{i_m.min():.4f}, "
        f"{i_m.max():.4f}]",
        thesis_headline="standard always higher; worst standard ≥ best Mecanum",
    )


@item(
    "fig_4_8_4_9_natural_frequency",
    "Natural frequency against K, k and K′: printed eq. 4.9 and physical sign",
    4,
    "Figs. 4.8-4.9, eq. 4.9",
    {
        "thesis_case_frequencies_hz": (NL, "Hz", "(low, high) at K = 188208, k = 2·10⁵, K' = 0"),
        "fig_4_8_mount_stiffness_n_per_m": (NL, "N/m", "k values of Fig. 4.8"),
        "fig_4_8_increasing_in_K": (B, "-", "both roots increase with K for every k"),
        "fig_4_8_increasing_in_k": (B, "-", "both roots increase with k at every K"),
        "fig_4_9_closure_stiffness_n_per_m": (NL, "N/m", "K' values of Fig. 4.9"),
        "printed_high_hz": (NL, "Hz", "high root at K = 188208, k = 0 per K' (printed sign)"),
        "physical_high_hz": (NL, "Hz", "same, physical sign"),
        "printed_trend_hz_per_n_per_m": (N, "Hz/(N/m)", "d f_high / dK' (printed)"),
        "physical_trend_hz_per_n_per_m": (N, "Hz/(N/m)", "d f_high / dK' (physical)"),
        "printed_unstable_with_closure": (B, "-", "printed model has a negative-stiffness mode"),
        "modal_vs_eq_4_9_max_rel_error": (N, "1", "aj.modal_analysis vs eq. 4.9 (both signs)"),
    },
)
def fig_4_8_4_9_natural_frequency(ctx: Context) -> dict:
    n = 121 if ctx.settings.quick else 401
    Kg = np.linspace(1e3, 5e5, n)
    ks = (2e4, 1e5, 2e5, 1e6)
    Kps = (0.0, 1e3, 1e4, 5e4, 1e5)
    nf = aj.natural_frequencies_eq_4_9

    f = jax.jit(nf, static_argnames=("closure_sign",))

    def roots(K, k, Kp, sign):
        b = np.broadcast_arrays(np.asarray(K, float), np.asarray(k, float), np.asarray(Kp, float))
        lo, hi = f(*(jnp.asarray(x) for x in b), M_S, M_W, closure_sign=sign)
        return np.asarray(lo), np.asarray(hi)

    f48 = {k: roots(Kg, k, 0.0, "printed") for k in ks}
    inc_K = all(bool(np.all(np.diff(f48[k][0]) > 0) and np.all(np.diff(f48[k][1]) > 0)) for k in ks)
    inc_k = all(
        bool(
            np.all(f48[ks[i + 1]][0] > f48[ks[i]][0]) and np.all(f48[ks[i + 1]][1] > f48[ks[i]][1])
        )
        for i in range(len(ks) - 1)
    )
    f49 = {s: {Kp: roots(Kg, 0.0, Kp, s) for Kp in Kps} for s in ("printed", "physical")}
    Kp_arr = jnp.asarray(np.array(Kps))
    hi_pr = roots(K_CH3, 0.0, Kp_arr, "printed")[1]
    hi_ph = roots(K_CH3, 0.0, Kp_arr, "physical")[1]
    tr_pr = float(np.polyfit(np.array(Kps), hi_pr, 1)[0])
    tr_ph = float(np.polyfit(np.array(Kps), hi_ph, 1)[0])
    errs = []
    unstable = False
    for sign in ("printed", "physical"):
        for Kp in (0.0, 1e4):
            p = _orth(ETA_ATLAS, closure_stiffness=Kp, closure_sign=sign)
            f_modal = np.asarray(_modes_hz(_strong(p))[0])
            lo, hi = roots(K_CH3, 2e5, Kp, sign)
            errs.append(abs(f_modal[0] - float(lo)) / float(lo))
            errs.append(abs(f_modal[-1] - float(hi)) / float(hi))
    p0 = _orth(ETA_ATLAS, closure_stiffness=1e3, closure_sign="printed", mount_stiffness=0.0)
    unstable = bool(np.any(np.asarray(_modes_hz(_strong(p0))[1])))
    lo0, hi0 = roots(K_CH3, 2e5, 0.0, "printed")
    numbers = {
        "thesis_case_frequencies_hz": [float(lo0), float(hi0)],
        "fig_4_8_mount_stiffness_n_per_m": list(ks),
        "fig_4_8_increasing_in_K": inc_K,
        "fig_4_8_increasing_in_k": inc_k,
        "fig_4_9_closure_stiffness_n_per_m": list(Kps),
        "printed_high_hz": _fl(hi_pr),
        "physical_high_hz": _fl(hi_ph),
        "printed_trend_hz_per_n_per_m": tr_pr,
        "physical_trend_hz_per_n_per_m": tr_ph,
        "printed_unstable_with_closure": unstable,
        "modal_vs_eq_4_9_max_rel_error": float(max(errs)),
    }
    checks = [
        _check(
            "fig_4_8",
            "f increases with K and with k (Fig. 4.8)",
            [inc_K, inc_k],
            [True, True],
            inc_K and inc_k,
            source="thesis",
            quote="increasing both these parameters increases the natural frequency of the system",
        ),
        _check(
            "fig_4_9_printed",
            "printed eq. 4.9: larger K' lowers the frequency",
            tr_pr,
            "< 0",
            tr_pr < 0,
            source="thesis",
            quote="increasing K′ decreases the natural frequency of the system",
        ),
        _check(
            "fig_4_9_physical",
            "library default (physical closure sign): larger K′ lowers the frequency",
            tr_ph,
            "< 0",
            tr_ph < 0,
            source="thesis",
            quote="increasing K′ decreases the natural frequency of the system",
        ),
        _check(
            "modal",
            "eq. 4.9 equals the modal analysis of the per-contact model",
            numbers["modal_vs_eq_4_9_max_rel_error"],
            0.0,
            numbers["modal_vs_eq_4_9_max_rel_error"] < 1e-9,
            1e-9,
            source="independent",
            basis="float64 rounding of the eigenvalues",
        ),
    ]
    return _result(
        checks,
        numbers,
        "“It is clear that increasing both these parameters [K and k] increases the natural "
        "frequency of the system” (Fig. 4.8, K′ = 0). “[...] increasing K′ decreases the "
        "natural frequency of the system.” (Fig. 4.9, k = 0; eq. 4.9)",
        reason=closure_sign_reason(numbers),
        assumptions=[
            "M_s = 5 kg, m = 0.25 kg (§3.2.1); K in 1·10³-5·10⁵ N/m; k and K′ values chosen "
            "(the figures are missing, docs/model.md F8)."
        ],
        arrays={"K": Kg, "f48": f48, "f49": f49},
        headline=f"printed dF/dK′ = {tr_pr:.1e}, physical {tr_ph:+.1e} Hz/(N/m)",
        thesis_headline="f ↑ with K, k; f ↓ with K′",
    )


def closure_sign_reason(n) -> str:
    """The K′ finding in words, from the fitted trends (printed and physical sign)."""
    tr_pr, tr_ph = n["printed_trend_hz_per_n_per_m"], n["physical_trend_hz_per_n_per_m"]
    word = lambda tr: pick(tr < 0, f"falls by {-tr:.2e}", f"rises by {tr:.2e}")  # noqa: E731
    return (
        "The thesis' K′ finding follows from the printed (negative) sign of K′ in eq. 3.41/4.9 "
        f"(docs/model.md F5): with it, f_high {word(tr_pr)} Hz per N/m"
        + pick(tr_pr < 0, ", as the thesis says", ", unlike the thesis")
        + "; with the physical sign, the library's default (a closure spring pushing the "
        f"sphere back onto the wheels), it {word(tr_ph)} Hz per N/m, so the default model "
        + pick(tr_ph < 0, "agrees with", "disagrees with")
        + " the thesis' claim"
        + pick(
            n["printed_unstable_with_closure"],
            "; the printed model with k = 0 has a negative-stiffness (unstable) mode.",
            ".",
        )
    )


def _atlas(kind, K, *, k=None, Kp=None, C=None, rr=R_R_MEC):
    kw = {} if C is None else {"contact_damping": float(C)}
    if K == 0.0:
        kw["rigid_contact"] = True  # "K = 0" is the rigid sphere (docs/model.md F6)
    else:
        kw["contact_stiffness"] = float(K)
    if k is not None:
        kw["mount_stiffness"] = float(k)
    if Kp is not None:
        kw["closure_stiffness"] = float(Kp)
    kw.update(profile_kw(aj.thesis_atlas_params))  # the printed eq. 3.11 profile, pinned
    kw.update(THESIS_MODEL)  # and the per-contact model of §3.1.2
    return aj.thesis_atlas_params(ATLAS_ELEVATION, wheel=kind, mecanum_roller_radius=rr, **kw)


def _atlas_peaks(ctx: Context, cases):
    """Peaks (total, elastic) for `cases` = [(kind, K, k, K', C, ω)] (None = default), cached."""
    cache = ctx.cache.setdefault("atlas", {})
    todo = [c for c in dict.fromkeys(cases) if c not in cache]
    if todo:
        ps = [_atlas(kind, K, k=k, Kp=Kp, C=C) for kind, K, k, Kp, C, _ in todo]
        ds = [aj.constant_speed_drive(w) for *_, w in todo]
        for c, r in zip(todo, _run(ctx, "sweep", ps, ds)):
            cache[c] = (float(r.peak_displacement_m), float(r.peak_elastic_displacement_m))
    return [cache[c] for c in cases]


def _roller_radius_for(kappa, target):
    """Roller radius giving `target` when κ = `kappa` at r_r = R_R_MEC: the Mecanum response
    is linear in Δr (eq. 4.4), so Δr* = Δr(R_R_MEC) target/κ; r_r = Δr + √(2 R Δr)."""
    dr = _f(aj.mecanum_depth(R_R_MEC, R_CH3)) * target / kappa
    rr = dr + math.sqrt(2.0 * R_CH3 * dr)
    assert abs(_f(aj.mecanum_depth(rr, R_CH3)) - dr) <= 1e-9 * dr  # inverse of eq. 4.4
    return rr


def stiffness_reason(n) -> str:
    """The Figs. 4.10-4.11 findings in words; each verdict clause follows a comparison."""
    k10, k11 = n["fig_4_10_kappa_total"], n["fig_4_11_kappa_total"]
    Ks = n["contact_stiffness_n_per_m"]
    tot_r = np.array(n["fig_4_10_standard_total_over_rigid"])
    el_r = np.array(n["fig_4_10_standard_elastic_over_rigid"])
    which = holds_for(
        [
            ("the total displacement", bool(np.all(tot_r < 0.5))),
            ("the elastic part", bool(np.all(el_r < 0.5))),
        ]
    )
    soft_low = k10[1] < float(np.median(k10))
    rr = n["mecanum_roller_radius_m"]
    return (
        "κ depends on the Mecanum roller radius, which exists only in the missing Fig. 4.2 "
        f"(docs/model.md F8). With r_r = {rr * 1e3:g} mm, κ (total) spans "
        f"{min(k10):.3f}-{max(k10):.3f} (Fig. 4.10 speeds) and {min(k11):.3f}-{max(k11):.3f} "
        "(Fig. 4.11). The Mecanum response is linear in Δr ∝ r_r² (eq. 4.4), so κ scales "
        "as Δr(r_r): r_r = "
        f"{n['fig_4_10_roller_radius_mid_range_m'] * 1e3:.2f} mm would put the median κ "
        "mid-range for Fig. 4.10 and "
        f"{n['fig_4_11_roller_radius_mid_range_m'] * 1e3:.2f} mm for Fig. 4.11 (a "
        f"sensitivity, not a calibration). The “significant reduction” with K holds for {which} "
        f"(peak / rigid peak: total {tot_r.min():.2f}-{tot_r.max():.2f}, elastic "
        f"{el_r.min():.3f}-{el_r.max():.3f})"
        + pick(
            np.all(tot_r < 0.5),
            ". ",
            "; the total sphere-centre displacement follows the wheel shape at these speeds "
            "(docs/model.md F7). ",
        )
        + "Without contact damping (C is not given for chapter 4) at the softest contact, "
        f"K = {Ks[1]:.3g} N/m, the lowest mode ({n['lowest_mode_hz'][1]:.1f} Hz) meets the "
        f"harmonics of the gap-edge kinks; κ there is {k10[1]:.3f}, "
        + pick(soft_low, "below", "not below")
        + f" the median {float(np.median(k10)):.3f}. With C = 8500 N s/m (§3.2.1) the damper "
        f"locks the contact above K/(2π C) ≈ {n['c8500_lock_frequency_hz']:.1f} Hz: κ is "
        f"{_span(n['fig_4_10_kappa_total_c8500'])} (Fig. 4.10 speeds) and "
        f"{_span(n['fig_4_11_kappa_total_c8500'])} (Fig. 4.11) over the K grid."
    )


@item(
    "fig_4_10_4_11_peak_vs_stiffness",
    "Peak displacement against K, standard against Mecanum, and κ (eq. 4.10)",
    4,
    "Figs. 4.10-4.11, eq. 4.10",
    {
        "contact_stiffness_n_per_m": (NL, "N/m", "K grid; 0 = rigid sphere (docs/model.md F6)"),
        "fig_4_10_standard_total_m": (NL, "m", "max |ΔR| total, standard, ω = (0.1, 1.2, 0.9)"),
        "fig_4_10_mecanum_total_m": (NL, "m", "max |ΔR| total, Mecanum, same speeds"),
        "fig_4_10_standard_elastic_m": (NL, "m", "elastic peak, standard"),
        "fig_4_10_mecanum_elastic_m": (NL, "m", "elastic peak, Mecanum"),
        "fig_4_10_kappa_total": (NL, "1", "κ of the total displacement per K"),
        "fig_4_10_kappa_elastic": (NL, "1", "κ of the elastic part per K (K > 0)"),
        "fig_4_11_standard_total_m": (NL, "m", "as Fig. 4.10, ω = (2, 2, 2) rad/s"),
        "fig_4_11_mecanum_total_m": (NL, "m", "as Fig. 4.10, ω = (2, 2, 2) rad/s"),
        "fig_4_11_standard_elastic_m": (NL, "m", "as Fig. 4.10, ω = (2, 2, 2) rad/s"),
        "fig_4_11_mecanum_elastic_m": (NL, "m", "as Fig. 4.10, ω = (2, 2, 2) rad/s"),
        "fig_4_11_kappa_total": (NL, "1", "as Fig. 4.10, ω = (2, 2, 2) rad/s"),
        "fig_4_11_kappa_elastic": (NL, "1", "as Fig. 4.10, ω = (2, 2, 2) rad/s"),
        "lowest_mode_hz": (NL, "Hz", "lowest natural frequency per K (standard wheels)"),
        "c8500_lock_frequency_hz": (N, "Hz", "K/(2π C) for K = 188208 N/m, C = 8500 N s/m"),
        "fig_4_10_kappa_total_c8500": (NL, "1", "κ (total) per K > 0 with C = 8500 N s/m"),
        "fig_4_11_kappa_total_c8500": (NL, "1", "κ (total) per K > 0 with C = 8500 N s/m"),
        "fig_4_10_standard_elastic_over_rigid": (NL, "1", "elastic peak (K > 0) / rigid peak"),
        "fig_4_10_standard_total_over_rigid": (NL, "1", "total peak (K > 0) / rigid peak"),
        "mecanum_roller_radius_m": (N, "m", "roller radius used"),
        "fig_4_10_median_kappa_total": (N, "1", "median κ (total) over K"),
        "fig_4_11_median_kappa_total": (N, "1", "median κ (total) over K"),
        "fig_4_10_roller_radius_mid_range_m": (N, "m", "r_r putting the median κ at 0.075"),
        "fig_4_11_roller_radius_mid_range_m": (N, "m", "r_r putting the median κ at 0.09"),
        "duration_s": (N, "s", "simulated time"),
    },
)
def fig_4_10_4_11_peak_vs_stiffness(ctx: Context) -> dict:
    Ks = (0.0,) + tuple(float(k) for k in ctx.settings.stiffness_grid)
    numbers = {"contact_stiffness_n_per_m": list(Ks)}
    arrays = {"K": np.array(Ks)}
    checks = []
    for fig, w, rng, quote in (
        ("fig_4_10", W_410, KAPPA_410, Q_KAPPA_410),
        ("fig_4_11", W_411, KAPPA_411, Q_KAPPA_411),
    ):
        cases = [(kind, K, None, None, None, w) for kind in ("standard", "mecanum") for K in Ks]
        pk = np.array(_atlas_peaks(ctx, cases)).reshape(2, len(Ks), 2)
        kap_t = pk[1, :, 0] / pk[0, :, 0]
        kap_e = pk[1, 1:, 1] / pk[0, 1:, 1]
        numbers[f"{fig}_standard_total_m"] = _fl(pk[0, :, 0])
        numbers[f"{fig}_mecanum_total_m"] = _fl(pk[1, :, 0])
        numbers[f"{fig}_standard_elastic_m"] = _fl(pk[0, :, 1])
        numbers[f"{fig}_mecanum_elastic_m"] = _fl(pk[1, :, 1])
        numbers[f"{fig}_kappa_total"] = _fl(kap_t)
        numbers[f"{fig}_kappa_elastic"] = _fl(kap_e)
        med = float(np.median(kap_t))
        numbers[f"{fig}_median_kappa_total"] = med
        numbers[f"{fig}_roller_radius_mid_range_m"] = _roller_radius_for(med, 0.5 * sum(rng))
        damped = [
            (kind, K, None, None, 8500.0, w) for kind in ("standard", "mecanum") for K in Ks[1:]
        ]
        pd = np.array(_atlas_peaks(ctx, damped)).reshape(2, len(Ks) - 1, 2)
        numbers[f"{fig}_kappa_total_c8500"] = _fl(pd[1, :, 0] / pd[0, :, 0])
        arrays[fig] = pk
        arrays[f"{fig}_kappa_c8500"] = pd[1, :, 0] / pd[0, :, 0]
        lo, hi = rng
        checks.append(
            _check(
                f"{fig}_kappa_total",
                f"κ (total) in {lo} < κ < {hi}",
                _fl(kap_t),
                list(rng),
                bool(np.all((kap_t > lo) & (kap_t < hi))),
                source="thesis",
                quote=quote,
            )
        )
        checks.append(
            _check(
                f"{fig}_kappa_elastic",
                f"κ (elastic part) in {lo} < κ < {hi}",
                _fl(kap_e),
                list(rng),
                bool(np.all((kap_e > lo) & (kap_e < hi))),
                source="thesis",
                quote=quote,
            )
        )
        checks.append(
            _check(
                f"{fig}_mecanum_lower",
                "Mecanum below standard at every K",
                float(kap_t.max()),
                "< 1",
                bool(kap_t.max() < 1),
                source="thesis",
                quote="the maximum magnitude for the Mecanum wheel is significantly lower",
            )
        )
    modes = [_f(_modes_hz(_strong(_atlas("standard", K)))[0][0]) for K in Ks]
    numbers["lowest_mode_hz"] = modes
    numbers["c8500_lock_frequency_hz"] = K_CH3 / 8500.0 / (2 * math.pi)
    pk = arrays["fig_4_10"]
    el_r, tot_r = pk[0, 1:, 1] / pk[0, 0, 0], pk[0, 1:, 0] / pk[0, 0, 0]
    numbers["fig_4_10_standard_elastic_over_rigid"] = _fl(el_r)
    numbers["fig_4_10_standard_total_over_rigid"] = _fl(tot_r)
    numbers["mecanum_roller_radius_m"] = R_R_MEC
    numbers["duration_s"] = float(ctx.settings.sweep_t_s)
    checks.append(
        _check(
            "reduction_total",
            "significant reduction from K = 0 (total ΔR)",
            _fl(tot_r),
            "< 0.5",
            bool(np.all(tot_r < 0.5)),
            0.5,
            source="thesis",
            basis="reading of “significant reduction”: at least halved",
            quote=Q_REDUCTION,
        )
    )
    checks.append(
        _check(
            "reduction_elastic",
            "significant reduction from K = 0 (elastic part)",
            _fl(el_r),
            "< 0.5",
            bool(np.all(el_r < 0.5)),
            0.5,
            source="thesis",
            basis="reading of “significant reduction”: at least halved",
            quote=Q_REDUCTION,
        )
    )
    k10, k11 = numbers["fig_4_10_kappa_total"], numbers["fig_4_11_kappa_total"]
    return _result(
        checks,
        numbers,
        "“The rigid body case can be viewed at the K = 0 point on the left hand side plot and "
        "the significant reduction of the maximum magnitude for various stiffness coefficients "
        "for the sphere. [...] The values for κ for this case, were all in the range of "
        "0.04 < κ < 0.11” (Fig. 4.10, ω = (0.1, 1.2, 0.9) rad/s). “Similarly, the ratio κ for "
        "this case was in the range of 0.06 < κ < 0.12.” (Fig. 4.11, ω = (2, 2, 2) rad/s)",
        reason=stiffness_reason(numbers),
        assumptions=[
            "Atlas layout 40°, R = 1.22 m, per-contact model, mount k = 2·10⁵ N/m, "
            "c = 50 N s/m, C = 0, K' = 0 (chapter 4 gives none of these, docs/model.md F9).",
            f"Mecanum roller radius {R_R_MEC * 1e3:g} mm (docs/model.md F8).",
            "K = 0 is the rigid sphere (rigid contact constraint, docs/model.md F6).",
            f"{ctx.settings.sweep_t_s:g} s from rest at θ = 0 (the thesis does not state it).",
        ],
        arrays=arrays,
        headline=f"κ {min(k10):.3f}-{max(k10):.3f} (4.10), {min(k11):.3f}-{max(k11):.3f} (4.11), "
        "C = 0",
        thesis_headline="0.04 < κ < 0.11; 0.06 < κ < 0.12",
    )


@item(
    "eq_4_12_kappa_sweep",
    "κ over random wheel speeds 0 < ωᵢ < 12 rad/s",
    4,
    "eqs. 4.11-4.12",
    {
        "num_speed_sets": (I, "1", "random speed sets (seed 412)"),
        "contact_stiffness_n_per_m": (NL, "N/m", "K values (0 = rigid sphere)"),
        "kappa_total_min": (N, "1", "min κ (total) over all sets and K"),
        "kappa_total_max": (N, "1", "max κ (total)"),
        "kappa_total_median": (N, "1", "median κ (total)"),
        "kappa_total_fraction_in_range": (N, "1", "fraction of κ (total) in 0.04-0.12"),
        "kappa_elastic_min": (N, "1", "min κ (elastic part, K > 0)"),
        "kappa_elastic_max": (N, "1", "max κ (elastic part, K > 0)"),
        "kappa_elastic_fraction_in_range": (N, "1", "fraction of κ (elastic) in 0.04-0.12"),
        "roller_radius_mid_range_m": (N, "m", "r_r putting the median κ (total) at 0.08"),
        "kappa_total_c8500_min": (N, "1", "min κ (total), K > 0, C = 8500 N s/m"),
        "kappa_total_c8500_max": (N, "1", "max κ (total), K > 0, C = 8500 N s/m"),
        "kappa_total_c8500_fraction_in_range": (N, "1", "fraction in 0.04-0.12, C = 8500"),
        "kappa_total_argmax_speeds_rad_s": (NL, "rad/s", "wheel speeds of the largest κ"),
        "kappa_total_argmax_stiffness_n_per_m": (N, "N/m", "K of the largest κ (0 = rigid)"),
        "kappa_total_argmax_mecanum_roller_pass_hz": (NL, "Hz", "N ωᵢ/2π of that case"),
        "kappa_total_argmax_nearest_mode_hz": (N, "Hz", "natural frequency nearest to them"),
        "lowest_mode_hz": (NL, "Hz", "lowest natural frequency per K"),
        "duration_s": (N, "s", "simulated time"),
    },
)
def eq_4_12_kappa_sweep(ctx: Context) -> dict:
    st = ctx.settings
    W = np.random.default_rng(412).uniform(0.0, 12.0, (st.kappa_sets, 3))
    Ks = tuple(float(k) for k in st.kappa_stiffness)
    cases = [
        (kind, K, None, None, None, tuple(float(x) for x in w))
        for kind in ("standard", "mecanum")
        for K in Ks
        for w in W
    ]
    pk = np.array(_atlas_peaks(ctx, cases)).reshape(2, len(Ks), len(W), 2)
    kt = (pk[1, :, :, 0] / pk[0, :, :, 0]).ravel()
    Kd = [K for K in Ks if K > 0.0]
    damped = [
        (kind, K, None, None, 8500.0, tuple(float(x) for x in w))
        for kind in ("standard", "mecanum")
        for K in Kd
        for w in W
    ]
    pd = np.array(_atlas_peaks(ctx, damped)).reshape(2, len(Kd), len(W), 2)
    kd = (pd[1, :, :, 0] / pd[0, :, :, 0]).ravel()
    rigid = np.array([K == 0.0 for K in Ks])
    ke = (pk[1, ~rigid, :, 1] / pk[0, ~rigid, :, 1]).ravel()
    lo, hi = KAPPA_412
    inr = lambda k: float(np.mean((k > lo) & (k < hi))) if k.size else float("nan")
    med = float(np.median(kt))
    iK, iW = np.unravel_index(int(np.argmax(kt)), (len(Ks), len(W)))
    modes = [np.asarray(_modes_hz(_strong(_atlas("standard", K)))[0]) for K in Ks]
    f_mec = N_MEC * W[iW] / (2 * math.pi)
    near = modes[iK][np.argmin(np.abs(modes[iK][:, None] - f_mec[None, :]).min(1))]
    numbers = {
        "num_speed_sets": int(st.kappa_sets),
        "contact_stiffness_n_per_m": list(Ks),
        "kappa_total_min": float(kt.min()),
        "kappa_total_max": float(kt.max()),
        "kappa_total_median": med,
        "kappa_total_fraction_in_range": inr(kt),
        "kappa_elastic_min": float(ke.min()),
        "kappa_elastic_max": float(ke.max()),
        "kappa_elastic_fraction_in_range": inr(ke),
        "roller_radius_mid_range_m": _roller_radius_for(med, 0.5 * (lo + hi)),
        "kappa_total_c8500_min": float(kd.min()),
        "kappa_total_c8500_max": float(kd.max()),
        "kappa_total_c8500_fraction_in_range": inr(kd),
        "kappa_total_argmax_speeds_rad_s": _fl(W[iW]),
        "kappa_total_argmax_stiffness_n_per_m": float(Ks[iK]),
        "kappa_total_argmax_mecanum_roller_pass_hz": _fl(f_mec),
        "kappa_total_argmax_nearest_mode_hz": float(near),
        "lowest_mode_hz": [float(m[0]) for m in modes],
        "duration_s": float(st.sweep_t_s),
    }
    checks = [
        _check(
            "kappa_total",
            "κ (total) in 0.04 < κ < 0.12 for all speed sets",
            [numbers["kappa_total_min"], numbers["kappa_total_max"]],
            list(KAPPA_412),
            numbers["kappa_total_fraction_in_range"] == 1.0,
            source="thesis",
            quote="0.04 < κ < 0.12",
        ),
        _check(
            "kappa_elastic",
            "κ (elastic part) in 0.04 < κ < 0.12 for all speed sets",
            [numbers["kappa_elastic_min"], numbers["kappa_elastic_max"]],
            list(KAPPA_412),
            numbers["kappa_elastic_fraction_in_range"] == 1.0,
            source="thesis",
            quote="0.04 < κ < 0.12",
        ),
    ]
    return _result(
        checks,
        numbers,
        "“A variety of input angular speeds was used with similar results where the input "
        "angular speed was in the range 0 < ωᵢ < 12 rad/s (4.11) resulting in ratios in the "
        "range 0.04 < κ < 0.12 (4.12)”. (§4.3.2)",
        reason=(
            f"With r_r = {R_R_MEC * 1e3:g} mm, κ (total) lies in {kt.min():.3f}-{kt.max():.3f} "
            f"(median {med:.3f}); r_r = {numbers['roller_radius_mid_range_m'] * 1e3:.2f} mm would "
            "centre the median in the thesis range (κ ∝ Δr(r_r), eq. 4.4; docs/model.md F8). The "
            "outliers are resonances: the Mecanum excitation is a pure sine at N ωᵢ/2π, and the "
            f"largest κ ({kt.max():.3f}) occurs for ω = ({', '.join(f'{x:.2f}' for x in W[iW])}) "
            f"rad/s, whose roller-pass frequencies "
            f"({', '.join(f'{x:.1f}' for x in f_mec)} Hz) include one close to the "
            f"{near:.1f} Hz mode of the lightly damped system (C = 0, mount c = 50 N s/m); the "
            "standard wheel's broadband kink excitation does not single out that speed. With "
            f"C = 8500 N s/m the elastic contacts give κ {_span([kd.min(), kd.max()])} "
            f"({inr(kd) * 100:.0f} % of the sets in range)."
        ),
        assumptions=[
            "Speed sets drawn uniformly from 0-12 rad/s per wheel (NumPy seed 412); the thesis "
            "does not list its sets.",
            "Atlas 40°, as Figs. 4.10-4.11; K values listed (0 = rigid sphere).",
        ],
        arrays={
            "norm": np.tile(np.linalg.norm(W, axis=1), len(Ks)),
            "kappa_total": kt,
            "kappa_elastic": ke,
            "norm_elastic": np.tile(np.linalg.norm(W, axis=1), int((~rigid).sum())),
            "K_total": np.repeat(np.array(Ks), len(W)),
        },
        headline=f"κ {kt.min():.3f}-{kt.max():.3f} (median {med:.3f})",
        thesis_headline="0.04 < κ < 0.12",
    )


@item(
    "fig_4_12_4_15_mount_closure",
    "Effects of the mount stiffness k and the closure stiffness K′",
    4,
    "Figs. 4.12-4.15",
    {
        "fig_4_12_mount_stiffness_n_per_m": (NL, "N/m", "k grid (K = 190000 N/m)"),
        "fig_4_12_standard_total_m": (NL, "m", "max |ΔR| total, standard, per k"),
        "fig_4_12_mecanum_total_m": (NL, "m", "max |ΔR| total, Mecanum, per k"),
        "fig_4_12_standard_elastic_m": (NL, "m", "elastic peak, standard, per k"),
        "fig_4_12_mecanum_elastic_m": (NL, "m", "elastic peak, Mecanum, per k"),
        "fig_4_12_kappa_total": (NL, "1", "κ (total) per k"),
        "closure_stiffness_n_per_m": (NL, "N/m", "K' grid of Figs. 4.13-4.15"),
        "fig_4_13_standard_total_m": (NL, "m", "K = 0 (rigid), ω = (2, 2, 2), per K'"),
        "fig_4_13_mecanum_total_m": (NL, "m", "same, Mecanum"),
        "fig_4_14_standard_total_m": (NL, "m", "K = 0 (rigid), ω = (0.1, 1.2, 0.9), per K'"),
        "fig_4_14_mecanum_total_m": (NL, "m", "same, Mecanum"),
        "fig_4_15_standard_total_m": (NL, "m", "K = 170000, ω = (0.1, 1.2, 0.9), per K'"),
        "fig_4_15_mecanum_total_m": (NL, "m", "same, Mecanum"),
        "fig_4_15_standard_elastic_m": (NL, "m", "elastic peak, standard, per K'"),
        "fig_4_12_lowest_mode_hz": (
            NL,
            "Hz",
            "lowest natural frequency (standard, K = 190000) per k",
        ),
        "fig_4_14_standard_total_over_closure_0": (
            NL,
            "1",
            "Fig. 4.14 standard peak / peak at K' = 0",
        ),
        "closure_quasi_static_factor": (NL, "1", "k/(k + K') per K' (k = 2·10⁵ N/m)"),
        "closure_small_relative_spread": (
            NL,
            "1",
            "per Fig. 4.13, 4.14, 4.15: max over wheels of (max − min)/mean, K' ≤ 0.1 k only",
        ),
        "closure_max_relative_spread": (
            N,
            "1",
            "max over Figs. 4.13-4.15 and wheels of (max − min)/mean of the total peak over K'",
        ),
        "mount_relative_change_standard_total": (N, "1", "(last − first)/first over the k grid"),
        "mount_relative_change_standard_elastic": (N, "1", "same, elastic part"),
        "duration_s": (N, "s", "simulated time"),
    },
)
def fig_4_12_4_15_mount_closure(ctx: Context) -> dict:
    st = ctx.settings
    kg = tuple(float(k) for k in st.mount_grid)
    Kpg = tuple(float(k) for k in st.closure_grid)
    kinds = ("standard", "mecanum")
    k_default = 2e5  # mount stiffness of the other chapter 4 items
    c412 = [(kind, 190000.0, k, None, None, W_410) for kind in kinds for k in kg]
    p412 = np.array(_atlas_peaks(ctx, c412)).reshape(2, len(kg), 2)
    f_low = [_f(_modes_hz(_strong(_atlas("standard", 190000.0, k=k)))[0][0]) for k in kg]
    numbers = {
        "fig_4_12_mount_stiffness_n_per_m": list(kg),
        "fig_4_12_standard_total_m": _fl(p412[0, :, 0]),
        "fig_4_12_mecanum_total_m": _fl(p412[1, :, 0]),
        "fig_4_12_standard_elastic_m": _fl(p412[0, :, 1]),
        "fig_4_12_mecanum_elastic_m": _fl(p412[1, :, 1]),
        "fig_4_12_kappa_total": _fl(p412[1, :, 0] / p412[0, :, 0]),
        "fig_4_12_lowest_mode_hz": f_low,
        "closure_stiffness_n_per_m": list(Kpg),
    }
    arrays = {"k": np.array(kg), "Kp": np.array(Kpg), "fig_4_12": p412}
    small = np.array(Kpg) <= 0.1 * k_default
    spread_small, spread_all = [], []
    for fig, K, w in (
        ("fig_4_13", 0.0, W_411),
        ("fig_4_14", 0.0, W_410),
        ("fig_4_15", 170000.0, W_410),
    ):
        cs = [(kind, K, None, Kp, None, w) for kind in kinds for Kp in Kpg]
        pk = np.array(_atlas_peaks(ctx, cs)).reshape(2, len(Kpg), 2)
        numbers[f"{fig}_standard_total_m"] = _fl(pk[0, :, 0])
        numbers[f"{fig}_mecanum_total_m"] = _fl(pk[1, :, 0])
        if fig == "fig_4_15":
            numbers[f"{fig}_standard_elastic_m"] = _fl(pk[0, :, 1])
        if fig == "fig_4_14":
            numbers[f"{fig}_standard_total_over_closure_0"] = _fl(pk[0, :, 0] / pk[0, 0, 0])
        arrays[fig] = pk
        tot = pk[:, :, 0]
        spread_all.append(float(np.max((tot.max(1) - tot.min(1)) / tot.mean(1))))
        ts = tot[:, small]
        spread_small.append(float(np.max((ts.max(1) - ts.min(1)) / ts.mean(1))))
    qs = k_default / (k_default + np.array(Kpg))
    spread = max(spread_all)
    spread_s = max(spread_small[:2])  # rigid sphere, Figs. 4.13-4.14
    ch_t = float((p412[0, -1, 0] - p412[0, 0, 0]) / p412[0, 0, 0])
    ch_e = float((p412[0, -1, 1] - p412[0, 0, 1]) / p412[0, 0, 1])
    numbers["closure_quasi_static_factor"] = _fl(qs)
    numbers["closure_small_relative_spread"] = spread_small
    numbers["closure_max_relative_spread"] = spread
    numbers["mount_relative_change_standard_total"] = ch_t
    numbers["mount_relative_change_standard_elastic"] = ch_e
    numbers["duration_s"] = float(st.sweep_t_s)
    kap = p412[1, :, 0] / p412[0, :, 0]
    ratio14 = np.array(numbers["fig_4_14_standard_total_over_closure_0"])
    checks = [
        _check(
            "fig_4_12_increase",
            "larger k increases the maximum magnitude (total)",
            ch_t,
            "> 0",
            ch_t > 0,
            source="thesis",
            quote="increasing kᵢ increases the maximum magnitude of the sphere centre motion",
        ),
        _check(
            "fig_4_12_increase_elastic",
            "larger k increases the maximum magnitude (elastic)",
            ch_e,
            "> 0",
            ch_e > 0,
            source="thesis",
            quote="increasing kᵢ increases the maximum magnitude of the sphere centre motion",
        ),
        _check(
            "fig_4_12_mecanum_lower",
            "Mecanum significantly lower at every k",
            float(kap.max()),
            "< 1",
            bool(kap.max() < 1),
            source="thesis",
            quote="the maximum magnitude for the Mecanum wheel is significantly lower than that of "
            "the standard omnidirectional wheel",
        ),
        _check(
            "closure_small_rigid",
            "K′ ≤ 0.1 k: insignificant effect, rigid sphere (Figs. 4.13-4.14)",
            spread_s,
            "< 0.1",
            spread_s < 0.1,
            0.1,
            source="thesis",
            basis="reading of “remains the same”: a spread below 10 %",
            quote=Q_CLOSURE,
        ),
        _check(
            "closure_small_elastic",
            "K′ ≤ 0.1 k: insignificant effect, K = 170000 N/m (Fig. 4.15)",
            spread_small[2],
            "< 0.1",
            spread_small[2] < 0.1,
            0.1,
            source="thesis",
            basis="reading of “remains the same”: a spread below 10 %",
            quote=Q_CLOSURE,
        ),
        _check(
            "closure_all",
            "K′ insignificant over the whole K′ grid",
            spread,
            "< 0.1",
            spread < 0.1,
            0.1,
            source="thesis",
            basis="reading of “remains the same”: a spread below 10 %",
            quote=Q_CLOSURE,
        ),
        _check(
            "closure_quasi_static",
            "Fig. 4.14 peaks follow k/(k + K′) (physical sign)",
            _fl(ratio14),
            _fl(qs),
            bool(np.max(np.abs(ratio14 - qs)) < 0.1),
            0.1,
            source="independent",
            basis="the quasi-static estimate ignores the dynamics; 10 % band",
        ),
    ]
    return _result(
        checks,
        numbers,
        "“[...] increasing kᵢ increases the maximum magnitude of the sphere centre motion; yet, "
        "once again, it stands out that the maximum magnitude for the Mecanum wheel is "
        "significantly lower” (Fig. 4.12, K = 190000 N/m). “[...] the effects of the kinematic "
        "closure mounting stiffness are insignificant, as the maximum magnitude of the "
        "vibration of the centre of the sphere remains the same, regardless of the value of K′ "
        "and regardless of the omnidirectional wheel type.” (Figs. 4.13-4.15) (§4.3.3-4.3.4)",
        reason=mount_closure_reason(numbers),
        assumptions=[
            "Fig. 4.12 wheel speeds are not given; ω = (0.1, 1.2, 0.9) rad/s is used.",
            "Fig. 4.15: K = 170000 N/m as in the text (the caption prints 1700000).",
            "K′ with the physical sign (docs/model.md F5), along each contact normal; k and K′ "
            "ranges chosen (the figures are missing, docs/model.md F8); K = 0 is the rigid sphere.",
            "Other parameters as Figs. 4.10-4.11 (k = 2·10⁵ N/m where k is not swept, C = 0).",
        ],
        arrays=arrays,
        headline=f"k: {ch_t * 100:+.1f} % (total), {ch_e * 100:+.1f} % (elastic); "
        f"K′ ≤ 0.1 k: {spread_s * 100:.1f} % (rigid sphere)",
        thesis_headline="k ↑ → peak ↑; K′ insignificant",
    )


def mount_closure_reason(n) -> str:
    """The Figs. 4.12-4.15 findings in words; each verdict clause follows a comparison."""
    kg = n["fig_4_12_mount_stiffness_n_per_m"]
    f_low = n["fig_4_12_lowest_mode_hz"]
    ch_t = n["mount_relative_change_standard_total"]
    ch_e = n["mount_relative_change_standard_elastic"]
    sp = n["closure_small_relative_spread"]
    spread = n["closure_max_relative_spread"]
    kap = max(n["fig_4_12_kappa_total"])
    small = lambda x: pick(x < 0.1, "insignificant (< 10 %)", "significant")  # noqa: E731
    trend = holds_for([("the total", ch_t > 0), ("the elastic part", ch_e > 0)])
    return (
        f"Mount stiffness: over k = {kg[0]:.0e}-{kg[-1]:.0e} N/m the total peak changes by "
        f"{ch_t * 100:+.1f} % and the elastic part by {ch_e * 100:+.1f} %, so the response "
        + {
            "both": "grows with k, in total and elastic part",
            "neither": "falls as k grows, in total and elastic part",
        }.get(trend, f"grows with k for {trend}")
        + f"; the lowest mode moves from {f_low[0]:.1f} Hz (softest k) to {f_low[-1]:.1f} Hz "
        "(stiffest)"
        + pick(
            ch_t < 0 and f_low[0] < f_low[-1],
            ": a softer mount lowers it towards the excitation harmonics, the opposite of the "
            "thesis' explanation (“the magnitude of the vibration increases with the natural "
            "frequency”). ",
            ". ",
        )
        + pick(
            kap < 1,
            f"Mecanum stays below the standard wheel at every k (κ ≤ {kap:.3f}), as the thesis "
            "says. ",
            f"Mecanum is not below the standard wheel at every k (κ up to {kap:.3f}). ",
        )
        + f"Closure stiffness: with K′ ≤ 0.1 k the rigid-sphere peaks move by {sp[0] * 100:.1f} % "
        f"(Fig. 4.13, {small(sp[0])}) and {sp[1] * 100:.1f} % (Fig. 4.14, {small(sp[1])}), the "
        f"K = 170000 N/m peak by {sp[2] * 100:.0f} % ({small(sp[2])})"
        + pick(
            sp[2] >= 0.1,
            ": without contact damping that case sits near a resonance that a small K′ detunes. ",
            ". ",
        )
        + f"Over the whole K′ grid the spread is {spread * 100:.0f} % ({small(spread)}); a "
        "closure spring comparable to the mount carries part of the sphere and the peak "
        "scales quasi-statically as k/(k + K′) with the physical sign (docs/model.md F5)."
    )


def _mecanum_roller_radius(n):
    """Roller radius of an N-roller 45° Mecanum wheel of radius r_b whose elliptical roller
    sections (semi-axis a = √2 r_r, eq. 4.1) just touch around the perimeter: 2 N a = 2π r_b."""
    return math.pi * R_B / (math.sqrt(2.0) * np.asarray(n, dtype=float))


@item(
    "fig_4_16_4_18_excitation_potential",
    "Excitation potential: standard wheel against η, Mecanum wheel against roller count",
    4,
    "Figs. 4.16-4.18",
    {
        "standard_eta": (NL, "1", "η grid (standard wheel, 14 rollers)"),
        "mecanum_rollers": (NL, "1", "roller counts N (Mecanum)"),
        "mecanum_roller_radius_16_m": (N, "m", "r_r(16) from the touching-ellipse rule"),
        "standard_position_at_0_4485_m": (N, "m", "max |e| at η = 0.4485"),
        "mecanum_position_at_16_m": (N, "m", "max |e| at N = 16"),
        "standard_velocity_at_0_4485_m_s": (N, "m/s", "max |ė| at 1 rad/s, η = 0.4485"),
        "mecanum_velocity_at_16_m_s": (N, "m/s", "max |ė| at 1 rad/s, N = 16"),
        "standard_acceleration_at_0_4485_m_s2": (N, "m/s²", "max |ë| at 1 rad/s, η = 0.4485"),
        "mecanum_acceleration_at_16_m_s2": (N, "m/s²", "max |ë| at 1 rad/s, N = 16"),
        "best_mecanum_position_m": (N, "m", "min over N of max |e|"),
        "eta_crossing_position": (N, "1", "η below which the standard wheel beats every Mecanum"),
        "eta_crossing_velocity": (N, "1", "same for the velocity"),
        "standard_min_acceleration_m_s2": (N, "m/s²", "min over η of max |ë| (standard)"),
        "mecanum_max_acceleration_m_s2": (N, "m/s²", "max over N of max |ë| (Mecanum)"),
    },
)
def fig_4_16_4_18_excitation_potential(ctx: Context) -> dict:
    n = ctx.settings.potential_points
    eta = np.logspace(-3.0, 0.0, n)
    Nm = np.unique(np.round(np.logspace(math.log10(4.0), math.log10(200.0), n)))
    rr = _mecanum_roller_radius(Nm)
    peaks = jax.jit(aj.peak_excitation)
    ps = peaks(aj.WheelShape.standard(N_STD, eta, R_B, **profile_kw(aj.WheelShape.standard)), R_CH3)
    pm = peaks(aj.WheelShape.mecanum(Nm, rr, R_B), R_CH3)
    std = [np.asarray(x) for x in ps]
    mec = [np.asarray(x) for x in pm]
    ref_s = aj.peak_excitation(_std_shape(1), R_CH3)
    rr16 = float(_mecanum_roller_radius(16.0))
    ref_m = aj.peak_excitation(_mec_shape(1, rr16), R_CH3)
    best = [float(m.min()) for m in mec]

    def crossing(s, target):
        below = np.nonzero(s < target)[0]
        return float(eta[below[-1]]) if below.size else 0.0

    numbers = {
        "standard_eta": _fl(eta),
        "mecanum_rollers": _fl(Nm),
        "mecanum_roller_radius_16_m": rr16,
        "standard_position_at_0_4485_m": _f(ref_s.position[0]),
        "mecanum_position_at_16_m": _f(ref_m.position[0]),
        "standard_velocity_at_0_4485_m_s": _f(ref_s.velocity[0]),
        "mecanum_velocity_at_16_m_s": _f(ref_m.velocity[0]),
        "standard_acceleration_at_0_4485_m_s2": _f(ref_s.acceleration[0]),
        "mecanum_acceleration_at_16_m_s2": _f(ref_m.acceleration[0]),
        "best_mecanum_position_m": best[0],
        "eta_crossing_position": crossing(std[0], best[0]),
        "eta_crossing_velocity": crossing(std[1], best[1]),
        "standard_min_acceleration_m_s2": float(std[2].min()),
        "mecanum_max_acceleration_m_s2": float(mec[2].max()),
    }
    at_ref = [
        numbers[f"mecanum_{q}_at_16_{u}"] < numbers[f"standard_{q}_at_0_4485_{u}"]
        for q, u in (("position", "m"), ("velocity", "m_s"), ("acceleration", "m_s2"))
    ]
    cp, cv = numbers["eta_crossing_position"], numbers["eta_crossing_velocity"]
    acc_m = numbers["mecanum_max_acceleration_m_s2"]
    acc_s = numbers["standard_min_acceleration_m_s2"]
    checks = [
        _check(
            "reference_point",
            "Mecanum superior at η = 0.4485 / N = 16 (e, ė, ë)",
            at_ref,
            [True] * 3,
            all(at_ref),
            source="thesis",
            quote="the Mecanum wheel is superior to the standard omnidirectional wheel",
        ),
        _check(
            "low_eta_position",
            "very low η beats the best Mecanum (N up to 200) in |e|",
            cp,
            "0 < η* ≪ 1",
            0.0 < cp < 0.1,
            source="thesis",
            quote="standard omnidirectional wheels have lower maximal excitation magnitudes than "
            "the best that Mecanum wheels can obtain",
        ),
        _check(
            "velocity_less_pronounced",
            "same for |ė|, less pronounced (smaller η*)",
            cv,
            f"0 < η* < {cp:.3g}",
            0.0 < cv < cp,
            source="thesis",
            quote="regarding the velocity of the excitation, though less pronounced",
        ),
        _check(
            "acceleration_always",
            "Mecanum always superior in |ë|",
            [numbers["mecanum_max_acceleration_m_s2"], numbers["standard_min_acceleration_m_s2"]],
            "max Mecanum < min standard",
            numbers["mecanum_max_acceleration_m_s2"] < numbers["standard_min_acceleration_m_s2"],
            source="thesis",
            quote="the Mecanum wheel is always superior to the standard omnidirectional wheel",
        ),
    ]
    return _result(
        checks,
        numbers,
        "“[...] for very low values of η, standard omnidirectional wheels have lower maximal "
        "excitation magnitudes than the best that Mecanum wheels can obtain even for a very "
        "large number of rollers (N > 100)” (Fig. 4.16). “Similar observations may be obtained "
        "from Figure 4.17 regarding the velocity of the excitation, though less pronounced. "
        "The maximal excitation acceleration though shows a different picture, where it is "
        "clear that the Mecanum wheel is always superior” (Fig. 4.18). (§4.3.5)",
        reason=(
            "Closed forms (aj.peak_excitation): the standard wheel's Δr ∝ η², its velocity "
            "∝ η and its acceleration n²Δr/η² is nearly independent of η; the Mecanum wheel's "
            "Δr ≈ r_r²/2R with r_r ∝ 1/N, so its acceleration N²Δr is nearly constant too, "
            f"about {acc_m / acc_s:.2f} of the standard one."
        ),
        assumptions=[
            "Mecanum roller radius tied to the roller count by the touching-ellipse rule "
            "r_r = π r_b/(√2 N) (eq. 4.1 ellipses of semi-axis √2 r_r filling the perimeter); "
            f"it gives r_r = {rr16 * 1e3:.2f} mm at N = 16 (the thesis' rule is in the missing "
            "figures, docs/model.md F8).",
            "Standard wheel: 14 rollers, r_b = 7.58 cm, η from 10⁻³ to 1; R = 1.22 m; "
            "accelerations are the smooth part (eq. 3.3).",
        ],
        arrays={"eta": eta, "N": Nm, "std": std, "mec": mec},
        headline=f"η* = {cp:.3g} (|e|), {cv:.3g} (|ė|); Mecanum ë ≤ {acc_m:.3g} < {acc_s:.3g} m/s²",
        thesis_headline="low η beats Mecanum in e, ė; Mecanum always better in ë",
    )
