"""Closed-form and synthetic-signal checks of faultgen.analysis.features and faultgen.analysis.kurtogram."""
import math

import numpy as np
import pytest
from scipy.special import gamma

from faultgen.errors import FaultgenError, ParameterError
from faultgen.analysis.features import (envelope_spectrum, feature_matrix, order_harmonics, peak_near,
                               time_features, window_signal)
from faultgen.analysis.kurtogram import (PHYSICS_THRESHOLD, EnvelopeBaseline, auto_nlevel,
                                envelope_bpfo_score, fast_kurtogram, spectral_kurtosis_bands)

FS = 12000.0
BPFO_ORDER = 3.5848  # CWRU drive-end bearing, BPFO / shaft frequency
RPM = 1800.0
BPFO = BPFO_ORDER * RPM / 60.0  # 107.5 Hz


def impulse_train(fs=FS, dur=1.0, bpfo=BPFO, fn=3000.0, zeta=0.05, amp=1.0, noise=0.3, seed=0):
    """Outer-race-like signal: unit impulses every 1/bpfo s exciting a damped resonance at fn [Hz]
    (damping ratio zeta), plus white Gaussian noise of std ``noise``."""
    rng = np.random.default_rng(seed)
    n = int(fs * dur)
    tt = np.arange(int(0.01 * fs)) / fs
    wd = 2 * np.pi * fn * math.sqrt(1 - zeta ** 2)
    h = np.exp(-zeta * 2 * np.pi * fn * tt) * np.sin(wd * tt)
    x = np.zeros(n)
    for t0 in np.arange(0.002, dur, 1.0 / bpfo):
        i = int(round(t0 * fs))
        seg = h[: n - i]
        x[i:i + seg.size] += amp * seg
    return x + noise * rng.standard_normal(n)


# -- time features ---------------------------------------------------------------------------------
def test_sine_closed_forms():
    t = np.arange(12000) / 12000.0
    x = 2.5 * np.sin(2 * np.pi * 5 * t)  # 5 whole periods, 2400 samples each
    f = time_features(x)
    mean_sqrt_abs = 2 / math.pi * math.sqrt(math.pi) * gamma(0.75) / (2 * gamma(1.25))
    expected = {
        "rms": 2.5 / math.sqrt(2), "peak": 2.5, "std": 2.5 / math.sqrt(2),
        "crest_factor": math.sqrt(2), "kurtosis": 1.5, "skewness": 0.0,
        "impulse_factor": math.pi / 2, "shape_factor": math.pi / (2 * math.sqrt(2)),
        "clearance_factor": 1.0 / mean_sqrt_abs ** 2,
    }
    assert set(f) == set(expected)
    for k, v in expected.items():
        assert f[k].shape == (1,)
        assert f[k][0] == pytest.approx(v, rel=1e-3, abs=1e-9), k


def test_gaussian_and_square_wave():
    rng = np.random.default_rng(1)
    g = time_features(rng.standard_normal((4, 200_000)))
    assert np.allclose(g["kurtosis"], 3.0, atol=0.06)
    assert np.allclose(g["skewness"], 0.0, atol=0.03)
    assert np.allclose(g["shape_factor"], math.sqrt(math.pi / 2), rtol=5e-3)
    sq = time_features(np.tile([1.0, -1.0], 500))
    assert sq["crest_factor"][0] == pytest.approx(1.0)
    assert sq["kurtosis"][0] == pytest.approx(1.0)


def test_time_features_vectorised_and_scale_free():
    rng = np.random.default_rng(2)
    w = rng.standard_normal((3, 1000)) * np.array([[1.0], [10.0], [0.01]])
    f = time_features(w)
    f1000 = time_features(1000 * w)
    for k in ("crest_factor", "kurtosis", "skewness", "impulse_factor", "shape_factor", "clearance_factor"):
        assert np.allclose(f[k], f1000[k]), k
    assert np.allclose(f1000["rms"], 1000 * f["rms"])
    # row i equals the single-window result of row i
    assert time_features(w[1])["kurtosis"][0] == pytest.approx(f["kurtosis"][1])
    assert np.isnan(time_features(np.zeros((1, 10)))["crest_factor"][0])


