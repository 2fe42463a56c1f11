"""The nominal-against-robust study: optimise both, then judge both on an independent
Monte Carlo (another seed), and write what that sample shows (report.md, summary.json, PNG).

Every sentence of the report is computed from the numbers of the same run.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from . import risk
from .problem import RobustProblem, evaluate_design

QUANTILES = (0.5, 0.9, 0.95, 0.99)


def term_statistics(values: np.ndarray, sense: float) -> dict:
    """Mean, std, quantiles and the CVaR_0.95 of the bad tail of one term's samples."""
    v = np.asarray(values, dtype=float)
    bad = sense * v  # large = bad
    out = {
        "mean": float(np.mean(v)),
        "std": float(np.std(v)),
        "min": float(np.min(v)),
        "max": float(np.max(v)),
        "sense": "minimised" if sense > 0 else "maximised",
    }
    for q in QUANTILES:
        out[f"q{int(round(100 * q))}"] = float(np.quantile(v, q))
    # the tail that matters: upper for a minimised term, lower for a maximised one
    out["bad_tail_p95"] = float(sense * np.quantile(bad, 0.95))
    out["bad_tail_cvar95"] = float(sense * risk.empirical_cvar(bad, 0.95))
    return out


def compare_designs(problem: RobustProblem, designs: dict, *, num_samples, seed, chunk_size=256):
    """Evaluate each design vector of `designs` {name: x} on the same `num_samples` fresh
    parts (seed `seed`): per term the statistics of `term_statistics`, the nominal value,
    and for each chance constraint the sample probability."""
    out, samples = {}, {}
    for name, x in designs.items():
        t0 = time.perf_counter()
        names, V, nominal = evaluate_design(
            problem, x, num_samples, seed=seed, chunk_size=chunk_size
        )
        samples[name] = V
        terms = {}
        for j, k in enumerate(names):
            st = term_statistics(V[:, j], problem.objective.sense(k))
            st["nominal"] = nominal[k]
            terms[k] = st
        chance = {
            f"P({c.term} < {c.threshold:g})": risk.empirical_probability_below(
                V[:, names.index(c.term)], c.threshold
            )
            for c in problem.spec.chance
        }
        out[name] = {
            "terms": terms,
            "chance": chance,
            "design": {k: float(v) for k, v in problem.space.describe(np.asarray(x)).items()},
            "design_vector": np.asarray(x).tolist(),
            "wall_s": time.perf_counter() - t0,
        }
    return out, samples


