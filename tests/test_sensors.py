"""Measurement chain: housing coupling, sensor resonance, background, slip, quantisation."""
import math

import numpy as np
import pytest
import scipy.signal as ssig

from faultgen.physics import sensors
from faultgen.errors import ParameterError
from faultgen.physics.scenario import Scenario
from faultgen.physics.simulate import build_system, simulate


def test_sensor_resonance_closed_form():
    fs, fn, z = 100000.0, 5000.0, 0.05
    w = 2 * math.pi * fn
    b, a = sensors.resonance_coefficients(fn, z, fs)
    # the closed form equals scipy's generic pre-warped bilinear transform of the same H(s)
    k = 2 * math.pi * fn / math.tan(math.pi * fn / fs)
    b_ref, a_ref = ssig.bilinear([2 * z * w, w * w], [1.0, 2 * z * w, w * w], fs=k / 2)
    np.testing.assert_allclose(b, b_ref, rtol=1e-13)
    np.testing.assert_allclose(a, a_ref, rtol=1e-13)
    f, h = ssig.freqz(b, a, worN=[100.0, fn, 10000.0], fs=fs)
    assert abs(h[0]) == pytest.approx(1.0, rel=1e-3)                        # rigid below resonance
    assert abs(h[1]) == pytest.approx(math.sqrt(1 + 4 * z * z) / (2 * z), rel=1e-6)  # exact at f_n
    r = 10000.0 / fn
    exact = math.sqrt((1 + (2 * z * r) ** 2) / ((1 - r * r) ** 2 + (2 * z * r) ** 2))
    assert abs(h[2]) == pytest.approx(exact, rel=0.15)                      # bilinear warps above f_n


def test_housing_carries_the_rotor_static_load():
    sc = Scenario(housing_mass=3.0, housing_frequency=1000.0, radial_load=200.0, duration=0.01)
    s = build_system(sc)
    k_h = 3.0 * (2 * math.pi * 1000.0) ** 2
    # vertical equilibrium of the housing: k_h y_h = -(m_h g + contact load from the shaft)
    total_right = -(s.M @ s.a_static)[s.n - 1]  # housing's own weight
    y_h = s.u0[s.n - 1]
    assert -k_h * y_h > total_right + 200.0  # the housing also carries the test-bearing load
    assert -k_h * y_h < total_right + 200.0 + 30.0  # ... and about half the rotor weight (26 N)


def test_accel_channel_only_with_housing_and_rings_at_sensor_resonance():
    base = Scenario(bearing="6205-2RS", rpm=1800, fs=20000.0, duration=0.5, settle_time=0.05, fault="outer",
                    defect_width=0.5e-3, defect_depth=0.2e-3)
    assert "accel" not in simulate(base).channels
    plain = simulate(base.replace(housing_mass=2.0)).channels["accel"]
    r = simulate(base.replace(housing_mass=2.0, sensor_frequency=4000.0, sensor_damping=0.03))
    a = r.channels["accel"]
    assert a.size == 10000
    f, p = ssig.welch(a, fs=r.fs, nperseg=2048)
    _, p0 = ssig.welch(plain, fs=r.fs, nperseg=2048)
    gain = p / p0
    k = np.argmin(abs(f - 4000.0))
    assert gain[k] > 0.5 * (1 / (2 * 0.03)) ** 2          # power gain ~ (1/2 zeta)^2 at f_n
    assert np.argmax(gain) in range(k - 2, k + 3)


def test_background_and_noise_levels():
    rng = np.random.default_rng(0)
    x = sensors.rig_background(200000, 20000.0, 1800.0, 3.0, rng)
    assert np.std(x) == pytest.approx(3.0, rel=0.05)
    f, p = ssig.welch(x, fs=20000.0, nperseg=8192)
    assert p[np.argmin(abs(f - 30.0))] > 10 * np.median(p[(f > 20) & (f < 200)])  # 1x shaft line


def test_quantisation_step():
    x = np.linspace(-1, 1, 1001)
    y = sensors.quantize(x, 8)
    step = 2 * 1.25 / 256
    assert np.max(np.abs(y - x)) <= step / 2 + 1e-12
    assert len(np.unique(y)) < 256


