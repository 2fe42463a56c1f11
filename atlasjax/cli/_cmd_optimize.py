"""`atlasjax optimize`: differentiable layout optimisation.

Without arguments it runs the **flagship study**: the three-wheel Atlas demonstrator
layout with standard wheels (`thesis_atlas_params`, coupled vibration model, C = 8500 N s/m,
elevation 40°, gravity on) is optimised over its shared contact elevation, shared actuation
tilt and shared contact stiffness and damping, for the documented duty cycle of
optimize/README.md, under the collision, rest-on-wheels and σ_min constraints. The same
study is `examples/optimize_flagship.toml`.

Config tables (TOML; every key optional, unknown keys are an error):

- `[platform]`: `preset` ("thesis_atlas" | "thesis_orthogonal" | "layout", the last taking
  `[layout]`/`[[wheel]]` tables as in docs/config.md), `elevation_deg`, `wheel`
  ("standard" | "mecanum"), `eta`, `num_rollers`, `vibration_model`, and physical values
  with units in the name (`contact_stiffness_n_per_m`, `contact_damping_n_s_per_m`,
  `mount_stiffness_n_per_m`, `mount_damping_n_s_per_m`, `sphere_mass_kg`,
  `wheel_mass_kg`, `friction`, `gravity_m_per_s2`, `preload_n`).
- `[variables]`: kind = "tied" | "all" | [wheel indices] | false (kinds of
  `atlasjax._optimize.design.KINDS`); replaces the flagship's table.
- `[ties]`: kind = "all" | [[wheels], ...]; replaces the flagship's table.
- `[bounds]`: `<kind>_<unit>` = [lo, hi] with unit deg, m, n_per_m, n_s_per_m or none
  (`roundness`); merged over the flagship's.
- `[duty_cycle]`, `[constraints]`, `[optimizer]`: merged key by key (see `FLAGSHIP`).
- `[objective]`: term = weight (replaces the flagship's), `normalise`, and
  `[objective.options]` term = {option = value}.

Writes to `--out` (default `optimize_out`): `result.json`, `history.csv`,
`convergence.png`, `layout.png`, `vibration.png`, `report.md`, the checkpoint, and
`config_used.json`. Exit codes: 0 ok; 2 bad input (message names the key); 3 non-finite
objective (message names term and variables; the last good checkpoint is kept).
"""

from __future__ import annotations

import copy
import json
import math
import sys
import time
from pathlib import Path

from ._layout_io import ConfigError, check_keys, layout_from_dict, load_toml
from ._output import dump_json, ensure_dir

EXIT_NONFINITE = 3

