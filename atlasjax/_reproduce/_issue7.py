"""Reproduction item of issue 7: the thesis' per-contact model against the coupled 3-D model."""

from __future__ import annotations

import numpy as np

import atlasjax as aj

from ._common import (
    NL,
    NOTES_ITEM_13,
    ORTHONORMAL_ELEVATION,
    W_410,
    Context,
    N,
    _check,
    _fl,
    _result,
    _run,
    item,
)


@item(
    "issue_7_thesis_vs_coupled",
    "Rigid Atlas layout: per-contact vector sum (thesis) against the exact coupled model",
    3,
    "§3.1.2 (vector sum), NOTES item 13",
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
        "notes_elevation_deg": (NL, "deg", "elevations of the NOTES item 13 table"),
        "notes_thesis_peak_m": (NL, "m", "NOTES vector-sum peaks"),
        "notes_coupled_peak_m": (NL, "m", "NOTES exact peaks"),
        "ours_at_notes_thesis_peak_m": (NL, "m", "our vector-sum peaks at those elevations"),
        "ours_at_notes_coupled_peak_m": (NL, "m", "our exact peaks at those elevations"),
        "tolerance_m": (N, "m", "agreement tolerance with the NOTES table (2-decimal mm)"),
        "duration_s": (N, "s", "simulated time"),
    },
)
def issue_7_thesis_vs_coupled(ctx: Context) -> dict:
    st = ctx.settings
    els = tuple(float(e) for e in st.elevations_deg)
    drive = aj.constant_speed_drive(W_410)
    peaks = {}
    for model in ("thesis", "coupled"):
        ps = [
            aj.thesis_atlas_params(e, rigid_contact=True, rigid_mount=True, vibration_model=model)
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
    notes_el = sorted(NOTES_ITEM_13)
    idx = [int(np.argmin(np.abs(np.array(els) - e))) for e in notes_el]
    have = [abs(els[i] - e) < 1e-9 for i, e in zip(idx, notes_el)]
    tol = 0.01e-3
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
        "notes_elevation_deg": notes_el,
        "notes_thesis_peak_m": [NOTES_ITEM_13[e][0] for e in notes_el],
        "notes_coupled_peak_m": [NOTES_ITEM_13[e][1] for e in notes_el],
        "ours_at_notes_thesis_peak_m": [float(peaks["thesis"][i]) for i in idx],
        "ours_at_notes_coupled_peak_m": [float(peaks["coupled"][i]) for i in idx],
        "tolerance_m": tol,
        "duration_s": float(st.t_ch3_s),
    }
    dev = [
        max(
            abs(peaks["thesis"][i] - NOTES_ITEM_13[e][0]),
            abs(peaks["coupled"][i] - NOTES_ITEM_13[e][1]),
        )
        for i, e in zip(idx, notes_el)
    ]
    lb, ub = np.sqrt(lmin / lmax), np.sqrt(lmax / lmin)
    checks = [
        _check(
            "notes_table",
            "peaks equal the NOTES item 13 table (20°, 40°, 60°)",
            _fl(dev),
            0.0,
            all(have) and max(dev) <= tol,
            tol,
        ),
        _check(
            "orthonormal",
            "models coincide at θ = 35.26° (orthonormal normals)",
            numbers["orthonormal_max_rel_difference"],
            0.0,
            numbers["orthonormal_max_rel_difference"] < 1e-9,
            1e-9,
        ),
        _check(
            "bounds",
            "coupled/thesis within the Gram-eigenvalue bounds",
            _fl(ratio),
            "√(λmin/λmax) ≤ ratio ≤ √(λmax/λmin)",
            bool(np.all((ratio >= lb - 1e-9) & (ratio <= ub + 1e-9))),
        ),
        _check(
            "placement_dependent",
            "the error depends on the wheel placement",
            float(np.ptp(ratio)),
            "> 0.05",
            float(np.ptp(ratio)) > 0.05,
        ),
    ]
    expl = (
        "The per-contact model (§3.1.2) moves the sphere centre by the vector sum "
        "ΔR = Σᵢ eᵢ n̂ᵢ of the contact-wise responses (n̂ᵢ = −R̂ᵢ). A rigid sphere on rigid "
        "wheels must instead satisfy all three contact constraints n̂ᵢ·ΔR = eᵢ at once, "
        "ΔR = N⁻¹e, where N has the n̂ᵢ as rows (NOTES item 13). With the Gram matrix G = N Nᵀ, "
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
        "combination that produces the peak. Here the exact peak is larger at most elevations "
        f"(up to {(ratio.max() - 1) * 100:+.0f} % at {els[int(np.argmax(ratio))]:g}°)"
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
        "the sphere is then vectorially summed” (§3.1.2); NOTES item 13: 0.77/0.66/0.88 mm "
        "(vector sum) against 0.99/0.73/1.08 mm (exact) at 20°/40°/60°.",
        reason=expl,
        assumptions=[
            "Rigid contact and rigid mount, Atlas layout (eq. 2.44 convention) with the "
            "chapter 3/4 wheel (14 rollers, η = 0.4485, r_b = 7.58 cm, R = 1.22 m), "
            f"ω = (0.1, 1.2, 0.9) rad/s, {st.t_ch3_s:g} s from θ = 0 (as NOTES item 13).",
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
        thesis_headline="NOTES: 0.77/0.99, 0.66/0.73, 0.88/1.08 mm",
        explanation=expl,
    )
