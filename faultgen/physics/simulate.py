"""Scenario -> rig arrays -> integration -> Recording (the simulator's friendly layer).

Builds the arrays the numba core (:mod:`faultgen.core`) takes, finds the static equilibrium,
integrates, and resamples to the output rate with an anti-aliasing FIR filter.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from faultgen import core
from faultgen.core.signals import resample_poly
from faultgen.physics.bearing import Bearing
from faultgen.physics import profiles
from faultgen.physics.faults import REGISTRY, kind_of_code
from faultgen.errors import ParameterError, SimulationError
from faultgen.physics.rig import get_rig
from faultgen.physics.scenario import Scenario

G = 9.80665  # m/s^2
#: Internal output grid = OVERSAMPLE x fs (content above fs_int/2 is negligible: modes < 4 kHz), decimated by a Kaiser FIR (core.signals.resample_poly).
OVERSAMPLE = 2
#: Displacement above which a run is declared divergent [m] (100x any clearance + deflection).
DIVERGENCE_LIMIT = 1e-3
#: Error scales: atol = rtol * scale for displacements [m] and velocities [m/s].
DISP_SCALE = 1e-5
VEL_SCALE = 1e-2


@dataclass
class SystemArrays:
    """Everything the core needs for one scenario (plain arrays), plus the physical matrices.

    ``bearings`` / ``defects`` are the record arrays of :data:`faultgen.core.BEARING_DTYPE` /
    :data:`faultgen.core.DEFECT_DTYPE`; :meth:`system` packs them with the pre-multiplied matrices
    into the :class:`faultgen.core.System` the kernels take.
    """

    n: int
    A: np.ndarray
    B: np.ndarray
    Minv: np.ndarray
    a_static: np.ndarray
    a_cos: np.ndarray
    a_sin: np.ndarray
    omega: float
    bearings: np.ndarray
    boff: np.ndarray
    defects: np.ndarray
    out_dofs: np.ndarray
    out_names: tuple
    fm: np.ndarray = field(default_factory=lambda: np.zeros(3))  # speed fluctuation (a, w_m, psi)
    y_offset: int = 0      # index of the first y-plane rotor DOF
    n_stations: int = 0
    M: np.ndarray = field(repr=False, default=None)
    K: np.ndarray = field(repr=False, default=None)
    C: np.ndarray = field(repr=False, default=None)
    u_rot: np.ndarray = field(repr=False, default=None)  # [2, n] quasi-static rotating-force response
    u_harm: np.ndarray = field(repr=False, default=None)  # [n] complex steady harmonic response (start_state)

    def system(self, imbalance=True) -> core.System:
        """The :class:`faultgen.core.System` of this scenario (``imbalance=False`` zeroes the imbalance)."""
        abt = np.hstack([self.A, self.B]).T
        ac, as_ = (self.a_cos, self.a_sin) if imbalance else (None, None)
        return core.make_system(abt, self.Minv.T, self.bearings, self.boff, a_static=self.a_static, a_cos=ac,
                                a_sin=as_, omega=self.omega, fm=self.fm, defects=self.defects)


def bearing_record(b: Bearing, omega_shaft, theta0, lam, axial_preload: float = 0.0):
    """The core's record (:data:`faultgen.core.BEARING_DTYPE`) for a bearing, DOFs unset, no defects.

    ``axial_preload`` F_a [N] > 0: the clearance is taken up by the rings' axial shift and the
    record's C_r is minus the equivalent radial interference of :meth:`Bearing.axial_preload`, so
    every ball is loaded at rest (kinematics stay at the catalog contact angle)."""
    rec = np.zeros((), dtype=core.BEARING_DTYPE)
    rec["kb"] = b.load_deflection_constant
    rec["cr"] = -b.axial_preload(axial_preload)["radial_interference"] if axial_preload > 0 else b.clearance
    rec["omega_c"] = b.cage_speed(omega_shaft)
    rec["theta0"] = theta0
    rec["lam"] = lam
    rec["ball_radius"] = b.ball_diameter / 2
    rec["r_inner"] = b.inner_race_diameter / 2
    rec["r_outer"] = b.outer_race_diameter / 2
    rec["ix"], rec["iy"], rec["hx"], rec["hy"] = 0, 1, -1, -1
    rec["nballs"] = b.n_balls
    return rec


def outer_defect_record(b: Bearing, centre, width, depth, profile):
    """Defect-table row (:data:`faultgen.core.DEFECT_DTYPE`) of an outer-race spall centred at ``centre``."""
    rec = np.zeros((), dtype=core.DEFECT_DTYPE)
    r = b.ball_diameter / 2
    ro = b.outer_race_diameter / 2
    dphi = width / ro
    rec["kind"] = core.DEFECT_OUTER
    rec["ball"] = -1
    rec["profile"] = _profile(profile)
    rec["angle0"] = (centre - dphi / 2) % (2 * math.pi)
    rec["speed"] = 0.0  # the outer ring is fixed
    rec["span"] = dphi
    # eq. 10: the ball cannot drop deeper than its curvature allows over a spall of width W
    rec["cd"] = min(depth, r - math.sqrt(max(r * r - (width / 2) ** 2, 0.0)))
    rec["width"] = width
    rec["depth"] = depth
    return rec


def _profile(profile):
    return core.PROFILE_GEOMETRIC if profile == "geometric" else core.PROFILE_RECTANGULAR


def inner_drop(b: Bearing, width, depth):
    """C_d [m] of an inner-race spall of width W, depth H (see :mod:`faultgen.core.dynamics`):
    min(H, R_i (1 - cos a) + r - sqrt(r^2 - (R_i sin a)^2)), a = W / (2 R_i)."""
    r, ri = b.ball_diameter / 2, b.inner_race_diameter / 2
    a = width / (2 * ri)
    x = ri * math.sin(a)
    return min(depth, ri * (1 - math.cos(a)) + r - math.sqrt(max(r * r - x * x, 0.0)))


def ball_spot_drops(b: Bearing, width, depth):
    """(C_d against the outer race, C_d against the inner race) [m] of a spot of width W, depth H
    on a ball: r (1 - cos beta) -/+ (R - sqrt(R^2 - (r sin beta)^2)), beta = W / (2 r), capped at H."""
    r = b.ball_diameter / 2
    beta = width / (2 * r)
    x = r * math.sin(beta)
    ro, ri = b.outer_race_diameter / 2, b.inner_race_diameter / 2
    base = r * (1 - math.cos(beta))
    return (min(depth, base - (ro - math.sqrt(ro * ro - x * x))),
            min(depth, base + (ri - math.sqrt(ri * ri - x * x))))


def inner_defect_record(b: Bearing, centre, width, depth, profile, omega_shaft):
    """Defect-table row of an inner-race spall centred at angle ``centre`` [rad] at phi = 0
    (it turns with the shaft at ``omega_shaft`` [rad/s])."""
    rec = np.zeros((), dtype=core.DEFECT_DTYPE)
    ri = b.inner_race_diameter / 2
    span = width / ri
    rec["kind"] = core.DEFECT_INNER
    rec["ball"] = -1
    rec["profile"] = _profile(profile)
    rec["angle0"] = (centre - span / 2) % (2 * math.pi)
    rec["speed"] = omega_shaft
    rec["span"] = span
    rec["cd"] = inner_drop(b, width, depth)
    rec["width"] = width
    rec["depth"] = depth
    return rec


def ball_spin_speed(b: Bearing, omega_shaft, slip=0.0):
    """Ball spin speed relative to the cage omega_s = 2 pi BSF [rad/s]; with cage slip the ball is
    assumed to keep rolling on the (fixed) outer race, so omega_s scales with the cage: x (1 - slip)."""
    return omega_shaft * b.frequency_factors()["bsf"] * (1.0 - slip)


def ball_defect_record(b: Bearing, ball, phase, width, depth, profile, spin_speed, off_track=0.0, track_seed=0):
    """Defect-table row of a spot on ball ``ball`` spinning at ``spin_speed`` [rad/s] relative to
    the cage.  ``phase`` [rad]: angle of the spot's centre from the ball's outward radial direction
    at phi = 0, counted so that the centre reaches the outer-race contact at phi = phase / spin_speed
    (and the inner-race contact half a spin later).  The core's ``angle0`` is the angle of the
    outward direction past the spot's leading edge: span / 2 - phase.  ``off_track``: share of the
    spin revolutions in which the spot runs beside the rolling track (which ones: ``track_seed``,
    :func:`faultgen.core.unit_hash`)."""
    rec = np.zeros((), dtype=core.DEFECT_DTYPE)
    span = width / (b.ball_diameter / 2)
    rec["kind"] = core.DEFECT_BALL
    rec["ball"] = ball
    rec["profile"] = _profile(profile)
    rec["angle0"] = (span / 2 - phase) % (2 * math.pi)
    rec["speed"] = spin_speed
    rec["span"] = span
    rec["cd"], rec["cd_inner"] = ball_spot_drops(b, width, depth)
    rec["width"] = width
    rec["depth"] = depth
    rec["off_track"] = off_track
    rec["track_seed"] = track_seed
    return rec


def ball_track_seed(seed: int) -> int:
    """The ``track_seed`` of a recording's ball spot: its own stream of the recording seed (no draw
    from the other streams, so recordings without the spin-axis wander keep their bytes)."""
    return int(np.random.SeedSequence([seed, 0xB0FF]).generate_state(1, np.uint64)[0] >> np.uint64(1))


def pit_semi_axis(b: Bearing, race: str) -> float:
    """``pit_a1`` of a defect record: the transverse semi-axis [m/N^(1/3)] of the Hertz contact
    ellipse on ``race`` at 1 N (a = pit_a1 Q^(1/3), :meth:`Bearing.contact_ellipse`)."""
    return b.contact_ellipse(race, 1.0)[0]


def _with_race_constant(rec, b: Bearing, field: str, of_race):
    """``rec`` with ``field`` = ``of_race(b, race)`` of the race its defect meets (a ball spot meets
    the outer race in ``field`` and the inner race in ``field + '_inner'``)."""
    kind = int(rec["kind"])
    rec[field] = of_race(b, "inner" if kind == core.DEFECT_INNER else "outer")
    if kind == core.DEFECT_BALL:
        rec[field + "_inner"] = of_race(b, "inner")
    return rec


def with_pit(rec, b: Bearing):
    """``rec`` with the contact-ellipse constants of a circular pit (``defect_shape = 'pit'``)."""
    return _with_race_constant(rec, b, "pit_a1", pit_semi_axis)


#: A centred race pit's share of its ball's load on an elastic half-space (``pit_share = 'elastic'``,
#: decision 0307): f = k2 u^2 + k3 u^3 + k4 u^4, u = c / a (the pit's half-chord over the contact's
#: transverse semi-axis), per race (its contact's b / a: 6205 0.137 outer, 0.105 inner; the 6203
#: within 1 %). Least squares on the boundary-element solution of ``benchmarks/pit_contact_bem.py``
#: (6205, 24 x 96 cells, u = 0.1 ... 1.1, the ball's other contact intact, same total approach);
#: the solution is self-similar in the load (a, b ~ Q^(1/3)).
PIT_ELASTIC = {"outer": (0.5473, 0.9261, -0.6725), "inner": (0.8229, 0.5797, -0.5672)}


def pit_offset(b: Bearing, race: str, axial_preload: float) -> float:
    """``pit_offset`` e [m] of a race pit at the groove bottom (``pit_offset = 'contact'``): the arc
    e = f D alpha along the groove (radius f D) from its bottom to the contact centre at the loaded
    contact angle alpha of :meth:`Bearing.axial_preload` (Harris & Kotzalas, ch. 2 and 7); 0 without
    a preload (a radial load alone contacts the groove bottom)."""
    if axial_preload <= 0:
        return 0.0
    f = b.inner_groove_curvature if race == "inner" else b.outer_groove_curvature
    return f * b.ball_diameter * b.axial_preload(axial_preload)["contact_angle"]


def edge_half_length(b: Bearing, race: str) -> float:
    """``edge_b`` of a defect record: the Hertz half-length along the track [m^(1/2)] of a contact
    on ``race`` at unit deflection, b = edge_b d^(1/2) (b = b1 Q^(1/3), Q = k_b d^1.5)."""
    return b.contact_ellipse(race, 1.0)[1] * b.load_deflection_constant ** (1.0 / 3.0)


def with_edge(rec, b: Bearing):
    """``rec`` with the contact half-lengths of a progressive edge crossing (``defect_edge = 'hertz'``)."""
    return _with_race_constant(rec, b, "edge_b", edge_half_length)


def scenario_defects(sc: Scenario, b: Bearing, omega_shaft):
    """The defect-table rows of the test bearing for ``sc.fault`` (a '+'-joined set of kinds), in
    the registry's order (:data:`faultgen.physics.faults.REGISTRY`)."""
    kinds = sc.fault_kinds
    rows = [rec for name, kind in REGISTRY.items() if name in kinds for rec in kind.defect_records(sc, b, omega_shaft)]
    # a circular pit narrower than the contact ellipse (defect_shape, every spall of the recording)
    rows = [with_pit(rec, b) for rec in rows] if sc.defect_shape == "pit" else rows
    if sc.defect_shape == "pit" and sc.pit_offset == "contact":  # race pits at the groove bottom
        for rec in rows:
            if int(rec["kind"]) in (core.DEFECT_OUTER, core.DEFECT_INNER):
                race = "inner" if int(rec["kind"]) == core.DEFECT_INNER else "outer"
                rec["pit_offset"] = pit_offset(b, race, sc.axial_preload)
    if sc.defect_shape == "pit" and sc.pit_share == "elastic":  # the elastic half-space's share (0307)
        if sc.pit_offset != "centre":
            raise ParameterError("defect.pit_share", "elastic", "needs defect.pit_offset = centre (a pit "
                                 "centred on the contact)")
        for rec in rows:
            if int(rec["kind"]) in (core.DEFECT_OUTER, core.DEFECT_INNER):
                race = "inner" if int(rec["kind"]) == core.DEFECT_INNER else "outer"
                rec["pit_el2"], rec["pit_el3"], rec["pit_el4"] = PIT_ELASTIC[race]
    if sc.defect_shape == "pit" and sc.ball_spot_offset == "isotropic":  # the wandering spin axis (0303)
        for rec in rows:
            if int(rec["kind"]) == core.DEFECT_BALL:
                rec["spot_wander"] = b.ball_diameter / 2
                if sc.ball_raceway_control == "jones" and sc.axial_preload > 0:  # decision 0304
                    rec["spot_tilt"] = b.raceway_control(sc.axial_preload)["tilt"]
    return [with_edge(rec, b) for rec in rows] if sc.defect_edge == "hertz" else rows


