"""The `[montecarlo]` study section, validated and complete (docs/montecarlo.md).

The schema's side only: the section merged with the command-line flags and the default
tolerances, as a `MonteCarloStudy`. `atlasjax/_montecarlo_case.py` turns it, with the
file's platform and drive, into the study's `MonteCarloConfig`.
"""

from __future__ import annotations

import tomllib

from .platform import Config, preset_text
from .schema import MonteCarloStudy, validate

#: The built-in default study (`presets/montecarlo.toml`, also examples/montecarlo_atlas.toml;
#: see docs/montecarlo.md).
DEFAULT_CONFIG_TOML = preset_text("montecarlo")


def default_config_dict() -> dict:
    """The built-in default study as a parsed TOML dict (`DEFAULT_CONFIG_TOML`)."""
    return tomllib.loads(DEFAULT_CONFIG_TOML)


def study_table(config: Config, flags: dict | None = None) -> MonteCarloStudy:
    """`[montecarlo]` of `config`, complete and reloadable: the command-line `flags` over
    the file's keys, `[montecarlo.run]` merged over `[run]`, the default tolerances when the
    file gives none."""
    raw = {**config.tables.get("montecarlo", {}), **(flags or {})}
    raw["run"] = {**config.tables.get("run", {}), **raw.get("run", {})}
    raw.setdefault("parameters", default_parameters(config.params.shape.kind))
    return validate(MonteCarloStudy, raw, ("montecarlo",))


def default_parameters(kind: str = "standard") -> dict:
    """The default study's `[montecarlo.parameters]` tables for wheels of `kind`: Mecanum
    wheels have η = 1 by construction (their rollers cover the circle), so their set has no
    roundness tolerance."""
    tables = default_config_dict()["montecarlo"]["parameters"]
    if kind == "mecanum":
        tables.pop("roundness")
    return tables


def study_parameters(study: MonteCarloStudy | None, kind: str = "standard") -> dict:
    """The validated `[montecarlo.parameters]` tables of `study` (the default set for wheels
    of `kind` when `study` is None or gives none), keyed by parameter path."""
    given = None if study is None else study.parameters
    if given is None:
        default = {"parameters": default_parameters(kind)}
        given = validate(MonteCarloStudy, default, ("montecarlo",)).parameters
    return given
