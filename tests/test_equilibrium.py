"""The static equilibrium: its Jacobian in one compiled call (n + 1 residuals) equals scipy's
2-point forward differences bit for bit; Newton's method on it finds the root scipy's trust region finds."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from faultgen import core
from faultgen.dataset.recipe import Recipe
from faultgen.physics.scenario import Scenario
from faultgen.physics.simulate import build_system

ROOT = Path(__file__).resolve().parents[1]


def _systems():
    """(name, SystemArrays): the paper rig with each race fault, and sim2real draws (housing, clearance)."""
    out = [(f"paper-{f}", build_system(Scenario(fault=f, settle_time=0.0, duration=0.01)))
           for f in ("healthy", "outer", "inner", "ball")]
    recipe = Recipe.load(ROOT / "datasets" / "sim2real.toml").with_overrides(recordings=6)
    classes = recipe.classes_and_splits()[0]
    out += [(f"sim2real-{i}", build_system(recipe.scenario(i, classes[i])[0])) for i in range(6)]
    return out


SYSTEMS = _systems()


@pytest.mark.parametrize("name,sysa", SYSTEMS, ids=[s[0] for s in SYSTEMS])
def test_compiled_jacobian_equals_scipy_two_point(name, sysa):
    from scipy.optimize._numdiff import approx_derivative

    system = sysa.system(imbalance=False)
    M = np.ascontiguousarray(sysa.M)
    u = sysa.u0.copy()
    u[0] = 0.0  # sign(0) = +1, as scipy's
    J = core.static_jacobian(u, M, system)
    ref = approx_derivative(lambda x: core.static_residual(x, M, system), u, method="2-point")
    assert np.array_equal(J, ref)
    assert np.array_equal(core.static_residual(u, M, system), core.static_residual(u.copy(), M, system))


def test_equilibrium_with_the_compiled_jacobian_is_scipys():
    """least_squares with the compiled Jacobian reaches the root it reaches with scipy's own 2-point
    differences, bit for bit (the same Jacobians on its path)."""
    import scipy.optimize as sopt

    _, sysa = SYSTEMS[-1]
    system = sysa.system(imbalance=False)
    M = np.ascontiguousarray(sysa.M)
    x0 = sysa.u0 * 1.01

    def fun(u):
        return core.static_residual(u, M, system)

    kw = dict(x_scale=1e-6, method="trf", xtol=1e-14, ftol=1e-15, gtol=1e-15, max_nfev=20000)
    a = sopt.least_squares(fun, x0, jac=lambda u: core.static_jacobian(u, M, system), **kw)
    b = sopt.least_squares(fun, x0, jac="2-point", **kw)
    assert np.array_equal(a.x, b.x)


def _recipe_scenarios(name, n):
    recipe = Recipe.load(ROOT / "datasets" / f"{name}.toml").with_overrides(recordings=n)
    classes = recipe.classes_and_splits()[0]
    return [(f"{name}-{i}", recipe.scenario(i, classes[i])[0]) for i in range(n)]


#: decision 0057's cases: the first 16 recordings of three recipes and the paper rig's kinds
NEWTON_CASES = (_recipe_scenarios("default", 16) + _recipe_scenarios("sim2real", 16)
                + _recipe_scenarios("multiclass", 16)
                + [(f"paper-{f}", Scenario(fault=f)) for f in ("healthy", "outer", "inner", "ball")]
                + [("paper-600rpm", Scenario(fault="inner", rpm=600.0)), ("paper-50N", Scenario(radial_load=50.0))])


def _assert_trust_region_root(sc):
    """The equilibrium of ``sc`` (Newton, relaxation where it fails from the guess) equals the root
    of scipy's least_squares (trf) polished from it, to rounding (1e-12 of |u0|), with a residual
    below 1e-9 of the static load."""
    import scipy.optimize as sopt

    sysa = build_system(sc)
    system = sysa.system(imbalance=False)
    M = np.ascontiguousarray(sysa.M)

    def fun(u):
        return core.static_residual(u, M, system)

    ref = sopt.least_squares(fun, sysa.u0, jac=lambda u: core.static_jacobian(u, M, system), x_scale=1e-6,
                             method="trf", xtol=1e-14, ftol=1e-15, gtol=1e-15).x
    assert np.max(np.abs(sysa.u0 - ref)) <= 1e-12 * np.max(np.abs(ref))
    assert np.max(np.abs(fun(sysa.u0))) <= 1e-9 * max(1.0, np.max(np.abs(fun(np.zeros(sysa.n)))))


@pytest.mark.slow
@pytest.mark.parametrize("name,sc", NEWTON_CASES, ids=[c[0] for c in NEWTON_CASES])
def test_newton_finds_the_trust_region_root(name, sc):
    _assert_trust_region_root(sc)


@pytest.mark.parametrize("name,sc", NEWTON_CASES[::8], ids=[c[0] for c in NEWTON_CASES[::8]])
def test_newton_finds_the_trust_region_root_sample(name, sc):
    """Every eighth case of :func:`test_newton_finds_the_trust_region_root`, in the quick tier."""
    _assert_trust_region_root(sc)


def test_newton_without_fallback_says_it_did_not_converge():
    """A residual without a root (|x| + 1 > 0): Newton alone fails in one line; with the trust region
    as the fallback it fails too, naming the residual."""
    from faultgen.errors import SimulationError
    from faultgen.physics.simulate import newton

    def fun(x):
        return np.abs(x) + 1.0

    def jac(x):
        return np.diag(np.sign(x) + (x == 0))

    with pytest.raises(SimulationError, match="did not converge"):
        newton(fun, np.array([1.0, -2.0]), scale=1.0, jac=jac, fallback=False)
    with pytest.raises(SimulationError, match=r"static equilibrium not found \(residual"):
        newton(fun, np.array([1.0, -2.0]), scale=1.0, jac=jac)


def test_newton_solves_a_nonlinear_system():
    """x0^3 + x1 = 2, x1^1.5 = 1 from (3, 3): the root (1, 1) to 1e-14."""
    from faultgen.physics.simulate import newton

    def fun(x):
        return np.array([x[0] ** 3 + x[1] - 2.0, x[1] ** 1.5 - 1.0])

    def jac(x):
        return np.array([[3 * x[0] ** 2, 1.0], [0.0, 1.5 * x[1] ** 0.5]])

    x = newton(fun, np.array([3.0, 3.0]), scale=1.0, jac=jac, fallback=False)
    assert x == pytest.approx([1.0, 1.0], rel=1e-14)


def test_simulate_does_not_import_scipy_optimize():
    """One recording simulated in a fresh process leaves scipy.optimize unimported (≈ 0.5 s of a
    generate process's start-up, decision 0057)."""
    import subprocess
    import sys

    code = ("import sys; from faultgen.physics.scenario import Scenario; from faultgen.physics.simulate import simulate; "
            "simulate(Scenario(fault='outer', duration=0.02, settle_time=0.01)); "
            "print('scipy.optimize' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "False"
