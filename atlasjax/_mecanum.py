"""Mecanum rollers from their geometry: the roller profile and the sphere's 3-D contact envelope.

Thesis §2.2.4 (the roller angle α, eq. 2.113) and §4.1 (eqs. 4.1-4.6). Eq. 4.6 takes the
wheel's cross-section in its own plane (a chain of ellipses, Fig. 4.3) as the contact
profile. A tilted roller touches the sphere out of that plane, so the contact is a 3-D
problem; this module solves it for rollers of revolution.

**Frames.** The wheel frame (x, y, z) has z along the wheel axis h, and b(ψ) = (cos ψ,
sin ψ, 0) is the material direction at angle ψ, t(ψ) = h × b(ψ). At wheel angle θ the sphere
centre lies on b(θ), at r_w + R from the wheel centre. Roller k's middle sits at
ψ_k = 3π/(2N) + k 2π/N, where eq. 4.6 peaks (and where `to_mjcf` puts its cylinder rollers);
its axis is a = cos α h + sin α t(ψ_k) (α the angle between the roller axis and the wheel axis,
eq. 2.113: π/2 a standard wheel, π/4 Mecanum), through the point d b(ψ_k), d = r_b − ρ₀.
In roller k's frame (e_r = b(ψ_k), e_t = t(ψ_k), h) the axis is p(u) = (d, u sin α, u cos α),
u the axial coordinate.

**The ideal profile.** The wheel's envelope is a surface of revolution about h: the inner
side of a tube of radius R_e = 1/κ about the circle of radius r_b + R_e in the wheel plane
(κ = 0: the cylinder of radius r_b, the envelope of a floor-going Mecanum wheel; κ = 1/R: the
envelope that conforms to the sphere). The largest roller of revolution inside it is the
union of the balls centred on the axis whose radius is the axis point's distance to the
envelope, t(u) = dist(p(u), envelope): each ball stays outside the tube by construction, and
the roller's surface is their envelope. The nearest envelope point of p(u) lies in the
wheel's meridian plane through p(u), at the angle φ(u) = atan(u sin α / d) from the roller
middle, where p(u) is D(u) = √(d² + u² sin²α) from the wheel axis and u cos α above the wheel
plane. With w = r_b − D and z = u cos α,

    t(u) = √((R_e + w)² + z²) − R_e = (2w + κ(w² + z²)) / (1 + q),
    q = √((1 + κw)² + (κz)²),

(κ = 0: t = r_b − D). A surface of revolution enveloping balls of radius t(u) touches ball u
on its characteristic circle at axial s = u − t t′(u); t′ = −(C − p)·a/|C − p| (C the tube
centre nearest p), so

    s(u) = u [1 + t ((1 + κ r_b) sin²α / D − κ) / q],    ρ(u) = √(t² − (s − u)²).

κ = 0: s = u (cos²α + r_b sin²α / D), ρ = (r_b − D) √(d² + u² sin²α cos²α) / D. At α = π/2
this is the standard wheel's barrel (s = r_b sin φ, ρ = r_b cos φ − d, the rim arc about the
chord axis); at α → 0 a cylinder of radius ρ₀. The roller touches the envelope along the
contact curve at wheel angle φ(u) from its middle; a roller that covers a fraction c of the
pitch (`coverage`) ends at u_e = d tan(c π/N) / sin α, with flat end faces at s_e = s(u_e),
sharp or rounded by a fillet of radius ρ_f tangent to the profile and to the face.

**The contact envelope.** The sphere of radius R centred at λ b(θ) moves in along b until it
first touches a roller: λ* = max over the roller surfaces of the support
λ(X) = X·b + √(R² − |X|² + (X·b)²), and r_w(θ) = λ* − R. Per roller three candidates are
maximised, each a 1-D problem solved by Newton's method from a close start:

- the lateral surface, as the union of the axis balls: λ(u) = p·b + √((R + t)² − |p|² +
  (p·b)²), stationary in u at the contact (valid when the maximiser lies inside the
  profile's range);
- the fillet, a torus: the circle of fillet centres with the sphere radius R + ρ_f, valid
  when the contact normal lies within the fillet's arc;
- the end edge (the sharp corner, or the fillet's edge on the end face), a circle; always
  a surface point.

r_w is the maximum over the candidates of the nearest three rollers, so it has a cusp at each
hand-over, φ = π/N from a roller middle (θ = π/(2N) + k 2π/N), and is smooth between. With
κ = 1/R and full coverage the wheel is exactly round: every sphere position is a tube
sphere, which no roller ball enters and the contact curve touches. Cylinder rollers (the
`to_mjcf` export) are the same problem with t = ρ constant and s = u.

Units: metres and radians. Pure JAX: `jax.jit`, `jax.vmap` and `jax.grad` apply; gradients
are those of the converged maximiser (a final differentiable Newton step on the stopped
solution, the implicit-function derivative).
"""

