"""The saved history of a simulation as named columns (units in the names), written as
CSV and NPZ."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def timeseries_columns(traj, num_wheels: int) -> dict:
    """The saved history as named 1-D columns (unit suffixes), in CSV order."""
    cols = {"t_s": np.asarray(traj.ts)}

    def vec(prefix, arr, comps, unit):
        a = np.asarray(arr)
        for i, c in enumerate(comps):
            cols[f"{prefix}_{c}{unit}"] = a[:, i]

    def per_wheel(prefix, arr, unit):
        a = np.asarray(arr)
        for i in range(num_wheels):
            cols[f"{prefix}_{i + 1}{unit}"] = a[:, i]

    vec("Omega", traj.Omega, "xyz", "_rad_s")
    vec("Omega_rolling", traj.Omega_rolling, "xyz", "_rad_s")
    kin = np.linalg.norm(np.asarray(traj.Omega), axis=1)
    dev = np.linalg.norm(np.asarray(traj.Omega_rolling) - np.asarray(traj.Omega), axis=1)
    cols["rate_ripple_percent"] = np.where(kin > 0, 100.0 * dev / np.where(kin > 0, kin, 1), 0.0)
    vec("q", traj.q, "wxyz", "")
    vec("R_l", traj.platform_position, "xyz", "_m")
    vec("V_l", traj.platform_velocity, "xyz", "_m_s")
    vec("dR", traj.displacement, "xyz", "_m")
    cols["dR_norm_m"] = np.linalg.norm(np.asarray(traj.displacement), axis=1)
    vec("dR_elastic", traj.elastic_displacement, "xyz", "_m")
    cols["dR_elastic_norm_m"] = np.linalg.norm(np.asarray(traj.elastic_displacement), axis=1)
    per_wheel("theta", traj.wheel_angles, "_rad")
    per_wheel("omega", traj.wheel_speeds, "_rad_s")
    per_wheel("N", traj.normal_forces, "_n")
    per_wheel("traction", traj.traction, "_n")
    per_wheel("slip_margin", traj.slip_margin, "_n")
    return cols


def write_timeseries(out: Path, cols: dict) -> tuple[Path, Path]:
    names = list(cols)
    data = np.column_stack([cols[k] for k in names])
    csv = out / "timeseries.csv"
    np.savetxt(csv, data, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
    npz = out / "timeseries.npz"
    np.savez(npz, **cols)
    return csv, npz
