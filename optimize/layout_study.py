"""Which layout to build: every wheel free, the wheel count and the wheel type as outer choices.

For each wheel type (standard; Mecanum with the ideal rollers' envelope, docs/model.md F21)
and each wheel count n (3 to 6 by default), the study runs the flagship's objective,
constraints, optimiser and held-out check (`atlasjax optimize`, optimize/README.md) in two
stages:

1. **tied**, the flagship's own variables: the elevation, tilt, contact stiffness and damping
   shared by the n wheels, their azimuths equally spaced, four starts;
2. **per wheel**, from the stage-1 optimum: the azimuth, elevation and tilt of every wheel and
   every wheel's contact stiffness and damping (5n variables, nothing tied), up to 600
   L-BFGS steps. Untied from a ring, two starts found optima worse than the tied one (a
   three-wheel trial: 0.68 mm against the flagship's 0.59 mm; development runs), because the
   5n-variable loss has many basins; started from the tied optimum the untied run can only
   improve on it.

The wheel itself (its rollers and η) is the catalogue's, not a variable (optimize/README.md
says why). Each ring is the flagship's start generalised to n wheels: equally spaced at 40°
elevation, tilt 0, on the chapter 4 sphere (R = 1.22 m) with its wheels (r = 7.58 cm, 14
rollers, η = 0.4485; Mecanum: 16 rollers).

The objective is normalised by each candidate's own start, so the candidates' losses are not
comparable. They are compared on physical figures computed the same way for every optimum:

- the worst steady-state vibration peak over every roller phase (`aj.worst_phase_vibration`,
  docs/model.md F22) of each duty motion (yaw, roll, pitch at 1 rad/s), and its worst over
  the motions: the **ranking figure**;
- the worst-case transmission effectiveness ξ_min, the isotropy κ_F and the smallest
  kinetic-slip margin (the objective's true extremes);
- the held-out checks of both stages (`simulate`, settled, from random roller phases and each
  design's own worst phases).

A candidate whose optimum is worse than its ring start on a duty motion (in either stage's
held-out check, or over every roller phase), or that leaves a constraint violated, is ranked
after those that are not. report.md states the winner, by
how much and the figures behind it in sentences computed from the run; summary.json holds
every number; each candidate's own run (result.json, report.md, design.toml) is in its
folder, so `atlasjax validate --design <out>/<candidate>/design.toml` checks it in MuJoCo.

    python optimize/layout_study.py [--out DIR] [--counts 3,4,5,6] [--types standard,mecanum]
                                    [--starts K] [--steps N (600)]
    python optimize/layout_study.py --keep    # the default study: keep and quote it

With `--keep` (the default study only) summary.json is kept as optimize/layout_study.json
and optimize/README.md quotes its verdict and table between `<!-- layout_study:begin -->` and
`<!-- layout_study:end -->` (`render`); tests/test_layout_study.py checks that the quote
equals its rendering and that the ranking and the sentences follow from the kept numbers.
"""

from __future__ import annotations

import argparse
import copy
import functools
import json
import sys
import time
from pathlib import Path

import numpy as np

TYPES = {  # wheel_shape tables and roller angle of each wheel type
    "standard": (
        {"kind": "standard", "profile": "geometric", "num_rollers": 14, "roundness": 0.4485},
        90.0,
    ),
    "mecanum": (
        {"kind": "mecanum", "profile": "geometric", "num_rollers": 16, "roller_radius_m": 9.0e-3},
        45.0,
    ),
}
SPHERE_RADIUS_M, WHEEL_RADIUS_M, ELEVATION_DEG = 1.22, 0.0758, 40.0
PER_WHEEL = ("azimuth", "elevation", "tilt", "contact_stiffness", "contact_damping")


