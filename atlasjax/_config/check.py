"""The estimate of a configured `simulate` run, refused when out of reach (nothing is
compiled). `atlasjax config check`, which checks a file for every command, is
`atlasjax/_check_case.py`: it joins the schema to the studies."""

from __future__ import annotations

from .._limits import check_reachable, estimate, roller_pass


def simulation_checks(config, where: str = "run") -> dict:
    """The estimate of a `simulate` run of `config` (refused when out of reach) and its
    roller-pass resolution (speed drives; torque drives are checked after the run)."""
    rs = config.run
    est = estimate(rs.t_end_s, rs.dt_s, rs.substeps, config.params.num_wheels)
    check_reachable(est, where)
    if config.drive.mode == "speed":
        rp = roller_pass(config.drive.wheel.values, config.params.shape.num_rollers, rs.dt_s)
        est["roller_pass"] = rp
        if rp["status"]:
            est["message"] += f"; {rp['message']}"
    return est
