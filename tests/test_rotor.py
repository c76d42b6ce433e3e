"""Beam FE rotor vs closed-form beam frequencies, mesh convergence, Guyan condensation, gyroscopics."""
import math

import numpy as np
import pytest

from faultgen.errors import ParameterError
from faultgen.physics.rig import get_rig, linear_modes, paper_rig
from faultgen.physics.rotor import Shaft, fe_model, natural_frequencies


def _pinned(K, M, n_nodes):
    """Remove the end translations (simply supported)."""
    keep = np.setdiff1d(np.arange(2 * n_nodes), [0, 2 * (n_nodes - 1)])
    return K[np.ix_(keep, keep)], M[np.ix_(keep, keep)]


def _ss_closed_form(shaft, k):
    return (k * math.pi / shaft.length) ** 2 * math.sqrt(
        shaft.youngs_modulus * shaft.second_moment / (shaft.density * shaft.area)) / (2 * math.pi)


def test_simply_supported_beam_closed_form():
    shaft = Shaft(0.445, 0.0254)
    K, M, _, z, _ = fe_model(shaft, [], elements=24)
    Kp, Mp = _pinned(K, M, z.size)
    f, _ = natural_frequencies(Mp, Kp, n_modes=3)
    for k in (1, 2, 3):
        assert f[k - 1] == pytest.approx(_ss_closed_form(shaft, k), rel=1e-4)


def test_mesh_convergence_order():
    shaft = Shaft(0.445, 0.0254)
    exact = _ss_closed_form(shaft, 2)
    errs = []
    for ne in (4, 8, 16):
        K, M, _, z, _ = fe_model(shaft, [], elements=ne)
        Kp, Mp = _pinned(K, M, z.size)
        f, _ = natural_frequencies(Mp, Kp, n_modes=2)
        errs.append(abs(f[1] - exact) / exact)
    # Hermite cubic elements with consistent mass: frequency error ~ h^4
    assert errs[0] > errs[1] > errs[2]
    assert errs[1] / errs[2] > 10


def test_paper_rig_converged_and_guyan_close_to_full_model():
    rig = paper_rig()
    k_b = 2e7
    f24 = [m["frequency_hz"] for m in linear_modes(rig, k_b, n_modes=3)]
    f48 = [m["frequency_hz"] for m in linear_modes(paper_rig(elements=48), k_b, n_modes=3)]
    np.testing.assert_allclose(f24, f48, rtol=1e-4)
    # full FE model (no condensation) with the same bearing springs
    K, M, _, z, st = fe_model(rig.shaft, sorted(rig.disks, key=lambda d: d.position), 48)
    for node in (st[0], st[-1]):
        K[2 * node, 2 * node] += k_b
    f_full, _ = natural_frequencies(M, K, n_modes=3)
    assert f24[0] == pytest.approx(f_full[0], rel=5e-3)
    assert f24[1] == pytest.approx(f_full[1], rel=3e-2)


def test_shaft_mass_and_gravity_load_conserved():
    rig = paper_rig()
    red = rig.reduced()
    total = rig.shaft.mass + sum(d.mass for d in rig.disks)
    assert red.gravity_load.sum() == pytest.approx(total, rel=1e-9)
    assert rig.shaft.mass == pytest.approx(1.094, rel=1e-9)


def test_gyroscopic_split_forward_up_backward_down():
    rig = paper_rig()
    still = linear_modes(rig, 2e7, 0.0, 2)
    fast = linear_modes(rig, 2e7, 30000.0, 2)
    fw = [m["frequency_hz"] for m in fast if m["whirl"] == "forward"]
    bw = [m["frequency_hz"] for m in fast if m["whirl"] == "backward"]
    assert fw[0] > still[0]["frequency_hz"] > bw[0]


def test_disks_lower_the_first_frequency_and_position_matters():
    f_mid = linear_modes(get_rig("paper", disk_positions=(0.45, 0.55)), 2e7, n_modes=1)[0]["frequency_hz"]
    f_out = linear_modes(get_rig("paper", disk_positions=(0.2, 0.8)), 2e7, n_modes=1)[0]["frequency_hz"]
    assert f_mid < f_out


def test_bad_rig_input():
    with pytest.raises(ParameterError, match="disk_positions"):
        get_rig("paper", disk_positions=(0.5, 1.2))
    with pytest.raises(ParameterError, match="rig"):
        get_rig("nope")
    with pytest.raises(ParameterError, match="shaft.density"):
        get_rig("paper", shaft_density=-1.0)
