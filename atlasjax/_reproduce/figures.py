"""Figures of the reproduction report (matplotlib, Agg backend, no display needed).

`render(item_id, result, out_dir, dpi)` draws the figures of one item (the dict returned by
its function in `items`) and returns `[(file name, caption), ...]`. Every figure has
labelled axes with units, a legend and a caption carrying the thesis figure number; where a
parameter exists only in the thesis' missing figures (docs/model.md F8) the value we chose is
printed on the plot.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

STYLE = {
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 7.5,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.2,
    "savefig.facecolor": "white",
    "figure.facecolor": "white",
}
C_STD, C_MEC, C_THESIS = "tab:blue", "tab:orange", "tab:red"
XYZ = (("x", "tab:blue"), ("y", "tab:orange"), ("z", "tab:green"))


def _fig(nrows=1, ncols=1, *, width=7.0, height=2.3, **kw):
    fig = Figure(figsize=(width, height))
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _save(
    fig, out: Path, name: str, caption: str, dpi: int, note: str | None = None, legend_cols: int = 4
):
    """Collect the legend entries of every axes into one legend above the axes, put the
    caption (and the assumption note) below them, grow the figure so the axes keep the
    height they were created with, and write the PNG."""
    width, height = fig.get_size_inches()
    handles, labels = [], []
    for ax in fig.axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab and not lab.startswith("_") and lab not in labels:
                handles.append(h)
                labels.append(lab)
        if ax.get_legend() is not None:
            ax.get_legend().remove()
    rows = 0
    if handles:
        ncol = min(len(handles), legend_cols)
        rows = math.ceil(len(handles) / ncol)
        fig.legend(
            handles,
            labels,
            loc="upper center",
            ncol=ncol,
            frameon=False,
            bbox_to_anchor=(0.5, 1.0),
            fontsize=7.5,
            handlelength=2.2,
        )
    chars = int(width * 15.5)
    lines = textwrap.wrap(caption, chars)
    if note:
        lines += textwrap.wrap("Assumed: " + note, chars)
    titled = any(ax.get_title() for ax in fig.axes)
    top_in = 0.06 + 0.19 * rows + (0.28 if titled else 0.08)
    bottom_in = 0.55 + 0.14 * len(lines) + 0.1
    total = height + top_in + bottom_in
    fig.set_size_inches(width, total)
    fig.subplots_adjust(
        left=0.09,
        right=0.98,
        top=1 - top_in / total,
        bottom=bottom_in / total,
        wspace=0.3,
        hspace=0.45,
    )
    fig.text(0.01, 0.1 / total, "\n".join(lines), ha="left", va="bottom", fontsize=7.5)
    fig.savefig(out / name, dpi=dpi)
    return name, caption + (f" Assumed: {note}" if note else "")


def _mm(x):
    return np.asarray(x) * 1e3


def _xyz(ax, t, v, scale=1e3, mag=True):
    for i, (lab, col) in enumerate(XYZ):
        ax.plot(t, np.asarray(v)[:, i] * scale, color=col, lw=0.9, label=f"ΔR_{lab}")
    if mag:
        ax.plot(t, np.linalg.norm(v, axis=1) * scale, color="k", lw=1.0, label="|ΔR|")


# ---------------------------------------------------------------- chapter 2
def _fig_2_7(r, out, dpi):
    a = r["arrays"]
    n = r["numbers"]
    fig, ax = _fig(2, 1, height=3.5, sharex=True)
    for interp, ls in (("step", "-"), ("linear", "--")):
        d = a[interp]
        ax[0, 0].plot(d["t"], d["magnitude_pct"], ls, lw=0.9, label=f"ours, Table 2.1 as {interp}")
        ax[1, 0].plot(d["t"], d["direction_deg"], ls, lw=0.9, label=f"ours, Table 2.1 as {interp}")
    ax[0, 0].axhline(3.8, color=C_THESIS, ls=":", label="thesis peak 3.8 %")
    ax[1, 0].axhline(3.2, color=C_THESIS, ls=":", label="thesis peak 3.2°")
    ax[0, 0].set_ylabel("magnitude error [%]")
    ax[1, 0].set_ylabel("direction error ε [deg]")
    ax[1, 0].set_xlabel("time t [s]")
    for x in ax[:, 0]:
        x.legend(loc="upper right", ncol=3)
    cap = (
        "Figure 2.7 (reproduced): errors in angle (eq. 2.77) and magnitude of the sphere angular "
        "velocity from the single-race Jacobian against the race-switching dual-race Jacobian "
        "(eqs. 2.55-2.58, 2.78), Table 2.1 inputs, Atlas demonstrator (R = 15 cm, d = 12.5 mm, "
        f"2N = 16, θ = 40°). Peaks: {n['step_peak_magnitude_error_pct']:.2f} % / "
        f"{n['step_peak_direction_error_deg']:.2f}° (steps), "
        f"{n['linear_peak_magnitude_error_pct']:.2f} % / "
        f"{n['linear_peak_direction_error_deg']:.2f}° (ramps); thesis 3.8 % / 3.2°."
    )
    note = "Table 2.1 read both as steps and as linear ramps (docs/model.md F3)."
    return [_save(fig, out, "fig2_7_dual_race.png", cap, dpi, note)]


def _singularity(r, out, dpi):
    a = r["arrays"]
    fig, ax = _fig(1, 3, width=10.0, height=2.7)
    th = a["theta_deg"]
    ax[0, 0].plot(th, a["closed_2_48"], color="k", label="eq. 2.48")
    ax[0, 0].plot(
        th[::6],
        np.abs(a["det_2_48"][::6]),
        "o",
        ms=3,
        color=C_STD,
        label="|det[A]|, aj.no_slip_condition",
    )
    ax[0, 0].set_xlabel("elevation θ [deg]")
    ax[0, 0].set_ylabel(r"$|\det[\hat\Omega_i^{\mathrm{T}}]|$ [-]")
    ax[0, 0].set_title("(a) Atlas, standard wheels")
    al = a["alpha_deg"]
    ax[0, 1].plot(al, a["closed_2_127"], color="k", label="eq. 2.127: cot³α − 1")
    ax[0, 1].plot(al[::10], a["det_2_127"][::10], "o", ms=3, color=C_MEC, label="det[A], ours")
    ax[0, 1].axvline(45.0, color=C_THESIS, ls=":", label="α = 45° (singular)")
    ax[0, 1].set_ylim(-2.0, 3.0)
    ax[0, 1].set_xlabel("roller angle α [deg]")
    ax[0, 1].set_ylabel(r"$\det[\hat\Omega_i + \cot\alpha\,\hat v_i]$ [-]")
    ax[0, 1].set_title("(b) orthogonal layout")
    logd = np.log10(np.maximum(np.abs(a["det_2_132"]), 1e-16))
    m = ax[0, 2].pcolormesh(
        a["map_theta_deg"], a["map_alpha_deg"], np.clip(logd, -4, 3), shading="auto", cmap="viridis"
    )
    logc = np.log10(np.maximum(np.abs(a["closed_2_132"]), 1e-16))
    cs = ax[0, 2].contour(
        a["map_theta_deg"],
        a["map_alpha_deg"],
        logc,
        levels=[-2, -1, 0, 1, 2],
        colors="w",
        linewidths=0.7,
    )
    ax[0, 2].clabel(cs, fmt="%g", fontsize=6)
    cb = fig.colorbar(m, ax=ax[0, 2])
    cb.set_label("log₁₀ |det| [-]")
    ax[0, 2].plot([], [], color="0.5", lw=0.7, label="eq. 2.132 (white contours)")
    ax[0, 2].set_xlabel("elevation θ [deg]")
    ax[0, 2].set_ylabel("roller angle α [deg]")
    ax[0, 2].set_title("(c) Atlas, roller angle α")
    ax[0, 2].grid(False)
    for x in ax[0]:
        x.legend(loc="best")
    n = r["numbers"]
    cap = (
        "Singularity maps (eqs. 2.48, 2.127, 2.132; no thesis figure): no-slip determinant of "
        "(a) the Atlas layout against elevation, (b) the orthogonal layout against roller "
        "angle, (c) the Atlas layout against elevation and roller angle (colour: ours, white "
        "contours: closed form). Max deviation from the closed forms: "
        f"{n['eq_2_48_max_abs_error']:.1e}, {n['eq_2_127_max_abs_error']:.1e}, "
        f"{n['eq_2_132_max_rel_error']:.1e} (relative)."
    )
    return [_save(fig, out, "eq2_48_2_127_2_132_singularity.png", cap, dpi)]


def _six_wheel(r, out, dpi):
    a, n = r["arrays"], r["numbers"]
    fig, ax = _fig(1, 1, width=6.0, height=2.3)
    i = np.arange(1, 7)
    ax[0, 0].bar(i - 0.18, a["slip_ratios"], 0.36, color=C_STD, label="ours, eq. 2.35")
    ax[0, 0].bar(i + 0.18, a["slip_ratios_cf"], 0.36, color="0.6", label="eq. 2.108")
    ax[0, 0].axhline(0.0, color="k", lw=0.6)
    ax[0, 0].set_xlabel("wheel i [-]")
    ax[0, 0].set_ylabel(r"slip ratio $S_i$ [-]")
    ax[0, 0].set_title(f"S = {n['slip_factor']:.4f} (thesis 0.52)")
    cap = (
        "Six-wheel orthogonal layout (eqs. 2.106-2.110, Fig. 2.11 geometry): slip ratios for "
        "ω = (1, 1, 1, 1.5, 1.5, 1.5) rad/s with the least-squares Jacobian (eq. 2.107); "
        f"S = {n['slip_factor']:.4f} against the thesis' 0.52."
    )
    return [_save(fig, out, "eq2_110_six_wheel_slip.png", cap, dpi)]


def _triple(r, out, dpi):
    a, n = r["arrays"], r["numbers"]
    fig = Figure(figsize=(5.5, 3.6))
    ax = fig.add_subplot(projection="3d")
    ax.set_box_aspect(None, zoom=0.85)
    for i in range(3):
        R, O = a["contact_dirs"][i], a["induced_dirs"][i]
        lab_r = r"$\hat R_i$ (eq. 2.99)" if i == 0 else None
        lab_o = r"$\hat\Omega_i$ at the contact (eq. 2.100)" if i == 0 else None
        ax.quiver(0, 0, 0, *R, color=C_STD, lw=1.5, arrow_length_ratio=0.1, label=lab_r)
        ax.quiver(*R, *(0.5 * O), color=C_MEC, lw=1.5, arrow_length_ratio=0.2, label=lab_o)
        ax.text(*(1.08 * R), f"{i + 1}", fontsize=8)
    ax.set_xlim(-0.2, 1.2)
    ax.set_ylim(-0.2, 1.2)
    ax.set_zlim(-0.2, 1.0)
    ax.set_xlabel("x [R]")
    ax.set_ylabel("y [R]")
    ax.set_zlabel("z [R]")
    ax.legend(loc="upper left")
    cap = (
        "Figure 2.10 (reproduced): the collinear configuration, contacts in the XY plane "
        f"(det[R̂ᵢ] = {n['det_contact_dirs']:.1e}) with independent induced directions "
        f"(det[Ω̂ᵢ] = {n['det_rows']:.3f}), the slip-free condition of eqs. 2.85-2.86."
    )
    return [_save(fig, out, "fig2_10_triple_race_collinear.png", cap, dpi)]


# ---------------------------------------------------------------- chapter 3
def _perfect_world(r, out, dpi):
    a, n = r["arrays"], r["numbers"]
    t = a["t"]
    res = []
    fig, ax = _fig(width=6.0, height=2.3)
    for i, (lab, col) in enumerate(XYZ):
        ax[0, 0].plot(t, a["Omega"][:, i], color=col, label=f"Ω_{lab}, ours")
        ax[0, 0].plot(
            t,
            n["omega_slope_closed_form_rad_s2"][i] * t,
            ":",
            color="k",
            lw=0.8,
            label="closed form (eqs. 3.39-3.40)" if i == 0 else None,
        )
    ax[0, 0].set_xlabel("time t [s]")
    ax[0, 0].set_ylabel("Ω [rad/s]")
    ax[0, 0].legend()
    note = "duration not given in the thesis; I_w = ½ m r², [I_s] = ⅔ M_s R² (docs/model.md F9)."
    res.append(
        _save(
            fig,
            out,
            "fig3_3_omega.png",
            "Figure 3.3 (reproduced): Ω as a function of time for the orthogonal case, "
            "η = 0, rigid, T = (0.1, 0.2, 0.3) N·m: linear growth, slope within "
            f"{n['omega_slope_max_rel_error']:.1e} of the energy balance.",
            dpi,
            note,
        )
    )
    fig, ax = _fig(width=6.0, height=2.3)
    for i, lab in enumerate(("q₀", "q₁", "q₂", "q₃")):
        ax[0, 0].plot(t, a["q"][:, i], label=f"{lab}, ours")
    ax[0, 0].plot(t, a["q_cf"][:, 0], ":", color="k", lw=0.8, label="q₀, constant-axis form")
    ax[0, 0].set_xlabel("time t [s]")
    ax[0, 0].set_ylabel("Euler parameters [-]")
    ax[0, 0].legend(ncol=3, loc="lower left")
    res.append(
        _save(
            fig,
            out,
            "fig3_4_quaternion.png",
            "Figure 3.4 (reproduced): the quaternion as a function of time for the "
            "orthogonal case: harmonic, rotation about a constant axis with growing "
            f"rate (max deviation {n['quaternion_max_abs_error']:.1e}).",
            dpi,
            note,
        )
    )
    fig, ax = _fig(width=6.0, height=2.3)
    acc = n["platform_acceleration_closed_form_m_s2"]
    for i, (lab, col) in enumerate(XYZ):
        ax[0, 0].plot(t, a["Rl"][:, i], color=col, label=f"R_l,{lab}, ours")
        ax[0, 0].plot(
            t, 0.5 * acc[i] * t**2, ":", color="k", lw=0.8, label="½ (P/M_T) t²" if i == 0 else None
        )
    ax[0, 0].set_xlabel("time t [s]")
    ax[0, 0].set_ylabel("R_l [m]")
    ax[0, 0].legend()
    res.append(
        _save(
            fig,
            out,
            "fig3_5_platform.png",
            "Figure 3.5 (reproduced): R_l as a function of time for the orthogonal case, "
            "P = (0.1, 0.2, 0.3) N: parabolic, no coupling to the rotation; sphere and "
            f"platform move together (max |ΔR| = {n['max_relative_displacement_m']:g} m).",
            dpi,
            note,
        )
    )
    return res


def _rigid_displacement(r, out, dpi):
    a, n = r["arrays"], r["numbers"]
    res = []
    note = "wheel speeds ω = (0.1, 1.2, 0.3) rad/s (not stated for Figs. 3.6-3.9); printed profile."
    for fignum, eta in zip((6, 7, 8, 9), a["etas"]):
        tr = a["runs"][eta]
        fig, ax = _fig(1, 2, width=8.0, height=2.3)
        _xyz(ax[0, 0], tr.ts, tr.displacement)
        zoom = tr.ts <= 1.5
        _xyz(ax[0, 1], tr.ts[zoom], tr.displacement[zoom])
        ax[0, 0].set_title(f"η = {eta:g}, {tr.ts[-1]:.0f} s")
        ax[0, 1].set_title("first 1.5 s (magnified)")
        for x in ax[0]:
            x.set_xlabel("time t [s]")
            x.set_ylabel("ΔR [mm]")
        ax[0, 1].legend(ncol=2, loc="lower right")
        i = list(a["etas"]).index(eta)
        cap = (
            f"Figure 3.{fignum} (reproduced): ΔR as a function of time for the orthogonal case "
            f"η = {eta:g}, rigid sphere and mounts; peak {n['peak_displacement_m'][i] * 1e3:.3f} "
            f"mm (gap depth Δr = {n['gap_depth_m'][i] * 1e3:.3f} mm)."
        )
        res.append(_save(fig, out, f"fig3_{fignum}_eta_{eta:g}.png", cap, dpi, note))
    return res


def _peak_vs_eta(r, out, dpi):
    a = r["arrays"]
    fig, ax = _fig(width=6.0, height=2.5)
    ax[0, 0].plot(a["eta"], _mm(a["peak"]), "o-", color=C_STD, label="max |ΔR|, ours")
    ax[0, 0].plot(a["eta"], _mm(a["depth"]), "--", color="k", label="Δr (eq. 3.6)")
    ax[0, 0].plot(a["eta"], _mm(a["depth"]) * math.sqrt(3), ":", color="k", label="√3 Δr")
    ax[0, 0].set_xlabel("roundness ratio η [-]")
    ax[0, 0].set_ylabel("max |ΔR| [mm]")
    ax[0, 0].legend()
    cap = (
        "Figure 3.10 (reproduced): maximum magnitude of ΔR as a function of η for the orthogonal "
        "case, rigid system; it increases monotonically with η and stays between Δr and √3 Δr."
    )
    note = "ω = (0.1, 1.2, 0.3) rad/s, 14 rollers, r_b = 7.58 cm, R = 1.22 m."
    return [_save(fig, out, "fig3_10_peak_vs_eta.png", cap, dpi, note)]


def _roller_geometry(r, out, dpi):
    a = r["arrays"]
    fig, ax = _fig(1, 2, width=8.0, height=2.5)
    ax[0, 0].plot(np.degrees(a["phi"]), a["e_geometric"] * 1e3, color=C_STD, label="envelope")
    ax[0, 0].plot(
        np.degrees(a["phi"]), a["e_printed"] * 1e3, "--", color=C_THESIS, label="printed eq. 3.11"
    )
    ax[0, 0].axhline(0.0, color="k", lw=0.6)
    ax[0, 0].set_xlabel("local wheel angle φ [deg]")
    ax[0, 0].set_ylabel("r_w − r_b [mm]")
    ax[0, 0].legend()
    ax[0, 1].plot(a["eta"], _mm(a["peak_geometric"]), "o-", color=C_STD, label="envelope")
    ax[0, 1].plot(a["eta"], _mm(a["peak_printed"]), "s--", color=C_THESIS, label="printed")
    ax[0, 1].set_xlabel("roundness ratio η [-]")
    ax[0, 1].set_ylabel("max |ΔR| [mm]")
    ax[0, 1].legend()
    cap = (
        "Roller gaps: the roller-level contact envelope (default) against the printed eq. 3.11 "
        "over one roller pitch (left, η = 0.4485), and Fig. 3.10's peak against η with each "
        "(right, rigid orthogonal case)."
    )
    note = "ω = (0.1, 1.2, 0.3) rad/s, 14 rollers, r_b = 7.58 cm, R = 1.22 m; docs/model.md F19."
    return [_save(fig, out, "roller_geometry.png", cap, dpi, note)]


def _non_rigid(r, out, dpi):
    a, n = r["arrays"], r["numbers"]
    res = []
    note = "mount k = 2·10⁵ N/m, c = 50 N s/m, K′ = 0 (docs/model.md F9)."
    for fignum, C, tr, i in zip((11, 12, 13), a["C"], a["runs"], range(3)):
        fig, ax = _fig(1, 2, width=8.0, height=2.3)
        _xyz(ax[0, 0], tr.ts, tr.displacement)
        ax[0, 0].axhline(a["rigid"] * 1e3, color=C_THESIS, ls=":", lw=0.8, label="rigid peak")
        _xyz(ax[0, 1], tr.ts, tr.elastic_displacement, scale=1e6)
        ax[0, 0].set_ylabel("total ΔR = Δ + δ + r_w − r_b [mm]")
        ax[0, 1].set_ylabel("elastic part Δ + δ [μm]")
        ax[0, 0].set_title(f"total, peak {n['total_peak_m'][i] * 1e3:.3f} mm")
        ax[0, 1].set_title(f"elastic, peak {n['elastic_peak_m'][i] * 1e6:.1f} μm")
        for x in ax[0]:
            x.set_xlabel("time t [s]")
        ax[0, 0].legend(ncol=3, loc="lower right", fontsize=6.5)
        cap = (
            f"Figure 3.{fignum} (reproduced): ΔR as a function of time for the orthogonal case "
            f"η = 0.4485, K = 188208 N/m, C = {C:g} N·s/m, ω = (0.1, 1.2, 0.3) rad/s. Left: total "
            "sphere-centre displacement relative to the platform; right: its elastic part "
            "(docs/model.md F7)."
        )
        res.append(_save(fig, out, f"fig3_{fignum}_non_rigid_C_{C:g}.png", cap, dpi, note))
    return res


def _coupled_vs_vector_sum(r, out, dpi):
    a, n = r["arrays"], r["numbers"]
    fig, ax = _fig(1, 2, width=8.0, height=2.5)
    el = a["el"]
    ax[0, 0].plot(el, _mm(a["thesis"]), "o-", color=C_STD, label="vector sum ('thesis')")
    ax[0, 0].plot(el, _mm(a["coupled"]), "s-", color=C_MEC, label="exact ('coupled')")
    ax[0, 0].plot(
        n["prototype_elevation_deg"],
        _mm(n["prototype_thesis_peak_m"]),
        "x",
        color="k",
        ms=7,
        label="prototype table (F13), vector sum",
    )
    ax[0, 0].plot(
        n["prototype_elevation_deg"],
        _mm(n["prototype_coupled_peak_m"]),
        "+",
        color="k",
        ms=9,
        label="prototype table (F13), exact",
    )
    ax[0, 0].set_xlabel("elevation θ [deg]")
    ax[0, 0].set_ylabel("max |ΔR| [mm]")
    ax[0, 0].legend()
    ax[0, 1].fill_between(el, a["lb"], a["ub"], color="0.85", label="√(λmin/λmax) … √(λmax/λmin)")
    ax[0, 1].plot(el, a["coupled"] / a["thesis"], "o-", color="k", label="coupled / thesis")
    ax[0, 1].axvline(
        n["orthonormal_elevation_deg"], color=C_THESIS, ls=":", label="θ = 35.26° (orthonormal)"
    )
    ax[0, 1].set_ylim(0.4, max(2.5, 1.1 * float(np.max(a["coupled"] / a["thesis"]))))
    ax[0, 1].set_xlabel("elevation θ [deg]")
    ax[0, 1].set_ylabel("peak ratio [-]")
    ax[0, 1].legend(loc="upper center")
    cap = (
        "Vector sum against coupled model (no thesis figure): rigid-sphere peak displacement of "
        "the Atlas layout, "
        "per-contact vector sum (§3.1.2) against the exact coupled constraint solution, "
        "ω = (0.1, 1.2, 0.9) rad/s. The models coincide only at 35.26°, where the contact "
        "normals are orthonormal."
    )
    note = "14 rollers, η = 0.4485, r_b = 7.58 cm, R = 1.22 m (chapter 3/4 wheel)."
    return [_save(fig, out, "coupled_vs_vector_sum.png", cap, dpi, note)]


# ---------------------------------------------------------------- chapter 4
def _excitation(r, out, dpi):
    a, n = r["arrays"], r["numbers"]
    t = a["t"]
    res = []
    note = (
        f"Mecanum roller radius {n['mecanum_roller_radius_m'] * 1e3:g} mm, wheel r_b = 7.58 cm "
        "(Figs. 4.1-4.2 missing, docs/model.md F8); smooth part of ë (eq. 3.3)."
    )
    specs = (
        (4, 0, 1e3, "excitation e = r_w − r_b [mm]", "Positional", "position"),
        (5, 1, 1e3, "de/dt at 1 rad/s [mm/s]", "Velocity", "velocity"),
        (6, 2, 1.0, "d²e/dt² at 1 rad/s [m/s²]", "Acceleration", "acceleration"),
    )
    for fignum, k, scale, ylabel, word, key in specs:
        fig, ax = _fig(width=6.5, height=2.3)
        ax[0, 0].plot(
            t, a["std"][k] * scale, color=C_STD, label="standard (14 rollers, η = 0.4485)"
        )
        ax[0, 0].plot(t, a["mec"][k] * scale, color=C_MEC, label="Mecanum (16 rollers)")
        ax[0, 0].set_xlabel("time t [s] (wheel angle θ [rad] at 1 rad/s)")
        ax[0, 0].set_ylabel(ylabel)
        ax[0, 0].legend(loc="upper right")
        unit = {"position": "m", "velocity": "m_s", "acceleration": "m_s2"}[key]
        cap = (
            f"Figure 4.{fignum} (reproduced): {word} excitation comparison between standard and "
            "Mecanum omnidirectional wheels at unit wheel speed; peaks "
            f"{n[f'standard_peak_{key}_{unit}']:.3g} (standard) against "
            f"{n[f'mecanum_peak_{key}_{unit}']:.3g} (Mecanum), SI units."
        )
        res.append(_save(fig, out, f"fig4_{fignum}_excitation_{key}.png", cap, dpi, note))
    return res


def _transmission(r, out, dpi):
    a, n = r["arrays"], r["numbers"]
    fig, ax = _fig(1, 2, width=8.0, height=2.5)
    for j, (name, lab) in enumerate((("iota", "ι = |Ω|/|ω| [-]"), ("xi", "ξ = (R/r) ι [-]"))):
        s, m = a[name]
        ax[0, j].plot(a["norm"], s, "x", ms=3, color=C_STD, label="regular (α = 90°)")
        ax[0, j].plot(a["norm"], m, "+", ms=4, color=C_MEC, label="Mecanum (α = 45°)")
        ax[0, j].set_xlabel("|ω| [rad/s]")
        ax[0, j].set_ylabel(lab)
        ax[0, j].legend(loc="lower right")
    cap = (
        "Figure 4.7 (reproduced): ι (left) and ξ (right) for regular (x) and Mecanum (+) "
        f"wheels, Atlas layout at 40°, ωᵢ on a {n['grid_step_rad_s']:g} rad/s grid over 0-2.5 "
        "rad/s. Regular ≥ Mecanum everywhere; equal only for ω₁ = ω₂ = ω₃, the regular minimum "
        "and the Mecanum maximum."
    )
    return [_save(fig, out, "fig4_7_transmission.png", cap, dpi, "r = 7.58 cm, R = 1.22 m.")]


def _natural_frequency(r, out, dpi):
    a, n = r["arrays"], r["numbers"]
    K = a["K"] / 1e3
    res = []
    fig, ax = _fig(1, 2, width=8.0, height=2.5)
    for k, (lo, hi) in a["f48"].items():
        ax[0, 0].plot(K, lo, label=f"k = {k:.0e} N/m")
        ax[0, 1].plot(K, hi, label=f"k = {k:.0e} N/m")
    ax[0, 0].set_title("lower root")
    ax[0, 1].set_title("upper root")
    for x in ax[0]:
        x.set_xlabel("contact stiffness K [kN/m]")
        x.set_ylabel("natural frequency [Hz]")
        x.legend()
    note = "M_s = 5 kg, m = 0.25 kg; k values chosen (figure missing, docs/model.md F8)."
    res.append(
        _save(
            fig,
            out,
            "fig4_8_frequency_vs_K_k.png",
            "Figure 4.8 (reproduced): natural frequency (eq. 4.9) as a function of the "
            "sphere stiffness K and the mount stiffness k, K′ = 0: both raise it.",
            dpi,
            note,
        )
    )
    fig, ax = _fig(1, 2, width=8.0, height=2.5)
    for Kp, (lo, hi) in a["f49"]["printed"].items():
        (ln,) = ax[0, 0].plot(K, hi, label=f"K′ = {Kp:.0e} N/m, printed")
        ax[0, 0].plot(K, a["f49"]["physical"][Kp][1], "--", color=ln.get_color(), lw=0.9)
    ax[0, 0].plot([], [], "--", color="k", label="dashed: physical sign")
    ax[0, 0].set_title("upper root, k = 0")
    Kps = n["fig_4_9_closure_stiffness_n_per_m"]
    ax[0, 1].plot(
        np.array(Kps) / 1e3, n["printed_high_hz"], "o-", color=C_STD, label="printed eq. 4.9"
    )
    ax[0, 1].plot(
        np.array(Kps) / 1e3,
        n["physical_high_hz"],
        "s--",
        color=C_MEC,
        label="physical sign (docs/model.md F5)",
    )
    ax[0, 1].set_title("magnified: K = 188208 N/m")
    ax[0, 0].set_xlabel("contact stiffness K [kN/m]")
    ax[0, 1].set_xlabel("closure stiffness K′ [kN/m]")
    for x in ax[0]:
        x.set_ylabel("natural frequency [Hz]")
        x.legend(fontsize=6.5)
    res.append(
        _save(
            fig,
            out,
            "fig4_9_frequency_vs_K_Kprime.png",
            "Figure 4.9 (reproduced): natural frequency as a function of K and the "
            "closure stiffness K′, k = 0. With the printed sign a larger K′ lowers the "
            "frequency (the thesis' finding); with the physical sign it raises it.",
            dpi,
            "K′ values chosen (figure missing, docs/model.md F8).",
        )
    )
    return res


def _peak_vs_K(r, out, dpi):
    a, n = r["arrays"], r["numbers"]
    K = a["K"]
    res = []
    note = (
        f"Mecanum roller radius {n['mecanum_roller_radius_m'] * 1e3:g} mm (docs/model.md F8); "
        "k = 2·10⁵ N/m, c = 50 N s/m, C = 0."
    )
    for fig_id, num, w, rng in (
        ("fig_4_10", 10, "(0.1, 1.2, 0.9)", (0.04, 0.11)),
        ("fig_4_11", 11, "(2, 2, 2)", (0.06, 0.12)),
    ):
        pk = a[fig_id]
        fig, ax = _fig(1, 2, width=8.5, height=2.6)
        x = ax[0, 0]
        x.loglog(K[1:], _mm(pk[0, 1:, 0]), "o-", color=C_STD, label="standard, total")
        x.loglog(K[1:], _mm(pk[1, 1:, 0]), "s-", color=C_MEC, label="Mecanum, total")
        x.loglog(
            K[1:], _mm(pk[0, 1:, 1]), "o--", color=C_STD, mfc="none", label="standard, elastic"
        )
        x.loglog(K[1:], _mm(pk[1, 1:, 1]), "s--", color=C_MEC, mfc="none", label="Mecanum, elastic")
        x.axhline(_mm(pk[0, 0, 0]), color=C_STD, ls=":", lw=0.9, label="standard, K = 0 (rigid)")
        x.axhline(_mm(pk[1, 0, 0]), color=C_MEC, ls=":", lw=0.9, label="Mecanum, K = 0 (rigid)")
        x.set_xlabel("contact stiffness K [N/m]")
        x.set_ylabel("max |ΔR| [mm]")
        x.legend(fontsize=6, ncol=2, loc="lower left")
        y = ax[0, 1]
        y.axhspan(*rng, color="0.88", label=f"thesis {rng[0]} < κ < {rng[1]}")
        y.semilogx(K[1:], pk[1, 1:, 0] / pk[0, 1:, 0], "o-", color="k", label="κ, total")
        y.semilogx(
            K[1:],
            pk[1, 1:, 1] / pk[0, 1:, 1],
            "o--",
            color="k",
            mfc="none",
            label="κ, elastic part",
        )
        y.axhline(pk[1, 0, 0] / pk[0, 0, 0], color="k", ls=":", lw=0.9, label="κ at K = 0")
        y.semilogx(
            K[1:],
            a[f"{fig_id}_kappa_c8500"],
            "s-.",
            color="0.5",
            ms=4,
            label="κ, total, C = 8500 N s/m",
        )
        y.set_xlabel("contact stiffness K [N/m]")
        y.set_ylabel("κ (eq. 4.10) [-]")
        y.legend(fontsize=6.5)
        cap = (
            f"Figure 4.{num} (reproduced): maximum sphere-centre displacement as a function of K, "
            f"standard against Mecanum wheels, ω = {w} rad/s, Atlas layout 40°, and κ (eq. 4.10). "
            "Total displacement and elastic part shown; K = 0 is the rigid sphere (docs/model.md "
            "F6)."
        )
        res.append(_save(fig, out, f"fig4_{num}_peak_vs_K.png", cap, dpi, note))
    return res


def _kappa_sweep(r, out, dpi):
    a, n = r["arrays"], r["numbers"]
    fig, ax = _fig(width=6.5, height=2.5)
    ax[0, 0].axhspan(0.04, 0.12, color="0.88", label="thesis 0.04 < κ < 0.12 (eq. 4.12)")
    Ks = np.unique(a["K_total"])
    for K in Ks:
        sel = a["K_total"] == K
        lab = "rigid (K = 0)" if K == 0 else f"K = {K:.3g} N/m"
        ax[0, 0].plot(a["norm"][sel], a["kappa_total"][sel], "o", ms=4, label=f"total, {lab}")
    ax[0, 0].plot(
        a["norm_elastic"], a["kappa_elastic"], "x", ms=4, color="0.4", label="elastic part, K > 0"
    )
    ax[0, 0].set_yscale("log")
    ax[0, 0].set_xlabel("|ω| [rad/s]")
    ax[0, 0].set_ylabel("κ (eq. 4.10) [-]")
    cap = (
        f"Eq. 4.12 (no thesis figure): κ for {n['num_speed_sets']} random speed sets "
        "0 < ωᵢ < 12 rad/s (eq. 4.11), Atlas layout 40°."
    )
    note = (
        "Mecanum roller radius 9 mm (docs/model.md F8); speeds drawn with seed 412, "
        f"{n['duration_s']:g} s."
    )
    return [_save(fig, out, "eq4_12_kappa_sweep.png", cap, dpi, note, legend_cols=3)]


def _mount_closure(r, out, dpi):
    a = r["arrays"]
    res = []
    note = (
        "K′ physical sign (docs/model.md F5); k and K′ ranges chosen (figures missing, "
        "docs/model.md F8)."
    )
    fig, ax = _fig(1, 2, width=8.0, height=2.5)
    p = a["fig_4_12"]
    x = ax[0, 0]
    for j, (lab, col) in enumerate((("standard", C_STD), ("Mecanum", C_MEC))):
        x.loglog(a["k"], _mm(p[j, :, 0]), "o-", color=col, label=f"{lab}, total")
        x.loglog(a["k"], _mm(p[j, :, 1]), "o--", color=col, mfc="none", label=f"{lab}, elastic")
    x.set_xlabel("mount stiffness k [N/m]")
    x.set_ylabel("max |ΔR| [mm]")
    x.legend(fontsize=6.5)
    ax[0, 1].semilogx(a["k"], p[1, :, 0] / p[0, :, 0], "o-", color="k", label="κ, total")
    ax[0, 1].semilogx(
        a["k"], p[1, :, 1] / p[0, :, 1], "o--", color="k", mfc="none", label="κ, elastic"
    )
    ax[0, 1].set_xlabel("mount stiffness k [N/m]")
    ax[0, 1].set_ylabel("ratio κ [-]")
    ax[0, 1].legend()
    res.append(
        _save(
            fig,
            out,
            "fig4_12_mount_stiffness.png",
            "Figure 4.12 (reproduced): maximal magnitude and ratio κ as a function of "
            "the mount stiffness kᵢ for K = 190000 N/m, Atlas layout 40°.",
            dpi,
            "ω = (0.1, 1.2, 0.9) rad/s (not stated). " + note,
        )
    )
    for fig_id, num, text in (
        ("fig_4_13", 13, "K = 0 N/m (rigid sphere), ω = (2, 2, 2) rad/s"),
        ("fig_4_14", 14, "K = 0 N/m (rigid sphere), ω = (0.1, 1.2, 0.9) rad/s"),
        ("fig_4_15", 15, "K = 170000 N/m, ω = (0.1, 1.2, 0.9) rad/s"),
    ):
        p = a[fig_id]
        fig, ax = _fig(width=6.0, height=2.3)
        x = ax[0, 0]
        for j, (lab, col) in enumerate((("standard", C_STD), ("Mecanum", C_MEC))):
            x.plot(a["Kp"], _mm(p[j, :, 0]), "o-", color=col, label=f"{lab}, total")
            if fig_id == "fig_4_15":
                x.plot(
                    a["Kp"], _mm(p[j, :, 1]), "o--", color=col, mfc="none", label=f"{lab}, elastic"
                )
        x.set_xscale("symlog", linthresh=1e3)
        x.set_yscale("log")
        x.set_xlabel("closure stiffness K′ [N/m]")
        x.set_ylabel("max |ΔR| [mm]")
        x.legend(fontsize=6.5)
        extra = " (the caption prints 1700000)" if num == 15 else ""
        res.append(
            _save(
                fig,
                out,
                f"fig4_{num}_closure_stiffness.png",
                f"Figure 4.{num} (reproduced): maximum magnitude as a function of K′ for "
                f"{text}{extra}, standard and Mecanum wheels.",
                dpi,
                note,
            )
        )
    return res


def _potential(r, out, dpi):
    a, n = r["arrays"], r["numbers"]
    res = []
    note = (
        "Mecanum r_r = π r_b/(√2 N), touching ellipses (rule in the missing figures, "
        "docs/model.md F8); r_b = 7.58 cm, R = 1.22 m."
    )
    specs = (
        (16, 0, "max |e| [m]", "magnitude", "eta_crossing_position"),
        (17, 1, "max |ė| at 1 rad/s [m/s]", "velocity", "eta_crossing_velocity"),
        (18, 2, "max |ë| at 1 rad/s [m/s²]", "acceleration", None),
    )
    for num, k, ylabel, word, cross in specs:
        fig, ax = _fig(1, 2, width=8.0, height=2.5, sharey=True)
        ax[0, 0].loglog(a["eta"], a["std"][k], color=C_STD, label="standard, 14 rollers")
        ax[0, 0].axhline(
            a["mec"][k].min(), color=C_MEC, ls=":", label=f"best Mecanum (N = {a['N'].max():.0f})"
        )
        if cross is not None and n[cross] > 0:
            ax[0, 0].axvline(n[cross], color="k", ls="--", lw=0.8, label=f"η* = {n[cross]:.3g}")
        ax[0, 0].axvline(0.4485, color="0.5", ls="-.", lw=0.8, label="η = 0.4485")
        ax[0, 0].set_xlabel("roundness ratio η [-]")
        ax[0, 0].set_ylabel(ylabel)
        ax[0, 1].loglog(a["N"], a["mec"][k], color=C_MEC, label="Mecanum")
        ax[0, 1].axvline(16, color="0.5", ls="-.", lw=0.8, label="N = 16")
        ax[0, 1].set_xlabel("number of rollers N [-]")
        for x in ax[0]:
            x.legend(fontsize=6.5)
        cap = (
            f"Figure 4.{num} (reproduced): maximum excitation {word} comparison, standard "
            "omnidirectional wheel against η (left), Mecanum wheel against roller count (right), "
            "closed forms (aj.peak_excitation), same wheel diameter."
        )
        res.append(_save(fig, out, f"fig4_{num}_potential_{word}.png", cap, dpi, note))
    return res


RENDERERS = {
    "fig_2_7_dual_race": _fig_2_7,
    "singularity_maps": _singularity,
    "six_wheel_slip": _six_wheel,
    "triple_race_collinear": _triple,
    "fig_3_3_3_5_perfect_world": _perfect_world,
    "fig_3_6_3_9_rigid_displacement": _rigid_displacement,
    "fig_3_10_peak_vs_eta": _peak_vs_eta,
    "roller_geometry_vs_printed_profile": _roller_geometry,
    "fig_3_11_3_13_non_rigid": _non_rigid,
    "coupled_vs_vector_sum": _coupled_vs_vector_sum,
    "fig_4_4_4_6_excitation": _excitation,
    "fig_4_7_transmission": _transmission,
    "fig_4_8_4_9_natural_frequency": _natural_frequency,
    "fig_4_10_4_11_peak_vs_stiffness": _peak_vs_K,
    "eq_4_12_kappa_sweep": _kappa_sweep,
    "fig_4_12_4_15_mount_closure": _mount_closure,
    "fig_4_16_4_18_excitation_potential": _potential,
}


def render(item_id: str, result: dict, out_dir, dpi: int = 130) -> list[tuple[str, str]]:
    """Draw the figures of one item into `out_dir`.

    **Arguments:**

    - `item_id`: a key of `items.ITEMS`.
    - `result`: the dict its item function returned (uses `arrays` and `numbers`).
    - `out_dir`: existing folder for the PNG files.
    - `dpi`: resolution.

    **Returns:** `[(file name, caption), ...]`.
    """
    out = Path(out_dir)
    with matplotlib.rc_context(STYLE):
        return RENDERERS[item_id](result, out, dpi)
