"""Validation cases: platforms, wheel speeds and the atlasjax model that matches MuJoCo's.

Thesis chapter-4 geometry (`thesis_atlas_params`): R = 1.22 m, r_b = 7.58 cm, 14 rollers,
η = 0.4485, M_s = 5 kg; Mecanum: 16 rollers of r_r = 9 mm at α = 45°. Wheel speeds are
scaled (1, √2, π/2) sets (irrational ratios, so the three wheels' gap phases never repeat
together). The four-wheel case takes consistent speeds ω = J⁻¹ Ω (eq. 2.27), so no wheel has
to slip.

atlasjax side: `vibration_model="coupled"` with `rigid_mount=True` (MuJoCo's hubs are fixed)
and, for three wheels, `rigid_contact=True`: the exact constraint ΔR = [R̂]⁻ᵀ (r_b − r_w),
the limit MuJoCo's stiff contact converges to (its penetration tracks the geometry with a
time constant τ, see docs/validation.md). Four stiff contacts over-constrain the sphere
centre: on stiff push-only contacts the sphere rocks on two or three wheels (the contacts
disagree by up to the gap depth), which no linear model describes. The four-wheel case
therefore mounts the wheels compliantly, as the thesis' model does (eq. 3.42: each wheel on
a spring-damper k, c along its contact normal; MuJoCo: a pre-tensioned slide joint per hub),
with stiff (rigid) contacts and a preload that keeps every contact in compression
(N⁰ ≈ 156 N per wheel against k Δr ≈ 80 N of contact disagreement); atlasjax runs the same
coupled model with `rigid_contact=True`, `rigid_mount=False` and `rolling_inertia=True` (a
sphere centre that moves while the wheels roll without slip must turn, so its rotational
inertia adds to its mass, docs/model.md F20).

The four-wheel layout is symmetric (azimuths 0/90/180/270°, equal tilts), so that its
internal friction mode (the wheel-force combination f with Σ fᵢ R̂ᵢ × dᵢ = 0) exerts no net
force on the sphere centre (g = Σ fᵢ dᵢ = 0): the wheels then fight each other through
friction when their effective radii differ, but that fight does not move the centre. For a
layout with g ≠ 0 the centre's motion along g is set by how the contacts creep or slip,
which no rolling model describes (docs/validation.md). The mount damping (300 N s/m: the
sphere's mount modes at 21 Hz lateral and 39 Hz vertical have damping ratios 0.10 and 0.19)
keeps them from ringing: at the thesis' 50 N s/m (ratios 0.017 and 0.031) the response to
each cusp impact rings for tens of periods and depends on damping details that neither model
claims to know.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import equinox as eqx
import numpy as np

from .._kinematics import inverse_kinematics
from .._layout import Layout
from .._params import PlatformParams, make_params, thesis_atlas_params
from .._profiles import profile_names, variant
from .._wheel_shape import WheelShape

SPEED_SETS = {
    "s1": (1.0, math.sqrt(2.0), math.pi / 2.0),
    "s2": (-math.sqrt(2.0), math.pi / 2.0, 1.0),
    "s3": (0.8 * math.pi / 2.0, -0.8, 0.8 * math.sqrt(2.0)),
}
#: the standard-wheel profiles `atlasjax validate` runs against MuJoCo (the registry's
#: `mujoco_case`); quick mode runs those marked "quick"
STANDARD_PROFILES = tuple(
    n for n in profile_names("standard") if variant(n, "standard").mujoco_case is not None
)
QUICK_PROFILES = tuple(
    n for n in STANDARD_PROFILES if variant(n, "standard").mujoco_case == "quick"
)
#: the profiles whose MJCF rollers realise their own contact envelope: the validation's
#: targets apply to them (the registry's `mjcf_exact`)
TARGET_PROFILES = tuple(n for n in STANDARD_PROFILES if variant(n, "standard").mjcf_exact)
#: the profile label of the Mecanum case with cylinder rollers (eq. 4.6 on the atlasjax side)
EQ46 = "mecanum"


def is_target(kind: str, label: str) -> bool:
    """Whether the validation's targets apply to a case's atlasjax profile `label` on wheels
    of `kind`: the profile's MJCF rollers realise its own envelope (the registry's
    `mjcf_exact`). Labels that are not registry profiles (eq. 4.6's "mecanum", the
    geometric profile without the rolling added mass) carry no target."""
    try:
        return variant(label, kind).mjcf_exact
    except ValueError:
        return False


#: the geometric profile with `rolling_inertia=False` (shows what the rolling added mass does)
NO_ROLLING_INERTIA = "geometric_no_rolling_inertia"
RIGID = dict(vibration_model="coupled", rigid_contact=True, rigid_mount=True)
#: preload of the four-wheel case [N], along Σ R̂ᵢ: ≈ 156 N per wheel at 40°
FOUR_WHEEL_PRELOAD_N = 400.0
#: mount damping of the four-wheel case [N s/m] (k = 2·10⁵ N/m, the library default)
FOUR_WHEEL_MOUNT_DAMPING = 300.0


@dataclass
class Case:
    """One comparison: a platform, constant wheel speeds [rad/s] and the profiles to run
    on the atlasjax side (`"mecanum"` stands for eq. 4.6)."""

    name: str
    title: str
    params: PlatformParams
    wheel_speeds: np.ndarray
    profiles: tuple[str, ...]
    elastic: bool = False
    extra: dict = field(default_factory=dict)
    #: for a case run at the thesis' values that misses its targets: what is missing, and
    #: where it is measured (the report prints it beside the verdicts; nothing is tuned away)
    known_miss: str = ""


def available_profiles() -> tuple[str, ...]:
    """The standard-wheel profiles this installation's `WheelShape.standard` accepts."""
    out = []
    for p in STANDARD_PROFILES:
        try:
            WheelShape.standard(14.0, 0.4485, 0.0758, profile=p, num_wheels=3)
        except (ValueError, TypeError):
            continue
        out.append(p)
    return tuple(out)