def ring_config(wheel_type: str, n: int, *, starts: int = 4) -> dict:
    """Stage 1: the flagship study (`aj.optimize.FLAGSHIP`, its tied variables, optimiser
    and four starts) on an n-wheel ring of `wheel_type` at 40° elevation."""
    import atlasjax as aj

    if wheel_type not in TYPES:
        raise ValueError(f"unknown wheel type {wheel_type!r}; choose from {sorted(TYPES)}.")
    if n < 3:
        raise ValueError(f"a layout needs at least 3 wheels, got {n}.")
    shape, alpha = TYPES[wheel_type]
    cfg = copy.deepcopy(aj.optimize.FLAGSHIP)  # preset "atlas": its sphere and [platform]
    title = f"layout study: {n} {wheel_type} wheels, tied"
    cfg["title"] = title
    cfg["layout"] = {"sphere_radius_m": SPHERE_RADIUS_M}
    cfg["wheel"] = [
        {
            "azimuth_deg": 360.0 * i / n,
            "latitude_deg": -ELEVATION_DEG,
            "tilt_deg": 0.0,
            "radius_m": WHEEL_RADIUS_M,
            "roller_angle_deg": alpha,
        }
        for i in range(n)
    ]
    cfg["wheel_shape"] = dict(shape)
    cfg["drive"] = {"mode": "speed", "constant": [0.0] * n}
    cfg["run"] = {"t_end_s": 1.0}
    opt = cfg["optimize"]
    opt["study"] = title
    opt["optimizer"] = {**opt["optimizer"], "num_starts": int(starts)}
    return cfg


def per_wheel_config(tied_design: dict, wheel_type: str, n: int, *, steps: int) -> dict:
    """Stage 2: every variable per wheel (`PER_WHEEL`, nothing tied), from the stage-1
    optimum `tied_design` (its design.toml, parsed) as the only start, so that the untied
    optimum can only improve on the tied one. Values that the tied run left on a bound (the
    parameterisation approaches it to round-off) are moved 10⁻⁶ inside it: a start must lie
    strictly inside its bounds."""
    import atlasjax as aj

    cfg = copy.deepcopy(tied_design)
    title = f"layout study: {n} {wheel_type} wheels, every variable per wheel"
    cfg["title"] = title
    opt = copy.deepcopy(aj.optimize.FLAGSHIP["optimize"])
    opt["study"] = title
    opt["variables"] = {k: "all" for k in PER_WHEEL}
    opt["ties"] = {}
    opt["optimizer"] = {**opt["optimizer"], "num_starts": 1, "steps": int(steps)}
    plat = cfg["platform"]
    for key in ("contact_stiffness_n_per_m", "contact_damping_n_s_per_m"):
        lo, hi = opt["bounds"][key]
        plat[key] = [min(max(v, lo * (1 + 1e-6)), hi * (1 - 1e-6)) for v in plat[key]]
    cfg["optimize"] = opt
    return cfg


def _peaks(params, omegas):
    import jax

    import atlasjax as aj

    def one(om):
        return aj.worst_phase_vibration(params, aj.inverse_kinematics(params.layout, om)).peak_m

    return jax.vmap(one)(omegas)


@functools.cache
def _peaks_jit():
    """One jitted `_peaks`: every design of a known shape reuses its compile."""
    import jax

    return jax.jit(_peaks)


def physical_figures(params, duty_omegas) -> dict:
    """The comparison figures of one design: the worst-phase peak of each duty motion [m]
    (`aj.worst_phase_vibration` at the defaults, one compiled call for all motions)."""
    import jax.numpy as jnp

    peaks = np.asarray(_peaks_jit()(params, jnp.asarray(duty_omegas, dtype=float)))
    return {"worst_phase_peak_m": peaks.tolist(), "worst_motion_peak_m": float(peaks.max())}


