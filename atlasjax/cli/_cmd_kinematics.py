"""`atlasjax kinematics`: Jacobian, singularity and slip report of a layout."""

from __future__ import annotations

import math

import numpy as np

from .._config.layout import load_toml, preset_layout
from .._config.platform import resolve
from .._errors import ConfigError
from .._kinematics_report import kinematics_report
from ._output import dump_json, format_matrix, parse_float_list


def register(sub):
    p = sub.add_parser(
        "kinematics",
        help="Jacobian, singularity and slip report of a wheel layout",
        description="Kinematics of a sphere driven by omnidirectional wheels (thesis ch. 2). "
        "Without arguments: the Atlas layout at 40° elevation with standard wheels.",
    )
    p.add_argument(
        "--preset",
        default=None,
        help="orthogonal | atlas | collinear | orthogonal6 | atlas_demonstrator (default atlas)",
    )
    p.add_argument(
        "--elevation",
        type=float,
        default=None,
        metavar="DEG",
        help="Atlas elevation angle θ [deg] (eq. 2.44)",
    )
    p.add_argument(
        "--roller-angle",
        type=float,
        default=None,
        metavar="DEG",
        help="roller angle α [deg]: 90 standard, 45 Mecanum (eq. 2.113)",
    )
    p.add_argument(
        "--wheel-speeds",
        default=None,
        metavar="W1,W2,...",
        help="wheel speeds ω [rad/s] for Ω, slip and ξ",
    )
    p.add_argument(
        "--config",
        "--layout",
        dest="layout",
        default=None,
        metavar="FILE.toml",
        help="config or layout file (schema: docs/config.md; its [layout]/[[wheel]] tables, "
        "and its [drive] constant speeds unless --wheel-speeds)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args) -> int:
    if args.layout is not None:
        if args.preset or args.elevation is not None or args.roller_angle is not None:
            raise ConfigError("give either --layout or --preset/--elevation/--roller-angle.")
        raw = load_toml(args.layout)
        layout = resolve(raw, source=args.layout).layout
        drive = raw.get("drive", {})
    else:
        name = args.preset or "atlas"
        elev = args.elevation
        if elev is None and name in ("atlas", "atlas_demonstrator"):
            elev = 40.0
        layout = preset_layout(name, elevation_deg=elev, roller_angle_deg=args.roller_angle)
    speeds = None
    if args.layout is not None and args.wheel_speeds is None and "constant" in drive:
        if drive.get("mode", "speed") == "speed":
            speeds = [float(v) for v in drive["constant"]]
    if args.wheel_speeds is not None:
        speeds = parse_float_list(args.wheel_speeds, "--wheel-speeds")
        if len(speeds) != layout.num_wheels:
            raise ConfigError(
                f"`--wheel-speeds` needs {layout.num_wheels} values (one per "
                f"wheel), got {len(speeds)}."
            )
    rep = kinematics_report(layout, speeds)
    if args.json:
        print(dump_json(rep))
        return 0
    print(
        f"layout: {layout.num_wheels} wheels, R = {float(layout.sphere_radius):g} m, "
        f"races: {', '.join(layout.race_types)}"
    )
    print(format_matrix("Jacobian J (Omega = J omega)", rep["jacobian"]))
    print(format_matrix("inverse Jacobian J^-1", rep["inverse_jacobian"]))
    sv = np.asarray(rep["singular_values"])
    print(f"singular values: {', '.join(f'{v:.6g}' for v in sv)}")
    cn = float(rep["condition_number"])
    print(f"condition number: {cn:.6g}" if math.isfinite(cn) else "condition number: inf")
    print(
        f"no-slip condition: {'satisfied' if rep['no_slip_condition'] else 'VIOLATED'} "
        f"({rep['status_message']})"
    )
    if speeds is not None:
        print(
            format_matrix("sphere angular velocity Omega [rad/s]", rep["sphere_angular_velocity"])
        )
        print(format_matrix("slip ratios S_i", rep["slip_ratios"]))
        print(f"slip indicator S: {float(rep['slip_indicator']):.6g}")
        print(f"transfer ratio iota: {float(rep['transmission_ratio']):.6g}")
        print(f"transmission effectiveness xi: {float(rep['transmission_effectiveness']):.6g}")
    return 0