def single_bearing_system(b: Bearing, theta0=0.0, defects=(), omega_shaft=0.0, lam=0.0):
    """A :class:`faultgen.core.System` of one bearing alone (inner ring = DOFs 0, 1; outer ring fixed),
    balls evenly spaced: for static contact checks with :func:`faultgen.core.bearing_force`."""
    z = b.n_balls
    br = bearing_record(b, omega_shaft, theta0, lam)[None]
    de = np.array(list(defects), dtype=core.DEFECT_DTYPE) if len(defects) else np.zeros(0, core.DEFECT_DTYPE)
    br["defect_stop"] = de.shape[0]
    boff = (2 * math.pi * np.arange(z) / z)[None, :]
    return core.make_system(np.zeros((4, 2)), np.eye(2), br, boff, omega=omega_shaft, defects=de)


def build_system(sc: Scenario) -> SystemArrays:
    """Assemble M, K, C, forcing and bearing arrays for ``sc`` (no integration)."""
    compile_beside()  # a cold cache: the second CPU compiles part of the core meanwhile
    rig = get_rig(sc.rig, disk_positions=sc.disk_positions, shaft_density=sc.shaft_density)
    red = rig.reduced()
    n = red.n
    S = red.n_stations
    omega = sc.rpm * 2 * math.pi / 60
    # optional housing of the test bearing: 2 DOFs (x_h, y_h) appended after the rotor's
    n_rot = n
    M = red.M
    K = red.K
    G_ = red.G
    grav = red.gravity_load
    if sc.inner_ring_mass > 0:  # each bearing's inner ring moves with its shaft station (0300)
        M, grav = M.copy(), grav.copy()
        for st in (0, S - 1):
            M[red.x(st), red.x(st)] += sc.inner_ring_mass
            M[red.y(st), red.y(st)] += sc.inner_ring_mass
            grav[red.y(st)] += sc.inner_ring_mass
    M_rot = M
    if sc.housing_mass > 0:
        n = n_rot + 2
        M = np.zeros((n, n))
        M[:n_rot, :n_rot] = M_rot
        K = np.zeros((n, n))
        K[:n_rot, :n_rot] = red.K
        G_ = np.zeros((n, n))
        G_[:n_rot, :n_rot] = red.G
        k_h = sc.housing_mass * (2 * math.pi * sc.housing_frequency) ** 2
        for d in (n_rot, n_rot + 1):
            M[d, d] = sc.housing_mass
            K[d, d] = k_h
        if sc.housing_coupling > 0:  # principal axes at 45 deg: k_h (1 +- coupling) (housing_coupling)
            K[n_rot, n_rot + 1] = K[n_rot + 1, n_rot] = sc.housing_coupling * k_h
        grav = np.concatenate([grav, [0.0, sc.housing_mass]])
    Minv = np.linalg.inv(M)
    test_b = sc.test_bearing()
    support_b = test_b  # the left bearing is the same type, always healthy
    # bearings: left support (station 0) healthy, test bearing at the right (station S-1)
    bearings = [(support_b, 0, None)]
    bearings.append((test_b, S - 1, scenario_defects(sc, test_b, omega)))
    zmax = max(b.n_balls for b, _, _ in bearings)
    brec = np.zeros(len(bearings), dtype=core.BEARING_DTYPE)
    boff = np.zeros((len(bearings), zmax))
    defects = []
    rng = np.random.default_rng(np.random.SeedSequence([sc.seed, 0xBA11]))
    for i, (b, st, de) in enumerate(bearings):
        brec[i] = bearing_record(b, omega, sc.cage_angle0, sc.contact_damping, sc.axial_preload)
        brec[i]["chi"] = sc.contact_damping_time  # Kramer's stiffness-proportional contact damping
        brec[i]["omega_c"] *= 1.0 - sc.slip  # cage slip: the balls lag the rolling kinematics
        if i == 1 and "cage" in sc.fault_kinds:  # cage fault of the test bearing
            brec[i]["cage_mod"] = sc.cage_irregularity
            brec[i]["cage_mod_phase"] = sc.cage_irregularity_phase
        brec[i]["ix"], brec[i]["iy"] = red.x(st), red.y(st)
        brec[i]["defect_start"] = len(defects)
        if de:
            defects.extend(de)
        brec[i]["defect_stop"] = len(defects)
        spacing = 2 * math.pi / b.n_balls
        boff[i, : b.n_balls] = spacing * np.arange(b.n_balls)
        if sc.ball_jitter > 0:
            boff[i, : b.n_balls] += sc.ball_jitter * spacing * rng.standard_normal(b.n_balls)
    defects = np.array(defects, dtype=core.DEFECT_DTYPE)
    out = [red.x(S - 1), red.y(S - 1)]
    names = ("x", "y")
    if sc.housing_mass > 0:
        brec[1]["hx"], brec[1]["hy"] = n_rot, n_rot + 1
        out.append(n_rot + 1)
        names = ("x", "y", "yh")
    f_static = -G * grav
    f_static[red.y(S - 1)] -= sc.radial_load
    # imbalance, both disks in phase: F = m e Omega^2 (cos, sin)(Omega t)
    fc = np.zeros(n)
    fs_ = np.zeros(n)
    for d_i, disk in enumerate(sorted(rig.disks, key=lambda d: d.position)):
        st = 1 + d_i
        f0 = disk.mass * sc.disk_eccentricity * omega ** 2
        fc[red.x(st)] += f0
        fs_[red.y(st)] += f0
    # a load rotating with the shaft at the test bearing's station, in phase with the imbalance:
    # amplitude = ratio x the bearing's static load, taken as radial_load + half the rotor weight
    # (the paper rig's supports carry its symmetric weight equally; an assumption stated once here)
    if sc.rotating_load_ratio > 0:
        f_rot = sc.rotating_load_ratio * (sc.radial_load + 0.5 * G * float(grav[:n_rot].sum()))
        fc[red.x(S - 1)] += f_rot
        fs_[red.y(S - 1)] += f_rot
    sysa = SystemArrays(
        n=n, A=-Minv @ K, B=np.zeros((n, n)), Minv=Minv, a_static=Minv @ f_static,
        a_cos=Minv @ fc, a_sin=Minv @ fs_, omega=omega, bearings=brec, boff=boff, defects=defects,
        out_dofs=np.array(out, dtype=np.int64), out_names=names, y_offset=red.n_plane, n_stations=S,
        fm=np.array([sc.speed_fluctuation, 2 * math.pi * sc.speed_fluctuation_hz,
                     float(rng.uniform(0, 2 * math.pi)) if sc.speed_fluctuation > 0 else 0.0]),
        M=M, K=K)
    table = profiles.profile_table(sc)
    omega_gyro = omega
    if table is not None:  # a speed table (ramp, steps, file): the kernels' separate phi(t) branch
        sysa.fm = profiles.table_fm(table[0], table[1] / sc.rpm)
        # gyroscopic coupling at the recording's mean speed (B is a constant matrix of the core)
        omega_gyro = omega * profiles.speed_factor_mean(sysa.fm, sc.settle_time, sc.settle_time + sc.duration)
    # damping: modal damping ratio on the rotor linearized about its static equilibrium
    u0 = static_equilibrium(sysa)
    K_lin = K + bearing_stiffness_matrix(sysa, u0)
    C = modal_damping(M, K_lin, sc.damping_ratio)
    sysa.C = C
    sysa.B = -Minv @ (C + omega_gyro * G_)
    sysa.u0 = u0
    # quasi-static response to the rotating forces (imbalance + rotating load) at shaft angle 0 and
    # 90 deg, linearized about u0: u(phi) = u0 + cos(phi) u_cos + sin(phi) u_sin (static_visibility)
    if fc.any() or fs_.any():
        sysa.u_rot = np.linalg.lstsq(K_lin, np.column_stack([fc, fs_]), rcond=None)[0].T
        # steady harmonic response of the same linearized system, damping and gyroscopics included:
        # (K_lin - Omega^2 M + i Omega (C + Omega G)) U = fc - i fs, u(t) = u0 + Re(U exp(i Omega t))
        dyn = K_lin - omega ** 2 * M + 1j * omega * (C + omega * G_)
        sysa.u_harm = np.linalg.solve(dyn, fc - 1j * fs_)
    return sysa


