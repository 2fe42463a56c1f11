"""docs/config.md's key tables and docs/atlasjax.schema.json, generated from the schema
declaration (`python docs/scripts/config_docs.py` writes them; a test checks that the
committed files are up to date)."""

from __future__ import annotations

import json

from .schema import TABLES, ConfigFile, unit_of

BEGIN = "<!-- BEGIN GENERATED KEY TABLES: python docs/scripts/config_docs.py -->"
END = "<!-- END GENERATED KEY TABLES -->"


def _table_md(name: str, cls) -> list[str]:
    title = f"`[[{name}]]`" if name == "wheel" else f"`[{name}]`"
    lines = [f"### {title}", "", (cls.__doc__ or "").split("\n\n")[0].strip().replace("\n", " ")]
    lines += ["", "| key | unit | default | meaning |", "|---|---|---|---|"]
    for key, f in cls.model_fields.items():
        doc = (f.description or "").replace("|", "\\|")
        default = (f.json_schema_extra or {}).get("x-default", "-")
        lines.append(f"| `{key}` | {unit_of(key)} | {default} | {doc} |")
    return lines + [""]


def schema_markdown() -> str:
    """The key tables of every table, in `TABLES` order, between the markers."""
    parts = [BEGIN, ""]
    for name, cls in TABLES.items():
        parts += _table_md(name, cls)
    return "\n".join(parts + [END])


def json_schema() -> dict:
    """A JSON Schema (draft 2020-12) of a config file, for editor completion of TOML."""
    s = ConfigFile.model_json_schema()
    s["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    s["$id"] = "https://atlasjax.invalid/atlasjax.schema.json"
    s["title"] = "atlasjax configuration file"

    def units(node):
        if isinstance(node, dict):
            for k, v in node.get("properties", {}).items():
                if isinstance(v, dict) and unit_of(k) != "-":
                    v["x-unit"] = unit_of(k)
            for v in node.values():
                units(v)
        elif isinstance(node, list):
            for v in node:
                units(v)

    units(s)
    return s


def json_schema_text() -> str:
    return json.dumps(json_schema(), indent=2, ensure_ascii=False, sort_keys=True) + "\n"


def update_markdown(text: str) -> str:
    """`text` (docs/config.md) with its generated block replaced."""
    a, b = text.index(BEGIN), text.index(END) + len(END)
    return text[:a] + schema_markdown() + text[b:]
