"""The benchmark report's honesty: every unmet target's *bound* is computed from the figures
of the same run, every failing row of the quoted run carries one, and the docs quote exactly
the kept run (`benchmarks/latest.json`), so no figure is typed by hand."""

from __future__ import annotations

import copy
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._bounds import annotate  # noqa: E402
from benchmarks._common import Case  # noqa: E402
from benchmarks.quote import BEGIN, END, FILES, reannotate, render  # noqa: E402
from benchmarks.targets import TARGETS  # noqa: E402

LATEST = json.loads((ROOT / "benchmarks" / "latest.json").read_text())


def _case(name, ratio, target, sense, extra, unit="x"):
    return Case("g", name, "", "", "", ratio, target, sense=sense, unit=unit, extra=extra)


def test_the_bounds_are_computed_from_the_figures_of_the_run():
    """Synthetic figures in, the sentence's numbers out: change a figure and the bound
    changes with it (none is a constant of the text)."""
    mc = _case(
        "default study, 1e+06 samples (extrapolated from 100000)",
        8.33,
        5.0,
        "<=",
        dict(samples_per_s=2000.0, fine_steps_per_sample=1000),
        unit="min",
    )
    grad = _case(
        "reverse-mode grad vs forward (simulator)",
        4.0,
        3.0,
        "<=",
        dict(grad_s=0.040, forward_s=0.010, grad_no_remat_s=0.070, num_steps=40000),
    )
    comp = _case(
        "cold compile: simulate", 2.5, 1.0, "<=", dict(compile_s=2.5, lower_s=0.9), unit="s"
    )
    step = _case(
        "optimisation step vs forward objective",
        4.2,
        3.0,
        "<=",
        dict(step_s=0.042, objective_s=0.010, grad_s=0.040),
    )
    annotate([mc, grad, comp, step])
    # 10⁶ in 5 min: 3333/s = 300 µs a sample; measured 2000/s = 500 µs = 500 ns a fine step
    for text in ("3333 samples/s", "300 µs a sample", "2000 samples/s, 500 µs", "500 ns per"):
        assert text in mc.bound, (text, mc.bound)
    for text in ("30.00 ms", "40.00 ms", "10.00 ms", "70.00 ms (7.00×)"):
        assert text in grad.bound, (text, grad.bound)
    assert "2.50 s = 0.90 s tracing and lowering + 1.60 s XLA compile" in comp.bound
    assert "step / gradient = 1.05" in step.bound
    mc2 = _case(mc.name, 4.0, 5.0, "<=", dict(samples_per_s=4000.0, fine_steps_per_sample=1000))
    annotate([mc2])
    assert "4000 samples/s, 250 µs" in mc2.bound
    for c in (mc, grad, comp, step):
        assert c.tried, c.name


def test_a_row_without_an_analysis_says_so_instead_of_inventing_one():
    c = _case("J+slip+xi vs NumPy loop (loop extrapolated)", 50.0, 100.0, ">=", {})
    annotate([c])
    assert c.bound.startswith("no analysis recorded")


def test_a_missing_figure_is_named_not_raised():
    c = _case("reverse-mode grad vs forward (simulator)", 4.0, 3.0, "<=", dict(grad_s=0.04))
    annotate([c])
    assert "forward_s" in c.bound and c.bound.startswith("not computed")


def test_every_unmet_target_of_the_kept_run_has_its_bound_and_what_was_tried():
    if not any("bound" in c for c in LATEST["cases"]):
        pytest.fail("benchmarks/latest.json predates the bound analysis: rerun and quote it")
    failing = [c for c in LATEST["cases"] if c["passed"] is False]
    assert failing, "the kept run has no unmet target: this test then checks nothing"
    for c in failing:
        assert c["bound"] and not c["bound"].startswith(("no analysis", "not computed")), c
        assert c["tried"], c


def test_the_docs_quote_exactly_the_kept_run():
    """README.md, benchmarks/README.md and docs/performance.md quote `benchmarks/latest.json`
    through `python -m benchmarks.quote --write`; a hand edit or a stale block fails here."""
    for path, full in FILES.items():
        text = path.read_text()
        a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
        assert text[a:b].strip() == render(LATEST, full=full).strip(), path
    rendered = render(LATEST)
    for c in LATEST["cases"]:
        if c["passed"] is False:
            assert c["bound"].replace("|", "\\|") in rendered


def test_the_kept_bounds_are_those_its_figures_give():
    """The bounds stored with the kept run are recomputed from its figures unchanged."""
    again = reannotate(copy.deepcopy(LATEST))
    assert [c["bound"] for c in again["cases"]] == [c["bound"] for c in LATEST["cases"]]
    assert [c["tried"] for c in again["cases"]] == [c["tried"] for c in LATEST["cases"]]


def test_only_a_full_run_at_the_default_compilation_is_quoted():
    """A quick run, or one compiled with XLA_FLAGS (the CI smoke runs at LLVM -O0), is
    refused: its speeds are not the product's."""
    with pytest.raises(ValueError, match="not --quick"):
        render({**LATEST, "mode": "quick"})
    with pytest.raises(ValueError, match="default compilation"):
        render({**LATEST, "xla_flags": "--xla_backend_optimization_level=0"})
    assert render({**LATEST, "xla_flags": ""}) == render(LATEST)
    # atlasjax's own deadlock guard, which importing it adds on affected jaxlib releases, is
    # the product's default compilation: a run that carries only it is quoted
    from atlasjax._xla_workaround import FLAG
    from benchmarks.quote import GUARD_FLAG

    assert GUARD_FLAG == FLAG
    assert render({**LATEST, "xla_flags": FLAG}) == render({**LATEST, "xla_flags": ""})
    with pytest.raises(ValueError, match="default compilation"):
        render({**LATEST, "xla_flags": FLAG + " --xla_backend_optimization_level=0"})


