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
    for t in summary["headline_terms"]:
        lines += [f"- {s}" for s in verdict_sentences(cmp, t)]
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
    out.mkdir(parents=True, exist_ok=True)
    names = list(next(iter(summary["comparison"].values()))["terms"])
    summary["plots"] = [write_histograms(out, samples, names)]
    np.savez(out / "evaluation_samples.npz", term_names=np.asarray(names), **samples)
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=float) + "\n")
    (out / "report.md").write_text(report_markdown(summary))