def run_candidate(wheel_type: str, n: int, out: Path, *, starts: int, steps: int) -> dict:
    """Both stages of one candidate (stage 1 in `out`/tied, stage 2 in `out`) and its
    comparison figures at the ring start, the tied optimum and the per-wheel optimum."""
    import tomllib

    import atlasjax as aj

    t0 = time.perf_counter()
    ring = ring_config(wheel_type, n, starts=starts)
    tied, _ = aj.optimize.run_study(ring, out / "tied", plots=False, progress=False)
    tied_design = tomllib.loads((out / "tied" / "design.toml").read_text())
    cfg = per_wheel_config(tied_design, wheel_type, n, steps=steps)
    result, _ = aj.optimize.run_study(cfg, out, plots=False, progress=False)
    wall = time.perf_counter() - t0
    omegas = cfg["optimize"]["duty_cycle"]["vibration_omegas_rad_s"]

    def figures(config):
        return physical_figures(aj.config.resolve(json.loads(json.dumps(config))).params, omegas)

    start = figures(ring)
    tied_fig = figures(tied_design)
    best = figures(tomllib.loads((out / "design.toml").read_text()))
    d = result["diagnostics"]
    worse = []
    for stage in (tied, result):  # ring → tied, tied → per wheel: both held-out checks
        ho = stage.get("held_out") or {}
        worse += [m for m in ho.get("motions", []) if m["duty"] and m["after_m"] > m["before_m"]]
    # and over every roller phase, the per-wheel optimum against the ring start
    worse_steady = [
        om
        for om, a, b in zip(omegas, best["worst_phase_peak_m"], start["worst_phase_peak_m"])
        if a > b
    ]
    feasible = all(v["after"] <= 1e-9 for r in (tied, result) for v in r["violations"].values())
    return {
        "label": f"{n} {wheel_type}",
        "wheel_type": wheel_type,
        "num_wheels": n,
        "out": str(out),
        "wall_s": wall,
        "stopping": result["stopping"],
        "tied_stopping": tied["stopping"],
        "multistart": tied["multistart"],
        "start": start,
        "tied": tied_fig,
        "optimum": best,
        "xi_min": d["xi_min"]["after"],
        "slip_margin_min_n": d["slip_margin_min"]["after"],
        "isotropy": result["terms"]["isotropy"]["after"],
        "held_out_sentence": (result.get("held_out") or {}).get("sentence"),
        "tied_held_out_sentence": (tied.get("held_out") or {}).get("sentence"),
        "held_out_worse": [m["omega_rad_s"] for m in worse] + worse_steady,
        "feasible": feasible,
        "active_bounds": result.get("active_bounds", []),
        "active_bounds_sentence": result.get("active_bounds_sentence"),
        "variables": result["variables"],
    }


def rank(candidates: list[dict]) -> list[dict]:
    """Sound candidates (feasible, no held-out duty motion worse than the start) first, then
    by the worst duty motion's worst-phase peak."""
    return sorted(
        candidates,
        key=lambda c: (
            not (c["feasible"] and not c["held_out_worse"]),
            c["optimum"]["worst_motion_peak_m"],
        ),
    )


MOTION_NAMES = {"about_z": "yaw", "about_x": "roll", "about_y": "pitch"}


def mujoco_check(cands: list[dict]) -> dict | None:
    """`aj.validate.validate_design` (MuJoCo against atlasjax, like for like: preload, settle,
    compliant contacts, the rolling added mass in atlasjax's prediction) of the best-ranked
    standard candidate against its ring start; None without MuJoCo or a standard candidate
    (the check covers single-race standard wheels)."""
    import tomllib

    import atlasjax as aj

    try:
        import mujoco  # noqa: F401
    except ImportError:
        return None
    best = next((c for c in cands if c["wheel_type"] == "standard"), None)
    if best is None:
        return None
    out = Path(best["out"])

    def params(path):
        return aj.config.resolve(tomllib.loads(path.read_text())).params

    s = aj.validate.validate_design(
        params(out / "design.toml"), params(out / "tied" / "config_used.toml")
    )
    motions = {}
    for name, runs in s["motions"].items():
        v, imp = runs["verdict"], runs["improvement"]
        motions[MOTION_NAMES.get(name, name)] = {
            "ratio_mujoco": v["ratio_mujoco"],
            "ratio_atlasjax": v["ratio_atlasjax"],
            "ratio_as_given": imp.get("atlasjax_as_given", {}).get("peak"),
            "relative_difference": v["relative_difference"],
            "confirmed": v["confirmed"],
        }
    return {
        "candidate": best["label"],
        "preload_n": s["preload_n"],
        "settle_s": s["settle_s"],
        "t_end_s": s["t_end_s"],
        "tolerance": s["tolerance"],
        "all_confirmed": s["all_confirmed"],
        "wall_s": s["wall_s"],
        "motions": motions,
    }


