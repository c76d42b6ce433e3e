"""Equations of motion of the rotor–bearing system and their integrators (numba, nopython).

State ``y = [u, v]`` with ``u`` the generalized displacements (n DOFs) and ``v = du/dt``.
The linear part of eq. 1 is pre-multiplied by M^-1 by the caller:

    du/dt = v
    dv/dt = a_static + a_cos cos(Omega t) + a_sin sin(Omega t) + A u + B v + M^-1 f_contact(u, v, t)

with ``A = -M^-1 K``, ``B = -M^-1 (C + Omega G)``; imbalance is the ``a_cos``/``a_sin`` term.
Angles advance with the rotation time phi(t) (shaft-speed fluctuation or a speed table, :func:`rotation_time`).

The system
----------
Every kernel takes one :class:`System` (a ``typing.NamedTuple`` that numba compiles as a
struct; build it with :func:`make_system`, which fixes dtypes and memory layout so that the
kernels compile once):

* ``n``: number of displacement DOFs; ``ABT = [A B]^T`` (2n x w) and ``MinvT = (M^-1)^T`` (n x w),
  C-contiguous, their columns zero-padded from n to ``w`` = n rounded up to a multiple of 4 (so
  that the column sweeps of :func:`_rhs` run over whole SIMD vectors; see :data:`PAD`);
  ``a_static``, ``a_cos``, ``a_sin`` (n); ``omega`` = Omega [rad/s];
  ``fm = (a, w_m, psi)`` the speed fluctuation of :func:`rotation_time`, or a speed table
  (``fm[0] = -1``, :func:`_table_phase`: ramps, steps, a measured speed profile).
* ``bearings``: record array of :data:`BEARING_DTYPE`, one record per bearing (fields below).
* ``boff[b, j]``: angular offset of ball j of bearing b (2 pi j/Z plus any jitter), eq. 5;
  ``bco``/``bso`` its cosine and sine (precomputed: no trigonometry per ball).
* ``defects``: record array of :data:`DEFECT_DTYPE`, the defect table; bearing b owns the rows
  ``bearings[b].defect_start <= i < bearings[b].defect_stop``.  A bearing may carry several
  defects at once (combined faults); each row has an integer ``kind`` (``DEFECT_*``) on which the
  contact kernel dispatches, so a new kind is a new constant and a new branch.

Calling convention
------------------
The core is wired by name: :func:`make_system` takes the matrices, bearings and ball offsets, and
everything else as keywords with defaults (no static load, no imbalance, steady speed, no
defects).  The integrators take the state and time span, then two more records built the same way:

* :class:`OutputGrid` (:func:`make_output_grid`): ``t_out0`` [s], ``dt_out`` [s], ``n_out``,
  ``out_dofs`` (int64) — which DOFs are sampled where.
* :class:`Tolerances` (:func:`make_tolerances`): ``rtol``, ``atol`` (2n), ``h_init``, ``h_max``,
  ``h_min`` [s], ``max_steps``, ``div_limit`` [m] — error and step control of the adaptive scheme.

    integrate_dopri(y0, t0, t_end, grid, tol, sy, events=None, emit_mode=EMIT_DENSE)
    integrate_rk4(y0, t0, h, n_steps, grid, sy, div_limit=DIV_LIMIT)

The builders check dtypes and shapes (a ValueError naming the field) and fix every field's type,
so one compiled version of each kernel serves every call.  The compiled kernels take these records
whole and read their fields (``sy.ABT``, ``grid.n_out``, ``tol.rtol``); a record's arrays are
:func:`_borrowed` once at a kernel's entry, so field reads cost no reference counting.

Bearing record (:data:`BEARING_DTYPE`): ``kb`` Hertz constant k_b [N/m^1.5], ``cr`` radial
clearance C_r [m], ``omega_c`` cage speed [rad/s], ``theta0`` cage angle at phi = 0 [rad], ``lam``
Hunt–Crossley lubricant damping factor lambda [s/m], ``ball_radius`` r [m], ``r_inner``/``r_outer``
the groove-bottom raceway radii R_i, R_o [m], ``cage_mod`` eps [rad] and ``cage_mod_phase`` psi_c
[rad] of a cage fault (below; eps = 0: none), ``chi`` the stiffness-proportional contact damping
time chi [s] (Kramer's rule, below; 0: none); ``ix``, ``iy``,
``hx``, ``hy``: DOF indices of the inner ring (shaft station) and of the housing (-1 = rigid
ground); ``nballs`` Z; ``defect_start``/``defect_stop`` the slice of the defect table.

Defect record (:data:`DEFECT_DTYPE`): ``kind`` (DEFECT_NONE rows are ignored), ``profile``
(PROFILE_RECTANGULAR = eqs. 9–10, PROFILE_GEOMETRIC = ball over the edges), ``angle0`` the
spall's leading-edge angle at phi = 0 [rad] in the frame that carries it, ``speed`` that frame's
angular speed [rad/s], ``span`` its angular extent [rad], ``cd`` the extra deflection C_d of the
rectangular profile [m], ``width`` W and ``depth`` H [m]; per kind:

* DEFECT_OUTER: frame = outer ring (speed 0); ball j is over the spall while
  ``theta_j - angle0`` (mod 2 pi) < span, span = W / R_o.
* DEFECT_INNER: frame = inner ring (speed Omega, the spall turns with the shaft); ball j is
  over it while ``theta_j - (angle0 + Omega phi)`` (mod 2 pi) < span, span = W / R_i.  The
  relative angle turns at omega_c - Omega: BPFI = Z (Omega - omega_c) / 2 pi.
* DEFECT_BALL: the spall sits on ball ``ball``; frame = that ball, spinning relative to the
  cage at ``speed`` = omega_s (BSF = omega_s / 2 pi).  ``g = angle0 + omega_s phi`` is the angle
  of the ball's outward radial direction past the spot's leading edge, on the ball: the spot
  faces the outer race while g (mod 2 pi) < span and the inner race while 0 <= g - pi < span,
  span = W / r (the same relative-angle test as a ball passing a race spall).
  ``cd`` is C_d against the outer race, ``cd_inner`` against the inner race.  The ball's spin
  axis is not fixed (balls roll in all directions, which is why they wear evenly), so the spot
  leaves the rolling track and comes back: in spin revolution k = floor((angle0 + omega_s phi) /
  2 pi + 1/4) (its ends where the spot faces neither race: span <= 1 rad < pi / 2) it touches
  neither race when :func:`unit_hash` (k, ``track_seed``) < ``off_track`` (the share of
  revolutions off the track, independent per revolution; 0 = on it every revolution).
  ``pit_a1`` / ``pit_a1_inner``: transverse semi-axis of the Hertz contact ellipse at 1 N
  [m/N^(1/3)] of the contact that meets the spall (outer race, inner race; a ball spot: outer,
  inner), for a circular pit (below); 0 = a groove across the whole track.
  ``pit_offset``: distance e [m] across the track from the contact centre to a race pit's centre
  (below; 0 = the pit centred on the contact).
  ``spot_wander``: a ball spot's pit sits e = spot_wander (2 u - 1) [m] across the track from the
  contact centre in spin revolution k, u = :func:`unit_hash` (k, ``track_seed`` + 1), the same e
  against both races (an isotropic spin axis: e uniform in [-r, r] for spot_wander = r); 0 = centred.
  ``pit_el2``, ``pit_el3``, ``pit_el4``: a centred race pit's share of the load from an elastic
  half-space, f = k2 u^2 + k3 u^3 + k4 u^4 (u = c / a clipped to 1.3, f to 1) in place of the band
  share (:func:`_drop_pit_elastic`); all 0 = the band share.
  ``spot_tilt`` s [m]: the contacts at heights +-s along the ball's axis (raceway control under an
  axial load): the spot meets the outer race at e - s, the inner at e + s; 0 = both on the equator.
  ``edge_b`` / ``edge_b_inner``: half-length along the track of the Hertz contact ellipse at unit
  deflection [m^(1/2)] (b = edge_b d^(1/2), i.e. b ~ Q^(1/3)) of the contact that meets the spall
  (a ball spot: outer, inner), for the progressive edge crossing of a rectangular groove (below);
  0 = the sharp edge (the load lost and regained the instant the contact centre crosses it).

Cage fault (a worn or eccentric cage, the irregularity repeating once per cage revolution): the
cage angle is theta_c = theta0 + omega_c phi + eps sin(omega_c phi + psi_c), so the balls run
ahead of and behind their nominal positions once per revolution (eps < 0.2 rad keeps every ball
angle, and every ball–spall relative angle, monotonic in time); the ball speed in the film
damping term follows, omega_c (1 + eps cos(omega_c phi + psi_c)).

Spall geometry (circles in the plane of the bearing; a spall of width W removes an arc of its
surface and has a bottom concentric with it at depth H):

* Extra approach with the ball centred over a race spall (rectangular C_d, eq. 10): the ball
  settles on the two edges.  Outer race (kept from the first version, flat-race approximation):
  C_d = min(H, r - sqrt(r^2 - (W/2)^2)).  Inner race, convex, edges at +-alpha = W / (2 R_i)
  on the circle R_i: the ball centre (healthy at R_i + r) drops to R_i cos(alpha) +
  sqrt(r^2 - R_i^2 sin^2(alpha)), so C_d = min(H, R_i (1 - cos(alpha)) + r - sqrt(r^2 - x^2)),
  x = R_i sin(alpha): ball and race curvatures add (the race falls away under the ball).
* Geometric inner profile: with the ball centre psi past the nearer edge (inner-ring frame),
  the same circle–edge contact gives drop(psi) = R_i (1 - cos psi) + r - sqrt(r^2 - R_i^2 sin^2 psi),
  capped at H; it is 0 at the edges and C_d at the centre.
* Ball spall, spot rotated psi past its nearer edge (psi = beta = W / (2 r) at its centre), the
  race touching the spot's edge at x = r sin(psi) from the contact normal:
  outer race (concave, R_o > r): drop = r (1 - cos psi) - (R_o - sqrt(R_o^2 - x^2));
  inner race (convex): drop = r (1 - cos psi) + (R_i - sqrt(R_i^2 - x^2)); each capped at H.
  Rectangular: the centre values (psi = beta) held while the spot faces the race.
* The depth cap H: a bottom concentric with the damaged surface at depth H is touched first on
  the contact normal (every counter-surface here is flatter than that bottom).
* A circular pit (``pit_a1`` > 0; ``pit_a1_inner`` for a ball spot against the inner race): a
  pit of diameter W narrower across the track than the contact ellipse leaves the ball supported
  beside it.  With the contact's transverse semi-axis a = pit_a1 Q^(1/3) (Hertz, Q = k_b d^1.5)
  and c the pit's half-chord across the track at the contact centre (W / 2; geometric profile:
  sqrt((W/2)^2 - o^2), o the contact centre's offset from the pit centre along the track), the pit
  removes the band |y| < c of the Hertz pressure, the share f = (3u - u^3) / 2, u = min(c / a, 1)
  (narrow patch: the contact's rolling width 2b is taken as small against the pit; no
  redistribution of the pressure); a race pit at the groove bottom under a contact at the contact
  angle alpha (``pit_offset`` e = f D alpha, the arc from the groove bottom, Harris & Kotzalas ch. 2)
  removes the band |y - e| < c: f = G(u2) - G(u1), G(u) = (2 + 3u - u^3) / 4, u1 = clip((e - c) / a),
  u2 = clip((e + c) / a) (+-1); so Q = k_b d^1.5 (1 - f): an equivalent drop
  d (1 - (1 - f)^(2/3)) (:func:`_drop_pit`).  The drop used is the smaller of this and the
  circle–edge drop above (the ball rests on whichever support carries more).
* Progressive edge crossing (``edge_b`` > 0, rectangular profile, groove): the contact patch of
  half-length b = edge_b d^(1/2) along the track passes the edges; the spall takes the share
  f = G(u2) - G(u1) of the ball's load, G(u) = (2 + 3u - u^3) / 4 (the Hertz pressure integrated
  across the track, density ~ 1 - x^2 / b^2 along it), u1 = clip(-s / b), u2 = clip((W - s) / b)
  (+-1), s the contact centre's distance past the leading edge along the damaged surface; the ball
  keeps (1 - f) of its load (no redistribution), a deflection loss d (1 - (1 - f)^(2/3)), capped by
  C_d (:func:`_drop_edge`); f = 1 is the sharp model's force.  Evaluated at the time itself (the
  drop is continuous, as the geometric profile's), over -b < s < W + b.
* The in-plane model has a single ball–race deflection delta_j per ball (eq. 4, both contacts
  in series through k_b): a defect at either contact reduces delta_j by its drop.  The time
  derivative of the drop is not added to d(delta_j)/dt (film damping term), as for the outer race.

Deflection of ball j (eq. 10), with r the inner ring displacement relative to the housing:
    delta_j = r_x cos(theta_j) + r_y sin(theta_j) - C_r - beta_j C_d
Force (eqs. 6–8 with lubricant damping):
    Q_j = max(0, k_b delta_j^1.5 (1 + lambda d(delta_j)/dt) + chi (dQ/ddelta) d(delta_j)/dt) for delta_j > 0,
    else 0, dQ/ddelta = 1.5 k_b delta_j^0.5: a contact damping coefficient chi times the contact's
    linearized stiffness (Kramer 1993: c = (0.25 ... 2.5) 1e-5 s x k for rolling bearings; Sopanen &
    Mikkola 2003 per ball), added to (or in place of, lambda = 0) the Hunt–Crossley film factor
    F = -sum_j Q_j (cos theta_j, sin theta_j) on the shaft, +F on the housing.
"""
import math
from typing import NamedTuple

