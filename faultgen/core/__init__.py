"""Numba-compiled kernels over plain floats and arrays: contact forces, right-hand side, steppers.

Nothing here knows dataclasses, files or the CLI; :mod:`faultgen.physics.simulate` builds the
:class:`System` (a NamedTuple of arrays and record arrays) the kernels take.
"""
from faultgen.core.dynamics import (  # noqa: F401
    BEARING_DTYPE, DEFECT_BALL, DEFECT_DTYPE, DEFECT_INNER, DEFECT_NONE, DEFECT_OUTER,
    EMIT_DENSE, EMIT_DENSE_DERIVATIVE, EMIT_HERMITE_RHS, PROFILE_GEOMETRIC, PROFILE_RECTANGULAR, STATUS_MESSAGES,
    System,
    bearing_force, integrate_dopri, integrate_rk4, make_system, rhs, rotation_time, static_jacobian, static_residual,
    unit_hash,
)
