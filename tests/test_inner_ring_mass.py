"""The inner rings' mass on the shaft (``inner_ring_mass``, decisions/0300): the ring's catalogue mass,
the assembled mass matrix and weight, the linear path from a contact force to the housing, and the
numba core against scipy's DOP853 on the reference model with the ring."""
import math

import numpy as np
import pytest

from conftest import reference_solution, rel_err  # tests/ is on sys.path (pytest rootdir conftest)
from faultgen.errors import ParameterError
from faultgen.physics.bearing import STEEL_RHO, get_bearing
from faultgen.physics.scenario import Scenario
from faultgen.physics.simulate import bearing_stiffness_matrix, build_system, integrate

FS_INT = 40000.0
T = 0.02
RING = 0.0315  # kg: the 6205's inner ring (bore 25 mm, width 15 mm)


def test_inner_ring_mass_is_the_annulus_under_the_groove():
    """rho pi (d_i^2 - d^2) B / 4: the 6205 (d 25 mm, B 15 mm, d_i 31.09 mm) 0.0315 kg, the 6203
    (17 mm, 12 mm, d_i 21.75 mm) 0.0135 kg, below the whole bearing's catalogue mass (SKF 6205-2RSH
    0.13 kg, 6203-2RSH 0.065 kg); the annulus as the difference of two cylinders, written apart."""
    for name, d, width, whole in (("6205-2RS", 0.025, 0.015, 0.13), ("6203-2RS", 0.017, 0.012, 0.065)):
        b = get_bearing(name)
        cyl = lambda dia: STEEL_RHO * width * math.pi * (dia / 2) ** 2  # noqa: E731
        m = b.inner_ring_mass(d, width)
        assert m == pytest.approx(cyl(b.inner_race_diameter) - cyl(d), rel=1e-12)
        assert 0.05 * whole < m < 0.5 * whole
    b = get_bearing("6205-2RS")
    assert b.inner_ring_mass(0.025, 0.015) == pytest.approx(0.03145, abs=1e-4)
    for bore, width in ((0.0, 0.015), (0.032, 0.015), (0.025, 0.0)):
        with pytest.raises(ParameterError):
            b.inner_ring_mass(bore, width)


@pytest.mark.parametrize("housing_mass", [0.0, 2.0])
def test_ring_mass_on_both_bearing_stations(housing_mass):
    """M gains m on the x and y translations of both bearing stations and nowhere else, the weight
    m g at both stations' y; the default (0) is the shaft alone, the same arrays."""
    base = Scenario(bearing="6205-2RS", housing_mass=housing_mass)
    s0, s1 = build_system(base), build_system(base.replace(inner_ring_mass=RING))
    assert np.array_equal(build_system(base.replace(inner_ring_mass=0.0)).M, s0.M)
    dM = s1.M - s0.M
    dofs = [int(s0.bearings[i][k]) for i in (0, 1) for k in ("ix", "iy")]
    expect = np.zeros_like(dM)
    expect[dofs, dofs] = RING
    np.testing.assert_allclose(dM, expect, rtol=0, atol=1e-15)
    # the extra weight (2 m g, shared by the two bearings) lowers the static state
    iy = int(s0.bearings[1]["iy"])
    assert s1.u0[iy] < s0.u0[iy]


def _housing_accel_per_newton(sysa, f):
    """|a_h / F| [m/s^2 / N] of the housing's vertical DOF for a harmonic force pair F across the
    test bearing's contacts (+F on the housing, -F on the shaft station), linearized about u0."""
    b = sysa.bearings[1]
    iy, hy = int(b["iy"]), int(b["hy"])
    K = sysa.K + bearing_stiffness_matrix(sysa, sysa.u0)
    w = 2 * math.pi * f
    F = np.zeros(sysa.n)
    F[hy], F[iy] = 1.0, -1.0
    return abs(w * w * np.linalg.solve(K - w * w * sysa.M + 1j * w * sysa.C, F)[hy])