import math
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._custom_types import Array, ArrayLike, Float, ScalarLike

_KINDS = ("ideal", "cylinder")
_FIELDS = (
    "num_rollers",
    "base_radius",
    "roller_angle",
    "axis_distance",
    "end_parameter",
    "fillet_radius",
    "envelope_curvature",
)
#: Newton iterations of each 1-D maximisation (converged to rounding in 4-6 from the starts)
_NEWTON_STEPS = 10


def _as_float(x: ArrayLike) -> Array:
    x = jnp.asarray(x)
    dtype = x.dtype if jnp.issubdtype(x.dtype, jnp.floating) else jnp.result_type(float)
    return jnp.asarray(x, dtype=dtype)


def _safe_sqrt(x: Array) -> Array:
    """sqrt(max(x, 0)) with a finite gradient where x <= 0 (double where)."""
    positive = x > 0.0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, x, 1.0)), 0.0)


class MecanumRollers(eqx.Module):
    """The rollers of a set of Mecanum wheels (eqs. 2.113, 4.1), one entry per wheel.

    **Fields:**

    - `kind`: `"ideal"` (the profile that keeps the wheel on its envelope, see the module
      docstring) or `"cylinder"` (straight cylinders of radius `roller_radius`, as exported
      by `to_mjcf`). Static.
    - `num_rollers`: N.
    - `base_radius`: r_b (m), the envelope's radius in the wheel plane; depths are measured
      from it.
    - `roller_angle`: α (rad), between the roller axis and the wheel axis, in (0, π/2].
    - `roller_radius`: ρ₀ (m), the roller's radius at its middle.
    - `axis_distance`: d (m), the roller axis' distance from the wheel centre (r_b − ρ₀
      for ideal rollers).
    - `end_parameter`: u_e (m), the axial coordinate of the axis point whose ball ends the
      profile (ideal rollers: d tan(cπ/N)/sin α; cylinders: the half-length).
    - `fillet_radius`: ρ_f (m), the end fillet (0 = sharp ends).
    - `envelope_curvature`: κ = 1/R_e (1/m) of the envelope's meridian (0 = cylinder).

    Build with `MecanumRollers.ideal` or `MecanumRollers.cylinder`.

    **Raises:**

    `ValueError` naming the field for an unknown `kind`, mismatched shapes, and, for
    concrete values, N < 1, r_b <= 0, α outside (0, π/2], ρ₀ <= 0, d <= 0, u_e <= 0, a
    negative fillet or one that does not fit on the end (ρ_f must be below the end radius
    and half the roller length), κ < 0.
    """

    kind: str = eqx.field(static=True)
    num_rollers: Array = eqx.field(converter=_as_float)
    base_radius: Array = eqx.field(converter=_as_float)
    roller_angle: Array = eqx.field(converter=_as_float)
    roller_radius: Array = eqx.field(converter=_as_float)
    axis_distance: Array = eqx.field(converter=_as_float)
    end_parameter: Array = eqx.field(converter=_as_float)
    fillet_radius: Array = eqx.field(converter=_as_float)
    envelope_curvature: Array = eqx.field(converter=_as_float)

    def __check_init__(self):
        if self.kind not in _KINDS:
            raise ValueError(f"kind must be one of {_KINDS}, got {self.kind!r}")
        names = ("roller_radius",) + _FIELDS
        shape = self.num_rollers.shape
        for name in names:
            if getattr(self, name).shape != shape:
                raise ValueError(
                    f"{name} has shape {getattr(self, name).shape}, expected {shape} "
                    "(the shape of num_rollers)"
                )
        values = [getattr(self, name) for name in names]
        if any(isinstance(v, jax.core.Tracer) for v in values):
            return
        v = {name: np.asarray(x) for name, x in zip(names, values)}
        for name, x in v.items():
            if np.any(np.isnan(x)):
                raise ValueError(f"{name} contains NaN: {x}")
        checks = (
            ("num_rollers", v["num_rollers"] >= 1.0, "must be at least 1"),
            ("base_radius", v["base_radius"] > 0.0, "must be positive"),
            ("roller_radius", v["roller_radius"] > 0.0, "must be positive"),
            ("axis_distance", v["axis_distance"] > 0.0, "must be positive"),
            ("end_parameter", v["end_parameter"] > 0.0, "must be positive"),
            ("fillet_radius", v["fillet_radius"] >= 0.0, "must be >= 0"),
            ("envelope_curvature", v["envelope_curvature"] >= 0.0, "must be >= 0"),
            (
                "roller_angle",
                (v["roller_angle"] > 0.0) & (v["roller_angle"] <= 0.5 * np.pi + 1e-12),
                "must lie in (0, pi/2]",
            ),
        )
        for name, ok, what in checks:
            if not np.all(ok):
                raise ValueError(f"{name} {what}, got {v[name]}")
        if np.any(v["fillet_radius"] > 0.0):
            ends = _end_geometry(self.kind, _geom(self))
            half, edge = np.asarray(ends[0]), np.asarray(ends[1])
            bad = (v["fillet_radius"] > 0.0) & (
                (v["fillet_radius"] >= edge) | (v["fillet_radius"] >= half)
            )
            if np.any(bad):
                raise ValueError(
                    f"fillet_radius {v['fillet_radius']} does not fit on the roller end: it "
                    f"must be below the end radius {edge} and the half-length {half}"
                )

    @classmethod
    def ideal(
        cls,
        num_rollers: Float[ArrayLike, "..."],
        base_radius: Float[ArrayLike, "..."],
        roller_radius: Float[ArrayLike, "..."],
        roller_angle: Float[ArrayLike, "..."] = 0.25 * math.pi,
        *,
        coverage: Float[ArrayLike, "..."] = 1.0,
        fillet_radius: Float[ArrayLike, "..."] = 0.0,
        envelope_curvature: Float[ArrayLike, "..."] = 0.0,
    ) -> "MecanumRollers":
        """Rollers of the ideal profile (see the module docstring).

        **Arguments:**

        - `num_rollers`: N; `base_radius`: r_b (m); `roller_radius`: ρ₀ (m), the radius at
          the roller middle (the axis lies at d = r_b − ρ₀); `roller_angle`: α (rad).
        - `coverage`: c in (0, 1], the fraction of the pitch 2π/N that a roller's contact
          curve spans (1: seamless hand-over; the standard wheel's 1 − η, eq. 3.10).
        - `fillet_radius`: ρ_f (m) of the end fillets.
        - `envelope_curvature`: κ (1/m); 0 for a cylindrical envelope, 1/R for one that
          conforms to a sphere of radius R.

        All broadcast against each other.

        **Raises:**

        `ValueError` for `coverage` outside (0, 1] (concrete values), plus those of
        `MecanumRollers`.
        """
        n, r_b, rho, alpha, c, rho_f, kappa = jnp.broadcast_arrays(
            *(
                _as_float(x)
                for x in (
                    num_rollers,
                    base_radius,
                    roller_radius,
                    roller_angle,
                    coverage,
                    fillet_radius,
                    envelope_curvature,
                )
            )
        )
        if not isinstance(c, jax.core.Tracer):
            cc = np.asarray(c)
            if np.any(np.isnan(cc) | (cc <= 0.0) | (cc > 1.0)):
                raise ValueError(f"coverage must lie in (0, 1], got {cc}")
        d = r_b - rho
        u_e = d * jnp.tan(c * jnp.pi / n) / jnp.sin(alpha)
        return cls("ideal", n, r_b, alpha, rho, d, u_e, rho_f, kappa)

    @classmethod
    def cylinder(
        cls,
        num_rollers: Float[ArrayLike, "..."],
        base_radius: Float[ArrayLike, "..."],
        roller_radius: Float[ArrayLike, "..."],
        half_length: Float[ArrayLike, "..."],
        roller_angle: Float[ArrayLike, "..."] = 0.25 * math.pi,
        *,
        axis_distance: Float[ArrayLike, "..."] | None = None,
        fillet_radius: Float[ArrayLike, "..."] = 0.0,
    ) -> "MecanumRollers":
        """Straight cylinder rollers of radius ρ₀ and half-length L (the `to_mjcf` Mecanum
        rollers use L = ρ₀ tan α and d = r_b + Δr − ρ₀, Δr of eq. 4.4).

        **Arguments:**

        - `num_rollers`, `base_radius`, `roller_radius`, `roller_angle`: as `ideal`.
        - `half_length`: L (m).
        - `axis_distance`: d (m); default r_b − ρ₀ (the roller middle on r_b).
        - `fillet_radius`: ρ_f (m) of the end fillets.
        """
        if axis_distance is None:
            axis_distance = _as_float(base_radius) - _as_float(roller_radius)
        n, r_b, rho, half, alpha, d, rho_f = jnp.broadcast_arrays(
            *(
                _as_float(x)
                for x in (
                    num_rollers,
                    base_radius,
                    roller_radius,
                    half_length,
                    roller_angle,
                    axis_distance,
                    fillet_radius,
                )
            )
        )
        return cls("cylinder", n, r_b, alpha, rho, d, half, rho_f, jnp.zeros_like(n))


