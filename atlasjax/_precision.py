"""The one place where atlasjax chooses its floating-point precision.

Importing :mod:`atlasjax` enables JAX's 64-bit mode (``jax_enable_x64``) unless the
environment variable ``ATLASJAX_ENABLE_X64=0`` is set before import. Every physics routine
derives its dtype from its inputs; nothing casts to ``float32`` internally. Contact
stiffnesses of 1e5 N/m against sub-millimetre displacements and 1e5-step scans need
float64 to keep round-off below the 1e-4 relative accuracy the tests demand.
"""

import os

import jax


def enable_x64() -> bool:
    """Enable float64 in JAX (idempotent). Returns whether x64 is now enabled."""
    if os.environ.get("ATLASJAX_ENABLE_X64", "1") != "0":
        jax.config.update("jax_enable_x64", True)
    return bool(jax.config.read("jax_enable_x64"))
