"""The one status code of every result: kinematics, simulation, Monte Carlo samples and
optimisation (`Status`, an `IntEnum`, so a code is also a plain int inside jit/vmap).

Codes are shared: 1 always means a non-finite value, 2 an unstable vibration model, and so
on, whichever layer reports it. The simulator's codes 0-2 are unchanged; the kinematic
codes moved to this numbering (singular 1 → 3, ill-conditioned 2 → 4, non-finite 3 → 1).
"""

from __future__ import annotations

import enum


class Status(enum.IntEnum):
    """The status codes shared by every layer (module docstring); `.message` explains one."""

    OK = 0
    NONFINITE = 1
    UNSTABLE = 2
    SINGULAR = 3
    ILL_CONDITIONED = 4
    UNRESOLVED = 5

    @property
    def message(self) -> str:
        return MESSAGES[self]


MESSAGES = {
    Status.OK: "ok",
    Status.NONFINITE: "non-finite state, input or result (check parameters and time step)",
    # what the check knows (`_simulate._unstable`): a negative eigenvalue of the reduced
    # model's mass-normalised stiffness, whatever parameter produced it
    Status.UNSTABLE: "the linear vibration model is unstable: its stiffness matrix has a "
    "negative eigenvalue (a mode that diverges instead of vibrating)",
    Status.SINGULAR: "singular: the no-slip condition fails (rows of [A] linearly dependent)",
    Status.ILL_CONDITIONED: "ill-conditioned: near a singularity",
    Status.UNRESOLVED: "the roller-pass frequency is not resolved by the time step",
}


def status_message(code) -> str:
    """The message of a status code (any layer)."""
    try:
        return Status(int(code)).message
    except ValueError:
        return f"unknown status {int(code)}"