# ---------------------------------------------------------------------------------------------
# The profile: axis-ball radius t(u), characteristic circle (s(u), ρ(u)).


def _ball_radius(kind, r_b, alpha, rho0, d, kappa, u):
    """t(u): the radius of the roller's ball centred at axis point u (see the module
    docstring; ρ₀ for cylinders)."""
    if kind == "cylinder":
        return rho0 + 0.0 * u
    sa, ca = jnp.sin(alpha), jnp.cos(alpha)
    D = jnp.sqrt(d * d + (u * sa) ** 2)
    w = r_b - D
    z = u * ca
    q = jnp.sqrt((1.0 + kappa * w) ** 2 + (kappa * z) ** 2)
    return (2.0 * w + kappa * (w * w + z * z)) / (1.0 + q)


def _profile_point(kind, r_b, alpha, rho0, d, kappa, u):
    """(s, ρ, t): the characteristic circle of ball u, at axial s with radius ρ."""
    t, dt = jax.jvp(
        lambda x: _ball_radius(kind, r_b, alpha, rho0, d, kappa, x), (u,), (jnp.ones_like(u),)
    )
    shift = -t * dt  # s − u
    rho = _safe_sqrt((t - shift) * (t + shift))
    return u + shift, rho, t


def roller_profile(rollers: MecanumRollers, u: Float[ArrayLike, "..."]):
    """The roller's meridian profile at axis parameter u (module docstring, ideal profile):
    returns `(s, rho)`, the axial coordinate and radius of the surface point (m), for u in
    [−u_e, u_e] (the end fillets are not included). Elementwise; `rollers` fields broadcast
    against `u`."""
    u = _as_float(u)
    s, rho, _ = _profile_point(
        rollers.kind,
        rollers.base_radius,
        rollers.roller_angle,
        rollers.roller_radius,
        rollers.axis_distance,
        rollers.envelope_curvature,
        u,
    )
    return s, rho