def test_window_signal():
    x = np.arange(10.0)
    w = window_signal(x, 4, 3)
    assert w.shape == (3, 4)
    assert np.array_equal(w[2], [6, 7, 8, 9])
    assert window_signal(x, 5).shape == (2, 5)  # hop defaults to length
    assert not window_signal(x, 4).flags.writeable
    assert window_signal(x, 4, copy=True).flags.writeable
    with pytest.raises(ParameterError):
        window_signal(x, 11)
    with pytest.raises(ParameterError):
        window_signal(x, 4, 0)
    with pytest.raises(FaultgenError):
        window_signal(np.zeros((2, 5)), 2)


# -- envelope spectrum -----------------------------------------------------------------------------
def test_envelope_spectrum_of_am_carrier():
    fs, fm, fc = 12000.0, 37.0, 2000.0
    t = np.arange(int(fs * 2)) / fs
    x = (1 + 0.5 * np.cos(2 * np.pi * fm * t)) * np.cos(2 * np.pi * fc * t)
    f, a = envelope_spectrum(x, fs, squared=False)
    assert a.shape == (1, f.size)
    assert abs(f[np.argmax(a[0])] - fm) <= f[1]
    assert a[0].max() == pytest.approx(0.5, rel=0.02)  # envelope 1 + 0.5 cos
    f, a2 = envelope_spectrum(x, fs)  # squared: 1 + cos + 0.125 cos(2.) + const
    assert a2[0, np.argmin(abs(f - fm))] == pytest.approx(1.0, rel=0.02)
    assert a2[0, np.argmin(abs(f - 2 * fm))] == pytest.approx(0.125, rel=0.05)
    # a strong out-of-band tone modulated at 11 Hz disappears with the band-pass
    y = x + 3 * (1 + np.cos(2 * np.pi * 11 * t)) * np.cos(2 * np.pi * 300 * t)
    fb, ab = envelope_spectrum(y, fs, band=(1500, 2500), squared=False)
    assert abs(fb[np.argmax(ab[0])] - fm) <= fb[1]
    fu, au = envelope_spectrum(y, fs, squared=False)
    assert abs(fu[np.argmax(au[0])] - 11.0) <= fu[1]
    with pytest.raises(ParameterError):
        envelope_spectrum(x, fs, band=(3000, 2000))


def test_peak_near_tolerance():
    f = np.arange(0, 100.0, 0.5)
    s = np.zeros((2, f.size))
    s[0, np.searchsorted(f, 51.0)] = 7.0  # 2 % off 50 Hz
    s[1, np.searchsorted(f, 55.0)] = 7.0  # 10 % off
    out = peak_near(f, s, 50.0, tol=0.03)
    assert out[0] == 7.0 and out[1] == 0.0


def test_peak_near_equals_the_masked_maximum():
    """peak_near (each row's bins sliced) against the definition: the maximum of the spectrum over
    the bins with lo <= index < hi, NaN where none or where it is not finite; targets inside, at
    the edges of and outside the grid, NaN / inf in the spectrum, one target or one per row."""
    rng = np.random.default_rng(5)
    f = np.arange(0, 200.0, 0.25)
    s = rng.random((40, f.size))
    s[3, 100:400] = np.nan
    s[4, 200] = np.inf
    targets = np.concatenate([rng.uniform(-10, 220, 34), [0.0, 199.75, 250.0, -5.0, np.nan, 50.0]])

    def reference(spec, t, tol=0.02, min_bins=2):
        df = f[1] - f[0]
        half = np.maximum(np.abs(t) * tol, min_bins * df)
        with np.errstate(invalid="ignore"):
            lo = np.clip(np.floor((t - half) / df).astype(int), 0, f.size)
            hi = np.clip(np.ceil((t + half) / df).astype(int) + 1, 0, f.size)
        idx = np.arange(f.size)
        mask = (idx[None, :] >= lo[:, None]) & (idx[None, :] < hi[:, None])
        out = np.where(mask, spec, -np.inf).max(axis=1)
        return np.where(np.isfinite(out), out, np.nan)

    with np.errstate(invalid="ignore"):
        got = peak_near(f, s, targets)
    np.testing.assert_array_equal(got, reference(s, targets))
    assert np.isnan(got[36]) and np.isnan(got[38])  # 250 Hz is off the grid; a NaN target finds nothing
    assert np.isfinite(got[:3]).all()
    one = peak_near(f, s[:1], 70.0)
    np.testing.assert_array_equal(one, reference(s[:1], np.array([70.0])))


