"""faultgen.core.signals: the filters the generator uses in place of scipy.signal give scipy's bytes."""
import numpy as np
import pytest
import scipy.signal as ss

from faultgen.core import signals


@pytest.mark.parametrize("n", [1, 2, 7, 64, 1001, 25_601])
@pytest.mark.parametrize("up,down", [(1, 2), (1, 3), (1, 8), (2, 3), (3, 2), (160, 147), (147, 160), (5, 441), (4, 4)])
@pytest.mark.parametrize("pad,padtype", [("line", "line"), ("zero", "constant")])
def test_resample_poly_is_scipys(n, up, down, pad, padtype):
    x = np.random.default_rng(n + up).standard_normal(n).cumsum() + 3.0  # a trend: the line ends matter
    ref = ss.resample_poly(x, up, down, padtype=padtype)
    out = signals.resample_poly(x, up, down, pad=pad)
    assert out.shape == ref.shape
    assert np.array_equal(out, ref, equal_nan=True)  # n = 1: scipy's 0 / 0 slope, NaN both


def test_resample_poly_rows_and_input_checks():
    x = np.random.default_rng(0).standard_normal((3, 2, 500))
    assert np.array_equal(signals.resample_poly(x, 1, 2), ss.resample_poly(x, 1, 2, axis=-1, padtype="line"))
    for bad in ((0, 2, "line"), (1, 2, "mean")):
        with pytest.raises(ValueError):
            signals.resample_poly(x, *bad[:2], pad=bad[2])


@pytest.mark.parametrize("f", [0.01, 0.2, 0.45])
def test_lfilter_is_scipys(f):
    x = np.random.default_rng(1).standard_normal(20_000)
    b, a = ss.butter(2, f)
    for bb, aa in ((b, a), (2 * b, 3.7 * a), (b[:2], a), (b, a[:2] * 0.5), ([0.5], [2.0]), (ss.butter(4, f)[0], ss.butter(4, f)[1])):
        with np.errstate(all="ignore"):
            ref = ss.lfilter(bb, aa, x)
            out = signals.lfilter(bb, aa, x)
        assert np.array_equal(out, ref, equal_nan=True)


def test_generation_path_imports_no_scipy_signal():
    """A generate process simulates and writes without importing scipy.signal (~1 s of start-up)."""
    import subprocess
    import sys

    code = ("import sys, faultgen.dataset.generate, faultgen.physics.simulate, faultgen.physics.sensors, "
            "faultgen.analysis.visibility, faultgen.io.parquet; print('scipy.signal' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_compile_kernels_compiles_the_signatures_the_filters_use():
    """warm_up compiles each kernel once with the argument types the measurement chain passes: the
    filters afterwards add no signature (a worker would compile it again)."""
    from faultgen.core.dynamics import on_disk

    signals.compile_kernels()
    compiled = [list(k.signatures) for k in signals.KERNELS]
    x = np.random.default_rng(2).standard_normal(3000)
    frozen = x.copy()
    frozen.flags.writeable = False  # e.g. a column read from Parquet
    signals.resample_poly(x, 1, 2)
    signals.resample_poly(x[::2], 160, 147, pad="zero")
    signals.resample_poly(frozen, 3, 2)
    signals.lfilter(*ss.butter(2, 0.1), x)
    signals.lfilter(*ss.butter(2, 0.1), frozen)
    assert [list(k.signatures) for k in signals.KERNELS] == compiled  # no call compiled another
    assert on_disk(signals.KERNELS)  # saved: a worker loads them