def _newton_1d(f, x0, lo, hi, steps=_NEWTON_STEPS):
    """Maximise f by Newton's method from x0, iterates kept in [lo, hi] (a gradient step
    where f is not concave). Call it on a closure of stopped (`jax.lax.stop_gradient`)
    inputs, so that no derivative is traced through the loop; `_polish` then makes the
    solution differentiable. Returns the maximiser and f′ there (≈ 0 when converged)."""
    g = jax.grad(f)
    h = jax.grad(g)

    def step(_, x):
        hx = h(x)
        return jnp.clip(x - g(x) / jnp.where(hx < 0.0, hx, -1.0), lo, hi)

    x = jax.lax.fori_loop(0, steps, step, x0)
    return x, g(x)


def _polish(f, x):
    """One Newton step x − f′(x)/f″(x) from a converged maximiser x of the live closure f,
    with f″ stopped: the same point, now carrying the implicit-function derivative
    dx = −∂f′/f″ (exact at a stationary point; f′ = 0 there, so the stopped f″ changes no
    first or second derivative of f(x))."""
    g = jax.grad(f)
    h = jax.lax.stop_gradient(jax.grad(g)(x))
    return x - g(x) / jnp.where(h < 0.0, h, -1.0)


class _Geom(NamedTuple):
    """One wheel's roller fields as scalars (the per-element view of `MecanumRollers`)."""

    n: Array
    r_b: Array
    alpha: Array
    rho0: Array
    d: Array
    u_e: Array
    rho_f: Array
    kappa: Array


