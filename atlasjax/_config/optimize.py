"""The `[optimize]` study section, merged over the flagship study and validated.

The platform is the file's (its platform tables merged onto its preset, like every
command); `[optimize]` is merged over the flagship study (`FLAGSHIP_STUDY`):
`[optimize.variables]`, `[optimize.ties]` and `[optimize.objective]` replace the flagship's
tables, the others merge key by key. `atlasjax optimize` without a file runs `FLAGSHIP`
(`presets/flagship.toml`; examples/optimize_flagship.toml spells out every key, and
optimize/README.md documents every choice). `atlasjax/_optimize_case.py` builds the
study's `Problem` and `OptimizeConfig` from the validated section.
"""

from __future__ import annotations

import copy
import tomllib

from .._limits import check_reachable, estimate
from .platform import check_step, preset_text
from .schema import OptimizeStudy, validate

#: The flagship study (`presets/flagship.toml`): the Atlas layout of thesis ch. 4 (the
#: `atlas` preset, R = 1.22 m) under gravity; its `[optimize]` section sets what it needs
#: beyond the schema's defaults.
FLAGSHIP = tomllib.loads(preset_text("flagship"))
FLAGSHIP_STUDY = FLAGSHIP["optimize"]
REPLACED_TABLES = ("variables", "ties", "objective")


def merge_study(user: dict | None) -> dict:
    """The flagship `[optimize]` section with `user` merged over it (module docstring),
    complete: every key of every study table, defaults included."""
    return study_section(user)[1]


def study_section(user: dict | None, *, steps: int | None = None) -> tuple[OptimizeStudy, dict]:
    """`[optimize]` merged over the flagship study, validated: `(study, section)`, the
    `OptimizeStudy` and the complete section as a dict (what `config_used.toml` holds).
    `steps` (the `--steps` option) overrides `[optimize.optimizer] steps`. `user` is
    validated on its own first, so an error names the key as the file spells it.

    **Raises:** `ConfigError` naming the table and the key.
    """
    cfg = copy.deepcopy(FLAGSHIP_STUDY)
    validate(OptimizeStudy, user or {}, ("optimize",))
    for key, val in (user or {}).items():
        if key == "study" or key in REPLACED_TABLES:
            cfg[key] = copy.deepcopy(val)
        else:
            cfg[key] = {**cfg.get(key, {}), **copy.deepcopy(val)}
    if steps is not None:
        cfg["optimizer"] = {**cfg.get("optimizer", {}), "steps": steps}
    study = validate(OptimizeStudy, cfg, ("optimize",))
    return study, study.model_dump(exclude_none=True)


def duty_checks(d: dict, num_wheels: int) -> dict:
    """The estimate of one objective evaluation (every vibration run of the duty cycle,
    batched) and of the before/after traces; refuses either when out of reach."""
    for key in ("t_end_s", "trace_t_end_s", "check_t_end_s"):
        if key in d:
            check_step(d["dt_s"], d[key], "optimize.duty_cycle", key)
    runs = len(d["vibration_omegas_rad_s"]) * d["num_phases"]
    est = estimate(d["t_end_s"], d["dt_s"], d["substeps"], num_wheels, batch=runs)
    check_reachable(est, "optimize.duty_cycle")
    traces = estimate(
        d["trace_t_end_s"], d["dt_s"], 1, num_wheels, batch=len(d["vibration_omegas_rad_s"])
    )
    check_reachable(traces, "optimize.duty_cycle", key="trace_t_end_s")
    if d.get("check_phases", 0):
        runs = d["check_phases"] * (
            len(d["vibration_omegas_rad_s"]) + len(d.get("check_omegas_rad_s", []))
        )
        held = estimate(d["check_t_end_s"], d["dt_s"], 1, num_wheels, batch=runs)
        check_reachable(held, "optimize.duty_cycle", key="check_t_end_s")
    est["message"] += " per objective evaluation"
    return est
