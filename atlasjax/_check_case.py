"""`atlasjax config check`: validate a file for every command that reads it, estimate each
run, and return the merged config with every default (nothing is compiled).

A runner beside `_simulation_case.py`: it reads the file through the schema (`_config`)
and builds each study through its own runner, so a file that passes here runs.
"""

from __future__ import annotations

from ._config.check import simulation_checks
from ._config.optimize import duty_checks
from ._config.platform import load_config
from ._errors import ConfigError
from ._montecarlo_case import config_from_dict
from ._optimize_case import build_robust, build_study


def check_file(path) -> dict:
    """Validate `path` for every command, as `atlasjax config check` reports it.

    **Returns:** {"commands": [...], "estimates": {...}, "notes": [...], "config": merged
    config with every default}. **Raises:** `ConfigError` naming the table and the key.
    """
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
