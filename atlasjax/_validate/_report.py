"""Report writer of `atlasjax validate`: report.md, summary.json and PNG plots."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._compare import TARGETS, spectrum

AXES = "xyz"


def _f(x, fmt="{:.3g}"):
    return ", ".join(fmt.format(v) for v in np.ravel(x))


def write_plots(out: Path, traces: dict) -> list[str]:
    """Per case: displacement traces, spectra and sphere rates (MuJoCo against every
    atlasjax profile)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for name, tr in traces.items():
        mj = tr["mujoco"]
        profs = tr["profiles"]
        fig, axs = plt.subplots(3, 2, figsize=(12, 8), sharex="col")
        for k in range(3):
            first = next(iter(profs.values()))[1]
            axs[k, 0].plot(mj.t, 1e3 * first[:, k], "k-", lw=1.6, label="MuJoCo")
            f, A = spectrum(mj.t, first)
            axs[k, 1].semilogy(f, 1e3 * A[:, k] + 1e-9, "k-", lw=1.6, label="MuJoCo")
            for prof, (aj, _) in profs.items():
                axs[k, 0].plot(aj.t, 1e3 * aj.displacement[:, k], lw=0.9, label=prof)
                f2, A2 = spectrum(aj.t, aj.displacement)
                axs[k, 1].semilogy(f2, 1e3 * A2[:, k] + 1e-9, lw=0.9, label=prof)
            axs[k, 0].set_ylabel(f"ΔR_{AXES[k]} [mm]")
            axs[k, 1].set_xlim(0, 60)
        axs[0, 0].legend(fontsize=8)
        axs[2, 0].set_xlabel("t [s]")
        axs[2, 1].set_xlabel("f [Hz]")
        axs[0, 1].set_title("amplitude spectra [mm]")
        fig.suptitle(f"{name}: sphere-centre displacement, MuJoCo vs atlasjax")
        fig.tight_layout()
        p = out / f"{name}_displacement.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(p.name)
        fig, ax = plt.subplots(figsize=(10, 4))
        aj0 = next(iter(profs.values()))[0]
        s = np.linalg.norm(aj0.omega_kinematic[0])
        ax.plot(mj.t, np.linalg.norm(mj.omega, axis=1) / s, "k-", lw=0.8, label="MuJoCo")
        for prof, (aj, _) in profs.items():
            ax.plot(aj.t, np.linalg.norm(aj.omega, axis=1) / s, lw=0.9, label=f"atlasjax {prof}")
        ax.set_ylabel("|Ω| / |J ω|")
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=8)
        ax.set_title(f"{name}: sphere rate")
        fig.tight_layout()
        p = out / f"{name}_rate.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(p.name)
    return files


def convergence_plot(out: Path, rows: list[dict]) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for dt in sorted({r["timestep_s"] for r in rows}):
        rr = sorted(
            (r for r in rows if r["timestep_s"] == dt), key=lambda r: r["contact_timeconst_s"]
        )
        tau = [r["contact_timeconst_s"] for r in rr]
        ax.loglog(
            tau, [abs(r["peak_error_pct"]) + 1e-4 for r in rr], "o-", label=f"peak, dt={dt:g}"
        )
        ax.loglog(
            tau, [abs(r["p2p_worst_error_pct"]) + 1e-4 for r in rr], "s--", label=f"p2p, dt={dt:g}"
        )
    ax.set_xlabel("contact time constant τ [s]")
    ax.set_ylabel("|atlasjax − MuJoCo| [%]")
    ax.legend(fontsize=8)
    fig.tight_layout()
    p = out / "convergence.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p.name


def _slope(rows, dt):
    rr = [r for r in rows if r["timestep_s"] == dt and abs(r["peak_error_pct"]) > 0]
    if len(rr) < 2:
        return None
    x = np.log([r["contact_timeconst_s"] for r in rr])
    y = np.log([abs(r["rms_difference_m"]) for r in rr])
    return float(np.polyfit(x, y, 1)[0])


