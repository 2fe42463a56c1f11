"""Sphere-wheel contact: Hertz contact, rolling and spin resistance (thesis §3.1.2).

Eqs. 3.12-3.17 (Hertz contact of the sphere and a roller), 3.18-3.22 (rolling resistance)
and 3.23-3.31 (spin resistance). The sign functions of eqs. 3.20 and 3.25 are replaced by
`smooth_sign` (docs/model.md F10) so that the torques are differentiable at zero speed.

Units: forces in N, lengths in m, moduli and pressures in Pa, angular velocities in
rad/s, torques in N·m. All functions are pure JAX, safe under `jit`, `vmap` and `grad`,
with finite gradients at zero normal force and at zero speed.

**Sign convention for the torques.** `spin_resistance_torque` and
`rolling_resistance_torque` return the torque the contact exerts *on the sphere*, and it
always resists the motion (Ω·T <= 0); it enters the sphere's moment balance with a plus
sign. The thesis is inconsistent here: eq. 3.40 subtracts ΣT_r and ΣT_s, while eqs.
3.19/3.20 and 3.29 already carry a minus sign, so the printed equations taken together
would make both torques *assist* the motion (eq. 3.25, without the minus, would resist).
We choose the physically resisting sign.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._custom_types import Array, ArrayLike, Float, WheelVec

_MATERIAL_FIELDS = ("E_sphere", "nu_sphere", "E_wheel", "nu_wheel")


def smooth_sign(
    x: Float[ArrayLike, "..."], sharpness: Float[ArrayLike, "..."]
) -> Float[Array, "..."]:
    """Smooth replacement tanh(x / sharpness) for sign(x) in eqs. 3.20 and 3.25.

    **Arguments:**

    - `x`: the argument.
    - `sharpness`: the width of the transition, in the units of `x`, > 0. As it goes to 0
      the result tends to sign(x).

    **Returns:**

    A value in (−1, 1) with the sign of `x`.
    """
    return jnp.tanh(x / sharpness)


def smooth_abs(
    x: Float[ArrayLike, "..."], sharpness: Float[ArrayLike, "..."]
) -> Float[Array, "..."]:
    """Smooth |x|: sqrt(x² + sharpness²) − sharpness, with a finite gradient at x = 0.

    Evaluated as x²/(sqrt(x² + s²) + s), which is identical and free of cancellation for
    small x. It is >= 0, vanishes at 0 and lies within `sharpness` of |x|.

    **Arguments:**

    - `x`: the argument.
    - `sharpness`: the smoothing width, in the units of `x`, > 0.

    **Returns:**

    The smoothed absolute value.
    """
    x = jnp.asarray(x)
    return x**2 / (jnp.sqrt(x**2 + sharpness**2) + sharpness)


def effective_modulus(
    E_s: Float[ArrayLike, "..."],
    nu_s: Float[ArrayLike, "..."],
    E_w: Float[ArrayLike, "..."],
    nu_w: Float[ArrayLike, "..."],
) -> Float[Array, "..."]:
    """Effective (contact) modulus E′ of the sphere and a wheel (eq. 3.16).

    E′ = E_s E_w / (E_s (1 − ν_w²) + E_w (1 − ν_s²)), i.e. 1/E′ = (1 − ν_s²)/E_s +
    (1 − ν_w²)/E_w.

    **Arguments:**

    - `E_s`, `nu_s`: Young's modulus (Pa) and Poisson ratio of the sphere.
    - `E_w`, `nu_w`: the same for the wheel's rollers.

    **Returns:**

    E′ (Pa).
    """
    return E_s * E_w / (E_s * (1.0 - nu_w**2) + E_w * (1.0 - nu_s**2))


def effective_radius(R: Float[ArrayLike, "..."], r: Float[ArrayLike, "..."]) -> Float[Array, "..."]:
    """Effective (relative) radius of curvature R′ = R r / (R + r) (eq. 3.17).

    **Arguments:**

    - `R`: the sphere radius (m).
    - `r`: the radius of curvature of the wheel (roller) at the contact (m).

    **Returns:**

    R′ (m).
    """
    return R * r / (R + r)


def _loaded(N: Float[ArrayLike, "..."]) -> tuple[Array, Array]:
    """(N > 0, N where loaded else 1): the inner half of the double-where guard."""
    N = jnp.asarray(N)
    loaded = N > 0.0
    return loaded, jnp.where(loaded, N, 1.0)


def hertz_contact_radius(
    N: Float[ArrayLike, "..."], R_eff: Float[ArrayLike, "..."], E_eff: Float[ArrayLike, "..."]
) -> Float[Array, "..."]:
    """Radius of the Hertz contact patch a = (3 N R′ / (4 E′))^(1/3) (eq. 3.13).

    **Arguments:**

    - `N`: normal force (N). N <= 0 (no contact) gives 0, with a zero gradient.
    - `R_eff`: effective radius R′ (m, eq. 3.17).
    - `E_eff`: effective modulus E′ (Pa, eq. 3.16).

    **Returns:**

    a (m).
    """
    loaded, N_safe = _loaded(N)
    return jnp.where(loaded, jnp.cbrt(3.0 * N_safe * R_eff / (4.0 * E_eff)), 0.0)


def hertz_peak_pressure(
    N: Float[ArrayLike, "..."], R_eff: Float[ArrayLike, "..."], E_eff: Float[ArrayLike, "..."]
) -> Float[Array, "..."]:
    """Peak Hertz pressure p₀ = 3 N / (2π a²) (eq. 3.14), at the patch centre.

    Evaluated in closed form as p₀ = (6 N E′² / (π³ R′²))^(1/3).

    **Arguments:**

    - `N`: normal force (N). N <= 0 gives 0, with a zero gradient.
    - `R_eff`: effective radius R′ (m).
    - `E_eff`: effective modulus E′ (Pa).

    **Returns:**

    p₀ (Pa).
    """
    loaded, N_safe = _loaded(N)
    p0 = jnp.cbrt(6.0 * N_safe * E_eff**2 / (jnp.pi**3 * R_eff**2))
    return jnp.where(loaded, p0, 0.0)


def hertz_deflection(
    N: Float[ArrayLike, "..."], R_eff: Float[ArrayLike, "..."], E_eff: Float[ArrayLike, "..."]
) -> Float[Array, "..."]:
    """Hertz approach of the two bodies δ = (9 N² / (16 R′ E′²))^(1/3) = a²/R′ (eq. 3.15).

    **Arguments:**

    - `N`: normal force (N). N <= 0 gives 0, with a zero gradient.
    - `R_eff`: effective radius R′ (m).
    - `E_eff`: effective modulus E′ (Pa).

    **Returns:**

    δ (m).
    """
    loaded, N_safe = _loaded(N)
    delta = jnp.cbrt(9.0 * N_safe**2 / (16.0 * R_eff * E_eff**2))
    return jnp.where(loaded, delta, 0.0)


def hertz_tangent_stiffness(
    N: Float[ArrayLike, "..."], R_eff: Float[ArrayLike, "..."], E_eff: Float[ArrayLike, "..."]
) -> Float[Array, "..."]:
    """Tangent (linearised) normal stiffness dN/dδ of the Hertz contact.

    Inverting eq. 3.15 gives N = (4/3) E′ √R′ δ^(3/2), so dN/dδ = (3/2) N/δ = 2 E′ a with
    a from eq. 3.13. This is the stiffness to use for a linear spring K_i about a preload.

    **Arguments:**

    - `N`: normal force (N). N <= 0 gives 0, with a zero gradient.
    - `R_eff`: effective radius R′ (m).
    - `E_eff`: effective modulus E′ (Pa).

    **Returns:**

    dN/dδ (N/m).
    """
    return 2.0 * E_eff * hertz_contact_radius(N, R_eff, E_eff)


def spin_lever(
    N: Float[ArrayLike, "..."], R_eff: Float[ArrayLike, "..."], E_eff: Float[ArrayLike, "..."]
) -> Float[Array, "..."]:
    """Effective spin lever of a Hertz contact l_s = (3π/16) a (eq. 3.30).

    Integrating μ p r over the Hertz patch (eqs. 3.27-3.28) gives T_s = μ N l_s.

    **Arguments:**

    - `N`: normal force (N). N <= 0 gives 0.
    - `R_eff`: effective radius R′ (m).
    - `E_eff`: effective modulus E′ (Pa).

    **Returns:**

    l_s (m).
    """
    return (3.0 * jnp.pi / 16.0) * hertz_contact_radius(N, R_eff, E_eff)


def _resisting_torque(
    Omega: Float[ArrayLike, "3"],
    axis: Float[ArrayLike, "*contacts 3"],
    magnitude: Float[Array, "..."],
    sharpness: Float[ArrayLike, "..."],
) -> Float[Array, "*contacts 3"]:
    """−magnitude · smooth_sign(Ω·axis) · axis, broadcast over contacts."""
    Omega = jnp.asarray(Omega)
    axis = jnp.asarray(axis)
    rate = jnp.sum(axis * Omega, axis=-1)
    return -(magnitude * smooth_sign(rate, sharpness))[..., None] * axis


def spin_resistance_torque(
    Omega: Float[ArrayLike, "3"],
    R_hat: Float[ArrayLike, "*contacts 3"],
    N: Float[ArrayLike, "..."],
    mu: Float[ArrayLike, "..."],
    lever: Float[ArrayLike, "..."],
    sharpness: Float[ArrayLike, "..."],
) -> Float[Array, "*contacts 3"]:
    """Spin resistance torque on the sphere at each contact (eqs. 3.25, 3.29).

    T_s,i = −μ_i N_i l_s,i smooth_sign(Ω·R̂_i) R̂_i: it acts about the contact normal R̂_i
    and opposes the spin rate Ω·R̂_i (see the module docstring for the sign convention).
    A contact with N_i <= 0 carries no torque.

    **Arguments:**

    - `Omega`: the sphere's angular velocity Ω (rad/s), shape (3,).
    - `R_hat`: unit contact normals R̂_i, shape (3,) for one contact or (wheels, 3).
    - `N`: normal forces N_i (N), shape () or (wheels,).
    - `mu`: friction coefficients μ_i, shape () or (wheels,).
    - `lever`: spin levers l_s,i (m), e.g. from `spin_lever`, shape () or (wheels,).
    - `sharpness`: smooth-sign width in rad/s, > 0.

    **Returns:**

    The torque (N·m), shape (3,) or (wheels, 3). Sum over wheels with
    `total_spin_resistance_torque` (eq. 3.31).
    """
    magnitude = mu * jnp.maximum(jnp.asarray(N), 0.0) * lever
    return _resisting_torque(Omega, R_hat, magnitude, sharpness)


def total_spin_resistance_torque(
    Omega: Float[ArrayLike, "3"],
    R_hat: Float[ArrayLike, "wheels 3"],
    N: Float[ArrayLike, "..."],
    mu: Float[ArrayLike, "..."],
    lever: Float[ArrayLike, "..."],
    sharpness: Float[ArrayLike, "..."],
) -> Float[Array, "3"]:
    """Total spin resistance torque on the sphere, T_s = Σ_i T_s,i (eq. 3.31).

    **Arguments:**

    As `spin_resistance_torque`, with `R_hat` of shape (wheels, 3) and `N`, `mu`, `lever`
    of shape (wheels,) or scalars.

    **Returns:**

    The torque (N·m), shape (3,).
    """
    return jnp.sum(spin_resistance_torque(Omega, R_hat, N, mu, lever, sharpness), axis=-2)


def rolling_resistance_torque(
    Omega: Float[ArrayLike, "3"],
    Omega_hat: Float[ArrayLike, "*contacts 3"],
    N: Float[ArrayLike, "..."],
    arm: Float[ArrayLike, "..."],
    sharpness: Float[ArrayLike, "..."],
) -> Float[Array, "*contacts 3"]:
    """Rolling resistance torque on the sphere at each contact (eqs. 3.18-3.20).

    T_r,i = −N_i l_r,i smooth_sign(Ω·Ω̂_i) Ω̂_i, about the wheel's rolling axis Ω̂_i,
    opposing the rolling rate Ω·Ω̂_i. The sign is the physical, resisting one: the printed
    signs of eqs. 3.19/3.20 combined with the "−ΣT_r" of eq. 3.40 would make the torque
    assist the motion. For the symmetric Hertz patch l_r = 0 (eqs. 3.21-3.22); the thesis
    takes l_r = a for demonstration. A contact with N_i <= 0 carries no torque.

    **Arguments:**

    - `Omega`: the sphere's angular velocity Ω (rad/s), shape (3,).
    - `Omega_hat`: unit rolling axes Ω̂_i, shape (3,) for one contact or (wheels, 3).
    - `N`: normal forces N_i (N), shape () or (wheels,).
    - `arm`: rolling moment arms l_r,i (m), shape () or (wheels,).
    - `sharpness`: smooth-sign width in rad/s, > 0.

    **Returns:**

    The torque (N·m), shape (3,) or (wheels, 3). Sum over wheels with
    `total_rolling_resistance_torque`.
    """
    magnitude = jnp.maximum(jnp.asarray(N), 0.0) * arm
    return _resisting_torque(Omega, Omega_hat, magnitude, sharpness)


def total_rolling_resistance_torque(
    Omega: Float[ArrayLike, "3"],
    Omega_hat: Float[ArrayLike, "wheels 3"],
    N: Float[ArrayLike, "..."],
    arm: Float[ArrayLike, "..."],
    sharpness: Float[ArrayLike, "..."],
) -> Float[Array, "3"]:
    """Total rolling resistance torque on the sphere, Σ_i T_r,i (eqs. 3.20, 3.40).

    **Arguments:**

    As `rolling_resistance_torque`, with `Omega_hat` of shape (wheels, 3).

    **Returns:**

    The torque (N·m), shape (3,).
    """
    return jnp.sum(rolling_resistance_torque(Omega, Omega_hat, N, arm, sharpness), axis=-2)


def _as_float_array(x: ArrayLike) -> Array:
    """Convert to a JAX array with a floating dtype (integers go to the default float)."""
    x = jnp.asarray(x)
    dtype = x.dtype if jnp.issubdtype(x.dtype, jnp.floating) else jnp.result_type(float)
    return jnp.asarray(x, dtype=dtype)  # an explicit dtype also drops weak typing (no retrace)


class ContactMaterial(eqx.Module):
    """Elastic properties of the sphere and the wheels' rollers, one entry per wheel.

    **Fields:**

    - `E_sphere`, `nu_sphere`: Young's modulus (Pa) and Poisson ratio of the sphere.
    - `E_wheel`, `nu_wheel`: the same for each wheel's rollers.

    Each of shape (wheels,).

    **Raises:**

    `ValueError` naming the field for mismatched shapes and, for concrete values, for NaN,
    a modulus <= 0 or a Poisson ratio outside (−1, 0.5].
    """

    E_sphere: WheelVec = eqx.field(converter=_as_float_array)
    nu_sphere: WheelVec = eqx.field(converter=_as_float_array)
    E_wheel: WheelVec = eqx.field(converter=_as_float_array)
    nu_wheel: WheelVec = eqx.field(converter=_as_float_array)

    def __check_init__(self):
        reference = self.E_sphere.shape
        for name in _MATERIAL_FIELDS:
            shape = getattr(self, name).shape
            if shape != reference:
                raise ValueError(
                    f"{name} has shape {shape}, expected {reference} (the shape of E_sphere)"
                )
        values = [getattr(self, name) for name in _MATERIAL_FIELDS]
        if any(isinstance(value, jax.core.Tracer) for value in values):
            return  # value checks need concrete values
        for name, value in zip(_MATERIAL_FIELDS, values):
            value = np.asarray(value)  # host-side checks: no XLA compilation
            if np.any(np.isnan(value)):
                raise ValueError(f"{name} contains NaN: {value}")
            if name.startswith("E_") and np.any(value <= 0.0):
                raise ValueError(f"{name} must be positive, got {value}")
            if name.startswith("nu_") and np.any((value <= -1.0) | (value > 0.5)):
                raise ValueError(f"{name} must lie in (-1, 0.5], got {value}")

    @classmethod
    def default(cls, num_wheels: int = 3) -> "ContactMaterial":
        """Default materials, assumed, not from the thesis (it gives no values).

        A glass-fibre composite sphere shell, E = 20 GPa, ν = 0.3, and polyurethane
        rollers, E = 0.1 GPa, ν = 0.45. Replace them with measured values where known.

        **Arguments:**

        - `num_wheels`: the number of wheels.

        **Returns:**

        A `ContactMaterial` with (num_wheels,) arrays.
        """
        ones = jnp.ones((num_wheels,))
        return cls(
            E_sphere=20e9 * ones, nu_sphere=0.3 * ones, E_wheel=0.1e9 * ones, nu_wheel=0.45 * ones
        )

    def effective_modulus(self) -> WheelVec:
        """E′ per wheel (eq. 3.16), in Pa."""
        return effective_modulus(self.E_sphere, self.nu_sphere, self.E_wheel, self.nu_wheel)
