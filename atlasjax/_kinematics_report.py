"""The kinematic report of a layout (what `atlasjax kinematics` prints): Jacobian and its
inverse (eqs. 2.19, 2.36), the no-slip condition and its conditioning (§2.1.4), and, for
given wheel speeds, Ω, the slip ratios and indicator (eqs. 2.68-2.70), the transfer ratio ι
and the transmission effectiveness ξ."""

from __future__ import annotations

import jax.numpy as jnp

from . import _kinematics as K
from ._metrics import transfer_ratio, transmission_effectiveness
from ._status import status_message


def kinematics_report(layout, wheel_speeds=None) -> dict:
    """The report of `layout` (arrays; `aj` JSON writers turn it into plain types); with
    `wheel_speeds` [rad/s] also the motion they give."""
    cond = K.no_slip_condition(layout)
    out = {
        "num_wheels": layout.num_wheels,
        "jacobian": K.jacobian(layout),
        "inverse_jacobian": K.inverse_jacobian(layout),
        "determinant": cond.determinant,
        "singularity_measure": cond.measure,
        "singular_values": cond.singular_values,
        "condition_number": cond.condition_number,
        "isotropy": cond.isotropy,
        "no_slip_condition": bool(cond.no_slip),
        "status": int(cond.status),
        "status_message": status_message(cond.status),
    }
    if wheel_speeds is not None:
        w = jnp.asarray(wheel_speeds)
        Om = K.forward_kinematics(layout, w)
        out.update(
            wheel_speeds=w,
            sphere_angular_velocity=Om,
            slip_ratios=K.slip_ratios(layout, w, Om),
            slip_indicator=K.slip_indicator(layout, w, Om),
            transmission_ratio=transfer_ratio(layout, w, Om),
            transmission_effectiveness=transmission_effectiveness(layout, w, Om),
        )
    return out