#: The flagship study (optimize/README.md documents every choice).
FLAGSHIP = {
    "study": "flagship: Atlas demonstrator layout, standard wheels",
    "platform": {
        "preset": "thesis_atlas",
        "elevation_deg": 40.0,
        "wheel": "standard",
        "eta": 0.4485,
        "vibration_model": "coupled",
        "contact_damping_n_s_per_m": 8500.0,
        "gravity_m_per_s2": [0.0, 0.0, -9.81],
    },
    "variables": {
        "elevation": "tied",
        "tilt": "tied",
        "contact_stiffness": "tied",
        "contact_damping": "tied",
    },
    "ties": {},
    "bounds": {
        "elevation_deg": [10.0, 80.0],
        "contact_stiffness_n_per_m": [1.0e5, 1.0e6],
        "contact_damping_n_s_per_m": [2000.0, 20000.0],
    },
    "duty_cycle": {
        "speed_rad_s": 1.0,
        "acceleration_rad_s2": 2.0,
        "directions": 26,
        "vibration_omegas_rad_s": [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]],
        "num_phases": 8,
        "t1_s": 0.25,
        "dt_s": 1.0e-3,
        "substeps": 10,
        "smooth_p": 16.0,
        "num_speed_errors": 8,
        "speed_error": 0.01,
        "seed": 0,
        "trace_t1_s": 1.0,
    },
    "objective": {
        "isotropy": 1.0,
        "xi": 1.0,
        "vibration": 1.0,
        "slip_margin": 0.25,
        "preload": 0.0,
        "normalise": True,
        "options": {"xi": {"mode": "worst", "temperature": 0.02}},
    },
    "constraints": {
        "separation": True,
        "clearance_m": 0.0,
        "min_normal_fraction": 0.1,
        "sigma_min": 0.2,
        "penalty_weight": 1000.0,
    },
    "optimizer": {
        "method": "adam",
        "steps": 150,
        "learning_rate": 0.05,
        "schedule": "cosine",
        "final_lr_fraction": 0.01,
        "warmup_steps": 0,
        "num_starts": 1,
        "start_scale": 0.5,
        "seed": 0,
        "gtol": 1e-8,
        "ftol": 0.0,
        "patience": 5,
        "checkpoint_every": 25,
    },
}
REPLACED_TABLES = ("variables", "ties", "objective")
PLATFORM_KEYS = {
    "preset",
    "elevation_deg",
    "wheel",
    "eta",
    "num_rollers",
    "vibration_model",
    "contact_stiffness_n_per_m",
    "contact_damping_n_s_per_m",
    "mount_stiffness_n_per_m",
    "mount_damping_n_s_per_m",
    "sphere_mass_kg",
    "wheel_mass_kg",
    "friction",
    "gravity_m_per_s2",
    "preload_n",
}
PLATFORM_FIELDS = {
    "contact_stiffness_n_per_m": "contact_stiffness",
    "contact_damping_n_s_per_m": "contact_damping",
    "mount_stiffness_n_per_m": "mount_stiffness",
    "mount_damping_n_s_per_m": "mount_damping",
    "sphere_mass_kg": "sphere_mass",
    "wheel_mass_kg": "wheel_mass",
    "friction": "friction",
    "gravity_m_per_s2": "gravity",
    "preload_n": "preload",
}
BOUND_UNITS = {
    "azimuth": "deg",
    "elevation": "deg",
    "tilt": "deg",
    "roller_angle": "deg",
    "wheel_radius": "m",
    "contact_stiffness": "n_per_m",
    "contact_damping": "n_s_per_m",
    "mount_stiffness": "n_per_m",
    "mount_damping": "n_s_per_m",
    "roundness": "",
}
DUTY_KEYS = set(FLAGSHIP["duty_cycle"])
TOP_KEYS = {"study", "platform", "layout", "wheel", *FLAGSHIP}


def register(sub):
    p = sub.add_parser(
        "optimize",
        help="differentiable layout optimisation (the main job: run with no arguments)",
        description="Optimise wheel layout, wheel type and compliance by gradients through "
        "the kinematics and the simulator. Without arguments: the flagship study (the "
        "three-wheel Atlas demonstrator layout, standard wheels, coupled vibration model), "
        "under 2 minutes on 2 cores. Writes result.json, history.csv, report.md and PNG plots.",
    )
    p.add_argument("--config", default=None, metavar="FILE.toml", help="study config (TOML)")
    p.add_argument("--out", default="optimize_out", metavar="DIR", help="output folder")
    p.add_argument("--resume", action="store_true", help="continue from DIR's checkpoint")
    p.add_argument("--json", action="store_true", help="print result.json to stdout")
    p.add_argument("--steps", type=int, default=None, metavar="N", help="optimiser steps")
    p.add_argument(
        "--stop-after",
        type=int,
        default=None,
        metavar="K",
        help="stop after step K as if interrupted (a checkpoint is written; --resume continues)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.set_defaults(func=run)


# ---------------------------------------------------------------------------- config
def merge_config(user: dict | None) -> dict:
    """The flagship config with `user` merged over it (see the module docstring)."""
    cfg = copy.deepcopy(FLAGSHIP)
    if not user:
        return cfg
    check_keys(user, TOP_KEYS, "top level")
    for key, val in user.items():
        if key in ("study", "layout", "wheel"):
            cfg[key] = val
        elif key in REPLACED_TABLES:
            if not isinstance(val, dict):
                raise ConfigError(f"[{key}] must be a table.")
            cfg[key] = copy.deepcopy(val)
        else:
            if not isinstance(val, dict):
                raise ConfigError(f"[{key}] must be a table.")
            cfg[key].update(copy.deepcopy(val))
    if user.get("platform", {}).get("preset") not in (None, "thesis_atlas"):
        for key in ("elevation_deg", "wheel"):  # flagship keys of the thesis_atlas preset
            if key not in user["platform"]:
                cfg["platform"].pop(key, None)
    return cfg


def _floats(v, key, where, n=None):
    try:
        out = [float(x) for x in v] if isinstance(v, (list, tuple)) else float(v)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"[{where}] `{key}` must be numeric, got {v!r}.") from e
    if n is not None and (not isinstance(out, list) or len(out) != n):
        raise ConfigError(f"[{where}] `{key}` must be a list of {n} numbers, got {v!r}.")
    return out


