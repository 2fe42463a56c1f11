"""Write docs/model.md's table of the wheel profiles from the profile registry
(atlasjax/_profiles.py; tests/test_profiles.py checks it is current).

    python docs/scripts/profile_docs.py
"""

from pathlib import Path

from atlasjax._profiles import update_markdown

DOCS = Path(__file__).resolve().parents[1]

if __name__ == "__main__":
    md = DOCS / "model.md"
    md.write_text(update_markdown(md.read_text()))
    print(f"wrote {md}")
