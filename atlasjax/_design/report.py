"""The design sheet's `report.md`, written from the run's numbers only (summary.json):
no sentence is typed with a figure in it."""

from __future__ import annotations


def _g(x, digits=4) -> str:
    return "-" if x is None else f"{x:.{digits}g}"


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.3g} %"


def _share(s: dict) -> str:
    """`c of n (p %; 95 % interval [lo, hi])`."""
    return (
        f"{s['count']} of {s['samples']} ({_pct(s['share'])}; {s['confidence']:.0%} "
        f"Clopper–Pearson interval [{_pct(s['low'])}, {_pct(s['high'])}])"
    )


def report_markdown(summary: dict) -> str:
    """The report of a design run (`_design_case.summary_dict`)."""
    sp = summary["spec"]
    cands = summary["candidates"]
    chosen = next(c for c in cands if c["label"] == summary["chosen"])
    t = sp["slip_probability_max"]
    conf = sp["confidence"]
    L = [f"# Design sheet: {summary['title']}", ""]
    L += [
        "## The specification",
        "",
        f"- Sphere of radius {_g(sp['sphere_radius_m'])} m on wheels of radius "
        f"{_g(sp['wheel_radius_m'])} m, nominal friction {_g(sp['friction'])}; payload "
        f"{_g(sp['payload_mass_kg'])} kg and {_g(sp['payload_inertia_kg_m2'])} kg m², its "
        f"centre of mass within {_g(sp['com_offset_max_m'])} m of the sphere centre.",
        f"- Motion envelope: {_g(sp['speed_rad_s'])} rad/s and {_g(sp['acceleration_rad_s2'])} "
        f"rad/s² about every direction, {sp['load_cases']} quasi-static load cases.",
        f"- Requirement: P(slip) ≤ {_pct(t)} for the built parts, sized at {conf:.0%} "
        "confidence"
        + (
            f"; motor torque ≤ {_g(sp['motor_torque_max_n_m'])} N m"
            if sp["motor_torque_max_n_m"] is not None
            else ""
        )
        + (
            f"; motor speed ≤ {_g(sp['motor_speed_max_rad_s'])} rad/s"
            if sp["motor_speed_max_rad_s"] is not None
            else ""
        )
        + (
            f"; worst-phase vibration peak ≤ {_g(sp['vibration_peak_max_m'])} m"
            + (
                f" for all but {_pct(sp['vibration_probability_max'])} of the built parts"
                if sp.get("vibration_probability_max") is not None
                else " (nominal part)"
            )
            if sp.get("vibration_peak_max_m") is not None
            else ""
        )
        + ".",
        "- Workshop tolerances (`[montecarlo.parameters]`): "
        + ", ".join(f"`{k}`" for k in sp["tolerances"])
        + ".",
        "",
    ]
    sz, ver = chosen["sizing"], chosen["verification"]
    L += [
        "## The chosen design",
        "",
        f"**{chosen['label']}**, " + _layout_sentence(chosen, sp["rank_by"]) + " It ranked "
        f"first by {sp['rank_by']} among the candidates that meet every requirement.",
        "",
        "| wheel | azimuth [deg] | latitude [deg] | tilt [deg] |",
        "|---|---|---|---|",
        *(
            f"| {i} | {_g(w['azimuth_deg'], 5)} | {_g(w['latitude_deg'], 5)} | "
            f"{_g(w['tilt_deg'], 4)} |"
            for i, w in enumerate(chosen["wheels"])
        ),
        "",
        f"- **Preload**: {_g(chosen['preload_n'], 6)} N along "
        f"({', '.join(_g(x if abs(x) > 1e-12 else 0.0, 3) for x in chosen['preload_direction'])})"
        f". It is the critical preload of rank {sz['rank']} among {sz['samples']} parts (seed "
        f"{sz['seed']}), the distribution-free {conf:.0%} upper bound on their "
        f"{sz['quantile_level']:.4g}-quantile (the empirical quantile is "
        f"{_g(chosen['critical_preload_n']['quantile_estimate'], 6)} N).",
        f"- **Motor torque**: {_g(chosen['motor_torque_n_m'], 6)} N m per wheel at that "
        "preload, the same order statistic of the parts' largest wheel torques over the "
        f"envelope; **wheel speed** {_g(chosen['wheel_speed_rad_s'], 6)} rad/s.",
        f"- On the sizing parts {_share(sz['slip'])} slip (optimistic: the preload was "
        "chosen on them; the independent check below is the honest measure).",
        f"- **Independent check** ({ver['samples']} parts, seed {ver['seed']}): "
        f"{_share(ver['slip'])} slip; {_share(ver['torque_exceeded'])} need more than the "
        "design torque; "
        f"{_share(ver['slip_or_torque_exceeded'])} do either (each requirement is sized at "
        "its own probability)"
        + (
            f"; {_share(ver['torque_over_motor_limit'])} more than the motor's limit"
            if "torque_over_motor_limit" in ver
            else ""
        )
        + (
            f"; {_share(ver['speed_over_motor_limit'])} a wheel speed above it"
            if "speed_over_motor_limit" in ver
            else ""
        )
        + ".",
    ]
    if "normal_force_ripple_n" in chosen:
        L.append(
            "- **Roller-gap ripple**: the slip test also survives each wheel's worst-phase "
            "normal-force drop of the nominal design at the envelope's speeds, "
            f"{', '.join(_g(x) for x in chosen['normal_force_ripple_n'])} N."
        )
    if "vibration_peak_m" in chosen:
        L.append(
            "- **Vibration**: the design's worst-phase steady-state peak at the envelope's "
            f"speeds is {_g(chosen['vibration_peak_m'])} m (nominal part)."
        )
    if "vibration_parts" in chosen:
        vp = chosen["vibration_parts"]
        sz_v, ck = vp["sizing"], vp["verification"]
        L.append(
            f"- **Vibration of the built parts**: over {vp['samples']} parts (seed "
            f"{sz_v['seed']}) the {vp['quantile_level']:.4g}-quantile of the worst-phase peak "
            f"is {_g(sz_v['peak_m']['estimate'])} m, bounded at {vp['confidence']:.0%} "
            f"confidence by {_g(sz_v['peak_m']['upper'])} m ≤ "
            f"{_g(sp['vibration_peak_max_m'])} m; on {ck['above_max']['samples']} independent "
            f"parts (seed {ck['seed']}) {_share(ck['above_max'])} exceed it, against the "
            f"allowed {_pct(sp['vibration_probability_max'])}."
        )
    v = ver["slip"]
    if v["high"] <= t:
        verdict = (
            f"The check's interval lies at or below the required {_pct(t)}: it shows "
            f"P(slip) ≤ {_pct(t)} at {conf:.0%} confidence on its own."
        )
    elif v["low"] <= t:
        verdict = (
            f"The check's estimate {_pct(v['share'])} is "
            f"{'below' if v['share'] <= t else 'above'} the required {_pct(t)}, and its "
            f"interval reaches {_pct(t)}: the check agrees with the sizing, whose order "
            f"statistic carries the {conf:.0%} confidence."
        )
    else:
        verdict = (
            f"The check's whole interval lies above the required {_pct(t)}: the design "
            "misses the requirement."
        )
    L += [f"- {verdict}", ""]
    nom = chosen["nominal"]
    pr = summary["price"]
    L += ["## The price of the requirement", ""]
    if nom.get("preload_n") is not None and "nominal_slip" in ver:
        L += [
            f"The nominal design (the drawing's part, no tolerances) needs a preload of "
            f"{_g(nom['preload_n'], 6)} N and {_g(nom['motor_torque_n_m'], 6)} N m per wheel. "
            f"On the independent parts {_share(ver['nominal_slip'])} of its parts slip, and "
            f"{_share(ver['nominal_torque_exceeded'])} need more torque than it gives.",
            "",
            f"P(slip) ≤ {_pct(t)} costs {_g(pr.get('preload_n'), 4)} N more preload"
            + (f" ({_g(pr['preload_ratio'], 4)}× the nominal)" if pr.get("preload_ratio") else "")
            + f" and {_g(pr.get('motor_torque_n_m'), 4)} N m more motor torque per wheel"
            + (
                f" ({_g(pr['motor_torque_ratio'], 4)}× the nominal)."
                if pr.get("motor_torque_ratio")
                else "."
            ),
            "",
        ]
    L += [
        "## Every candidate",
        "",
        "| candidate | layout | preload [N] | motor torque [N m] | wheel speed [rad/s] | "
        "nominal preload [N] | P(slip), check | meets the spec |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in cands:
        v = c.get("verification", {}).get("slip")
        pslip = "-" if v is None else f"{_pct(v['share'])} [{_pct(v['low'])}, {_pct(v['high'])}]"
        why = {
            "preload": "no preload holds",
            "torque": "motor torque",
            "speed": "motor speed",
            "vibration": "vibration peak",
        }
        L.append(
            f"| {c['label']} | {_layout_cell(c)} | {_g(c.get('preload_n'), 6)} | "
            f"{_g(c.get('motor_torque_n_m'), 6)} | {_g(c.get('wheel_speed_rad_s'), 5)} | "
            f"{_g(c['nominal'].get('preload_n'), 6)} | {pslip} | "
            f"{'yes' if c['feasible'] else 'no: ' + why.get(c['reason'], str(c['reason']))} |"
        )
    L += [
        "",
        "The method, its statistics and its assumptions (quasi-static envelope, static "
        "normal forces, worst-case centre of mass) are in docs/design.md.",
        "",
    ]
    return "\n".join(L)


def _layout_cell(c) -> str:
    if c.get("layout") == "optimized":
        return "optimised"
    return f"ring at {_g(c['latitude_deg'])}°"


def _layout_sentence(c, rank_by) -> str:
    """How the chosen candidate's layout came about, from its numbers."""
    key = "motor_torque_n_m" if rank_by == "torque" else "preload_n"
    unit = "N m" if rank_by == "torque" else "N"
    opt = c.get("optimizer")
    if c.get("layout") == "optimized":
        r = c["ring"]
        best = "the ring" if opt["best_start"] == 0 else "another start"
        return (
            f"at the layout the optimiser found ({opt['reason']} after {opt['steps']} steps, "
            f"{opt['num_starts']} starts, best from {best}): "
            f"its parts' motor-torque tail {_g(opt['loss_ring_n_m'], 4)} → "
            f"{_g(opt['loss_optimum_n_m'], 4)} N m. Sized, it needs {rank_by} "
            f"{_g(c[key], 6)} {unit} against the isotropic ring's {_g(r[key], 6)} {unit}, so "
            f"it was kept (condition number of J {_g(c['condition_number'], 6)})."
        )
    text = (
        f"equally spaced at latitude {_g(c['latitude_deg'])}° (the isotropic ring: condition "
        f"number of J {_g(c['condition_number'], 6)}; the optimum of the optimiser's isotropy "
        "term for equally spaced wheels, docs/design.md)."
    )
    if opt is not None:
        o = c["optimized"]
        text += (
            f" The optimiser's layout ({opt['reason']} after {opt['steps']} steps) lowered "
            f"its parts' motor-torque tail {_g(opt['loss_ring_n_m'], 4)} → "
            f"{_g(opt['loss_optimum_n_m'], 4)} N m, but sized it needs {rank_by} "
            f"{_g(o.get(key), 6)} {unit} against the ring's {_g(c[key], 6)} {unit}, so the "
            "ring was kept."
        )
    return text
