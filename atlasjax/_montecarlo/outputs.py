"""The files of a complete Monte Carlo run: samples.npz, samples.csv, summary.json,
histograms.png and scatter.png."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .._io.output import dump_json
from .study import MonteCarloResult


def write_outputs(result: MonteCarloResult, out_dir) -> dict:
    """Write samples.npz, samples.csv, summary.json, histograms.png and scatter.png."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    far, far_z = _furthest(result)
    np.savez(
        out / "samples.npz",
        index=result.index,
        status=result.status,
        sim_status=result.sim_status,
        kinematic_status=result.kinematic_status,
        variates=result.variates,
        values=result.values,
        metrics=result.metrics,
        draw_names=np.array(result.draw_names),
        parameter_names=np.array(result.parameter_names),
        metric_names=np.array(result.metric_names),
        furthest_parameter=far,
        furthest_z=far_z,
    )
    with open(out / "samples.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(
            ["index", "status", "sim_status", "kinematic_status"]
            + list(result.parameter_names)
            + list(result.metric_names)
            + ["furthest_parameter", "furthest_z"]
        )
        for i in range(len(result.index)):
            w.writerow(
                [int(result.index[i]), int(result.status[i]), int(result.sim_status[i])]
                + [int(result.kinematic_status[i])]
                + [f"{v:.17g}" for v in result.values[i]]
                + [f"{v:.17g}" for v in result.metrics[i]]
                + [result.parameter_names[far[i]] if far[i] >= 0 else "", f"{far_z[i]:.6g}"]
            )
    dump_json(result.summary, out / "summary.json")
    files = {
        "samples_npz": str(out / "samples.npz"),
        "samples_csv": str(out / "samples.csv"),
        "summary_json": str(out / "summary.json"),
    }
    files.update(plot_outputs(result, out))
    return files


def _furthest(result: MonteCarloResult):
    """(index, z) of each sample's furthest-out coordinate (−1, 0 when not computed)."""
    n = len(result.index)
    if result.furthest is None:
        return np.full(n, -1), np.zeros(n)
    return np.asarray(result.furthest), np.asarray(result.furthest_z)


def plot_outputs(result: MonteCarloResult, out: Path) -> dict:
    """Histograms of every metric and scatter plots of each metric against its most
    important parameters (matplotlib, Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = result.status == 0
    names = [
        (j, m)
        for j, m in enumerate(result.metric_names)
        if ok.sum() > 1 and np.ptp(result.metrics[ok, j]) > 0
    ]
    files = {}
    if not names:
        return files
    nominal = (result.summary.get("nominal") or {}).get("metrics", {})
    cols = 3
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False)
    for ax, (j, m) in zip(axes.flat, names):
        v = result.metrics[ok, j]
        ax.hist(v, bins=min(50, max(10, int(np.sqrt(len(v))))), color="C0", alpha=0.8)
        q = result.summary["metrics"][m]["quantiles"]
        for p, ls in (("5%", ":"), ("50%", "-"), ("95%", ":")):
            if q.get(p) is not None:
                ax.axvline(q[p], color="k", ls=ls, lw=1)
        if nominal.get(m) is not None:
            ax.axvline(nominal[m], color="C3", lw=1.5, label="nominal")
            ax.legend(fontsize=7)
        ax.set_title(m, fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(names) :]:
        ax.axis("off")
    fig.suptitle(f"Monte Carlo, {int(ok.sum())} successful samples (5/50/95 % lines)")
    fig.tight_layout()
    fig.savefig(out / "histograms.png", dpi=90)
    plt.close(fig)
    files["histograms_png"] = str(out / "histograms.png")

    top = 3
    fig, axes = plt.subplots(len(names), top, figsize=(4 * top, 2.8 * len(names)), squeeze=False)
    draw_to_param = _draw_columns(result)
    for r, (j, m) in enumerate(names):
        ranked = [row["parameter"] for row in result.summary["importance"][m]][:top]
        for c in range(top):
            ax = axes[r, c]
            if c >= len(ranked):
                ax.axis("off")
                continue
            col = draw_to_param[ranked[c]]
            ax.scatter(result.values[ok, col], result.metrics[ok, j], s=4, alpha=0.5)
            ax.set_xlabel(result.parameter_names[col], fontsize=8)
            ax.set_ylabel(m, fontsize=8)
            ax.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(out / "scatter.png", dpi=80)
    plt.close(fig)
    files["scatter_png"] = str(out / "scatter.png")
    return files


def _draw_columns(result):
    """Map each draw name to a parameter-value column (the first one for shared draws)."""
    out = {}
    for d in result.draw_names:
        if d in result.parameter_names:
            out[d] = result.parameter_names.index(d)
        else:  # shared draw of a vector parameter: its first coordinate
            out[d] = result.parameter_names.index(f"{d}[0]")
    return out
