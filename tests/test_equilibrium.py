"""Static equilibrium by Newton's method (simulate.newton): the root the trust-region solve finds."""
import subprocess
import sys

import numpy as np
import pytest
import scipy.optimize as sopt

from faultgen import core
from faultgen.dataset.recipe import Recipe
from faultgen.errors import SimulationError
from faultgen.physics import simulate as sm
from faultgen.physics.scenario import Scenario

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


def _recipe_scenarios(name, n):
    recipe = Recipe.load(ROOT / "datasets" / f"{name}.toml").with_overrides(recordings=n)
    faults, _ = recipe.classes_and_splits()
    return [recipe.scenario(i, faults[i])[0] for i in range(n)]


CASES = _recipe_scenarios("default", 6) + _recipe_scenarios("sim2real", 6) + [
    Scenario(fault="outer"), Scenario(fault="inner", rpm=600.0), Scenario(radial_load=50.0)]


@pytest.mark.parametrize("sc", CASES, ids=[f"case{i}" for i in range(len(CASES))])
def test_newton_finds_the_trust_region_root(sc):
    """The equilibrium equals scipy's least_squares (trf) polished from it, to rounding (1e-12 of |u0|),
    and its residual is below 1e-9 of the static load."""
    sysa = sm.build_system(sc)
    system = sysa.system(imbalance=False)
    M = np.ascontiguousarray(sysa.M)

    def fun(u):
        return core.static_residual(u, M, system)

    ref = sopt.least_squares(fun, sysa.u0, jac=lambda u: core.static_jacobian(u, M, system), x_scale=1e-6,
                             method="trf", xtol=1e-14, ftol=1e-15, gtol=1e-15).x
    assert np.max(np.abs(sysa.u0 - ref)) <= 1e-12 * np.max(np.abs(ref))
    assert np.max(np.abs(fun(sysa.u0))) <= 1e-9 * max(1.0, np.max(np.abs(fun(np.zeros(sysa.n)))))


def test_newton_without_fallback_says_it_did_not_converge():
    """A residual without a root (|x| + 1 > 0): Newton alone fails in one line; the fallback fails too."""
    def fun(x):
        return np.abs(x) + 1.0

    def jac(x):
        return np.diag(np.sign(x) + (x == 0))

    with pytest.raises(SimulationError, match="did not converge"):
        sm.newton(fun, np.array([1.0, -2.0]), scale=1.0, jac=jac, fallback=False)
    with pytest.raises(SimulationError, match="static equilibrium not found"):
        sm.newton(fun, np.array([1.0, -2.0]), scale=1.0, jac=jac)


def test_newton_solves_a_nonlinear_system():
    def fun(x):
        return np.array([x[0] ** 3 + x[1] - 2.0, x[1] ** 1.5 - 1.0])

    def jac(x):
        return np.array([[3 * x[0] ** 2, 1.0], [0.0, 1.5 * x[1] ** 0.5]])

    x = sm.newton(fun, np.array([3.0, 3.0]), scale=1.0, jac=jac, fallback=False)
    assert x == pytest.approx([1.0, 1.0], rel=1e-14)


def test_simulate_imports_neither_scipy_signal_nor_optimize():
    """One recording simulated in a fresh process leaves scipy.signal and scipy.optimize unimported
    (about a second and a half of a generate process's start-up)."""
    code = ("import sys; from faultgen.physics.scenario import Scenario; from faultgen.physics.simulate import simulate; "
            "simulate(Scenario(fault='outer', duration=0.02, settle_time=0.01, housing_mass=1.0, sensor_frequency=4000.0)); "
            "print(sorted(m for m in ('scipy.signal', 'scipy.optimize') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"