def with_profile(params: PlatformParams, profile: str) -> PlatformParams:
    """`params` with its standard wheels' profile replaced (Mecanum shapes unchanged)."""
    if profile == NO_ROLLING_INERTIA:
        return dataclasses.replace(with_profile(params, "geometric"), rolling_inertia=False)
    sh = params.shape
    if sh.kind == "mecanum" or sh.profile == profile:
        return params
    kw = {}
    if hasattr(sh, "fillet_radius"):
        kw["fillet_radius"] = sh.fillet_radius
    try:
        new = WheelShape.standard(
            sh.num_rollers, sh.roundness, sh.base_radius, profile=profile, **kw
        )
    except TypeError:
        new = WheelShape.standard(sh.num_rollers, sh.roundness, sh.base_radius, profile=profile)
    return eqx.tree_at(lambda p: p.shape, params, new)


def four_wheel_layout(tilts_deg=(0.0, 0.0, 0.0, 0.0)) -> Layout:
    """Four standard wheels at 90° azimuth steps, 40° below the equator, actuation tilts
    `tilts_deg` (default 0°: a non-singular, over-actuated layout whose internal friction
    mode exerts no net force on the sphere centre, see the module docstring)."""
    return Layout.from_angles(
        np.radians([0.0, 90.0, 180.0, 270.0]),
        np.full(4, -math.radians(40.0)),
        np.radians(np.asarray(tilts_deg, dtype=float)),
        sphere_radius=1.22,
        wheel_radii=0.0758,
    )


#: the four-wheel case at the thesis' values (full set only): tilts 0°/20° alternating,
#: 800 N preload, the thesis' mount damping 50 N s/m
THESIS_FOUR_WHEEL = dict(tilts_deg=(0.0, 20.0, 0.0, 20.0), preload_n=800.0, mount_damping=50.0)