def _geom(rollers: MecanumRollers) -> _Geom:
    return _Geom(
        rollers.num_rollers,
        rollers.base_radius,
        rollers.roller_angle,
        rollers.roller_radius,
        rollers.axis_distance,
        rollers.end_parameter,
        rollers.fillet_radius,
        rollers.envelope_curvature,
    )


def _fillet_centre(kind: str, g: _Geom, u):
    """(s_c, r_c, ω) of the circle of radius ρ_f tangent to the profile at u from inside
    (the profile's outward normal at u is ball u's radius ((s − u)/t, ρ/t) at the angle ω
    from the radial direction towards +s, so the centre is (u, 0) + (t − ρ_f) n(u))."""
    s, rho, t = _profile_point(kind, g.r_b, g.alpha, g.rho0, g.d, g.kappa, u)
    k = 1.0 - g.rho_f / t
    return u + k * (s - u), k * rho, jnp.arctan2(s - u, rho)


def _end_geometry(kind: str, g: _Geom):
    """(s_e, edge radius, u_f, fillet centre (s_c, r_c), arc start angle ω_t) of the + end.

    The fillet of radius ρ_f is tangent to the end face s = s_e and to the profile at u_f,
    the root of s_c(u) = s_e − ρ_f (`_fillet_centre`; Newton from u_e on stopped inputs, then
    one live step for the implicit-function derivative).
    """
    s_e, rho_e, _ = _profile_point(kind, g.r_b, g.alpha, g.rho0, g.d, g.kappa, g.u_e)

    def residual(geom, u):
        s_end = _profile_point(kind, geom.r_b, geom.alpha, geom.rho0, geom.d, geom.kappa, geom.u_e)[
            0
        ]
        return _fillet_centre(kind, geom, u)[0] - (s_end - geom.rho_f)

    def newton(geom, u, stop):
        r, dr = jax.jvp(lambda v: residual(geom, v), (u,), (jnp.ones_like(u),))
        dr = jax.lax.stop_gradient(dr) if stop else dr
        return u - r / jnp.where(dr == 0.0, 1.0, dr)

    fixed = jax.lax.stop_gradient(g)
    u = jax.lax.fori_loop(0, 8, lambda _, u: newton(fixed, u, False), fixed.u_e)
    u = newton(g, u, True)
    u_f = jnp.where(g.rho_f > 0.0, u, g.u_e)
    s_c, r_c, omega_t = _fillet_centre(kind, g, u_f)
    edge = jnp.where(g.rho_f > 0.0, r_c, rho_e)
    return s_e, edge, u_f, s_c, r_c, omega_t


# ---------------------------------------------------------------------------------------------
# The contact envelope.


