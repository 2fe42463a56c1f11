"""Thesis reproduction report (`atlasjax reproduce`): every result of chapters 2-4 that the
text defines, regenerated with the public API and compared with the thesis.

- `items`: one function per item; each returns a dict with our numbers, the thesis
  statement (quoted with its figure or equation number), the agreement and its reason.
- `figures`: matplotlib (Agg) figures for the items, captions carrying the thesis numbers.
- `report`: runs the items, writes `report.md`, the PNG files and `summary.json`
  (schema: docs/reproduction.md).

This is an I/O layer: it imports the library only as `import atlasjax as aj`.
"""

from .report import SCHEMA_VERSION, run_report, validate_summary

__all__ = ["SCHEMA_VERSION", "run_report", "validate_summary"]
