"""Wheel-type study (in the spirit of thesis §4.3.5): which wheel type vibrates least on the
thesis' Atlas layout, and what it costs in transmission effectiveness ξ.

Part 1 (comparison, on the geometric envelopes). The thesis Atlas layout at 40° elevation
(`aj.thesis_atlas_params`: R = 1.22 m, r_b = 7.58 cm, coupled vibration model, the study's
contact damping 8500 N s/m) with

- standard wheels (α = 90°, 14 rollers, geometric envelope, docs/model.md F19) over a sweep
  of the roundness ratio η, the thesis' η = 0.4485 among them;
- the chapter 4 Mecanum wheel (α = 45°, 16 rollers, r_r = 9 mm) with eq. 4.6, the thesis'
  planar formula (profile "thesis"), and with ideal rollers (profile "geometric", F21, which
  MuJoCo confirms: docs/validation.md case mecanum40_ideal_s1). Cylinder rollers exist only
  in the MuJoCo export, not as an atlasjax profile, so they are not a row;
- a dual-race wheel on the same layout and wheel radius: the demonstrator's race geometry
  (`aj.presets.atlas_demonstrator`: 8 rollers a race, races covering 60 % of their pitch,
  the export's default) scaled to r_b = 7.58 cm, excitation by the races' upper envelope
  (form "races", F23).

Each row reports ξ (`aj.optimize.xi_term` over the default 26-direction duty cycle: its
true minimum, the diagnostic `xi_min`, not the soft-min, and its mean), the closed-form peak
excitation and steepest slope of the envelope (`peak_excitation`, the quantities of thesis
Figs. 4.16-4.17), and the worst steady-state peak |ΔR| over every roller phase
(`aj.worst_phase_vibration`, F22) for unit sphere rates about z (yaw), x (roll), y (pitch) and
the diagonal, wheel speeds from `aj.inverse_kinematics`, and the worst over them: no horizon,
no phase samples.

Part 2 (optimisation, kept from the earlier study and still on its earlier metric): α and η
free (tied over the wheels) from α = 75°, η = 0.4485, objective w_v · vibration − mean ξ
(normalised) for a sweep of the vibration weight w_v, the vibration being the duty cycle's
short runs (yaw and roll at 1 rad/s, 8 roller phases, 0.25 s each; `metric = "runs"`), not
the worst-phase peak of part 1. The sweep reuses one compiled loss (the weights are an
argument of `optimize`).

    python optimize/wheel_type_study.py [--steps N] [--out DIR] [--no-pareto] [--keep]
    python optimize/wheel_type_study.py --requote   # the quote again from the kept run

`--keep` (both parts) writes the kept run optimize/wheel_type_study.json (with the date, the
machine and the command) and its rendering (`render`) between the markers of
optimize/README.md; tests/test_wheel_type_quote.py checks that the quote is the rendering of
the kept run and that the verdict sentences follow from its numbers.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import atlasjax as aj

ROOT = Path(__file__).resolve().parents[1]
KEPT = ROOT / "optimize" / "wheel_type_study.json"
DOC = ROOT / "optimize" / "README.md"
BEGIN = "<!-- BEGIN WHEEL TYPE STUDY: optimize/wheel_type_study.py -->"
END = "<!-- END WHEEL TYPE STUDY -->"

ELEVATION_DEG = 40.0
CONTACT_DAMPING = 8500.0  # N s/m, the study's (the thesis Atlas default has none)
THESIS_ETA = 0.4485
ETAS = (0.1, 0.2, 0.3, THESIS_ETA, 0.6)
SPEED = 1.0  # |Ω| [rad/s] of every vibration motion
MOTIONS = {
    "yaw z": (0.0, 0.0, 1.0),
    "roll x": (1.0, 0.0, 0.0),
    "pitch y": (0.0, 1.0, 0.0),
    "diagonal": tuple(np.ones(3) / math.sqrt(3.0)),
}
#: the dual-race wheel: the demonstrator's races (presets.atlas_demonstrator) scaled to r_b
DEMO_WHEEL_RADIUS, DEMO_ROLLER_RADIUS, DEMO_RACE_OFFSET, DEMO_ROLLERS = 0.025, 0.00485, 0.0125, 8.0
DUAL_ETA = 0.4  # races covering 60 % of their pitch (the MJCF export's dual_race_gap)
DUAL_ETA_GAPPY = 0.6  # gaps wider than half a race pitch: both races in a gap at each switch


# ------------------------------------------------------------------------------ the wheels
def _kwargs():
    return {"vibration_model": "coupled", "contact_damping": CONTACT_DAMPING}


def standard(eta, alpha_deg=90.0):
    p = aj.thesis_atlas_params(ELEVATION_DEG, eta=eta, **_kwargs())
    if alpha_deg == 90.0:
        return p
    return eqx.tree_at(lambda q: q.layout.roller_angles, p, jnp.full(3, math.radians(alpha_deg)))


def mecanum(profile):
    """The chapter 4 Mecanum wheel: eq. 4.6 (`"thesis"`) or ideal rollers (`"geometric"`)."""
    p = aj.thesis_atlas_params(ELEVATION_DEG, wheel="mecanum", **_kwargs())
    if profile == "thesis":
        return p
    sh = p.shape
    shape = aj.WheelShape.mecanum(
        sh.num_rollers, sh.roller_radius, sh.base_radius, profile=profile, num_wheels=3
    )
    return aj.make_params(p.layout, shape, **_kwargs())


def dual_race(eta=DUAL_ETA):
    """The demonstrator's dual-race wheel scaled to the thesis wheel radius, on the thesis
    Atlas layout (same sphere, elevation and platform parameters as the other rows)."""
    std = aj.thesis_atlas_params(ELEVATION_DEG)
    r_b = float(std.layout.wheel_radii[0])
    s = r_b / DEMO_WHEEL_RADIUS
    lay = aj.presets.atlas(
        math.radians(ELEVATION_DEG),
        sphere_radius=float(std.layout.sphere_radius),
        wheel_radius=r_b,
        race_type="dual",
        race_offsets=s * DEMO_RACE_OFFSET,
        roller_radii=s * DEMO_ROLLER_RADIUS,
        rollers_per_race=DEMO_ROLLERS,
    )
    return aj.make_params(lay, aj.WheelShape.from_races(lay, eta), **_kwargs())


def rows_spec():
    """(key, label, params builder) of every row of part 1."""
    spec = [
        (
            f"standard_eta_{eta:g}",
            f"standard, η = {eta:g}" + (" (thesis)" if eta == THESIS_ETA else ""),
            lambda eta=eta: standard(eta),
        )
        for eta in ETAS
    ]
    spec += [
        ("mecanum_eq_4_6", "Mecanum, eq. 4.6 (thesis formula)", lambda: mecanum("thesis")),
        ("mecanum_ideal", "Mecanum, ideal rollers (F21)", lambda: mecanum("geometric")),
        ("dual_race", f"dual race, η = {DUAL_ETA:g} (F23)", dual_race),
        (
            "dual_race_gappy",
            f"dual race, η = {DUAL_ETA_GAPPY:g} (F23)",
            lambda: dual_race(DUAL_ETA_GAPPY),
        ),
    ]
    return spec


# ------------------------------------------------------------------------------ the metric
@eqx.filter_jit
def worst_phase_peaks(params, omegas):
    """The worst steady-state peak |ΔR| [m] over every roller phase of each sphere rate of
    `omegas` (motions, 3) [rad/s], wheel speeds from the inverse kinematics (F22)."""

    def one(Om):
        w = aj.inverse_kinematics(params.layout, Om)
        return aj.worst_phase_vibration(params, w).peak_m

    return jax.vmap(one)(omegas)


def motion_omegas():
    return SPEED * jnp.asarray(np.array(list(MOTIONS.values()), dtype=float))


@eqx.filter_jit
def _xi(params, duty):
    return aj.optimize.xi_term(params, duty)[1]


def row_metrics(key, label, params, duty):
    t0 = time.perf_counter()
    peaks = np.asarray(worst_phase_peaks(params, motion_omegas()))
    xi = _xi(params, duty)
    ex = aj.peak_excitation(params.shape, params.layout.sphere_radius)
    lay, sh = params.layout, params.shape
    names = list(MOTIONS)
    k = int(np.argmax(peaks))
    row = {
        "key": key,
        "label": label,
        "kind": sh.kind,
        "form": sh.form,
        "race_type": lay.race_types[0],
        "alpha_deg": math.degrees(float(lay.roller_angles[0])),
        "rollers": float(sh.num_rollers[0]) * (sh.races if sh.races > 1 else 1),
        "eta": float(sh.roundness[0]),
        "wheel_radius_m": float(lay.wheel_radii[0]),
        "roller_radius_m": float(sh.roller_radius[0]),
        "race_offset_m": float(lay.race_offsets[0]) if sh.races > 1 else 0.0,
        "xi_min": float(xi["xi_min"]),
        "xi_mean": float(xi["xi_mean"]),
        "excitation_peak_m": float(np.max(ex.position)),
        "excitation_slope_m_per_rad": float(np.max(ex.velocity)),
        "peaks_m": {m: float(v) for m, v in zip(names, peaks)},
        "worst_m": float(peaks[k]),
        "worst_motion": names[k],
        "wall_s": time.perf_counter() - t0,
    }
    print(
        f"{label:42s} xi_min {row['xi_min']:.4f} mean {row['xi_mean']:.4f}  "
        + "  ".join(f"{m} {1e6 * v:9.4f}" for m, v in row["peaks_m"].items())
        + f"  worst {1e6 * row['worst_m']:9.4f} um  ({row['wall_s']:.1f} s)",
        flush=True,
    )
    return row


def compare(duty):
    return [row_metrics(key, label, build(), duty) for key, label, build in rows_spec()]


# ------------------------------------------------------------------------------ part 2
ALPHA_BOUNDS_DEG, ETA_BOUNDS = (30.0, 150.0), (0.05, 0.95)
PARETO_WEIGHTS = (0.2, 1.0, 5.0)


def pareto(duty, steps):
    base = standard(THESIS_ETA, 75.0)
    space = aj.optimize.DesignSpace(
        base,
        free={"roller_angle": "tied", "roundness": "tied"},
        bounds={
            "roller_angle": tuple(math.radians(a) for a in ALPHA_BOUNDS_DEG),
            "roundness": ETA_BOUNDS,
        },
    )
    objective = aj.optimize.Objective(
        {"vibration": 1.0, "xi": 1.0}, duty, options={"xi": {"mode": "mean"}}
    )
    problem = aj.optimize.Problem(space, objective, aj.optimize.Constraints())
    cfg = aj.optimize.OptimizeConfig(steps=steps, learning_rate=0.2)
    front = []
    for wv in PARETO_WEIGHTS:
        res = aj.optimize.optimize(problem, cfg, weights={"vibration": wv, "xi": 1.0})
        d = space.describe(res.x)
        p = res.params
        w = jax.vmap(lambda Om, p=p: aj.inverse_kinematics(p.layout, Om))(duty.vibration_omegas)
        eta = d["roundness[0,1,2]"]
        n = float(p.shape.num_rollers[0])
        modes = np.asarray(aj.modal_analysis(p).frequencies_hz)
        front.append(
            {
                "w_vibration": wv,
                "alpha_deg": math.degrees(d["roller_angle[0,1,2]"]),
                "eta": eta,
                "xi_mean": res.terms_after["xi"],
                "vibration_smooth_m": res.terms_after["vibration"],
                "true_peak_m": res.diagnostics_after["vibration_true_peak"],
                # the inverse duration of one gap at the fastest wheel of the vibration motions
                "gap_frequency_hz": n * float(jnp.max(jnp.abs(w))) / (2 * math.pi * eta),
                "mode_frequencies_hz": [float(f) for f in modes],
            }
        )
        r = front[-1]
        print(
            f"w_v {wv:5.2f}: alpha {r['alpha_deg']:8.3f} deg  eta {eta:.4f}  xi_mean "
            f"{r['xi_mean']:.4f}  true peak {1e6 * r['true_peak_m']:.4f} um  gap "
            f"{r['gap_frequency_hz']:.0f} Hz",
            flush=True,
        )
    return front


# ------------------------------------------------------------------------------ rendering
def _g(x: float, digits: int) -> str:
    """`digits` significant digits, without an exponent for large numbers."""
    if abs(x) >= 10**digits:
        return f"{x:.0f}"
    return f"{x:.{digits}g}"


def _um(x: float) -> str:
    return _g(1e6 * x, 4)


def _f(x: float, digits: int = 3) -> str:
    return _g(x, digits)


def _rows(kept):
    return {r["key"]: r for r in kept["compare"]}


def _join(items):
    items = list(items)
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


def verdicts(kept: dict) -> list[str]:
    """The verdict sentences, each computed from the kept numbers."""
    rows = kept["compare"]
    by = _rows(kept)
    thesis = by[f"standard_eta_{THESIS_ETA:g}"]
    eq46, ideal, dual = by["mecanum_eq_4_6"], by["mecanum_ideal"], by["dual_race"]
    out = []

    # 1. which wheel vibrates least, and the ranking
    ranked = sorted(rows, key=lambda r: r["worst_m"])
    best = ranked[0]
    if best is thesis:
        s = "The standard thesis wheel vibrates least of these wheels"
    else:
        s = (
            f"The least vibrating wheel is the {best['label']}: its worst peak, "
            f"{_um(best['worst_m'])} µm ({best['worst_motion']}), is "
            f"{_f(thesis['worst_m'] / best['worst_m'])}× below the standard thesis wheel's "
            f"{_um(thesis['worst_m'])} µm ({thesis['worst_motion']})"
        )
    out.append(
        s + ". Ranked by worst peak, least first: " + "; ".join(r["label"] for r in ranked) + "."
    )

    # 2. eq. 4.6 against the ideal rollers
    r = eq46["worst_m"] / ideal["worst_m"]
    word = "overstates" if r > 1 else "understates"
    fac = r if r > 1 else 1 / r
    per = {m: eq46["peaks_m"][m] / ideal["peaks_m"][m] for m in MOTIONS_OF(kept)}
    under = [m for m, v in per.items() if v < 1]
    over = [m for m, v in per.items() if v > 1]
    s = (
        f"Eq. 4.6 {word} the ideal-roller Mecanum wheel's worst peak by a factor {_f(fac)} "
        f"({_um(eq46['worst_m'])} against {_um(ideal['worst_m'])} µm); per motion the ratio "
        "eq. 4.6 / ideal rollers is " + _join(f"{_f(v)} ({m})" for m, v in per.items())
    )
    if under and over:
        s += f", so it understates {_join(under)} and overstates {_join(over)}"
    elif under:
        s += ", an understatement on every motion"
    else:
        s += ", an overstatement on every motion"
    ex = eq46["excitation_peak_m"] / ideal["excitation_peak_m"]
    close = abs(math.log(ex / r)) < math.log(1.25)
    s += (
        f". Its peak excitation is {_f(ex)}× the ideal rollers' ({_um(eq46['excitation_peak_m'])} "
        f"against {_um(ideal['excitation_peak_m'])} µm), so the excitation ratio "
        + ("predicts" if close else "does not predict")
        + " the response ratio (within 25 %)."
    )
    out.append(s)

    # 3. the thesis' κ (eq. 4.10): Mecanum over the standard thesis wheel
    k46, kid = eq46["worst_m"] / thesis["worst_m"], ideal["worst_m"] / thesis["worst_m"]
    still = "still vibrates less" if kid < 1 else "no longer vibrates less"
    out.append(
        f"The ratio κ of eq. 4.10 (Mecanum over standard thesis wheel, worst peaks) is "
        f"{_f(k46)} with eq. 4.6 and {_f(kid)} with ideal rollers: the Mecanum wheel {still} "
        "than the standard thesis wheel."
    )

    # 4. which standard roundness ratios beat the Mecanum wheel, and the dual race
    std = sorted((r for r in rows if r["key"].startswith("standard_")), key=lambda r: r["eta"])
    below = [r["eta"] for r in std if r["worst_m"] < ideal["worst_m"]]
    above = [r["eta"] for r in std if r["worst_m"] >= ideal["worst_m"]]
    if below and above and max(below) < min(above):
        s = (
            f"Standard wheels with η ≤ {max(below):g} vibrate less than the ideal-roller "
            f"Mecanum wheel and those with η ≥ {min(above):g} more"
        )
    elif not above:
        s = "Every standard wheel of the sweep vibrates less than the ideal-roller Mecanum wheel"
    elif not below:
        s = "No standard wheel of the sweep vibrates less than the ideal-roller Mecanum wheel"
    else:
        s = (
            "Standard wheels with η in {"
            + ", ".join(f"{e:g}" for e in below)
            + "} vibrate less than the ideal-roller Mecanum wheel, not monotonically in η"
        )
    beaten = [r for r in std if r["worst_m"] <= dual["worst_m"]]
    s += (
        f"; the dual-race wheel with η = {dual['eta']:g} vibrates less than every standard "
        "wheel of the sweep"
        if not beaten
        else f"; the dual-race wheel with η = {dual['eta']:g} is matched or beaten by the "
        "standard wheels with η = " + ", ".join(f"{r['eta']:g}" for r in beaten)
    )
    gap = by.get("dual_race_gappy")
    if gap is not None:
        pos = [r["key"] for r in ranked].index("dual_race_gappy")
        s += (
            f". With gaps wider than half a race pitch (η = {gap['eta']:g}) the dual-race "
            f"wheel's worst peak is {_um(gap['worst_m'])} µm, "
            f"{_f(gap['worst_m'] / dual['worst_m'])}× "
            f"the η = {dual['eta']:g} wheel's, number {pos + 1} of {len(ranked)} in the ranking"
        )
    out.append(s + ".")

    # 5. the steepest slope (Fig. 4.17's quantity; at the cusps of F19 and F21 the slope is
    # equal and opposite on either side, so the slope jump is twice it)
    key = "excitation_slope_m_per_rad"
    lows = sorted(rows, key=lambda r: r[key])
    sb = [r["eta"] for r in std if r[key] < ideal[key]]
    sa = [r["eta"] for r in std if r[key] >= ideal[key]]
    if not sb:
        where = "below every standard wheel's of the sweep"
    elif not sa:
        where = "above every standard wheel's of the sweep"
    elif max(sb) < min(sa):
        where = f"below those of the standard wheels with η ≥ {min(sa):g}"
    else:
        where = "below some standard wheels' of the sweep, not monotonically in η"
    s = (
        f"By the steepest slope of the envelope (thesis Fig. 4.17's quantity) the ideal-roller "
        f"Mecanum wheel's, {_um(ideal[key])} µm/rad, lies {where}; eq. 4.6's is "
        f"{_f(eq46[key] / ideal[key])}× the ideal rollers'; the least steep envelope is that "
        f"of the {lows[0]['label']}, {_um(lows[0][key])} µm/rad."
    )
    out.append(s)

    # 5. ξ
    groups: dict[float, list] = {}
    for r in rows:
        groups.setdefault(round(r["alpha_deg"], 9), []).append(r)
    parts, same = [], True
    for a in sorted(groups, reverse=True):
        g = groups[a]
        same &= max(x["xi_mean"] for x in g) - min(x["xi_mean"] for x in g) < 1e-9
        same &= max(x["xi_min"] for x in g) - min(x["xi_min"] for x in g) < 1e-9
        parts.append(
            f"the α = {a:g}° wheels (" + ", ".join(_short(x) for x in g) + ") have minimum ξ "
            f"{g[0]['xi_min']:.4f} and mean ξ {g[0]['xi_mean']:.4f}"
        )
    best_xi = max(rows, key=lambda r: r["xi_mean"])
    s = "ξ " + ("depends on the roller angle only: " if same else "differs within an angle: ")
    s += "; ".join(parts)
    s += f". The α = {best_xi['alpha_deg']:g}° wheels transmit best, the least vibrating wheel " + (
        "among them."
        if abs(best["alpha_deg"] - best_xi["alpha_deg"]) < 1e-9
        else f"not among them (α = {best['alpha_deg']:g}°)."
    )
    out.append(s)
    return out


def MOTIONS_OF(kept):  # noqa: N802 (the kept run's motion names, in order)
    return [m["name"] for m in kept["config"]["motions"]]


def _short(r):
    name = {
        "standard": "standard" if r["race_type"] == "single" else "dual race",
        "mecanum": "Mecanum " + ("eq. 4.6" if r["form"] == "mecanum" else "ideal"),
    }[r["kind"]]
    return name + (f" η = {r['eta']:g}" if r["kind"] == "standard" else "")


def _range(lo: float, hi: float, fmt: str) -> str:
    a, b = format(lo, fmt), format(hi, fmt)
    return a if a == b else f"{a}–{b}"


def dominated(front: list[dict]) -> list[dict]:
    """The end designs that another weight's end design beats on both objectives (a mean ξ
    at least as high and a smooth peak at least as low, one of them strictly)."""

    def beats(a, b):
        ge = a["xi_mean"] >= b["xi_mean"] and a["vibration_smooth_m"] <= b["vibration_smooth_m"]
        gt = a["xi_mean"] > b["xi_mean"] or a["vibration_smooth_m"] < b["vibration_smooth_m"]
        return ge and gt

    return [b for b in front if any(beats(a, b) for a in front if a is not b)]


def pareto_verdict(kept: dict) -> str:
    front = kept["pareto"]
    c = kept["config"]
    al = [r["alpha_deg"] for r in front]
    et = [r["eta"] for r in front]
    xi = [r["xi_mean"] for r in front]
    lo = c["pareto_eta_bounds"][0]
    s = (
        f"Every weight ends at α = {_range(min(al), max(al), '.1f')}° and "
        f"η = {_range(min(et), max(et), '.3f')}, mean ξ {_range(min(xi), max(xi), '.4f')}"
    )
    dom = dominated(front)
    if dom:
        s += (
            ". The end design"
            + ("s" if len(dom) > 1 else "")
            + " of w_v = "
            + _join(f"{r['w_vibration']:g}" for r in dom)
            + (" are" if len(dom) > 1 else " is")
            + " beaten on both objectives by another weight's, so the spread is no "
            "trade-off front"
        )
    else:
        s += ". No end design beats another on both objectives: they trace a trade-off front"
    s += (
        f"; η stops above its lower bound {lo:g}"
        if min(et) > lo * 1.01
        else f"; η reaches its lower bound {lo:g}"
    )
    near = []
    for r in front:
        modes = np.asarray(r["mode_frequencies_hz"])
        near.append(float(modes[np.argmin(np.abs(modes - r["gap_frequency_hz"]))]))
    f = [r["gap_frequency_hz"] for r in front]
    ratio = [g / n for g, n in zip(f, near)]
    peak = max(r["true_peak_m"] for r in front)
    s += (
        f". There the inverse duration of one gap at the fastest wheel, N|ω|/(2πη), is "
        f"{_range(min(f), max(f), '.0f')} Hz, {_range(min(ratio), max(ratio), '.2f')}× the "
        f"model's nearest mode ({_range(min(near), max(near), '.0f')} Hz); the short runs' "
        f"true peak is at most {_um(peak)} µm."
    )
    return s


def render(kept: dict) -> str:
    """The Markdown block optimize/README.md quotes, read from the kept run."""
    m, c = kept["meta"], kept["config"]
    names = MOTIONS_OF(kept)
    lines = [
        f"Kept run (`{m['command']}`, {m['cpus']} CPUs, {m['date']}, wall {m['wall_s']:.0f} s). "
        f"Thesis Atlas layout at {c['elevation_deg']:g}° (R = {c['sphere_radius_m']:g} m, "
        f"r_b = {100 * c['wheel_radius_m']:g} cm), coupled vibration model, contact damping "
        f"{c['contact_damping_n_s_per_m']:g} N s/m; every row on this layout. Worst "
        f"steady-state peak abs(ΔR) over all roller phases (`aj.worst_phase_vibration`) at "
        f"|Ω| = {c['speed_rad_s']:g} rad/s about each axis (diagonal: (1, 1, 1)/√3), wheel "
        f"speeds from `aj.inverse_kinematics`; ξ over the {c['xi_directions']} cube directions "
        "(`aj.optimize.xi_term`, true minimum and mean); peak excitation and steepest slope of "
        "one wheel's envelope (`peak_excitation`, thesis Figs. 4.16-4.17).",
        "",
        "| wheel | α | rollers | η | min ξ | mean ξ | peak excitation [µm] "
        "| steepest slope [µm/rad] | " + " | ".join(f"{n} [µm]" for n in names) + " | worst [µm] |",
        "|---|---|---|---|---|---|---|---|" + "---|" * len(names) + "---|",
    ]
    for r in kept["compare"]:
        lines.append(
            f"| {r['label']} | {r['alpha_deg']:g}° | {r['rollers']:g} | {r['eta']:g} | "
            f"{r['xi_min']:.4f} | {r['xi_mean']:.4f} | {_um(r['excitation_peak_m'])} | "
            f"{_um(r['excitation_slope_m_per_rad'])} | "
            + " | ".join(_um(r["peaks_m"][n]) for n in names)
            + f" | **{_um(r['worst_m'])}** |"
        )
    d = _rows(kept)["dual_race"]
    lines += [
        "",
        f"The dual-race wheels have {d['rollers'] / 2:g} barrel rollers a race of radius "
        f"{1e3 * d['roller_radius_m']:.3g} mm, races {1e3 * d['race_offset_m']:.3g} mm apart, "
        "η being each race's gap share: the demonstrator's race geometry scaled to "
        "r_b; the Mecanum wheels have r_r = "
        f"{1e3 * _rows(kept)['mecanum_ideal']['roller_radius_m']:g} mm.",
        "",
    ]
    lines += [f"- {s}" for s in verdicts(kept)]
    if kept.get("pareto"):
        lines += [
            "",
            f"Part 2 ({c['pareto_steps']} steps from α = {c['pareto_start_alpha_deg']:g}°, "
            f"η = {c['pareto_start_eta']:g}; vibration = the short runs' smooth peak, "
            '`metric = "runs"`, not the worst-phase peak above):',
            "",
            "| w_v | α | η | mean ξ | smooth peak [µm] | true peak [µm] |",
            "|---|---|---|---|---|---|",
        ]
        for r in kept["pareto"]:
            lines.append(
                f"| {r['w_vibration']:g} | {r['alpha_deg']:.2f}° | {r['eta']:.4f} | "
                f"{r['xi_mean']:.4f} | {_um(r['vibration_smooth_m'])} | {_um(r['true_peak_m'])} |"
            )
        lines += ["", pareto_verdict(kept)]
    return "\n".join(lines)


def quoted(text: str, kept: dict) -> str:
    """`text` (optimize/README.md) with the block between the markers set to `render(kept)`."""
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    return text[:a] + "\n" + render(kept) + "\n" + text[b:]


# ------------------------------------------------------------------------------ main
def config(steps):
    std = aj.thesis_atlas_params(ELEVATION_DEG)
    return {
        "elevation_deg": ELEVATION_DEG,
        "sphere_radius_m": float(std.layout.sphere_radius),
        "wheel_radius_m": float(std.layout.wheel_radii[0]),
        "contact_damping_n_s_per_m": CONTACT_DAMPING,
        "speed_rad_s": SPEED,
        "motions": [{"name": k, "omega": [SPEED * x for x in v]} for k, v in MOTIONS.items()],
        "xi_directions": 26,
        "pareto_steps": steps,
        "pareto_start_alpha_deg": 75.0,
        "pareto_start_eta": THESIS_ETA,
        "pareto_alpha_bounds_deg": list(ALPHA_BOUNDS_DEG),
        "pareto_eta_bounds": list(ETA_BOUNDS),
    }


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=150, help="part 2's optimiser steps")
    ap.add_argument("--out", default="optimize_out/wheel_type")
    ap.add_argument("--no-pareto", action="store_true", help="part 1 only")
    ap.add_argument("--keep", action="store_true", help="keep the run and quote it")
    ap.add_argument(
        "--requote",
        action="store_true",
        help="only rewrite the quote in optimize/README.md from the kept run (no run)",
    )
    args = ap.parse_args(argv)
    if args.requote:
        kept = json.loads(KEPT.read_text())
        DOC.write_text(quoted(DOC.read_text(), kept))
        print(render(kept))
        return 0
    if args.keep and args.no_pareto:
        ap.error("--keep needs both parts")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    duty = aj.optimize.DutyCycle.default(3, num_phases=8, t1=0.25)
    result = {"config": config(args.steps), "compare": compare(duty)}
    if not args.no_pareto:
        result["pareto"] = pareto(duty, args.steps)
    result["meta"] = {
        "command": " ".join(["python optimize/wheel_type_study.py", *argv]),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "wall_s": time.perf_counter() - t0,
    }
    (out / "result.json").write_text(json.dumps(result, indent=1) + "\n")
    text = render(result)
    (out / "report.md").write_text("# Wheel-type study\n\n" + text + "\n")
    print("\n" + text)
    if args.keep:
        KEPT.write_text(json.dumps(result, indent=1) + "\n")
        DOC.write_text(quoted(DOC.read_text(), result))
        print(f"\nkept {KEPT.relative_to(ROOT)}; quoted in {DOC.relative_to(ROOT)}")
    print(f"\nwall time {result['meta']['wall_s']:.1f} s; outputs in {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