def start_state(sysa: SystemArrays) -> np.ndarray:
    """Initial state ``[u, du/dt]`` of a recording: the static equilibrium plus the steady harmonic
    response to the rotating forces at t = 0 (``u0 + Re U``, ``-Omega Im U``; :attr:`SystemArrays.u_harm`),
    so that the imbalance and a rotating load start on their orbit instead of as a force step at t = 0
    (a load as large as the static one, stepped onto a light station, is a violent transient)."""
    if sysa.u_harm is None:
        return np.concatenate([sysa.u0, np.zeros(sysa.n)])
    return np.concatenate([sysa.u0 + sysa.u_harm.real, -sysa.omega * sysa.u_harm.imag])


def _accel(sysa: SystemArrays, u, t=0.0, with_imbalance=False, system=None):
    """Accelerations dv/dt at displacement u, velocity 0 (contact forces included)."""
    y = np.concatenate([u, np.zeros(sysa.n)])
    dy = np.empty(2 * sysa.n)
    core.rhs(t, t, y, dy, system if system is not None else sysa.system(imbalance=with_imbalance))
    return dy[sysa.n:]


def static_equilibrium(sysa: SystemArrays) -> np.ndarray:
    """Displacements u with M^-1 (f_static - K u + f_contact(u)) = 0, imbalance off (Newton/hybrid)."""
    n = sysa.n
    # guess: bearings as linear springs of the Hertz stiffness at half the static load, then the
    # whole shaft shifted down by the clearance (a rigid shift leaves K u unchanged)
    f = sysa.M @ sysa.a_static
    w = max(abs(f[sysa.y_offset: 2 * sysa.y_offset].sum()) / 2, 1.0)
    kb = sysa.bearings["kb"].min()
    delta = (w / kb) ** (2 / 3)
    kg = np.zeros((n, n))
    for br in sysa.bearings:
        for d in (br["ix"], br["iy"]):
            kg[d, d] = 1.5 * w / delta
    u_guess = np.linalg.solve(sysa.K + kg, f)
    cr = max(float(sysa.bearings["cr"].max()), 0.0)  # a preloaded bearing (C_r < 0) has no play to take up
    trans_y = np.zeros(n, dtype=bool)
    trans_y[sysa.y_offset: sysa.y_offset + sysa.n_stations] = True
    u_guess[trans_y] -= cr
    system = sysa.system(imbalance=False)
    M = np.ascontiguousarray(sysa.M)

    def fun(u):  # residual and its forward-difference Jacobian each in one compiled call
        return core.static_residual(u, M, system)

    def jac(u):
        return core.static_jacobian(u, M, system)

    try:  # Newton only: where it fails from the guess, the relaxation below is about as cheap as a trust region
        return newton(fun, u_guess, scale=1e-6, jac=jac, fallback=False)
    except SimulationError:
        pass
    # Dynamic relaxation: the non-rotating rotor with heavy damping settles onto its static
    # equilibrium from the guess; then polish.  Needed where the contact set is ambiguous
    # (clearance: the Jacobian is singular sideways until the shaft rolls onto a second ball).
    u_relaxed = relax(sysa, u_guess, kg)
    total_load = max(1.0, float(np.sum(np.abs(fun(np.zeros(n))))))  # [N]
    # a start state for the dynamics, not a result: 0.1 % of the load is close enough
    return newton(fun, u_relaxed, scale=1e-6, accept=1e-3 * total_load, jac=jac)


