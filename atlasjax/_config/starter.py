"""`atlasjax config init`: a commented starting file written from the schema declaration
(every key of the platform tables, the preset's values set, the others commented out with
their default, unit and meaning) and, on request, a study section."""

from __future__ import annotations

import tomllib

from .._errors import ConfigError
from .montecarlo import DEFAULT_CONFIG_TOML
from .optimize import FLAGSHIP_STUDY
from .platform import SIM_PRESETS, dumps_toml, toml_value
from .schema import TABLES, unit_of

_PLATFORM_TABLES = ("layout", "wheel_shape", "platform", "drive", "run")


def _is_toml(text: str) -> bool:
    try:
        tomllib.loads(f"x = {text}")
        return True
    except tomllib.TOMLDecodeError:
        return False


def _table(name: str, given: dict) -> list[str]:
    lines = ["", f"[{name}]"]
    for key, f in TABLES[name].model_fields.items():
        unit = unit_of(key)
        doc = f.description or ""
        note = f"  # [{unit}] {doc}" if unit != "-" else f"  # {doc}"
        if key in given:
            lines.append(f"{key} = {toml_value(given[key])}{note}")
            continue
        default = (f.json_schema_extra or {}).get("x-default", "-").replace("`", "")
        if _is_toml(default):
            lines.append(f"# {key} = {default}{note}")
        else:
            lines.append(f"# {key} = ...  # default: {default};{note[3:]}")
    return lines


def starter_file(preset: str = "atlas", study: str | None = None) -> str:
    """The text of a commented starting file (valid as written: `config check` passes)."""
    base = SIM_PRESETS[preset]
    if study and base["drive"].get("mode") == "torque":
        raise ConfigError(
            f"`--study {study}` needs a speed-driven preset; {preset!r} is torque-driven "
            "(its sphere speed follows from the torques)."
        )
    head = [
        "# atlasjax configuration: one file for every command (docs/config.md).",
        f"# Written by `atlasjax config init --preset {preset}"
        + (f" --study {study}`." if study else "`."),
        "#   atlasjax config check FILE      validate; print it with every default",
        "#   atlasjax simulate --config FILE (also kinematics, optimize, montecarlo,",
        "#   export-mjcf). Uncomment a key to change it; the value shown is the default.",
        "# Precedence: command-line flags > this file > its preset > the defaults.",
        "",
        f"preset = {toml_value(preset)}",
        f"title = {toml_value(base['title'])}",
    ]
    body = []
    for t in _PLATFORM_TABLES:
        body += _table(t, base.get(t, {}))
    if study == "optimize":
        sec = {"optimize": dict(FLAGSHIP_STUDY)}
        # the built-in presets with gravity are the Atlas ones, whose wheels below the
        # equator carry the sphere's weight (the flagship's rest-on-wheels constraint)
        if "gravity_m_per_s2" not in base["platform"]:
            # the flagship's elevation and tilt belong to the Atlas layout, and this layout
            # does not rest on its wheels under gravity: its compliance, no rest constraint
            o = sec["optimize"]
            rigid = base["platform"].get("rigid_contact", False)
            o["variables"] = (
                {"roundness": "tied"}
                if rigid
                else {"contact_stiffness": "tied", "contact_damping": "tied"}
            )
            o["bounds"] = {k: v for k, v in o["bounds"].items() if k != "elevation_deg"}
            o["constraints"] = {**o.get("constraints", {}), "min_normal_fraction": False}
        body += [
            "",
            "# The optimisation study, merged over the flagship study (docs/config.md):",
            "# [optimize.variables], [optimize.ties] and [optimize.objective] replace the",
            "# flagship's, the other tables merge key by key.",
            dumps_toml(sec).rstrip("\n"),
        ]
    elif study == "montecarlo":
        text = DEFAULT_CONFIG_TOML[DEFAULT_CONFIG_TOML.index("[montecarlo]") :]
        if base.get("wheel_shape", {}).get("kind") == "mecanum":
            # η = 1 by construction: no roundness tolerance (`default_parameters`)
            start = text.index("# Wheel roundness eta")
            text = text[:start] + text[text.index("# Friction coefficient mu") :]
        body += ["", "# The Monte Carlo study (docs/montecarlo.md).", text.rstrip("\n")]
    return "\n".join(head + body) + "\n"
