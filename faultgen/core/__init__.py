"""Numba-compiled kernels over plain floats and arrays: contact forces, right-hand side, steppers.

Nothing here knows dataclasses, files or the CLI; :mod:`faultgen.physics.rig` builds the arrays.
"""
from faultgen.core.dynamics import (  # noqa: F401
    BP_CD, BP_CR, BP_DPHI, BP_HAS_DEFECT, BP_KB, BP_LAM, BP_OMEGA_C, BP_PHI_D, BP_PROFILE,
    BP_THETA0, BP_WIDTH, BP_RADIUS, BP_DEPTH, N_BP, STATUS_MESSAGES,
    bearing_force, integrate_dopri, integrate_rk4, rhs, rotation_time,
)
