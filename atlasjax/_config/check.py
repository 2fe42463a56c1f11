"""`atlasjax config check`: validate a file for every command that reads it, estimate each
run, and return the merged config with every default (nothing is compiled)."""

from __future__ import annotations

from .._errors import ConfigError
from .._limits import check_reachable, estimate, roller_pass
from .platform import load_config


def simulation_checks(config, where: str = "run") -> dict:
    """The estimate of a `simulate` run of `config` (refused when out of reach) and its
    roller-pass resolution (speed drives; torque drives are checked after the run)."""
    rs = config.run
    est = estimate(rs.t_end_s, rs.dt_s, rs.substeps, config.params.num_wheels)
    check_reachable(est, where)
    if config.drive.mode == "speed":
        rp = roller_pass(config.drive.wheel.values, config.params.shape.num_rollers, rs.dt_s)
        est["roller_pass"] = rp
        if rp["status"]:
            est["message"] += f"; {rp['message']}"
    return est


def check_file(path) -> dict:
    """Validate `path` for every command, as `atlasjax config check` reports it.

    **Returns:** {"commands": [...], "estimates": {...}, "notes": [...], "config": merged
    config with every default}. **Raises:** `ConfigError` naming the table and the key.
    """
    from .montecarlo import config_from_dict
    from .optimize import build_study, duty_checks
    from .robust import build_robust

    config = load_config(path)
    config.layout  # noqa: B018 (kinematics and export-mjcf read the platform only)
    commands = ["kinematics", "export-mjcf"]
    config.params  # noqa: B018
    estimates, notes = {}, []
    out = config.echo()
    config.drive  # noqa: B018
    estimates["simulate"] = simulation_checks(config)
    commands.append("simulate")
    studied = "optimize" in config.tables or "robust" in config.tables
    try:  # without [optimize], `atlasjax optimize` runs the flagship study on the platform
        problem, opt, study = build_study(config)
        robust = build_robust(config, problem)
    except ConfigError as e:
        if studied:
            raise
        notes.append(f"`atlasjax optimize` cannot run the flagship study on it: {e}")
    else:
        est = duty_checks(study["duty_cycle"], config.params.num_wheels)
        est["message"] += f", {opt.steps} steps" + (", robust" if robust is not None else "")
        estimates["optimize"] = est
        commands.append("optimize")
        if "optimize" in config.tables:
            out["optimize"] = study
        else:
            notes.append("no [optimize] section: `atlasjax optimize` runs the flagship study")
    try:
        mc = config_from_dict(config)
    except ConfigError as e:
        if "montecarlo" in config.tables:
            raise
        notes.append(f"not a Monte Carlo platform: {e}")
        return _report(path, commands, estimates, notes, out)
    estimates["montecarlo"] = mc.checks
    if "montecarlo" in config.tables:
        out["montecarlo"] = mc.description["montecarlo"]
    else:
        notes.append(
            "no [montecarlo] section: `atlasjax montecarlo` uses the default study's settings"
        )
    commands.append("montecarlo")
    return _report(path, commands, estimates, notes, out)


def _report(path, commands, estimates, notes, out) -> dict:
    return {
        "file": str(path),
        "commands": commands,
        "estimates": estimates,
        "notes": notes,
        "config": out,
    }


def mc_estimate(mc, num_wheels: int) -> dict:
    """Steps and memory of one chunk of a Monte Carlo study (refused when out of reach)."""
    s = mc.scenario
    if not s.simulate:
        return {"num_steps": 0, "memory_bytes": 0.0, "message": "kinematic metrics only"}
    est = estimate(
        s.t1, s.dt, s.substeps, num_wheels, save_history=False, batch=min(mc.chunk_size, mc.samples)
    )
    check_reachable(est, "montecarlo.run")
    rp = roller_pass(s.wheel_speeds, mc.model.nominal.shape.num_rollers, s.dt)
    est["roller_pass"] = rp
    est["message"] += " per chunk" + (f"; {rp['message']}" if rp["status"] else "")
    return est