def test_slip_lowers_the_defect_rate():
    base = Scenario(bearing="6205-2RS", rpm=1800, fs=20000.0, duration=1.0, settle_time=0.05, fault="outer",
                    housing_mass=2.0, sensor_frequency=4000.0)
    bpfo = base.test_bearing().frequencies(1800)["bpfo"]
    from faultgen.analysis.features import envelope_spectrum

    for slip in (0.0, 0.03):
        r = simulate(base.replace(slip=slip))
        f, e = envelope_spectrum(r.channels["accel"][None, :], r.fs)
        sel = (f > 0.8 * bpfo) & (f < 1.2 * bpfo)
        peak = f[sel][np.argmax(e[0, sel])]
        assert peak == pytest.approx(bpfo * (1 - slip), abs=1.5)


def test_bad_chain_input():
    with pytest.raises(ParameterError, match="sensor_frequency"):
        Scenario(sensor_frequency=3000.0)  # no housing
    with pytest.raises(ParameterError, match="slip"):
        Scenario(slip=0.5)
    with pytest.raises(ParameterError, match="adc_bits"):
        Scenario(adc_bits=3.5)


def test_speed_fluctuation_modulates_the_defect_event_rate():
    from faultgen.physics.simulate import defect_events

    sc = Scenario(fault="outer", duration=1.0, speed_fluctuation=0.05, speed_fluctuation_hz=2.0, seed=1)
    s = build_system(sc)
    ev = defect_events(s, 0.0, 1.0)
    entries = ev[::2]  # entry, exit, entry, ... (spall narrower than the ball spacing)
    gaps = np.diff(entries)
    bpfo = sc.test_bearing().frequencies(sc.rpm)["bpfo"]
    assert np.mean(gaps) == pytest.approx(1 / bpfo, rel=0.01)
    assert gaps.max() / gaps.min() == pytest.approx(1.05 / 0.95, rel=0.02)
    steady = defect_events(build_system(sc.replace(speed_fluctuation=0.0)), 0.0, 1.0)[::2]
    assert np.ptp(np.diff(steady)) < 1e-9


# -- healthy background impulsiveness (issue 12) -------------------------------------------------
def _cwru_like_healthy(seed, **kw):
    """CWRU-like chain: 6205-2RS at 1797 rpm, housing 2 kg at 1.5 kHz, mounting resonance 3.5 kHz,
    background 0.7 m/s^2, 200 N, 48 kHz (the rate of the CWRU healthy baseline 97)."""
    sc = Scenario(bearing="6205-2RS", rpm=1797.0, housing_mass=2.0, housing_frequency=1500.0,
                  sensor_frequency=3500.0, background_rms=0.7, radial_load=200.0, fs=48000.0,
                  duration=1.0, settle_time=0.05, seed=seed, **kw)
    return simulate(sc).channels["accel"]


def _kurt(x):
    x = x - x.mean()
    return float(np.mean(x ** 4) / np.mean(x ** 2) ** 2)


def test_healthy_machine_is_near_gaussian_and_impacts_raise_kurtosis():
    # Before: impacts took a Dirichlet(1/6 mean) share -> kurtosis per seed 2.6..56, pooled 6.2.
    # A healthy machine is near Gaussian (kurtosis ~3): with the default impact share (0) every
    # seed stays in [2, 4.5] and the median in [2.5, 4]; an explicit 30 % share makes it impulsive.
    seeds = range(8)
    k0 = [_kurt(_cwru_like_healthy(s)) for s in seeds]
    assert all(2.0 <= k <= 4.5 for k in k0), k0
    assert 2.5 <= np.median(k0) <= 4.0, k0
    k3 = [_kurt(_cwru_like_healthy(s, background_impact_share=0.3)) for s in seeds]
    assert np.median(k3) > 6.0, k3
    assert sum(a > b for a, b in zip(k3, k0)) >= 7


def test_background_shares_given_and_free():
    rng = np.random.default_rng(1)
    w = sensors.background_shares(rng, 0.2, harmonic_share=0.5, tone_share=0.1)
    assert w == pytest.approx([0.5, 0.2, 0.1, 0.2])
    w = sensors.background_shares(rng, 0.8, harmonic_share=0.4, tone_share=0.2)  # > 1: normalised
    assert w == pytest.approx([0.4 / 1.4, 0.0, 0.2 / 1.4, 0.8 / 1.4])
    w = sensors.background_shares(rng, 0.0)
    assert w.sum() == pytest.approx(1.0) and w[3] == 0.0 and (w[:3] > 0).all()


