"""Which thesis figure a simulation reproduces (the §3.2.1 cases: Figs. 3.3-3.13), for
plot titles and summaries."""

from __future__ import annotations

import math

import numpy as np

from .._presets import orthogonal

#: Thesis figures of the orthogonal rigid case by roundness η (Figs. 3.6-3.9).
RIGID_ETA_FIGURES = {0.3: "Fig. 3.6", 0.4: "Fig. 3.7", 0.4485: "Fig. 3.8", 0.6: "Fig. 3.9"}
#: Thesis figures of the orthogonal non-rigid case (K = 188 208 N/m) by contact damping.
DAMPING_FIGURES = {0.0: "Fig. 3.11", 8500.0: "Fig. 3.12", 20000.0: "Fig. 3.13"}


def _same(a, b) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == np.broadcast_shapes(a.shape, b.shape) and bool(
        np.allclose(a, b, rtol=1e-9, atol=1e-12)
    )


def _lookup(table: dict, value):
    return next((ref for key, ref in table.items() if _same(value, key)), None)


def thesis_figures(params, drive) -> dict:
    """Thesis figures a simulation reproduces: {"omega"|"quaternion"|"platform"|
    "displacement": "Fig. 3.x"}; empty unless the case is one of §3.2.1's."""
    lay, sh = params.layout, params.shape
    ref = orthogonal(sphere_radius=1.22, wheel_radius=0.0758)
    thesis_platform = (
        lay.num_wheels == 3
        and _same(lay.contact_dirs, ref.contact_dirs)
        and _same(lay.actuation_dirs, ref.actuation_dirs)
        and _same(lay.sphere_radius, 1.22)
        and _same(lay.wheel_radii, 0.0758)
        and _same(lay.roller_angles, math.pi / 2)
        and sh.kind == "standard"
        # the thesis' figures use the printed eq. 3.11 profile; round wheels (η = 0, sharp
        # ends) are the same under every profile
        and (sh.profile == "thesis" or (_same(sh.roundness, 0.0) and _same(sh.fillet_radius, 0.0)))
        and _same(sh.num_rollers, 14.0)
        and _same(sh.base_radius, 0.0758)
        and _same(sh.roundness, sh.roundness[0])
        and _same(params.sphere_mass, 5.0)
        and _same(params.platform_mass, 5.0)
        and _same(params.wheel_masses, 0.25)
        and _same(params.closure_stiffness, 0.0)
        and _same(params.closure_axis_stiffness, 0.0)
        and _same(params.com_offset, 0.0)
        # either vibration model: on this orthogonal layout (no closure spring, no added
        # rolling mass) the coupled model equals the per-contact one (docs/model.md,
        # "Vibration", tested to 1e-9)
        and not params.rolling_inertia
        and drive.wheel.times.shape[0] == 1
        and drive.platform_force.times.shape[0] == 1
        and _same(drive.wheel_angles0, 0.0)
    )
    if not thesis_platform:
        return {}
    eta = float(sh.roundness[0])
    u = drive.wheel.values[0]
    P = drive.platform_force.values[0]
    rigid = params.rigid_contact and params.rigid_mount
    if drive.mode == "torque":
        if rigid and eta == 0.0 and _same(u, [0.1, 0.2, 0.3]) and _same(P, [0.1, 0.2, 0.3]):
            return {"omega": "Fig. 3.3", "quaternion": "Fig. 3.4", "platform": "Fig. 3.5"}
        return {}
    if not (_same(u, [0.1, 1.2, 0.3]) and _same(P, 0.0)):
        return {}
    if rigid:
        fig = _lookup(RIGID_ETA_FIGURES, eta)
    elif (
        not params.rigid_contact
        and _same(params.contact_stiffness, 188208.0)
        and _same(eta, 0.4485)
        and _same(params.contact_damping, params.contact_damping[0])
    ):
        fig = _lookup(DAMPING_FIGURES, float(params.contact_damping[0]))
    else:
        fig = None
    return {"displacement": fig} if fig else {}