import numpy as np
from numba import njit
from numba.core import cgutils
from numba.extending import intrinsic

from faultgen.core.jit import INTERNAL as _INTERNAL, KERNEL as _KERNEL

#: Defect kinds (the ``kind`` field of a defect record).
DEFECT_NONE, DEFECT_OUTER, DEFECT_INNER, DEFECT_BALL = 0, 1, 2, 3
#: Spall profiles (the ``profile`` field).
PROFILE_RECTANGULAR, PROFILE_GEOMETRIC = 0, 1

BEARING_DTYPE = np.dtype([
    ("kb", np.float64), ("cr", np.float64), ("omega_c", np.float64), ("theta0", np.float64),
    ("lam", np.float64), ("ball_radius", np.float64), ("r_inner", np.float64), ("r_outer", np.float64),
    ("cage_mod", np.float64), ("cage_mod_phase", np.float64), ("chi", np.float64),
    ("ix", np.int64), ("iy", np.int64), ("hx", np.int64), ("hy", np.int64), ("nballs", np.int64),
    ("defect_start", np.int64), ("defect_stop", np.int64),
], align=True)

DEFECT_DTYPE = np.dtype([
    ("kind", np.int64), ("profile", np.int64), ("ball", np.int64),
    ("angle0", np.float64), ("speed", np.float64), ("span", np.float64), ("cd", np.float64),
    ("cd_inner", np.float64), ("width", np.float64), ("depth", np.float64),
    ("off_track", np.float64), ("track_seed", np.int64),
    ("pit_a1", np.float64), ("pit_a1_inner", np.float64),
    ("edge_b", np.float64), ("edge_b_inner", np.float64),
    ("pit_offset", np.float64), ("spot_wander", np.float64), ("spot_tilt", np.float64),
    ("pit_el2", np.float64), ("pit_el3", np.float64), ("pit_el4", np.float64),
], align=True)

TWO_PI = 2.0 * math.pi
#: Column padding of ``ABT``/``MinvT`` (doubles): the width of an AVX2 register (n = 12 stays 12,
#: n = 14 becomes 16; padding to 8 measured the same).
PAD = 4

#: Default divergence limit [m] of the integrators (a displacement above it: status 1).
DIV_LIMIT = 1e-3

STATUS_MESSAGES = {
    0: "ok",
    1: "the response diverged (NaN/inf or displacement above the divergence limit)",
    2: "the adaptive step fell below its minimum (tolerance cannot be met)",
    3: "the maximum number of steps was reached",
}


class System(NamedTuple):
    """Everything the kernels need about one rotor–bearing system (see the module docstring)."""

    n: int
    ABT: np.ndarray
    MinvT: np.ndarray
    a_static: np.ndarray
    a_cos: np.ndarray
    a_sin: np.ndarray
    omega: float
    fm: np.ndarray
    bearings: np.ndarray
    boff: np.ndarray
    bco: np.ndarray
    bso: np.ndarray
    defects: np.ndarray


class OutputGrid(NamedTuple):
    """Where the integrators sample: ``n_out`` samples at ``t_out0 + k dt_out`` [s] of the DOFs
    ``out_dofs`` (int64, displacement DOF indices); build with :func:`make_output_grid`."""

    t_out0: float
    dt_out: float
    n_out: int
    out_dofs: np.ndarray


class Tolerances(NamedTuple):
    """Error and step control of :func:`integrate_dopri`; build with :func:`make_tolerances`.

    ``rtol`` relative and ``atol`` (2n: [m] for u, [m/s] for v) absolute error scales; ``h_init``,
    ``h_max``, ``h_min`` the first, largest and smallest step [s]; ``max_steps`` accepted plus
    rejected steps; ``div_limit`` [m] the displacement above which the response has diverged."""

    rtol: float
    atol: np.ndarray
    h_init: float
    h_max: float
    h_min: float
    max_steps: int
    div_limit: float


@intrinsic
def _borrowed(typingctx, arr):
    """The array ``arr`` without its memory-info pointer: numba's reference counting of the result
    compiles to nothing.  Only for arrays held by a caller for as long as the result is used (a
    kernel's own arguments).

    Why: numba increments and decrements (atomically) the count of every array a variable takes
    or an inlined call receives, and its pruning pass cannot pair them across the branches of the
    contact kernel; measured on the adaptive integrator, 60 % of the time went to ``NRT_incref`` /
    ``NRT_decref``, and the same steps on borrowed arrays ran 1.85x faster, bit-identical."""
    def codegen(context, builder, sig, args):
        ary = context.make_array(sig.args[0])(context, builder, value=args[0])
        ary.meminfo = cgutils.get_null_value(ary.meminfo.type)
        return ary._getvalue()
    return arr(arr), codegen


@njit(**_KERNEL, inline='always')
def _borrowed_system(sy):
    """``sy`` with every array :func:`_borrowed` (the caller holds ``sy``)."""
    return System(sy.n, _borrowed(sy.ABT), _borrowed(sy.MinvT), _borrowed(sy.a_static), _borrowed(sy.a_cos),
                  _borrowed(sy.a_sin), sy.omega, _borrowed(sy.fm), _borrowed(sy.bearings), _borrowed(sy.boff),
                  _borrowed(sy.bco), _borrowed(sy.bso), _borrowed(sy.defects))


@njit(**_KERNEL, inline='always')
def _borrowed_grid(grid):
    """``grid`` with ``out_dofs`` :func:`_borrowed`."""
    return OutputGrid(grid.t_out0, grid.dt_out, grid.n_out, _borrowed(grid.out_dofs))


@njit(**_KERNEL, inline='always')
def _borrowed_tolerances(tol):
    """``tol`` with ``atol`` :func:`_borrowed`."""
    return Tolerances(tol.rtol, _borrowed(tol.atol), tol.h_init, tol.h_max, tol.h_min, tol.max_steps, tol.div_limit)


def _floats(where, name, a, shape):
    """``a`` as a C-contiguous float64 array of ``shape`` (None: any length on that axis); a wrong
    dtype or shape raises a one-line ValueError naming ``where`` and ``name``."""
    arr = np.asarray(a)
    if arr.dtype.kind not in "fiu":
        raise ValueError(f"{where}: {name} must be real numbers, got dtype {arr.dtype}")
    if arr.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, arr.shape)):
        want = ", ".join("*" if s is None else str(s) for s in shape)
        raise ValueError(f"{where}: {name} must have shape ({want}{',' if len(shape) == 1 else ''}), got {arr.shape}")
    return np.ascontiguousarray(arr, dtype=np.float64)


def _records(where, name, a, dtype):
    """``a`` as a C-contiguous 1-d record array of ``dtype`` (exactly that dtype: no casting by position)."""
    arr = np.asarray(a)
    if arr.dtype != dtype:
        raise ValueError(f"{where}: {name} must be records of the core's dtype, got {arr.dtype}")
    if arr.ndim != 1:
        raise ValueError(f"{where}: {name} must be 1-d, got shape {arr.shape}")
    return np.ascontiguousarray(arr)