def test_background_impacts_rate_and_spectrum_shape():
    fs, n = 20000.0, 200000
    # impact share and rate: more impulsive with a larger share, less with a higher rate
    k = {}
    for share, rate in ((0.0, 10.0), (0.5, 10.0), (0.5, 1000.0)):
        x = sensors.rig_background(n, fs, 1800.0, 1.0, np.random.default_rng(3), impact_share=share,
                                   impact_rate=rate)
        assert np.std(x) == pytest.approx(1.0, rel=1e-6)
        k[share, rate] = _kurt(x)
    assert k[0.0, 10.0] < 3.5 < 10 < k[0.5, 10.0]
    assert k[0.5, 1000.0] < 0.5 * k[0.5, 10.0]
    # broadband shape: slope 0 = white; low cut removes it below the cut
    x = sensors.pink_noise(n, fs, np.random.default_rng(4), slope=0.0, low_cut=500.0)
    f, p = ssig.welch(x, fs=fs, nperseg=4096)
    assert np.median(p[(f > 1000) & (f < 2000)]) == pytest.approx(np.median(p[(f > 6000) & (f < 8000)]), rel=0.2)
    assert np.max(p[(f > 20) & (f < 400)]) < 1e-3 * np.median(p[(f > 1000) & (f < 2000)])
    x = sensors.pink_noise(n, fs, np.random.default_rng(4), slope=2.0)
    f, p = ssig.welch(x, fs=fs, nperseg=4096)
    ratio = np.median(p[(f > 900) & (f < 1100)]) / np.median(p[(f > 1800) & (f < 2200)])
    assert ratio == pytest.approx(4.0, rel=0.25)  # f^-2: an octave is a factor 4


def test_pink_noise_spectral_draw_is_white_noise_shaped():
    """The frequency-domain draw has the statistics of the spectrum of white Gaussian samples:
    with slope 0 and no cut the record is (after unit-RMS scaling) white Gaussian noise -- flat
    mean periodogram, Gaussian samples, no correlation between neighbours; odd and even lengths."""
    for n in (4096, 4097):
        xs = np.array([sensors.pink_noise(n, 1000.0, np.random.default_rng(s), f_min=1e-9, slope=0.0)
                       for s in range(300)])
        assert xs.shape == (300, n) and np.allclose(xs.std(axis=1), 1.0)
        p = np.mean(np.abs(np.fft.rfft(xs, axis=1)) ** 2, axis=0)[1:] / n
        assert abs(np.mean(p) - 1.0) < 0.02 and np.percentile(p, 99) < 1.5  # flat (300 draws: +-0.1 per bin)
        assert _kurt(xs.ravel()) == pytest.approx(3.0, abs=0.05)
        assert abs(np.mean(xs[:, 1:] * xs[:, :-1])) < 0.01


def test_background_parameters_reach_the_accel_channel():
    base = dict(bearing="6205-2RS", rpm=1800.0, housing_mass=2.0, background_rms=1.0, fs=20000.0,
                duration=0.5, settle_time=0.05, seed=5)
    a0 = simulate(Scenario(**base)).channels["accel"]
    a1 = simulate(Scenario(**base, background_harmonic_share=0.9)).channels["accel"]
    f, p0 = ssig.welch(a0, fs=20000.0, nperseg=4000)
    _, p1 = ssig.welch(a1, fs=20000.0, nperseg=4000)
    lines = np.zeros(f.size, bool)
    for k in range(1, 6):  # shaft harmonics 1-5 x 30 Hz
        lines |= abs(f - 30.0 * k) < 2.0
    assert p1[lines].sum() / p1.sum() > 0.6
    assert p1[lines].sum() / p1.sum() > p0[lines].sum() / p0.sum()
    a2 = simulate(Scenario(**base, background_harmonic_share=0.0, background_tone_share=0.0,
                           background_low_cut=2000.0)).channels["accel"]
    _, p2 = ssig.welch(a2, fs=20000.0, nperseg=4000)
    assert p2[(f > 50) & (f < 1500)].sum() < 0.02 * p2.sum()


