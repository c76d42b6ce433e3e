"""The numba core's first use (issue 32): the cache check behind ``simulate.warm_up`` and the
warm-up ``generate`` runs before it starts workers."""
import os
import subprocess
import sys

import pytest

from faultgen.core.dynamics import _DOPRI_STEPS, EMIT_DENSE, EMIT_DENSE_DERIVATIVE, EMIT_HERMITE_RHS, cache_ready
from faultgen.physics.scenario import Scenario
from faultgen.physics.simulate import warm_up


def test_cache_ready_is_false_on_an_empty_numba_cache(tmp_path):
    code = "from faultgen.core.dynamics import cache_ready; print(cache_ready(), cache_ready('rk4'))"
    out = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path)),
                         capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_warm_up_compiles_or_loads_once_then_says_nothing():
    sc = Scenario(fault="outer")
    warm_up(sc, log=lambda msg: None)  # compiles here, or loads numba's cache
    assert cache_ready()
    said = []
    assert warm_up(sc, log=said.append) is False
    assert said == []


def test_one_step_loop_per_output_mode():
    loops = [_DOPRI_STEPS[m] for m in (EMIT_DENSE, EMIT_HERMITE_RHS, EMIT_DENSE_DERIVATIVE)]
    assert len({id(f) for f in loops}) == 3


def test_records_keep_one_compiled_step_loop_whatever_the_callers_types():
    # the builders fix every field's type: Python ints, numpy int32/float32 give the same signature
    import numpy as np

    from faultgen import core
    from faultgen.physics.bearing import get_bearing
    from faultgen.physics.simulate import single_bearing_system

    sy = single_bearing_system(get_bearing("paper"))
    for t_out0, n_out, dofs, rtol, max_steps in ((0, 3, [0, 1], 1e-6, 1000),
                                                 (0.0, np.int32(3), np.array([1], np.int32), np.float32(1e-6), 1e3)):
        grid = core.make_output_grid(t_out0, 1e-4, n_out, dofs)
        tol = core.make_tolerances(rtol, np.full(4, 1e-9), max_steps=max_steps)
        assert core.integrate_dopri(np.zeros(4), 0, 2e-4, grid, tol, sy)[2] == 0
        assert core.integrate_rk4(np.zeros(4), 0, 1e-6, 200, grid, sy)[2] == 0
    assert len(_DOPRI_STEPS[EMIT_DENSE].signatures) == 1
    assert len(core.dynamics._rk4_steps.signatures) == 1


def test_compile_beside_starts_nothing_on_a_ready_cache_or_in_its_own_process(monkeypatch):
    from faultgen.physics import simulate as sm

    warm_up(Scenario(fault="outer"), log=lambda msg: None)  # the cache holds the core now
    monkeypatch.setattr(sm, "_beside_checked", False)
    assert sm.compile_beside() is False
    monkeypatch.setattr(sm, "_beside_checked", False)
    monkeypatch.setenv(sm.BESIDE_ENV, "1")
    assert sm.compile_beside() is False


@pytest.mark.slow
def test_compile_beside_leaves_the_output_rows_in_an_empty_cache_for_the_step_loop(tmp_path):
    """On an empty cache the second process compiles _acc_rows (for the step loop's own argument
    types), the chain's kernels and, once _rhs is cached, the step loop into numba's cache; a
    simulate started afterwards loads them and compiles none of them."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    env.pop("FAULTGEN_COMPILE_BESIDE", None)
    started = subprocess.run([sys.executable, "-c", "from faultgen.physics.simulate import compile_beside; "
                              "from faultgen.physics.scenario import Scenario; from faultgen.physics import simulate as sm; "
                              "print(compile_beside()); sm.build_system(Scenario(fault='outer')); sm._beside[0].wait()"],
                             env=env, capture_output=True, text=True, check=True)
    code = ("from numba.core import event\n"
            "names = []\n"
            "class L(event.Listener):\n"
            "    def on_start(self, ev): names.append(getattr(ev.data['dispatcher'], 'py_func', None).__name__)\n"
            "    def on_end(self, ev): pass\n"
            "event.register('numba:compile', L())\n"
            "from faultgen.physics.scenario import Scenario\n"
            "from faultgen.physics.simulate import simulate\n"
            "simulate(Scenario(fault='outer', duration=0.01, settle_time=0.0))\n"
            "print('_acc_rows' in names, '_polyphase' in names, '_dopri_steps' in names)\n")
    env["FAULTGEN_COMPILE_BESIDE"] = str(tmp_path / "unused")  # no second process for this one
    after = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert started.stdout.strip() == "True"
    assert after.stdout.split() == ["False", "False", "False"]


def test_every_kernel_takes_the_one_set_of_options():
    """Every numba dispatcher of faultgen.core is compiled with faultgen.core.jit's options (cached,
    numpy's error model), so none falls back to numba's per-division zero checks."""
    from numba.core.caching import FunctionCache
    from numba.core.registry import CPUDispatcher

    from faultgen.core import dynamics, jit, signals
    kernels = {f"{m.__name__}.{n}": d for m in (dynamics, signals) for n, d in vars(m).items()
               if isinstance(d, CPUDispatcher)}
    assert len(kernels) >= 20
    for name, d in kernels.items():
        assert isinstance(d._cache, FunctionCache) == jit.KERNEL["cache"], name
        assert d.targetoptions.get("error_model") == jit.KERNEL["error_model"], name