def relax(sysa: SystemArrays, u_guess, k_guess, t_relax=0.3, zeta=0.7):
    """Integrate the non-rotating, heavily damped system from u_guess; returns the final displacements."""
    n = sysa.n
    C = modal_damping(sysa.M, sysa.K + k_guess, zeta)
    br = sysa.bearings.copy()
    # freeze the cage where it is at t = 0 (rotation time phi(0) differs from 0 with speed fluctuation)
    p0 = rotation_time(0.0, sysa.fm)
    br["theta0"] += br["omega_c"] * p0
    cage = br["cage_mod"] != 0
    br["theta0"][cage] += br["cage_mod"][cage] * np.sin(br["omega_c"][cage] * p0 + br["cage_mod_phase"][cage])
    br["cage_mod"] = 0.0
    br["omega_c"] = 0.0
    br["lam"] = 0.0
    br["chi"] = 0.0
    de = sysa.defects.copy()  # spalls on the shaft and on a ball: frozen where they are at t = 0
    de["angle0"] += de["speed"] * rotation_time(0.0, sysa.fm)
    de["speed"] = 0.0
    abt = np.hstack([sysa.A, -sysa.Minv @ C]).T
    system = core.make_system(abt, sysa.Minv.T, br, sysa.boff, a_static=sysa.a_static, defects=de)
    y0 = np.concatenate([u_guess, np.zeros(n)])
    tol = core.make_tolerances(1e-8, np.concatenate([np.full(n, 1e-12), np.full(n, 1e-9)]), h_init=1e-6, h_max=1e-4,
                               h_min=1e-14, max_steps=10_000_000, div_limit=DIVERGENCE_LIMIT)
    grid = core.make_output_grid(t_relax, 1.0, 1, np.arange(n))  # the state at t_relax
    wait_beside()
    disp, _, status, _, _ = core.integrate_dopri(y0, 0.0, t_relax, grid, tol, system)
    if status != 0:
        raise SimulationError(f"static equilibrium not found: relaxation failed ({core.STATUS_MESSAGES[status]})")
    return disp[:, 0].copy()