# -- order harmonics / feature matrix ---------------------------------------------------------------
def test_order_harmonics_detects_bpfo_impulse_train():
    fault = window_signal(impulse_train(dur=2.0), 6000, 6000)
    noise = window_signal(np.random.default_rng(3).normal(0, 0.3, 24000), 6000, 6000)
    hf = order_harmonics(fault, FS, RPM, BPFO_ORDER)
    hn = order_harmonics(noise, FS, RPM, BPFO_ORDER)
    assert {f"bpfo_h{k}" for k in range(1, 6)} | {"bpfo_mean", "shaft_1x", "background"} <= set(hf)
    assert hf["bpfo_h1"].shape == (fault.shape[0],)
    assert np.all(hf["bpfo_h1"] > 10)
    assert np.all(hn["bpfo_mean"] < 4)
    assert hf["bpfo_mean"].min() > 4 * hn["bpfo_mean"].max()
    # scale-free: same numbers for the signal in other units
    assert np.allclose(order_harmonics(1e3 * fault, FS, RPM, BPFO_ORDER)["bpfo_h2"], hf["bpfo_h2"])
    # per-window rpm: a wrong speed (15 % off) for the second window kills its evidence
    h_mixed = order_harmonics(fault[:2], FS, np.array([RPM, 0.85 * RPM]), BPFO_ORDER)
    assert h_mixed["bpfo_h1"][0] > 10 and h_mixed["bpfo_h1"][1] < 4
    with pytest.raises(ParameterError):
        order_harmonics(fault, FS, -1.0, BPFO_ORDER)


def test_feature_matrix_shape_names_scale_invariance():
    w = window_signal(impulse_train(dur=1.0), 3000, 3000)
    X, names = feature_matrix(w, FS, RPM, BPFO_ORDER)
    assert X.shape == (4, len(names)) and len(set(names)) == len(names)
    assert np.all(np.isfinite(X))
    X2, _ = feature_matrix(0.001 * w, FS, RPM, BPFO_ORDER)
    assert np.allclose(X, X2)
    X3, names3 = feature_matrix(w, FS, RPM, BPFO_ORDER, include_level=True)
    X4, _ = feature_matrix(1000 * w, FS, RPM, BPFO_ORDER, include_level=True)
    i = names3.index("log10_rms")
    assert np.allclose(X4[:, i] - X3[:, i], 3.0)


# -- kurtogram and the envelope baseline -----------------------------------------------------------
def test_spectral_kurtosis_reference_values():
    rng = np.random.default_rng(4)
    bands = spectral_kurtosis_bands(rng.standard_normal(60000), FS, nlevel=2)
    sk0 = [b["sk"] for b in bands if b["level"] == 0][0]
    assert abs(sk0) < 0.1  # Gaussian noise: SK = 0
    t = np.arange(60000) / FS
    tone = spectral_kurtosis_bands(np.sin(2 * np.pi * 1234.5 * t), FS, nlevel=1)
    assert tone[0]["sk"] == pytest.approx(-1.0, abs=0.05)  # pure tone: SK = -1
    assert [b["level"] for b in bands] == [0, 1, 1, 1.6, 1.6, 1.6, 2, 2, 2, 2]


def _band_sk(x, fs, lo, hi):
    """SK of one band, computed on its own: the band's FFT bins, Tukey(0.2)-tapered, zero-padded to
    twice their count (next power of 2), inverse-transformed: E|c|^4 / (E|c|^2)^2 - 2."""
    from scipy.signal.windows import tukey

    spec = np.fft.rfft(x - x.mean())
    df = fs / x.size
    i0, i1 = int(math.ceil(lo / df)), min(int(math.ceil(hi / df)), spec.size)
    nb = i1 - i0
    buf = np.zeros(1 << int(math.ceil(math.log2(2 * nb))), dtype=complex)
    buf[:nb] = spec[i0:i1] * tukey(nb, 0.2)
    p = np.abs(np.fft.ifft(buf)) ** 2
    return np.mean(p ** 2) / np.mean(p) ** 2 - 2.0


