"""atlasjax: differentiable simulation of spheres driven by omnidirectional wheels.

The public surface is re-exported here; the implementation lives in private modules,
one thesis concept per file. Importing this package enables float64 (see ``_precision``).
"""

from ._precision import enable_x64 as _enable_x64

_enable_x64()

__version__ = "0.1.0"