def build_cases(quick: bool) -> list[Case]:
    """The cases of `atlasjax validate` (quick: one speed set per elevation)."""
    profiles = available_profiles()
    std_profiles = profiles if not quick else tuple(p for p in profiles if p in QUICK_PROFILES)
    cases = []
    sets40 = ("s1",) if quick else ("s1", "s2", "s3")
    sets20 = ("s2",) if quick else ("s1", "s2", "s3")
    for elev, sets in ((40.0, sets40), (20.0, sets20)):
        for s in sets:
            cases.append(
                Case(
                    f"atlas{int(elev)}_{s}",
                    f"Atlas {elev:g}°, standard wheels, ω = {_fmt_speeds(SPEED_SETS[s])} rad/s",
                    thesis_atlas_params(elevation_deg=elev, **RIGID),
                    np.asarray(SPEED_SETS[s]),
                    std_profiles,
                )
            )
    mec = thesis_atlas_params(elevation_deg=40.0, wheel="mecanum", **RIGID)
    cases.append(
        Case(
            "mecanum40_s1",
            f"Atlas 40°, {mecanum_label(mec)}, cylinder rollers, "
            f"ω = {_fmt_speeds(SPEED_SETS['s1'])} rad/s",
            mec,
            np.asarray(SPEED_SETS["s1"]),
            (EQ46,),
        )
    )
    sh = mec.shape
    ideal = eqx.tree_at(
        lambda p: p.shape,
        mec,
        WheelShape.mecanum(sh.num_rollers, sh.roller_radius, sh.base_radius, profile="geometric"),
    )
    cases.append(
        Case(
            "mecanum40_ideal_s1",
            f"Atlas 40°, {mecanum_label(ideal)}, ideal rollers (docs/model.md F21), "
            f"ω = {_fmt_speeds(SPEED_SETS['s1'])} rad/s",
            ideal,
            np.asarray(SPEED_SETS["s1"]),
            ("geometric",),
        )
    )
    Om = np.array([0.03, -0.05, 0.09])
    four = [("four_wheel_40", (0.0,) * 4, FOUR_WHEEL_PRELOAD_N, FOUR_WHEEL_MOUNT_DAMPING)]
    if not quick:
        t = THESIS_FOUR_WHEEL
        four.append(("four_wheel_thesis", t["tilts_deg"], t["preload_n"], t["mount_damping"]))
    for name, tilts, preload, damping in four:
        lay4 = four_wheel_layout(tilts)
        u = np.sum(np.asarray(lay4.contact_dirs), 0)
        u /= np.linalg.norm(u)
        base4 = make_params(
            lay4,
            sphere_mass=5.0,
            vibration_model="coupled",
            rigid_contact=True,
            rigid_mount=False,
            rolling_inertia=True,
            mount_damping=damping,
            preload=tuple(preload * u),
        )
        w4 = np.asarray(inverse_kinematics(lay4, Om))
        tilt_text = "/".join(f"{v:g}" for v in dict.fromkeys(tilts))
        thesis = name == "four_wheel_thesis"
        cases.append(
            Case(
                name,
                f"four standard wheels at 40° (tilt {tilt_text}°) on compliant mounts "
                f"(k = 2·10⁵ N/m, c = {damping:g} N s/m), {preload:g} N preload, rolling "
                f"inertia, ω = J⁻¹ Ω for Ω = {_fmt_speeds(Om)} rad/s"
                + (", the thesis' values" if thesis else ""),
                base4,
                w4,
                (
                    (("geometric",) if thesis else ("geometric", NO_ROLLING_INERTIA))
                    if "geometric" in profiles
                    else profiles[:1]
                ),
                extra={"compliant_mounts": True},
                known_miss=(
                    "three effects the linear model does not have, measured in "
                    'docs/validation.md ("Four wheels: what it took"): the internal friction '
                    "mode of unequal tilts pushes the centre (|g| = 0.27 for 0°/20°), the "
                    "contact normal tilts on a roller corner (its lateral push grows with the "
                    "preload), and at 50 N s/m every cusp impact rings the lightly damped "
                    "mount modes (damping ratios 0.017-0.031)"
                    if thesis
                    else ""
                ),
            )
        )
    return cases


def mecanum_label(params: PlatformParams) -> str:
    """ "Mecanum wheels (α = 45°, N rollers, r_r = … mm)", read from `params.shape` (the
    roller angle is the model's fixed 45°, eq. 4.1); per-wheel values are listed when the
    wheels differ."""
    sh = params.shape

    def fmt(vals, f):
        vals = np.unique(np.round(np.asarray(vals, dtype=float), 9))
        return "/".join(f(v) for v in vals)

    n = fmt(sh.num_rollers, lambda v: f"{v:g}")
    rr = fmt(sh.roller_radius, lambda v: f"{v * 1e3:.3g}")
    return f"Mecanum wheels (α = 45°, {n} rollers, r_r = {rr} mm)"


def _fmt_speeds(w) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in w) + ")"