def test_fault_elsewhere_rate_avoids_the_bearings_lines():
    """elsewhere_order: log-uniform in ELSEWHERE_ORDERS, never within ELSEWHERE_GAP of h x o or o / h."""
    rng = np.random.default_rng(1)
    avoid = (1.0, 0.398, 2.357, 4.714, 3.585, 5.415)  # 6205: shaft, FTF, BSF, 2 BSF, BPFO, BPFI
    lines = [h * o for o in avoid for h in (1, 2, 3)] + [o / h for o in avoid for h in (2, 3)]
    r = np.array([sensors.elsewhere_order(rng, avoid) for _ in range(2000)])
    lo, hi = sensors.ELSEWHERE_ORDERS
    assert np.all((r >= lo) & (r <= hi))
    gap = np.min(np.abs(r[:, None] - np.array(lines)[None, :]) / np.array(lines)[None, :], axis=1)
    assert gap.min() > sensors.ELSEWHERE_GAP
    # without lines to avoid the draw is log-uniform: half of the draws below the geometric midpoint
    free = np.array([sensors.elsewhere_order(rng) for _ in range(4000)])
    assert abs(np.mean(free < math.sqrt(lo * hi)) - 0.5) < 0.03


def test_fault_elsewhere_is_a_periodic_impact_train_at_its_rate():
    """periodic_impacts: unit RMS, and its squared envelope has its strongest line at the rate."""
    from faultgen.analysis.features import envelope_spectrum

    fs, rate = 20000.0, 73.0
    x = sensors.periodic_impacts(int(2 * fs), fs, rate, np.random.default_rng(4))
    assert np.std(x) == pytest.approx(1.0, rel=1e-9)
    f, ses = envelope_spectrum(x, fs)
    band = (f > 20) & (f < 1.5 * rate)
    assert f[band][np.argmax(ses[0, band])] == pytest.approx(rate, abs=1.0)


def test_fault_elsewhere_is_modulated_at_the_shaft_rate():
    """With ``mod_rate`` (the shaft rate in rig_background) the impacts' amplitudes follow
    1 + depth cos(2 pi mod_rate t + phase): the squared envelope gains a line at the shaft rate and
    sidebands rate +- mod_rate; without it there is no line at mod_rate."""
    from faultgen.analysis.features import envelope_spectrum, peak_near

    fs, rate, fr = 20000.0, 73.0, 17.0
    lines = {True: [], False: []}
    for seed in range(8):
        for modulated in (True, False):
            x = sensors.periodic_impacts(int(2 * fs), fs, rate, np.random.default_rng(seed),
                                         mod_rate=fr if modulated else 0.0)
            assert np.std(x) == pytest.approx(1.0, rel=1e-9)
            f, ses = envelope_spectrum(x, fs)
            floor = np.median(ses[0, (f > 5) & (f < 3 * rate)])
            lines[modulated].append([peak_near(f, ses, c, tol=0.0, min_bins=1)[0] / floor
                                     for c in (fr, rate - fr, rate + fr)])
    mod, plain = np.median(lines[True], axis=0), np.median(lines[False], axis=0)
    assert np.all(mod > 5.0) and np.all(mod > 3 * plain), (mod, plain)


def test_fault_elsewhere_reaches_accel_and_keeps_the_label():
    """background_periodic_share > 0 adds impulsive power at a non-bearing rate; the recording stays
    healthy, and share 0 leaves the channel bit-identical (its draws come last)."""
    base = dict(bearing="6205-2RS", rpm=1797.0, housing_mass=2.0, background_rms=1.0, fs=12000.0,
                duration=0.3, seed=5)
    r0 = simulate(Scenario(**base))
    r00 = simulate(Scenario(**base, background_periodic_share=0.0))
    r1 = simulate(Scenario(**base, background_periodic_share=0.8, background_periodic_order=7.7))
    assert np.array_equal(r0.channels["accel"], r00.channels["accel"])
    k0 = sensors_kurtosis(r0.channels["accel"])
    k1 = sensors_kurtosis(r1.channels["accel"])
    assert k1 > k0 + 1.0
    assert r1.meta["fault"] == "healthy" and r1.meta["background_periodic_order"] == 7.7
    with pytest.raises(ParameterError, match="background_periodic_share"):
        Scenario(**base, background_periodic_share=1.5)


