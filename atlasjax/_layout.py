"""The wheel layout: where each omnidirectional wheel touches the sphere and how it drives.

Frames and signs (thesis §2.1, Fig. 2.1): an inertial frame at the geometric centre of the
sphere. ``contact_dirs[i]`` is the unit vector R̂ᵢ from the sphere centre to contact i
(eq. 2.6); ``actuation_dirs[i]`` is the unit actuation direction v̂ᵢ of wheel i at the
contact, tangent to the sphere (eq. 2.2), so that a wheel speed ωᵢ > 0 drives the wheel's
contact point with velocity ωᵢ rᵢ v̂ᵢ (eqs. 2.8-2.9). The induced direction is
Ω̂ᵢ = R̂ᵢ × v̂ᵢ (eq. 2.11), which is also the direction of the wheel's axle.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ._custom_types import Array, Float
from ._validation import check_choice, check_finite, check_positive, check_shape, concrete

RACE_TYPES = ("single", "dual", "triple")
_UNIT_TOL = 1e-6


def _as_wheel_array(name, value, n):
    arr = jnp.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = jnp.full((n,), arr)
    check_shape(name, arr, (n,))
    return arr


class Layout(eqx.Module):
    """A sphere of radius R driven by n omnidirectional wheels (any type).

    **Fields** (SI units, angles in radians):

    - `sphere_radius`: R [m].
    - `contact_dirs`: R̂ᵢ, shape (wheels, 3), unit.
    - `actuation_dirs`: v̂ᵢ, shape (wheels, 3), unit and perpendicular to R̂ᵢ.
    - `wheel_radii`: rᵢ [m], the nominal (base) wheel radius r_b of chapter 3.
    - `roller_angles`: αᵢ, angle between roller axis and wheel axis (eq. 2.113): π/2 for a
      standard omni wheel, π/4 for a Mecanum wheel; any value in (0, π).
    - `race_offsets`: d [m], distance between the races of a dual- or triple-race wheel
      (eq. 2.59; 0 for a single race).
    - `roller_radii`: r_r [m], radius of the race rollers (eq. 2.59).
    - `rollers_per_race`: N, rollers on one race (a dual-race wheel has 2N rollers, eq. 2.56).
    - `race_types`: static tuple of "single" | "dual" | "triple", one per wheel.
    """

    sphere_radius: Float[Array, ""]
    contact_dirs: Float[Array, "wheels 3"]
    actuation_dirs: Float[Array, "wheels 3"]
    wheel_radii: Float[Array, " wheels"]
    roller_angles: Float[Array, " wheels"]
    race_offsets: Float[Array, " wheels"]
    roller_radii: Float[Array, " wheels"]
    rollers_per_race: Float[Array, " wheels"]
    race_types: tuple[str, ...] = eqx.field(static=True)

    def __check_init__(self):
        n = len(self.race_types)
        if n < 3:
            raise ValueError(f"`race_types`: a layout needs at least 3 wheels, got {n}.")
        for rt in self.race_types:
            check_choice("race_types", rt, RACE_TYPES)
        check_shape("sphere_radius", self.sphere_radius, ())
        check_shape("contact_dirs", self.contact_dirs, (n, 3))
        check_shape("actuation_dirs", self.actuation_dirs, (n, 3))
        for name in (
            "wheel_radii",
            "roller_angles",
            "race_offsets",
            "roller_radii",
            "rollers_per_race",
        ):
            check_shape(name, getattr(self, name), (n,))
        check_positive("sphere_radius", self.sphere_radius)
        check_positive("wheel_radii", self.wheel_radii)
        check_positive("race_offsets", self.race_offsets, allow_zero=True)
        check_positive("roller_radii", self.roller_radii, allow_zero=True)
        check_finite("roller_angles", self.roller_angles)
        al = concrete(self.roller_angles)
        if al is not None and (np.any(al <= 0) or np.any(al >= np.pi)):
            raise ValueError(f"`roller_angles` must lie strictly between 0 and pi rad, got {al!r}.")
        nr = concrete(self.rollers_per_race)
        if nr is not None and np.any(~np.isfinite(nr) | (nr < 1)):
            raise ValueError(f"`rollers_per_race` must be >= 1, got {nr!r}.")
        _check_unit("contact_dirs", self.contact_dirs)
        _check_unit("actuation_dirs", self.actuation_dirs)
        Rh = concrete(self.contact_dirs)
        vh = concrete(self.actuation_dirs)
        if Rh is not None and vh is not None:
            dots = np.abs(np.sum(Rh * vh, axis=-1))
            if np.any(dots > _UNIT_TOL):
                i = int(np.argmax(dots))
                raise ValueError(
                    f"`actuation_dirs[{i}]` must be perpendicular to `contact_dirs[{i}]` "
                    f"(tangent to the sphere); |R.v| = {dots[i]:.3g}."
                )
        d = concrete(self.race_offsets)
        R = concrete(self.sphere_radius)
        rr = concrete(self.roller_radii)
        if d is not None and R is not None and rr is not None and np.any(d >= 2 * (R + rr)):
            raise ValueError("`race_offsets` must be smaller than 2 (R + r_r) (eq. 2.59).")

    @property
    def num_wheels(self) -> int:
        return len(self.race_types)

    @property
    def induced_dirs(self) -> Float[Array, "wheels 3"]:
        """Ω̂ᵢ = R̂ᵢ × v̂ᵢ (eq. 2.11)."""
        return jnp.cross(self.contact_dirs, self.actuation_dirs)

    @property
    def contact_points(self) -> Float[Array, "wheels 3"]:
        """Contact positions R R̂ᵢ [m] (eq. 2.6)."""
        return self.sphere_radius * self.contact_dirs

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_vectors(
        cls,
        contact_dirs,
        actuation_dirs,
        *,
        sphere_radius=1.0,
        wheel_radii=0.05,
        roller_angles=jnp.pi / 2,
        race_types="single",
        race_offsets=0.0,
        roller_radii=0.0,
        rollers_per_race=8.0,
    ) -> Layout:
        """Build a layout from unit contact and actuation vectors (shape (wheels, 3)).

        Scalars broadcast over wheels. Vectors must already be unit and mutually
        perpendicular: a clear `ValueError` names the offending field otherwise.
        """
        Rh = jnp.asarray(contact_dirs, dtype=float)
        vh = jnp.asarray(actuation_dirs, dtype=float)
        if Rh.ndim != 2 or Rh.shape[-1] != 3:
            raise ValueError(f"`contact_dirs` must have shape (wheels, 3), got {Rh.shape}.")
        n = Rh.shape[0]
        if isinstance(race_types, str):
            race_types = (race_types,) * n
        race_types = tuple(race_types)
        if len(race_types) != n:
            raise ValueError(f"`race_types` must have {n} entries, got {len(race_types)}.")
        return cls(
            sphere_radius=jnp.asarray(sphere_radius, dtype=float),
            contact_dirs=Rh,
            actuation_dirs=vh,
            wheel_radii=_as_wheel_array("wheel_radii", wheel_radii, n),
            roller_angles=_as_wheel_array("roller_angles", roller_angles, n),
            race_offsets=_as_wheel_array("race_offsets", race_offsets, n),
            roller_radii=_as_wheel_array("roller_radii", roller_radii, n),
            rollers_per_race=_as_wheel_array("rollers_per_race", rollers_per_race, n),
            race_types=race_types,
        )

    @classmethod
    def from_angles(cls, azimuth, latitude, tilt, **kwargs) -> Layout:
        """Build a layout from contact azimuth, latitude and actuation tilt [rad].

        The contact direction is R̂ = (cos φ cos λ, cos φ sin λ, sin φ) for azimuth λ and
        latitude φ (negative below the equator; the thesis' Atlas elevation θ is φ = −θ).
        The actuation direction is v̂ = cos τ ê_λ + sin τ ê_φ with the local east
        ê_λ = (−sin λ, cos λ, 0) and north ê_φ = (−sin φ cos λ, −sin φ sin λ, cos φ), so
        τ = 0 reproduces eq. 2.45 and τ = π the convention of eq. 2.95.
        Differentiable in all three angles; keyword arguments go to `from_vectors`.
        """
        Rh, vh = contact_frame(azimuth, latitude, tilt)
        return cls.from_vectors(Rh, vh, **kwargs)


def contact_frame(azimuth, latitude, tilt):
    """Unit contact and actuation vectors from angles (see `Layout.from_angles`)."""
    az = jnp.asarray(azimuth, dtype=float)
    lat = jnp.asarray(latitude, dtype=float)
    tau = jnp.asarray(tilt, dtype=float)
    az, lat, tau = jnp.broadcast_arrays(az, lat, tau)
    ca, sa, cl, sl = jnp.cos(az), jnp.sin(az), jnp.cos(lat), jnp.sin(lat)
    Rh = jnp.stack([cl * ca, cl * sa, sl], axis=-1)
    east = jnp.stack([-sa, ca, jnp.zeros_like(sa)], axis=-1)
    north = jnp.stack([-sl * ca, -sl * sa, cl], axis=-1)
    vh = jnp.cos(tau)[..., None] * east + jnp.sin(tau)[..., None] * north
    return Rh, vh


def layout_angles(layout: Layout):
    """Inverse of `contact_frame`: (azimuth, latitude, tilt) of each wheel [rad]."""
    Rh, vh = layout.contact_dirs, layout.actuation_dirs
    lat = jnp.arcsin(jnp.clip(Rh[:, 2], -1.0, 1.0))
    az = jnp.arctan2(Rh[:, 1], Rh[:, 0])
    _, east = contact_frame(az, lat, jnp.zeros_like(az))
    _, north = contact_frame(az, lat, jnp.full_like(az, jnp.pi / 2))
    tilt = jnp.arctan2(jnp.sum(vh * north, -1), jnp.sum(vh * east, -1))
    return az, lat, tilt


def rotate_layout(layout: Layout, rotation: Float[Array, "3 3"]) -> Layout:
    """Rigidly rotate the whole layout by a rotation matrix (contacts and actuations)."""
    return eqx.tree_at(
        lambda l: (l.contact_dirs, l.actuation_dirs),
        layout,
        (layout.contact_dirs @ rotation.T, layout.actuation_dirs @ rotation.T),
    )


def _check_unit(name, x):
    v = concrete(x)
    if v is None:
        return
    if not np.all(np.isfinite(v)):
        raise ValueError(f"`{name}` contains NaN or infinite values.")
    norms = np.linalg.norm(v, axis=-1)
    if np.any(norms < 1e-12):
        i = int(np.argmin(norms))
        raise ValueError(f"`{name}[{i}]` is a zero vector; it must be a unit vector.")
    if np.any(np.abs(norms - 1) > _UNIT_TOL):
        i = int(np.argmax(np.abs(norms - 1)))
        raise ValueError(f"`{name}[{i}]` must be a unit vector, has norm {norms[i]:.6g}.")