def check_sentences(check: dict | None) -> list[str]:
    """The MuJoCo check in computed sentences."""
    if check is None:
        return ["No MuJoCo check (MuJoCo is not installed, or no standard candidate)."]
    tol = 100 * check["tolerance"]
    parts = [
        f"{name} {m['ratio_mujoco']:.3f}× against {m['ratio_atlasjax']:.3f}× "
        f"({100 * m['relative_difference']:+.1f} %, "
        f"{'confirmed' if m['confirmed'] else 'not confirmed'})"
        for name, m in check["motions"].items()
    ]
    given = [m["ratio_as_given"] for m in check["motions"].values() if m["ratio_as_given"]]
    worse_mj = [name for name, m in check["motions"].items() if m["ratio_mujoco"] < 1]
    text = [
        f"MuJoCo check of the best standard layout ({check['candidate']} wheels against its "
        f"ring start; `atlasjax validate --design`: preload {check['preload_n']:.4g} N, "
        f"metrics over [{check['settle_s']:.3g}, {check['t_end_s']:.3g}] s from every wheel "
        "on a roller middle): the improvement start/design of the peak |ΔR|, MuJoCo against "
        "atlasjax with the rolling added mass, is "
        + "; ".join(parts)
        + ". "
        + (
            f"Every motion is confirmed within {tol:g} %."
            if check["all_confirmed"]
            else f"Not every motion is confirmed within {tol:g} %."
        )
    ]
    if worse_mj:
        text.append(
            f"At these roller phases MuJoCo finds the design worse than its start on "
            f"{', '.join(worse_mj)}: the ranking figure is the worst over every phase, and "
            "one phase set can favour either design."
        )
    if given:
        text.append(
            "The study's own model (no rolling added mass) predicts "
            + ", ".join(f"{g:.3f}×" for g in given)
            + " at these phases."
        )
    return text


def _mm(x) -> str:
    return f"{1e3 * x:.4f}"


def _pct(a, b) -> str:
    return f"{100 * (a - b) / b:+.1f} %"


def sentences(ranked: list[dict], motions: list[str]) -> list[str]:
    """The verdict, computed from the candidates' figures."""
    win = ranked[0]
    sound = [c for c in ranked if c["feasible"] and not c["held_out_worse"]]
    out = []
    wp = win["optimum"]["worst_motion_peak_m"]
    if not sound:
        out.append(
            "No candidate is sound: every optimum is infeasible or worse than its start on a "
            "held-out duty motion, so the table ranks them by peak alone."
        )
    setter = motions[int(np.argmax(win["optimum"]["worst_phase_peak_m"]))]
    out.append(
        f"The layout with {win['label']} wheels wins: its worst duty-motion vibration peak "
        f"over every roller phase is {_mm(wp)} mm ({setter} sets it), against "
        f"{_mm(win['start']['worst_motion_peak_m'])} mm at its own start "
        f"({_pct(wp, win['start']['worst_motion_peak_m'])})."
    )
    tp_win = win["tied"]["worst_motion_peak_m"]
    gains = [
        100
        * (c["tied"]["worst_motion_peak_m"] - c["optimum"]["worst_motion_peak_m"])
        / c["tied"]["worst_motion_peak_m"]
        for c in ranked
    ]
    out.append(
        f"Untying its wheels bought {gains[0]:.1f} % on the winner (its tied optimum peaks at "
        f"{_mm(tp_win)} mm); over all candidates, {min(gains):.1f} % to {max(gains):.1f} %."
    )
    if len(ranked) > 1:
        second = ranked[1]
        sp = second["optimum"]["worst_motion_peak_m"]
        out.append(
            f"The runner-up, {second['label']} wheels, peaks at {_mm(sp)} mm: the winner is "
            f"{100 * (sp - wp) / sp:.1f} % lower."
        )
    three = [c for c in ranked if c["num_wheels"] == 3 and c["wheel_type"] == win["wheel_type"]]
    if three and three[0] is not win:
        tp = three[0]["optimum"]["worst_motion_peak_m"]
        out.append(
            f"Against the best three-wheel {win['wheel_type']} layout ({_mm(tp)} mm) the "
            f"winner is {100 * (tp - wp) / tp:.1f} % lower."
        )
    binding = [b for b in win["active_bounds"] if b["binding"]]
    kinds = sorted({b["kind"] for b in binding})
    if binding:
        top = max(binding, key=lambda b: b["relax_gain"])
        out.append(
            f"Why: at the winner {len(binding)} variable(s) sit on binding bounds "
            f"({', '.join(kinds)}); the loss would fall most, by {top['relax_gain']:.3g} to "
            f"first order, if {top['name']}'s {top['side']} bound were relaxed by "
            f"{top['relax_step']}."
        )
    else:
        out.append("Why: the winner's optimum sits on no binding bound (an interior optimum).")
    out.append(
        f"Its kinematics: ξ_min = {win['xi_min']:.4f}, isotropy κ_F = {win['isotropy']:.4f}, "
        f"smallest slip margin {win['slip_margin_min_n']:.2f} N."
    )
    if win["wheel_type"] == "mecanum":
        std = next((c for c in ranked if c["wheel_type"] == "standard"), None)
        out.append(
            "The Mecanum rows rest on the ideal rollers' envelope (docs/model.md F21), which no "
            "independent engine has checked: the MuJoCo export writes cylinder rollers, so "
            "the MuJoCo check below is of the best standard layout"
            + (
                f" ({std['label']} wheels, {_mm(std['optimum']['worst_motion_peak_m'])} mm, "
                f"ξ_min = {std['xi_min']:.4f})."
                if std
                else "."
            )
        )
    stopped = [c for c in ranked if not c["stopping"]["reason"].startswith("converged")]
    out.append(
        "Every candidate's run converged by the stopping rule."
        if not stopped
        else f"{len(stopped)} candidate run(s) ended at the step cap: "
        + ", ".join(c["label"] for c in stopped)
        + "."
    )
    return out