def newton(fun, x0, scale, tol=1e-14, accept=None, jac="2-point", fallback=True):
    """Solve fun(x) = 0, x of typical size ``scale``: Newton's method (:func:`_newton_steps`) when
    ``jac`` is a callable; else, or where Newton does not converge, a trust-region least-squares
    solve (scipy ``least_squares``, trf; ``scipy.optimize`` is imported only then), unless
    ``fallback`` is False.

    The trust region is the fallback for the hard cases: with clearance, the first contact often
    loads a single ball and leaves the Jacobian singular sideways until the shaft rolls onto a
    second ball.  SimulationError when the residual stays above ``accept`` [N] (default 1e-6 of the
    largest residual at x = 0, at least 1e-6 N).
    """
    if accept is None:
        accept = 1e-6 * max(1.0, float(np.max(np.abs(fun(np.zeros_like(x0))))))
    x = _newton_steps(fun, jac, x0, scale, tol) if callable(jac) else None
    if x is not None:
        r = fun(x)
        if not (np.all(np.isfinite(x)) and np.max(np.abs(r)) <= accept):
            x = None
    if x is None and not fallback:
        raise SimulationError("static equilibrium not found (Newton's method did not converge)")
    if x is None:
        import scipy.optimize as sopt

        x = sopt.least_squares(fun, x0, jac=jac, x_scale=scale, method="trf", xtol=tol, ftol=1e-15, gtol=1e-15,
                               max_nfev=20000).x
        r = fun(x)
        if not np.all(np.isfinite(x)) or np.max(np.abs(r)) > accept:
            raise SimulationError(f"static equilibrium not found (residual {np.max(np.abs(r)):.3g} N)")
    return x


def _newton_steps(fun, jac, x0, scale, tol, max_iter=50):
    """Newton iterates x <- x - lam J(x)^-1 fun(x), the step capped at max(|x|, scale) and lam halved
    (down to 2^-10) until |fun| decreases.  Returns the root once a step is below tol (tol scale +
    |x|), or where |fun| stops decreasing at a step below 1e-9 (scale + |x|) (the rounding floor);
    None where it does not converge (no decrease at a larger step, a singular Jacobian, non-finite
    values, ``max_iter`` steps)."""
    x = np.array(x0, dtype=np.float64)
    r = fun(x)
    nr = float(np.linalg.norm(r))
    for _ in range(max_iter):
        if not math.isfinite(nr):
            return None
        try:
            dx = np.linalg.solve(jac(x), -r)
        except np.linalg.LinAlgError:
            return None
        ndx = float(np.linalg.norm(dx))
        if not math.isfinite(ndx):
            return None
        nx = float(np.linalg.norm(x))
        cap = max(nx, scale)
        if ndx > cap:  # a near-singular Jacobian (a shaft held by one ball): no step beyond |x|
            dx *= cap / ndx
            ndx = cap
        lam = 1.0
        while True:
            xn = x + lam * dx
            rn = fun(xn)
            nn = float(np.linalg.norm(rn))
            if nn < nr or lam <= 2.0 ** -10:
                break
            lam *= 0.5
        if not nn < nr:
            return x if ndx <= 1e-9 * (scale + nx) else None
        x, r, nr = xn, rn, nn
        if lam * ndx <= tol * (tol * scale + nx):
            return x
    return None


def bearing_stiffness_matrix(sysa: SystemArrays, u0, rel=1e-3) -> np.ndarray:
    """Linearized contact stiffness about u0 (central differences of the contact force), symmetrized."""
    n = sysa.n
    Kb = np.zeros((n, n))
    base = sysa.M @ sysa.a_static - sysa.K @ u0
    dofs = sorted({int(br[f]) for br in sysa.bearings for f in ("ix", "iy", "hx", "hy") if br[f] >= 0})
    h = max(1e-9, rel * sysa.bearings["cr"].max())
    system = sysa.system(imbalance=False)  # packed once for all the evaluations
    for d in dofs:
        up, um = u0.copy(), u0.copy()
        up[d] += h
        um[d] -= h
        fp = sysa.M @ _accel(sysa, up, system=system) - (base - sysa.K @ (up - u0))
        fm = sysa.M @ _accel(sysa, um, system=system) - (base - sysa.K @ (um - u0))
        # fp - fm: change of contact force only (linear parts cancelled above)
        Kb[:, d] = -(fp - fm) / (2 * h)
    mask = np.zeros(n, dtype=bool)
    mask[dofs] = True
    Kb[~mask, :] = 0.0
    return 0.5 * (Kb + Kb.T)


def modal_damping(M, K, zeta):
    """C = M Phi diag(2 zeta omega_i) Phi^T M with mass-normalized modes of (K, M)."""
    import scipy.linalg as sla

    w2, phi = sla.eigh(K, M)
    w = np.sqrt(np.clip(w2, 0.0, None))
    return M @ phi @ np.diag(2 * zeta * w) @ phi.T @ M


def _crossings(base, rate, edge, p0, p1, eps=0.0, wc=0.0, psi=0.0):
    """Rotation times phi in [p0, p1] at which base + rate phi + eps sin(wc phi + psi) = edge
    (mod 2 pi); rate != 0 and |eps wc| < |rate| (monotonic).  eps = 0: closed form; else Newton
    from the unmodulated solution (Kepler's equation; converges for |eps wc / rate| < 1)."""
    def ang(p):
        return base + rate * p + eps * math.sin(wc * p + psi) - edge

    v0, v1 = ang(p0), ang(p1)
    lo, hi = min(v0, v1), max(v0, v1)
    ks = np.arange(math.ceil(lo / (2 * math.pi)), math.floor(hi / (2 * math.pi)) + 1)
    target = edge + 2 * math.pi * ks - base
    p = target / rate
    if eps != 0.0:
        for _ in range(50):
            step = (rate * p + eps * np.sin(wc * p + psi) - target) / (rate + eps * wc * np.cos(wc * p + psi))
            p = p - step
            if np.all(np.abs(step) < 1e-15 * (1.0 + np.abs(p))):
                break
    return p