def platform_from_config(cfg: dict):
    import atlasjax as aj

    tab = dict(cfg["platform"])
    check_keys(tab, PLATFORM_KEYS, "platform")
    kw = {}
    for key, field in PLATFORM_FIELDS.items():
        if key in tab:
            n = 3 if key in ("gravity_m_per_s2", "preload_n") else None
            kw[field] = _floats(tab[key], key, "platform", n)
    kw["vibration_model"] = str(tab.get("vibration_model", "coupled"))
    preset = tab.get("preset", "thesis_atlas")
    try:
        if preset == "thesis_atlas":
            if "num_rollers" in tab:
                raise ConfigError("[platform] `num_rollers` applies to preset = 'layout' only.")
            return aj.thesis_atlas_params(
                elevation_deg=float(tab.get("elevation_deg", 40.0)),
                wheel=str(tab.get("wheel", "standard")),
                eta=float(tab.get("eta", 0.4485)),
                **kw,
            )
        if preset == "thesis_orthogonal":
            for bad in ("elevation_deg", "wheel", "num_rollers"):
                if bad in tab:
                    raise ConfigError(f"[platform] `{bad}` does not apply to 'thesis_orthogonal'.")
            return aj.thesis_orthogonal_params(eta=float(tab.get("eta", 0.4485)), **kw)
        if preset == "layout":
            if "elevation_deg" in tab or "wheel" in tab:
                raise ConfigError("[platform] preset 'layout' takes the geometry from [layout].")
            lay = layout_from_dict({"layout": cfg.get("layout", {}), "wheel": cfg.get("wheel", [])})
            shape = aj.WheelShape.standard(
                float(tab.get("num_rollers", 14.0)),
                float(tab.get("eta", 0.4485)),
                lay.wheel_radii,
                num_wheels=lay.num_wheels,
            )
            return aj.make_params(lay, shape, **kw)
    except ValueError as e:
        if isinstance(e, ConfigError):
            raise
        raise ConfigError(f"[platform] invalid platform: {e}") from e
    raise ConfigError(
        f"[platform] unknown preset {preset!r}; choose thesis_atlas, thesis_orthogonal or layout."
    )


def _bounds(tab: dict) -> dict:
    from .._optimize.design import KINDS

    out = {}
    allowed = {f"{k}_{u}" if u else k: k for k, u in BOUND_UNITS.items()}
    check_keys(tab, set(allowed), "bounds")
    for key, val in tab.items():
        kind = allowed[key]
        assert kind in KINDS
        if val is None or val is False:
            out[kind] = None
            continue
        lo, hi = _floats(val, key, "bounds", 2)
        if BOUND_UNITS[kind] == "deg":
            lo, hi = math.radians(lo), math.radians(hi)
        out[kind] = (lo, hi)
    return out


