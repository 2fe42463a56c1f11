"""Reproduction item: the thesis' per-contact vector sum against the coupled 3-D model
(exact contact constraints), rigid Atlas layout (docs/model.md F13)."""

from __future__ import annotations

import numpy as np

import atlasjax as aj

from . import _scipy_reference as scipy_ref
from ._common import (
    NL,
    ORIGIN,
    ORTHONORMAL_ELEVATION,
    PROTOTYPE_VECTOR_SUM_TABLE,
    W_410,
    Context,
    N,
    _check,
    _fl,
    _result,
    _run,
    item,
    pick,
    profile_kw,
)

TABLE = PROTOTYPE_VECTOR_SUM_TABLE


@item(
    "coupled_vs_vector_sum",
    "Rigid Atlas layout: per-contact vector sum (thesis) against the exact coupled model",
    3,
    "§3.1.2 (vector sum); docs/model.md F13",
    {
        "elevation_deg": (NL, "deg", "Atlas elevation grid"),
        "thesis_peak_m": (NL, "m", "max |ΔR|, vibration_model = 'thesis' (vector sum)"),
        "coupled_peak_m": (NL, "m", "max |ΔR|, vibration_model = 'coupled' (exact)"),
        "relative_change": (NL, "1", "coupled / thesis − 1"),
        "gram_eigenvalue_common": (NL, "1", "3 sin²θ: eigenvalue of N Nᵀ, common (vertical) mode"),
        "gram_eigenvalue_differential": (NL, "1", "1.5 cos²θ: differential (horizontal) modes"),
        "ratio_lower_bound": (NL, "1", "√(λmin/λmax): bound on coupled/thesis"),
        "ratio_upper_bound": (NL, "1", "√(λmax/λmin)"),
        "orthonormal_elevation_deg": (N, "deg", "arcsin(1/√3), where both models coincide"),
        "orthonormal_max_rel_difference": (N, "1", "|coupled/thesis − 1| at that elevation"),
        "prototype_elevation_deg": (NL, "deg", "elevations of the prototype table (F13)"),
        "prototype_thesis_peak_m": (NL, "m", "prototype vector-sum peaks (2-decimal mm)"),
        "prototype_coupled_peak_m": (NL, "m", "prototype exact peaks (2-decimal mm)"),
        "ours_at_prototype_thesis_peak_m": (NL, "m", "our vector-sum peaks at those elevations"),
        "ours_at_prototype_coupled_peak_m": (NL, "m", "our exact peaks at those elevations"),
        "tolerance_m": (N, "m", "tolerance with the prototype table (its 2-decimal rounding)"),
        "reference_thesis_peak_m": (
            NL,
            "m",
            "independent NumPy solution in this run (Σ eᵢ n̂ᵢ), same sample grid",
        ),
        "reference_coupled_peak_m": (NL, "m", "same, exact constraint (N⁻¹ e)"),
        "reference_max_rel_difference": (N, "1", "max |ours / independent − 1|, both models"),
        "duration_s": (N, "s", "simulated time"),
    },
)
def coupled_vs_vector_sum(ctx: Context) -> dict:
    st = ctx.settings
    els = tuple(float(e) for e in st.elevations_deg)
    drive = aj.constant_speed_drive(W_410)
    peaks = {}
    for model in ("thesis", "coupled"):
        ps = [
            aj.thesis_atlas_params(
                e,
                rigid_contact=True,
                rigid_mount=True,
                vibration_model=model,
                **profile_kw(aj.thesis_atlas_params),
            )
            for e in els
        ]
        peaks[model] = np.array(
            [float(r.peak_displacement_m) for r in _run(ctx, "rigid", ps, drive)]
        )
    th = np.radians(np.array(els))
    lam_c, lam_d = 3 * np.sin(th) ** 2, 1.5 * np.cos(th) ** 2
    lmin, lmax = np.minimum(lam_c, lam_d), np.maximum(lam_c, lam_d)
    ratio = peaks["coupled"] / peaks["thesis"]
    i_on = int(np.argmin(np.abs(np.array(els) - ORTHONORMAL_ELEVATION)))
    notes_el = sorted(TABLE)
    idx = [int(np.argmin(np.abs(np.array(els) - e))) for e in notes_el]
    have = [abs(els[i] - e) < 1e-9 for i, e in zip(idx, notes_el)]
    tol = 0.005e-3  # the table is quoted to 2 decimals in mm: ±0.005 mm is its rounding
    # the independent NumPy solution (exact rigid constraint, closed form of the excitation)
    # sampled at the same times as ours (every vibration step dt)
    h = st.rigid_dt_s
    ref = {
        model: np.array(
            [
                scipy_ref.rigid_excitation_peak(
                    scipy_ref.atlas_normals(np.radians(e)), W_410, st.t_ch3_s, dt=h, model=model
                )
                for e in els
            ]
        )
        for model in ("thesis", "coupled")
    }
    ref_dev = float(max(np.max(np.abs(peaks[m] / ref[m] - 1.0)) for m in ("thesis", "coupled")))
    numbers = {
        "elevation_deg": list(els),
        "thesis_peak_m": _fl(peaks["thesis"]),
        "coupled_peak_m": _fl(peaks["coupled"]),
        "relative_change": _fl(ratio - 1.0),
        "gram_eigenvalue_common": _fl(lam_c),
        "gram_eigenvalue_differential": _fl(lam_d),
        "ratio_lower_bound": _fl(np.sqrt(lmin / lmax)),
        "ratio_upper_bound": _fl(np.sqrt(lmax / lmin)),
        "orthonormal_elevation_deg": ORTHONORMAL_ELEVATION,
        "orthonormal_max_rel_difference": float(abs(ratio[i_on] - 1.0)),
        "prototype_elevation_deg": notes_el,
        "prototype_thesis_peak_m": [TABLE[e][0] for e in notes_el],
        "prototype_coupled_peak_m": [TABLE[e][1] for e in notes_el],
        "ours_at_prototype_thesis_peak_m": [float(peaks["thesis"][i]) for i in idx],
        "ours_at_prototype_coupled_peak_m": [float(peaks["coupled"][i]) for i in idx],
        "tolerance_m": tol,
        "reference_thesis_peak_m": _fl(ref["thesis"]),
        "reference_coupled_peak_m": _fl(ref["coupled"]),
        "reference_max_rel_difference": ref_dev,
        "duration_s": float(st.t_ch3_s),
    }
    dev = [
        max(
            abs(peaks["thesis"][i] - TABLE[e][0]),
            abs(peaks["coupled"][i] - TABLE[e][1]),
        )
        for i, e in zip(idx, notes_el)
    ]
    lb, ub = np.sqrt(lmin / lmax), np.sqrt(lmax / lmin)
    checks = [
        _check(
            "independent_solution",
            "peaks of both models equal the independent NumPy solution (same sample times)",
            ref_dev,
            0.0,
            ref_dev <= 1e-9,
            1e-9,
            source="independent",
            # measured 7e-14: both evaluate the closed-form excitation at the same times
            basis="float64 rounding (same sample times, measured 7e-14)",
        ),
        _check(
            "prototype_table",
            "peaks equal the prototype's table (20°, 40°, 60°)",
            _fl(dev),
            0.0,
            all(have) and max(dev) <= tol,
            tol,
            source="reference",
            basis="rounding of the quoted 2 decimals in mm",
            origin=ORIGIN["vector_sum_table"],
        ),
        _check(
            "orthonormal",
            "models coincide at θ = 35.26° (orthonormal normals)",
            numbers["orthonormal_max_rel_difference"],
            0.0,
            numbers["orthonormal_max_rel_difference"] < 1e-9,
            1e-9,
            source="independent",
            basis="float64 rounding: the Gram matrix is the identity at arcsin(1/√3)",
        ),
        _check(
            "bounds",
            "coupled/thesis within the Gram-eigenvalue bounds",
            _fl(ratio),
            "√(λmin/λmax) ≤ ratio ≤ √(λmax/λmin)",
            bool(np.all((ratio >= lb - 1e-9) & (ratio <= ub + 1e-9))),
            1e-9,
            source="independent",
            basis="float64 rounding at the bounds",
        ),
        _check(
            "placement_dependent",
            "the error depends on the wheel placement (spread of coupled/thesis > 5 %)",
            float(np.ptp(ratio)),
            "> 0.05",
            float(np.ptp(ratio)) > 0.05,
            0.05,
            source="independent",
            basis="a 5 % spread, far above the sampling error of the peaks (< 1e-3)",
        ),
    ]
    expl = (
        "The per-contact model (§3.1.2) moves the sphere centre by the vector sum "
        "ΔR = Σᵢ eᵢ n̂ᵢ of the contact-wise responses (n̂ᵢ = −R̂ᵢ). A rigid sphere on rigid "
        "wheels must instead satisfy all three contact constraints n̂ᵢ·ΔR = eᵢ at once, "
        "ΔR = N⁻¹e, where N has the n̂ᵢ as rows (docs/model.md F13). With the Gram matrix G = N Nᵀ, "
        "|ΔR_sum|² = eᵀGe while |ΔR_exact|² = eᵀG⁻¹e, so the two agree only when G = I, i.e. "
        "for orthonormal contact normals (the orthogonal layout). For the symmetric Atlas "
        "tripod G has the eigenvalue 3 sin²θ for the common mode (all wheels in a gap together, "
        "vertical motion) and 1.5 cos²θ, twice, for the differential modes (horizontal motion). "
        "Both equal 1 only at θ = arcsin(1/√3) = 35.26°, where the tripod is an orthogonal "
        f"triad and the models coincide (here to {numbers['orthonormal_max_rel_difference']:.0e}). "
        "Away from it the vector sum scales each mode by √λ where the constraint scales it by "
        "1/√λ. Below 35.26° the vertical common mode is the soft one (3 sin²θ < 1), above it "
        "the horizontal modes are (1.5 cos²θ < 1), and the exact constraint amplifies whatever "
        "part of the excitation falls into the soft mode, so the peak ratio lies between "
        "√(λmin/λmax) and √(λmax/λmin); which way it goes depends on the wheel-phase "
        "combination that produces the peak. Here the exact peak is larger at "
        + pick(
            np.sum(ratio > 1 + 1e-6) > len(ratio) / 2,
            "most elevations",
            f"{int(np.sum(ratio > 1 + 1e-6))} of {len(ratio)} elevations",
        )
        + f" (up to {(ratio.max() - 1) * 100:+.0f} % at {els[int(np.argmax(ratio))]:g}°)"
        + (
            f" and smaller at {', '.join(f'{e:g}°' for e, r in zip(els, ratio) if r < 1 - 1e-6)}"
            f" (down to {(ratio.min() - 1) * 100:+.0f} %)"
            if ratio.min() < 1 - 1e-6
            else ""
        )
        + ". The error depends on the wheel placement, so an optimiser over placement that "
        "uses the vector sum optimises the wrong function; the coupled model is the physical one."
    )
    return _result(
        checks,
        numbers,
        "“[...] the radial motion of each contact point is analyzed independent of the other "
        "contact points, and their contributions to the overall translation of the centre of "
        "the sphere is then vectorially summed” (§3.1.2).",
        reason=expl,
        assumptions=[
            "Rigid contact and rigid mount, Atlas layout (eq. 2.44 convention) with the "
            "chapter 3/4 wheel (14 rollers, η = 0.4485, r_b = 7.58 cm, R = 1.22 m), "
            f"ω = (0.1, 1.2, 0.9) rad/s, {st.t_ch3_s:g} s from θ = 0 (as the prototype table, "
            "docs/model.md F13); printed eq. 3.11 profile (pinned).",
        ],
        arrays={
            "el": np.array(els),
            "thesis": peaks["thesis"],
            "coupled": peaks["coupled"],
            "lb": lb,
            "ub": ub,
        },
        headline=", ".join(
            f"{e:g}°: {peaks['thesis'][i] * 1e3:.2f}/{peaks['coupled'][i] * 1e3:.2f} mm"
            for e, i in zip(notes_el, idx)
        ),
        thesis_headline="vector sum (§3.1.2); prototype: 0.77/0.99, 0.66/0.73, 0.88/1.08 mm",
        explanation=expl,
    )