def paired_quantile_difference(a, b, q, *, num_boot=2000, seed=0):
    """The difference quantile_q(a) − quantile_q(b) of two designs' samples of one term on
    the *same* parts (row i of both is part i), with a paired bootstrap 95 % interval
    (parts resampled jointly, `num_boot` resamples). Returns (difference, low, high)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        raise ValueError("paired samples must have the same shape (the same parts).")
    d0 = float(np.quantile(a, q) - np.quantile(b, q))
    rng = np.random.default_rng(seed)
    d = []
    for start in range(0, num_boot, 200):  # 200 resamples at a time: bounded memory
        idx = rng.integers(0, a.shape[0], size=(min(200, num_boot - start), a.shape[0]))
        d.append(np.quantile(a[idx], q, axis=1) - np.quantile(b[idx], q, axis=1))
    d = np.concatenate(d)
    lo, hi = np.quantile(d, [0.025, 0.975])
    return d0, float(lo), float(hi)


def paired_score_difference(a, b, names, senses, weights, scales, *, num_boot=1000, seed=0):
    """The tail score of `objective_scores` (Σₖ wₖ/scaleₖ · CVaR_0.95 of term k's bad tail)
    of design samples `a` minus that of `b` (both (parts, terms), row i = part i of both),
    with a paired bootstrap 95 % interval. Returns (difference, low, high)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        raise ValueError("paired samples must have the same shape (the same parts).")

    def score(idx):
        out = 0.0
        for j, k in enumerate(names):
            if weights.get(k, 0.0) == 0.0:
                continue
            s = senses[k]
            ca = risk.empirical_cvar(s * a[idx, j], 0.95)
            cb = risk.empirical_cvar(s * b[idx, j], 0.95)
            out = out + weights[k] / scales[k] * (ca - cb)
        return out

    d0 = float(score(np.arange(a.shape[0])[None])[0])
    rng = np.random.default_rng(seed)
    d = np.concatenate(
        [
            score(rng.integers(0, a.shape[0], size=(min(100, num_boot - i), a.shape[0])))
            for i in range(0, num_boot, 100)
        ]
    )
    lo, hi = np.quantile(d, [0.025, 0.975])
    return d0, float(lo), float(hi)


def objective_scores(cmp: dict, weights: dict, scales: dict) -> dict:
    """Per design, the two scores the study compares, from the independent sample:
    `tail` = Σₖ wₖ/scaleₖ · CVaR_0.95 of term k's bad tail (the robust objective's terms,
    with its empirical CVaR) and `nominal` = Σₖ wₖ/scaleₖ · sₖ vₖ at the nominal point (the
    nominal objective's terms); lower is better for both. `scales` are one optimisation's
    term scales, so that both designs are scored on the same scale."""
    out = {}
    for d, c in cmp.items():
        tail = nominal = 0.0
        for k, w in weights.items():
            t = c["terms"][k]
            s = 1.0 if t["sense"] == "minimised" else -1.0
            tail += w / scales[k] * s * t["bad_tail_cvar95"]
            nominal += w / scales[k] * s * t["nominal"]
        out[d] = {"tail": tail, "nominal": nominal}
    return out


def _pct(a, b):
    return 100.0 * (a - b) / abs(b) if b != 0 else float("nan")


def verdict_sentences(cmp: dict, term: str, *, nominal="nominal", robust="robust") -> list[str]:
    """What the independent sample says about `term`: the change of its bad-tail 95th
    percentile and of its value at the nominal point, robust against nominal."""
    a, b = cmp[robust]["terms"][term], cmp[nominal]["terms"][term]
    p_r, p_n = a["bad_tail_p95"], b["bad_tail_p95"]
    better = (p_r < p_n) if a["sense"] == "minimised" else (p_r > p_n)
    tail = "95th percentile" if a["sense"] == "minimised" else "5th percentile"
    s = [
        f"`{term}` ({a['sense']}): the {tail} on the independent sample is "
        f"{p_r:.6g} for the robust design against {p_n:.6g} for the nominal one "
        f"({_pct(p_r, p_n):+.2f} %), " + ("an improvement." if better else "no improvement.")
    ]
    n_r, n_n = a["nominal"], b["nominal"]
    s.append(
        f"At the nominal point (the drawing, no tolerances) `{term}` is {n_r:.6g} (robust) "
        f"against {n_n:.6g} (nominal), {_pct(n_r, n_n):+.2f} %."
    )
    return s


def report_markdown(summary: dict) -> str:
    """The report.md of a robust-against-nominal comparison (`write_outputs` writes it):
    the verdict, the quantiles on the independent sample and the design variables, every
    sentence computed from `summary`."""
    cmp = summary["comparison"]
    names = list(next(iter(cmp.values()))["terms"])
    lines = [
        "# Robust against nominal design",
        "",
        f"Study: {summary['study']}. Tolerances: the default Monte Carlo spreads "
        f"({', '.join(summary['spreads'])}). Robust objective: {summary['robust_objective']}.",
        f"Optimisation: {summary['optimisation_samples']} parts per step (seed "
        f"{summary['optimisation_seed']}); judged on an independent sample of "
        f"{summary['evaluation_samples']} parts (seed {summary['evaluation_seed']}). "
        f"Wall time {summary['wall_s']:.0f} s.",
        "",
        "## Verdict",
        "",
    ]
    sc = summary.get("scores")
    if sc:
        r, n = sc["robust"], sc["nominal"]
        better = r["tail"] < n["tail"]
        lines.append(
            f"- The robust objective on the independent sample (Σ wₖ/scaleₖ · CVaR_0.95 of "
            f"each term's bad tail; lower is better): {r['tail']:.5g} for the robust design "
            f"against {n['tail']:.5g} for the nominal one ({_pct(r['tail'], n['tail']):+.2f} "
            f"%), "
            + (
                "no significant difference"
                if "difference" in sc
                and sc["difference"]["low"] <= 0 <= sc["difference"]["high"]
                else ("the robust design is better" if better else "no improvement")
            )
            + (
                (
                    f" (paired difference {sc['difference']['difference']:.3g}, bootstrap 95 % "
                    f"interval {sc['difference']['low']:.3g} to {sc['difference']['high']:.3g}: "
                    + (
                        "significant)."
                        if sc["difference"]["low"] > 0 or sc["difference"]["high"] < 0
                        else "not significant on this sample)."
                    )
                )
                if "difference" in sc
                else "."
            )
        )
        lines.append(
            f"- The nominal objective at the nominal point (the drawing): {r['nominal']:.5g} "
            f"(robust) against {n['nominal']:.5g} (nominal), "
            f"{_pct(r['nominal'], n['nominal']):+.2f} %: the price of robustness at the "
            "drawing." if r["nominal"] >= n["nominal"] else
            f"- The nominal objective at the nominal point (the drawing): {r['nominal']:.5g} "
            f"(robust) against {n['nominal']:.5g} (nominal): the robust design is also "
            "better at the drawing, so the nominal optimisation had not converged."
        )
    for t in summary["headline_terms"]:
        lines += [f"- {s}" for s in verdict_sentences(cmp, t)]
        ci = summary.get("paired_differences", {}).get(t)
        if ci:
            lines.append(
                f"  Paired difference of that percentile, robust − nominal, on the same parts: "
                f"{ci['difference']:.4g} (bootstrap 95 % interval {ci['low']:.4g} to "
                f"{ci['high']:.4g}; " + (
                    "the interval excludes 0)." if ci["low"] > 0 or ci["high"] < 0
                    else "the interval contains 0: not significant on this sample)."
                )
            )
    spread = {
        t: _pct(cmp["robust"]["terms"][t]["std"], cmp["nominal"]["terms"][t]["std"])
        for t in summary["headline_terms"]
    }
    widest = max(spread, key=lambda t: abs(spread[t]))
    alike = abs(spread[widest]) < 5.0
    lines.append(
        "- The robust design's standard deviation of each headline term over the parts differs "
        "from the nominal one's by "
        + ", ".join(f"{spread[t]:+.1f} % (`{t}`)" for t in spread)
        + (
            f". With spreads this alike (at most {abs(spread[widest]):.1f} %, `{widest}`), a "
            "term's bad tail moves with its nominal value, and the robust optimum can only "
            "trade one term's tail against another's: the gain is small."
            if alike
            else f": the design changes the spread (most for `{widest}`), so tails and "
            "nominal values can move apart."
        )
    )
    for k, p_r in cmp["robust"]["chance"].items():
        p_n = cmp["nominal"]["chance"][k]
        lines.append(f"- {k}: {100 * p_r:.3g} % (robust) against {100 * p_n:.3g} % (nominal).")
    lines += [
        "",
        "## Quantiles on the independent sample",
        "",
        "| term | design | nominal point | mean | std | q50 | q90 | q95 | q99 "
        "| bad-tail CVaR 95 % |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for t in names:
        for d in cmp:
            s = cmp[d]["terms"][t]
            lines.append(
                f"| {t} | {d} | {s['nominal']:.5g} | {s['mean']:.5g} | {s['std']:.3g} | "
                f"{s['q50']:.5g} | {s['q90']:.5g} | {s['q95']:.5g} | {s['q99']:.5g} | "
                f"{s['bad_tail_cvar95']:.5g} |"
            )
    lines += ["", "## Design variables", "", "| variable | " + " | ".join(cmp) + " |"]
    lines.append("|---|" + "---|" * len(cmp))
    for k in summary["design_variables"]:
        lines.append(
            f"| {k} | " + " | ".join(f"{summary['design_variables'][k][d]}" for d in cmp) + " |"
        )
    lines += ["", "Histograms: `histograms.png`.", ""]
    return "\n".join(lines)


def write_histograms(out: Path, samples: dict, names) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = len(names)
    fig, axs = plt.subplots(1, k, figsize=(4 * k, 3.2))
    axs = np.atleast_1d(axs)
    for j, t in enumerate(names):
        lo = min(float(np.min(V[:, j])) for V in samples.values())
        hi = max(float(np.max(V[:, j])) for V in samples.values())
        bins = np.linspace(lo, hi if hi > lo else lo + 1e-12, 60)
        for d, V in samples.items():
            axs[j].hist(V[:, j], bins=bins, alpha=0.55, label=d, density=True)
            axs[j].axvline(np.quantile(V[:, j], 0.95), ls="--", lw=0.8)
        axs[j].set_title(t)
    axs[0].legend(fontsize=8)
    fig.tight_layout()
    p = out / "histograms.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p.name


def write_outputs(out: Path, summary: dict, samples: dict) -> None:
    """Write a robust-against-nominal comparison into `out`: the term histograms
    (`histograms.png`), the evaluation samples (`evaluation_samples.npz`), `summary.json`
    and `report.md`."""
    out.mkdir(parents=True, exist_ok=True)
    names = list(next(iter(summary["comparison"].values()))["terms"])
    summary["plots"] = [write_histograms(out, samples, names)]
    np.savez(out / "evaluation_samples.npz", term_names=np.asarray(names), **samples)
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=float) + "\n")
    (out / "report.md").write_text(report_markdown(summary))