def duty_from_config(tab: dict, num_wheels: int):
    from .._optimize.objectives import DutyCycle

    check_keys(tab, DUTY_KEYS, "duty_cycle")
    vo = tab["vibration_omegas_rad_s"]
    if not isinstance(vo, list) or not all(isinstance(r, list) and len(r) == 3 for r in vo):
        raise ConfigError("[duty_cycle] `vibration_omegas_rad_s` must be a list of [x, y, z].")
    try:
        return DutyCycle.default(
            num_wheels,
            speed=float(tab["speed_rad_s"]),
            acceleration=float(tab["acceleration_rad_s2"]),
            directions=int(tab["directions"]),
            vibration_omegas=[_floats(r, "vibration_omegas_rad_s", "duty_cycle", 3) for r in vo],
            num_phases=int(tab["num_phases"]),
            num_speed_errors=int(tab["num_speed_errors"]),
            speed_error=float(tab["speed_error"]),
            seed=int(tab["seed"]),
            t1=float(tab["t1_s"]),
            dt=float(tab["dt_s"]),
            substeps=int(tab["substeps"]),
            smooth_p=float(tab["smooth_p"]),
        )
    except ValueError as e:
        if isinstance(e, ConfigError):
            raise
        raise ConfigError(f"[duty_cycle] {e}") from e


def build_study(cfg: dict):
    """(problem, OptimizeConfig) of a merged config; `ConfigError` names bad keys."""
    from .._optimize.constraints import Constraints
    from .._optimize.design import DesignSpace
    from .._optimize.objectives import TERMS, Objective
    from .._optimize.run import OptimizeConfig, Problem

    params = platform_from_config(cfg)
    duty = duty_from_config(cfg["duty_cycle"], params.num_wheels)
    obj_tab = dict(cfg["objective"])
    normalise = bool(obj_tab.pop("normalise", True))
    options = obj_tab.pop("options", {})
    check_keys(obj_tab, set(TERMS), "objective")
    if not isinstance(options, dict):
        raise ConfigError("[objective.options] must be a table of tables.")
    try:
        objective = Objective(
            {k: float(v) for k, v in obj_tab.items()}, duty, options, normalise=normalise
        )
        ctab = dict(cfg["constraints"])
        check_keys(ctab, set(FLAGSHIP["constraints"]), "constraints")
        constraints = Constraints(
            separation=bool(ctab.get("separation", True)),
            clearance_m=float(ctab.get("clearance_m", 0.0)),
            min_normal_fraction=_none_or_float(ctab.get("min_normal_fraction", 0.1)),
            sigma_min=_none_or_float(ctab.get("sigma_min", 0.2)),
            penalty_weight=float(ctab.get("penalty_weight", 1e3)),
        )
        space = DesignSpace(params, cfg["variables"], cfg["ties"], _bounds(cfg["bounds"]))
        problem = Problem(space, objective, constraints)
        otab = dict(cfg["optimizer"])
        check_keys(otab, set(FLAGSHIP["optimizer"]), "optimizer")
        opt = OptimizeConfig(**otab)
    except ConfigError:
        raise
    except (ValueError, TypeError) as e:
        raise ConfigError(str(e)) from e
    return problem, opt


def _none_or_float(v):
    return None if v is None or v is False else float(v)


# ---------------------------------------------------------------------------- outputs
def _per_wheel(space, x):
    import numpy as np

    from .._optimize.design import ANGLE_KINDS, UNITS

    vals = space.values(x)
    out = {}
    for kind, v in vals.items():
        v = np.asarray(v)
        if kind in ANGLE_KINDS:
            out[f"{kind}_deg"] = np.degrees(v)
        else:
            unit = {"m": "m", "N/m": "n_per_m", "N s/m": "n_s_per_m", "-": ""}[UNITS[kind]]
            out[f"{kind}_{unit}" if unit else kind] = v
    return out