def test_a_heavier_station_carries_the_contact_force_to_the_housing():
    """Below the shaft station's resonance on its contacts (~6 kHz with 9 preloaded balls), a force
    across a contact is mostly taken up by moving the light station: the housing feels the station's
    inertia. With the ring the housing's response at the housing pair (2.5-4 kHz) grows ~ x1.5-2.2, and
    it tends to the force on the housing alone as the station grows heavy."""
    sc = Scenario(bearing="6205-2RS", rpm=1796.0, housing_mass=2.0, housing_frequency=3000.0,
                  housing_coupling=0.2, radial_load=20.0, axial_preload=125.0, clearance=4e-6)
    s0, s1 = build_system(sc), build_system(sc.replace(inner_ring_mass=RING))
    for f in (2650.0, 3230.0, 3500.0, 4000.0):
        ratio = _housing_accel_per_newton(s1, f) / _housing_accel_per_newton(s0, f)
        assert 1.5 < ratio < 2.2, (f, ratio)
    heavy = build_system(sc.replace(inner_ring_mass=50.0))
    w = 2 * math.pi * 2650.0
    hy = int(s0.bearings[1]["hy"])
    F = np.zeros(s0.n)
    F[hy] = 1.0
    K = heavy.K + bearing_stiffness_matrix(heavy, heavy.u0)
    alone = abs(w * w * np.linalg.solve(K - w * w * heavy.M + 1j * w * heavy.C, F)[hy])
    assert _housing_accel_per_newton(heavy, 2650.0) == pytest.approx(alone, rel=0.5)


@pytest.fixture(scope="module", params=[0.0, RING])
def notch_with_ring(request):
    """A 0.021 in groove at 6:00 under the preload, with the housing, with and without the ring."""
    sc = Scenario(settle_time=0.0, duration=T, bearing="6205-2RS", radial_load=20.0, axial_preload=125.0,
                  fault="outer", defect_width=0.533e-3, defect_depth=0.28e-3, housing_mass=2.0,
                  housing_frequency=3000.0, inner_ring_mass=request.param)
    sysa, ref = reference_solution(sc, T, FS_INT)
    return sc, sysa, ref


def test_ring_mass_core_matches_dop853(notch_with_ring):
    """The core integrates the system with the ring's mass as solve_ivp does on the numpy model."""
    sc, sysa, ref = notch_with_ring
    tight = integrate(sysa, sc.replace(rtol=1e-9), t_start=0.0, t_stop=T, fs_int=FS_INT)
    assert rel_err(tight.disp, ref) < 1e-5


def test_ring_mass_raises_the_housing_response_to_a_notch():
    """The notch's vibration of the housing in the band of the housing pair (vertical acceleration,
    second differences of y_h after the start, on the reference model, its 2-4.5 kHz FFT band) is
    larger with the ring than without, as the linear path above says (x1.5-2.2; 1.5 over this short run)."""
    sc = Scenario(settle_time=0.0, duration=T, bearing="6205-2RS", radial_load=20.0, axial_preload=125.0,
                  fault="outer", defect_width=0.533e-3, defect_depth=0.28e-3, housing_mass=2.0,
                  housing_frequency=3000.0)

    def accel_rms(m):
        s, r = reference_solution(sc.replace(inner_ring_mass=m), T, FS_INT)
        yh = r[list(s.out_names).index("yh")]
        a = np.diff(yh[len(yh) // 4:], 2) * FS_INT ** 2
        spec = np.fft.rfft(a - a.mean())
        f = np.fft.rfftfreq(a.size, 1 / FS_INT)
        return float(np.sqrt(np.sum(np.abs(spec[(f >= 2000.0) & (f <= 4500.0)]) ** 2)))

    ratio = accel_rms(RING) / accel_rms(0.0)
    assert 1.3 < ratio < 2.5, ratio


def test_report_catalog_ring_per_bearing():
    """``--set inner_ring_mass=catalog`` of the counterpart report gives each scenario its bearing's
    catalogue ring (6205 0.0315 kg, 6203 0.0135 kg); without it the shaft alone."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import cwru_counterpart as cc

    for bearing, ring in (("6205-2RS", 0.0315), ("6203-2RS", 0.0135)):
        case = {"bearing": bearing, "rpm": 1796.0, "fault": "outer", "fs": 12000.0, "seed": 3,
                "size_m": 0.007 * cc.IN, "clock": "6:00"}
        sc = cc._scenario(case, cc.CHAIN, {**cc.PHYSICS, "inner_ring_mass": "catalog"})
        assert sc.inner_ring_mass == pytest.approx(ring, abs=1e-4)
        assert cc._scenario(case, cc.CHAIN, cc.PHYSICS).inner_ring_mass == 0.0