ROOT = Path(__file__).resolve().parents[1]
KEPT = ROOT / "optimize" / "layout_study.json"
QUOTED_IN = (ROOT / "optimize" / "README.md",)
BEGIN, END = "<!-- layout_study:begin -->", "<!-- layout_study:end -->"
#: stage 1: the flagship's four starts; stage 2: up to 600 steps, twice the flagship's cap
#: (5n untied variables need more L-BFGS steps: a three-wheel trial stopped at 300 with the
#: projected gradient at 0.12)
DEFAULTS = {"counts": "3,4,5,6", "types": "standard,mecanum", "starts": 4, "steps": 600}


def table(summary: dict) -> list[str]:
    """The verdict and the comparison table (report.md's head; the quoted block)."""
    ranked, motions = summary["candidates"], summary["motions"]
    lines = [
        *sentences(ranked, motions),
        "",
        *(check_sentences(summary["mujoco_check"]) if "mujoco_check" in summary else []),
        "",
        "| rank | candidate | worst-phase peak, "
        + ", ".join(motions)
        + " [mm] | worst [mm] | tied optimum's worst [mm] | ring start's worst [mm] | ξ_min | "
        "κ_F | slip margin [N] | sound | stopped | steps | wall [s] |",
        "|---" * 13 + "|",
    ]
    for i, c in enumerate(ranked):
        sound = "yes" if c["feasible"] and not c["held_out_worse"] else "no"
        lines.append(
            f"| {i + 1} | {c['label']} | "
            + ", ".join(_mm(p) for p in c["optimum"]["worst_phase_peak_m"])
            + f" | {_mm(c['optimum']['worst_motion_peak_m'])} | "
            f"{_mm(c['tied']['worst_motion_peak_m'])} | "
            f"{_mm(c['start']['worst_motion_peak_m'])} | {c['xi_min']:.4f} | "
            f"{c['isotropy']:.4f} | {c['slip_margin_min_n']:.2f} | {sound} | "
            f"{c['stopping']['reason']} | {c['stopping']['step']} | {c['wall_s']:.0f} |"
        )
    return lines


def missing(summary: dict) -> list[str]:
    """The candidates of the default grid (`DEFAULTS`) that the summary does not hold."""
    have = {c["label"] for c in summary["candidates"]}
    grid = [
        f"{n} {t}"
        for t in DEFAULTS["types"].split(",")
        for n in (int(x) for x in DEFAULTS["counts"].split(","))
    ]
    return [g for g in grid if g not in have]


def render(summary: dict) -> str:
    """The Markdown that optimize/README.md quotes, read from the kept run."""
    m = summary["meta"]
    head = (
        f"Kept run (`python optimize/layout_study.py --keep`, {m['cpus']} CPUs, {m['date']}, "
        f"{m['wall_s']:.0f} s in all):"
    )
    gone = missing(summary)
    if gone:
        head += (
            f" {len(gone)} candidate(s) of the default grid not run ("
            + ", ".join(gone)
            + "): the run was stopped before them, for time."
        )
    return "\n".join([head, "", *table(summary)])


