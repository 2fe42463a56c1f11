"""Built-in layouts from the thesis (chapter 2).

- `orthogonal` — eqs. 2.37-2.43 (Fig. 2.2).
- `atlas` — eqs. 2.44-2.49 (convention "2.44", the default) or eqs. 2.94-2.98
  (convention "2.94", wheels 2 and 3 swapped and actuation directions flipped; docs/model.md F1).
- `collinear` — eqs. 2.99-2.100 (Fig. 2.10), a triple-race layout meeting eqs. 2.83-2.86.
- `orthogonal6` — eqs. 2.101-2.110 (Fig. 2.11), six wheels.
- `atlas_demonstrator` — the dual-race Atlas demonstrator of §2.2.2 (R = 15 cm,
  r_r = 4.85 mm, d = 12.5 mm, r = 25 mm, 2N = 16, θ = 40°).
"""

from __future__ import annotations

import math

import jax.numpy as jnp

from ._layout import Layout, contact_frame

#: The names `preset` accepts.
PRESETS = ("orthogonal", "atlas", "collinear", "orthogonal6", "atlas_demonstrator")


def orthogonal(
    *,
    sphere_radius=1.22,
    wheel_radius=0.0758,
    roller_angle=jnp.pi / 2,
    race_type="single",
    **kwargs,
) -> Layout:
    """Orthogonal case: R̂ = (î, ĵ, k̂), v̂ = (k̂, î, ĵ) (eqs. 2.37-2.40).

    Defaults are the chapter 3 verification platform (R = 1.22 m, r = 7.58 cm).
    """
    Rh = jnp.eye(3)
    vh = jnp.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]])
    return Layout.from_vectors(
        Rh,
        vh,
        sphere_radius=sphere_radius,
        wheel_radii=wheel_radius,
        roller_angles=roller_angle,
        race_types=race_type,
        **kwargs,
    )


def atlas(
    elevation=math.radians(40.0),
    *,
    convention="2.44",
    sphere_radius=1.22,
    wheel_radius=0.0758,
    roller_angle=jnp.pi / 2,
    race_type="single",
    **kwargs,
) -> Layout:
    """Atlas layout: three wheels at 120° below the equator at elevation θ (Fig. 2.3).

    `convention="2.44"` gives eqs. 2.44-2.45; `"2.94"` gives eqs. 2.94-2.95 (wheels 2 and 3
    swapped, actuation directions flipped). Both are valid layouts (docs/model.md F1).
    """
    if convention == "2.44":
        az = jnp.array([0.0, 2 * jnp.pi / 3, 4 * jnp.pi / 3])
        tilt = jnp.zeros(3)
    elif convention == "2.94":
        az = jnp.array([0.0, 4 * jnp.pi / 3, 2 * jnp.pi / 3])
        tilt = jnp.full((3,), jnp.pi)
    else:
        raise ValueError(f"`convention` must be '2.44' or '2.94', got {convention!r}.")
    lat = -jnp.asarray(elevation, dtype=float) * jnp.ones(3)
    Rh, vh = contact_frame(az, lat, tilt)
    return Layout.from_vectors(
        Rh,
        vh,
        sphere_radius=sphere_radius,
        wheel_radii=wheel_radius,
        roller_angles=roller_angle,
        race_types=race_type,
        **kwargs,
    )


def collinear(*, sphere_radius=1.0, wheel_radius=0.05, race_type="triple", **kwargs) -> Layout:
    """Collinear case (eqs. 2.99-2.100): contacts in the XY plane, Ω̂ = (ĵ, k̂, î).

    v̂ᵢ = Ω̂ᵢ × R̂ᵢ so that R̂ᵢ × v̂ᵢ = Ω̂ᵢ.
    """
    s = math.sqrt(0.5)
    Rh = jnp.array([[1.0, 0, 0], [s, s, 0], [0, 1, 0]])
    Om = jnp.array([[0.0, 1, 0], [0, 0, 1], [1, 0, 0]])
    vh = jnp.cross(Om, Rh)
    kwargs.setdefault("race_offsets", 0.02)
    kwargs.setdefault("roller_radii", 0.005)
    return Layout.from_vectors(
        Rh,
        vh,
        sphere_radius=sphere_radius,
        wheel_radii=wheel_radius,
        race_types=race_type,
        **kwargs,
    )


def orthogonal6(*, sphere_radius=1.0, wheel_radius=0.05, **kwargs) -> Layout:
    """Six-wheel orthogonal case (eqs. 2.101-2.105): wheels 4-6 antipodal to 1-3."""
    Rh = jnp.concatenate([jnp.eye(3), -jnp.eye(3)])
    v = jnp.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]])
    vh = jnp.concatenate([v, -v])
    return Layout.from_vectors(
        Rh, vh, sphere_radius=sphere_radius, wheel_radii=wheel_radius, **kwargs
    )


def atlas_demonstrator(elevation=math.radians(40.0), *, convention="2.44") -> Layout:
    """The dual-race Atlas demonstrator of §2.2.2 (numbers above eq. 2.77, Table 2.1)."""
    return atlas(
        elevation,
        convention=convention,
        sphere_radius=0.15,
        wheel_radius=0.025,
        race_type="dual",
        race_offsets=0.0125,
        roller_radii=0.00485,
        rollers_per_race=8.0,
    )


def preset(name: str, **kwargs) -> Layout:
    """Look a preset up by name (one of `PRESETS`)."""
    table = {
        "orthogonal": orthogonal,
        "atlas": atlas,
        "collinear": collinear,
        "orthogonal6": orthogonal6,
        "atlas_demonstrator": atlas_demonstrator,
    }
    if name not in table:
        raise ValueError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}.")
    return table[name](**kwargs)