def defect_events(sysa: SystemArrays, t0, t1) -> np.ndarray:
    """Sorted times in (t0, t1) at which a ball enters or leaves a spall (RHS discontinuities).

    Found in rotation time phi (where cage, shaft and ball spin turn uniformly) and mapped back
    to t.  Per kind (:meth:`faultgen.physics.faults.FaultKind.event_times`):
    outer: theta_j - angle0 = edge; inner: theta_j - angle0 - Omega phi = edge (relative rate
    omega_c - Omega); ball: angle0 + omega_s phi = edge or pi + edge (the spot meets the outer,
    then the inner race), edges 0 and span.  With a cage fault theta_j carries
    eps sin(omega_c phi + psi_c) and the roots are polished by Newton.
    """
    p0, p1 = rotation_time(t0, sysa.fm), rotation_time(t1, sysa.fm)
    evs = []
    for b, br in enumerate(sysa.bearings):
        for de in sysa.defects[br["defect_start"]:br["defect_stop"]]:
            if de["kind"] != core.DEFECT_NONE:
                evs += kind_of_code(de["kind"]).event_times(br, sysa.boff[b], de, p0, p1)
    if not evs:
        return np.zeros(0)
    e = np.sort(np.concatenate(evs))
    e = inverse_rotation_time(e, sysa.fm)
    return e[(e > t0) & (e < t1)]


def rotation_time(t, fm):
    """phi(t) of :func:`faultgen.core.rotation_time`, vectorized."""
    if profiles.is_table(fm):
        return profiles.table_phase(t, fm)[0]
    a, w, psi = fm
    return t if a == 0 else t + a / w * np.sin(w * np.asarray(t) + psi)


def speed_factor(t, fm):
    """phi'(t) (the shaft speed over the nominal one), vectorized."""
    if profiles.is_table(fm):
        return profiles.table_phase(t, fm)[1]
    a, w, psi = fm
    return np.ones_like(np.asarray(t, dtype=float)) if a == 0 else 1.0 + a * np.cos(w * np.asarray(t) + psi)


def inverse_rotation_time(ph, fm, iters=8):
    """t with phi(t) = ph (Newton; phi is monotonic for a < 1; a speed table: exact per segment)."""
    if profiles.is_table(fm):
        return profiles.inverse_table_phase(ph, fm)
    a, w, psi = fm
    if a == 0:
        return ph
    t = np.array(ph, dtype=float)
    for _ in range(iters):
        t -= (t + a / w * np.sin(w * t + psi) - ph) / (1 + a * np.cos(w * t + psi))
    return t


@dataclass
class RawResponse:
    """Output of one integration at the internal rate: per channel disp [m] and acc [m/s^2]."""

    t0: float
    fs: float
    disp: np.ndarray
    acc: np.ndarray
    names: tuple
    steps: int
    rejected: int


def integrate(sysa: SystemArrays, sc: Scenario, t_start=None, t_stop=None, fs_int=None,
              y0=None, emit_mode=core.EMIT_DENSE, outputs=None) -> RawResponse:
    """Integrate from the static equilibrium (or ``y0``) and sample on a uniform grid.

    Samples are taken from ``t_start`` (default: settle time) to ``t_stop`` at ``fs_int``
    (default OVERSAMPLE x fs); ``emit_mode``: how the adaptive integrator samples
    (:data:`faultgen.core.EMIT_DENSE` and the others of :mod:`faultgen.core.dynamics`);
    ``outputs``: the names of ``sysa.out_names`` to sample (default all; fewer are cheaper).
    """
    names = tuple(sysa.out_names) if outputs is None else tuple(nm for nm in sysa.out_names if nm in outputs)
    out_dofs = np.array([sysa.out_dofs[sysa.out_names.index(nm)] for nm in names], dtype=np.int64)
    n = sysa.n
    t_start = sc.settle_time if t_start is None else t_start
    t_stop = sc.settle_time + sc.duration if t_stop is None else t_stop
    fs_int = sc.fs * OVERSAMPLE if fs_int is None else fs_int
    n_out = int(round((t_stop - t_start) * fs_int))
    dt_out = 1.0 / fs_int
    t_end = t_start + (n_out - 1) * dt_out + 1e-12
    if y0 is None:
        y0 = np.concatenate([sysa.u0, np.zeros(n)])
    grid = core.make_output_grid(t_start, dt_out, n_out, out_dofs)
    wait_beside()  # a cold cache: the step loop may be compiling in the second process
    if sc.integrator == "rk4":
        n_steps = int(math.ceil(t_end / sc.dt))
        disp, acc, status, steps = core.integrate_rk4(y0, 0.0, sc.dt, n_steps, grid, sysa.system(),
                                                      div_limit=DIVERGENCE_LIMIT)
        rejected = 0
    else:
        atol = np.concatenate([np.full(n, sc.rtol * DISP_SCALE), np.full(n, sc.rtol * VEL_SCALE)])
        tol = core.make_tolerances(sc.rtol, atol, h_init=1e-6, h_max=1e-4, h_min=1e-13, max_steps=50_000_000,
                                   div_limit=DIVERGENCE_LIMIT)
        disp, acc, status, steps, rejected = core.integrate_dopri(
            y0, 0.0, t_end, grid, tol, sysa.system(), events=defect_events(sysa, 0.0, t_end), emit_mode=emit_mode)
    if status != 0:
        raise SimulationError(f"integration failed ({sc.integrator}, rpm={sc.rpm}): {core.STATUS_MESSAGES[status]}")
    return RawResponse(t_start, fs_int, disp, acc, names, steps, rejected)


def decimate(x: np.ndarray, q: int) -> np.ndarray:
    """Anti-aliased decimation by integer q (Kaiser FIR, zero phase, linear end padding)."""
    if q == 1:
        return x
    return resample_poly(x, 1, q, pad="line")


def add_noise(x: np.ndarray, snr_db, rng: np.random.Generator) -> np.ndarray:
    """White Gaussian noise at ``snr_db`` relative to the RMS of the de-meaned signal."""
    if snr_db is None:
        return x
    ac = x - x.mean()
    p = float(np.mean(ac * ac))
    sigma = math.sqrt(p / 10 ** (snr_db / 10)) if p > 0 else 0.0
    return x + sigma * rng.standard_normal(x.shape)


#: Shaft angles at which :func:`static_visibility` evaluates the quasi-static load of the rotating
#: forces (every 10 degrees).
VISIBILITY_ANGLES = 36