def _padded(a, n):
    """``a`` (rows x n) with its columns zero-padded to a multiple of :data:`PAD`."""
    w = -(-n // PAD) * PAD
    out = np.zeros((a.shape[0], w))
    out[:, :n] = a
    return out


def make_system(ABT, MinvT, bearings, boff, *, a_static=None, a_cos=None, a_sin=None, omega=0.0, fm=None,
                defects=None) -> System:
    """A :class:`System` with the dtypes and layouts the compiled kernels expect (a wrong dtype or
    shape raises a ValueError naming the field).

    ``ABT`` = [A B]^T (2n x n) and ``MinvT`` = (M^-1)^T (n x n, fixes n); ``bearings`` records of
    :data:`BEARING_DTYPE`; ``boff`` [rad] (bearings x at least the most balls).  Keywords, default
    none of each: ``a_static``, ``a_cos``, ``a_sin`` [m/s^2] (n; zeros), ``omega`` [rad/s] (0),
    ``fm`` the speed fluctuation or table (zeros(3): steady speed), ``defects`` records of
    :data:`DEFECT_DTYPE` (empty).  ``bco``/``bso`` are computed from ``boff``.
    """
    where = "make_system"
    MinvT = _floats(where, "MinvT", MinvT, (None, None))
    n = MinvT.shape[0]
    MinvT = _floats(where, "MinvT", MinvT, (n, n))
    ABT = _floats(where, "ABT", ABT, (2 * n, n))
    zeros = np.zeros(n)
    a_static, a_cos, a_sin = (zeros if a is None else _floats(where, nm, a, (n,))
                              for nm, a in (("a_static", a_static), ("a_cos", a_cos), ("a_sin", a_sin)))
    fm = np.zeros(3) if fm is None else _floats(where, "fm", fm, (None,))
    if fm.shape[0] < 3:
        raise ValueError(f"{where}: fm must have at least 3 entries, got shape {fm.shape}")
    bearings = _records(where, "bearings", bearings, BEARING_DTYPE)
    boff = _floats(where, "boff", boff, (bearings.shape[0], None))
    defects = np.zeros(0, dtype=DEFECT_DTYPE) if defects is None else _records(where, "defects", defects, DEFECT_DTYPE)
    if np.any(bearings["nballs"] > boff.shape[1]):
        raise ValueError(f"{where}: boff has fewer columns than a bearing has balls")
    for f, lo in (("ix", 0), ("iy", 0), ("hx", -1), ("hy", -1)):
        if np.any(bearings[f] < lo) or np.any(bearings[f] >= n):
            raise ValueError(f"{where}: bearings[{f!r}] must lie in [{lo}, {n})")
    if np.any(bearings["defect_start"] < 0) or np.any(bearings["defect_stop"] > defects.shape[0]) \
            or np.any(bearings["defect_stop"] < bearings["defect_start"]):
        raise ValueError(f"{where}: bearing defect slices must lie within the defect table")
    return System(n, _padded(ABT, n), _padded(MinvT, n), a_static, a_cos, a_sin, float(omega), fm, bearings, boff,
                  np.cos(boff), np.sin(boff), defects)


def make_output_grid(t_out0, dt_out, n_out, out_dofs) -> OutputGrid:
    """An :class:`OutputGrid`: ``n_out`` >= 0 samples from ``t_out0`` [s] every ``dt_out`` > 0 [s] of the
    displacement DOFs ``out_dofs`` (1-d integers >= 0; checked against n by the integrators)."""
    where = "make_output_grid"
    dofs = np.asarray(out_dofs)
    if dofs.dtype.kind not in "iu" or dofs.ndim != 1:
        raise ValueError(f"{where}: out_dofs must be a 1-d integer array, got {dofs.dtype} shape {dofs.shape}")
    if np.any(dofs < 0):
        raise ValueError(f"{where}: out_dofs must be >= 0")
    if not dt_out > 0.0:
        raise ValueError(f"{where}: dt_out must be > 0, got {dt_out}")
    if int(n_out) != n_out or n_out < 0:
        raise ValueError(f"{where}: n_out must be an integer >= 0, got {n_out}")
    return OutputGrid(float(t_out0), float(dt_out), int(n_out), np.ascontiguousarray(dofs, dtype=np.int64))


def make_tolerances(rtol, atol, *, h_init=1e-6, h_max=1e-4, h_min=1e-13, max_steps=50_000_000,
                    div_limit=DIV_LIMIT) -> Tolerances:
    """:class:`Tolerances`: ``rtol`` > 0, ``atol`` (1-d, > 0: [m] for u, [m/s] for v; length 2n, checked
    by :func:`integrate_dopri`); steps ``h_init`` (1e-6 s), ``h_min`` <= ``h_max`` (1e-13 s, 1e-4 s),
    ``max_steps`` (5e7), divergence at displacements above ``div_limit`` (1e-3 m)."""
    where = "make_tolerances"
    atol = _floats(where, "atol", atol, (None,))
    if not rtol > 0.0:
        raise ValueError(f"{where}: rtol must be > 0, got {rtol}")
    if not np.all(atol > 0.0):
        raise ValueError(f"{where}: atol must be > 0")
    if not (h_init > 0.0 and 0.0 < h_min <= h_max):
        raise ValueError(f"{where}: steps need h_init > 0 and 0 < h_min <= h_max, got {h_init}, {h_min}, {h_max}")
    if int(max_steps) != max_steps or max_steps < 1:
        raise ValueError(f"{where}: max_steps must be an integer >= 1, got {max_steps}")
    if not div_limit > 0.0:
        raise ValueError(f"{where}: div_limit must be > 0, got {div_limit}")
    return Tolerances(float(rtol), atol, float(h_init), float(h_max), float(h_min), int(max_steps), float(div_limit))


@njit(**_KERNEL, inline='always')
def unit_hash(k, seed):
    """A uniform number in [0, 1) fixed by the integers (k, seed): SplitMix64 of
    k + seed * 0x9E3779B97F4A7C15 (mod 2^64), its top 53 bits / 2^53.  Stateless, so the kernels
    draw per-event randomness (which spin revolution a ball spot is off its track) at any time."""
    z = np.uint64(k) + np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


# The defect-geometry helpers below are called by the contact kernel, not inlined into it: numba's
# inliner re-runs its passes over the whole caller at every inlined call site, and the contact
# kernel's ~15 sites cost ~7 s of a cold compile (issue 32); they run only while a ball is inside
# a defect, so the calls cost nothing measurable per simulated second.
@njit(**_KERNEL)
def _drop_convex_race(r, ri, psi):
    """Drop [m] of a ball (radius r) on the edge of an inner-race spall, its centre psi [rad]
    past the edge: R_i (1 - cos psi) + r - sqrt(r^2 - (R_i sin psi)^2), cancellation-free."""
    x = ri * math.sin(psi)
    s = 0.5 * psi
    return 2.0 * ri * math.sin(s) ** 2 + x * x / (r + math.sqrt(max(r * r - x * x, 0.0)))


@njit(**_KERNEL)
def _drop_ball_spot(r, rr, psi, sign):
    """Approach [m] of a race (radius rr; sign +1 convex inner, -1 concave outer) into a spot on
    the ball, the spot's edge psi [rad] from the contact normal:
    r (1 - cos psi) + sign (rr - sqrt(rr^2 - (r sin psi)^2)), cancellation-free."""
    x = r * math.sin(psi)
    s = 0.5 * psi
    return 2.0 * r * math.sin(s) ** 2 + sign * x * x / (rr + math.sqrt(max(rr * rr - x * x, 0.0)))


@njit(**_KERNEL)
def _drop_pit(d, kb, a1, c, e):
    """Equivalent drop [m] of a pit whose half-chord across the rolling track is ``c`` [m] under
    a contact of deflection ``d`` > 0 (k_b d^1.5 = Q; transverse semi-axis a = a1 Q^(1/3)), the pit's
    centre ``e`` [m] across the track from the contact centre: the pit removes the band |y - e| < c
    of the Hertz pressure (narrow patch, no redistribution), the share f = G(u2) - G(u1) of the load,
    G(u) = (2 + 3u - u^3) / 4, u1,2 = clip((e -+ c) / a) (e = 0: (3u - u^3) / 2, u = min(c / a, 1));
    the ball keeps (1 - f) of its load, i.e. its deflection loses d (1 - (1 - f)^(2/3))."""
    a = a1 * (kb * d * math.sqrt(d)) ** (1.0 / 3.0)
    if e == 0.0:
        u = min(c / a, 1.0)
        return d * (1.0 - (1.0 - 0.5 * u * (3.0 - u * u)) ** (2.0 / 3.0))
    u1 = min(max((e - c) / a, -1.0), 1.0)
    u2 = min(max((e + c) / a, -1.0), 1.0)
    f = 0.75 * ((u2 - u1) - (u2 * u2 * u2 - u1 * u1 * u1) / 3.0)
    if f >= 1.0:
        return d
    return d * (1.0 - (1.0 - f) ** (2.0 / 3.0))


@njit(**_KERNEL)
def _drop_pit_elastic(d, kb, a1, c, k2, k3, k4):
    """Equivalent drop [m] of a race pit of half-chord ``c`` [m] centred on a contact of deflection
    ``d`` > 0 (a = a1 (k_b d^1.5)^(1/3)) on an elastic half-space: the ball loses the share
    f = k2 u^2 + k3 u^3 + k4 u^4, u = min(c / a, 1.3), f <= 1 (the pressure moved to the pit's edge;
    decision 0307), i.e. its deflection loses d (1 - (1 - f)^(2/3))."""
    a = a1 * (kb * d * math.sqrt(d)) ** (1.0 / 3.0)
    u = min(c / a, 1.3)
    f = u * u * (k2 + u * (k3 + u * k4))
    if f >= 1.0:
        return d
    if f <= 0.0:
        return 0.0
    return d * (1.0 - (1.0 - f) ** (2.0 / 3.0))


@njit(**_KERNEL)
def _race_pit_drop(d, kb, de, frac, geometric):
    """Drop [m] of race pit ``de`` at the fraction ``frac`` of its span under a contact of deflection
    ``d`` > 0: the Hertz band share (:func:`_drop_pit`) or, where ``de.pit_el2`` is set, the elastic
    half-space's share (:func:`_drop_pit_elastic`, decision 0307)."""
    pc = _pit_chord(de.width, frac, geometric)
    if de.pit_el2 != 0.0:
        return _drop_pit_elastic(d, kb, de.pit_a1, pc, de.pit_el2, de.pit_el3, de.pit_el4)
    return _drop_pit(d, kb, de.pit_a1, pc, de.pit_offset)


@njit(**_KERNEL)
def _spot_offset(de, k):
    """Offset e [m] across the track of ball spot ``de`` from the contact centre in spin revolution
    ``k`` (counted as for the track gate: k = floor(g / 2 pi + 1/4), g the spot angle [rad]):
    spot_wander (2 u - 1), u = unit_hash(k, track_seed + 1)."""
    return de.spot_wander * (2.0 * unit_hash(k, de.track_seed + np.int64(1)) - 1.0)


@njit(**_KERNEL)
def _drop_edge(d, eb, s, w, cd):
    """Deflection loss [m] of a ball whose contact (deflection ``d`` > 0, half-length along the track
    b = eb d^(1/2)) is centred ``s`` [m] past the leading edge of a groove of width ``w`` [m]: the
    groove takes the share f = G(u2) - G(u1), G(u) = (2 + 3u - u^3) / 4, u1 = max(-s / b, -1),
    u2 = min((w - s) / b, 1), of the load; loss d (1 - (1 - f)^(2/3)), at most ``cd``."""
    b = eb * math.sqrt(d)
    u1 = max(-s / b, -1.0)
    u2 = min((w - s) / b, 1.0)
    if u2 <= u1:
        return 0.0
    f = 0.75 * ((u2 - u1) - (u2 * u2 * u2 - u1 * u1 * u1) / 3.0)
    if f >= 1.0:
        return min(cd, d)
    return min(cd, d * (1.0 - (1.0 - f) ** (2.0 / 3.0)))


@njit(**_KERNEL)
def _edge_s(ph, span, w):
    """Signed distance [m] of a contact centre past a spall's leading edge along the damaged
    surface, from its angle ``ph`` in [0, 2 pi) past that edge (span ``span`` = width ``w``)."""
    if ph > math.pi:
        ph -= TWO_PI
    return ph / span * w


@njit(**_KERNEL)
def _pit_chord(w, frac, geometric):
    """Half-chord [m] across the track of a circular pit of diameter ``w`` at the contact centre,
    which is ``frac`` (0..1) of the way over the pit (rectangular profile: the centre chord w / 2)."""
    if not geometric:
        return 0.5 * w
    o = (frac - 0.5) * w
    return math.sqrt(max(0.25 * w * w - o * o, 0.0))


@njit(**_KERNEL, inline='always')
def bearing_force(b, t, t_flag, sf, y, sy):
    """Contact force (F_x, F_y) [N] on the inner ring of bearing ``b`` of system ``sy`` (eqs. 4–10).

    ``y = [u, v]`` is the state with ``sy.n`` displacement DOFs.  ``t``/``t_flag`` are rotation
    times (phi(t), see :func:`rotation_time`) and ``sf`` = dphi/dt the instantaneous speed factor.

    ``t_flag`` is the time at which the rectangular defect switch beta_j (eq. 9) is evaluated;
    the adaptive integrator holds it at the step midpoint so that a step never sees the switch
    change (steps are clipped at defect entry/exit times).
    """
    return _bearing_force_cage(b, t, t_flag, sf, y, sy, _cage(sy.bearings[b], t, t_flag))


@njit(**_KERNEL, inline='always')
def _cage(br, t, t_flag):
    """Cage state of bearing record ``br`` at rotation times t / t_flag: (theta_c, theta_flag,
    ball angular speed, cos theta_c, sin theta_c)."""
    wc = br.omega_c
    theta0 = br.theta0
    theta_c = theta0 + wc * t       # cage angle at t
    theta_flag = theta0 + wc * t_flag  # ... at the switch time of rectangular spalls
    wcv = wc  # angular speed of the balls (per unit rotation time)
    eps = br.cage_mod
    if eps != 0.0:  # cage fault
        cpsi = br.cage_mod_phase
        arg = wc * t + cpsi
        theta_c += eps * math.sin(arg)
        theta_flag += eps * math.sin(wc * t_flag + cpsi)
        wcv = wc * (1.0 + eps * math.cos(arg))
    return theta_c, theta_flag, wcv, math.cos(theta_c), math.sin(theta_c)


@njit(**_KERNEL, inline='always')
def _same_cage(a, b):
    """Bearing records ``a`` and ``b`` have the same cage motion (then :func:`_cage` is computed once)."""
    return a.theta0 == b.theta0 and a.omega_c == b.omega_c and a.cage_mod == b.cage_mod \
        and a.cage_mod_phase == b.cage_mod_phase


@njit(**_KERNEL, inline='always')
def _bearing_force_cage(b, t, t_flag, sf, y, sy, cage):
    """:func:`bearing_force` with the cage state ``cage`` of :func:`_cage` given."""
    theta_c, theta_flag, wcv, cc, sc = cage
    n, boff, bco, bso, defects = sy.n, sy.boff, sy.bco, sy.bso, sy.defects
    br = sy.bearings[b]
    ix = br.ix
    iy = br.iy
    hx = br.hx
    hy = br.hy
    rx = y[ix]
    ry = y[iy]
    rvx = y[n + ix]
    rvy = y[n + iy]
    if hx >= 0:
        rx -= y[hx]
        rvx -= y[n + hx]
    if hy >= 0:
        ry -= y[hy]
        rvy -= y[n + hy]
    kb = br.kb
    cr = br.cr
    lam = br.lam
    chi15 = 1.5 * br.chi
    d_start = br.defect_start
    d_stop = br.defect_stop
    fx = 0.0
    fy = 0.0
    for j in range(br.nballs):
        off = boff[b, j]
        co = bco[b, j]
        so = bso[b, j]
        cj = cc * co - sc * so
        sj = sc * co + cc * so
        d = rx * cj + ry * sj - cr
        if d <= 0.0:
            continue  # no contact: a defect only deepens the gap (every drop is >= 0)
        for di in range(d_start, d_stop):
            de = defects[di]
            kind = de.kind
            if kind == DEFECT_NONE:
                continue
            geometric = de.profile == PROFILE_GEOMETRIC
            # a progressive edge crossing is continuous in time, as the geometric profile
            edge = de.edge_b > 0.0 and not geometric and de.pit_a1 == 0.0
            tf = t if (geometric or edge) else t_flag
            thf = theta_c if (geometric or edge) else theta_flag
            if edge and kind != DEFECT_BALL:  # outer or inner groove: the patch passes the edges
                ph = thf + off - (de.angle0 + de.speed * tf)
                ph -= TWO_PI * math.floor(ph / TWO_PI)
                d -= _drop_edge(d, de.edge_b, _edge_s(ph, de.span, de.width), de.width, de.cd)
                if d <= 0.0:
                    break
                continue
            if kind == DEFECT_OUTER:
                # angle of ball j past the spall's leading edge (outer ring fixed: speed 0)
                ph = thf + off - (de.angle0 + de.speed * tf)
                ph -= TWO_PI * math.floor(ph / TWO_PI)
                if ph < de.span:
                    if geometric:
                        # ball of radius r resting on the nearer spall edge, capped by the depth H
                        r = br.ball_radius
                        s = ph / de.span * de.width
                        s = min(s, de.width - s)
                        drop = min(r - math.sqrt(max(r * r - s * s, 0.0)), de.depth)
                    else:
                        drop = de.cd
                    if de.pit_a1 > 0.0 and d > 0.0:  # a pit narrower than the contact ellipse
                        drop = min(drop, _race_pit_drop(d, kb, de, ph / de.span, geometric))
                    d -= drop
            elif kind == DEFECT_INNER:
                # angle of ball j past the leading edge of a spall turning with the shaft
                ph = thf + off - (de.angle0 + de.speed * tf)
                ph -= TWO_PI * math.floor(ph / TWO_PI)
                if ph < de.span:
                    if geometric:
                        psi = min(ph, de.span - ph)
                        drop = min(_drop_convex_race(br.ball_radius, br.r_inner, psi), de.depth)
                    else:
                        drop = de.cd
                    if de.pit_a1 > 0.0 and d > 0.0:  # a pit narrower than the contact ellipse
                        drop = min(drop, _race_pit_drop(d, kb, de, ph / de.span, geometric))
                    d -= drop
            elif kind == DEFECT_BALL:
                if j == de.ball:
                    g = de.angle0 + de.speed * tf
                    # spin revolution k, counted from a quarter turn before the outer-race contact
                    k = np.int64(math.floor(g / TWO_PI + 0.25))
                    # the spot is on the rolling track in this spin revolution (off_track = 0: in every one)
                    if de.off_track == 0.0 or unit_hash(k, de.track_seed) >= de.off_track:
                        e = 0.0 if de.spot_wander == 0.0 else _spot_offset(de, k)
                        g -= TWO_PI * math.floor(g / TWO_PI)
                        if edge:  # the patch passes the spot's edges, against either race
                            d -= _drop_edge(d, de.edge_b, _edge_s(g, de.span, de.width), de.width, de.cd)
                            if d > 0.0:
                                gi = g - math.pi
                                gi -= TWO_PI * math.floor(gi / TWO_PI)
                                d -= _drop_edge(d, de.edge_b_inner, _edge_s(gi, de.span, de.width), de.width,
                                                de.cd_inner)
                        elif g < de.span:  # the spot faces the outer race
                            if geometric:
                                psi = min(g, de.span - g)
                                drop = min(_drop_ball_spot(br.ball_radius, br.r_outer, psi, -1.0), de.depth)
                            else:
                                drop = de.cd
                            if de.pit_a1 > 0.0 and d > 0.0:  # a pit narrower than the contact ellipse
                                drop = min(drop, _drop_pit(d, kb, de.pit_a1, _pit_chord(de.width, g / de.span, geometric),
                                                             e - de.spot_tilt))
                            d -= drop
                        elif g >= math.pi and g - math.pi < de.span:  # the spot faces the inner race
                            if geometric:
                                psi = min(g - math.pi, de.span - (g - math.pi))
                                drop = min(_drop_ball_spot(br.ball_radius, br.r_inner, psi, 1.0), de.depth)
                            else:
                                drop = de.cd_inner
                            if de.pit_a1_inner > 0.0 and d > 0.0:
                                drop = min(drop, _drop_pit(d, kb, de.pit_a1_inner,
                                                           _pit_chord(de.width, (g - math.pi) / de.span, geometric),
                                                           e + de.spot_tilt))
                            d -= drop
        if d > 0.0:
            dd = rvx * cj + rvy * sj + wcv * sf * (-rx * sj + ry * cj)
            if chi15 == 0.0:
                q = kb * d * math.sqrt(d) * (1.0 + lam * dd)
            else:  # + chi dQ/ddelta ddelta/dt, dQ/ddelta = 1.5 k_b d^0.5 (Kramer's rule)
                sq = math.sqrt(d)
                q = kb * sq * (d * (1.0 + lam * dd) + chi15 * dd)
            if q > 0.0:
                fx -= q * cj
                fy -= q * sj
    return fx, fy


@njit(**_KERNEL, inline='always')
def _table_phase(t, fm):
    """(phi(t), phi'(t)) of a piecewise-linear speed table packed in ``fm`` (``fm[0] = -1``):
    ``[-1, K, 0, t (K), s (K), k (K), phi (K)]``, knot times t, speed factors s, slopes
    k_i = (s_{i+1} - s_i) / (t_{i+1} - t_i) and phi_i = phi(t_i) (:func:`faultgen.physics.profiles.table_fm`).
    On segment i (binary search): phi = phi_i + d (s_i + k_i d / 2), phi' = s_i + k_i d, d = t - t_i;
    constant speed before the first and after the last knot."""
    K = int(fm[1])
    if t < fm[3]:
        return fm[3 + 3 * K] + (t - fm[3]) * fm[3 + K], fm[3 + K]
    lo = 0
    hi = K - 1
    while hi - lo > 1:  # fm[3 + lo] <= t < fm[3 + hi] (or t past the last knot: lo = K - 1 below)
        mid = (lo + hi) >> 1
        if fm[3 + mid] <= t:
            lo = mid
        else:
            hi = mid
    if fm[3 + hi] <= t:
        lo = hi
    d = t - fm[3 + lo]
    s = fm[3 + K + lo]
    k = fm[3 + 2 * K + lo]
    return fm[3 + 3 * K + lo] + d * (s + 0.5 * k * d), s + k * d


@njit(**_KERNEL, inline='always')
def _sine_phase(t, fm):
    """(phi(t), phi'(t)) of the sinusoidal fluctuation ``fm = (a, w_m, psi)``, a > 0 (:func:`rotation_time`)."""
    a = fm[0]
    arg = fm[1] * t + fm[2]
    return t + a / fm[1] * math.sin(arg), 1.0 + a * math.cos(arg)


@njit(**_KERNEL)  # called (by _table_shaft_phase, and from Python), not inlined: compile time
def rotation_time(t, fm):
    """Shaft-speed fluctuation: rotation angle = Omega phi(t), speed = Omega phi'(t), with
    phi(t) = t + (a / w_m) sin(w_m t + psi), fm = (a, w_m [rad/s], psi).  Returns (phi, phi').
    ``fm[0] = -1``: a speed table instead (ramps, steps, a measured profile; :func:`_table_phase`)."""
    a = fm[0]
    if a == 0.0:
        return t, 1.0
    if a < 0.0:
        return _table_phase(t, fm)
    return _sine_phase(t, fm)


@njit(**_KERNEL, inline='always')
def _shaft_phase(t, t_flag, omega, fm):
    """Rotation times, speed factor and imbalance forcing at ``t``: ``(phi(t), phi'(t), phi(t_flag),
    c, s)`` with ``(c, s) = phi'^2 (cos, sin)(Omega phi)`` (imbalance force ~ Omega(t)^2); steady
    speed (``fm[0] == 0``), the common case, costs no extra work, a sinusoidal fluctuation two sines
    and cosines; a speed table (``fm[0] < 0``) is a call of :func:`_table_shaft_phase` (its binary
    search compiled once, not inlined into every caller: compile time)."""
    if fm[0] == 0.0:
        return t, 1.0, t_flag, math.cos(omega * t), math.sin(omega * t)
    if fm[0] < 0.0:
        return _table_shaft_phase(t, t_flag, omega, fm)
    ph, sf = _sine_phase(t, fm)
    amp = sf * sf
    return ph, sf, _sine_phase(t_flag, fm)[0], amp * math.cos(omega * ph), amp * math.sin(omega * ph)


@njit(**_INTERNAL)
def _table_shaft_phase(t, t_flag, omega, fm):
    """:func:`_shaft_phase` of a speed table (``fm[0] = -1``)."""
    fm = _borrowed(fm)
    ph, sf = rotation_time(t, fm)
    amp = sf * sf
    return ph, sf, rotation_time(t_flag, fm)[0], amp * math.cos(omega * ph), amp * math.sin(omega * ph)


@njit(**_KERNEL, inline='always')
def rhs(t, t_flag, y, dy, sy):
    """Right-hand side dy/dt of eq. 1 with the bearing forces of system ``sy``; writes into ``dy``."""
    work = np.empty(sy.ABT.shape[1] + 2)
    work[sy.ABT.shape[1]] = np.nan  # no t_flag held (see _rhs)
    _rhs(t, t_flag, y, dy, work, sy)


@njit(**_INTERNAL)  # called, not inlined: one compiled copy for its 7 call sites in the step loops and the others
def _rhs(t, t_flag, y, dy, work, sy):
    """:func:`rhs` with ``work``, a scratch vector of ``w + 2`` doubles (``w = sy.ABT.shape[1]``), entry
    ``w`` NaN where first used: the accelerations accumulate in its first w, and the last two
    hold the switch time ``t_flag`` of the last call and, with a sinusoidal speed fluctuation, its
    rotation time phi(t_flag) (the adaptive integrator holds ``t_flag`` at the step's midpoint for
    all the step's stages: one sine per step instead of one per stage; the same value).

    Called, not inlined (one compiled copy of the contact kernel, issue 32).  Its arrays, and every
    array of ``sy``, are :func:`_borrowed` on entry, so that the body holds no reference counts (the
    caller holds the arrays): a member array fetched from a struct otherwise costs an atomic
    increment and decrement that numba does not prune inside loops (measured: +10–20 % time per
    simulated second).
    """
    y, dy, work = _borrowed(y), _borrowed(dy), _borrowed(work)
    sy = _borrowed_system(sy)
    n, ABT, MinvT, bearings = sy.n, sy.ABT, sy.MinvT, sy.bearings
    a_static, a_cos, a_sin = sy.a_static, sy.a_cos, sy.a_sin
    w = ABT.shape[1]
    fm = sy.fm
    if fm[0] > 0.0:  # sinusoidal fluctuation (:func:`_shaft_phase`), phi(t_flag) kept per t_flag
        if t_flag != work[w]:
            work[w] = t_flag
            work[w + 1] = _sine_phase(t_flag, fm)[0]
        ph, sf = _sine_phase(t, fm)
        amp = sf * sf
        ph_flag = work[w + 1]
        ct = amp * math.cos(sy.omega * ph)
        st = amp * math.sin(sy.omega * ph)
    elif fm[0] == 0.0:  # steady speed (the other cases of :func:`_shaft_phase`, not compiled twice)
        ph, sf, ph_flag, ct, st = t, 1.0, t_flag, math.cos(sy.omega * t), math.sin(sy.omega * t)
    else:  # a speed table
        ph, sf, ph_flag, ct, st = _table_shaft_phase(t, t_flag, sy.omega, fm)
    # the accelerations accumulate in ``work`` (w >= n entries, the padding stays 0): the same
    # operations in the same order per row as a sweep over n, on whole SIMD vectors (measured:
    # the linear part 1.7x faster than sweeping n = 14 columns into dy)
    for i in range(n):
        dy[i] = y[n + i]
        work[i] = a_static[i] + a_cos[i] * ct + a_sin[i] * st
    for i in range(n, w):
        work[i] = 0.0
    # linear part [A B] y as column sweeps over the transposed matrix: w independent
    # accumulators with unit stride (vectorizes; a row-wise dot product would be latency bound).
    # Four rows of ABT per sweep: each column adds the same products in the same order (the same
    # bits), but loads and stores its accumulator once per four rows -- one sweep per row waited on
    # the previous sweep's stores at every row.
    k = 0
    while k + 4 <= 2 * n:
        y0, y1, y2, y3 = y[k], y[k + 1], y[k + 2], y[k + 3]
        for i in range(w):
            work[i] = (((work[i] + ABT[k, i] * y0) + ABT[k + 1, i] * y1) + ABT[k + 2, i] * y2) + ABT[k + 3, i] * y3
        k += 4
    while k < 2 * n:
        yk = y[k]
        for i in range(w):
            work[i] += ABT[k, i] * yk
        k += 1
    cage = (0.0, 0.0, 0.0, 0.0, 0.0)
    for b in range(bearings.shape[0]):
        br = bearings[b]
        if b == 0 or not _same_cage(bearings[b - 1], br):  # bearings on one cage motion: its trigonometry once
            cage = _cage(br, ph, ph_flag)
        fx, fy = _bearing_force_cage(b, ph, ph_flag, sf, y, sy, cage)
        ix = br.ix
        iy = br.iy
        hx = br.hx
        hy = br.hy
        # one sweep per bearing (the housing's reaction with it: the same operations in the same order)
        if hx >= 0 and hy >= 0:
            for i in range(w):
                work[i] = ((work[i] + (MinvT[ix, i] * fx + MinvT[iy, i] * fy)) - MinvT[hx, i] * fx) - MinvT[hy, i] * fy
        else:
            for i in range(w):
                work[i] += MinvT[ix, i] * fx + MinvT[iy, i] * fy
            if hx >= 0:
                for i in range(w):
                    work[i] -= MinvT[hx, i] * fx
            if hy >= 0:
                for i in range(w):
                    work[i] -= MinvT[hy, i] * fy
    for i in range(n):
        dy[n + i] = work[i]


@njit(**_KERNEL)
def rhs_unpadded(t, t_flag, y, dy, sy):
    """:func:`rhs` with the linear part swept over the n columns straight into ``dy`` (the form before
    the padded accumulator of :func:`_rhs`): the reference the tests compare :func:`rhs` with, bit
    for bit, and the baseline of ``benchmarks/bench_integrators.py``."""
    n, ABT, MinvT, bearings = sy.n, sy.ABT, sy.MinvT, sy.bearings
    a_static, a_cos, a_sin = sy.a_static, sy.a_cos, sy.a_sin
    ph, sf, ph_flag, ct, st = _shaft_phase(t, t_flag, sy.omega, sy.fm)
    for i in range(n):
        dy[i] = y[n + i]
        dy[n + i] = a_static[i] + a_cos[i] * ct + a_sin[i] * st
    for k in range(2 * n):
        yk = y[k]
        for i in range(n):
            dy[n + i] += ABT[k, i] * yk
    for b in range(bearings.shape[0]):
        fx, fy = bearing_force(b, ph, ph_flag, sf, y, sy)
        br = bearings[b]
        ix = br.ix
        iy = br.iy
        hx = br.hx
        hy = br.hy
        for i in range(n):
            dy[n + i] += MinvT[ix, i] * fx + MinvT[iy, i] * fy
        if hx >= 0:
            for i in range(n):
                dy[n + i] -= MinvT[hx, i] * fx
        if hy >= 0:
            for i in range(n):
                dy[n + i] -= MinvT[hy, i] * fy


@njit(**_INTERNAL)
def _emit(t0, h, y0, f0, y1, f1, t_flag, k, grid, disp, acc, ytmp, ftmp, sy):
    """Write every output sample of ``grid`` in (t0, t0+h] by cubic Hermite interpolation; returns next k."""
    n = sy.n
    t_out0, dt_out, n_out, out_dofs = grid.t_out0, grid.dt_out, grid.n_out, grid.out_dofs
    work = np.empty(sy.ABT.shape[1] + 2)
    work[sy.ABT.shape[1]] = np.nan  # no t_flag held yet (np.empty: no np.full to compile)
    m = y0.shape[0]
    t1 = t0 + h
    while k < n_out:
        tk = t_out0 + k * dt_out
        if tk > t1 + 1e-12 * abs(t1):
            break
        th = (tk - t0) / h
        if th < 0.0:
            th = 0.0
        for i in range(m):
            dyv = y1[i] - y0[i]
            ytmp[i] = ((1.0 - th) * y0[i] + th * y1[i]
                       + th * (th - 1.0) * ((1.0 - 2.0 * th) * dyv + (th - 1.0) * h * f0[i] + th * h * f1[i]))
        _rhs(tk, t_flag, ytmp, ftmp, work, sy)
        for c in range(out_dofs.shape[0]):
            disp[c, k] = ytmp[out_dofs[c]]
            acc[c, k] = ftmp[n + out_dofs[c]]
        k += 1
    return k


# Continuous extension of Dormand–Prince 5(4) (Shampine 1986; the P matrix of scipy's RK45):
# y(t0 + th h) = y0 + h sum_i k_i sum_j P[i, j] th^(j+1), i over stages 1, 3, 4, 5, 6, 7 (b_2 = 0);
# it is 4th order, matches y0 and y1 and their derivatives k1 and k7 (FSAL).
_P1 = (1.0, -8048581381.0 / 2820520608.0, 8663915743.0 / 2820520608.0, -12715105075.0 / 11282082432.0)
_P3 = (0.0, 131558114200.0 / 32700410799.0, -68118460800.0 / 10900136933.0, 87487479700.0 / 32700410799.0)
_P4 = (0.0, -1754552775.0 / 470086768.0, 14199869525.0 / 1410260304.0, -10690763975.0 / 1880347072.0)
_P5 = (0.0, 127303824393.0 / 49829197408.0, -318862633887.0 / 49829197408.0, 701980252875.0 / 199316789632.0)
_P6 = (0.0, -282668133.0 / 205662961.0, 2019193451.0 / 616988883.0, -1453857185.0 / 822651844.0)
_P7 = (0.0, 40617522.0 / 29380423.0, -110615467.0 / 29380423.0, 69997945.0 / 29380423.0)

#: Output modes of :func:`integrate_dopri`: how displacement and acceleration are sampled.
#: EMIT_DENSE (default): the state from the Dormand–Prince continuous extension; acceleration =
#: the output DOFs' rows of the right-hand side at that state (:func:`_acc_rows`: forcing, those
#: rows of the linear part, every bearing force), equal to the full right-hand side's rows.
#: EMIT_HERMITE_RHS: cubic Hermite state between step ends, acceleration = one full right-hand
#: side at the interpolated state per sample (the reference path).
#: EMIT_DENSE_DERIVATIVE: acceleration = time derivative of the continuous extension's v rows, no
#: right-hand side at all (cheapest; 10-20x less accurate on acceleration, see docs/validation.md).
EMIT_DENSE, EMIT_HERMITE_RHS, EMIT_DENSE_DERIVATIVE = 0, 1, 2


@njit(**_KERNEL, inline='always')
def _dense_w(th, p):
    """sum_j p[j] th^(j+1) (weight of one stage in the continuous extension)."""
    return th * (p[0] + th * (p[1] + th * (p[2] + th * p[3])))


@njit(**_KERNEL, inline='always')
def _dense_dw(th, p):
    """d/dth of :func:`_dense_w`."""
    return p[0] + th * (2.0 * p[1] + th * (3.0 * p[2] + th * 4.0 * p[3]))


@njit(**_KERNEL, inline='always')
def _dense_weights(th):
    """Weights of stages 1, 3, 4, 5, 6, 7 in the continuous extension at fraction ``th`` of the step
    (:func:`_dense_w`; the state is y0 + h sum_j w_j k_j)."""
    return (_dense_w(th, _P1), _dense_w(th, _P3), _dense_w(th, _P4), _dense_w(th, _P5), _dense_w(th, _P6),
            _dense_w(th, _P7))


@njit(**_KERNEL, inline='always')
def _sample_fraction(k, t0, h, t_out0, dt_out):
    """Fraction of the step (t0, t0+h] at output sample k (clamped at 0), or -1.0 when sample k lies
    past the step's end."""
    tk = t_out0 + k * dt_out
    t1 = t0 + h
    if tk > t1 + 1e-12 * abs(t1):
        return -1.0
    th = (tk - t0) / h
    return th if th >= 0.0 else 0.0


@njit(**_INTERNAL)
def _emit_dense(t0, h, y0, k1, k3, k4, k5, k6, k7, k, grid, n, disp, acc):
    """Write every output sample of ``grid`` in (t0, t0+h] from the continuous extension: displacement
    from its u rows, acceleration from the derivative of its v rows; returns next k."""
    t_out0, dt_out, n_out, out_dofs = grid.t_out0, grid.dt_out, grid.n_out, grid.out_dofs
    nch = out_dofs.shape[0]
    while k < n_out:
        th = _sample_fraction(k, t0, h, t_out0, dt_out)
        if th < 0.0:
            break
        w1, w3, w4, w5, w6, w7 = _dense_weights(th)
        d1 = _dense_dw(th, _P1)
        d3 = _dense_dw(th, _P3)
        d4 = _dense_dw(th, _P4)
        d5 = _dense_dw(th, _P5)
        d6 = _dense_dw(th, _P6)
        d7 = _dense_dw(th, _P7)
        for c in range(nch):
            i = out_dofs[c]
            disp[c, k] = y0[i] + h * (w1 * k1[i] + w3 * k3[i] + w4 * k4[i] + w5 * k5[i] + w6 * k6[i] + w7 * k7[i])
            j = n + i
            acc[c, k] = d1 * k1[j] + d3 * k3[j] + d4 * k4[j] + d5 * k5[j] + d6 * k6[j] + d7 * k7[j]
        k += 1
    return k


@njit(**_INTERNAL)  # called once per output sample, not inlined (compile time)
def _acc_rows(t, t_flag, y, out_dofs, acc, k, sy, need):
    """Rows ``n + out_dofs`` of :func:`_rhs` (the accelerations of the output DOFs) at state ``y``,
    written to ``acc[:, k]``: the same operations in the same order as :func:`_rhs`, on those rows
    only.  Bearing b's force is computed where ``need[b]`` (:func:`_bearings_needed`): where M^-1
    couples it to an output DOF; the others add exact zeros in :func:`_rhs`.  Called, not inlined; its
    arrays and those of ``sy`` :func:`_borrowed` on entry (see :func:`_rhs`)."""
    y, out_dofs, acc, need = _borrowed(y), _borrowed(out_dofs), _borrowed(acc), _borrowed(need)
    sy = _borrowed_system(sy)
    n, ABT, MinvT, a_static, a_cos, a_sin = sy.n, sy.ABT, sy.MinvT, sy.a_static, sy.a_cos, sy.a_sin
    bearings = sy.bearings
    ph, sf, ph_flag, ct, st = _shaft_phase(t, t_flag, sy.omega, sy.fm)
    nch = out_dofs.shape[0]
    for c in range(nch):
        i = out_dofs[c]
        a = a_static[i] + a_cos[i] * ct + a_sin[i] * st
        for kk in range(2 * n):
            a += ABT[kk, i] * y[kk]
        acc[c, k] = a
    cage = (0.0, 0.0, 0.0, 0.0, 0.0)
    held = -1  # the bearing whose cage state is held
    for b in range(bearings.shape[0]):
        if not need[b]:
            continue
        br = bearings[b]
        if held < 0 or not _same_cage(bearings[held], br):
            cage = _cage(br, ph, ph_flag)
            held = b
        fx, fy = _bearing_force_cage(b, ph, ph_flag, sf, y, sy, cage)
        ix = br.ix
        iy = br.iy
        hx = br.hx
        hy = br.hy
        for c in range(nch):
            i = out_dofs[c]
            acc[c, k] += MinvT[ix, i] * fx + MinvT[iy, i] * fy
        if hx >= 0:
            for c in range(nch):
                acc[c, k] -= MinvT[hx, out_dofs[c]] * fx
        if hy >= 0:
            for c in range(nch):
                acc[c, k] -= MinvT[hy, out_dofs[c]] * fy


def _bearings_needed(out_dofs, sy):
    """need[b]: a row of M^-1 at bearing b's DOFs is non-zero in a column of ``out_dofs`` (numpy: one
    call per integration, one compiled kernel less)."""
    out_dofs = np.asarray(out_dofs, dtype=np.int64)
    need = np.zeros(sy.bearings.shape[0], dtype=np.bool_)
    for b, br in enumerate(sy.bearings):
        rows = [int(br[f]) for f in ("ix", "iy", "hx", "hy") if br[f] >= 0]
        need[b] = bool(np.any(sy.MinvT[np.ix_(rows, out_dofs)] != 0.0))
    return need


@njit(**_KERNEL)
def _acc_rows_test(t, t_flag, y, out_dofs, sy, need):
    acc = np.zeros((out_dofs.shape[0], 1))
    _acc_rows(t, t_flag, y, out_dofs, acc, 0, sy, need)
    return acc[:, 0]


def acc_rows(t, t_flag, y, out_dofs, sy):
    """The accelerations of ``out_dofs`` at state ``y`` (the rows of :func:`rhs`; for tests)."""
    return _acc_rows_test(t, t_flag, y, out_dofs, sy, _bearings_needed(out_dofs, sy))


@njit(**_KERNEL, inline='always')  # inlined into the step loop: a call per step measured 18 % of the core
def _emit_dense_rhs(t0, h, y0, k1, k3, k4, k5, k6, k7, t_flag, k, grid, disp, acc, ytmp, need, sy):
    """Write every output sample of ``grid`` in (t0, t0+h]: state from the continuous extension,
    acceleration from :func:`_acc_rows` at that state; returns next k."""
    t_out0, dt_out, n_out, out_dofs = grid.t_out0, grid.dt_out, grid.n_out, grid.out_dofs
    m = 2 * sy.n
    nch = out_dofs.shape[0]
    while k < n_out:
        th = _sample_fraction(k, t0, h, t_out0, dt_out)
        if th < 0.0:
            break
        tk = t_out0 + k * dt_out
        w1, w3, w4, w5, w6, w7 = _dense_weights(th)
        w1, w3, w4, w5, w6, w7 = h * w1, h * w3, h * w4, h * w5, h * w6, h * w7
        for i in range(m):
            ytmp[i] = y0[i] + (w1 * k1[i] + w3 * k3[i] + w4 * k4[i] + w5 * k5[i] + w6 * k6[i] + w7 * k7[i])
        for c in range(nch):
            disp[c, k] = ytmp[out_dofs[c]]
        _acc_rows(tk, t_flag, ytmp, out_dofs, acc, k, sy, need)
        k += 1
    return k


#: Relative step of the forward differences of :func:`static_jacobian` (scipy's 2-point default).
FD_REL_STEP = np.finfo(np.float64).eps ** 0.5


@njit(**_KERNEL)
def _static_residual(u, M, sy, J):
    """M dv/dt at displacement ``u``, velocity 0, t = 0: the static-equilibrium residual [N]; where
    ``J`` has n rows (n x n; 0 rows: the residual only) also its forward-difference Jacobian into
    ``J``, with the steps of scipy's ``approx_derivative(method='2-point')``: column j from
    u + h_j e_j, h_j = FD_REL_STEP sign(u_j) max(1, |u_j|) (sign(0) = +1), divided by the step as
    represented, (u_j + h_j) - u_j.  One compiled call per Jacobian (n + 1 residuals)."""
    sy = _borrowed_system(sy)
    n = sy.n
    y = np.zeros(2 * n)
    for i in range(n):
        y[i] = u[i]
    dy = np.empty(2 * n)
    work = np.empty(sy.ABT.shape[1] + 2)
    work[sy.ABT.shape[1]] = np.nan  # no t_flag held yet (np.empty: no np.full to compile)
    r = np.zeros(n)
    for col in range(-1, J.shape[0] if J.shape[0] == n else 0):  # -1: at u itself
        if col >= 0:
            uj = u[col]
            sign = 1.0 if uj >= 0.0 else -1.0
            y[col] = uj + FD_REL_STEP * sign * max(1.0, abs(uj))
        _rhs(0.0, 0.0, y, dy, work, sy)
        for i in range(n):
            a = 0.0
            for j in range(n):
                a += M[i, j] * dy[n + j]
            if col < 0:
                r[i] = a
            else:
                J[i, col] = (a - r[i]) / (y[col] - u[col])
        if col >= 0:
            y[col] = u[col]
    return r


def static_residual(u, M, sy):
    """M dv/dt at displacement ``u``, velocity 0, t = 0: the static-equilibrium residual [N]
    (:func:`_static_residual`)."""
    return _static_residual(u, M, sy, np.empty((0, sy.n)))


def static_jacobian(u, M, sy):
    """Forward-difference Jacobian of :func:`static_residual` at ``u`` (n x n), the float64
    operations of scipy's ``approx_derivative(method='2-point')`` (:func:`_static_residual`)."""
    J = np.empty((sy.n, sy.n))
    _static_residual(np.asarray(u, dtype=np.float64), M, sy, J)
    return J


@njit(**_INTERNAL)
def _diverged(y, n, limit):
    for i in range(n):
        if not (abs(y[i]) <= limit):  # also catches NaN
            return True
    return False


def _run_arrays(where, y0, grid, sy):
    """``y0`` as float64 (2n), and the output arrays (disp, acc: channels x n_out) of ``grid``; checks that
    ``grid`` and ``sy`` come from their builders and that the grid's DOFs lie within n."""
    if not isinstance(sy, System):
        raise TypeError(f"{where}: sy must be a System (make_system), got {type(sy).__name__}")
    if not isinstance(grid, OutputGrid):
        raise TypeError(f"{where}: grid must be an OutputGrid (make_output_grid), got {type(grid).__name__}")
    if grid.out_dofs.shape[0] and grid.out_dofs.max() >= sy.n:
        raise ValueError(f"{where}: grid.out_dofs must lie in [0, {sy.n})")
    y0 = _floats(where, "y0", y0, (2 * sy.n,))
    nch = grid.out_dofs.shape[0]
    return y0, np.zeros((nch, grid.n_out)), np.zeros((nch, grid.n_out))


def integrate_rk4(y0, t0, h, n_steps, grid, sy, div_limit=DIV_LIMIT):
    """Classical fixed-step RK4 (the paper's scheme at dt = 1 us): ``n_steps`` steps of ``h`` [s] from
    state ``y0`` (2n) at ``t0`` [s], sampled on ``grid`` (:func:`make_output_grid`); status 1 where a
    displacement exceeds ``div_limit`` [m].

    Returns (disp[n_ch, n_out], acc[n_ch, n_out], status, steps). Output samples are cubic-Hermite
    interpolated between steps; acceleration is the right-hand side evaluated there.  The defect
    switch is evaluated at each stage time.

    Plain Python: it allocates and calls the compiled step loop :func:`_rk4_steps` (an njit
    wrapper would be one more compiled layer re-optimizing and re-generating all the code it links).
    """
    y0, disp, acc = _run_arrays("integrate_rk4", y0, grid, sy)
    scratch = np.empty((10, 2 * sy.n))
    work = np.full(sy.ABT.shape[1] + 2, np.nan)
    status, steps = _rk4_steps(y0, float(t0), float(h), int(n_steps), float(div_limit), grid, sy, disp, acc,
                               scratch, work)
    return disp, acc, status, steps


@njit(**_KERNEL)
def _rk4_steps(y0, t0, h, n_steps, div_limit, grid, sy, disp, acc, scratch, work):
    """The step loop of :func:`integrate_rk4` on :func:`_borrowed` arrays; returns (status, steps)."""
    sy = _borrowed_system(sy)
    grid = _borrowed_grid(grid)
    n = sy.n
    t_out0, n_out, out_dofs = grid.t_out0, grid.n_out, grid.out_dofs
    y0 = _borrowed(y0)
    disp = _borrowed(disp)
    acc = _borrowed(acc)
    scratch = _borrowed(scratch)
    work = _borrowed(work)

    def f(tt, tt_flag, yy, out):
        _rhs(tt, tt_flag, yy, out, work, sy)

    m = 2 * n
    y, k1, k2, k3, k4 = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4]
    yt, y_new, f_new, ytmp, ftmp = scratch[5], scratch[6], scratch[7], scratch[8], scratch[9]
    for i in range(m):
        y[i] = y0[i]
    nch = out_dofs.shape[0]
    t = t0
    f(t, t, y, k1)
    k = 0
    # sample at t0 itself
    if n_out > 0 and abs(t_out0 - t0) <= 1e-15:
        for c in range(nch):
            disp[c, 0] = y[out_dofs[c]]
            acc[c, 0] = k1[n + out_dofs[c]]
        k = 1
    for step in range(n_steps):
        th = t + 0.5 * h
        for i in range(m):
            yt[i] = y[i] + 0.5 * h * k1[i]
        f(th, th, yt, k2)
        for i in range(m):
            yt[i] = y[i] + 0.5 * h * k2[i]
        f(th, th, yt, k3)
        for i in range(m):
            yt[i] = y[i] + h * k3[i]
        f(t + h, t + h, yt, k4)
        for i in range(m):
            y_new[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        t_new = t0 + (step + 1) * h
        if _diverged(y_new, n, div_limit):
            return 1, step + 1
        f(t_new, t_new, y_new, f_new)
        k = _emit(t, h, y, k1, y_new, f_new, t + 0.5 * h, k, grid, disp, acc, ytmp, ftmp, sy)
        for i in range(m):
            y[i] = y_new[i]
            k1[i] = f_new[i]
        t = t_new
    return 0, n_steps


# Dormand–Prince 5(4) tableau
_C2, _C3, _C4, _C5 = 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0
_A21 = 1.0 / 5.0
_A31, _A32 = 3.0 / 40.0, 9.0 / 40.0
_A41, _A42, _A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
_A51, _A52, _A53, _A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
_A61, _A62, _A63, _A64, _A65 = 9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0
_B1, _B3, _B4, _B5, _B6 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
# error coefficients b - b*
_E1, _E3, _E4, _E5, _E6, _E7 = (71.0 / 57600.0, -71.0 / 16695.0, 71.0 / 1920.0,
                                -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0)


def integrate_dopri(y0, t0, t_end, grid, tol, sy, events=None, emit_mode=EMIT_DENSE):
    """Adaptive Dormand–Prince 5(4) with error control, FSAL, and steps clipped at ``events``: state
    ``y0`` (2n) from ``t0`` to ``t_end`` [s], sampled on ``grid`` (:func:`make_output_grid`), error and
    step control ``tol`` (:func:`make_tolerances`).

    ``events`` (sorted times [s]; None: none) are where the right-hand side is discontinuous (a ball
    enters or leaves a rectangular spall); no step straddles one, and within a step the defect
    switch is frozen at the step midpoint.  Error norm: RMS of e_i / (atol_i + rtol |y_i|).
    ``emit_mode``: how samples are taken (``EMIT_*``).
    Returns (disp, acc, status, accepted_steps, rejected_steps).

    Plain Python: it allocates and calls the compiled step loop of output mode ``emit_mode``
    (:data:`_DOPRI_STEPS`; only the modes used compile).
    """
    where = "integrate_dopri"
    y0, disp, acc = _run_arrays(where, y0, grid, sy)
    if not isinstance(tol, Tolerances):
        raise TypeError(f"{where}: tol must be Tolerances (make_tolerances), got {type(tol).__name__}")
    if tol.atol.shape != (2 * sy.n,):
        raise ValueError(f"{where}: tol.atol must have shape ({2 * sy.n},), got {tol.atol.shape}")
    events = np.zeros(0) if events is None else _floats(where, "events", events, (None,))
    scratch = np.empty((12, 2 * sy.n))
    work = np.full(sy.ABT.shape[1] + 2, np.nan)
    need = _bearings_needed(grid.out_dofs, sy)
    status, accepted, rejected = _DOPRI_STEPS[int(emit_mode)](
        y0, float(t0), float(t_end), events, grid, tol, sy, disp, acc, scratch, work, need)
    return disp, acc, status, accepted, rejected


def _dopri_stepper(emit_mode):
    """The compiled step loop of :func:`integrate_dopri` for output mode ``emit_mode``.

    The mode is a constant of the compiled code (a closure variable): numba prunes the other
    modes' branches before typing, so a mode compiles and links only its own output path (the
    cache keys each on the closure's value)."""

    @njit(**_KERNEL)
    def _dopri_steps(y0, t0, t_end, events, grid, tol, sy, disp, acc, scratch, work, need):
        """The step loop of :func:`integrate_dopri`, which allocates its output and scratch arrays and
        holds them: here every array is :func:`_borrowed`.  Returns (status, accepted, rejected)."""
        sy = _borrowed_system(sy)
        grid = _borrowed_grid(grid)
        tol = _borrowed_tolerances(tol)
        n = sy.n
        t_out0, n_out, out_dofs = grid.t_out0, grid.n_out, grid.out_dofs
        rtol, atol = tol.rtol, tol.atol
        y0 = _borrowed(y0)
        events = _borrowed(events)
        disp = _borrowed(disp)
        acc = _borrowed(acc)
        scratch = _borrowed(scratch)
        work = _borrowed(work)
        need = _borrowed(need)

        def f(tt, tt_flag, yy, out):
            _rhs(tt, tt_flag, yy, out, work, sy)

        m = 2 * n
        y, k1, k2, k3, k4, k5 = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4], scratch[5]
        k6, k7, yt, y_new, ytmp, ftmp = scratch[6], scratch[7], scratch[8], scratch[9], scratch[10], scratch[11]
        for i in range(m):
            y[i] = y0[i]
        nch = out_dofs.shape[0]
        n_ev = events.shape[0]
        ev = 0
        t = t0
        while ev < n_ev and events[ev] <= t:
            ev += 1
        h = min(tol.h_init, tol.h_max)
        seg_end = events[ev] if ev < n_ev else t_end + 1.0
        f(t, t + 0.5 * min(h, seg_end - t), y, k1)
        k = 0
        if n_out > 0 and abs(t_out0 - t0) <= 1e-15:
            for c in range(nch):
                disp[c, 0] = y[out_dofs[c]]
                acc[c, 0] = k1[n + out_dofs[c]]
            k = 1
        accepted = 0
        rejected = 0
        while t < t_end:
            if accepted + rejected >= tol.max_steps:
                return 3, accepted, rejected
            hit = False
            t_target = t_end
            if ev < n_ev and events[ev] < t_end:
                t_target = events[ev]
                hit = True
            h_try = h
            if t + h >= t_target - 1e-14 * abs(t_target):
                h = t_target - t
                hit_now = True
            else:
                hit_now = False
            tf = t + 0.5 * h
            for i in range(m):
                yt[i] = y[i] + h * _A21 * k1[i]
            f(t + _C2 * h, tf, yt, k2)
            for i in range(m):
                yt[i] = y[i] + h * (_A31 * k1[i] + _A32 * k2[i])
            f(t + _C3 * h, tf, yt, k3)
            for i in range(m):
                yt[i] = y[i] + h * (_A41 * k1[i] + _A42 * k2[i] + _A43 * k3[i])
            f(t + _C4 * h, tf, yt, k4)
            for i in range(m):
                yt[i] = y[i] + h * (_A51 * k1[i] + _A52 * k2[i] + _A53 * k3[i] + _A54 * k4[i])
            f(t + _C5 * h, tf, yt, k5)
            for i in range(m):
                yt[i] = y[i] + h * (_A61 * k1[i] + _A62 * k2[i] + _A63 * k3[i] + _A64 * k4[i] + _A65 * k5[i])
            f(t + h, tf, yt, k6)
            for i in range(m):
                y_new[i] = y[i] + h * (_B1 * k1[i] + _B3 * k3[i] + _B4 * k4[i] + _B5 * k5[i] + _B6 * k6[i])
            f(t + h, tf, y_new, k7)
            err = 0.0
            for i in range(m):
                e = h * (_E1 * k1[i] + _E3 * k3[i] + _E4 * k4[i] + _E5 * k5[i] + _E6 * k6[i] + _E7 * k7[i])
                sc = atol[i] + rtol * max(abs(y[i]), abs(y_new[i]))
                e /= sc
                err += e * e
            err = math.sqrt(err / m)
            if not (err == err):  # NaN
                return 1, accepted, rejected
            if err <= 1.0:
                t_new = t_target if hit_now else t + h
                if _diverged(y_new, n, tol.div_limit):
                    return 1, accepted, rejected
                if emit_mode == EMIT_DENSE:
                    k = _emit_dense_rhs(t, t_new - t, y, k1, k3, k4, k5, k6, k7, tf, k, grid, disp, acc, ytmp, need, sy)
                elif emit_mode == EMIT_DENSE_DERIVATIVE:
                    k = _emit_dense(t, t_new - t, y, k1, k3, k4, k5, k6, k7, k, grid, n, disp, acc)
                else:
                    k = _emit(t, t_new - t, y, k1, y_new, k7, tf, k, grid, disp, acc, ytmp, ftmp, sy)
                accepted += 1
                h_used = t_new - t
                t = t_new
                for i in range(m):
                    y[i] = y_new[i]
                fac = 0.9 * err ** -0.2 if err > 1e-10 else 5.0
                h_next = h_used * min(5.0, max(0.2, fac))
                if hit_now and hit:
                    # crossed into a new segment: the switch changed, FSAL derivative is stale
                    while ev < n_ev and events[ev] <= t:
                        ev += 1
                    seg_end = events[ev] if ev < n_ev else t_end + 1.0
                    h = min(max(h_try, h_next), tol.h_max)
                    f(t, t + 0.5 * min(h, seg_end - t), y, k1)
                else:
                    h = min(h_next, tol.h_max)
                    for i in range(m):
                        k1[i] = k7[i]
            else:
                rejected += 1
                h = h * max(0.1, 0.9 * err ** -0.2)
                if h < tol.h_min:
                    return 2, accepted, rejected
        return 0, accepted, rejected

    return _dopri_steps


