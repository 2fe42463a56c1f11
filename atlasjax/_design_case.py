"""A configured design study, end to end (what `atlasjax design` runs; the CLI only parses
its arguments and prints; docs/design.md).

`spec_from_config(config)` joins a file's platform (merged onto its preset), its `[spec]`
section and its `[montecarlo.parameters]` tolerances (the built-in specification's when
absent) into the study's `DesignSpec`; `run_design_case(config, out)` sizes every
candidate (`aj.design.run_design`), and writes the design sheet: `summary.json`,
`report.md` and `design.toml`, the chosen platform as a config file of the one schema
(`atlasjax simulate`, `montecarlo`, `export-mjcf` and `validate` run it as written).

A runner beside `_montecarlo_case.py`: the only module that knows both the schema
(`_config`) and the design study (`_design`).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ._config.design import default_design_dict, spec_table, tolerance_study
from ._config.platform import Config, config_to_dict, dumps_toml, resolve
from ._config.schema import PER_WHEEL, PlatformTable, RunTable, validate
from ._design.envelope import cube_directions, motion_envelope
from ._design.report import report_markdown
from ._design.statistics import minimum_samples, upper_rank
from ._design.study import DesignSpec, candidate_params, design_params, run_design
from ._errors import ConfigError
from ._io.output import dump_json, ensure_dir
from ._kinematics import inverse_kinematics
from ._montecarlo_case import spreads_from_study
from ._simulate import constant_speed_drive

#: `[run]` and `[montecarlo]` of the design sheet's config: short runs, so the sheet's
#: `simulate` and `montecarlo` take seconds (the sizing itself needs no simulation).
SHEET_RUN = {"t_end_s": 1.0, "dt_s": 1.0e-3, "substeps": 10, "smooth_p": 16.0}
SHEET_MONTECARLO = {"samples": 256, "seed": 2, "chunk_size": 64, "simulate": True}


#: The most parts a sizing or check sample may have (10⁸ parts take hours on a CPU).
MAX_SAMPLES = 10**8
#: The most memory one chunk of parts may take.
MAX_CHUNK_BYTES = 4e9


def default_design_config() -> Config:
    """The built-in specification (`presets/design.toml`), resolved."""
    return resolve(default_design_dict(), source="design")


def spec_from_config(config: Config, *, samples=None, seed=None) -> DesignSpec:
    """The `DesignSpec` of a resolved file; `samples` and `seed` (the command-line
    options) override `[spec.sizing]`.

    **Raises:** `ConfigError` naming the table and the key.
    """
    s = spec_table(config.tables)
    for name, v in config.file.platform.given().items():
        if PER_WHEEL in PlatformTable.model_fields[name].metadata and isinstance(v, list):
            raise ConfigError(
                f"[platform] `{name}`: the design chooses the wheel count, so give one number "
                f"for all wheels, got {v!r}."
            )
    m, req, ch, sz = s.motion, s.requirements, s.choices, s.sizing
    n = sz.samples if samples is None else samples
    sd = sz.seed if seed is None else seed
    if n < 1:
        raise ConfigError(f"`--samples` must be >= 1, got {n}.")
    for key, v in (("samples", n), ("verify_samples", sz.verify_samples)):
        if v > MAX_SAMPLES:
            raise ConfigError(
                f"[spec.sizing] `{key}` = {v} is out of reach (at most {MAX_SAMPLES:.0e} parts)."
            )
    t, conf = req.slip_probability_max, req.confidence
    if upper_rank(n, 1.0 - t, conf) is None:
        raise ConfigError(
            f"[spec.sizing] `samples` = {n} parts cannot bound the {1 - t:.4g}-quantile of "
            f"the critical preload at {conf:.0%} confidence "
            f"([spec.requirements] `slip_probability_max` = {t}); at least "
            f"{minimum_samples(1.0 - t, conf)} are needed, and about 100/{t:g} resolve it."
        )
    tv = req.vibration_probability_max
    if tv is not None:
        if req.vibration_peak_max_m is None:
            raise ConfigError(
                "[spec.requirements] `vibration_probability_max` needs `vibration_peak_max_m`: "
                "the probability is of a part's peak exceeding it."
            )
        if upper_rank(sz.vibration_samples, 1.0 - tv, conf) is None:
            raise ConfigError(
                f"[spec.sizing] `vibration_samples` = {sz.vibration_samples} parts cannot bound "
                f"the {1 - tv:.4g}-quantile of the vibration peak at {conf:.0%} confidence "
                f"([spec.requirements] `vibration_probability_max` = {tv}); at least "
                f"{minimum_samples(1.0 - tv, conf)} are needed."
            )
    if sz.verify_seed == sd:
        raise ConfigError(
            f"[spec.sizing] `verify_seed` must differ from `seed` (both {sd}): the check "
            "must use parts the sizing has not seen."
        )
    if m.direction_list is not None:
        d = np.asarray(m.direction_list, dtype=float).reshape(-1, 3)
        if d.shape[0] == 0:
            raise ConfigError("[spec.motion] `direction_list` must not be empty.")
        if np.any(np.linalg.norm(d, axis=1) == 0):
            raise ConfigError("[spec.motion] `direction_list` has a zero vector.")
    else:
        d = cube_directions(m.directions)
    if not ch.wheel_types or not ch.wheel_counts:
        raise ConfigError("[spec.choices] `wheel_types` and `wheel_counts` must not be empty.")
    env = motion_envelope(m.speed_rad_s, m.acceleration_rad_s2, d, s.payload.com_offset_max_m)
    # the resistances per unit normal force are (parts, cases, wheels, 3) per chunk
    mem = 8.0 * 4 * min(sz.chunk_size, n) * env.num_cases * max(ch.wheel_counts) * 3
    if mem > MAX_CHUNK_BYTES:
        raise ConfigError(
            f"[spec.sizing] `chunk_size` = {sz.chunk_size} needs about {mem / 1e9:.3g} GB per "
            f"chunk for {env.num_cases} load cases (at most {MAX_CHUNK_BYTES / 1e9:g} GB); "
            "lower it."
        )
    return DesignSpec(
        envelope=env,
        payload_mass=s.payload.mass_kg,
        payload_inertia=s.payload.inertia_kg_m2,
        slip_probability_max=t,
        confidence=conf,
        motor_torque_max=req.motor_torque_max_n_m,
        motor_speed_max=req.motor_speed_max_rad_s,
        vibration_peak_max=req.vibration_peak_max_m,
        vibration_probability_max=req.vibration_probability_max,
        vibration_samples=sz.vibration_samples,
        wheel_types=tuple(dict.fromkeys(ch.wheel_types)),
        wheel_counts=tuple(dict.fromkeys(ch.wheel_counts)),
        rank_by=ch.rank_by,
        layout=ch.layout,
        samples=n,
        seed=sd,
        verify_samples=sz.verify_samples,
        verify_seed=sz.verify_seed,
        chunk_size=sz.chunk_size,
        vibration_ripple=sz.vibration_ripple,
    )


def _refusal(result: dict, spec: DesignSpec) -> ConfigError:
    """Why no candidate meets the specification, naming the keys to change."""
    lines = []
    for c in result["candidates"]:
        if c["reason"] == "preload":
            lines.append(
                f"{c['label']}: no preload holds the contacts of more than "
                f"{1 - spec.slip_probability_max:.4g} of the parts ([spec.motion] "
                "`acceleration_rad_s2` and `speed_rad_s` are out of reach: the resistances "
                "grow with the preload as fast as the friction does)"
            )
        elif c["reason"] == "torque":
            lines.append(
                f"{c['label']}: needs {c['motor_torque_n_m']:.4g} N m per wheel, beyond "
                f"[spec.requirements] `motor_torque_max_n_m` = {spec.motor_torque_max:g} "
                "(lower [spec.motion] `acceleration_rad_s2`, or a stronger motor)"
            )
        elif c["reason"] == "vibration" and "vibration_parts" in c:
            vp = c["vibration_parts"]
            lines.append(
                f"{c['label']}: the {vp['quantile_level']:.4g}-quantile of its parts' "
                f"worst-phase vibration peaks is bounded by "
                f"{vp['sizing']['peak_m']['upper']:.4g} m, above [spec.requirements] "
                f"`vibration_peak_max_m` = {spec.vibration_peak_max:g} at "
                f"`vibration_probability_max` = {spec.vibration_probability_max:g} (tighter "
                "tolerances, a larger probability, or stiffer or damped contacts)"
            )
        elif c["reason"] == "vibration":
            lines.append(
                f"{c['label']}: its worst-phase vibration peak {c['vibration_peak_m']:.4g} m "
                f"exceeds [spec.requirements] `vibration_peak_max_m` = "
                f"{spec.vibration_peak_max:g} (lower [spec.motion] `speed_rad_s`, or stiffer "
                "or damped contacts in [platform])"
            )
        elif c["reason"] == "speed":
            lines.append(
                f"{c['label']}: needs {c['wheel_speed_rad_s']:.4g} rad/s per wheel, beyond "
                f"[spec.requirements] `motor_speed_max_rad_s` = {spec.motor_speed_max:g} "
                "(lower [spec.motion] `speed_rad_s`)"
            )
    return ConfigError("[spec] no candidate meets the specification: " + "; ".join(lines) + ".")


def sheet_config(config: Config, params, chosen: dict, spec: DesignSpec) -> dict:
    """The chosen design as a config dict of the one schema: every platform key (the
    `[[wheel]]` tables of the layout, the design preload in `preload_n`), a constant
    `[drive]` turning the sphere at the envelope's speed about (1, 1, 1)/√3, short `[run]`
    settings, and `[montecarlo]` with the tolerances the design was sized under."""
    speed = spec.envelope.omega
    w = float(np.max(np.linalg.norm(np.asarray(speed), axis=1))) or 1.0
    Om = w * np.ones(3) / math.sqrt(3.0)
    ws = np.asarray(inverse_kinematics(params.layout, Om))
    drive = constant_speed_drive(ws)
    run = validate(RunTable, SHEET_RUN, ("run",))
    cfg = {"preset": config.preset}
    cfg.update(config_to_dict(params, drive, run, title=f"design: {chosen['label']}"))
    tol = tolerance_study(config.tables)
    cfg["montecarlo"] = {
        **SHEET_MONTECARLO,
        "run": dict(SHEET_RUN),
        "parameters": {k: v.given() for k, v in tol.parameters.items()},
    }
    return cfg


def run_design_case(
    config: Config | dict | None, out, *, samples=None, seed=None, progress=None
) -> dict:
    """Run the design study of `config` (a resolved `Config`, a parsed file, or None: the
    built-in specification) and write the design sheet to `out`.

    **Returns:** the dict written to summary.json.

    **Raises:** `ConfigError` naming the key when the specification is invalid or no
    candidate meets it.
    """
    t0 = time.perf_counter()
    if config is None:
        config = default_design_config()
    elif not isinstance(config, Config):
        config = resolve(config)
    spec = spec_from_config(config, samples=samples, seed=seed)
    tol = tolerance_study(config.tables)
    base = config.params

    def spreads_for(p):
        return spreads_from_study(tol, p)

    for wt in spec.wheel_types:  # a tolerance that does not fit a candidate, before any run
        for n in spec.wheel_counts:
            spreads_for(candidate_params(base, wt, n, spec))
    result = run_design(base, spreads_for, spec, progress=progress)
    if result["chosen"] is None:
        raise _refusal(result, spec)
    chosen = result["chosen"]
    params = design_params(result["params"][chosen["label"]], chosen["preload_n"])
    out = ensure_dir(out)
    summary = summary_dict(config, spec, result, tol)
    summary["timing_s"] = time.perf_counter() - t0
    summary["files"] = {k: str(out / k) for k in ("summary.json", "report.md", "design.toml")}
    dump_json(summary, out / "summary.json")
    (out / "report.md").write_text(report_markdown(summary))
    head = (
        f"# The design of `atlasjax design` ({chosen['label']}, preload "
        f"{chosen['preload_n']:.6g} N, motor torque {chosen['motor_torque_n_m']:.6g} N m per "
        "wheel):\n# every platform key written out. Run it with\n"
        "#   atlasjax simulate --config design.toml (or montecarlo, export-mjcf, validate).\n"
    )
    (out / "design.toml").write_text(head + dumps_toml(sheet_config(config, params, chosen, spec)))
    return summary


def summary_dict(config: Config, spec: DesignSpec, result: dict, tol) -> dict:
    """Everything the report says, as numbers."""
    chosen = result["chosen"]
    nom = chosen["nominal"]
    price = {}
    if nom.get("preload_n") is not None:
        price["preload_n"] = chosen["preload_n"] - nom["preload_n"]
        price["preload_ratio"] = (
            chosen["preload_n"] / nom["preload_n"] if nom["preload_n"] > 0 else None
        )
    if nom.get("motor_torque_n_m") is not None:
        price["motor_torque_n_m"] = chosen["motor_torque_n_m"] - nom["motor_torque_n_m"]
        price["motor_torque_ratio"] = chosen["motor_torque_n_m"] / nom["motor_torque_n_m"]
    env = spec.envelope
    return {
        "title": config.title,
        "spec": {
            "payload_mass_kg": spec.payload_mass,
            "payload_inertia_kg_m2": spec.payload_inertia,
            "com_offset_max_m": float(env.com_offset_max),
            "speed_rad_s": float(np.max(np.linalg.norm(np.asarray(env.omega), axis=1))),
            "acceleration_rad_s2": float(np.max(np.linalg.norm(np.asarray(env.omega_dot), axis=1))),
            "load_cases": env.num_cases,
            "slip_probability_max": spec.slip_probability_max,
            "confidence": spec.confidence,
            "motor_torque_max_n_m": spec.motor_torque_max,
            "motor_speed_max_rad_s": spec.motor_speed_max,
            "vibration_peak_max_m": spec.vibration_peak_max,
            "vibration_probability_max": spec.vibration_probability_max,
            "wheel_types": list(spec.wheel_types),
            "wheel_counts": list(spec.wheel_counts),
            "rank_by": spec.rank_by,
            "vibration_ripple": spec.vibration_ripple,
            "tolerances": {k: v.given() for k, v in tol.parameters.items()},
            "sphere_radius_m": float(config.params.layout.sphere_radius),
            "wheel_radius_m": float(config.params.layout.wheel_radii[0]),
            "friction": float(np.asarray(config.params.friction)[0]),
        },
        "chosen": chosen["label"],
        "candidates": result["candidates"],
        "price": price,
    }