def static_visibility(sysa: SystemArrays, bearing: int = 1) -> float:
    """Static visibility of the test bearing's spalls (:func:`faultgen.analysis.visibility.load_drop_fraction`):
    the share of the most loaded ball's Hertz load that a ball loses in a spall, from the static
    equilibrium ``sysa.u0``; the largest over the bearing's spalls, NaN without a spall.  With
    rotating forces (imbalance, ``rotating_load_ratio``) the equilibrium is swept round one shaft
    turn quasi-statically (``sysa.u_rot``, linearized, :data:`VISIBILITY_ANGLES` angles): a spall
    outside the static load zone that the rotating load reaches once per turn is visible; the most
    loaded ball is the most loaded of the whole turn.

    Outer race: the ball at the spall's centre angle.  Inner race and ball spot: the most loaded
    ball, since the spall turns through the load zone (inner: once per shaft turn; ball: the spot
    meets a race once per spin while the ball crosses the zone) -- the drop against either race
    for a ball spot.  A cage irregularity has no drop: it does not count here."""
    from faultgen.analysis.visibility import load_drop_fraction

    br = sysa.bearings[bearing]
    us = [sysa.u0]
    if sysa.u_rot is not None:
        phi = 2 * math.pi * np.arange(VISIBILITY_ANGLES) / VISIBILITY_ANGLES
        us = [sysa.u0 + math.cos(p) * sysa.u_rot[0] + math.sin(p) * sysa.u_rot[1] for p in phi]
    rel = [(u[br["ix"]] - (u[br["hx"]] if br["hx"] >= 0 else 0.0),
            u[br["iy"]] - (u[br["hy"]] if br["hy"] >= 0 else 0.0)) for u in us]
    d_max = max(math.hypot(rx, ry) for rx, ry in rel) - br["cr"]
    best = float("nan")
    for de in sysa.defects[br["defect_start"]:br["defect_stop"]]:
        if de["kind"] == core.DEFECT_OUTER:
            centre = de["angle0"] + 0.5 * de["span"]
            c, s_ = math.cos(centre), math.sin(centre)
            v = max(load_drop_fraction(rx * c + ry * s_ - br["cr"], d_max, de["cd"]) for rx, ry in rel)
        elif de["kind"] in (core.DEFECT_INNER, core.DEFECT_BALL):
            drop = max(de["cd"], de["cd_inner"]) if de["kind"] == core.DEFECT_BALL else de["cd"]
            v = load_drop_fraction(d_max, d_max, drop)
        else:
            continue
        best = v if not best == best else max(best, v)
    return best