#: The step loop of :func:`integrate_dopri` per output mode (compiled on first use).
_DOPRI_STEPS = {mode: _dopri_stepper(mode) for mode in (EMIT_DENSE, EMIT_HERMITE_RHS, EMIT_DENSE_DERIVATIVE)}


def cache_ready(integrator: str = "dopri", also=()) -> bool:
    """Whether every kernel of a ``simulate`` with ``integrator`` (and the dispatchers ``also``) is
    compiled in this process or held, current (same source), in numba's on-disk cache: then a first
    call loads it and does not compile."""
    steps = _rk4_steps if integrator == "rk4" else _DOPRI_STEPS[EMIT_DENSE]
    return on_disk((_rhs, _acc_rows, steps, _DOPRI_STEPS[EMIT_DENSE], _table_shaft_phase, rotation_time, _diverged, rhs,
                    _static_residual, *also), or_compiled=True)


def _typing_system():
    """A System of one bearing and 4 DOFs: the argument types of every kernel (sizes do not enter them)."""
    return make_system(np.zeros((8, 4)), np.eye(4), np.zeros(1, dtype=BEARING_DTYPE), np.zeros((1, 1)))


def compile_step_loop(emit_mode=EMIT_DENSE):
    """Compile the step loop of :func:`integrate_dopri` for ``emit_mode`` with the argument types
    :func:`integrate_dopri` passes (or load it from numba's cache), without running it."""
    from numba import typeof

    sy = _typing_system()
    grid = make_output_grid(0.0, 1.0, 1, np.zeros(1, dtype=np.int64))
    tol = make_tolerances(1e-6, np.ones(8))
    vec, mat = typeof(np.zeros(1)), typeof(np.zeros((1, 1)))
    f64 = typeof(0.0)
    _DOPRI_STEPS[int(emit_mode)].compile((vec, f64, f64, vec, typeof(grid), typeof(tol), typeof(sy), mat, mat, mat,
                                          vec, typeof(np.zeros(1, dtype=np.bool_))))


