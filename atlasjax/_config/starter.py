"""`atlasjax config init`: a commented starting file written from the schema declaration
(every key of the platform tables, the preset's values set, the others commented out with
their default, unit and meaning) and, on request, a study section."""

from __future__ import annotations

import tomllib

from .._errors import ConfigError
from .montecarlo import DEFAULT_CONFIG_TOML
from .optimize import FLAGSHIP, FLAGSHIP_STUDY
from .platform import SIM_PRESETS, _toml_value, dumps_toml
from .schema import TABLES, unit_of

_PLATFORM_TABLES = ("layout", "wheel_shape", "platform", "drive", "run")
#: Presets whose wheels sit below the equator: gravity presses every contact.
_CARRIED_BY_WHEELS = ("atlas", "atlas_mecanum")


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
            lines.append(f"{key} = {_toml_value(given[key])}{note}")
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
        f"preset = {_toml_value(preset)}",
        f"title = {_toml_value(base['title'])}",
    ]
    tables = {t: dict(base.get(t, {})) for t in _PLATFORM_TABLES}
    if preset in _CARRIED_BY_WHEELS:
        # the wheels below the equator carry the sphere's weight: every contact is pressed
        tables["platform"].setdefault("gravity_m_per_s2", FLAGSHIP["platform"]["gravity_m_per_s2"])
    body = []
    for t in _PLATFORM_TABLES:
        body += _table(t, tables[t])
    if study == "optimize":
        sec = {"optimize": dict(FLAGSHIP_STUDY)}
        if preset not in _CARRIED_BY_WHEELS:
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
        body += ["", "# The Monte Carlo study (docs/montecarlo.md).", text.rstrip("\n")]
    return "\n".join(head + body) + "\n"