def report(summary: dict) -> str:
    ranked = summary["candidates"]
    lines = [
        "# Layout study: every wheel free, wheel count and wheel type compared",
        "",
        f"{summary['meta']['date']}, {summary['meta']['cpus']} CPUs, "
        f"{summary['meta']['wall_s']:.0f} s in all.",
        "",
        *table(summary),
        "",
        "## Each candidate",
        "",
    ]
    for c in ranked:
        lines += [
            f"### {c['label']} wheels",
            "",
            f"- {c['multistart']}",
            f"- tied stage, held-out check: {c['tied_held_out_sentence']}",
            f"- per-wheel stage, held-out check: {c['held_out_sentence']}",
            f"- bounds: {c['active_bounds_sentence']}",
            f"- run: `{c['out']}` (result.json, report.md, design.toml)",
            "",
        ]
    return "\n".join(lines)


def _write(out: Path, summary: dict) -> None:
    """summary.json and report.md of the study in `out`."""
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    (out / "report.md").write_text(report(summary))


def main(argv=None) -> int:
    import os
    import platform

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="optimize_out/layout_study")
    ap.add_argument("--counts", default=DEFAULTS["counts"], help="wheel counts, comma-separated")
    ap.add_argument("--types", default=DEFAULTS["types"], help="wheel types, comma-separated")
    ap.add_argument("--starts", type=int, default=DEFAULTS["starts"], help="tied-stage starts")
    ap.add_argument("--steps", type=int, default=DEFAULTS["steps"], help="per-wheel step cap")
    ap.add_argument("--keep", action="store_true", help="keep the run and quote it")
    ap.add_argument(
        "--check-only",
        action="store_true",
        help="only (re)run the MuJoCo check of the summary.json in --out",
    )
    args = ap.parse_args(argv)
    if args.keep and any(getattr(args, k) != v for k, v in DEFAULTS.items()):
        ap.error("--keep keeps the default study: no --counts, --types, --starts or --steps")
    try:
        counts = [int(c) for c in args.counts.split(",")]
    except ValueError:
        ap.error(f"--counts must be integers separated by commas, got {args.counts!r}")
    types = [t.strip() for t in args.types.split(",")]
    for t in types:
        if t not in TYPES:
            ap.error(f"unknown wheel type {t!r}; choose from {', '.join(sorted(TYPES))}")
    if any(n < 3 for n in counts):
        ap.error(f"every wheel count must be at least 3, got {args.counts}")
    out = Path(args.out)
    if args.check_only:
        summary = json.loads((out / "summary.json").read_text())
        summary["mujoco_check"] = mujoco_check(summary["candidates"])
        _write(out, summary)
        print("\n".join(check_sentences(summary["mujoco_check"])))
        if args.keep:
            KEPT.write_text(json.dumps(summary, indent=1) + "\n")
            quote(summary)
            print(f"kept {KEPT.relative_to(ROOT)}; quoted in optimize/README.md")
        return 0
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    cands = []
    motions = ["yaw", "roll", "pitch"]

    def write() -> dict:  # after every candidate, so an interrupted study keeps its part
        summary = {
            "meta": {
                "cpus": os.cpu_count(),
                "python": platform.python_version(),
                "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                "wall_s": time.perf_counter() - t0,
                "argv": sys.argv[1:] if argv is None else list(argv),
            },
            "motions": motions,
            "candidates": rank(cands),
        }
        _write(out, summary)
        return summary

    for t in types:
        for n in counts:
            print(f"layout study: {n} {t} wheels ...", flush=True)
            c = run_candidate(t, n, out / f"{t}_{n}", starts=args.starts, steps=args.steps)
            print(
                f"  worst-phase peak {_mm(c['optimum']['worst_motion_peak_m'])} mm "
                f"(tied {_mm(c['tied']['worst_motion_peak_m'])}, ring start "
                f"{_mm(c['start']['worst_motion_peak_m'])}), "
                f"{c['stopping']['reason']} after {c['stopping']['step']} steps, "
                f"{c['wall_s']:.0f} s",
                flush=True,
            )
            cands.append(c)
            summary = write()
    summary["mujoco_check"] = mujoco_check(summary["candidates"])
    _write(out, summary)
    print(report(summary))
    if args.keep:
        KEPT.write_text(json.dumps(summary, indent=1) + "\n")
        quote(summary)
        print(f"kept {KEPT.relative_to(ROOT)}; quoted in optimize/README.md")
    return 0


def quote(summary: dict) -> None:
    for path in QUOTED_IN:
        text = path.read_text()
        a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
        path.write_text(text[:a] + "\n" + render(summary) + "\n" + text[b:])


if __name__ == "__main__":
    sys.exit(main())