def compile_defect_helpers():
    """Compile the defect helpers the contact model calls (the right-hand side and the output rows
    both call them) for the contact loop's argument types, or load them from numba's cache; a second
    process calls it first (:func:`faultgen.physics.simulate.compile_beside`), so that the first
    finds them cached when its right-hand side reaches them."""
    from numba import typeof, types

    f = types.float64
    rec = typeof(np.zeros(1, dtype=DEFECT_DTYPE)[0])
    for kernel, sig in ((_edge_s, (f, f, f)), (_drop_edge, (f,) * 5), (_pit_chord, (f, f, types.boolean)),
                        (_drop_pit, (f,) * 5), (_drop_pit_elastic, (f,) * 7),
                        (_race_pit_drop, (f, f, rec, f, types.boolean)), (_drop_convex_race, (f, f, f)),
                        (_spot_offset, (rec, types.int64)), (_drop_ball_spot, (f,) * 4)):
        kernel.compile(sig)


def compile_output_rows():
    """Compile :func:`_acc_rows` for the step loop's argument types (``k`` an int64 variable, not the
    literal of :func:`acc_rows`), the defect helpers with it, or load them from numba's cache.
    A second process calls it while the first compiles the right-hand side and the step loop
    (:func:`faultgen.physics.simulate.compile_beside`): the step loop then loads this code from the
    cache."""
    from numba import typeof, types

    sy = _typing_system()
    vec, mat = typeof(np.zeros(1)), typeof(np.zeros((1, 1)))
    _acc_rows.compile((types.float64, types.float64, vec, typeof(np.zeros(1, dtype=np.int64)), mat, types.int64,
                       typeof(sy), typeof(np.zeros(1, dtype=np.bool_))))


def on_disk(dispatchers, or_compiled: bool = False) -> bool:
    """Whether every dispatcher's compiled code is in numba's on-disk cache, current (same source)
    -- or, with ``or_compiled``, compiled in this process."""
    for d in dispatchers:
        if or_compiled and d.overloads:
            continue
        try:
            if not d._cache._cache_file._load_index():  # {} when missing or stale (numba checks the source stamp)
                return False
        except Exception:  # numba's internals moved: assume it compiles
            return False
    return True
