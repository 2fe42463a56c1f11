"""Shape-annotated array aliases used across atlasjax (one place, as in diffrax).

Named dimensions: ``wheels`` (number of wheels n), ``rows`` (contact rows, e.g. 3..6 for
triple-race wheels), ``time`` (saved samples), ``state`` (flattened ODE state).
Runtime shape checking is switched on in tests only (see ``tests/conftest.py``).
"""

from jaxtyping import Array, ArrayLike, Bool, Float, Int

Scalar = Float[Array, ""]
ScalarLike = float | Float[ArrayLike, ""]
Vec3 = Float[Array, "3"]
Mat33 = Float[Array, "3 3"]
WheelVec = Float[Array, " wheels"]
WheelVec3 = Float[Array, "wheels 3"]
Jacobian = Float[Array, "3 wheels"]
InverseJacobian = Float[Array, "wheels 3"]
Quaternion = Float[Array, "4"]
TimeSeries = Float[Array, " time"]
StatusCode = Int[Array, ""]
Flag = Bool[Array, ""]

__all__ = [
    "Array",
    "ArrayLike",
    "Bool",
    "Float",
    "Int",
    "Scalar",
    "ScalarLike",
    "Vec3",
    "Mat33",
    "WheelVec",
    "WheelVec3",
    "Jacobian",
    "InverseJacobian",
    "Quaternion",
    "TimeSeries",
    "StatusCode",
    "Flag",
]
