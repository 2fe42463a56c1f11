"""Plotting helpers for the CLI (matplotlib, Agg backend, no pyplot global state).

Each `plot_*` function returns a `matplotlib.figure.Figure`; `save_figure` writes it.
Figures are built with the object-oriented API (`Figure`), so they never open windows,
never leak between calls and are safe in tests. Axes carry units; titles cite the thesis
figure a case reproduces ("cf. thesis Fig. 3.3") when the caller passes one.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

_COMPONENT_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
#: Length of the magnified window of the displacement plots (the thesis' Figs. 3.6-3.13
#: show a magnification of the first 1.5 s).
ZOOM_S = 1.5


def save_figure(fig: Figure, path, *, dpi: int = 120) -> Path:
    """Write `fig` to `path` (format from the suffix, PNG by default) and return the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=dpi, bbox_inches="tight")
    return p


def _title(text: str, figure_ref: str | None, label: str | None) -> str:
    t = text if not figure_ref else f"{text} (cf. thesis {figure_ref})"
    return f"{t}\n{label}" if label else t


def time_series_figure(
    t,
    series: dict,
    *,
    ylabel: str,
    title: str,
    xlabel: str = "t [s]",
    scale: float = 1.0,
    figsize=(8.0, 4.5),
) -> Figure:
    """One axes with one line per entry of `series` (label → values), values × `scale`."""
    fig = Figure(figsize=figsize)
    ax = fig.add_subplot(1, 1, 1)
    t = np.asarray(t)
    for (label, y), c in zip(series.items(), _COMPONENT_COLOURS * 4):
        ax.plot(t, np.asarray(y) * scale, label=label, color=c, lw=1.2)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=9)
    fig.tight_layout()
    return fig


def plot_omega(t, Omega, *, figure_ref=None, label=None) -> Figure:
    """Sphere angular velocity Ω(t) [rad/s], inertial components (thesis Fig. 3.3)."""
    Om = np.asarray(Omega)
    return time_series_figure(
        t,
        {rf"$\Omega_{c}$": Om[:, i] for i, c in enumerate("xyz")},
        ylabel=r"$\Omega$ [rad/s]",
        title=_title(r"Sphere angular velocity $\Omega(t)$", figure_ref, label),
    )


def plot_quaternion(t, q, *, figure_ref=None, label=None) -> Figure:
    """Attitude quaternion q(t) = (w, x, y, z), dimensionless (eq. 2.21, thesis Fig. 3.4)."""
    q = np.asarray(q)
    return time_series_figure(
        t,
        {f"$q_{c}$": q[:, i] for i, c in enumerate("wxyz")},
        ylabel="q [-]",
        title=_title("Attitude quaternion q(t)", figure_ref, label),
    )


def plot_platform(t, R_l, *, figure_ref=None, label=None) -> Figure:
    """Linear platform position R_l(t) [m] (eq. 3.38, thesis Fig. 3.5)."""
    R = np.asarray(R_l)
    return time_series_figure(
        t,
        {f"$R_{{l,{c}}}$": R[:, i] for i, c in enumerate("xyz")},
        ylabel=r"$R_l$ [m]",
        title=_title(r"Linear platform position $\vec R_l(t)$", figure_ref, label),
    )


def _displacement_axes(ax, t, d, sub, scale):
    """x, y, z and magnitude of ΔR (sub = "") or of its elastic part (sub = "el")."""
    for i, c in enumerate("xyz"):
        label = rf"$\Delta R_{{{sub + ',' if sub else ''}{c}}}$"
        ax.plot(t, d[:, i] * scale, color=_COMPONENT_COLOURS[i], lw=1.0, label=label)
    norm = rf"$|\Delta \vec R_{{{sub}}}|$" if sub else r"$|\Delta \vec R|$"
    ax.plot(t, np.linalg.norm(d, axis=1) * scale, color="k", lw=1.2, label=norm)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncol=4)


def plot_displacement(t, dR, dR_elastic, *, figure_ref=None, label=None) -> Figure:
    """Sphere-centre displacement ΔR(t) relative to the platform [mm], x/y/z and magnitude,
    with its elastic part (Δ + δ, docs/model.md F7) below; a magnified view of the first
    `ZOOM_S` s is added for runs longer than twice that (as in thesis Figs. 3.6-3.13)."""
    t = np.asarray(t)
    dR = np.asarray(dR)
    el = np.asarray(dR_elastic)
    zoom = t[-1] > 2 * ZOOM_S
    rows = 3 if zoom else 2
    fig = Figure(figsize=(8.0, 2.8 * rows + 0.6))
    axes = [fig.add_subplot(rows, 1, i + 1) for i in range(rows)]
    mm = 1e3
    _displacement_axes(axes[0], t, dR, "", mm)
    axes[0].set_ylabel(r"$\Delta R$ [mm]")
    axes[0].set_title(
        _title(r"Sphere-centre displacement $\Delta\vec R(t)$ (total)", figure_ref, label),
        fontsize=10,
    )
    _displacement_axes(axes[1], t, el, "el", mm)
    axes[1].set_ylabel(r"elastic part [mm]")
    axes[1].set_title(r"Elastic part $\Delta\vec R - \Delta\vec R_{rigid}$", fontsize=10)
    if zoom:
        k = t <= ZOOM_S
        _displacement_axes(axes[2], t[k], dR[k], "", mm)
        axes[2].set_ylabel(r"$\Delta R$ [mm]")
        axes[2].set_title(f"Total displacement, first {ZOOM_S:g} s (magnified)", fontsize=10)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def captions(figure_refs: dict | None = None, label: str | None = None) -> dict:
    """Captions of the four simulation plots, keyed by file name."""
    refs = figure_refs or {}

    def cf(key):
        return f" Cf. thesis {refs[key]}." if key in refs else ""

    suffix = f" Case: {label}." if label else ""
    return {
        "omega.png": "Sphere angular velocity Ω(t) [rad/s], inertial x, y, z components."
        + cf("omega")
        + suffix,
        "quaternion.png": "Attitude quaternion q(t) = (w, x, y, z) (eq. 2.21); unit norm."
        + cf("quaternion")
        + suffix,
        "platform.png": "Linear platform position R_l(t) [m] driven by the platform force P "
        "(eq. 3.38)." + cf("platform") + suffix,
        "displacement.png": "Sphere-centre displacement ΔR(t) relative to the platform [mm] "
        "(x, y, z and magnitude) and its elastic part ΔR − ΔR_rigid (contact and mount "
        "deflections, docs/model.md F7)." + cf("displacement") + suffix,
    }


def write_simulation_plots(out_dir, traj, *, figure_refs=None, label=None) -> dict:
    """Write omega.png, quaternion.png, platform.png and displacement.png from a
    `Trajectory`; return {file name: caption}."""
    refs = figure_refs or {}
    out = Path(out_dir)
    t = np.asarray(traj.ts)
    figs = {
        "omega.png": plot_omega(t, traj.Omega, figure_ref=refs.get("omega"), label=label),
        "quaternion.png": plot_quaternion(
            t, traj.q, figure_ref=refs.get("quaternion"), label=label
        ),
        "platform.png": plot_platform(
            t, traj.platform_position, figure_ref=refs.get("platform"), label=label
        ),
        "displacement.png": plot_displacement(
            t,
            traj.displacement,
            traj.elastic_displacement,
            figure_ref=refs.get("displacement"),
            label=label,
        ),
    }
    for name, fig in figs.items():
        save_figure(fig, out / name)
    return captions(refs, label)
