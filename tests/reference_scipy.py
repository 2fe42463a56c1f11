"""The independent NumPy/SciPy reference of the vibration model, for the tests.

The implementation lives in `atlasjax._reproduce._scipy_reference` (the reproduction report
runs it live, docs/reproduction.md); it imports only NumPy and SciPy, nothing of the JAX
fast path, so it stays an independent second implementation. This module re-exports it
under the name the tests and benchmarks have always imported.
"""

from atlasjax._reproduce._scipy_reference import *  # noqa: F403
from atlasjax._reproduce._scipy_reference import __all__  # noqa: F401