def result_dict(problem, res, cfg, timing) -> dict:
    import numpy as np

    from .._optimize.design import ANGLE_KINDS
    from .._optimize.objectives import SENSE, UNITS

    space = problem.space
    x0 = np.asarray(space.initial_vector())
    d0, d1 = space.describe(x0), space.describe(res.x)
    variables = {}
    for (name, v0), (kind, _) in zip(d0.items(), space.owners):
        v1 = d1[name]
        if kind in ANGLE_KINDS:
            variables[name] = {"unit": "deg", "before": math.degrees(v0), "after": math.degrees(v1)}
        else:
            variables[name] = {"unit": space_unit(kind), "before": v0, "after": v1}
    terms = {}
    for i, k in enumerate(res.term_names):
        b, a = res.terms_before[k], res.terms_after[k]
        better = (a - b) * SENSE.get(k, 1.0) < 0
        terms[k] = {
            "before": b,
            "after": a,
            "unit": UNITS.get(k, "-"),
            "sense": "maximise" if SENSE.get(k, 1.0) < 0 else "minimise",
            "weight": problem.objective.weights[k],
            "scale": float(res.scales[i]),
            "change_pct": 100.0 * (a - b) / abs(b) if b != 0 else None,
            "improved": bool(better),
        }
    f0 = float(np.asarray(res.history["value"])[0, 0]) if len(res.history["value"]) else None
    return {
        "study": cfg.get("study", "custom"),
        "objective": {"before": f0, "after": res.value},
        "terms": terms,
        "diagnostics": {
            k: {"before": res.diagnostics_before[k], "after": res.diagnostics_after.get(k)}
            for k in res.diagnostics_before
        },
        "true_peak_trace_m": timing.get("trace_peaks"),
        "penalty": {"before": res.penalty_before, "after": res.penalty_after},
        "violations": {
            k: {"before": res.violations_before[k], "after": res.violations_after[k]}
            for k in res.violations_before
        },
        "variables": variables,
        "parameters": {"before": _per_wheel(space, x0), "after": _per_wheel(space, res.x)},
        "design_vector": {"names": list(space.names), "before": x0, "after": res.x},
        "num_steps": res.num_steps,
        "reason": res.reason,
        "best_start": res.best_start,
        "converged": res.converged,
        "timing_s": {k: v for k, v in timing.items() if k != "trace_peaks"},
        "config": cfg,
    }


def space_unit(kind):
    from .._optimize.design import UNITS

    return UNITS[kind]