def simulate(sc: Scenario, recording_id: str | None = None, channels=None, background=None):
    """Simulate one Scenario -> :class:`faultgen.physics.recording.Recording`.

    Channels x, y [m], ax, ay [m/s^2] of the test bearing's shaft station, and with a housing
    (``housing_mass > 0``) the accelerometer ``accel`` [m/s^2] through :mod:`faultgen.physics.sensors`.
    ``channels`` (default: all) names the channels to compute; the others are left out without
    changing the kept ones (the noise stream of a left-out shaft channel is drawn and dropped).
    ``background``: ``(values [m/s^2], fs [Hz])`` of a recorded healthy signal of the target machine,
    needed when ``sc.recorded_background_gain > 0``: a segment of it
    (:func:`~faultgen.physics.sensors.recorded_segment` at ``sc.recorded_background_offset``) times
    the gain is added to the decimated bearing vibration in place of the synthetic rig background
    and sensor noise, which the recording already holds (and already passed its own sensor chain).
    """
    from faultgen.physics.recording import Recording, scenario_metadata

    from faultgen.physics import sensors

    sysa = build_system(sc)
    # the internal grid must resolve the sensor resonance and the path modes: at least 3 samples per period
    modes = sensors.path_modes(sc)
    f_top = max([sc.sensor_frequency] + [m[0] for m in modes])
    q = max(OVERSAMPLE, math.ceil(3.0 * f_top / sc.fs)) if f_top > 0 else OVERSAMPLE
    fs_int = q * sc.fs
    outputs = None
    if channels is not None:  # sample only the DOFs a kept channel needs
        outputs = [nm for nm in sysa.out_names
                   if (nm == "yh" and "accel" in channels) or (nm != "yh" and {nm, "a" + nm} & set(channels))]
    raw = integrate(sysa, sc, fs_int=fs_int, outputs=outputs, y0=start_state(sysa))
    chans = {}
    rng = np.random.default_rng(np.random.SeedSequence([sc.seed, 0x5EED]))
    n_dec = -(-raw.disp.shape[1] // q)  # samples after decimation (resample_poly: ceil(n / q))
    for name in ("x", "y", "ax", "ay"):
        dof = name[-1]
        if (channels is None or name in channels) and dof in raw.names:
            src = raw.disp if len(name) == 1 else raw.acc
            chans[name] = add_noise(decimate(src[raw.names.index(dof)], q), sc.snr_db, rng)
        elif sc.snr_db is not None:
            rng.standard_normal(n_dec)  # keep the noise of the following channels
    if "yh" in raw.names and (channels is None or "accel" in channels):
        a = raw.acc[raw.names.index("yh")]
        a = sensors.transfer_path(sc.accel_gain * (a - a.mean()), fs_int, modes)
        recorded = sc.recorded_background_gain > 0
        rng_m = np.random.default_rng(np.random.SeedSequence([sc.seed, 0xACC]))
        if not recorded:
            # the other rig components shake the same structure: they pass the mounting resonance too
            ff = sc.test_bearing().frequency_factors()  # the monitored bearing's lines: a fault elsewhere avoids them
            avoid = (1.0, ff["ftf"], ff["bsf"], 2 * ff["bsf"], ff["bpfo"], ff["bpfi"])
            a = a + sensors.rig_background(a.size, fs_int, sc.rpm, sc.background_rms, rng_m, avoid_orders=avoid,
                                           **sensors.background_options(sc))
        if sc.sensor_frequency > 0:
            a = sensors.sensor_resonance(a, fs_int, sc.sensor_frequency, sc.sensor_damping)
        if sc.accel_noise_rms > 0 and not recorded:
            a = a + sc.accel_noise_rms * rng_m.standard_normal(a.size)
        a = decimate(a, q)
        if recorded:
            a = a + sc.recorded_background_gain * _recorded_background(background, a.size, sc)
        chans["accel"] = sensors.quantize(a, sc.adc_bits)
    n_out = len(next(iter(chans.values()))) if chans else n_dec
    chans.update(speed_channels(sysa, sc, n_out, channels))
    meta = scenario_metadata(sc, recording_id)
    meta["fault_visibility"] = static_visibility(sysa)
    meta["integrator_steps"] = int(raw.steps)
    meta["integrator_rejected"] = int(raw.rejected)
    return Recording(chans, sc.fs, meta)


#: Channels of the shaft speed (:func:`speed_channels`).
SPEED_CHANNELS = ("speed", "tach")


def speed_channels(sysa: SystemArrays, sc: Scenario, n: int, channels=None) -> dict:
    """The instantaneous shaft speed ``speed`` [rev/min] and the tachometer ``tach`` (0/1,
    ``tach_pulses_per_rev`` pulses per revolution rising at shaft angle 2 pi k / pulses,
    :func:`faultgen.physics.profiles.tachometer`) at the ``n`` output samples t = settle_time + k / fs,
    from the same phi(t) as the kernels (shaft angle Omega phi(t)).  ``channels`` None: both for a
    speed profile other than 'constant', none otherwise; else those of them it names.  No noise."""
    want = [c for c in SPEED_CHANNELS if (c in channels if channels is not None else sc.speed_profile != "constant")]
    if not want:
        return {}
    t = sc.settle_time + np.arange(n) / sc.fs
    out = {}
    if "speed" in want:
        out["speed"] = sc.rpm * speed_factor(t, sysa.fm)
    if "tach" in want:
        out["tach"] = profiles.tachometer(sysa.omega * rotation_time(t, sysa.fm), sc.tach_pulses_per_rev)
    return out


def _recorded_background(background, n: int, sc: Scenario) -> np.ndarray:
    """The recorded healthy segment of :func:`simulate` (one line naming the field when it is missing
    or too short)."""
    from faultgen.errors import ParameterError
    from faultgen.physics import sensors

    if background is None:
        raise ParameterError("recorded_background_gain", sc.recorded_background_gain,
                             "needs a recorded healthy signal (a recipe's [dataset] background_recording)")
    values, fs_recorded = background
    try:
        return sensors.recorded_segment(values, float(fs_recorded), n, sc.fs, sc.recorded_background_offset)
    except ValueError as e:
        raise ParameterError("duration", sc.duration, f"must fit in the recorded background: {e}") from None


def bearing_static_deflection(bearing: Bearing, load: float, load_angle: float = -0.5 * math.pi,
                              cage_angle0: float | None = None):
    """Inner-ring displacement (x, y) [m] of one bearing under a static radial ``load`` [N]
    pointing along ``load_angle`` (default: down), outer ring fixed (eqs. 4–8, no damping).

    ``cage_angle0`` default puts a ball in line with the load (the symmetric position).
    """
    from faultgen.errors import check_range

    check_range("load", load, 0.0, 1e7, lo_open=True)
    th0 = load_angle if cage_angle0 is None else cage_angle0
    system = single_bearing_system(bearing, th0)
    fext = load * np.array([math.cos(load_angle), math.sin(load_angle)])

    def residual(u):
        y = np.array([u[0], u[1], 0.0, 0.0])
        fx, fy = core.bearing_force(0, 0.0, 0.0, 1.0, y, system)
        return np.array([fx, fy]) + fext

    scale = bearing.clearance + (load / bearing.load_deflection_constant) ** (2 / 3)
    u0 = 1.01 * scale * np.array([math.cos(load_angle), math.sin(load_angle)])
    return newton(residual, u0, scale=scale)



#: About how long the numba core takes to compile on first use (2-core machine; benchmarks/bench_compile.py).
COMPILE_ESTIMATE_S = 20


#: In the environment of the process :func:`compile_beside` starts: the file it creates when it
#: begins the step loop (and a sign that it must not start another).
BESIDE_ENV = "FAULTGEN_COMPILE_BESIDE"
_beside_checked = False
_beside = None  # (process, marker file) that compile_beside started
_beside_waited = False


def compile_beside() -> bool:
    """Once per process, where numba's cache does not hold the core and at least two CPUs are free to
    this process: start a second process (:func:`_compile_side`) that compiles the output rows'
    accelerations, the measurement chain's kernels and then, once this process has cached the
    right-hand side, the step loop, while this one compiles the right-hand side and the static
    equilibrium.  :func:`integrate` waits for the step loop where the second process has begun it,
    and compiles it itself where not.  Each kernel the other process has cached by the time this one
    needs it is loaded, not compiled (numba's cache is keyed by source and signature, and written
    atomically); the compiled code, and so the output, is the same either way.  At exit this process
    stops the other if it still runs.  Returns whether it started one."""
    global _beside_checked, _beside
    import os

    if _beside_checked or os.environ.get(BESIDE_ENV) or os.environ.get("NUMBA_DISABLE_JIT", "0") != "0":
        return False
    _beside_checked = True
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cpus = os.cpu_count() or 1
    from faultgen.core import signals
    from faultgen.core.dynamics import cache_ready

    if cpus < 2 or cache_ready(also=signals.KERNELS):
        return False
    import atexit
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    import faultgen

    marker = Path(tempfile.mkdtemp(prefix="faultgen-compile-")) / "step-loop"
    env = dict(os.environ, **{BESIDE_ENV: str(marker)})
    root = str(Path(faultgen.__file__).resolve().parents[1])  # this process's faultgen, whatever sys.path says
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    code = "from faultgen.physics.simulate import _compile_side; _compile_side()"
    try:
        proc = subprocess.Popen([sys.executable, "-c", code], env=env, stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except OSError:  # no process to spare: this one compiles everything, as without it
        marker.parent.rmdir()
        return False
    _beside = (proc, marker)
    atexit.register(_end_beside)
    return True


def wait_beside(timeout_s=120.0):
    """Where the process :func:`compile_beside` started has begun the step loop, wait for it (at most
    ``timeout_s``: a stuck compile must not hold this process, which then compiles what it lacks);
    else return at once (this process compiles the step loop, the other finds it cached)."""
    global _beside_waited
    import subprocess

    if _beside is None or _beside_waited or not _beside[1].exists():
        return
    _beside_waited = True  # once: after a timeout the next integration does not wait again
    try:
        _beside[0].wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        pass


def _end_beside():
    """At exit: stop the second process if it still runs (every kernel it compiles, this process has
    compiled or loaded by now, and numba writes a cache entry whole or not at all), remove its
    marker's folder."""
    import shutil
    import subprocess

    proc, marker = _beside
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            proc.kill()
    shutil.rmtree(marker.parent, ignore_errors=True)


def _compile_side(wait_s=60.0):
    """The second process of :func:`compile_beside`: the defect helpers, ``_acc_rows`` and the chain's
    kernels, then -- once the first process has cached ``_rhs``, which the step loop calls,
    and unless the step loop is cached already -- the step loop of the default output mode."""
    import os
    import time
    from pathlib import Path

    from faultgen.core import dynamics, signals

    dynamics.compile_defect_helpers()  # first: the first process's right-hand side calls them too
    dynamics.compile_output_rows()
    signals.compile_kernels()
    steps = dynamics._DOPRI_STEPS[dynamics.EMIT_DENSE]
    deadline = time.monotonic() + wait_s
    while not dynamics.on_disk((dynamics._rhs,)) and time.monotonic() < deadline:
        if dynamics.on_disk((steps,)):
            return
        time.sleep(0.05)
    if dynamics.on_disk((steps,)):  # the first process compiled it meanwhile
        return
    Path(os.environ[BESIDE_ENV]).touch()
    dynamics.compile_step_loop()


def warm_up(sc: Scenario | None = None, log=None) -> bool:
    """Compile the numba core in this process when numba's cache does not hold it (else do nothing),
    so that processes started afterwards load it instead of each compiling: :func:`build_system` of
    ``sc`` (default: an outer-race Scenario) and 2 ms of :func:`integrate` with its integrator, and
    the measurement chain's kernels (:data:`faultgen.core.signals.KERNELS`).  Says so first, in one
    line to ``log`` (default: stderr).  Returns whether it compiled."""
    import sys

    from faultgen.core import signals
    from faultgen.core.dynamics import cache_ready

    sc = Scenario(fault="outer") if sc is None else sc
    if cache_ready(sc.integrator, also=signals.KERNELS):
        return False
    msg = f"compiling the numba core (first use only, ~{COMPILE_ESTIMATE_S} s)..."
    if log is None:
        print(msg, file=sys.stderr, flush=True)
    else:
        log(msg)
    integrate(build_system(sc), sc, t_start=0.0, t_stop=0.002, fs_int=sc.fs * OVERSAMPLE)
    signals.compile_kernels()
    return True
