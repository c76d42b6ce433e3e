"""Measurement chain between the housing motion and the recorded accelerometer signal.

    housing acceleration (from the ODE) x transmission gain + other rig components (shaft
    harmonics, modulated pink noise, tones, aperiodic impacts) -> structural/mounting resonance
    (base-excited SDOF) -> + white sensor noise -> anti-alias FIR + decimation to fs -> ADC

Each ball hitting a spall excites the resonance, which rings: the impulsive, band-limited
signature that envelope analysis looks for in real housing-accelerometer data.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.signal as ssig


def sensor_resonance(a_base: np.ndarray, fs: float, f_n: float, zeta: float) -> np.ndarray:
    """Absolute acceleration of an SDOF (f_n [Hz], damping ratio zeta) on a base moving with
    ``a_base`` [m/s^2]: H(s) = (2 zeta w s + w^2) / (s^2 + 2 zeta w s + w^2), discretised by the
    bilinear transform pre-warped at f_n.  Needs f_n < fs / 2.
    """
    if not 0 < f_n < fs / 2:
        raise ValueError(f"sensor resonance {f_n} Hz must lie below the internal Nyquist {fs / 2} Hz")
    w = 2 * math.pi * f_n
    b, a = _prewarped_bilinear([2 * zeta * w, w * w], [1.0, 2 * zeta * w, w * w], fs, f_n)
    return ssig.lfilter(b, a, a_base)


def _prewarped_bilinear(num, den, fs, f_warp):
    """Bilinear transform with frequency pre-warping at f_warp (exact resonance frequency)."""
    k = 2 * math.pi * f_warp / math.tan(math.pi * f_warp / fs)  # replaces 2 fs
    return ssig.bilinear(num, den, fs=k / 2)


def pink_noise(n: int, fs: float, rng: np.random.Generator, f_min: float = 1.0) -> np.ndarray:
    """Unit-RMS 1/f noise (power spectral density ~ 1/f above f_min)."""
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, 1 / fs)
    spec *= 1.0 / np.sqrt(np.maximum(f, f_min))
    spec[0] = 0.0
    x = np.fft.irfft(spec, n)
    return x / (np.std(x) or 1.0)


def rig_background(n: int, fs: float, rpm: float, rms: float, rng: np.random.Generator,
                   harmonics: int = 5) -> np.ndarray:
    """Other rig components at the sensor, total RMS = ``rms`` [m/s^2], as four random shares:

    * shaft harmonics 1..k x (random amplitudes ~1/k and phases: imbalance, misalignment);
    * pink noise, amplitude-modulated at the shaft rate (random depth 0..0.6);
    * 1–4 tones at random frequencies (electrical, fans, gears of other components);
    * aperiodic impacts (Poisson times, each ringing a random resonance): impulsiveness that is
      *not* at a bearing frequency, so impulsiveness alone does not mean "outer-race defect".
    """
    if rms <= 0:
        return np.zeros(n)
    t = np.arange(n) / fs
    fr = rpm / 60

    def unit(x):
        sd = np.std(x)
        return x / sd if sd > 0 else x

    h = np.zeros(n)
    for k in range(1, harmonics + 1):
        if k * fr < fs / 2:
            h += rng.rayleigh(1.0 / k) * np.sin(2 * math.pi * k * fr * t + rng.uniform(0, 2 * math.pi))
    depth = rng.uniform(0.0, 0.6)
    pink = pink_noise(n, fs, rng) * (1 + depth * np.sin(2 * math.pi * fr * t + rng.uniform(0, 2 * math.pi)))
    tones = np.zeros(n)
    for _ in range(int(rng.integers(1, 5))):
        f = rng.uniform(20.0, 0.45 * fs)
        tones += rng.rayleigh(1.0) * np.sin(2 * math.pi * f * t + rng.uniform(0, 2 * math.pi))
    impacts = np.zeros(n)
    rate = rng.uniform(0.5, 30.0)  # impacts per second
    k_imp = rng.poisson(rate * n / fs)
    if k_imp:
        impacts[rng.integers(0, n, k_imp)] = rng.standard_normal(k_imp)
        f_ring = rng.uniform(0.05, 0.4) * fs
        zeta = rng.uniform(0.02, 0.1)
        impacts = sensor_resonance(impacts, fs, f_ring, zeta)
    shares = rng.dirichlet([2.0, 2.0, 1.0, 1.0])
    x = sum(math.sqrt(w) * unit(c) for w, c in zip(shares, (h, pink, tones, impacts)))
    return rms * unit(x)


def quantize(x: np.ndarray, bits: int, headroom: float = 1.25) -> np.ndarray:
    """ADC quantisation with ``bits`` over a full scale of ``headroom`` x max|x| (0 bits = off)."""
    if bits <= 0:
        return x
    fsr = headroom * float(np.max(np.abs(x))) or 1.0
    q = 2 * fsr / 2 ** bits
    return np.round(x / q) * q
