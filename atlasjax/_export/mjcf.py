"""Roller-level MuJoCo model (MJCF) of any layout the library describes.

The model is the geometric truth that `atlasjax validate` compares the simulator against:
the sphere is a free body, every wheel is a velocity-driven hub on a hinge about its axle,
and every roller is a passive body on its own hinge, touching the sphere with its real shape.

**Frames and signs** (the library's, `_layout.py`). World = the inertial frame, origin at the
sphere's geometric centre. Wheel i touches the sphere at R R̂ᵢ; its hub centre lies on the
contact normal, at (R + r_b) R̂ᵢ for a single race. The hub hinge axis is h = −Ω̂ᵢ
(Ω̂ᵢ = R̂ᵢ × v̂ᵢ, eq. 2.11), so the joint angle is the library's wheel angle θᵢ and a positive
joint velocity drives the contact point along +v̂ᵢ (eqs. 2.8-2.9). At θ = 0 the material
direction ψ of the wheel (from the hub centre, measured from −R̂ᵢ about +Ω̂ᵢ),
b(ψ) = −cos ψ R̂ᵢ − sin ψ v̂ᵢ, is at the contact when θ = ψ, so the library's local angle
φ = θ mod (2π/N) (gap on [0, θ_s), roller on [θ_s, 2π/N), eqs. 3.9-3.10) is reproduced by
centring roller k at ψ_k = θ_s + θ_b/2 + k 2π/N.

**Rollers.** A roller's axis is a = cos α h + sin α t(ψ_k), with t = h × b the direction the
rim material moves in (α = `layout.roller_angles`, eq. 2.113: 90° standard, 45° Mecanum);
this is the axis whose kinematic row R̂ × a ∝ Ω̂ + cot α v̂ is eq. 2.118's. Which rollers a
single-race wheel gets is its profile's `mjcf_rollers` in the profile registry
(`_profiles.PROFILES`): barrel rollers for every standard-wheel profile, cylinders for eq. 4.6
Mecanum wheels and ideal rollers for the geometric Mecanum profile. Only where the registry's
`mjcf_exact` holds (the standard and the Mecanum geometric envelopes) is the sphere's contact
on them that profile: no rollers produce the printed eq. 3.11 or the half sine, and eq. 4.6
is a planar picture of cylinder rollers (docs/validation.md).

- Standard (barrel) rollers: the surface of revolution about the roller axis of the rim arc
  of radius r_b, so in the wheel plane the profile lies exactly on the rim circle; coverage
  θ_b = (1 − η) 2π/N, gap θ_s = η 2π/N (eqs. 3.9-3.10); flat end discs (sharp corners) or,
  with `WheelShape.fillet_radius` ρ > 0, a fillet tangent to the arc and the end face. The
  axis lies at r_b − ρ_max from the hub centre (ρ_max = `roller_radius`, default the layout's
  `roller_radii` when positive, else r_b/5). A convex mesh: `facets` vertices around the axis
  and arc samples along it, chosen so that both chordal errors,
  ρ_max (1 − cos(π/facets)) around the axis and r_b δβ²/8 along it, are at most
  `facet_tolerance` × Δr (Δr = the gap depth of eq. 3.6; default 0.5 %). At the contact the
  mesh is exact at its vertices and never outside the true surface.
- Mecanum rollers (`mjcf_rollers == "cylinder"`): exact cylinder primitives of radius r_r with
  half-length r_r tan α (the shortest cylinder whose cut by the wheel plane is the full
  ellipse of eq. 4.1), axes at α, centred at r_b + Δr − r_r from the hub (Δr of eq. 4.4, so
  that the sphere over a roller centre is at r_w = r_b + Δr, eq. 4.6's maximum); roller k at
  ψ_k = 3π/(2N) + k 2π/N, where eq. 4.6 peaks.
- Ideal Mecanum rollers (`mjcf_rollers == "ideal"`, `WheelShape.mecanum(profile=
  "geometric")`): the surface of revolution of `_mecanum.roller_profile` (docs/model.md F21)
  about the axis at α through (r_b − r_r) b(ψ_k), from end to end of its pitch, with the
  shape's end fillets; roller k at ψ_k = 3π/(2N) + k 2π/N, so the sphere over a roller
  middle rests at r_b. A convex mesh (its meridian ρ(s) is concave, checked at export):
  `facets` around the axis and the meridian sampled until every chord is within
  `facet_tolerance` × the hand-over depth (68 µm for the thesis wheel, so ≤ 0.34 µm).
- Dual-race wheels: two races of N = `rollers_per_race` barrel rollers (radius r_r), the race
  planes ±d/2 along the axle (race 1 on the −Ω̂ side, eq. 2.63), offset by half a pitch
  (race 1 centred at π/(2N), race 2 at 3π/(2N): the race index floor(Nθ/π) mod 2 of
  eqs. 2.56-2.58); each covers (1 − `dual_race_gap`) of its pitch. The hub centre lies at
  ((R + r_r) cos Δθ + r_b − r_r) R̂ᵢ with sin Δθ = d/(2(R + r_r)) (eq. 2.59). Triple races
  are exported as dual races (a documented simplification).

**Contacts.** All geoms have contype = conaffinity = 0; the only contacts are explicit
sphere-roller `<pair>`s, so rollers and hubs never touch each other. Each pair: condim 3
(sliding friction μᵢ = `params.friction`, no torsional or rolling friction: the thesis'
spin lever and rolling arm are 0), elliptic cone, solref = (`contact_timeconst`, 1)
(critically damped), solimp = (`impedance`, `impedance`, 0.001): a constant impedance d, so
that a stiff contact tracks the geometry (in MuJoCo's constraint dynamics the penetration r
of an active contact obeys r̈ + (2/τ) ṙ + r/τ² ≈ 0 for d → 1) and the static penetration
under a normal load N is (1 − d) N/(d M k) with k = 1/(d² τ²), a fraction of a micrometre for
the defaults. Newton solver, implicit-in-velocity integrator (`implicitfast`).

**Compliant contacts** (`contact="compliant"`, for parameters with `rigid_contact=False`):
each sphere-roller contact is the spring Kᵢ [N/m] and dashpot Cᵢ [N s/m] of eq. 3.41 along
its normal. MuJoCo's contact is a soft constraint: in the quadratic zone of its cone (a
pressed, sticking contact) every row (normal, two tangents) has the force f with
R f = a_ref − a, a = J q̈ the row's acceleration, a_ref = −b v − k d r the reference
acceleration (r the signed distance, negative in penetration, v = ṙ), d the impedance
(`solimp`) and R = (1 − d) Â/d the regulariser, where Â is MuJoCo's *approximate* inverse mass
of the row (`efc_diagA`): the sum of the two bodies' translational `body_invweight0` (the mean
diagonal of J M⁻¹ Jᵀ at the body's centre of mass), computed once at the reference
configuration. The force law is therefore exactly f = −(k d/R) r − (b/R) ṙ − (1/R) r̈, a spring,
a dashpot and an inerter in parallel, whose coefficients do not change with the configuration
or with the contact's true effective mass (J M⁻¹ Jᵀ, which does). The direct `solref` form
(−k′, −b′) sets k = k′/d_max², b = b′/d_max; with a constant impedance d = d_min = d_max =
`compliant_impedance` (default 10⁻³) the spring is k′/((1 − d) Â) and the dashpot
b′/((1 − d) Â), so the export writes solref = (−Kᵢ (1 − d) Âᵢ, −Cᵢ (1 − d) Âᵢ): the static
deflection under a normal load N is N/Kᵢ and a mode of mass m rings at √(K/m)/(2π) whatever
the platform. The one parasitic term is the inerter 1/R = d/((1 − d) Âᵢ)
(`MjcfInfo.contact_inertance`: about 10⁻⁴ of the sphere mass for the thesis platform, it
lowers the frequencies by about half that). Âᵢ is computed here from the wheel's mass matrix
(hub, rollers, mount slide) as MuJoCo computes `body_invweight0`, the same for every roller
of a wheel (the tests compare it with MuJoCo's). The spring stays unilateral: it exists only
in penetration (its free length is the touching geometry) and releases instead of pulling.

The tangential (friction) rows of an elliptic cone have R_t = R/`impratio` and no position
term. A soft normal row would make them soft too, so the export keeps them exactly those of
the stiff export: `impratio` is multiplied by (1 − d) d_s/(d (1 − d_s)) (d_s = `impedance`)
and `solreffriction` = (0, −2 d/(d_s τ)), so that R_t and b_t = 2/(d_s τ) are the stiff
export's: friction stays hard (slip decays at the rate b_t), the contact has no tangential
compliance (the thesis has none). Two consequences of the roller meshes: under load a faceted
roller turns from a vertex towards a face and loses up to the chordal error of penetration,
so for compliant contacts the chordal tolerance is `facet_tolerance` × min(Δr, N⁰ᵢ/Kᵢ) (N⁰
the static normal forces under the load F below); and a contact on a vertex is a knife edge,
whose normal force leaves the roller axis when the roller turns, so with friction each
contact adds a destabilising stiffness of about N⁰ᵢ/ρ along the roller's rolling direction
(a smooth barrel has none). `to_mjcf` refuses a `timestep` with √(Kᵢ/m) dt > 0.5 or
Cᵢ dt/m > 1 (m the sphere, or the wheel on a compliant mount): MuJoCo integrates the
constraint force explicitly in r and ṙ.

**Preloaded contacts** (`preload_margin=True`, compliant contacts only). The spring's free
length is the touching geometry, so a load N⁰ᵢ presses the sphere N⁰ᵢ/Kᵢ into its rollers;
once that exceeds the gap depth Δr (a preload does that), the loaded sphere straddles a gap
on both rollers and no longer follows the envelope r_w(θ) that eq. 3.41 puts in series with
the spring. With `preload_margin` each pair gets the margin N⁰ᵢ/Kᵢ: MuJoCo's constraint then
measures r = distance − margin, so the spring carries N⁰ᵢ with the sphere exactly touching
the geometry (`MjcfInfo.contact_margin`), and a roller's spring acts within that distance of
the sphere. In a gap the next roller's corner then acts before the envelope reaches it;
`atlasjax validate --design` therefore lets only the roller under each contact line touch
(`_validate._mujoco._Envelope`).

**Drive.** One `<velocity>` actuator per hub, force = kv (ctrl − θ̇), kv = `kv`
(default 1000 N m s/rad: a 1 N m load changes the speed by 1 mrad/s; implicitfast integrates
it unconditionally stably). Control values are the library's wheel speeds ω [rad/s].

**Masses.** Sphere: `sphere_mass`, `sphere_inertia` (moved from the geometric centre to the
centre of mass `com_offset`). Each wheel: `wheel_masses` split into the hub and its rollers
(`roller_mass_fraction`, default 0.05, spread over the rollers, each a solid cylinder about
its axis); the hub inertia about the axle is set so that the wheel's total is
`wheel_inertias`. Roller hinges have no damping, armature or friction loss.

**Mounts.** By default the hubs are fixed to the world (the platform). With
`compliant_mounts=True` (for parameters with `rigid_mount=False`) each hub, with its rollers
(the wheel mass mᵢ), slides along its contact normal on a linear spring-damper of the mount
stiffness kᵢ and damping cᵢ (`mount_stiffness`, `mount_damping`; the mount of eq. 3.42),
pre-tensioned (`springref` = −N⁰ᵢ/kᵢ, N⁰ the static normal forces of `static_normal_forces`
under the model's load F below) so that the static equilibrium has the hubs at their nominal
positions. The wheels are compensated for gravity (`gravcomp`): the sphere load is folded
into the model's gravity (below), and the thesis' mounts carry no wheel weight.

**Load.** MJCF has no constant body force, so the sphere load F = `preload` + M_s `gravity`
is folded into the model's gravity, g_mj = `gravity` + `preload`/M_s (exact for the sphere
when `com_offset` = 0; the hubs and rollers hang on fixed hinges with their centres of mass
on their axes, so gravity does no work on them). When both are zero the model uses a
default F = M_s · 9.81 m/s² along Σ R̂ᵢ/|Σ R̂ᵢ| (towards the contacts, the library's default
preload direction of `preload_response`), so the exported model is usable.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._dynamics import static_normal_forces
from .._mecanum import MecanumRollers, _end_geometry, _geom, envelope_depth, roller_profile
from .._params import PlatformParams
from .._profiles import variant

#: Default sphere load when both `gravity` and `preload` are zero [m/s²].
DEFAULT_LOAD_ACCELERATION = 9.81
#: Sphere-roller contact models of `to_mjcf(contact=...)`.
CONTACT_MODELS = ("stiff", "compliant")


class MjcfInfo(NamedTuple):
    """Geometry of an exported model (numbers that tests and the validation runner use).

    **Fields** (per wheel lists; world frame at θ = 0; SI units):

    - `hub_positions`: (wheels, 3) hub centres [m].
    - `hinge_axes`: (wheels, 3) hub hinge axes h = −Ω̂ᵢ.
    - `roller_names`: per wheel, the roller body names (race by race).
    - `roller_centres`: per wheel, (rollers, 3) axis midpoints [m].
    - `roller_axes`: per wheel, (rollers, 3) unit roller axes.
    - `roller_psi`: per wheel, (rollers,) material angles ψ_k of the roller middles [rad].
    - `roller_rho`: (wheels,) roller radius at the middle ρ_max [m].
    - `reference_angles`: (wheels,) a wheel angle with the contact on a roller middle [rad].
    - `gravity`: (3,) the model's gravity (load folded in) [m/s²].
    - `load`: (3,) the sphere load F [N].
    - `facets`: (wheels,) vertices around a barrel roller's axis (0 for primitives).
    - `facet_error`: (wheels,) bound on the mesh's chordal error [m] (0 for primitives).
    - `depth`: (wheels,) gap depth Δr (eq. 3.6) or Mecanum depth (eq. 4.4) [m].
    - `diag_approx`: (wheels,) MuJoCo's approximate inverse mass Â of the wheel's
      sphere-roller contacts, the sum of the two bodies' translational `body_invweight0`
      (identical for all rollers of a wheel) [1/kg].
    - `contact_solref`: (wheels, 2) the normal `solref` written for the wheel's contacts.
    - `contact_inertance`: (wheels,) the inerter 1/R that MuJoCo's soft constraint puts in
      parallel with each contact along its normal, d/((1 − d) Â) [kg] (module docstring).
    - `impratio`: the `impratio` option written into the model.
    - `contact_margin`: (wheels,) the sphere-roller pairs' `margin` [m]: N⁰ᵢ/Kᵢ with
      `preload_margin`, else 0.
    """

    hub_positions: np.ndarray
    hinge_axes: np.ndarray
    roller_names: list
    roller_centres: list
    roller_axes: list
    roller_psi: list
    roller_rho: np.ndarray
    reference_angles: np.ndarray
    gravity: np.ndarray
    load: np.ndarray
    facets: np.ndarray
    facet_error: np.ndarray
    depth: np.ndarray
    diag_approx: np.ndarray
    contact_solref: np.ndarray
    contact_inertance: np.ndarray
    impratio: float
    contact_margin: np.ndarray


def _np(x) -> np.ndarray:
    return np.asarray(x, dtype=float)


def _fmt(x) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.ravel(x))


def _quat_from_matrix(m: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (columns = body axes in world)."""
    t = np.trace(m)
    if t > 0:
        s = 2.0 * math.sqrt(1.0 + t)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0] * 4
        q[0] = (m[k, j] - m[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (m[j, i] + m[i, j]) / s
        q[1 + k] = (m[k, i] + m[i, k]) / s
    q = np.asarray(q)
    return q / np.linalg.norm(q)


def _gap_depth(n, eta, r_b, R) -> float:
    """Δr of eq. 3.6 with sin(θ_R/2) = (r_b/R) sin(θ_s/2) (eq. 3.4)."""
    half = eta * math.pi / n
    s = (r_b / R) * math.sin(half)
    return R * s * s / (1.0 + math.sqrt(1.0 - s * s)) + 2.0 * r_b * math.sin(0.5 * half) ** 2


def _mecanum_depth(r_r, R) -> float:
    """Δr of eq. 4.4 in the cancellation-free form r_r²/(R + r_r + √(R(R + 2 r_r)))."""
    return r_r * r_r / (R + r_r + math.sqrt(R * (R + 2.0 * r_r)))


def _barrel_profile(r_b, r_axis, half_cover, fillet, n_arc, n_fillet=12):
    """(z, ρ) samples of a barrel roller's generating curve from end to end (z along the
    axis): the rim arc ρ = r_b cos β − r_axis, z = r_b sin β, |β| ≤ half_cover, with a fillet
    of radius `fillet` tangent to the arc and to the flat end face z = ±r_b sin(half_cover)."""
    z_end = r_b * math.sin(half_cover)
    if fillet > 0.0:
        beta_f = math.asin((z_end - fillet) / (r_b - fillet))
    else:
        beta_f = half_cover
    betas = np.linspace(-beta_f, beta_f, n_arc)
    z = list(r_b * np.sin(betas))
    rho = list(r_b * np.cos(betas) - r_axis)
    if fillet > 0.0:
        cz = (r_b - fillet) * math.sin(beta_f)
        cr = (r_b - fillet) * math.cos(beta_f) - r_axis
        ang = np.linspace(beta_f, 0.5 * math.pi, n_fillet)[1:]
        fz = cz + fillet * np.sin(ang)
        fr = cr + fillet * np.cos(ang)
        z = list(-fz[::-1]) + z + list(fz)
        rho = list(fr[::-1]) + rho + list(fr)
    return np.asarray(z), np.asarray(rho)


# compiled once per process: evaluated eagerly, the Newton solves of the ideal roller's ends
# and envelope dispatch operation by operation (about 20 s per export)
_ideal_meridian = jax.jit(roller_profile)
_ideal_ends = jax.jit(lambda rollers: _end_geometry(rollers.kind, _geom(rollers)))
_ideal_depth = jax.jit(
    lambda rollers, R: envelope_depth(rollers, 0.5 * jnp.pi / rollers.num_rollers, R)
)


def _ideal_mecanum_profile(rollers: MecanumRollers, tol: float, n_min: int = 17):
    """(z, ρ) samples of an ideal Mecanum roller's generating curve from end to end (z along
    the roller axis from the axis point nearest the wheel centre): the meridian of
    `roller_profile` over [−u_f, u_f] (u_f = u_e for sharp ends), then the end fillets (the
    circle of radius ρ_f about (s_c, r_c), tangent to the meridian at u_f and to the end face,
    `_mecanum._end_geometry`). The meridian is sampled uniformly in u, the count doubled until
    every chord lies within `tol` of the curve (checked at the chord midpoints' parameters,
    where a chord of a curve with bounded curvature deviates most); the fillet in steps with
    ρ_f (1 − cos(δω/2)) ≤ tol. ρ(z) is concave (checked here), so the convex hull MuJoCo
    collides with is the roller itself, exact at the vertex rings."""
    s_e, edge, u_f, s_c, r_c, w_t = (float(v) for v in _ideal_ends(rollers))
    rho_f = float(rollers.fillet_radius)
    n = n_min
    while True:
        u = np.linspace(-u_f, u_f, n)
        z, rr = (np.asarray(v) for v in _ideal_meridian(rollers, jnp.asarray(u)))
        um = jnp.asarray(0.5 * (u[1:] + u[:-1]))
        zm, rm = (np.asarray(v) for v in _ideal_meridian(rollers, um))
        dz, dr = np.diff(z), np.diff(rr)
        dev = np.abs((zm - z[:-1]) * dr - (rm - rr[:-1]) * dz) / np.hypot(dz, dr)
        if float(np.max(dev)) <= tol or n > 4097:
            break
        n = 2 * n - 1
    if rho_f > 0.0:
        dw = 2.0 * math.acos(max(1.0 - tol / rho_f, 0.0))
        m = max(int(math.ceil((0.5 * math.pi - w_t) / dw)) + 1, 4)
        ang = np.linspace(w_t, 0.5 * math.pi, m)[1:]
        fz, fr = s_c + rho_f * np.sin(ang), r_c + rho_f * np.cos(ang)
        z = np.concatenate([-fz[::-1], z, fz])
        rr = np.concatenate([fr[::-1], rr, fr])
    slopes = np.diff(rr) / np.diff(z)
    if np.any(np.diff(slopes) > 1e-12):  # pragma: no cover - holds for κ = 0, α in (0, π/2]
        raise ValueError("the ideal Mecanum roller's meridian is not concave: no convex mesh")
    return z, rr, s_e, edge


def _mesh_vertices(z, rho, facets) -> np.ndarray:
    phi = 2.0 * math.pi * np.arange(facets) / facets
    ring = np.stack([np.cos(phi), np.sin(phi)], -1)
    pts = [np.column_stack([r * ring, np.full(facets, zz)]) for zz, r in zip(z, rho)]
    return np.concatenate(pts, 0)


def _facets_for(rho_max, tol, minimum=32, maximum=1024) -> int:
    """Smallest multiple of 4 with ρ_max (1 − cos(π/M)) ≤ tol."""
    c = 1.0 - tol / rho_max
    m = math.pi / math.acos(max(min(c, 1.0 - 1e-16), -1.0))
    return int(min(max(4 * math.ceil(m / 4.0), minimum), maximum))


def _load(params: PlatformParams) -> np.ndarray:
    F = _np(params.preload) + float(params.sphere_mass) * _np(params.gravity)
    if np.linalg.norm(F) == 0.0:
        s = np.sum(_np(params.layout.contact_dirs), 0)
        if np.linalg.norm(s) < 1e-12:
            s = -_np(params.layout.contact_dirs[0])
        F = float(params.sphere_mass) * DEFAULT_LOAD_ACCELERATION * s / np.linalg.norm(s)
    return F


def _roller_invweight(h, normal, centres, axes, m_hub, I_hub, m_r, I_perp, I_ax, slide):
    """MuJoCo's translational `body_invweight0` of each roller of one wheel: the mean of the
    diagonal of J M⁻¹ Jᵀ for the roller's centre of mass at the reference configuration, J its
    Jacobian and M the mass matrix of the wheel's degrees of freedom (mount slide along
    `normal` when `slide`, hub hinge about `h`, one hinge per roller about its axis; no
    armature). Returns (rollers,) [1/kg]."""
    nr = len(centres)
    off = 1 if slide else 0
    nv = off + 1 + nr
    M = np.zeros((nv, nv))

    def add(mass, inertia, Jv, Jw):
        M[:] += mass * Jv.T @ Jv + Jw.T @ inertia @ Jw

    Jv = np.zeros((3, nv))
    Jw = np.zeros((3, nv))
    if slide:
        Jv[:, 0] = normal
    Jw[:, off] = h
    add(m_hub, I_hub * np.eye(3), Jv, Jw)
    jac = []
    for k, (c, a) in enumerate(zip(centres, axes)):
        Jv = np.zeros((3, nv))
        Jw = np.zeros((3, nv))
        if slide:
            Jv[:, 0] = normal
        Jv[:, off] = np.cross(h, c)
        Jw[:, off] = h
        Jw[:, off + 1 + k] = a
        add(m_r, I_perp * np.eye(3) + (I_ax - I_perp) * np.outer(a, a), Jv, Jw)
        jac.append(Jv)
    Minv = np.linalg.inv(M)
    return np.asarray([np.trace(J @ Minv @ J.T) / 3.0 for J in jac])


def _lightest(params: PlatformParams, compliant_mounts: bool) -> np.ndarray:
    """(wheels,) the lightest body each contact moves along its normal [kg]."""
    m = np.full(params.num_wheels, float(params.sphere_mass))
    return np.minimum(m, _np(params.wheel_masses)) if compliant_mounts else m


def compliant_timestep_limit(params: PlatformParams, *, compliant_mounts: bool = False) -> float:
    """The longest MuJoCo `timestep` [s] that `to_mjcf(params, contact="compliant")` accepts:
    MuJoCo integrates the contact force explicitly in r and ṙ (semi-implicit Euler), so every
    contact needs √(Kᵢ/m) dt ≤ 0.5 (frequency error (ω dt)²/24 ≤ 1 %) and Cᵢ dt/m ≤ 1, m the
    lightest body the contact moves along its normal (the sphere, or the wheel on a compliant
    mount)."""
    m = _lightest(params, compliant_mounts)
    K, C = _np(params.contact_stiffness), _np(params.contact_damping)
    with np.errstate(divide="ignore"):
        lim = np.minimum(0.5 / np.sqrt(K / m), np.where(C > 0, m / C, np.inf))
    return float(np.min(lim))


def _build(params: PlatformParams, opts: dict):
    lay, sh = params.layout, params.shape
    n = lay.num_wheels
    R = float(lay.sphere_radius)
    Rh = _np(lay.contact_dirs)
    vh = _np(lay.actuation_dirs)
    Om = np.cross(Rh, vh)
    alpha = _np(lay.roller_angles)
    r_w = _np(lay.wheel_radii)
    r_r_lay = _np(lay.roller_radii)
    d_race = _np(lay.race_offsets)
    n_race = _np(lay.rollers_per_race)
    N_sh = _np(sh.num_rollers)
    eta = _np(sh.roundness)
    r_b_sh = _np(sh.base_radius)
    r_r_sh = _np(sh.roller_radius)
    fillet_all = _np(getattr(sh, "fillet_radius", np.zeros(n)))
    rollers_kind = variant(sh.profile, sh.kind).mjcf_rollers
    cylinders = rollers_kind == "cylinder"
    ideal = rollers_kind == "ideal"  # ideal Mecanum rollers; else barrels
    tol_frac = float(opts["facet_tolerance"])
    F = _load(params)
    g_mj = _np(params.gravity) + (F - float(params.sphere_mass) * _np(params.gravity)) / float(
        params.sphere_mass
    )

    compliant = bool(opts["compliant_mounts"])
    soft = opts["contact"] == "compliant"
    K_c, C_c = _np(params.contact_stiffness), _np(params.contact_damping)
    d_s, d_c = float(opts["impedance"]), float(opts["compliant_impedance"])
    if soft:
        if params.rigid_contact:
            raise ValueError(
                "`contact='compliant'` needs parameters with rigid_contact=False (the "
                "parameters describe a rigid contact: export it with contact='stiff')."
            )
        if np.any(K_c <= 0.0):
            raise ValueError(
                f"`contact_stiffness` must be positive for contact='compliant', got {K_c.tolist()}."
            )
        limit = compliant_timestep_limit(params, compliant_mounts=compliant)
        if float(opts["timestep"]) > limit:
            m_min = _lightest(params, compliant)
            w_dt = np.sqrt(K_c / m_min) * float(opts["timestep"])
            c_dt = C_c / m_min * float(opts["timestep"])
            raise ValueError(
                f"`timestep` {opts['timestep']:g} s is too long for the compliant contacts "
                f"(at most {limit:.3g} s): "
                f"sqrt(K/m) dt = {float(np.max(w_dt)):.3g} (at most 0.5) and C dt/m = "
                f"{float(np.max(c_dt)):.3g} (at most 1), m the lightest body a contact "
                "moves along its normal."
            )
    impratio = float(opts["impratio"])
    if soft:
        impratio *= (1.0 - d_c) * d_s / (d_c * (1.0 - d_s))
    if compliant and params.rigid_mount:
        raise ValueError("`compliant_mounts` needs parameters with rigid_mount=False.")
    if compliant or soft:
        # static normal forces under the model's own load F (the default load included)
        loaded = eqx.tree_at(
            lambda p: (p.preload, p.gravity), params, (jnp.asarray(F), jnp.zeros(3))
        )
        N0 = _np(static_normal_forces(loaded))
    if compliant:
        k_m, c_m = _np(params.mount_stiffness), _np(params.mount_damping)
        if np.any(k_m <= 0.0):
            raise ValueError(
                "`mount_stiffness` must be positive for a compliant mount (rigid_mount=False)."
            )
    assets, bodies, pairs, acts = [], [], [], []
    info = {k: [] for k in MjcfInfo._fields}
    mesh_cache = {}
    for i in range(n):
        h = -Om[i]
        dual = lay.race_types[i] != "single"
        r_b = float(r_b_sh[i]) if not dual else float(r_w[i])
        if dual:
            N = int(round(float(n_race[i])))
            rho = float(r_r_lay[i]) if r_r_lay[i] > 0 else 0.2 * r_b
            pitch = 2.0 * math.pi / N
            cover = (1.0 - float(opts["dual_race_gap"])) * pitch
            races = [(0, 0.5 * d_race[i]), (1, -0.5 * d_race[i])]  # (index, offset along h)
            first = [0.5 * pitch / 2.0, 1.5 * pitch / 2.0]
            dth = math.asin(d_race[i] / (2.0 * (R + rho)))
            hub = ((R + rho) * math.cos(dth) + r_b - rho) * Rh[i]
            depth = _gap_depth(N, float(opts["dual_race_gap"]), r_b, R)
            fillet = 0.0
            ref_angle = first[0]
        elif cylinders or ideal:
            N = int(round(float(N_sh[i])))
            rho = float(r_r_sh[i])
            pitch = 2.0 * math.pi / N
            if ideal:
                # the rollers of `WheelShape.mecanum(profile="geometric")` at the layout's α
                fillet = float(fillet_all[i])
                mec = MecanumRollers.ideal(
                    float(N), r_b, rho, float(alpha[i]), fillet_radius=fillet
                )
                depth = float(_ideal_depth(mec, R))  # at the hand-over cusp
            else:
                depth = _mecanum_depth(rho, R)
                fillet = 0.0
            races = [(0, 0.0)]
            first = [3.0 * math.pi / (2.0 * N)]
            hub = (R + r_b) * Rh[i]
            cover = pitch
            ref_angle = first[0]
        else:
            N = int(round(float(N_sh[i])))
            if opts["roller_radius"] is not None:
                rho = float(np.broadcast_to(_np(opts["roller_radius"]), (n,))[i])
            else:
                rho = float(r_r_lay[i]) if r_r_lay[i] > 0 else 0.2 * r_b
            pitch = 2.0 * math.pi / N
            gap = float(eta[i]) * pitch
            cover = pitch - gap
            races = [(0, 0.0)]
            first = [gap + 0.5 * cover]
            hub = (R + r_b) * Rh[i]
            depth = _gap_depth(N, float(eta[i]), r_b, R)
            fillet = float(fillet_all[i])
            ref_angle = first[0]
        # roller geometry (roller frame: z = roller axis, x = outward at the roller middle)
        if cylinders and not dual:
            tan_a = abs(math.tan(float(alpha[i])))
            half_len = rho * tan_a if tan_a < 1e6 else rho
            axis_r = r_b + depth - rho
            geom_kw = f'type="cylinder" size="{_fmt([rho, half_len])}"'
            facets, ferr = 0, 0.0
            vol_len = 2.0 * half_len
        elif ideal and not dual:
            axis_r = r_b - rho
            tol = tol_frac * depth
            if soft and N0[i] > 0.0 and not opts["preload_margin"]:
                tol = min(tol, tol_frac * float(N0[i]) / float(K_c[i]))
            facets = opts["facets"] or _facets_for(rho, tol)
            z, rr, s_end, _ = _ideal_mecanum_profile(mec, tol)
            key = ("ideal", round(r_b, 12), round(rho, 12), round(float(alpha[i]), 12), fillet)
            key += (facets, len(z))
            if key not in mesh_cache:
                name = f"roller_mesh{len(mesh_cache)}"
                assets.append(
                    f'    <mesh name="{name}" vertex="{_fmt(_mesh_vertices(z, rr, facets))}"/>'
                )
                mesh_cache[key] = name
            geom_kw = f'type="mesh" mesh="{mesh_cache[key]}"'
            ferr = max(rho * (1.0 - math.cos(math.pi / facets)), tol)
            vol_len = 2.0 * s_end
        else:
            axis_r = r_b - rho
            half_cover = 0.5 * cover
            end_rho = r_b * math.cos(half_cover) - axis_r
            if end_rho <= 0.0:
                raise ValueError(
                    f"wheel {i}: the roller radius {rho:.4g} m is too small for a barrel roller "
                    f"covering {cover:.4g} rad of a rim of radius {r_b:.4g} m (end radius "
                    f"{end_rho:.3g} m); pass a larger `roller_radius`."
                )
            if fillet >= min(end_rho, r_b * math.sin(half_cover)):
                raise ValueError(
                    f"wheel {i}: `fillet_radius` {fillet:.4g} m must be smaller than the roller "
                    f"end radius {end_rho:.4g} m and half-length."
                )
            tol = tol_frac * depth if depth > 0 else 1e-6
            if soft and N0[i] > 0.0 and not opts["preload_margin"]:
                # the mesh must also resolve the static contact deflection N⁰/K
                tol = min(tol, tol_frac * float(N0[i]) / float(K_c[i]))
            facets = opts["facets"] or _facets_for(rho, tol)
            dbeta = math.sqrt(8.0 * tol / r_b)
            n_arc = max(int(math.ceil(cover / dbeta)) + 1, 9)
            n_arc += 1 - n_arc % 2  # odd: the roller middle is a vertex ring
            z, rr = _barrel_profile(r_b, axis_r, half_cover, fillet, n_arc)
            key = (round(r_b, 12), round(axis_r, 12), round(half_cover, 12), fillet, facets, n_arc)
            if key not in mesh_cache:
                name = f"roller_mesh{len(mesh_cache)}"
                verts = _mesh_vertices(z, rr, facets)
                assets.append(f'    <mesh name="{name}" vertex="{_fmt(verts)}"/>')
                mesh_cache[key] = name
            geom_kw = f'type="mesh" mesh="{mesh_cache[key]}"'
            ferr = max(rho * (1.0 - math.cos(math.pi / facets)), r_b * dbeta**2 / 8.0)
            vol_len = 2.0 * r_b * math.sin(half_cover)
        n_roll = N * len(races)
        m_w = float(params.wheel_masses[i])
        m_r = float(opts["roller_mass_fraction"]) * m_w / n_roll
        I_r_ax = 0.5 * m_r * rho**2
        I_r_perp = m_r * (3.0 * rho**2 + vol_len**2) / 12.0
        I_hub = float(params.wheel_inertias[i]) - n_roll * (m_r * axis_r**2 + I_r_perp)
        I_hub = max(I_hub, 0.05 * float(params.wheel_inertias[i]))
        m_hub = m_w - n_roll * m_r
        wname = f"wheel{i}"
        mount = []
        if compliant:
            mount = [
                f'      <joint name="{wname}_mount" type="slide" axis="{_fmt(Rh[i])}" '
                f'stiffness="{float(k_m[i]):.17g}" damping="{float(c_m[i]):.17g}" '
                f'springref="{-float(N0[i]) / float(k_m[i]):.17g}"/>'
            ]
        grav = ' gravcomp="1"' if compliant else ""
        lines = [
            f'    <body name="{wname}" pos="{_fmt(hub)}"{grav}>',
            *mount,
            f'      <joint name="{wname}_hinge" type="hinge" axis="{_fmt(h)}" damping="0"/>',
            f'      <inertial pos="0 0 0" mass="{m_hub:.17g}" '
            f'diaginertia="{_fmt([I_hub, I_hub, I_hub])}"/>',
            f'      <geom name="{wname}_hub" type="cylinder" size="{_fmt([0.5 * axis_r, 0.01])}"'
            f' quat="{_fmt(_quat_from_matrix(_frame(h)))}" contype="0" conaffinity="0" '
            'group="1" rgba="0.5 0.5 0.5 0.5"/>',
        ]
        names, centres, axes, psis = [], [], [], []
        for race, off in races:
            for k in range(N):
                psi = first[race] + k * pitch
                b = -math.cos(psi) * Rh[i] - math.sin(psi) * vh[i]
                t = np.cross(h, b)
                a = math.cos(float(alpha[i])) * h + math.sin(float(alpha[i])) * t
                a /= np.linalg.norm(a)
                ex = b - np.dot(b, a) * a
                ex /= np.linalg.norm(ex)
                rot = np.column_stack([ex, np.cross(a, ex), a])
                centre = off * h + axis_r * b
                rname = f"{wname}_race{race}_roller{k}"
                lines += [
                    f'      <body name="{rname}" pos="{_fmt(centre)}" '
                    f'quat="{_fmt(_quat_from_matrix(rot))}"{grav}>',
                    f'        <joint name="{rname}_hinge" type="hinge" axis="0 0 1" damping="0" '
                    'armature="0" frictionloss="0"/>',
                    f'        <inertial pos="0 0 0" mass="{m_r:.17g}" '
                    f'diaginertia="{_fmt([I_r_perp, I_r_perp, I_r_ax])}"/>',
                    f'        <geom name="{rname}_geom" {geom_kw} contype="0" conaffinity="0" '
                    'rgba="0.2 0.3 0.8 1"/>',
                    "      </body>",
                ]
                names.append(rname)
                centres.append(hub + centre)
                axes.append(a)
                psis.append(psi)
        lines.append("    </body>")
        rel = [c - hub for c in centres]
        w_r = _roller_invweight(h, Rh[i], rel, axes, m_hub, I_hub, m_r, I_r_perp, I_r_ax, compliant)
        diag = 1.0 / float(params.sphere_mass) + float(np.max(w_r))
        mu = float(params.friction[i])
        fr = f'friction="{_fmt([mu, mu, 0.0, 0.0, 0.0])}"'
        if soft:
            solref = [0.0 - K_c[i] * (1.0 - d_c) * diag, 0.0 - C_c[i] * (1.0 - d_c) * diag]
            tang = [0.0, -2.0 * d_c / (d_s * float(opts["contact_timeconst"]))]
            sol = (
                f'solref="{_fmt(solref)}" solreffriction="{_fmt(tang)}" '
                f'solimp="{_fmt([d_c, d_c, 0.001, 0.5, 2])}"'
            )
            d_n = d_c
        else:
            solref = [float(opts["contact_timeconst"]), 1.0]
            sol = f'solref="{_fmt(solref)}" solimp="{_fmt([d_s, d_s, 0.001, 0.5, 2])}"'
            d_n = d_s
        margin = 0.0
        if soft and opts["preload_margin"]:
            # the spring's free length reaches N⁰ᵢ/Kᵢ beyond the touching geometry: the loaded
            # sphere rests on its wheels without overlapping them
            margin = max(float(N0[i]) / float(K_c[i]), 0.0)
            sol += f' margin="{margin:.17g}"'
        for rname, wk in zip(names, w_r):
            if abs(wk - w_r[0]) > 1e-9 * abs(w_r[0]):  # pragma: no cover - geometry invariant
                raise AssertionError("rollers of one wheel with different inverse weights")
            pairs.append(
                f'    <pair geom1="sphere_geom" geom2="{rname}_geom" condim="3" {fr} {sol}/>'
            )
        info["contact_margin"].append(margin)
        info["diag_approx"].append(diag)
        info["contact_solref"].append(solref)
        info["contact_inertance"].append(d_n / ((1.0 - d_n) * diag))
        bodies.append("\n".join(lines))
        acts.append(
            f'    <velocity name="{wname}_drive" joint="{wname}_hinge" kv="{opts["kv"]:.17g}"/>'
        )
        info["hub_positions"].append(hub)
        info["hinge_axes"].append(h)
        info["roller_names"].append(names)
        info["roller_centres"].append(np.asarray(centres))
        info["roller_axes"].append(np.asarray(axes))
        info["roller_psi"].append(np.asarray(psis))
        info["roller_rho"].append(rho)
        info["reference_angles"].append(ref_angle)
        info["facets"].append(facets)
        info["facet_error"].append(ferr)
        info["depth"].append(depth)

    Ms = float(params.sphere_mass)
    c = _np(params.com_offset)
    I_c = _np(params.sphere_inertia) - Ms * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
    I_c = 0.5 * (I_c + I_c.T)
    full = [I_c[0, 0], I_c[1, 1], I_c[2, 2], I_c[0, 1], I_c[0, 2], I_c[1, 2]]
    xml = "\n".join(
        [
            '<mujoco model="atlasjax_platform">',
            '  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>',
            f'  <option timestep="{opts["timestep"]:.17g}" gravity="{_fmt(g_mj)}" '
            f'integrator="implicitfast" cone="elliptic" impratio="{impratio:.17g}" '
            f'solver="Newton" iterations="{int(opts["iterations"])}" '
            f'tolerance="{opts["tolerance"]:.17g}" '
            f'noslip_iterations="{int(opts["noslip_iterations"])}" '
            f'ccd_tolerance="{opts["ccd_tolerance"]:.17g}" ccd_iterations="200"/>',
            '  <size memory="64M"/>',
            "  <asset>",
            *assets,
            "  </asset>",
            "  <worldbody>",
            '    <body name="sphere" pos="0 0 0">',
            '      <freejoint name="sphere_free"/>',
            f'      <inertial pos="{_fmt(c)}" mass="{Ms:.17g}" fullinertia="{_fmt(full)}"/>',
            f'      <geom name="sphere_geom" type="sphere" size="{R:.17g}" contype="0" '
            'conaffinity="0" rgba="0.9 0.6 0.2 0.4"/>',
            "    </body>",
            *bodies,
            "  </worldbody>",
            "  <contact>",
            *pairs,
            "  </contact>",
            "  <actuator>",
            *acts,
            "  </actuator>",
            "</mujoco>",
            "",
        ]
    )
    arr = {
        k: np.asarray(info[k])
        for k in (
            "hub_positions",
            "hinge_axes",
            "roller_rho",
            "reference_angles",
            "facets",
            "facet_error",
            "depth",
            "diag_approx",
            "contact_solref",
            "contact_inertance",
            "contact_margin",
        )
    }
    meta = MjcfInfo(
        roller_names=info["roller_names"],
        roller_centres=info["roller_centres"],
        roller_axes=info["roller_axes"],
        roller_psi=info["roller_psi"],
        gravity=g_mj,
        load=F,
        impratio=impratio,
        **arr,
    )
    return xml, meta


def _frame(axis) -> np.ndarray:
    """A rotation whose third column is `axis` (for the hub's visual cylinder)."""
    z = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    x = np.cross(z, [1.0, 0.0, 0.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _options(**kw) -> dict:
    opts = dict(
        timestep=2.0e-4,
        contact_timeconst=1.0e-3,
        impedance=0.99,
        impratio=1.0,
        kv=1000.0,
        facets=None,
        facet_tolerance=0.005,
        roller_radius=None,
        roller_mass_fraction=0.05,
        dual_race_gap=0.4,
        noslip_iterations=0,
        compliant_mounts=False,
        contact="stiff",
        compliant_impedance=1.0e-3,
        preload_margin=False,
        iterations=100,
        tolerance=1e-10,
        ccd_tolerance=1e-10,
    )
    unknown = set(kw) - set(opts)
    if unknown:
        raise TypeError(f"to_mjcf: unknown option(s) {sorted(unknown)}")
    for k, v in kw.items():
        if v is not None or k in ("facets", "roller_radius"):
            opts[k] = v
    for k in ("timestep", "contact_timeconst", "kv", "facet_tolerance"):
        if not (isinstance(opts[k], int | float) and math.isfinite(opts[k]) and opts[k] > 0):
            raise ValueError(f"`{k}` must be a positive number, got {opts[k]!r}.")
    if not 0.0 < opts["impedance"] < 1.0:
        raise ValueError(f"`impedance` must lie in (0, 1), got {opts['impedance']!r}.")
    if opts["contact"] not in CONTACT_MODELS:
        raise ValueError(f"`contact` must be one of {CONTACT_MODELS}, got {opts['contact']!r}.")
    if not 1.0e-4 <= opts["compliant_impedance"] <= 0.1:
        raise ValueError(
            "`compliant_impedance` must lie in [1e-4, 0.1] (MuJoCo clamps below 1e-4; larger "
            f"values make the parallel inerter d/(1 − d) Â⁻¹ heavy), got "
            f"{opts['compliant_impedance']!r}."
        )
    if opts["preload_margin"] and opts["contact"] != "compliant":
        raise ValueError("`preload_margin` needs contact='compliant'.")
    if opts["contact_timeconst"] < 2.0 * opts["timestep"]:
        raise ValueError(
            f"`contact_timeconst` ({opts['contact_timeconst']:g} s) must be at least twice the "
            f"`timestep` ({opts['timestep']:g} s): MuJoCo would stiffen the contact otherwise."
        )
    if opts["facets"] is not None and (int(opts["facets"]) < 8):
        raise ValueError(f"`facets` must be at least 8, got {opts['facets']!r}.")
    if not 0.0 <= opts["dual_race_gap"] < 0.5:
        raise ValueError(f"`dual_race_gap` must lie in [0, 0.5), got {opts['dual_race_gap']!r}.")
    return opts


def to_mjcf(
    params: PlatformParams,
    *,
    timestep: float = 2.0e-4,
    contact_timeconst: float = 1.0e-3,
    impedance: float = 0.99,
    kv: float = 1000.0,
    facets: int | None = None,
    facet_tolerance: float = 0.005,
    roller_radius: float | None = None,
    roller_mass_fraction: float = 0.05,
    dual_race_gap: float = 0.4,
    impratio: float = 1.0,
    noslip_iterations: int = 0,
    compliant_mounts: bool = False,
    contact: str = "stiff",
    compliant_impedance: float = 1.0e-3,
    preload_margin: bool = False,
) -> str:
    """A roller-level MuJoCo model (MJCF text) of the platform `params` (see the module
    docstring for the geometry, contact, drive, mass and load conventions).

    **Arguments:**

    - `params`: any `PlatformParams` (standard, Mecanum, dual-race; any number of wheels and
      roller angle α).
    - `timestep`: MuJoCo time step [s].
    - `contact_timeconst`: solref time constant τ of the sphere-roller contacts [s]
      (≥ 2 `timestep`); the contact is critically damped.
    - `impedance`: the constant solimp impedance d ∈ (0, 1).
    - `kv`: velocity-actuator gain of the hubs [N m s/rad].
    - `facets`: vertices around a barrel roller's axis (default: from `facet_tolerance`).
    - `facet_tolerance`: bound on the mesh chordal error, as a fraction of the gap depth Δr
      (eq. 3.6).
    - `roller_radius`: barrel roller radius at its middle [m] (default: the layout's
      `roller_radii` where positive, else r_b/5).
    - `roller_mass_fraction`: share of the wheel mass in its rollers.
    - `dual_race_gap`: uncovered share of each race's pitch on dual-race wheels.
    - `impratio`, `noslip_iterations`: MuJoCo friction options (1 and 0: plain soft
      friction; the validation measures the creep this leaves).
    - `compliant_mounts`: hubs on pre-tensioned slide joints with the mount springs and
      dampers of `params` (needs `rigid_mount=False`); default: hubs fixed.
    - `contact`: `"stiff"` (default: the geometric contact of the validation, solref =
      (`contact_timeconst`, 1)) or `"compliant"`: every sphere-roller contact is the spring
      Kᵢ = `contact_stiffness` [N/m] and dashpot Cᵢ = `contact_damping` [N s/m] of eq. 3.41
      along its normal (MuJoCo's direct solref, mapping in the module docstring; needs
      `rigid_contact=False` and K > 0).
    - `compliant_impedance`: the constant impedance d of the compliant contacts'
      normal rows, in [1e-4, 0.1]; it sets the parallel inerter d/((1 − d) Â) [kg].
    - `preload_margin`: with `contact="compliant"`, each sphere-roller pair gets the margin
      N⁰ᵢ/Kᵢ (the static deflection under the model's load): the contact springs carry the
      static normal forces at zero geometric overlap, so that the loaded sphere rests on the
      touching geometry (module docstring, "Preloaded contacts").

    **Returns:**

    The MJCF document as a string; it loads with `mujoco.MjModel.from_xml_string`.

    **Raises:**

    `ValueError` naming the option for a non-positive step, gain or tolerance, a contact
    time constant under two time steps, a roller that cannot be built (end radius ≤ 0, a
    fillet larger than the roller end), an unknown `contact`, or compliant contacts that the
    parameters do not allow (`rigid_contact=True`, K ≤ 0) or the `timestep` cannot resolve.
    """
    opts = _options(
        timestep=timestep,
        contact_timeconst=contact_timeconst,
        impedance=impedance,
        kv=kv,
        facets=facets,
        facet_tolerance=facet_tolerance,
        roller_radius=roller_radius,
        roller_mass_fraction=roller_mass_fraction,
        dual_race_gap=dual_race_gap,
        impratio=impratio,
        noslip_iterations=noslip_iterations,
        compliant_mounts=compliant_mounts,
        contact=contact,
        compliant_impedance=compliant_impedance,
        preload_margin=preload_margin,
    )
    return _build(params, opts)[0]


def mjcf_info(params: PlatformParams, **options) -> MjcfInfo:
    """The geometry of `to_mjcf(params, **options)` (hub and roller frames, reference angles,
    facet counts and error bounds) without building the XML twice in callers that need both:
    see `to_mjcf_with_info`."""
    return _build(params, _options(**options))[1]


def to_mjcf_with_info(params: PlatformParams, **options) -> tuple[str, MjcfInfo]:
    """`(to_mjcf(params, **options), mjcf_info(params, **options))` in one build."""
    return _build(params, _options(**options))