def sensors_kurtosis(x):
    c = np.asarray(x) - np.mean(x)
    return float(np.mean(c ** 4) / np.mean(c ** 2) ** 2)


def test_comb_jitter_keeps_the_line_power_and_smears_the_envelope_lines():
    """shaft_comb(jitter): unit RMS either way, the same power near every order (the raw spectrum a
    calibration fits), but the squared envelope loses its exact shaft-order lines."""
    from faultgen.analysis.features import envelope_spectrum, peak_near

    fs, fr, n = 12000.0, 30.0, 24000
    exact = sensors.shaft_comb(n, fs, fr, np.random.default_rng(2))
    again = sensors.shaft_comb(n, fs, fr, np.random.default_rng(2), jitter=0.0)
    assert np.array_equal(exact, again)
    ratios = {}
    for jit in (0.0, 0.01):
        x = sensors.shaft_comb(n, fs, fr, np.random.default_rng(3), jitter=jit)
        assert np.std(x) == pytest.approx(1.0, rel=1e-9)
        f, ses = envelope_spectrum(x, fs, band=(2000.0, 4000.0))
        ref = (f > 10) & (f < 200)
        ratios[jit] = float(peak_near(f, ses, fr)[0] / np.median(ses[0, ref]))
        # raw spectrum: between orders 6 and 12 the power stays within +-1.5 % of the orders
        # (well under half of the band): still a comb
        X = np.abs(np.fft.rfft(x)) ** 2
        fb = np.fft.rfftfreq(n, 1 / fs)
        near = np.zeros_like(fb, bool)
        for k in range(6, 13):
            near |= np.abs(fb - k * fr) <= 0.015 * k * fr + 0.5
        band = (fb >= 5.5 * fr) & (fb <= 12.5 * fr)
        assert near[band].mean() < 0.4
        assert X[near & band].sum() / X[band].sum() > 0.95
    assert ratios[0.0] > 5 * ratios[0.01]


