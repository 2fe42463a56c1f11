"""Input schedules: wheel speeds, wheel torques and platform forces as tables over time.

A `Schedule` holds sample times and values with a static interpolation rule:
"step" (piecewise constant, right-continuous; the value at tₖ holds until tₖ₊₁) or
"linear" (linear interpolation); the last value is held after the last time.
Thesis Table 2.1 does not say which it means (docs/model.md F3), so both are offered.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._custom_types import Array, Float
from ._validation import check_choice, concrete

INTERPOLATIONS = ("step", "linear")


class Schedule(eqx.Module):
    """Tabulated input u(t): `times` (K,), `values` (K, m), `interpolation` static."""

    times: Float[Array, " K"]
    values: Float[Array, "K m"]
    interpolation: str = eqx.field(static=True, default="linear")

    def __check_init__(self):
        check_choice("interpolation", self.interpolation, INTERPOLATIONS)
        if jnp.ndim(self.times) != 1:
            raise ValueError(f"schedule `times` must be 1-D, got shape {jnp.shape(self.times)}.")
        if jnp.ndim(self.values) != 2 or jnp.shape(self.values)[0] != jnp.shape(self.times)[0]:
            raise ValueError(
                f"schedule `values` must have shape (len(times), m) = ({jnp.shape(self.times)[0]}"
                f", m), got {jnp.shape(self.values)}."
            )
        t = concrete(self.times)
        v = concrete(self.values)
        if t is not None and (not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0)):
            raise ValueError("schedule `times` must be finite and strictly increasing.")
        if v is not None and not np.all(np.isfinite(v)):
            raise ValueError("schedule `values` contains NaN or infinite entries.")

    @property
    def width(self) -> int:
        return int(jnp.shape(self.values)[1])

    @classmethod
    def constant(cls, value) -> Schedule:
        v = jnp.atleast_1d(jnp.asarray(value, dtype=float))
        return cls(jnp.zeros(1), v[None, :], "step")

    def __call__(self, t):
        """u(t), shape (m,)."""
        return schedule_value(self, t)

    def rate(self, t):
        """du/dt (piecewise constant for "linear", 0 for "step"; impulses are ignored)."""
        if self.interpolation == "step" or self.times.shape[0] == 1:
            return jnp.zeros(self.values.shape[1], self.values.dtype)
        k = _segment(self.times, t)
        inside = (t >= self.times[0]) & (t < self.times[-1])
        slope = (self.values[k + 1] - self.values[k]) / (self.times[k + 1] - self.times[k])
        return jnp.where(inside, slope, 0.0)

    def integral(self, t):
        """∫_{t₀}^{t} u dt exactly (values before t₀ are taken as the first value)."""
        return schedule_integral(self, t)


def _segment(times, t):
    n = times.shape[0]
    return jnp.clip(jnp.searchsorted(times, t, side="right") - 1, 0, max(n - 2, 0))


def schedule_value(s: Schedule, t):
    if s.times.shape[0] == 1:
        return s.values[0]
    if s.interpolation == "step":
        k = jnp.clip(jnp.searchsorted(s.times, t, side="right") - 1, 0, s.times.shape[0] - 1)
        return s.values[k]
    return jax.vmap(lambda col: jnp.interp(t, s.times, col))(s.values.T)


def schedule_integral(s: Schedule, t):
    times, vals = s.times, s.values
    if times.shape[0] == 1:
        return vals[0] * (t - times[0])
    dt = jnp.diff(times)
    if s.interpolation == "step":
        seg = vals[:-1] * dt[:, None]
    else:
        seg = 0.5 * (vals[:-1] + vals[1:]) * dt[:, None]
    cum = jnp.concatenate([jnp.zeros((1, vals.shape[1]), vals.dtype), jnp.cumsum(seg, 0)])
    k = _segment(times, t)
    tau = t - times[k]
    tau_in = jnp.minimum(tau, dt[k])  # beyond the last time the last value holds
    w0 = vals[k]
    if s.interpolation == "step":
        part = w0 * tau_in + vals[k + 1] * (tau - tau_in)
    else:
        slope = (vals[k + 1] - w0) / dt[k]
        part = w0 * tau_in + 0.5 * slope * tau_in**2 + vals[k + 1] * (tau - tau_in)
    return cum[k] + part
