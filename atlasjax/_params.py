"""Physical parameters of a platform: the pytree every simulation takes as `args`.

Values the thesis does not give (docs/model.md F9) have documented defaults here and in
docs/model.md; every one of them is a field that configs, optimisers and Monte Carlo runs
can change.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp

from ._custom_types import Array, Float
from ._layout import Layout
from ._presets import atlas, orthogonal
from ._validation import check_choice, check_finite, check_positive, check_shape
from ._wheel_shape import WheelShape

VIBRATION_MODELS = ("thesis", "coupled")
CLOSURE_SIGNS = ("physical", "printed")
EXCITATION_FORMS = ("kinematic", "eq_3_3")


class PlatformParams(eqx.Module):
    """Everything that defines a platform (SI units).

    **Fields:**

    - `layout`, `shape`: wheel layout (`Layout`) and wheel-shape model (`WheelShape`).
    - `sphere_mass` M_s [kg], `platform_mass` M_l [kg], `wheel_masses` mᵢ [kg] (eqs. 3.37-3.38).
    - `wheel_inertias` I_wᵢ [kg m²] about the axle (eq. 3.39).
    - `sphere_inertia` [I_s] [kg m²], body frame, about the geometric centre (eq. 3.40);
      may be anisotropic.
    - `com_offset` [m], body frame: sphere centre of mass relative to the geometric centre.
    - `contact_stiffness` Kᵢ [N/m], `contact_damping` Cᵢ [N s/m] (eq. 3.41).
    - `mount_stiffness` kᵢ [N/m], `mount_damping` cᵢ [N s/m] (eq. 3.42).
    - `closure_stiffness` K'ᵢ [N/m] along each contact normal (eq. 3.41);
      `closure_axis_stiffness` [N/m] along `closure_axis` (coupled model only).
    - `friction` μᵢ (eq. 3.45); `rolling_arm` l_rᵢ [m] (eq. 3.19, 0 = Hertz, eq. 3.22);
      `spin_lever` l_sᵢ [m] (eq. 3.24; 0 switches spin resistance off).
    - `gravity` g [m/s²] (inertial frame) and `preload` F_ext [N] on the sphere (eq. 3.37):
      they set the static normal forces.
    - `sign_sharpness` [rad/s]: width of the smooth sign functions (docs/model.md F10).
    - static: `rigid_contact`, `rigid_mount` (exact constraints, docs/model.md F6),
      `closure_sign` ("physical" default, or "printed", docs/model.md F5),
      `vibration_model` ("coupled" 3-D sphere centre, the default, exact for any layout,
      docs/model.md F13; or "thesis", the per-contact vector sum of §3.1.2, pinned where the
      thesis is reproduced),
      `excitation_form` ("kinematic" default: the contact spring acts on s − Δ − e, exact for
      the kinked printed profile; or "eq_3_3": the printed eq. 3.41 forcing −M_s r̈_w with r̈_w
      from eq. 3.3, which drops the impulses at the roller-gap edges, docs/model.md F4; thesis
      per-contact model only); `rolling_inertia` (coupled model only, default off): add the
      rolling added mass of the no-slip contacts to the sphere-centre block of the mass
      matrix (`rolling_added_mass`, docs/model.md F20).
    """

    layout: Layout
    shape: WheelShape
    sphere_mass: Float[Array, ""]
    platform_mass: Float[Array, ""]
    wheel_masses: Float[Array, " wheels"]
    wheel_inertias: Float[Array, " wheels"]
    sphere_inertia: Float[Array, "3 3"]
    com_offset: Float[Array, 3]
    contact_stiffness: Float[Array, " wheels"]
    contact_damping: Float[Array, " wheels"]
    mount_stiffness: Float[Array, " wheels"]
    mount_damping: Float[Array, " wheels"]
    closure_stiffness: Float[Array, " wheels"]
    closure_axis: Float[Array, 3]
    closure_axis_stiffness: Float[Array, ""]
    friction: Float[Array, " wheels"]
    rolling_arm: Float[Array, " wheels"]
    spin_lever: Float[Array, " wheels"]
    gravity: Float[Array, 3]
    preload: Float[Array, 3]
    sign_sharpness: Float[Array, ""]
    rigid_contact: bool = eqx.field(static=True, default=False)
    rigid_mount: bool = eqx.field(static=True, default=False)
    closure_sign: str = eqx.field(static=True, default="physical")
    vibration_model: str = eqx.field(static=True, default="coupled")
    excitation_form: str = eqx.field(static=True, default="kinematic")
    rolling_inertia: bool = eqx.field(static=True, default=False)

    def __check_init__(self):
        n = self.layout.num_wheels
        check_choice("closure_sign", self.closure_sign, CLOSURE_SIGNS)
        check_choice("vibration_model", self.vibration_model, VIBRATION_MODELS)
        check_choice("excitation_form", self.excitation_form, EXCITATION_FORMS)
        if self.excitation_form == "eq_3_3" and self.vibration_model != "thesis":
            raise ValueError(
                "`excitation_form` 'eq_3_3' exists for the thesis per-contact model "
                "only (vibration_model='thesis')."
            )
        if self.rolling_inertia and self.vibration_model != "coupled":
            raise ValueError(
                "`rolling_inertia` needs the 3-D sphere-centre coordinates of "
                "vibration_model='coupled' (the per-contact model has no lateral motion)."
            )
        if self.shape.num_wheels != n:
            raise ValueError(f"`shape` describes {self.shape.num_wheels} wheels, layout has {n}.")
        for name in ("sphere_mass", "platform_mass", "closure_axis_stiffness", "sign_sharpness"):
            check_shape(name, getattr(self, name), ())
        for name in ("com_offset", "closure_axis", "gravity", "preload"):
            check_shape(name, getattr(self, name), (3,))
        check_shape("sphere_inertia", self.sphere_inertia, (3, 3))
        wheel_fields = (
            "wheel_masses",
            "wheel_inertias",
            "contact_stiffness",
            "contact_damping",
            "mount_stiffness",
            "mount_damping",
            "closure_stiffness",
            "friction",
            "rolling_arm",
            "spin_lever",
        )
        for name in wheel_fields:
            check_shape(name, getattr(self, name), (n,))
        for name in ("sphere_mass", "wheel_masses", "wheel_inertias", "friction", "sign_sharpness"):
            check_positive(name, getattr(self, name))
        check_positive("platform_mass", self.platform_mass, allow_zero=True)
        for name in (
            "contact_stiffness",
            "contact_damping",
            "mount_stiffness",
            "mount_damping",
            "closure_stiffness",
            "closure_axis_stiffness",
            "rolling_arm",
            "spin_lever",
        ):
            check_positive(name, getattr(self, name), allow_zero=True)
        for name in ("sphere_inertia", "com_offset", "closure_axis", "gravity", "preload"):
            check_finite(name, getattr(self, name))

    @property
    def num_wheels(self) -> int:
        return self.layout.num_wheels

    @property
    def total_mass(self):
        """M_T = M_s + M_l + Σ mᵢ (eq. 3.38 with the sphere carried by the platform)."""
        return self.sphere_mass + self.platform_mass + jnp.sum(self.wheel_masses)


def _w(x, n):
    a = jnp.asarray(x, dtype=float)
    return jnp.full((n,), a) if a.ndim == 0 else a


def make_params(
    layout: Layout,
    shape: WheelShape | None = None,
    *,
    sphere_mass=5.0,
    platform_mass=5.0,
    wheel_mass=0.25,
    wheel_inertia=None,
    sphere_inertia=None,
    com_offset=(0.0, 0.0, 0.0),
    contact_stiffness=188208.0,
    contact_damping=0.0,
    mount_stiffness=2e5,
    mount_damping=50.0,
    closure_stiffness=0.0,
    closure_axis=(0.0, 0.0, 1.0),
    closure_axis_stiffness=0.0,
    friction=0.9,
    rolling_arm=0.0,
    spin_lever=0.0,
    gravity=(0.0, 0.0, 0.0),
    preload=(0.0, 0.0, 0.0),
    sign_sharpness=1e-3,
    rigid_contact=False,
    rigid_mount=False,
    closure_sign="physical",
    vibration_model="coupled",
    excitation_form="kinematic",
    rolling_inertia=False,
) -> PlatformParams:
    """Build `PlatformParams`, broadcasting scalars over wheels.

    Defaults are the chapter 3 verification platform (§3.2.1): M_s = 5 kg, M_l = 5 kg,
    m = 0.25 kg, K = 188 208 N/m, μ = 0.9; and these assumed values (docs/model.md F9):
    I_w = ½ m r² (solid disc), [I_s] = ⅔ M_s R² 𝟙 (thin spherical shell, the Atlas sphere is
    a shell), mount k = 2·10⁵ N/m and c = 50 N s/m (docs/model.md F14), K' = 0. The vibration
    model is the coupled one (docs/model.md F13); pass `vibration_model="thesis"` for the
    per-contact model of §3.1.2 (needed by `excitation_form="eq_3_3"`).
    """
    n = layout.num_wheels
    if shape is None:
        shape = WheelShape.standard(14.0, 0.4485, layout.wheel_radii, num_wheels=n)
    m = _w(wheel_mass, n)
    if wheel_inertia is None:
        wheel_inertia = 0.5 * m * layout.wheel_radii**2
    Ms = jnp.asarray(sphere_mass, dtype=float)
    if sphere_inertia is None:
        sphere_inertia = (2.0 / 3.0) * Ms * layout.sphere_radius**2 * jnp.eye(3)
    return PlatformParams(
        layout=layout,
        shape=shape,
        sphere_mass=Ms,
        platform_mass=jnp.asarray(platform_mass, dtype=float),
        wheel_masses=m,
        wheel_inertias=_w(wheel_inertia, n),
        sphere_inertia=jnp.asarray(sphere_inertia, dtype=float),
        com_offset=jnp.asarray(com_offset, dtype=float),
        contact_stiffness=_w(contact_stiffness, n),
        contact_damping=_w(contact_damping, n),
        mount_stiffness=_w(mount_stiffness, n),
        mount_damping=_w(mount_damping, n),
        closure_stiffness=_w(closure_stiffness, n),
        closure_axis=jnp.asarray(closure_axis, dtype=float),
        closure_axis_stiffness=jnp.asarray(closure_axis_stiffness, dtype=float),
        friction=_w(friction, n),
        rolling_arm=_w(rolling_arm, n),
        spin_lever=_w(spin_lever, n),
        gravity=jnp.asarray(gravity, dtype=float),
        preload=jnp.asarray(preload, dtype=float),
        sign_sharpness=jnp.asarray(sign_sharpness, dtype=float),
        rigid_contact=bool(rigid_contact),
        rigid_mount=bool(rigid_mount),
        closure_sign=closure_sign,
        vibration_model=vibration_model,
        excitation_form=excitation_form,
        rolling_inertia=bool(rolling_inertia),
    )


def thesis_orthogonal_params(eta=0.4485, profile="geometric", **kwargs) -> PlatformParams:
    """The §3.2.1 verification case: orthogonal layout, R = 1.22 m, r_b = 7.58 cm, 14 rollers.

    `profile` selects the standard wheels' gap profile (see `WheelShape`): the roller-level
    "geometric" envelope (default), or the printed eq. 3.11 ("thesis") to reproduce the
    thesis' figures, or "half_sine".
    """
    lay = orthogonal(sphere_radius=1.22, wheel_radius=0.0758)
    shape = WheelShape.standard(14.0, eta, 0.0758, profile=profile, num_wheels=3)
    return make_params(lay, shape, **kwargs)


def thesis_atlas_params(
    elevation_deg=40.0,
    wheel="standard",
    eta=0.4485,
    mecanum_roller_radius=9.0e-3,
    profile="geometric",
    **kwargs,
) -> PlatformParams:
    """Chapter 4 comparison platform: Atlas layout with standard (14 rollers, η = 0.4485) or
    Mecanum wheels (16 rollers, α = 45°) of the same diameter (r_b = 7.58 cm), chapter 3
    sphere (R = 1.22 m, M_s = 5 kg). The Mecanum roller radius exists only in the missing
    Fig. 4.2 (docs/model.md F8); 9 mm is an assumption documented in docs/model.md. `profile`
    selects the standard wheels' gap profile as in `thesis_orthogonal_params`.
    """
    el = math.radians(elevation_deg)
    if wheel == "standard":
        lay = atlas(el, sphere_radius=1.22, wheel_radius=0.0758)
        shape = WheelShape.standard(14.0, eta, 0.0758, profile=profile, num_wheels=3)
    elif wheel == "mecanum":
        lay = atlas(el, sphere_radius=1.22, wheel_radius=0.0758, roller_angle=math.pi / 4)
        shape = WheelShape.mecanum(16.0, mecanum_roller_radius, 0.0758, num_wheels=3)
    else:
        raise ValueError(f"`wheel` must be 'standard' or 'mecanum', got {wheel!r}.")
    return make_params(lay, shape, **kwargs)
