"""Assemble the reproduction report: run the items, draw the figures, write `report.md` and
`summary.json` (schema below and in docs/reproduction.md).

`atlasjax reproduce --schema` prints the schema tables of docs/reproduction.md
(`schema_markdown`); a test keeps the two identical.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jax
from tqdm.auto import tqdm

import atlasjax as aj

from .._io.output import to_jsonable
from . import figures
from ._common import SOURCES
from .items import ITEM_ORDER, ITEMS, Context

SCHEMA_VERSION = "2.0"  # 2.0: checks name their source; `thesis` became `expected`

#: Top-level keys of summary.json: key -> (type, unit, description).
TOP_LEVEL = {
    "schema_version": ("string", "-", f"summary schema version ({SCHEMA_VERSION!r})"),
    "generator": ("string", "-", "always 'atlasjax reproduce'"),
    "atlasjax_version": ("string", "-", "library version"),
    "mode": ("string", "-", "'quick' or 'full'"),
    "created_utc": ("string", "-", "ISO 8601 time the report was written"),
    "wall_time_s": ("number", "s", "wall time of the whole report"),
    "platform": ("object", "-", "where it ran (keys below)"),
    "settings": ("object", "-", "the grids and durations of the mode (see below)"),
    "num_simulations": ("integer", "1", "calls of aj.simulate"),
    "num_compiled_functions": ("integer", "1", "distinct compiled simulation configurations"),
    "agreement_counts": ("object", "1", "number of items per agreement (keys below)"),
    "check_counts": (
        "object",
        "1",
        "per source (thesis, reference, independent, identity): {agree, disagree, n/a} counts",
    ),
    "items": ("object", "-", "item id -> item record (below)"),
}

PLATFORM_DOC = {
    "python": ("string", "-", "Python version"),
    "jax": ("string", "-", "JAX version"),
    "backend": ("string", "-", "JAX default backend ('cpu', 'gpu', ...)"),
    "cpu_count": ("integer", "1", "os.cpu_count()"),
    "machine": ("string", "-", "platform.machine()"),
}

COUNTS_DOC = {
    "agree": ("integer", "1", "items whose counted checks all agree (identity checks not counted)"),
    "disagree": ("integer", "1", "items with at least one disagreeing counted check"),
    "n/a": ("integer", "1", "items with no applicable counted check"),
}

#: Keys of every item record.
ITEM_KEYS = {
    "id": ("string", "-", "item id (the key in `items`)"),
    "title": ("string", "-", "what the item reproduces"),
    "chapter": ("integer", "-", "thesis chapter"),
    "thesis_ref": ("string", "-", "figure / equation numbers"),
    "thesis_statement": ("string", "-", "the thesis' words, quoted with figure/equation number"),
    "agreement": ("boolean|string", "-", "true, false or 'n/a' (all checks agree / not)"),
    "reason": ("string|null", "-", "why they disagree, or what the agreement rests on"),
    "explanation": ("string|null", "-", "longer explanation paragraph"),
    "assumptions": ("string[]", "-", "values the thesis does not give, and their source"),
    "headline": ("string", "-", "our result in one line"),
    "thesis_headline": ("string", "-", "the thesis' result in one line"),
    "numbers": ("object", "SI", "our numbers; per-item keys below"),
    "checks": ("object[]", "-", "comparisons with the thesis (keys below)"),
    "figures": ("object[]", "-", "{'file': PNG name beside report.md, 'caption': str}"),
    "elapsed_s": ("number", "s", "wall time of the item (computation and figures)"),
}

#: Keys of every check record.
CHECK_KEYS = {
    "id": ("string", "-", "check id, unique within the item"),
    "description": ("string", "-", "the claim being checked"),
    "source": (
        "string",
        "-",
        "'thesis', 'reference' (earlier prototypes), 'independent' (the project's own "
        "independent model) or 'identity' (true by construction, not counted)",
    ),
    "ours": ("any", "as the claim", "our value(s)"),
    "expected": ("any", "as the claim", "the expected value, or the claim in words"),
    "tolerance": ("number|null", "as the claim", "tolerance used, when numeric"),
    "basis": ("string|null", "-", "basis of the tolerance (rounding, measured error, reading)"),
    "quote": ("string|null", "-", "thesis checks: the thesis' words stating the expected value"),
    "origin": ("string|null", "-", "reference checks: where the expected figure comes from"),
    "agree": ("boolean|string", "-", "true, false or 'n/a'"),
}

SETTINGS_DOC = {
    "quick": ("boolean", "-", "quick mode"),
    "t_ch3_s": ("number", "s", "duration of the chapter 3 and vector-sum/coupled runs"),
    "rigid_dt_s": ("number", "s", "time step of the rigid runs"),
    "rigid_substeps": ("integer", "1", "fine steps per macro step, rigid runs"),
    "nonrigid_dt_s": ("number", "s", "vibration time step of Figs. 3.11-3.13"),
    "nonrigid_substeps": ("integer", "1", "fine steps per macro step, Figs. 3.11-3.13"),
    "sweep_t_s": ("number", "s", "duration of the chapter 4 sweeps"),
    "sweep_dt_s": ("number", "s", "time step of the chapter 4 sweeps"),
    "sweep_substeps": ("integer", "1", "fine steps per macro step, chapter 4 sweeps"),
    "eta_grid": ("number[]", "1", "η grid of Fig. 3.10"),
    "stiffness_grid": ("number[]", "N/m", "K grid of Figs. 4.10-4.11 (plus K = 0)"),
    "mount_grid": ("number[]", "N/m", "k grid of Fig. 4.12"),
    "closure_grid": ("number[]", "N/m", "K' grid of Figs. 4.13-4.15"),
    "kappa_sets": ("integer", "1", "random speed sets of the eq. 4.12 sweep"),
    "kappa_stiffness": ("number[]", "N/m", "K values of the eq. 4.12 sweep (0 = rigid)"),
    "omega_step": ("number", "rad/s", "grid step of Fig. 4.7"),
    "elevations_deg": ("number[]", "deg", "elevation grid of the vector-sum/coupled item"),
    "potential_points": ("integer", "1", "points of the Figs. 4.16-4.18 curves"),
    "printed_forcing": ("boolean", "-", "also run the printed eq. 3.3 forcing (full mode)"),
    "reference_dt_s": ("number", "s", "sampling step of the live independent scipy solution"),
    "batch": ("integer|null", "1", "vmap chunk size (null: one jitted run per member)"),
}


# ---------------------------------------------------------------- validation
def _is_type(v, t: str) -> bool:
    if "|" in t:
        return any(_is_type(v, s) for s in t.split("|"))
    if t == "any":
        return True
    if t == "null":
        return v is None
    if t.endswith("[]"):
        return isinstance(v, list) and all(_is_type(x, t[:-2]) for x in v)
    if t == "number":
        return isinstance(v, (int, float)) and not isinstance(v, bool)
    if t == "integer":
        return isinstance(v, int) and not isinstance(v, bool)
    if t == "boolean":
        return isinstance(v, bool)
    if t == "string":
        return isinstance(v, str)
    if t == "object":
        return isinstance(v, dict)
    raise ValueError(f"unknown schema type {t!r}")


def _check_keys(obj, schema, where, errors, exact=True):
    if not isinstance(obj, dict):
        errors.append(f"{where}: expected an object, got {type(obj).__name__}")
        return
    missing = set(schema) - set(obj)
    extra = set(obj) - set(schema)
    for k in sorted(missing):
        errors.append(f"{where}: missing key {k!r}")
    if exact:
        for k in sorted(extra):
            errors.append(f"{where}: undocumented key {k!r}")
    for k, (t, _, _) in schema.items():
        if k in obj and not _is_type(obj[k], t):
            errors.append(f"{where}.{k}: expected {t}, got {obj[k]!r:.80}")


def validate_summary(summary: dict) -> list[str]:
    """Check a summary (as loaded from summary.json) against the documented schema.

    **Returns:** a list of error messages (empty when valid).
    """
    errors: list[str] = []
    _check_keys(summary, TOP_LEVEL, "summary", errors)
    if errors:
        return errors
    if summary["schema_version"] != SCHEMA_VERSION:
        errors.append(f"schema_version {summary['schema_version']!r} != {SCHEMA_VERSION!r}")
    _check_keys(summary["settings"], SETTINGS_DOC, "settings", errors)
    _check_keys(summary["platform"], PLATFORM_DOC, "platform", errors)
    _check_keys(summary["agreement_counts"], COUNTS_DOC, "agreement_counts", errors)
    for src, cnt in summary["check_counts"].items():
        if src not in SOURCES:
            errors.append(f"check_counts: unknown source {src!r}")
        _check_keys(cnt, COUNTS_DOC, f"check_counts.{src}", errors)
    for iid, rec in summary["items"].items():
        if iid not in ITEMS:
            errors.append(f"items: unknown item {iid!r}")
            continue
        where = f"items.{iid}"
        _check_keys(rec, ITEM_KEYS, where, errors)
        if not isinstance(rec, dict):
            continue
        if rec.get("agreement") not in (True, False, "n/a"):
            errors.append(f"{where}.agreement: {rec.get('agreement')!r}")
        _check_keys(rec.get("numbers", {}), ITEMS[iid].numbers, f"{where}.numbers", errors)
        ids = set()
        for j, c in enumerate(rec.get("checks", [])):
            _check_keys(c, CHECK_KEYS, f"{where}.checks[{j}]", errors)
            if isinstance(c, dict):
                if c.get("agree") not in (True, False, "n/a"):
                    errors.append(f"{where}.checks[{j}].agree: {c.get('agree')!r}")
                if c.get("source") not in SOURCES:
                    errors.append(f"{where}.checks[{j}].source: {c.get('source')!r}")
                elif c["source"] == "thesis" and not c.get("quote"):
                    errors.append(f"{where}.checks[{j}]: a thesis check without its quote")
                elif c["source"] == "reference" and not c.get("origin"):
                    errors.append(f"{where}.checks[{j}]: a reference check without its origin")
                if c.get("tolerance") is not None and not c.get("basis"):
                    errors.append(f"{where}.checks[{j}]: a tolerance without its basis")
                if c.get("id") in ids:
                    errors.append(f"{where}.checks[{j}]: duplicate id {c.get('id')!r}")
                ids.add(c.get("id"))
        for j, f in enumerate(rec.get("figures", [])):
            _check_keys(
                f,
                {"file": ("string", "", ""), "caption": ("string", "", "")},
                f"{where}.figures[{j}]",
                errors,
            )
    return errors


# ---------------------------------------------------------------- report
def _fmt(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        if len(v) > 8:
            return "[" + ", ".join(_fmt(x) for x in v[:6]) + f", … ({len(v)} values)]"
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def _row(*cells) -> str:
    """A Markdown table row; `|` inside a cell is escaped."""
    return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"


def _agree_word(a) -> str:
    return {True: "**yes**", False: "**no**"}.get(a, "n/a") if isinstance(a, bool) else "n/a"


def _markdown(summary: dict) -> str:
    items = summary["items"]
    s = summary["settings"]
    lines = [
        "# Thesis reproduction report",
        "",
        f"Generated by `atlasjax reproduce{' --quick' if s['quick'] else ''}` "
        f"(atlasjax {summary['atlasjax_version']}, {summary['created_utc']}, "
        f"{summary['wall_time_s']:.0f} s, {summary['num_simulations']} simulations, "
        f"{summary['num_compiled_functions']} compiled simulation configurations, "
        f"backend {summary['platform']['backend']}).",
        "",
        "Every number below is in `summary.json` (schema: docs/reproduction.md). Each check "
        "names its source: **thesis** (only what the thesis states, quoted), **reference** "
        "(figures of earlier prototypes, origin stated), **independent** (the project's own "
        "independent model, run in this report) or **identity** (true by construction, shown "
        "but not counted). Findings F1, F2, ... are those of docs/model.md. A disagreement "
        "with a reasoned cause is a valid result.",
        "",
    ]
    if s["quick"]:
        lines += [
            "> **Quick mode**: reduced grids and a 1 ms time step for the chapter 3 elastic runs "
            "(see `settings` in summary.json); numbers that depend on a grid differ from the "
            "full report.",
            "",
        ]
    c = summary["agreement_counts"]
    cc = summary["check_counts"]
    per_source = "; ".join(
        f"{src}: {n['agree']} agree, {n['disagree']} disagree"
        + (f", {n['n/a']} n/a" if n["n/a"] else "")
        for src, n in cc.items()
        if src != "identity" and sum(n.values())
    )
    n_id = sum(cc.get("identity", {}).values())
    lines += [
        f"**{c['agree']} items agree, {c['disagree']} disagree (with reasons), "
        f"{c['n/a']} not applicable.** Checks by source: {per_source}"
        + (f"; {n_id} identity checks not counted." if n_id else "."),
        "",
        "| Item | Thesis | Ours | Thesis says | Agree |",
        "|---|---|---|---|---|",
    ]
    for iid, r in items.items():
        lines.append(
            _row(
                f"[{r['title']}](#{iid})",
                r["thesis_ref"],
                r["headline"],
                r["thesis_headline"],
                _agree_word(r["agreement"]),
            )
        )
    lines.append("")
    chapter = None
    for iid, r in items.items():
        if r["chapter"] != chapter:
            chapter = r["chapter"]
            lines += [f"## Chapter {chapter}", ""]
        lines += [
            f'<a id="{iid}"></a>',
            f"### {r['title']} ({r['thesis_ref']})",
            "",
            f"**Thesis.** {r['thesis_statement']}",
            "",
            f"**Ours.** {r['headline']}",
            "",
            f"**Agreement:** {_agree_word(r['agreement'])}.",
            "",
        ]
        if r["reason"]:
            lines += [f"**Reason.** {r['reason']}", ""]
        if r["explanation"] and r["explanation"] != r["reason"]:
            lines += [f"**Explanation.** {r['explanation']}", ""]
        lines += [
            "| Check | Source | Ours | Expected | Tolerance (basis) | Agree |",
            "|---|---|---|---|---|---|",
        ]
        notes = []
        for ch in r["checks"]:
            tol = "" if ch["tolerance"] is None else _fmt(ch["tolerance"])
            if ch["basis"]:
                tol = f"{tol} ({ch['basis']})" if tol else f"({ch['basis']})"
            if ch["quote"]:
                notes.append(f"- `{ch['id']}`: thesis: “{ch['quote']}”")
            if ch["origin"]:
                notes.append(f"- `{ch['id']}`: {ch['origin']}")
            agree = _agree_word(ch["agree"])
            lines.append(
                _row(
                    ch["description"],
                    ch["source"],
                    _fmt(ch["ours"]),
                    _fmt(ch["expected"]),
                    tol,
                    "(identity)" if ch["source"] == "identity" else agree,
                )
            )
        if notes:
            lines += ["", "Sources of the expected values:", ""] + notes
        lines += ["", "<details><summary>Numbers (SI units)</summary>", ""]
        lines += ["| Key | Value | Unit | Meaning |", "|---|---|---|---|"]
        spec = ITEMS[iid].numbers
        for k, v in r["numbers"].items():
            t, unit, desc = spec[k]
            lines.append(_row(f"`{k}`", _fmt(v), unit, desc))
        lines += ["", "</details>", ""]
        if r["assumptions"]:
            lines += ["**Assumptions.**", ""] + [f"- {a}" for a in r["assumptions"]] + [""]
        for f in r["figures"]:
            lines += [f"![{f['file']}]({f['file']})", "", f"*{f['caption']}*", ""]
        lines.append(f"<sub>{r['elapsed_s']:.1f} s</sub>")
        lines.append("")
    return "\n".join(lines)


def _jsonable_settings(st) -> dict:
    d = dataclasses.asdict(st)
    return {k: (list(map(float, v)) if isinstance(v, tuple) else v) for k, v in d.items()}


#: Items a helper process computes when `jobs > 1`: chapter 4 (about half of the work; it
#: shares one compiled simulation configuration with chapter 3 in quick mode).
HELPER_ITEMS = (
    "fig_4_4_4_6_excitation",
    "fig_4_7_transmission",
    "fig_4_8_4_9_natural_frequency",
    "fig_4_10_4_11_peak_vs_stiffness",
    "eq_4_12_kappa_sweep",
    "fig_4_12_4_15_mount_closure",
    "fig_4_16_4_18_excitation_potential",
)


def _run_items(ctx, ids, out: Path, dpi: int, done=None) -> dict:
    """Compute the items `ids`, draw their figures into `out`; JSON-ready records."""
    records = {}
    for iid in ids:
        spec = ITEMS[iid]
        t0 = time.perf_counter()
        r = spec.func(ctx)
        figs = figures.render(iid, r, out, dpi)
        rec = {"id": iid, "title": spec.title, "chapter": spec.chapter}
        rec["thesis_ref"] = spec.thesis_ref
        rec.update({k: v for k, v in r.items() if k != "arrays"})
        rec["figures"] = [{"file": f, "caption": c} for f, c in figs]
        rec["elapsed_s"] = time.perf_counter() - t0
        records[iid] = to_jsonable(rec)
        if done is not None:
            done(iid)
    return records


def _set_cache(cache_dir) -> None:
    if cache_dir:
        jax.config.update("jax_compilation_cache_dir", str(cache_dir))
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)


def _helper(spec_json: str) -> None:
    """Entry point of the helper process (`python -c ...`, see `_start_helper`)."""
    spec = json.loads(spec_json)
    _set_cache(spec["cache_dir"])
    ctx = Context.create(spec["quick"])
    records = _run_items(ctx, spec["items"], Path(spec["out"]), spec["dpi"])
    result = {
        "records": records,
        "num_simulations": ctx.runner.num_simulations,
        "num_compiled": ctx.runner.num_compiled,
    }
    Path(spec["result"]).write_text(json.dumps(result))


def _start_helper(tmp: Path, quick, ids, out, dpi, cache_dir):
    spec = {
        "quick": quick,
        "items": ids,
        "out": str(out),
        "dpi": dpi,
        "cache_dir": cache_dir and str(cache_dir),
        "result": str(tmp / "helper.json"),
    }
    code = "import sys; from atlasjax._reproduce.report import _helper; _helper(sys.argv[1])"
    log = open(tmp / "helper.log", "w")
    proc = subprocess.Popen(
        [sys.executable, "-c", code, json.dumps(spec)], stdout=log, stderr=subprocess.STDOUT
    )
    return proc, log


def _join_helper(proc, log, tmp: Path) -> dict:
    rc = proc.wait()
    log.close()
    if rc != 0:
        tail = (tmp / "helper.log").read_text()[-4000:]
        raise RuntimeError(f"the reproduction helper process failed (exit {rc}):\n{tail}")
    return json.loads((tmp / "helper.json").read_text())


def run_report(
    out_dir,
    *,
    quick: bool = False,
    items=None,
    progress: bool = True,
    dpi: int | None = None,
    jobs: int = 1,
    cache_dir=None,
) -> dict:
    """Run the reproduction items and write `out_dir/report.md`, the figures and
    `out_dir/summary.json`.

    **Arguments:**

    - `out_dir`: output folder (created).
    - `quick`: reduced grids, coarser chapter 3 time step.
    - `items`: item ids to run (default: all, in `ITEM_ORDER`).
    - `progress`: show a tqdm progress bar over the items (on stderr).
    - `dpi`: figure resolution (default 100 quick, 150 full).
    - `jobs`: 2 runs `HELPER_ITEMS` in a second Python process (XLA compilation holds the
      GIL, so threads would not overlap it); 1 runs everything here.
    - `cache_dir`: JAX persistent compilation cache folder (None: off).

    **Returns:** the summary dict (as written to summary.json).

    **Raises:** `ValueError` for an unknown item id; `RuntimeError` when the helper fails.
    """
    t_start = time.perf_counter()
    ids = list(ITEM_ORDER) if items is None else list(items)
    unknown = [i for i in ids if i not in ITEMS]
    if unknown:
        raise ValueError(f"unknown item(s) {unknown}; choose from {', '.join(ITEM_ORDER)}.")
    ids = [i for i in ITEM_ORDER if i in ids]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    dpi = dpi or (100 if quick else 150)
    _set_cache(cache_dir)
    remote = [i for i in ids if i in HELPER_ITEMS] if jobs > 1 else []
    local = [i for i in ids if i not in remote]
    if not local:
        local, remote = remote, []
    ctx = Context.create(quick)
    bar = tqdm(
        total=len(ids),
        desc="atlasjax reproduce",
        unit="item",
        disable=not progress,
        file=sys.stderr,
    )

    def done(iid):
        bar.set_postfix_str(iid)
        bar.update()

    helper = {"num_simulations": 0, "num_compiled": 0, "records": {}}
    with tempfile.TemporaryDirectory(prefix="atlasjax-reproduce-") as tmp:
        proc = log = None
        try:
            if remote:
                proc, log = _start_helper(Path(tmp), quick, remote, out, dpi, cache_dir)
            local_records = _run_items(ctx, local, out, dpi, done)
            if proc is not None:
                helper = _join_helper(proc, log, Path(tmp))
                bar.update(len(remote))
        finally:
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
            if log is not None:
                log.close()
            bar.close()
    both = {**local_records, **helper["records"]}
    records = {i: both[i] for i in ids}
    counts = {"agree": 0, "disagree": 0, "n/a": 0}
    for r in records.values():
        counts[{True: "agree", False: "disagree"}.get(r["agreement"], "n/a")] += 1
    check_counts = {src: {"agree": 0, "disagree": 0, "n/a": 0} for src in SOURCES}
    for r in records.values():
        for ch in r["checks"]:
            key = {True: "agree", False: "disagree"}.get(ch["agree"], "n/a")
            check_counts[ch["source"]][key] += 1
    summary = {
        "schema_version": SCHEMA_VERSION,
        "generator": "atlasjax reproduce",
        "atlasjax_version": aj.__version__,
        "mode": "quick" if quick else "full",
        "created_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "wall_time_s": 0.0,
        "platform": {
            "python": platform.python_version(),
            "jax": jax.__version__,
            "backend": jax.default_backend(),
            "cpu_count": os.cpu_count(),
            "machine": platform.machine(),
        },
        "settings": _jsonable_settings(ctx.settings),
        "num_simulations": ctx.runner.num_simulations + helper["num_simulations"],
        "num_compiled_functions": ctx.runner.num_compiled + helper["num_compiled"],
        "agreement_counts": counts,
        "check_counts": check_counts,
        "items": records,
    }
    summary["wall_time_s"] = time.perf_counter() - t_start
    summary = to_jsonable(summary)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, ensure_ascii=False) + "\n")
    (out / "report.md").write_text(_markdown(summary) + "\n")
    return summary


# ---------------------------------------------------------------- schema documentation
def _table(schema) -> list[str]:
    rows = ["| Key | Type | Unit | Meaning |", "|---|---|---|---|"]
    rows += [_row(f"`{k}`", t.replace("|", " or "), u, d) for k, (t, u, d) in schema.items()]
    return rows


def schema_markdown() -> str:
    """The schema tables of docs/reproduction.md (top level, item, check, settings, and the
    `numbers` of every item)."""
    out = ["### Top level", ""] + _table(TOP_LEVEL)
    out += ["", "### Item record (`items.<id>`)", ""] + _table(ITEM_KEYS)
    out += ["", "### Check record (`items.<id>.checks[]`)", ""] + _table(CHECK_KEYS)
    out += ["", "### `platform`", ""] + _table(PLATFORM_DOC)
    out += ["", "### `agreement_counts` (and each source of `check_counts`)", ""] + _table(
        COUNTS_DOC
    )
    out += ["", "### `settings`", ""] + _table(SETTINGS_DOC)
    out += ["", "### `numbers` per item", ""]
    for iid in ITEM_ORDER:
        spec = ITEMS[iid]
        out += [f"#### `{iid}`: {spec.title} ({spec.thesis_ref})", ""] + _table(spec.numbers)
        out.append("")
    return "\n".join(out)