@pytest.mark.parametrize("n", [4096, 8192, 12001])
def test_spectral_kurtosis_bands_equal_each_band_computed_alone(n):
    """The bands of one width are transformed together: every band's SK is that band's estimate
    computed on its own (also with bands excluded by width or frequency)."""
    rng = np.random.default_rng(n)
    x = rng.standard_normal(n) * (1 + 6 * (rng.random(n) < 0.01))
    for kw in ({}, {"min_bandwidth_hz": 700.0, "max_freq_hz": 4500.0}):
        bands = spectral_kurtosis_bands(x, FS, **kw)
        scored = [b for b in bands if np.isfinite(b["sk"])]
        assert 0 < len(scored) <= len(bands)
        for b in scored:
            assert b["sk"] == pytest.approx(_band_sk(x, FS, b["lo_hz"], b["hi_hz"]), rel=1e-12, abs=1e-12)
        for b in bands:
            if not np.isfinite(b["sk"]):
                assert b["bandwidth_hz"] < kw.get("min_bandwidth_hz", 0) or b["hi_hz"] > kw.get("max_freq_hz", 1e9)


@pytest.mark.parametrize("fs", [12000.0, 20000.0])
def test_kurtogram_finds_resonance_band(fs):
    x = impulse_train(fs=fs, dur=1.0, noise=0.3)
    kmap, fc, bw = fast_kurtogram(x, fs)
    nlev = auto_nlevel(x.size)
    assert kmap.shape == (2 * nlev, 3 * 2 ** nlev)
    assert fc - bw / 2 <= 3000.0 <= fc + bw / 2  # the band holds the 3 kHz resonance
    assert 1500.0 <= fc <= 6000.0 and bw < fs / 2  # within a factor 2, not the whole band
    assert np.nanmax(kmap) > 1.0
    # noise alone: no band with strong SK
    kn, _, _ = fast_kurtogram(np.random.default_rng(5).standard_normal(x.size), fs)
    assert np.nanmax(kn) < 0.5


def test_envelope_bpfo_score_separates_fault_from_noise():
    fault = [envelope_bpfo_score(impulse_train(noise=0.3, seed=s), FS, BPFO) for s in range(3)]
    noise = [envelope_bpfo_score(np.random.default_rng(s).normal(0, 0.3, 12000), FS, BPFO)
             for s in range(3)]
    assert min(fault) > 10 and max(noise) < PHYSICS_THRESHOLD
    s, d = envelope_bpfo_score(impulse_train(), FS, BPFO, return_details=True)
    assert d["band_hz"][0] <= 3000 <= d["band_hz"][1]
    assert len(d["harmonic_ratios"]) == 3
    # a wrong BPFO (1.27x, harmonics off the true ones by > 5 %) finds nothing
    assert envelope_bpfo_score(impulse_train(), FS, 1.27 * BPFO) < PHYSICS_THRESHOLD
    with pytest.raises(ParameterError):
        envelope_bpfo_score(impulse_train(), FS, 3000.0)


def test_envelope_baseline_classifier():
    X = np.stack([impulse_train(noise=0.4, seed=s) for s in range(3)]
                 + [np.random.default_rng(10 + s).normal(0, 0.4, 12000) for s in range(3)])
    y = np.array([1, 1, 1, 0, 0, 0])
    clf = EnvelopeBaseline().fit(X, y, fs=FS, bpfo=BPFO)
    s = clf.scores(X)
    assert s[:3].min() > clf.threshold_ > s[3:].max()
    assert np.array_equal(clf.predict(X), y)
    p = clf.predict_proba(X)
    assert p.shape == (6, 2) and np.allclose(p.sum(axis=1), 1) and np.all((p >= 0) & (p <= 1))
    assert np.all(p[:3, 1] > 0.5) and np.all(p[3:, 1] < 0.5)
    assert np.array_equal(np.sign(clf.decision_function(X)), 2 * y - 1)
    # fixed physics threshold: fit learns nothing; list input with per-signal fs/bpfo works
    fixed = EnvelopeBaseline(threshold=PHYSICS_THRESHOLD).fit(X[:1], [0], fs=FS, bpfo=BPFO)
    assert fixed.threshold_ == PHYSICS_THRESHOLD
    assert np.array_equal(fixed.predict(list(X), fs=[FS] * 6, bpfo=np.full(6, BPFO)), y)
    with pytest.raises(ParameterError):
        EnvelopeBaseline().fit(X[:3], y[:3], fs=FS, bpfo=BPFO)  # one class only
    with pytest.raises(ParameterError):
        EnvelopeBaseline().scores(X)  # no fs/bpfo