def _pieces(kind: str, g: _Geom, ends, phi, R):
    """The three candidate functions of one roller whose middle is φ from the sphere's
    direction, each λ − R − r_b of a point set: `lateral(u)` (axis ball u) and
    `circle(γ, s, r, pad)` (the point at γ on the circle at axial s of radius r, for a
    sphere padded by `pad`), plus the starts u₀ and γ₀."""
    phi = jnp.abs(phi)  # the mirror (y, z) → (−y, −z) maps the roller onto itself
    sa, ca = jnp.sin(g.alpha), jnp.cos(g.alpha)
    cp, sp = jnp.cos(phi), jnp.sin(phi)
    d = g.d

    def excess(pc, p_perp2, radius):
        """λ − R − r_b for a sphere of radius R + `radius` touching a point p (pc = p·b,
        p_perp2 = |p|² − pc²): pc − r_b + √((R + ρ)² − |p⊥|²) − R, without cancellation."""
        num = 2.0 * R * radius + radius * radius - p_perp2
        return pc - g.r_b + num / (_safe_sqrt((R + radius) ** 2 - p_perp2) + R)

    # the lateral surface: the axis balls at p(u) = (d, u sin α, u cos α)
    def lateral(u):
        t = _ball_radius(kind, g.r_b, g.alpha, g.rho0, d, g.kappa, u)
        pc = d * cp + u * sa * sp
        p_perp2 = (d * sp - u * sa * cp) ** 2 + (u * ca) ** 2
        return excess(pc, p_perp2, t)

    # circles about the axis at axial s, radius r: Y(γ) = p(s) + r (cos γ e1 + sin γ e2),
    # e1 = e_r, e2 = (0, cos α, −sin α); p(s)·e2 = 0, so |Y|² = d² + s² + r² + 2 r d cos γ
    bx, by = cp, sp * ca  # the sphere direction's components on e1, e2

    def circle(gamma, s, r, pad):
        cg, sg = jnp.cos(gamma), jnp.sin(gamma)
        pc = d * cp + s * sa * sp + r * (cg * bx + sg * by)
        y2 = d * d + s * s + r * r + 2.0 * r * d * cg
        return excess(pc, y2 - pc * pc, pad)

    u_f = ends[2]
    u0 = jnp.clip(d * jnp.tan(phi) / sa, -u_f, u_f)
    return lateral, circle, u0, jnp.arctan2(by, bx)


def _circles(g: _Geom, ends, R):
    """(s, r, pad) of the end edge (pad 0) and of the fillet's torus (the circle of fillet
    centres, the sphere padded by ρ_f), stacked."""
    s_e, edge, _, s_c, r_c, _ = ends
    return jnp.stack([s_e, s_c]), jnp.stack([edge, r_c]), jnp.stack([jnp.zeros_like(R), g.rho_f])


def _solve(kind: str, g: _Geom, ends, phi, R):
    """The maximisers (u*, γ* of the edge and of the torus) and which candidates are real
    surface contacts, on stopped inputs (no derivatives traced through the loops)."""
    g, ends, phi, R = jax.lax.stop_gradient((g, ends, phi, R))
    lateral, circle, u0, gamma0 = _pieces(kind, g, ends, phi, R)
    s_e, edge, u_f, s_c, r_c, omega_t = ends
    u, g_u = _newton_1d(lateral, u0, -u_f, u_f)
    # an interior stationary point of the ball family is a contact on the lateral surface
    on_lateral = (jnp.abs(u) < u_f) & (jnp.abs(g_u) < 1e-9 * (1.0 + R))

    def circle_max(s, r, pad):
        f = lambda gamma: circle(gamma, s, r, pad)  # noqa: E731
        return _newton_1d(f, gamma0, gamma0 - 0.5 * jnp.pi, gamma0 + 0.5 * jnp.pi)[0]

    gammas = jax.vmap(circle_max)(*_circles(g, ends, R))
    # the torus point is on the fillet where the contact normal (from the centre circle to
    # the sphere centre) lies within the fillet's arc [ω_t, π/2]
    phi = jnp.abs(phi)
    sa, ca = jnp.sin(g.alpha), jnp.cos(g.alpha)
    cp, sp = jnp.cos(phi), jnp.sin(phi)
    lam = circle(gammas[1], s_c, r_c, g.rho_f) + R + g.r_b
    cg, sg = jnp.cos(gammas[1]), jnp.sin(gammas[1])
    ny = lam * sp - (s_c * sa + r_c * sg * ca)
    nz = -(s_c * ca - r_c * sg * sa)
    nx = lam * cp - (g.d + r_c * cg)
    omega = jnp.arctan2(ny * sa + nz * ca, nx * cg + (ny * ca - nz * sa) * sg)
    on_fillet = (g.rho_f > 0.0) & (omega >= omega_t) & (omega <= 0.5 * jnp.pi)
    return u, gammas, on_lateral, on_fillet


