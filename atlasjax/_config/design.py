"""The `[spec]` section of `atlasjax design`, validated and complete (docs/design.md).

The schema's side only: the built-in specification (`presets/design.toml`), the section
with its defaults, and the design's default tolerances. `atlasjax/_design_case.py` turns
them, with the file's platform, into the study's `DesignSpec`.
"""

from __future__ import annotations

import tomllib

from .platform import preset_text
from .schema import MonteCarloStudy, SpecStudy, validate

#: The built-in specification (`presets/design.toml`).
DEFAULT_DESIGN_TOML = preset_text("design")


def default_design_dict() -> dict:
    """The built-in specification as a parsed TOML dict."""
    return tomllib.loads(DEFAULT_DESIGN_TOML)


def spec_table(tables: dict) -> SpecStudy:
    """`[spec]` of a merged file, every absent key at its default."""
    return validate(SpecStudy, tables.get("spec", {}), ("spec",))


def tolerance_study(tables: dict) -> MonteCarloStudy:
    """The file's `[montecarlo]` section with its `[montecarlo.parameters]`, or the
    built-in specification's tolerances when the file gives none."""
    raw = dict(tables.get("montecarlo", {}))
    raw.setdefault("parameters", default_design_dict()["montecarlo"]["parameters"])
    return validate(MonteCarloStudy, raw, ("montecarlo",))
