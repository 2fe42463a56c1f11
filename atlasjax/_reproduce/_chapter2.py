"""Reproduction items of thesis chapter 2 (kinematics): dual race, singularity maps,
six-wheel slip, triple race."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

import atlasjax as aj

from ._common import (
    NL,
    B,
    Context,
    I,
    N,
    _check,
    _f,
    _fl,
    _result,
    item,
    pick,
)

#: The thesis prints its Fig. 2.7 peaks to one decimal, so each stands for ±0.05.
ROUNDING_FIG_2_7 = 0.05
Q_MAGNITUDE = "The magnitude error peaks at 3.8 %, for the selected input set."
Q_DIRECTION = "peaks at an angle of 3.2°"


def fig_2_7_checks(n) -> list:
    """The thesis' peaks against the band of the two readings of Table 2.1, widened by the
    printed rounding (a reading band: the thesis value must lie between the readings)."""
    checks = []
    for q, unit, key, quote in (
        ("magnitude", "pct", "magnitude_error_pct", Q_MAGNITUDE),
        ("direction", "deg", "direction_error_deg", Q_DIRECTION),
    ):
        a, b = n[f"step_peak_{key}"], n[f"linear_peak_{key}"]
        th, tol = n[f"thesis_peak_{key}"], n[f"tolerance_{unit}"]
        checks.append(
            _check(
                f"{q}_within_readings",
                f"thesis' peak {q} error between the step and ramp readings of Table 2.1",
                [a, b],
                th,
                min(a, b) - tol <= th <= max(a, b) + tol,
                tol,
                source="thesis",
                basis="rounding of the printed value (one decimal)",
                quote=quote,
            )
        )
    return checks


def fig_2_7_reason(n) -> str:
    """The finding of Fig. 2.7 in words, from the numbers (each clause follows a comparison)."""
    tol = n["tolerance_pct"]
    parts = []
    for q, key, unit, sym in (
        ("magnitude", "magnitude_error_pct", "pct", " %"),
        ("direction", "direction_error_deg", "deg", "°"),
    ):
        a, b, th = n[f"step_peak_{key}"], n[f"linear_peak_{key}"], n[f"thesis_peak_{key}"]
        lo, hi = min(a, b) - tol, max(a, b) + tol
        closer = pick(abs(a - th) <= abs(b - th), "the step reading", "the ramp reading")
        inside = lo <= th <= hi
        miss = min(abs(th - lo), abs(th - hi))
        parts.append(
            f"{q}: steps {a:.2f}{sym}, ramps {b:.2f}{sym}, thesis {th:g}{sym}; "
            + pick(
                inside,
                f"the thesis value lies between the two readings (± its rounding), "
                f"{closer} is the closer",
                f"the thesis value lies {miss:.2f}{sym} outside both readings, beyond its rounding",
            )
        )
    return (
        "Table 2.1 does not say whether its inputs are steps or linear ramps (docs/model.md "
        "F3), so each peak is compared with the band of both readings, widened by the printed "
        "rounding (±0.05): " + "; ".join(parts) + "."
    )


@item(
    "fig_2_7_dual_race",
    "Dual-race wheels: errors of the single-race Jacobian over Table 2.1",
    2,
    "Fig. 2.7, Table 2.1, eqs. 2.55-2.59, 2.77-2.78",
    {
        "step_peak_magnitude_error_pct": (N, "%", "peak |Ω| error, Table 2.1 as steps"),
        "step_peak_direction_error_deg": (N, "deg", "peak direction error ε (eq. 2.77), steps"),
        "linear_peak_magnitude_error_pct": (N, "%", "peak |Ω| error, Table 2.1 as ramps"),
        "linear_peak_direction_error_deg": (N, "deg", "peak ε, Table 2.1 as linear ramps"),
        "step_time_of_peak_magnitude_s": (N, "s", "time of the peak magnitude error (steps)"),
        "step_time_of_peak_direction_s": (N, "s", "time of the peak direction error (steps)"),
        "thesis_peak_magnitude_error_pct": (N, "%", "thesis value (3.8 %)"),
        "thesis_peak_direction_error_deg": (N, "deg", "thesis value (3.2°)"),
        "tolerance_pct": (N, "%", "rounding of the printed magnitude (one decimal: ±0.05)"),
        "tolerance_deg": (N, "deg", "rounding of the printed direction (one decimal: ±0.05)"),
        "sample_step_s": (N, "s", "time step of the race tracking"),
    },
)
def fig_2_7_dual_race(ctx: Context) -> dict:
    lay = aj.presets.atlas_demonstrator()
    # the verdict tolerance is the rounding of the printed values; the two readings of
    # Table 2.1 (steps, ramps) span the interpretation band around which it is applied
    tol_pct, tol_deg = ROUNDING_FIG_2_7, ROUNDING_FIG_2_7
    out, arrays = {}, {}
    table = np.asarray(aj.TABLE_2_1)

    def track(layout, speeds, interp):
        # Table 2.1 times stay concrete (they fix the sample grid), the rest is staged: one
        # XLA compilation instead of one per eager primitive.
        with jax.ensure_compile_time_eval():
            r = aj.race_tracking(layout, table[:, 0], speeds, interpolation=interp)
        return r.ts, r.magnitude_error_pct, r.direction_error_deg

    track = jax.jit(track, static_argnums=2)
    for interp in ("step", "linear"):
        ts, mag, ang = (np.asarray(x) for x in track(lay, jnp.asarray(table[:, 1:]), interp))
        out[interp] = (float(mag.max()), float(ang.max()), ts[mag.argmax()], ts[ang.argmax()])
        arrays[interp] = {"t": ts, "magnitude_pct": mag, "direction_deg": ang}
    ts = arrays["step"]["t"]
    numbers = {
        "step_peak_magnitude_error_pct": out["step"][0],
        "step_peak_direction_error_deg": out["step"][1],
        "linear_peak_magnitude_error_pct": out["linear"][0],
        "linear_peak_direction_error_deg": out["linear"][1],
        "step_time_of_peak_magnitude_s": float(out["step"][2]),
        "step_time_of_peak_direction_s": float(out["step"][3]),
        "thesis_peak_magnitude_error_pct": 3.8,
        "thesis_peak_direction_error_deg": 3.2,
        "tolerance_pct": tol_pct,
        "tolerance_deg": tol_deg,
        "sample_step_s": float(ts[1] - ts[0]),
    }
    checks = fig_2_7_checks(numbers)
    s, li = out["step"], out["linear"]
    return _result(
        checks,
        numbers,
        "“The magnitude error peaks at 3.8 %, for the selected input set. The angular "
        "deviation [...] (Equation 2.77) [...] peaks at an angle of 3.2°.” (§2.2.2, Fig. 2.7)",
        reason=fig_2_7_reason(numbers),
        assumptions=[
            "Demonstrator of §2.2.2: R = 15 cm, r_r = 4.85 mm, d = 12.5 mm, r = 25 mm, 2N = 16, "
            "θ = 40° (aj.presets.atlas_demonstrator).",
            "Both readings of Table 2.1 are reported (steps and linear ramps); the thesis does "
            "not say which it used (docs/model.md F3).",
            f"Race tracking sampled every {numbers['sample_step_s'] * 1e3:.1f} ms.",
        ],
        arrays=arrays,
        headline=f"{s[0]:.2f} % / {s[1]:.2f}° (steps), {li[0]:.2f} % / {li[1]:.2f}° (ramps)",
        thesis_headline="3.8 % / 3.2°",
    )


@item(
    "singularity_maps",
    "Singularity maps: determinant against elevation and roller angle",
    2,
    "eqs. 2.48, 2.127, 2.132",
    {
        "eq_2_48_max_abs_error": (N, "1", "max |det[A] − (3√3/2) sin²θ cos θ| over the θ grid"),
        "eq_2_48_det_at_40deg": (N, "1", "det at θ = 40° (Atlas demonstrator)"),
        "eq_2_48_det_at_0deg": (N, "1", "det at θ = 0°"),
        "eq_2_48_det_at_90deg": (N, "1", "det at θ = 90°"),
        "eq_2_48_min_abs_det_interior": (N, "1", "min |det| for 0° < θ < 90° on the grid"),
        "eq_2_48_argmax_deg": (N, "deg", "θ of the largest |det| on the grid"),
        "eq_2_127_max_abs_error": (N, "1", "max |det[A] − (cot³α − 1)| (orthogonal layout)"),
        "eq_2_127_det_at_45deg": (N, "1", "det at α = 45° (Mecanum)"),
        "eq_2_127_zero_crossings_deg": (NL, "deg", "roller angles where det changes sign"),
        "eq_2_132_max_abs_error": (N, "1", "max |det − (3√3/2) cos θ (sin²θ + cot²α)|"),
        "eq_2_132_max_rel_error": (N, "1", "same, relative to max(1, |closed form|)"),
        "eq_2_132_min_abs_det_regular": (N, "1", "min |det| off θ = 90° and (0°, 90°)"),
        "eq_2_132_det_at_40deg_45deg": (N, "1", "det at θ = 40°, α = 45° (Mecanum Atlas)"),
        "grid_points": (I, "1", "number of (θ, α) points of the eq. 2.132 map"),
    },
)
def singularity_maps(ctx: Context) -> dict:
    atlas_det = jax.jit(
        jax.vmap(
            lambda th, al: aj.no_slip_condition(aj.presets.atlas(th, roller_angle=al)).determinant
        )
    )
    ortho_det = jax.jit(
        jax.vmap(
            lambda al: aj.no_slip_condition(aj.presets.orthogonal(roller_angle=al)).determinant
        )
    )
    c = 1.5 * math.sqrt(3.0)
    th_deg = np.linspace(0.0, 90.0, 181)
    th = np.radians(th_deg)
    d48 = np.asarray(atlas_det(jnp.asarray(th), jnp.full(th.shape, math.pi / 2)))
    c48 = c * np.sin(th) ** 2 * np.cos(th)
    al_deg = np.arange(5.25, 175.0, 0.5)  # 45° lies between two grid points
    al = np.radians(al_deg)
    d127 = np.asarray(ortho_det(jnp.asarray(al)))
    c127 = np.cos(al) ** 3 / np.sin(al) ** 3 - 1.0
    sgn = np.sign(d127)
    cross = [float(0.5 * (al_deg[i] + al_deg[i + 1])) for i in np.nonzero(sgn[:-1] != sgn[1:])[0]]
    tg, ag = np.meshgrid(np.linspace(0.0, 90.0, 91), np.linspace(5.0, 175.0, 69), indexing="ij")
    TH, AL = np.radians(tg), np.radians(ag)
    d132 = np.asarray(atlas_det(jnp.asarray(TH.ravel()), jnp.asarray(AL.ravel()))).reshape(TH.shape)
    c132 = c * np.cos(TH) * (np.sin(TH) ** 2 + (np.cos(AL) / np.sin(AL)) ** 2)
    regular = (tg < 90.0) & ~((tg == 0.0) & (ag == 90.0))
    d_ref = np.asarray(atlas_det(jnp.radians(jnp.array([40.0])), jnp.radians(jnp.array([45.0]))))
    d_45 = np.asarray(ortho_det(jnp.radians(jnp.array([45.0]))))
    interior = (th_deg > 0.0) & (th_deg < 90.0)
    e48 = float(np.max(np.abs(d48 - c48)))
    e127 = float(np.max(np.abs(d127 - c127)))
    e132 = float(np.max(np.abs(d132 - c132)))
    r132 = float(np.max(np.abs(d132 - c132) / np.maximum(1.0, np.abs(c132))))
    numbers = {
        "eq_2_48_max_abs_error": e48,
        "eq_2_48_det_at_40deg": float(d48[np.argmin(np.abs(th_deg - 40.0))]),
        "eq_2_48_det_at_0deg": float(d48[0]),
        "eq_2_48_det_at_90deg": float(d48[-1]),
        "eq_2_48_min_abs_det_interior": float(np.min(np.abs(d48[interior]))),
        "eq_2_48_argmax_deg": float(th_deg[np.argmax(np.abs(d48))]),
        "eq_2_127_max_abs_error": e127,
        "eq_2_127_det_at_45deg": float(d_45[0]),
        "eq_2_127_zero_crossings_deg": cross,
        "eq_2_132_max_abs_error": e132,
        "eq_2_132_max_rel_error": r132,
        "eq_2_132_min_abs_det_regular": float(np.min(np.abs(d132[regular]))),
        "eq_2_132_det_at_40deg_45deg": float(d_ref[0]),
        "grid_points": int(TH.size),
    }
    # float64 rounding of a 3×3 determinant of unit-length rows: measured ≤ 1e-13 here
    tol = 1e-10
    ind = dict(source="independent", basis="float64 rounding of a 3×3 determinant")
    checks = [
        _check(
            "eq_2_48",
            "det[A] of the Atlas layout equals the closed form eq. 2.48 (typed from the thesis)",
            e48,
            "(3√3/2) sin²θ cos θ",
            e48 < tol,
            tol,
            **ind,
        ),
        _check(
            "eq_2_48_zeros",
            "det = 0 only at θ = 0° and 90°",
            [numbers["eq_2_48_det_at_0deg"], numbers["eq_2_48_det_at_90deg"]],
            "θ = 0 and θ = ±90° only",
            abs(d48[0]) < tol
            and abs(d48[-1]) < tol
            and numbers["eq_2_48_min_abs_det_interior"] > tol,
            tol,
            source="thesis",
            basis="float64 rounding of a 3×3 determinant",
            quote="the only singularities would be for θ = 0 and θ = ±90°",
        ),
        _check(
            "eq_2_127",
            "det[A] of the orthogonal layout equals the closed form eq. 2.127",
            e127,
            "cot³α − 1",
            e127 < tol,
            tol,
            source="independent",
            # |cot³α| reaches 1.3e3 at α = 5°: 1e-10 absolute is ~1e-13 relative
            basis="float64 rounding of cot³α (≤ 1.3e3 on the grid)",
        ),
        _check(
            "eq_2_127_zero",
            "the only singular roller angle is α = 45°",
            cross,
            [45.0],
            len(cross) == 1 and abs(cross[0] - 45.0) < 1.0 and abs(d_45[0]) < tol,
            1.0,
            source="thesis",
            basis="α grid: the sign change lies between two points 0.5° apart around 45°",
            quote="which corresponds to the condition that α ≠ 45°",
        ),
        _check(
            "eq_2_132",
            "det of the Atlas layout with roller angle α equals the closed form eq. 2.132",
            r132,
            "(3√3/2) cos θ (sin²θ + cot²α)",
            r132 < tol,
            tol,
            **ind,
        ),
        _check(
            "eq_2_132_zeros",
            "det ≠ 0 except at θ = 90° or (θ = 0°, α = 90°)",
            numbers["eq_2_132_min_abs_det_regular"],
            "> 0 elsewhere",
            numbers["eq_2_132_min_abs_det_regular"] > tol,
            tol,
            source="thesis",
            basis="float64 rounding of a 3×3 determinant",
            quote="the determinant is zero only if θ = 90° or if θ = 0° and α = 90° simultaneously",
        ),
    ]
    return _result(
        checks,
        numbers,
        "“The determinant of this matrix will yield zero for (3√3/2) sin²θ cos θ = 0 (2.48) "
        "and so, the only singularities would be for θ = 0 and θ = ±90°.” “1/tan³α − 1 ≠ 0 "
        "(2.127) which corresponds to the condition that α ≠ 45°.” “(3√3/2) cos θ (sin²θ + "
        "cot²α) ≠ 0 (2.132) [...] the determinant is zero only if θ = 90° or if θ = 0° and "
        "α = 90° simultaneously.” (§2.1.2, §2.2.4)",
        assumptions=[
            "Atlas layout in the eq. 2.44 convention (aj.presets.atlas), orthogonal layout of "
            "eqs. 2.37-2.39; the closed forms are compared signed, as printed.",
            "Grids: θ in [0°, 90°] (0.5° steps), α in [5°, 175°] (0.5° steps); the (θ, α) map "
            "uses 1° × 2.5°.",
        ],
        arrays={
            "theta_deg": th_deg,
            "det_2_48": d48,
            "closed_2_48": c48,
            "alpha_deg": al_deg,
            "det_2_127": d127,
            "closed_2_127": c127,
            "map_theta_deg": tg,
            "map_alpha_deg": ag,
            "det_2_132": d132,
            "closed_2_132": c132,
        },
        headline=f"closed forms reproduced to {max(e48, e127, r132):.1e}",
        thesis_headline="eqs. 2.48, 2.127, 2.132",
    )


@item(
    "six_wheel_slip",
    "Six-wheel orthogonal layout: slip factor",
    2,
    "eqs. 2.106-2.110",
    {
        "slip_factor": (N, "1", "S (eq. 2.36) for ω = (1, 1, 1, 1.5, 1.5, 1.5)"),
        "slip_ratios": (NL, "1", "Sᵢ (eq. 2.35), six wheels"),
        "slip_ratios_eq_2_108": (NL, "1", "Sᵢ from the closed form eq. 2.108"),
        "slip_ratio_max_abs_error": (N, "1", "max |Sᵢ − eq. 2.108|"),
        "jacobian_ls_max_abs_error": (N, "rad/s per rad/s", "max |J_ls − eq. 2.107|"),
        "master_slave_speeds_rad_s": (NL, "rad/s", "wheel speeds with wheels 4-6 enslaved"),
        "master_slave_slip_factor": (N, "1", "S of the master-slave speeds (eq. 2.109)"),
        "thesis_slip_factor": (N, "1", "thesis value (0.52)"),
        "tolerance": (N, "1", "agreement tolerance (the thesis rounds to 2 decimals)"),
    },
)
def six_wheel_slip(ctx: Context) -> dict:
    lay = aj.presets.orthogonal6()
    w = np.array([1.0, 1.0, 1.0, 1.5, 1.5, 1.5])

    @jax.jit
    def six(lay, w):
        ms, _ = aj.master_slave_speeds(lay, w[:3])
        return (
            aj.slip_indicator(lay, w),
            aj.slip_ratios(lay, w),
            aj.jacobian(lay),
            ms,
            aj.slip_indicator(lay, ms),
        )

    S, Si, J, ms, S_ms = (np.asarray(x) for x in six(lay, jnp.asarray(w)))
    S, S_ms = float(S), float(S_ms)
    Si_cf = np.array([0.5 * (1.0 - w[((i + 2) % 6)] / w[i - 1]) for i in range(1, 7)])
    r_over_R = float(np.asarray(lay.wheel_radii)[0] / np.asarray(lay.sphere_radius))
    J_cf = r_over_R * np.array(
        [[0, 0, -0.5, 0, 0, -0.5], [-0.5, 0, 0, -0.5, 0, 0], [0, -0.5, 0, 0, -0.5, 0]]
    )
    tol = 0.005  # the thesis prints S = 0.52 to two decimals: ±0.005 is its rounding
    exact = 1e-12  # float64 rounding of a 3×6 least-squares solve (measured ~1e-16)
    numbers = {
        "slip_factor": S,
        "slip_ratios": _fl(Si),
        "slip_ratios_eq_2_108": _fl(Si_cf),
        "slip_ratio_max_abs_error": float(np.max(np.abs(Si - Si_cf))),
        "jacobian_ls_max_abs_error": float(np.max(np.abs(J - J_cf))),
        "master_slave_speeds_rad_s": _fl(ms),
        "master_slave_slip_factor": S_ms,
        "thesis_slip_factor": 0.52,
        "tolerance": tol,
    }
    checks = [
        _check(
            "slip_factor",
            "S for eq. 2.110",
            S,
            0.52,
            abs(S - 0.52) <= tol,
            tol,
            source="thesis",
            basis="rounding of the printed value (two decimals)",
            quote="resulting in a slip factor of S = 0.52",
        ),
        _check(
            "eq_2_108",
            "slip ratios equal the closed form eq. 2.108 (typed from the thesis)",
            numbers["slip_ratio_max_abs_error"],
            0.0,
            numbers["slip_ratio_max_abs_error"] < exact,
            exact,
            source="independent",
            basis="float64 rounding of the least-squares solve",
        ),
        _check(
            "eq_2_107",
            "least-squares Jacobian equals the closed form eq. 2.107",
            numbers["jacobian_ls_max_abs_error"],
            0.0,
            numbers["jacobian_ls_max_abs_error"] < exact,
            exact,
            source="independent",
            basis="float64 rounding of the least-squares solve",
        ),
        _check(
            "eq_2_109",
            "enslaving wheels 4-6 to 1-3 removes the slip (the slave speeds are computed to "
            "make it zero)",
            S_ms,
            0.0,
            S_ms < exact,
            exact,
            source="identity",
            basis="float64 rounding",
        ),
    ]
    return _result(
        checks,
        numbers,
        "“For example, consider ω₁ = ω₂ = ω₃ = 1, ω₄ = ω₅ = ω₆ = 1.5 (2.110) resulting in a "
        "slip factor of S = 0.52.” (§2.2.3, eqs. 2.107-2.110)",
        assumptions=["Six-wheel layout of eqs. 2.101-2.105 (aj.presets.orthogonal6)."],
        arrays={"speeds": w, "slip_ratios": Si, "slip_ratios_cf": Si_cf},
        headline=f"S = {S:.4f}",
        thesis_headline="S = 0.52",
    )


@item(
    "triple_race_collinear",
    "Triple-race wheels: the collinear slip-free example",
    2,
    "eqs. 2.83-2.86, 2.99-2.100",
    {
        "contact_dirs_max_abs_error": (N, "1", "max |R̂ᵢ − eq. 2.99|"),
        "induced_dirs_max_abs_error": (N, "1", "max |Ω̂ᵢ − eq. 2.100|"),
        "det_contact_dirs": (N, "1", "det[R̂ᵢ] (eq. 2.85), must vanish"),
        "det_rows": (N, "1", "det[Ω̂ᵢ] (eq. 2.86), must not vanish"),
        "collinear_no_slip": (B, "-", "both conditions met (collinear layout)"),
        "orthogonal_no_slip": (B, "-", "both conditions met (orthogonal layout)"),
        "atlas_no_slip": (B, "-", "both conditions met (Atlas layout, 40°)"),
        "slip_factor_consistent_speeds": (
            N,
            "1",
            "S with all outer races engaged, ω = (0, R/r, 0)",
        ),
        "slip_factor_generic_speeds": (N, "1", "S with all outer races engaged, ω = (1, 1, 1)"),
        "orthogonal_slip_factor_generic_speeds": (N, "1", "same, orthogonal layout"),
    },
)
def triple_race_collinear(ctx: Context) -> dict:
    lay = aj.presets.collinear()
    s = math.sqrt(0.5)
    Rh_cf = np.array([[1.0, 0, 0], [s, s, 0], [0, 1.0, 0]])
    Om_cf = np.array([[0.0, 1, 0], [0, 0, 1], [1, 0, 0]])

    @jax.jit
    def conditions(lay, ortho, atlas, speeds):
        outer = jnp.array([1, 1, 1], dtype=jnp.int32)
        motion = jax.vmap(
            lambda L, w: aj.triple_race_motion(L, w, outer).slip_indicator, in_axes=(None, 0)
        )
        return (
            aj.triple_race_condition(lay),
            aj.triple_race_condition(ortho),
            aj.triple_race_condition(atlas),
            motion(lay, speeds),
            motion(ortho, speeds),
        )

    ortho = aj.presets.orthogonal(race_type="triple", race_offsets=0.02, roller_radii=0.005)
    atlas = aj.presets.atlas(
        math.radians(40.0), race_type="triple", race_offsets=0.02, roller_radii=0.005
    )
    ratio = float(np.asarray(lay.sphere_radius) / np.asarray(lay.wheel_radii)[1])
    speeds = jnp.array([[0.0, ratio, 0.0], [1.0, 1.0, 1.0]])
    cond, c_o, c_a, s_col, s_ort = conditions(lay, ortho, atlas, speeds)
    numbers = {
        "contact_dirs_max_abs_error": float(np.max(np.abs(np.asarray(lay.contact_dirs) - Rh_cf))),
        "induced_dirs_max_abs_error": float(np.max(np.abs(np.asarray(lay.induced_dirs) - Om_cf))),
        "det_contact_dirs": _f(cond.det_contact_dirs),
        "det_rows": _f(cond.det_rows),
        "collinear_no_slip": bool(cond.no_slip),
        "orthogonal_no_slip": bool(c_o.no_slip),
        "atlas_no_slip": bool(c_a.no_slip),
        "slip_factor_consistent_speeds": _f(s_col[0]),
        "slip_factor_generic_speeds": _f(s_col[1]),
        "orthogonal_slip_factor_generic_speeds": _f(s_ort[1]),
    }
    exact = 1e-12  # float64 rounding of unit vectors (measured ~1e-16)
    dirs_err = max(numbers["contact_dirs_max_abs_error"], numbers["induced_dirs_max_abs_error"])
    checks = [
        _check(
            "eq_2_99_2_100",
            "collinear preset has the R̂ᵢ, Ω̂ᵢ of eqs. 2.99-2.100 (the arrays it is built from)",
            dirs_err,
            0.0,
            dirs_err < exact,
            exact,
            source="identity",
            basis="float64 rounding",
        ),
        _check(
            "conditions",
            "R̂ᵢ dependent and Ω̂ᵢ independent (eqs. 2.85-2.86)",
            [numbers["det_contact_dirs"], numbers["det_rows"]],
            ["det[R̂ᵢ] = 0", "det[Ω̂ᵢ] ≠ 0"],
            bool(cond.no_slip),
            source="thesis",
            quote="the three induced angular velocities are linearly independent, while all "
            "position unit vectors lie in the XY plane, thus being linearly dependent",
        ),
        _check(
            "benchmarks_fail",
            "orthogonal and Atlas layouts do not meet the n = 6 condition",
            [bool(c_o.no_slip), bool(c_a.no_slip)],
            [False, False],
            not bool(c_o.no_slip) and not bool(c_a.no_slip),
            source="thesis",
            quote="this case does not simultaneously fulfill the requirement for n = 6",
        ),
        _check(
            "slip_free_motion",
            "with all outer races engaged a slip-free motion exists (ω = (0, R/r, 0))",
            numbers["slip_factor_consistent_speeds"],
            0.0,
            numbers["slip_factor_consistent_speeds"] < 1e-9,
            1e-9,
            source="independent",
            basis="float64 rounding of the slip indicator (measured ~1e-16)",
        ),
    ]
    return _result(
        checks,
        numbers,
        "“It is clear that the three induced angular velocities are linearly independent, "
        "while all position unit vectors lie in the XY plane, thus being linearly dependent.” "
        "(eqs. 2.99-2.100); the condition “denotes the need for R̂ᵢ to be linearly dependent "
        "while Ω̂ᵢ are linearly independent” (eq. 2.86), which the orthogonal and Atlas cases "
        "“do not simultaneously fulfill” (eqs. 2.93, 2.98).",
        reason=(
            "The condition is one of existence: with all outer races engaged "
            + pick(
                numbers["slip_factor_consistent_speeds"] < 1e-9,
                "a slip-free motion exists",
                "no slip-free motion was found",
            )
            + " (Ω normal to the contact plane, ω = (0, R/r, 0) gives S = "
            f"{numbers['slip_factor_consistent_speeds']:.1e}), "
            + pick(
                numbers["slip_factor_generic_speeds"] > 1e-9,
                "but generic wheel speeds still slip",
                "and generic wheel speeds do not slip either",
            )
            + f" (ω = (1, 1, 1): S = {numbers['slip_factor_generic_speeds']:.3f})."
        ),
        assumptions=[
            "Collinear layout of eqs. 2.99-2.100 (aj.presets.collinear: R = 1 m, r = 5 cm, "
            "race offset d = 2 cm, r_r = 5 mm; the thesis gives no dimensions)."
        ],
        arrays={
            "contact_dirs": np.asarray(lay.contact_dirs),
            "induced_dirs": np.asarray(lay.induced_dirs),
        },
        headline=f"det[R̂] = {numbers['det_contact_dirs']:.1e}, det[Ω̂] = {numbers['det_rows']:.3f}",
        thesis_headline="R̂ᵢ dependent, Ω̂ᵢ independent",
    )
