"""Regenerate the thesis-vs-coupled table of docs/model.md (F13).

Peak |ΔR| over 10 s, ω = (0.1, 1.2, 0.9) rad/s, Atlas layout, elevation 10°-80°, for the rigid
(rigid contact and mount) and the compliant (K = 188 208 N/m, C = 8500 N s/m) cases.
Run: `python docs/scripts/table_coupled.py` (about a minute on 2 cores).
"""

import jax

import atlasjax as aj


def peak(elevation_deg, model, rigid):
    kw = dict(rigid_contact=True, rigid_mount=True) if rigid else dict(contact_damping=8500.0)
    p = aj.thesis_atlas_params(float(elevation_deg), vibration_model=model, **kw)
    run = jax.jit(
        lambda q: aj.simulate(
            q,
            aj.constant_speed_drive([0.1, 1.2, 0.9]),
            10.0,
            dt=1e-3,
            substeps=10,
            save_history=False,
        )
    )
    return float(run(p).peak_displacement_m) * 1e3


def main():
    print(
        "| elevation | rigid: thesis (vector sum) [mm] | rigid: coupled [mm] | change "
        "| compliant: thesis [mm] | compliant: coupled [mm] | change |"
    )
    print("|---|---|---|---|---|---|---|")
    for el in (10, 20, 30, 40, 50, 60, 70, 80):
        a, b = peak(el, "thesis", True), peak(el, "coupled", True)
        c, d = peak(el, "thesis", False), peak(el, "coupled", False)
        print(
            f"| {el}° | {a:.3f} | {b:.3f} | {100 * (b / a - 1):+.1f} % | {c:.3f} | {d:.3f} "
            f"| {100 * (d / c - 1):+.1f} % |"
        )


if __name__ == "__main__":
    main()
