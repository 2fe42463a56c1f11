"""Comparison metrics and verdict sentences (computed from the numbers of the same run)."""

from __future__ import annotations

import numpy as np

#: Targets for the default (geometric) profile.
TARGETS = {
    "mean_rate_error_pct": 0.5,  # MuJoCo's mean sphere rate against J ω
    "peak_displacement_error_pct": 3.0,  # max |ΔR| of atlasjax against MuJoCo
    "p2p_displacement_error_pct": 3.0,  # worst axis
}


def rate_metrics(omega: np.ndarray, omega_kin: np.ndarray) -> dict:
    """Mean rate against J ω and the ripple of a rate trace (T, 3) [rad/s].

    `mean_rate_error_pct` = 100 |mean Ω − mean J ω| / |mean J ω|;
    `ripple_rms_pct` = 100 rms_t |Ω − mean Ω| / |J ω|;
    `ripple_p2p_pct` = 100 (max_t − min_t |Ω|) / |J ω|."""
    ref = np.mean(omega_kin, 0)
    s = float(np.linalg.norm(ref))
    mean = np.mean(omega, 0)
    dev = np.linalg.norm(omega - mean, axis=1)
    mag = np.linalg.norm(omega, axis=1)
    return {
        "mean_rate_rad_s": mean,
        "kinematic_rate_rad_s": ref,
        "mean_rate_error_pct": 100.0 * float(np.linalg.norm(mean - ref)) / s,
        "ripple_rms_pct": 100.0 * float(np.sqrt(np.mean(dev**2))) / s,
        "ripple_p2p_pct": 100.0 * float(np.ptp(mag)) / s,
    }


def displacement_metrics(x: np.ndarray) -> dict:
    """Per-axis peak |ΔR_k| and peak-to-peak, and the peak of |ΔR| [m] of a trace (T, 3)."""
    return {
        "peak_axis_m": np.max(np.abs(x), 0),
        "p2p_axis_m": np.ptp(x, 0),
        "peak_m": float(np.max(np.linalg.norm(x, axis=1))),
    }


#: the worst-axis peak-to-peak judges the axes whose MuJoCo peak-to-peak is at least this
#: share of the largest axis': a motion that is essentially planar (roll of the three-wheel
#: Atlas: x and z) leaves MuJoCo a few micrometres of facet and contact noise on its third
#: axis, whose relative error says nothing about the model (every axis of the rigid cases
#: is above it)
SIGNIFICANT_AXIS_SHARE = 0.1


def compare(mj_t, mj_x, aj_t, aj_x) -> dict:
    """atlasjax against MuJoCo: relative errors [%] of the displacement figures and the RMS
    difference of the traces [m] (atlasjax interpolated onto MuJoCo's times). The worst-axis
    peak-to-peak error is the largest in magnitude over the axes in `p2p_axes_judged`
    (MuJoCo's peak-to-peak ≥ `SIGNIFICANT_AXIS_SHARE` of its largest); every axis' error is
    in `p2p_axis_error_pct`."""
    m, a = displacement_metrics(mj_x), displacement_metrics(aj_x)
    xi = np.stack([np.interp(mj_t, aj_t, aj_x[:, k]) for k in range(3)], -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        p2p_err = 100.0 * (a["p2p_axis_m"] - m["p2p_axis_m"]) / m["p2p_axis_m"]
    judged = m["p2p_axis_m"] >= SIGNIFICANT_AXIS_SHARE * np.max(m["p2p_axis_m"])
    worst = np.where(judged, np.abs(p2p_err), -1.0)
    return {
        "peak_error_pct": 100.0 * (a["peak_m"] - m["peak_m"]) / m["peak_m"],
        "peak_axis_error_pct": 100.0 * (a["peak_axis_m"] - m["peak_axis_m"]) / m["peak_axis_m"],
        "p2p_axis_error_pct": p2p_err,
        "p2p_axes_judged": judged,
        "p2p_worst_error_pct": float(p2p_err[np.argmax(worst)]),
        "rms_difference_m": np.sqrt(np.mean((xi - mj_x) ** 2, 0)),
        "peak_to_peak_ratio": a["p2p_axis_m"] / m["p2p_axis_m"],
    }


def verdict(what: str, value: float, target: float, unit: str = "%") -> tuple[bool, str]:
    """`(passed, sentence)`: |value| ≤ target, stated with the number itself."""
    ok = bool(np.isfinite(value) and abs(value) <= target)
    word = "meets" if ok else "does NOT meet"
    return ok, f"{what}: {value:+.3g} {unit}, which {word} the target |·| ≤ {target:g} {unit}."


def spectrum(t: np.ndarray, x: np.ndarray):
    """One-sided amplitude spectrum of each column of x (mean removed): `(f [Hz], A [m])`."""
    dt = float(np.mean(np.diff(t)))
    y = x - np.mean(x, 0)
    n = y.shape[0]
    A = 2.0 * np.abs(np.fft.rfft(y, axis=0)) / n
    return np.fft.rfftfreq(n, dt), A
