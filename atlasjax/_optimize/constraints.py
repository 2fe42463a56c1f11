"""Constraints of a layout optimisation, and the up-front feasibility check.

How each constraint is handled:

- **Bounds** (elevation, roller angle, wheel radius, stiffness and damping, roundness) are
  enforced **by the parameterisation** (`design.py`: a sigmoid onto [lo, hi], in log space
  for the positive quantities). No iterate can leave them.
- **Wheel collision**, **the sphere rests on its wheels** and **distance from singularity**
  are enforced by a smooth **quadratic exterior penalty** ρ Σ max(0, gⱼ)², each gⱼ a
  dimensionless violation (gⱼ ≤ 0 is feasible). It is C¹, zero inside the feasible set and
  adds nothing to the objective there; `penalty_weight` ρ trades accuracy on the boundary
  against conditioning (ρ = 10³ puts the optimum within about 10⁻³ relative of an active
  boundary for an objective term of unit scale).

Derivations:

- *Collision.* Wheel i is a disc of radius rᵢ touching the sphere at R R̂ᵢ; its centre lies on
  the contact normal, at cᵢ = (R + rᵢ) R̂ᵢ. Its bounding ball has radius
  ρᵢ = √(rᵢ² + hᵢ²), with hᵢ = dᵢ/2 + r_r,ᵢ the half-width (race offset d, roller radius
  r_r, eq. 2.59). Two wheels are collision-free (conservatively) when
  |cᵢ − cⱼ| ≥ ρᵢ + ρⱼ + clearance. With γ the angle between R̂ᵢ and R̂ⱼ,
  |cᵢ − cⱼ|² = (R+rᵢ)² + (R+rⱼ)² − 2(R+rᵢ)(R+rⱼ) cos γ, so for equal thin wheels
  (ρ = r, no clearance) the minimum angular separation is γ_min = 2 asin(r / (R + r))
  (`min_separation_angle`). The penalty uses the 3-D distance form, smooth everywhere.
- *Rest on the wheels.* At rest the sphere's force balance (eq. 3.37) is
  Σ Nᵢ R̂ᵢ = F_ext + M_s g (`static_normal_forces`; least-norm for n > 3). The sphere rests
  on its wheels when every Nᵢ > 0; we require Nᵢ ≥ f W / n with W = |F_ext + M_s g| and a
  margin fraction f (`min_normal_fraction`). For the Atlas ring at elevation θ,
  Nᵢ = W / (3 sin θ), positive iff θ > 0: all contacts below the equator. If the platform
  has no gravity set, standard gravity (0, 0, −9.81) m/s² is used for this check only.
- *Distance from singularity.* σ_min([A]) ≥ `sigma_min` through the smooth lower bound
  s = 1/√tr((AᵀA)⁻¹) (`KinematicCondition.sigma_min_lower`). Since s ≤ √(tr AᵀA)/3 with
  equality at isotropy and |aᵢ|² = 1 + cot²αᵢ (eq. 2.118), a bound above
  √(Σᵢ (1 + cot²αᵢ))/3 can never be met: `check_feasible` says so.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from .._kinematics import constraint_rows, no_slip_condition
from .._params import PlatformParams
from .._trace_cache import cached_jit
from .design import DesignSpace

STANDARD_GRAVITY = (0.0, 0.0, -9.81)
CONSTRAINTS = ("separation", "rest", "sigma_min")


@dataclasses.dataclass(frozen=True)
class Constraints:
    """Penalty constraints (the bounds live in `DesignSpace`).

    **Fields:**

    - `separation`: enforce the no-collision condition (default on).
    - `clearance_m`: extra gap [m] between the wheels' bounding balls.
    - `min_normal_fraction`: f in Nᵢ ≥ f W / n (the sphere rests on its wheels);
      `None` switches the constraint off.
    - `sigma_min`: lower bound on σ_min of [A] through `sigma_min_lower`; `None` = off.
    - `penalty_weight`: ρ of the quadratic exterior penalty.
    """

    separation: bool = True
    clearance_m: float = 0.0
    min_normal_fraction: float | None = 0.1
    sigma_min: float | None = 0.2
    penalty_weight: float = 1e3

    def __post_init__(self):
        for name in ("clearance_m", "min_normal_fraction", "sigma_min"):
            v = getattr(self, name)
            if v is not None and (not math.isfinite(v) or v < 0):
                raise ValueError(f"constraint `{name}` must be a finite number >= 0, got {v!r}.")
        if not (math.isfinite(self.penalty_weight) and self.penalty_weight > 0):
            raise ValueError(f"`penalty_weight` must be > 0, got {self.penalty_weight!r}.")


def min_separation_angle(sphere_radius, wheel_radius, other_radius=None, clearance=0.0):
    """Smallest angle γ [rad] between two contact directions at which two wheels (bounding
    balls of radii r₁, r₂ centred at (R + rᵢ) R̂ᵢ) do not collide; 2 asin(r / (R + r)) for
    equal wheels without clearance (see the module docstring)."""
    R, r1 = float(sphere_radius), float(wheel_radius)
    r2 = r1 if other_radius is None else float(other_radius)
    a, b, d = R + r1, R + r2, r1 + r2 + float(clearance)
    c = (a * a + b * b - d * d) / (2 * a * b)
    return math.acos(max(-1.0, min(1.0, c)))


def bounding_radii(layout):
    """ρᵢ = √(rᵢ² + hᵢ²) with half-width hᵢ = dᵢ/2 + r_r,ᵢ [m] (module docstring)."""
    h = 0.5 * layout.race_offsets + layout.roller_radii
    return jnp.sqrt(layout.wheel_radii**2 + h**2)


def _gravity(params: PlatformParams):
    g = params.gravity
    return jnp.where(jnp.any(g != 0), g, jnp.asarray(STANDARD_GRAVITY, dtype=g.dtype))


def violations(params: PlatformParams, constraints: Constraints, gravity=None) -> dict:
    """Dimensionless violations gⱼ (≤ 0 feasible) of each active constraint, as arrays.

    `gravity` overrides the gravity used by the rest condition (default: `params.gravity`,
    or standard gravity when that is zero).
    """
    out = {}
    lay = params.layout
    n = lay.num_wheels
    if constraints.separation:
        c = (lay.sphere_radius + lay.wheel_radii)[:, None] * lay.contact_dirs
        rho = bounding_radii(lay)
        iu, ju = np.triu_indices(n, 1)
        d2 = jnp.sum((c[iu] - c[ju]) ** 2, -1)
        need = rho[iu] + rho[ju] + constraints.clearance_m
        out["separation"] = 1.0 - d2 / need**2
    if constraints.min_normal_fraction is not None:
        g = _gravity(params) if gravity is None else jnp.asarray(gravity)
        F = params.preload + params.sphere_mass * g
        W = jnp.sqrt(jnp.sum(F * F))
        N = _static_normal(params, F)
        ref = W / n
        out["rest"] = constraints.min_normal_fraction - N / ref
    if constraints.sigma_min is not None and constraints.sigma_min > 0:
        s = no_slip_condition(lay).sigma_min_lower
        out["sigma_min"] = jnp.atleast_1d(1.0 - s / constraints.sigma_min)
    return out


_violation_programs = {}


def _violations_jit(params: PlatformParams, constraints: Constraints) -> dict:
    """`violations` as one compiled call per `constraints` (kept across processes with the
    persistent cache on: `cached_jit`)."""
    fn = _violation_programs.get(constraints)
    if fn is None:
        fn = _violation_programs[constraints] = cached_jit(
            lambda q: violations(q, constraints), name="constraint-violations", closure=constraints
        )
    return fn(params)


def _static_normal(params, F):
    """Static normal forces (eq. 3.37 at rest, as `static_normal_forces`) for a given total
    load F = F_ext + M_s g; least-norm for n > 3."""
    Rh = params.layout.contact_dirs
    if Rh.shape[0] == 3:
        return jnp.linalg.solve(Rh.T, F)
    return Rh @ jnp.linalg.solve(Rh.T @ Rh, F)


def penalty(params: PlatformParams, constraints: Constraints, gravity=None):
    """ρ Σ max(0, gⱼ)² over all constraints, and the worst gⱼ of each (for reports).

    **Returns:** `(penalty scalar, {name: worst violation scalar})`.
    """
    v = violations(params, constraints, gravity)
    total = jnp.asarray(0.0)
    worst = {}
    for name, g in v.items():
        total = total + jnp.sum(jnp.maximum(g, 0.0) ** 2)
        worst[name] = jnp.max(g)
    return constraints.penalty_weight * total, worst


# ---------------------------------------------------------------------------- feasibility
def check_feasible(space: DesignSpace, constraints: Constraints) -> None:
    """Detect infeasible or contradictory constraint sets before optimising.

    Checks (each named in the error):

    - *rest*: no wheel can reach below the equator (elevation upper bounds ≤ 0);
    - *sigma_min*: the bound exceeds the largest attainable √(Σ (1 + cot²αᵢ))/3;
    - *separation (packing)*: n non-overlapping spherical caps of angular radius γ_min/2 do
      not fit in the zone of reachable latitudes widened by γ_min/2 (a necessary condition);
    - *separation (ring)*: all elevations tied, and even n evenly spaced wheels on the
      most spacious reachable latitude circle are closer than γ_min;
    - *frozen*: a constraint all of whose design variables are frozen is violated at the
      start.

    **Raises:** `ValueError` listing every problem found.
    """
    problems = []
    p = space.base
    lay = p.layout
    n = lay.num_wheels
    R = float(lay.sphere_radius)
    el = space.kinds["elevation"]
    el_free = space.slots["elevation"] >= 0
    el_start = space.start["elevation"]
    el_hi = np.where(el_free, el.hi if el.bounded else np.pi / 2, el_start)
    el_lo = np.where(el_free, el.lo if el.bounded else -np.pi / 2, el_start)

    if constraints.min_normal_fraction is not None and np.all(el_hi <= 0):
        g = np.asarray(jax.jit(_gravity)(p))
        if g[2] < 0:
            problems.append(
                "rest: the sphere must rest on its wheels (gravity along -z) but no contact can "
                f"lie below the equator (elevation upper bounds {np.degrees(el_hi).round(3)} deg)"
            )

    if constraints.sigma_min is not None and constraints.sigma_min > 0:
        al = space.kinds["roller_angle"]
        al_free = space.slots["roller_angle"] >= 0
        a0 = space.start["roller_angle"]
        cot2 = 1.0 / np.tan(a0) ** 2
        if al.bounded:
            cot2_b = np.maximum(1 / np.tan(al.lo) ** 2, 1 / np.tan(al.hi) ** 2)
        else:
            cot2_b = np.full(n, np.inf)
        cot2 = np.where(al_free, cot2_b, cot2)
        best = math.sqrt(float(np.sum(1.0 + cot2))) / 3.0
        if constraints.sigma_min > best:
            problems.append(
                f"sigma_min: the bound {constraints.sigma_min:g} exceeds the largest attainable "
                f"smooth sigma_min lower bound sqrt(sum(1 + cot^2 alpha))/3 = {best:.4g}"
            )

    if constraints.separation:
        r_kind = space.kinds["wheel_radius"]
        r_free = space.slots["wheel_radius"] >= 0
        r0 = space.start["wheel_radius"]
        r_min = np.where(r_free, r_kind.lo if r_kind.bounded else 0.0, r0)
        h = 0.5 * np.asarray(lay.race_offsets) + np.asarray(lay.roller_radii)
        rho = np.sqrt(r_min**2 + h**2)
        order = np.argsort(rho)
        g_min = _min_angle(R, r_min[order[:2]], rho[order[:2]], constraints.clearance_m)
        lat_lo = max(-np.pi / 2, float(np.min(-el_hi)) - g_min / 2)
        lat_hi = min(np.pi / 2, float(np.max(-el_lo)) + g_min / 2)
        caps = n * (1 - math.cos(g_min / 2))
        zone = math.sin(lat_hi) - math.sin(lat_lo)
        if caps > zone + 1e-12:
            problems.append(
                f"separation (packing): {n} wheels need angular separation >= "
                f"{math.degrees(g_min):.4g} deg, but {n} such caps (area {caps:.4g}·2π) do not "
                f"fit in the reachable latitude zone (area {zone:.4g}·2π)"
            )
        tied_all = el_free.all() and len(set(space.slots["elevation"].tolist())) == 1
        frozen_equal = (~el_free).all() and np.ptp(el_start) < 1e-12
        if n >= 2 and (tied_all or frozen_equal):
            lat = np.clip(0.0, float(np.min(-el_hi)), float(np.max(-el_lo)))
            cg = math.sin(lat) ** 2 + math.cos(lat) ** 2 * math.cos(2 * math.pi / n)
            ring = math.acos(max(-1.0, min(1.0, cg)))
            r_ring = np.max(r_min)
            need = min_separation_angle(R, r_ring, clearance=constraints.clearance_m)
            rho_r = float(np.max(rho))
            need = max(
                need, _min_angle(R, [r_ring, r_ring], [rho_r, rho_r], constraints.clearance_m)
            )
            if ring < need - 1e-12:
                problems.append(
                    f"separation (ring): the {n} wheels share one elevation; evenly spaced on the "
                    f"widest reachable latitude circle ({math.degrees(lat):.4g} deg) they are "
                    f"{math.degrees(ring):.4g} deg apart, less than the {math.degrees(need):.4g} "
                    "deg needed"
                )

    deps = {
        "separation": ("azimuth", "elevation", "wheel_radius"),
        "rest": ("azimuth", "elevation"),
        "sigma_min": ("azimuth", "elevation", "tilt", "roller_angle"),
    }
    v0 = _violations_jit(p, constraints)  # one compiled call, not dozens of eager ops
    for name, g in v0.items():
        worst = float(np.max(np.asarray(g)))
        if worst > 1e-12 and not space.depends(deps[name]):
            problems.append(
                f"{name} (frozen): violated at the start (worst violation {worst:.4g}) and none of "
                f"the design variables it depends on ({', '.join(deps[name])}) is free"
            )
    if problems:
        raise ValueError(
            "infeasible or contradictory constraint set:\n  - " + "\n  - ".join(problems)
        )


def _min_angle(R, r, rho, clearance):
    """Separation angle for centres at (R + rᵢ) R̂ᵢ and bounding radii ρᵢ (module docstring)."""
    r1, r2 = float(r[0]), float(r[1])
    a, b, d = R + r1, R + r2, float(rho[0]) + float(rho[1]) + float(clearance)
    c = (a * a + b * b - d * d) / (2 * a * b)
    return math.acos(max(-1.0, min(1.0, c)))


def constraint_rows_norms(params: PlatformParams):
    """|aᵢ| of the no-slip rows (eq. 2.118), for reports."""
    return jnp.sqrt(jnp.sum(constraint_rows(params.layout) ** 2, -1))


__all__ = [
    "Constraints",
    "check_feasible",
    "min_separation_angle",
    "penalty",
    "violations",
]
