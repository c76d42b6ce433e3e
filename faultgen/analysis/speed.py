"""Shaft speed from a vibration record near a given speed: a tachometer-less check of ``rpm``.

Every model and input of faultgen reads the bearing's lines at (characteristic order) x (shaft
rate), so a speed typed from the nameplate — an induction motor runs 1–4 % below its synchronous
speed — moves every expected line (``benchmarks/speed_error.py``).  :func:`shaft_speed` searches the
factor f in 1 ± ``max_error`` that puts the harmonics k f fr (k = 1..``n_harmonics``) of the given
shaft rate fr on the most prominent spectral lines of the record:

1. amplitude spectrum of the mean-removed, Hann-windowed record, zero-padded to at least 4 x its
   length (up to (n_harmonics + 1) x fr x (1 + max_error));
2. prominence P = ln|X| − its running median over 2 x fr (wide enough that the harmonics' own lobes
   stay a minority of it down to 600 rpm and 1 s): a line's height over the local floor (free of
   unit, gain and transfer path);
3. score(f) = mean over k of the larger P of the two bins around k f fr, for f on a grid of a quarter
   bin at the highest harmonic; f* = the best;
4. the refined speed is f* x rpm when score(f*) >= ``min_prominence`` (:data:`MIN_PROMINENCE`: the
   harmonics stand e ≈ 2.7x above the floor on average), else the given rpm (no shaft lines to read).
   Gaussian noise scores at most 0.72 (200 records each of 0.34–10 s at 12–49 kHz, 600–3600 rpm; 40
   of 10 s at 48 kHz; ``tests/test_speed.py``); 96–97 % of the recipes' synthetic test recordings
   pass, read to a median 0.13–0.16 % of their simulated speed (docs/results.md).

Assumptions (stated in docs/assumptions.md): the machine shows lines at the shaft orders (imbalance,
misalignment, a rotating load), the true speed lies within ``max_error`` of the given one, and the
speed is steady over the record (the estimate is its mean).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from faultgen.errors import ParameterError

#: Search half-width: ±5 % of the given speed covers an induction motor's slip (1–4 % below its
#: synchronous speed) whichever of the two speeds is given.
MAX_ERROR = 0.05
#: Shaft harmonics read (1x .. 8x): the k-th moves k times as far as the 1x line for a speed error.
N_HARMONICS = 8
#: Smallest mean prominence (natural log of the height over the local floor) of an accepted estimate.
MIN_PROMINENCE = 1.0


class SpeedEstimate(NamedTuple):
    """Result of :func:`shaft_speed`: ``rpm`` (refined, or the given one when not ``refined``),
    ``factor`` (refined / given), ``prominence`` (the best score), ``refined`` (score accepted)."""

    rpm: float
    factor: float
    prominence: float
    refined: bool


def shaft_speed(x, fs: float, rpm: float, max_error: float = MAX_ERROR, n_harmonics: int = N_HARMONICS,
                min_prominence: float = MIN_PROMINENCE) -> SpeedEstimate:
    """Shaft speed [rpm] of record ``x`` (any unit) sampled at ``fs`` [Hz] within ``rpm`` x (1 ±
    ``max_error``); see the module doc for the method."""
    x = np.asarray(x, dtype=np.float64).ravel()
    fs, rpm = float(fs), float(rpm)
    if not (math.isfinite(fs) and fs > 0):
        raise ParameterError("fs", fs, "must be a positive sampling rate [Hz]")
    if not (math.isfinite(rpm) and rpm > 0):
        raise ParameterError("rpm", rpm, "must be a positive shaft speed [rpm]")
    if not (0.0 < float(max_error) <= 0.2):
        raise ParameterError("max_error", max_error, "must be a fraction in (0, 0.2]")
    if not (1 <= int(n_harmonics) <= 50):
        raise ParameterError("n_harmonics", n_harmonics, "must be between 1 and 50")
    fr = rpm / 60.0
    if (n_harmonics + 1) * fr * (1 + max_error) >= fs / 2:
        raise ParameterError("rpm", rpm, f"puts shaft harmonic {n_harmonics + 1} above fs/2 = {fs / 2:g} Hz")
    n = x.size
    if n < 64 or not np.all(np.isfinite(x)):
        raise ParameterError("x", n, "needs at least 64 finite samples")
    nfft = 1 << int(math.ceil(math.log2(4 * n)))
    df = fs / nfft
    n_bins = min(nfft // 2 + 1, int((n_harmonics + 1) * fr * (1 + max_error) / df) + 2)
    amp = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(n), nfft)[:n_bins])
    top = amp.max()
    if not top > 0:
        return SpeedEstimate(rpm, 1.0, 0.0, False)
    from scipy.ndimage import median_filter

    log_amp = np.log(amp + 1e-12 * top)
    prominence = log_amp - median_filter(log_amp, size=max(3, int(2.0 * fr / df) | 1), mode="nearest")
    step = 0.25 * df / (n_harmonics * fr)
    factors = 1.0 + np.arange(-float(max_error), float(max_error) + step / 2, step)
    k = np.arange(1, int(n_harmonics) + 1)
    i0 = np.floor(factors[:, None] * (k * fr / df)[None, :]).astype(int)
    score = np.maximum(prominence[i0], prominence[i0 + 1]).mean(axis=1)
    best = int(np.argmax(score))
    ok = bool(score[best] >= min_prominence)
    f = float(factors[best]) if ok else 1.0
    return SpeedEstimate(rpm * f, f, float(score[best]), ok)
