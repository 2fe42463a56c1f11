"""Reproduction item: the printed gap profile (eq. 3.11) against the roller-level contact
envelope, the library's default (docs/model.md F19)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

import atlasjax as aj

from ._chapter3 import _rigid_orthogonal
from ._common import (
    N_STD,
    NL,
    R_B,
    R_CH3,
    THESIS_MODEL,
    W_311,
    W_410,
    Context,
    N,
    _check,
    _fl,
    _result,
    _run,
    item,
    pick,
)

ETA = 0.4485
QUOTE_ETA = (
    "increasing the roundness ratio increases the maximal magnitude of the vibratory motion "
    "of the centre of the sphere"
)


def _geometric_orthogonal(ctx: Context, etas) -> dict:
    """Rigid orthogonal runs at ω = (0.1, 1.2, 0.3) with the geometric envelope, by η."""
    cache = ctx.cache.setdefault("rigid_orthogonal_geometric", {})
    todo = [float(e) for e in etas if float(e) not in cache]
    if todo:
        ps = [
            aj.thesis_orthogonal_params(
                eta=e,
                profile="geometric",
                rigid_contact=True,
                rigid_mount=True,
                **THESIS_MODEL,
            )
            for e in todo
        ]
        cache.update(zip(todo, _run(ctx, "rigid", ps, aj.constant_speed_drive(W_311))))
    return {float(e): cache[float(e)] for e in etas}


@item(
    "roller_geometry_vs_printed_profile",
    "Roller gaps: the printed eq. 3.11 profile against the roller-level contact envelope",
    3,
    "eqs. 3.6, 3.8, 3.11; Fig. 3.10; docs/model.md F19",
    {
        "eta": (NL, "1", "η grid (rigid orthogonal case, ω = (0.1, 1.2, 0.3) rad/s)"),
        "peak_geometric_m": (NL, "m", "max |ΔR| per η, roller-level envelope (default)"),
        "peak_printed_m": (NL, "m", "max |ΔR| per η, printed eq. 3.11"),
        "atlas_peak_geometric_m": (N, "m", "rigid Atlas 40°, ω = (0.1, 1.2, 0.9): max |ΔR|"),
        "atlas_peak_printed_m": (N, "m", "same, printed profile"),
        "atlas_p2p_geometric_m": (NL, "m", "per-axis peak-to-peak of ΔR, envelope"),
        "atlas_p2p_printed_m": (NL, "m", "per-axis peak-to-peak of ΔR, printed profile"),
        "atlas_p2p_ratio": (NL, "1", "printed / envelope per-axis peak-to-peak"),
        "cusp_depth_m": (N, "m", "envelope's deepest point (η = 0.4485, at the gap centre)"),
        "gap_depth_eq_3_6_m": (N, "m", "Δr of eq. 3.6 (closed form)"),
        "max_excursion_above_rim_m": (N, "m", "max over a pitch of r_w − r_b, envelope"),
        "printed_bump_m": (N, "m", "max over a pitch of r_w − r_b, printed profile"),
        "slope_geometric_m_per_rad": (N, "m/rad", "max |dr_w/dθ| of the envelope (the cusp)"),
        "slope_printed_m_per_rad": (N, "m/rad", "max |dr_w/dθ| of eq. 3.11 (k Δr)"),
    },
)
def roller_geometry_vs_printed_profile(ctx: Context) -> dict:
    etas = tuple(float(e) for e in ctx.settings.eta_grid)
    geo = _geometric_orthogonal(ctx, etas)
    printed = _rigid_orthogonal(ctx, etas)
    pg = np.array([float(geo[e].peak_displacement_m) for e in etas])
    pp = np.array([float(printed[e].peak_displacement_m) for e in etas])
    inc = int(np.sum(np.diff(pg) > 0))

    rigid = dict(vibration_model="coupled", rigid_contact=True, rigid_mount=True)
    # the geometric envelope (the default), then the printed eq. 3.11
    atlas = [
        aj.thesis_atlas_params(40.0, profile="geometric", **rigid),
        aj.thesis_atlas_params(40.0, profile="thesis", **rigid),
    ]
    ra = _run(ctx, "rigid", atlas, aj.constant_speed_drive(W_410))
    p2p = [np.ptp(np.asarray(r.trajectory.displacement), 0) for r in ra]
    ratio = p2p[1] / p2p[0]

    shapes = [
        aj.WheelShape.standard(N_STD, ETA, R_B, profile="geometric", num_wheels=1),
        aj.WheelShape.standard(N_STD, ETA, R_B, profile="thesis", num_wheels=1),
    ]
    pitch = 2 * np.pi / N_STD
    gap = ETA * pitch
    theta = jnp.concatenate([jnp.linspace(0.0, pitch, 20_001), jnp.array([0.5 * gap])])[:, None]
    prof = jax.jit(jax.vmap(aj.radius_profile, in_axes=(None, 0, None)))
    rg, dg, _ = prof(shapes[0], theta, R_CH3)
    rp, dp, _ = prof(shapes[1], theta, R_CH3)
    cusp = -(float(rg[-1, 0]) - R_B)
    depth = float(aj.gap_depth(N_STD, ETA, R_B, R_CH3))
    above = float(jnp.max(rg) - R_B)
    bump = float(jnp.max(rp) - R_B)
    numbers = {
        "eta": list(etas),
        "peak_geometric_m": _fl(pg),
        "peak_printed_m": _fl(pp),
        "atlas_peak_geometric_m": float(ra[0].peak_displacement_m),
        "atlas_peak_printed_m": float(ra[1].peak_displacement_m),
        "atlas_p2p_geometric_m": _fl(p2p[0]),
        "atlas_p2p_printed_m": _fl(p2p[1]),
        "atlas_p2p_ratio": _fl(ratio),
        "cusp_depth_m": cusp,
        "gap_depth_eq_3_6_m": depth,
        "max_excursion_above_rim_m": above,
        "printed_bump_m": bump,
        "slope_geometric_m_per_rad": float(jnp.max(jnp.abs(dg))),
        "slope_printed_m_per_rad": float(jnp.max(jnp.abs(dp))),
    }
    checks = [
        _check(
            "cusp_depth_is_eq_3_6",
            "the envelope's depth at the gap centre equals eq. 3.6's Δr (two separate "
            "formulas: the pivot triangle and the printed closed form)",
            cusp,
            depth,
            abs(cusp - depth) <= 1e-12 * depth,
            1e-12,
            source="independent",
            basis="relative; float64 rounding of two algebraically equal expressions",
        ),
        _check(
            "envelope_never_above_rim",
            "the envelope never lifts the sphere above r_b (rollers lie on the rim circle)",
            above,
            0.0,
            above <= 0.0,
            source="identity",
        ),
        _check(
            "monotonic_in_eta_with_the_envelope",
            "Fig. 3.10's conclusion with the roller-level envelope: max |ΔR| increases with η",
            inc,
            f"increasing at every step ({len(etas) - 1})",
            inc == len(etas) - 1,
            source="thesis",
            quote=QUOTE_ETA,
        ),
    ]
    worse = bool(np.all(ratio > 1.0))
    peak_rel = numbers["atlas_peak_printed_m"] / numbers["atlas_peak_geometric_m"] - 1.0
    trend = pick(inc == len(etas) - 1, "holds", "does not hold")
    scale = pg[1:] / pp[1:]
    explanation = (
        f"The printed profile adds a bump of {bump * 1e3:.3f} mm above r_b that barrel rollers "
        f"on the rim circle cannot produce (the envelope's maximum is {above * 1e3:.3g} mm). "
        f"On the rigid Atlas 40° case it gives {min(ratio):.2f}-{max(ratio):.2f}× the "
        f"envelope's per-axis peak-to-peak and a peak {pick(peak_rel > 0, 'higher', 'lower')} "
        f"by {abs(peak_rel) * 100:.0f} %. Fig. 3.10's trend {trend} with the envelope, at "
        f"{np.min(scale):.2f}-{np.max(scale):.2f} of the printed peaks."
    )
    return _result(
        checks,
        numbers,
        "“[...] increasing the roundness ratio increases the maximal magnitude of the "
        "vibratory motion of the centre of the sphere.” (§3.2.1 Discussion); eq. 3.11 prints a "
        "full sine period inside the gap.",
        explanation=explanation,
        assumptions=[
            "Barrel rollers whose outer surface lies on the rim circle, sharp ends "
            "(docs/model.md F19); the roller-level MuJoCo check is `atlasjax validate`."
        ],
        arrays={
            "eta": np.array(etas),
            "peak_geometric": pg,
            "peak_printed": pp,
            "phi": np.asarray(theta[:-1:10, 0]),
            "e_geometric": np.asarray(rg[:-1:10, 0]) - R_B,
            "e_printed": np.asarray(rp[:-1:10, 0]) - R_B,
        },
        headline=pick(
            worse,
            f"printed profile: {min(ratio):.2f}-{max(ratio):.2f}× the envelope's peak-to-peak",
            "printed profile not larger on every axis",
        ),
        thesis_headline="printed eq. 3.11 (dip and bump)",
    )
