"""Write docs/config.md's key tables and docs/atlasjax.schema.json from the schema
declaration in atlasjax/_config/schema.py (tests/test_config.py checks they are current).

    python docs/scripts/config_docs.py
"""

from pathlib import Path

from atlasjax._config.docs import json_schema_text, update_markdown

DOCS = Path(__file__).resolve().parents[1]

if __name__ == "__main__":
    md = DOCS / "config.md"
    md.write_text(update_markdown(md.read_text()))
    (DOCS / "atlasjax.schema.json").write_text(json_schema_text())
    print(f"wrote {md} and {DOCS / 'atlasjax.schema.json'}")