def write_report(out: Path, summary: dict, plots: list[str], conv_plot: str | None) -> str:
    """report.md text: every number and verdict comes from `summary` (this run)."""
    L = [
        "# MuJoCo against atlasjax: roller-level validation",
        "",
        f"Mode: {'quick' if summary['quick'] else 'full'}; simulated {summary['t_end_s']:g} s "
        f"per case; MuJoCo time step {summary['mujoco_timestep_s']:g} s, contact time constant "
        f"τ = {summary['contact_timeconst_s']:g} s; wall time {summary['wall_s']:.0f} s.",
        "",
        "MuJoCo model: `atlasjax export-mjcf` (roller-level: free sphere, velocity-driven hubs, "
        "passive barrel rollers as convex meshes, Mecanum rollers as cylinders, explicit "
        "sphere-roller contacts). atlasjax: coupled model with rigid contacts; three wheels on "
        "rigid mounts (ΔR = [R̂]⁻ᵀ (r_b − r_w)), four wheels on the compliant mounts of "
        "MuJoCo's slide joints, with the rolling added mass (`rolling_inertia=True`; the "
        "variant `geometric_no_rolling_inertia` shows the model without it, no target). "
        "The sphere rate of atlasjax is "
        + (
            "the rolling rate `Trajectory.Omega_rolling`."
            if summary.get("rolling_rate")
            else "J ω (no rolling-rate output in this version)."
        ),
        "",
        "Static penetration: MuJoCo's soft contact sinks the sphere by the amounts below "
        "under the load; every MuJoCo displacement is measured from the equilibrium of the "
        "same model settled with all wheels on roller middles (that offset is subtracted).",
        "",
        "## Verdicts (default geometric profile; mean rate: MuJoCo against J ω)",
        "",
    ]
    for v in summary["verdicts"]:
        L.append(f"- {v['sentence']}")
    npass = sum(v["passed"] for v in summary["verdicts"])
    L += ["", f"{npass} of {len(summary['verdicts'])} targets met.", ""]
    L += ["## Cases", ""]
    failed = {v["case"] for v in summary["verdicts"] if not v["passed"]}
    for name, c in summary["cases"].items():
        mr = c["mujoco_rate"]
        if "preload_n" in c:  # a compliant case (`_compliant`)
            L += [
                f"### {name}: {c['title']}",
                "",
                f"Preload {c['preload_n']:.4g} N (atlasjax needs {c['preload_required_n']:.4g} N "
                f"on the platform's own load to keep every contact pressed); metrics over "
                f"[{c['settle_s']:.3g}, {c['t_end_s']:.3g}] s; MuJoCo step "
                f"{1e6 * c['mujoco_timestep_s']:.4g} µs (C dt/M_s ≤ {c['damping_accuracy']:g}), "
                f"{c['mujoco_steps']} steps in {c['mujoco_wall_s']:.1f} s; MuJoCo in contact "
                + ", ".join(f"{100 * v:.2f}" for v in c["mujoco_contact_fraction"])
                + " % of the samples; smallest normal forces MuJoCo "
                + _f(np.asarray(c["min_normal_force_n"]["mujoco"]), "{:.4g}")
                + " N, atlasjax "
                + _f(np.asarray(c["min_normal_force_n"]["atlasjax"]), "{:.4g}")
                + " N"
                + ("" if c["contacts_pressed"] else " (a contact lifted off: not comparable)")
                + ".",
                "",
            ]
        else:
            L += [
                f"### {name}: {c['title']}",
                "",
                f"Static penetration {_f(1e6 * np.asarray(c['static_penetration_m']))} µm "
                f"(gap depth Δr {1e6 * float(np.max(c['gap_depth_m'])):.4g} µm, mesh chordal "
                f"bound {1e6 * float(np.max(c['facet_error_bound_m'])):.3g} µm); MuJoCo "
                f"{c['mujoco_steps']} steps in {c['mujoco_wall_s']:.1f} s.",
                "",
            ]
        if c.get("known_miss") and name in failed:
            L += [f"Run at the thesis' values, untuned; where it misses: {c['known_miss']}.", ""]
        if "contact_stiffness_n_per_m" in c:
            L += [
                f"Elastic contacts: K = {c['contact_stiffness_n_per_m']:.4g} N/m (MuJoCo's "
                f"static stiffness), C = {c['contact_damping_n_s_per_m']:.4g} N s/m.",
                "",
            ]
        L += [
            f"MuJoCo sphere rate: mean error vs J ω {mr['mean_rate_error_pct']:.3g} %, ripple "
            f"rms {mr['ripple_rms_pct']:.3g} %, p2p {mr['ripple_p2p_pct']:.3g} % of |J ω|.",
            "",
            "| profile | mean rate err vs Jω [%] | ripple rms / p2p [%] | peak abs(ΔR) aj / MuJoCo "
            "[µm] | peak err [%] | p2p x,y,z aj [µm] | p2p x,y,z MuJoCo [µm] | p2p err [%] | "
            "p2p ratio | rms diff [µm] |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for prof, e in c["profiles"].items():
            r, a, m, k = (
                e["atlasjax_rate"],
                e["atlasjax_displacement"],
                e["mujoco_displacement"],
                e["comparison"],
            )
            L.append(
                f"| {prof} | {r['mean_rate_error_pct']:.3g} | {r['ripple_rms_pct']:.3g} / "
                f"{r['ripple_p2p_pct']:.3g} | {1e6 * a['peak_m']:.4g} / {1e6 * m['peak_m']:.4g} "
                f"| {k['peak_error_pct']:+.3g} | {_f(1e6 * a['p2p_axis_m'], '{:.4g}')} | "
                f"{_f(1e6 * m['p2p_axis_m'], '{:.4g}')} | {_f(k['p2p_axis_error_pct'], '{:+.3g}')} "
                f"| {_f(k['peak_to_peak_ratio'], '{:.3g}')} | "
                f"{_f(1e6 * k['rms_difference_m'], '{:.3g}')} |"
            )
        L.append("")
    rows = summary.get("convergence", [])
    if rows:
        L += [
            "## Convergence with MuJoCo's time step and contact softness",
            "",
            "Case atlas40_s1, geometric profile (atlasjax at dt = 1e-4 s).",
            "",
            "| dt [s] | τ [s] | peak err [%] | worst p2p err [%] | rms diff [µm] | "
            "penetration [µm] | mean rate err [%] |",
            "|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            L.append(
                f"| {r['timestep_s']:g} | {r['contact_timeconst_s']:g} | "
                f"{r['peak_error_pct']:+.3g} | {r['p2p_worst_error_pct']:+.3g} | "
                f"{1e6 * r['rms_difference_m']:.3g} | {1e6 * r['static_penetration_m']:.3g} | "
                f"{r['mean_rate_error_pct']:.3g} |"
            )
        dts = sorted(
            {r["timestep_s"] for r in rows}, key=lambda d: -sum(r["timestep_s"] == d for r in rows)
        )
        s = _slope(rows, dts[0])
        if s is not None:
            L += [
                "",
                f"At dt = {dts[0]:g} s the RMS trace difference scales as τ^{s:.2f}: "
                + (
                    "the disagreement is MuJoCo's contact softness and vanishes as the contact "
                    "stiffens."
                    if s > 0.3
                    else "it does not shrink with τ: the residual is not the contact softness "
                    "(mesh facets, time step or the model)."
                ),
            ]
        L.append("")
        if conv_plot:
            L += [f"![convergence]({conv_plot})", ""]
    L += ["## Plots", ""] + [f"![{p}]({p})" for p in plots] + [""]
    L += [
        "Targets (geometric profile): mean rate within "
        f"{TARGETS['mean_rate_error_pct']:g} % of J ω; peak |ΔR| and per-axis peak-to-peak "
        f"within {TARGETS['peak_displacement_error_pct']:g} % of MuJoCo.",
        "",
    ]
    text = "\n".join(L)
    (out / "report.md").write_text(text)
    return text