def test_the_cold_warm_table_quotes_exactly_the_kept_run():
    """benchmarks/README.md quotes `benchmarks/cold_warm.json` through
    `python -m benchmarks.cold_warm --write`; every verdict there follows from the times of
    that run (warm / cold against the target), and a run compiled with XLA_FLAGS is refused."""
    from benchmarks import cold_warm

    kept = json.loads(cold_warm.KEPT.read_text())
    text = cold_warm.QUOTED_IN.read_text()
    a, b = text.index(cold_warm.BEGIN) + len(cold_warm.BEGIN), text.index(cold_warm.END)
    assert text[a:b].strip() == cold_warm.render(kept).strip()
    assert "optimize" in kept["commands"]
    for name, r in kept["commands"].items():
        assert r["warm_over_cold"] == pytest.approx(r["warm_s"] / r["cold_s"], rel=1e-12)
        if name in cold_warm.TARGET_KEYS:
            bar = TARGETS[cold_warm.TARGET_KEYS[name]]
            assert r["passed"] == bar.met(r["warm_s"] / r["cold_s"])
    # the verdict is read from the run, not from the text: flip it and the quote changes
    flipped = copy.deepcopy(kept)
    flipped["commands"]["optimize"]["passed"] = not kept["commands"]["optimize"]["passed"]
    assert cold_warm.render(flipped) != cold_warm.render(kept)
    with pytest.raises(ValueError, match="XLA_FLAGS"):
        cold_warm.render({**kept, "meta": {**kept["meta"], "xla_flags": "--xla_cpu_x=1"}})


def test_the_optimiser_methods_table_quotes_exactly_the_kept_run():
    """optimize/README.md quotes `benchmarks/optimize_methods.json` through
    `python -m benchmarks.optimize_methods --write`; its first case is the schema's default
    optimiser (what the table calls the default), and the lowest-loss sentence is read from
    the run."""
    from atlasjax._config.optimize import merge_study
    from benchmarks import optimize_methods as om

    kept = json.loads(om.KEPT.read_text())
    text = om.QUOTED_IN.read_text()
    a, b = text.index(om.BEGIN) + len(om.BEGIN), text.index(om.END)
    assert text[a:b].strip() == om.render(kept).strip()
    default = merge_study(None)["optimizer"]
    first = kept["cases"][0]
    assert first["keys"] == {} and first["label"].startswith("default")
    assert (first["method"], first["steps_cap"]) == (default["method"], default["steps"])
    assert first["num_starts"] == default["num_starts"]
    assert [c["label"] for c in kept["cases"]] == [c[0] for c in om.CASES]
    # the verdict follows the figures: make another case the lowest and the sentence moves
    other = copy.deepcopy(kept)
    other["cases"][-1]["loss"] = min(c["loss"] for c in kept["cases"]) - 1.0
    assert f"Lowest loss of the flagship's objective: {other['cases'][-1]['label']}" in (
        om.render(other)
    )
    # the former default runs another objective: never the lowest, whatever its loss
    other = copy.deepcopy(kept)
    former = other["cases"][1]
    assert not former["comparable"] and former["tables"]
    former["loss"] = -1e9
    assert f"Lowest loss of the flagship's objective: {former['label']}" not in om.render(other)
    # the time row is the ratio of the two process times, and its verdict follows it
    ratio = first["process_s"] / kept["cases"][1]["process_s"]
    assert f"{ratio:.2f}× the former default's" in om.render(kept)
    verdict = "meets" if om.TIME_RATIO.met(ratio) else "misses"
    assert f"it {verdict} the target" in om.render(kept)
    slow = copy.deepcopy(kept)
    slow["cases"][0]["process_s"] = 10 * slow["cases"][1]["process_s"]
    assert "10.00× the former default's" in om.render(slow) and "misses" in om.render(slow)


def test_the_optimiser_methods_time_pair_is_compared_by_medians_of_repeated_runs():
    """`--repeat`: the time target's two cases run several times, alternating; a row holds
    the median process time and every run's, its figures are the (deterministic) runs'
    own, runs that differ in loss or steps are refused, and the sentence names the runs."""
    from benchmarks import optimize_methods as om

    kept = json.loads(om.KEPT.read_text())
    base = kept["cases"][0]
    runs = [{**base, "process_s": t, "optimize_s": t / 2} for t in (30.0, 50.0, 31.0)]
    row = om._median_of(runs)
    assert row["process_s"] == 31.0 and row["process_runs_s"] == [30.0, 50.0, 31.0]
    assert row["optimize_s"] == 15.5 and row["loss"] == base["loss"]
    with pytest.raises(RuntimeError, match="differ"):
        om._median_of([runs[0], {**runs[1], "steps": base["steps"] + 1}])
    former = om._median_of(
        [{**kept["cases"][1], "process_s": t} for t in (20.0, 21.0, 25.0)]
    )
    run = {**kept, "meta": {**kept["meta"], "repeat": 3}, "cases": [row, former]}
    text = om.render(run)
    assert "3 times each, alternating" in text
    assert "31.0 s, 1.48× the former default's 21.0 s (medians; the runs: 30.0, 50.0, " in text
    assert "meets the target" in text