def _roller_excitation(kind: str, g: _Geom, ends, phi, R):
    """r_w − r_b for one roller whose middle is φ from the sphere's direction (scalars): the
    largest real candidate, each evaluated at its polished (differentiable) maximiser."""
    u, gammas, on_lateral, on_fillet = _solve(kind, g, ends, phi, R)
    lateral, circle, _, _ = _pieces(kind, g, ends, phi, R)
    neg = jnp.full_like(u, -jnp.inf)
    e_lat = jnp.where(on_lateral, lateral(_polish(lateral, u)), neg)

    def circle_value(gamma, s, r, pad):
        f = lambda x: circle(x, s, r, pad)  # noqa: E731
        return f(_polish(f, gamma))

    e_edge, e_torus = jax.vmap(circle_value)(gammas, *_circles(g, ends, R))
    e_fil = jnp.where(on_fillet, e_torus, neg)
    return jnp.maximum(jnp.maximum(e_lat, e_edge), e_fil)


def _excitation_scalar(kind: str, g: _Geom, theta, R):
    ends = _end_geometry(kind, g)
    pitch = 2.0 * jnp.pi / g.n
    x = theta - 1.5 * jnp.pi / g.n  # roller middles at ψ_k = 3π/(2N) + k 2π/N
    phi = x - pitch * jnp.round(x / pitch)
    # the nearest roller and its two neighbours, in one traced program
    phis = phi + pitch * jnp.array([-1.0, 0.0, 1.0])
    return jnp.max(jax.vmap(lambda p: _roller_excitation(kind, g, ends, p, R))(phis))


def handover_angles(rollers: MecanumRollers) -> Array:
    """The envelope's kinks as local angles θ mod 2π/N: π/(2N), midway between roller
    middles (ψ_k = 3π/(2N) + k 2π/N), where adjacent rollers, mirror images of each other
    about that point, hand the sphere over. Shape of the fields."""
    return 0.5 * jnp.pi / rollers.num_rollers


def envelope_excitation(
    rollers: MecanumRollers, theta: Float[ArrayLike, "..."], sphere_radius: ScalarLike
) -> Float[Array, "..."]:
    """e(θ) = r_w(θ) − r_b of a sphere of radius R resting on the rollers (module docstring;
    the 3-D counterpart of eq. 4.6's −Δr sin(Nθ)).

    **Arguments:**

    - `rollers`: the rollers (fields of a common shape S, e.g. (wheels,)).
    - `theta`: wheel angles (rad), broadcast against S.
    - `sphere_radius`: R (m).

    **Returns:**

    e (m), the broadcast shape; ≤ 0 on ideal rollers (they lie inside their envelope).
    """
    theta = _as_float(theta)
    R = _as_float(sphere_radius)
    kind = rollers.kind

    def scalar(th, r, *fields):
        return _excitation_scalar(kind, _Geom(*fields), th, r)

    return jnp.vectorize(scalar)(theta, R, *_geom(rollers))


def envelope_depth(
    rollers: MecanumRollers, theta: Float[ArrayLike, "..."], sphere_radius: ScalarLike
) -> Float[Array, "..."]:
    """depth(θ) = r_b − r_w(θ) (m), the negative of `envelope_excitation`."""
    return -envelope_excitation(rollers, theta, sphere_radius)
