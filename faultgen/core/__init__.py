"""Numba-compiled kernels over plain floats and arrays: contact forces, right-hand side, steppers.

Nothing here knows dataclasses, files or the CLI; :mod:`faultgen.physics.simulate` builds the
:class:`System` (a NamedTuple of arrays and record arrays) the kernels take, and the integrators'
:class:`OutputGrid` and :class:`Tolerances` (``make_system``, ``make_output_grid``, ``make_tolerances``).
"""
from faultgen.core.dynamics import (  # noqa: F401
    BEARING_DTYPE, DEFECT_BALL, DEFECT_DTYPE, DEFECT_INNER, DEFECT_NONE, DEFECT_OUTER,
    DIV_LIMIT, EMIT_DENSE, EMIT_DENSE_DERIVATIVE, EMIT_HERMITE_RHS, PROFILE_GEOMETRIC, PROFILE_RECTANGULAR,
    STATUS_MESSAGES, OutputGrid, System, Tolerances,
    bearing_force, integrate_dopri, integrate_rk4, make_output_grid, make_system, make_tolerances, rhs,
    rotation_time, static_jacobian, static_residual, unit_hash,
)