# -- every fault family ---------------------------------------------------------------------------
def _am_impacts(rate, mod, fs=20000, n=40000, seed=1):
    """Impacts at ``rate`` Hz, amplitude-modulated at ``mod`` Hz, ringing 4 kHz, in white noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    times = np.arange(0, n / fs, 1 / rate)
    x = np.zeros(n)
    x[(times * fs).astype(int)] = 20 * (1 + 0.8 * np.cos(2 * np.pi * mod * times))
    ring = np.exp(-900 * t[:200]) * np.sin(2 * np.pi * 4000 * t[:200])
    return np.convolve(x, ring)[:n] + rng.standard_normal(n)


def test_characteristic_features_pick_the_right_family_and_sidebands():
    from faultgen.analysis.features import characteristic_features
    from faultgen.physics.bearing import get_bearing

    rpm = 1797.0
    orders = get_bearing("6205-2RS").frequency_factors()
    fr = rpm / 60
    inner = characteristic_features(_am_impacts(orders["bpfi"] * fr, fr), 20000, rpm, orders)
    ball = characteristic_features(_am_impacts(2 * orders["bsf"] * fr, orders["ftf"] * fr), 20000, rpm, orders)
    noise = characteristic_features(np.random.default_rng(3).standard_normal(40000), 20000, rpm, orders)
    # first lines: 3 x BPFO and 2 x BPFI of a 6205 lie within 1 %, so higher harmonics overlap
    assert inner["inner_h1"][0] > 5 * max(inner["outer_h1"][0], inner["ball_h1"][0])
    assert inner["inner_mean"][0] > 2 * inner["outer_mean"][0]
    assert inner["inner_sb"][0] > 3 * noise["inner_sb"][0]
    assert ball["ball_h1"][0] > 5 * max(ball["outer_h1"][0], ball["inner_h1"][0])
    assert ball["ball_sb"][0] > 3 * noise["ball_sb"][0]
    for k in ("outer_mean", "inner_mean", "ball_mean", "cage_mean"):
        assert 0.5 < noise[k][0] < 4


def test_feature_matrix_with_orders_adds_the_families():
    from faultgen.analysis.features import feature_matrix
    from faultgen.physics.bearing import get_bearing

    orders = get_bearing("6205-2RS").frequency_factors()
    w = np.random.default_rng(0).standard_normal((3, 4096))
    X0, n0 = feature_matrix(w, 12000, 1797.0, orders["bpfo"])
    X1, n1 = feature_matrix(w, 12000, 1797.0, orders["bpfo"], orders=orders)
    assert n1[:len(n0)] == n0 and {"log10_inner_sb", "log10_ball_mean", "log10_cage_h1"} <= set(n1)
    np.testing.assert_array_equal(X1[:, :len(n0)], X0)
    assert np.isfinite(X1).all()


def test_band_limited_windows_and_envelope_windows_of_the_feature_matrix():
    """Each window is band-passed to its own fast-kurtogram band (at least the asked width; the
    4 kHz resonance's band for a clear impulse train in white noise); the feature matrix takes its
    envelope features from ``envelope_windows`` and its time features from the raw windows."""
    from faultgen.analysis.features import band_limited_windows, bandpass, kurtogram_band

    fr = RPM / 60
    x = impulse_train(dur=2.0, fn=4000.0, amp=1.0, noise=0.3, seed=1)
    w = window_signal(x, 4096, 2048)
    top = 6 * BPFO_ORDER
    bands = [kurtogram_band(wi, FS, top * fr) for wi in w]
    assert all(b is not None and b[1] - b[0] >= top * fr for b in bands)
    assert sum(b[0] < 4000.0 < b[1] for b in bands) >= len(bands) // 2
    wb = band_limited_windows(w, FS, RPM, top)
    assert wb.shape == w.shape and not np.shares_memory(wb, w)
    for i, b in enumerate(bands):
        np.testing.assert_allclose(wb[i], bandpass(w[i][None, :], FS, b)[0], rtol=1e-12, atol=1e-12)
    # per-window orders; a band wider than the kurtogram allows is capped at 0.45 fs (no error)
    wb2 = band_limited_windows(w[:2], FS, [RPM, RPM], [top, 1e6])
    np.testing.assert_array_equal(wb2[0], wb[0])
    X, names = feature_matrix(w, FS, RPM, BPFO_ORDER)
    Xb, names_b = feature_matrix(w, FS, RPM, BPFO_ORDER, envelope_windows=wb)
    assert names == names_b
    np.testing.assert_array_equal(X[:, names.index("log10_kurtosis")], Xb[:, names.index("log10_kurtosis")])
    Xd, _ = feature_matrix(wb, FS, RPM, BPFO_ORDER)
    j = names.index("log10_bpfo_mean")
    np.testing.assert_array_equal(Xb[:, j], Xd[:, j])
    assert not np.allclose(Xb[:, j], X[:, j])
    for bad in ((-1.0, top), (RPM, 0.0)):
        with pytest.raises(ParameterError):
            band_limited_windows(w, FS, *bad)


@pytest.mark.parametrize("band", [(0.0, 2000.0), (1500.0, 6000.0), (800.0, 2600.0)])
def test_bandpass_equals_scipy_design_every_call(band):
    """The cached filter design gives scipy's own Butterworth filter on every call (low-pass,
    high-pass, band-pass), and a call cannot alter the cached sections."""
    from scipy import signal

    from faultgen.analysis.features import bandpass

    fs = 12000.0
    x = np.random.default_rng(5).standard_normal((3, 2048))
    lo, hi = band
    if lo <= 0:
        sos = signal.butter(4, hi, btype="lowpass", fs=fs, output="sos")
    elif hi >= 0.99 * fs / 2:
        sos = signal.butter(4, lo, btype="highpass", fs=fs, output="sos")
    else:
        sos = signal.butter(4, [lo, hi], btype="bandpass", fs=fs, output="sos")
    expected = signal.sosfiltfilt(sos, x, axis=-1)
    for _ in range(2):
        np.testing.assert_array_equal(bandpass(x, fs, band), expected)


def test_band_grouped_inputs_equal_window_by_window(monkeypatch):
    """The envelope inputs filter the windows of one kurtogram band together (in blocks): every row
    is the one its window gives alone, for blocks smaller and larger than the stack."""
    from scipy.signal import lfilter

    from faultgen.analysis import features as ft

    rng = np.random.default_rng(9)
    n, fs = 23, 12000.0
    W = rng.standard_normal((n, 4096))
    for i in range(0, n, 2):  # impulses ringing at different resonances: the bands differ
        imp = np.zeros(4096)
        imp[:: 60 + 7 * i] = 6.0
        f0 = (1000.0 + 350.0 * i) / fs
        W[i] += lfilter([1.0], [1.0, -2 * 0.99 * np.cos(2 * np.pi * f0), 0.99 ** 2], imp)
    rpm = rng.uniform(1200.0, 1800.0, n)
    orders = np.tile([3.58, 5.42, 2.36, 0.40], (n, 1))
    alone = {
        "band_limited": np.vstack([ft.band_limited_windows(W[i], fs, rpm[i], 12.0) for i in range(n)]),
        "order": np.vstack([ft.order_envelope_spectrum(W[i], fs, rpm[i]) for i in range(n)]),
        "family": np.vstack([ft.family_envelope_spectrum(W[i], fs, rpm[i], orders[i]) for i in range(n)]),
        "family_full": np.vstack([ft.family_envelope_spectrum(W[i], fs, rpm[i], orders[i], band="full")
                                  for i in range(n)]),
    }
    bands = {ft.kurtogram_band(W[i], fs, 12.0 * rpm[i] / 60.0) for i in range(n)}
    assert len(bands) >= 3  # the grouping has something to group
    for block in (4, 256):
        monkeypatch.setattr(ft, "BAND_BLOCK", block)
        np.testing.assert_array_equal(ft.band_limited_windows(W, fs, rpm, 12.0), alone["band_limited"])
        np.testing.assert_array_equal(ft.order_envelope_spectrum(W, fs, rpm), alone["order"])
        np.testing.assert_array_equal(ft.family_envelope_spectrum(W, fs, rpm, orders), alone["family"])
        np.testing.assert_array_equal(ft.family_envelope_spectrum(W, fs, rpm, orders, band="full"),
                                      alone["family_full"])