def vibration_traces(problem, res, cfg):
    """|ΔR|(t) of every vibration motion of the duty cycle, from the duty cycle's second
    initial phase sample (a generic roller phase; sample 0 has all rollers aligned), for
    `trace_t1_s`, before and after. One compile (the motions are vmapped)."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from .._kinematics import inverse_kinematics
    from .._simulate import constant_speed_drive, simulate

    duty = problem.objective.duty
    t1 = float(cfg["duty_cycle"].get("trace_t1_s", 1.0))
    k = min(1, duty.vibration_phases.shape[0] - 1)
    phase = duty.vibration_phases[k]

    def one(params, Om):
        w = inverse_kinematics(params.layout, Om)
        th0 = phase * 2.0 * jnp.pi / params.shape.num_rollers
        r = simulate(
            params,
            constant_speed_drive(w, wheel_angles0=th0),
            t1,
            dt=duty.dt,
            substeps=1,
            save_history=True,
            smooth_p=duty.smooth_p,
        )
        d = r.trajectory.displacement
        return r.trajectory.ts, jnp.sqrt(jnp.sum(d * d, -1)), r.peak_displacement_m

    trace = jax.jit(jax.vmap(one, in_axes=(None, 0)))
    space = problem.space
    p0 = space.to_params(space.initial_vector())
    out = {}
    for label, p in (("before", p0), ("after", res.params)):
        ts, mag, pk = trace(p, duty.vibration_omegas)
        out[label] = (np.asarray(ts), np.asarray(mag), np.asarray(pk))
    return out, np.asarray(duty.vibration_omegas), np.asarray(phase)


def write_plots(out: Path, problem, res, traces, Om) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    files = []
    h = res.history
    steps = np.asarray(h["step"])
    # -- convergence
    names = res.term_names
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    axes[0].plot(steps, np.asarray(h["value"])[:, res.best_start], color="k")
    axes[0].set_xlabel("step")
    axes[0].set_ylabel("objective (weighted, normalised)")
    axes[0].set_title("objective")
    axes[0].grid(alpha=0.3)
    terms = np.asarray(h["terms"])[:, res.best_start, :]
    for j, k in enumerate(names):
        t0 = terms[0, j]
        axes[1].plot(steps, terms[:, j] / (abs(t0) if t0 != 0 else 1.0), label=k)
    axes[1].set_xlabel("step")
    axes[1].set_ylabel("term / |term at start|")
    axes[1].set_title("objective terms (raw, relative to the start)")
    axes[1].legend(fontsize=8)
    axes[1].grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "convergence.png", dpi=110)
    plt.close(fig)
    files.append("convergence.png")
    # -- 3-D layout
    fig = plt.figure(figsize=(11, 5))
    space = problem.space
    for k, (label, p) in enumerate(
        (("before (demonstrator)", space.to_params(space.initial_vector())), ("after", res.params))
    ):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        lay = p.layout
        R = float(lay.sphere_radius)
        u, v = np.mgrid[0 : 2 * np.pi : 25j, 0 : np.pi : 13j]
        ax.plot_wireframe(
            R * np.cos(u) * np.sin(v),
            R * np.sin(u) * np.sin(v),
            R * np.cos(v),
            color="0.75",
            linewidth=0.5,
        )
        C = R * np.asarray(lay.contact_dirs)
        V = np.asarray(lay.actuation_dirs)
        ax.scatter(C[:, 0], C[:, 1], C[:, 2], color="C3", s=40, depthshade=False)
        ax.quiver(C[:, 0], C[:, 1], C[:, 2], V[:, 0], V[:, 1], V[:, 2], length=0.45 * R, color="C0")
        for i, c in enumerate(C):
            ax.text(*(1.12 * c), f"{i + 1}", color="C3")
        ax.set_title(label)
        ax.set_box_aspect((1, 1, 1))
        lim = 1.15 * R
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_zlim(-lim, lim)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
    fig.suptitle("contact points (red) and actuation directions v̂ (blue)")
    fig.tight_layout()
    fig.savefig(out / "layout.png", dpi=110)
    plt.close(fig)
    files.append("layout.png")
    # -- vibration traces
    Oms, phase = Om
    fig, axes = plt.subplots(len(Oms), 1, figsize=(9, 2.8 * len(Oms)), squeeze=False)
    for j, ax in enumerate(axes[:, 0]):
        for label, (ts, mag, pk) in traces.items():
            ax.plot(ts[j], 1e3 * mag[j], label=f"{label}: true peak {1e3 * pk[j]:.4f} mm", lw=0.8)
        ax.set_ylabel("|ΔR| [mm]")
        ax.set_title(
            f"Ω = ({', '.join(f'{v:g}' for v in Oms[j])}) rad/s, initial phases "
            f"({', '.join(f'{v:.2f}' for v in phase)}) roller pitch",
            fontsize=10,
        )
        ax.legend(fontsize=8, loc="upper right")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle("sphere-centre displacement |ΔR|(t), coupled model")
    fig.tight_layout()
    fig.savefig(out / "vibration.png", dpi=110)
    plt.close(fig)
    files.append("vibration.png")
    return files


def report_markdown(result: dict, files: list[str]) -> str:
    lines = [f"# atlasjax optimize: {result['study']}", ""]
    t = result["timing_s"]
    lines += [
        f"- steps: {result['num_steps']} ({result['reason']}); best start {result['best_start']}",
        f"- wall time: {t.get('total', float('nan')):.1f} s (first call, i.e. compile + first "
        f"evaluation: {t.get('first_call', float('nan')):.1f} s)",
        f"- objective (weighted, normalised): {result['objective']['before']:.6g} → "
        f"{result['objective']['after']:.6g}",
        "",
        "## Objective terms",
        "",
        "| term | sense | weight | before | after | change |",
        "|---|---|---|---|---|---|",
    ]
    for k, v in result["terms"].items():
        ch = "n/a" if v["change_pct"] is None else f"{v['change_pct']:+.2f} %"
        lines.append(
            f"| {k} [{v['unit']}] | {v['sense']} | {v['weight']:g} | {v['before']:.6g} | "
            f"{v['after']:.6g} | {ch} |"
        )
    lines += ["", "## Diagnostics (true extremes)", "", "| quantity | before | after |"]
    lines.append("|---|---|---|")
    for k, v in result["diagnostics"].items():
        lines.append(f"| {k} | {v['before']:.6g} | {v['after']:.6g} |")
    tp = result.get("true_peak_trace_m")
    if tp:
        lines += [
            "",
            f"True peak |ΔR| of the vibration traces (vibration.png, longer runs than the "
            f"objective's): {1e3 * tp['before']:.4f} mm → {1e3 * tp['after']:.4f} mm.",
        ]
    lines += ["", "## Design variables", "", "| variable | before | after |", "|---|---|---|"]
    for k, v in result["variables"].items():
        lines.append(f"| {k} [{v['unit']}] | {v['before']:.6g} | {v['after']:.6g} |")
    lines += ["", "## Constraints (worst violation, ≤ 0 feasible)", ""]
    for k, v in result["violations"].items():
        lines.append(f"- {k}: {v['before']:.4g} → {v['after']:.4g}")
    lines += [
        f"- penalty: {result['penalty']['before']:.4g} → {result['penalty']['after']:.4g}",
        "",
        "Files: result.json, history.csv" + "".join(f", {f}" for f in files) + ".",
        "",
    ]
    return "\n".join(lines)


def run(args) -> int:
    t_start = time.perf_counter()
    user = load_toml(args.config) if args.config else None
    cfg = merge_config(user)
    if args.steps is not None:
        if args.steps < 1:
            raise ConfigError(f"`--steps` must be >= 1, got {args.steps}.")
        cfg["optimizer"]["steps"] = int(args.steps)
    problem, opt = build_study(cfg)
    import numpy as np

    from .._optimize.run import NonFiniteObjectiveError, optimize, write_history_csv

    out = ensure_dir(args.out)
    try:
        res = optimize(
            problem,
            opt,
            out_dir=out,
            resume=args.resume,
            max_steps=args.stop_after,
            progress=not args.json,
        )
    except NonFiniteObjectiveError as e:
        print(f"atlasjax optimize: error: {e}", file=sys.stderr)
        return EXIT_NONFINITE
    except ValueError as e:
        if args.resume:
            raise ConfigError(str(e)) from e
        raise
    write_history_csv(res, out / "history.csv")
    timing = {"optimize": res.wall_time_s, "first_call": res.first_call_s}
    files = []
    if not args.no_plots:
        t0 = time.perf_counter()
        traces, Oms, phase = vibration_traces(problem, res, cfg)
        timing["trace_peaks"] = {k: float(np.max(v[2])) for k, v in traces.items()}
        files = write_plots(out, problem, res, traces, (Oms, phase))
        timing["plots"] = time.perf_counter() - t0
    timing["total"] = time.perf_counter() - t_start
    result = result_dict(problem, res, cfg, timing)
    dump_json(result, out / "result.json")
    (out / "config_used.json").write_text(json.dumps(cfg, indent=2) + "\n")
    (out / "report.md").write_text(report_markdown(result, files))
    if args.json:
        print(dump_json(result))
    else:
        print(report_markdown(result, files))
        print(f"outputs in {out}/")
    return 0