def test_comb_bin_power_matches_spreading_each_line_bin_by_bin():
    """The jittered comb draws one complex Gaussian per covered bin with the summed power of the
    lines over it (:func:`sensors._comb_bin_power`): equal, bin for bin, to spreading every line's
    power over its 2 half + 1 bins one at a time (the edges piling onto bins 1 and last), also
    where lines overlap; the expected power of the drawn spectrum is that map."""
    rng = np.random.default_rng(1)
    last = 1000
    bins = np.array([1, 2, 5, 500, 503, 998, 1000])
    half = np.array([3, 0, 2, 10, 6, 4, 6])
    power = rng.uniform(1.0, 2.0, bins.size)
    var, covered = sensors._comb_bin_power(bins, half, power, last)
    ref = np.zeros(last + 1)
    hit = np.zeros(last + 1, bool)
    for b, h, p in zip(bins, half, power):
        for o in range(-h, h + 1):
            j = min(max(b + o, 1), last)
            ref[j] += p / (2 * h + 1)
            hit[j] = True
    np.testing.assert_allclose(var, ref, rtol=1e-12, atol=1e-15)
    assert np.array_equal(covered, hit)
    assert var.sum() == pytest.approx(power.sum(), rel=1e-12)
    # the drawn comb: mean bin power over many records follows the map (chi-square, 400 draws: 15 %)
    fs, fr, n = 12000.0, 30.0, 4000
    acc = np.zeros(n // 2 + 1)
    for seed in range(400):
        x = sensors.shaft_comb(n, fs, fr, np.random.default_rng(seed), slope=0.0, jitter=0.02)
        acc += np.abs(np.fft.rfft(x)) ** 2
    k = np.arange(sensors.COMB_FIRST_ORDER, int(0.5 * fs / fr) + 1)
    f = k * fr
    b = np.clip(np.rint(f * n / fs).astype(int), 1, n // 2)
    expect, cov = sensors._comb_bin_power(b, np.maximum(np.rint(0.02 * f * n / fs).astype(int), 0), np.ones(k.size),
                                          n // 2)
    assert np.all(acc[~cov] < 1e-12 * acc.max())  # rounding of the FFT round trip only
    ratio = (acc[cov] / acc.sum()) / (expect[cov] / expect.sum())
    assert np.median(np.abs(ratio - 1.0)) < 0.15


@pytest.mark.parametrize("f, phase, n, fs", [(30.0, 0.3, 96000, 96000.0), (12345.6, 5.9, 100001, 48000.0),
                                             (0.0, 1.0, 10, 12000.0), (5990.0, 0.0, 1023, 12000.0)])
def test_sine_by_blocks_equals_the_sine(f, phase, n, fs):
    """sensors.sine (block tables of complex exponentials) = np.sin of the same argument, to the
    rounding of an argument of up to 2 pi f n / fs ~ 1e5 rad (a few 1e-11), any n."""
    x = sensors.sine(f, phase, n, fs)
    assert x.shape == (n,)
    np.testing.assert_allclose(x, np.sin(2 * math.pi * f * np.arange(n) / fs + phase), rtol=0, atol=1e-10)


@pytest.mark.parametrize("n, fs", [(96000, 96000.0), (100001, 48000.0), (10, 12000.0), (1023, 12000.0)])
def test_sines_is_the_sum_of_the_sines(n, fs):
    """sensors.sines (block tables, one numba pass per component) = the sum of amp * np.sin of each
    argument (to the argument's rounding) and = the sum of its one-component calls (to the last
    bits: 1e-14 of the summed amplitudes), added onto ``out`` when given."""
    rng = np.random.default_rng(n)
    f = rng.uniform(0.0, 0.45 * fs, 4)
    ph = rng.uniform(0, 2 * math.pi, 4)
    a = rng.rayleigh(1.0, 4)
    k = np.arange(n)
    direct = sum(ai * np.sin(2 * math.pi * fi * k / fs + pi) for fi, pi, ai in zip(f, ph, a))
    np.testing.assert_allclose(sensors.sines(f, ph, a, n, fs), direct, rtol=0, atol=1e-10 * a.sum())
    loop = np.zeros(n)
    for fi, pi, ai in zip(f, ph, a):
        loop += ai * sensors.sine(fi, pi, n, fs)
    np.testing.assert_allclose(sensors.sines(f, ph, a, n, fs), loop, rtol=0, atol=1e-14 * a.sum())
    base = rng.standard_normal(n)
    np.testing.assert_allclose(sensors.sines(f[:1], ph[:1], a[:1], n, fs, out=base.copy()),
                               base + a[0] * sensors.sine(f[0], ph[0], n, fs), rtol=0, atol=1e-14 * a[0])
    assert not np.any(sensors.sines([], [], [], n, fs))


def _modal_sum(f, modes):
    """Closed form of the path: H(i w) = 1 + sum_k g_k (2 zeta_k w_k i w) / (w_k^2 - w^2 + 2 zeta_k w_k i w)."""
    w = 2j * math.pi * np.asarray(f, dtype=float)
    h = np.ones_like(w)
    for f_n, z, g in modes:
        wn = 2 * math.pi * f_n
        h = h + g * 2 * z * wn * w / (w * w + 2 * z * wn * w + wn * wn)
    return h


def test_transfer_path_steady_state_matches_the_modal_sum():
    fs = 400000.0
    modes = ((2000.0, 0.03, 4.0), (5500.0, 0.05, 1.5))
    t = np.arange(int(0.2 * fs)) / fs
    for f in (500.0, 2000.0, 3500.0, 5500.0, 9000.0):
        y = sensors.transfer_path(np.sin(2 * math.pi * f * t), fs, modes)
        tail = slice(t.size // 2, None)  # the modes' transients (tau = 1 / (zeta w) < 3 ms) have died out
        amp = math.hypot(2 * np.mean(y[tail] * np.sin(2 * math.pi * f * t[tail])),
                         2 * np.mean(y[tail] * np.cos(2 * math.pi * f * t[tail])))
        assert amp == pytest.approx(abs(_modal_sum([f], modes)[0]), rel=2e-3), f
    # an isolated mode raises its frequency by 1 + gain; far from every mode the path is transparent
    assert abs(_modal_sum([2000.0], modes)[0]) == pytest.approx(5.0, rel=0.05)
    assert abs(_modal_sum([50.0], modes)[0]) == pytest.approx(1.0, abs=0.01)


def test_transfer_path_impulse_response_matches_solve_ivp():
    """The discrete filter against the modal ODE integrated by solve_ivp: q_k'' + 2 zeta_k w_k q_k'
    + w_k^2 q_k = x, y = x + sum_k g_k 2 zeta_k w_k q_k', for a half-sine pulse of 0.2 ms."""
    from scipy.integrate import solve_ivp

    fs = 1.0e6
    modes = ((3000.0, 0.02, 6.0), (7000.0, 0.06, 2.0))
    width = 2e-4
    t = np.arange(int(0.01 * fs)) / fs
    pulse = lambda s: np.where(s < width, np.sin(math.pi * np.minimum(s, width) / width), 0.0)  # noqa: E731
    x = pulse(t)

    def rhs(s, q):
        out = np.empty(4)
        for k, (f_n, z, _) in enumerate(modes):
            wn = 2 * math.pi * f_n
            out[2 * k], out[2 * k + 1] = q[2 * k + 1], pulse(s) - 2 * z * wn * q[2 * k + 1] - wn * wn * q[2 * k]
        return out

    sol = solve_ivp(rhs, (0, t[-1]), np.zeros(4), t_eval=t, rtol=1e-10, atol=1e-16, max_step=width / 50)
    ref = x + sum(g * 2 * z * 2 * math.pi * f_n * sol.y[2 * k + 1] for k, (f_n, z, g) in enumerate(modes))
    y = sensors.transfer_path(x, fs, modes)
    assert np.linalg.norm(y - ref) < 5e-4 * np.linalg.norm(ref - x)  # 4e-5 measured; 10 % off in one gain: 0.1
    assert sensors.transfer_path(x, fs, ()) is x  # no mode: the signal itself


def test_path_modes_shape_only_the_bearing_signal_and_off_is_the_same_bytes():
    base = Scenario(bearing="6205-2RS", rpm=1800, fs=20000.0, duration=0.5, settle_time=0.05, fault="outer",
                    defect_width=0.5e-3, defect_depth=0.2e-3, housing_mass=2.0, sensor_frequency=8000.0)
    plain = simulate(base).channels["accel"]
    # a mode with no gain acts nowhere: the same bytes as without it
    off = simulate(base.replace(path_mode1_frequency=4000.0, path_mode2_frequency=6000.0)).channels["accel"]
    assert off.tobytes() == plain.tobytes()
    moded = simulate(base.replace(path_mode1_frequency=4000.0, path_mode1_damping=0.03, path_mode1_gain=5.0))
    f, p = ssig.welch(moded.channels["accel"], fs=moded.fs, nperseg=2048)
    _, p0 = ssig.welch(plain, fs=moded.fs, nperseg=2048)
    gain = p / p0
    k = np.argmin(abs(f - 4000.0))
    mode = [(4000.0, 0.03, 5.0)]
    assert gain[k] == pytest.approx(abs(_modal_sum([f[k]], mode)[0]) ** 2, rel=0.05)  # power ~ (1 + g)^2 = 36
    assert np.argmax(gain) in range(k - 2, k + 3)
    low = (f > 200) & (f < 1500)
    assert np.median(gain[low]) == pytest.approx(float(np.median(abs(_modal_sum(f[low], mode)) ** 2)), abs=0.01)
    # the rig background does not take the bearing's path: with no bearing signal, no change
    quiet = base.replace(fault="healthy", accel_gain=0.0, background_rms=0.7)
    bg = simulate(quiet).channels["accel"]
    assert simulate(quiet.replace(path_mode1_frequency=4000.0, path_mode1_gain=5.0)).channels["accel"].tobytes() \
        == bg.tobytes()


def test_path_mode_needs_a_housing():
    with pytest.raises(ParameterError, match="path_mode2_frequency"):
        Scenario(path_mode2_frequency=3000.0, path_mode2_gain=1.0)
