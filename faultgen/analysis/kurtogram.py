"""Classical expert baseline without training: kurtogram band selection + squared envelope spectrum.

Method
------
1. **Fast kurtogram** on the 1/3-binary grid of Antoni (2007, MSSP 21:108–124): level 0 is the
   whole band [0, fs/2]; level k splits it into 2^k equal bands and the intermediate level
   k + 0.6 into 3·2^(k-1) bands (levels 0, 1, 1.6, 2, 2.6, …, nlevel).  *Implementation note:*
   instead of Antoni's cascade of quasi-analytic half-band/third-band FIR filters with decimation,
   each band's complex envelope is computed in the frequency domain — the band's FFT bins
   (Tukey-tapered edges) are shifted to baseband and inverse-transformed with 2x oversampling.
   This is the same band grid and the same estimator, an (almost) ideal filter bank instead of a
   short FIR one.  Spectral kurtosis of a band: ``SK = E|c|^4 / (E|c|^2)^2 - 2`` (0 for Gaussian
   noise, -1 for a pure tone, large for repetitive impulses).
2. The band with the highest SK (among bands at least ``min_bandwidth_hz`` wide — the envelope of
   a band of width B only carries modulation frequencies below B) is band-passed (Butterworth,
   zero phase) and its **squared envelope spectrum** (SES) computed
   (:func:`faultgen.analysis.features.envelope_spectrum`).
3. Score = mean over k = 1..n_harmonics of the SES maximum within ``k*BPFO*(1 ± tol)`` (slip),
   divided by the median SES level between 0.25 x BPFO and (n_harmonics + 1) x BPFO.  It is
   dimensionless and unit-free; ~2–3 for noise, much larger for an outer-race impulse train.
"""
from __future__ import annotations

import functools
import math

import numpy as np
from scipy.signal.windows import tukey

from faultgen.errors import ParameterError
from faultgen.analysis.features import envelope_spectrum, peak_near

#: Fixed score threshold used when no threshold is fitted: a featureless (Gaussian-noise) SES
#: gives scores ≈ 1.5–3.3 for 1–10 s records with the defaults (n_harmonics=3, tol=0.02); 5 leaves
#: margin above that (measured: 30 noise records each, max 2.8 at 1 s and 3.3 at 10 s, fs 12 kHz).  See :class:`EnvelopeBaseline`.
PHYSICS_THRESHOLD = 5.0


def auto_nlevel(n_samples: int, max_level: int = 6, min_bins: int = 256) -> int:
    """Deepest level whose finest bands still hold ``min_bins`` FFT bins (≈ independent envelope
    samples), capped at ``max_level``.  Deeper levels of short records make the SK estimate so noisy
    (std ≈ 2/sqrt(bins)) that noise bands win by chance."""
    n_bins = max(int(n_samples) // 2, 1)
    return int(max(1, min(max_level, math.floor(math.log2(max(n_bins / min_bins, 1.0))))))


def _levels(nlevel: int):
    """(label, n_bands) of the 1/3-binary tree rows: (0,1), (1,2), (1.6,3), (2,4), (2.6,6), ..."""
    rows = [(0.0, 1)]
    for k in range(1, nlevel + 1):
        rows.append((float(k), 2 ** k))
        if k < nlevel:
            rows.append((k + 0.6, 3 * 2 ** (k - 1)))
    return rows


@functools.lru_cache(maxsize=256)
def _taper(n_bins: int) -> np.ndarray:
    """Tukey taper (alpha 0.2) of a band of ``n_bins`` FFT bins (read-only: shared between calls)."""
    w = tukey(n_bins, 0.2)
    w.setflags(write=False)
    return w


def spectral_kurtosis_bands(x, fs: float, nlevel: int | None = None, min_bandwidth_hz: float = 0.0,
                            max_freq_hz: float | None = None) -> list[dict]:
    """Spectral kurtosis of every band of the 1/3-binary tree.

    Returns one dict per band: ``level`` (0, 1, 1.6, …), ``n_bands``, ``index`` (0-based, low to
    high), ``lo_hz``, ``hi_hz``, ``center_hz``, ``bandwidth_hz``, ``sk`` (NaN for bands narrower
    than ``min_bandwidth_hz``, above ``max_freq_hz``, or with fewer than 8 FFT bins).
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    if x.size < 64:
        raise ParameterError("x", x.size, "needs at least 64 samples")
    fs = float(fs)
    nlevel = auto_nlevel(x.size) if nlevel is None else int(nlevel)
    if nlevel < 0 or nlevel > 12:
        raise ParameterError("nlevel", nlevel, "must be between 0 and 12")
    spec = np.fft.rfft(x - x.mean())
    n_bins = spec.size
    df = fs / x.size
    nyq = fs / 2.0
    out = []
    for level, m in _levels(nlevel):
        bw = nyq / m
        todo = {}  # FFT bins per band -> [(record, first bin)]: the bands of one width go in one 2-D ifft
        for j in range(m):
            lo, hi = j * bw, (j + 1) * bw
            rec = {"level": level, "n_bands": m, "index": j, "lo_hz": lo, "hi_hz": hi,
                   "center_hz": (lo + hi) / 2, "bandwidth_hz": bw, "sk": float("nan")}
            out.append(rec)
            if bw < min_bandwidth_hz or (max_freq_hz is not None and hi > max_freq_hz * 1.0001):
                continue
            i0 = int(math.ceil(lo / df))
            i1 = min(int(math.ceil(hi / df)), n_bins)
            if i1 - i0 >= 8:
                todo.setdefault(i1 - i0, []).append((rec, i0))
        for nb, bands in todo.items():
            length = 1 << int(math.ceil(math.log2(2 * nb)))
            buf = np.zeros((len(bands), length), dtype=complex)
            for row, (_, i0) in enumerate(bands):
                buf[row, :nb] = spec[i0:i0 + nb]
            buf[:, :nb] *= _taper(nb)
            c = np.fft.ifft(buf, axis=1)
            p = (c * c.conj()).real
            m2 = p.mean(axis=1)
            m4 = (p * p).mean(axis=1)
            for (rec, _), a, b in zip(bands, m2, m4):
                if a > 0:
                    rec["sk"] = float(b / (a * a) - 2.0)
    return out


def fast_kurtogram(x, fs: float, nlevel: int | None = None, min_bandwidth_hz: float = 0.0,
                   max_freq_hz: float | None = None):
    """Fast kurtogram of a 1-D signal (see module doc for the method).

    Parameters: ``x`` signal (any unit), ``fs`` [Hz], ``nlevel`` depth of the tree (finest bands
    are fs/2 / 2^nlevel wide; None: :func:`auto_nlevel` of the signal length),
    ``min_bandwidth_hz`` / ``max_freq_hz`` exclude bands from the search (their map cells are NaN).

    Returns ``(kurtosis_map, best_center_hz, best_bandwidth_hz)``: ``kurtosis_map`` has one row per
    level (0, 1, 1.6, 2, …, nlevel; 2·nlevel rows, one row for nlevel = 0) and 3·2^nlevel columns
    spanning [0, fs/2] (a band's SK repeated over the columns it covers).
    """
    if nlevel is None:
        nlevel = auto_nlevel(np.asarray(x).size)
    bands = spectral_kurtosis_bands(x, fs, nlevel, min_bandwidth_hz, max_freq_hz)
    rows = _levels(int(nlevel))
    ncol = 3 * 2 ** int(nlevel)
    kmap = np.full((len(rows), ncol), np.nan)
    row_of = {lev: i for i, (lev, _) in enumerate(rows)}
    best = None
    for b in bands:
        r = row_of[b["level"]]
        w = ncol // b["n_bands"]
        kmap[r, b["index"] * w:(b["index"] + 1) * w] = b["sk"]
        if np.isfinite(b["sk"]) and (best is None or b["sk"] > best["sk"]):
            best = b
    if best is None:
        raise ParameterError("min_bandwidth_hz", min_bandwidth_hz,
                             "excludes every band of the kurtogram; lower it or nlevel")
    return kmap, best["center_hz"], best["bandwidth_hz"]


def envelope_bpfo_score(x, fs: float, bpfo_hz: float, n_harmonics: int = 3, tol: float = 0.02,
                        nlevel: int | None = None, band=None, min_bandwidth_hz: float | None = None,
                        return_details: bool = False):
    """Outer-race evidence of one signal: SES BPFO-harmonic level over background (higher = more).

    ``x`` signal (any unit), ``fs`` [Hz], ``bpfo_hz`` expected BPFO [Hz] (from the rpm and bearing),
    ``tol`` relative search half-width for slip, ``band=(lo, hi)`` [Hz] skips the kurtogram.
    ``min_bandwidth_hz`` defaults to (n_harmonics + 1) x BPFO so that the chosen band can carry the
    harmonics searched.  Returns the score (float), or ``(score, details)`` with the chosen band,
    its SK, the per-harmonic ratios and the background level.
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    bpfo_hz = float(bpfo_hz)
    if not (bpfo_hz > 0 and math.isfinite(bpfo_hz)):
        raise ParameterError("bpfo_hz", bpfo_hz, "must be a positive frequency [Hz]")
    if (n_harmonics + 1) * bpfo_hz >= fs / 2:
        raise ParameterError("bpfo_hz", bpfo_hz, f"harmonics up to {n_harmonics + 1} x BPFO must "
                             f"stay below fs/2 = {fs / 2:g} Hz")
    details = {}
    if band is None:
        if min_bandwidth_hz is None:
            min_bandwidth_hz = (n_harmonics + 1) * bpfo_hz
        nlevel = auto_nlevel(x.size) if nlevel is None else int(nlevel)
        nlev = max(0, min(nlevel, int(math.floor(math.log2(fs / 2 / min_bandwidth_hz))) + 1))
        kmap, fc, bw = fast_kurtogram(x, fs, nlev, min_bandwidth_hz=min_bandwidth_hz)
        band = (fc - bw / 2, fc + bw / 2)
        details["sk"] = float(np.nanmax(kmap))
    band = (float(band[0]), float(band[1]))
    details["band_hz"] = band
    freqs, ses = envelope_spectrum(x, fs, band=band, squared=True)
    ref = (freqs >= 0.25 * bpfo_hz) & (freqs <= (n_harmonics + 1) * bpfo_hz)
    bg = float(np.median(ses[0, ref]))
    ratios = [float(peak_near(freqs, ses, k * bpfo_hz, tol)[0]) / bg if bg > 0 else float("nan")
              for k in range(1, n_harmonics + 1)]
    score = float(np.mean(ratios))
    details.update(harmonic_ratios=ratios, background=bg)
    return (score, details) if return_details else score


def _per_signal(value, n, name):
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        return np.full(n, float(a))
    a = a.ravel()
    if a.size != n:
        raise ParameterError(name, value, f"must be a scalar or have one value per signal ({n})")
    return a


def _signals(X):
    if isinstance(X, np.ndarray) and X.ndim == 2:
        return list(X)
    if isinstance(X, np.ndarray) and X.ndim == 1 and X.dtype != object:
        return [X]
    return [np.asarray(s, dtype=float).ravel() for s in X]


class EnvelopeBaseline:
    """Kurtogram + squared-envelope-spectrum outer-race detector with a single threshold.

    Nothing is learned but the threshold on the score of :func:`envelope_bpfo_score`:

    * ``threshold=None`` (default): :meth:`fit` picks the threshold maximising balanced accuracy
      on the training scores (geometric midpoint between neighbouring scores); rows labelled other
      than 0/1 are ignored.
    * ``threshold=<float>`` (e.g. :data:`PHYSICS_THRESHOLD`): fixed physics threshold; :meth:`fit`
      only stores ``fs``/``bpfo`` defaults and is otherwise a no-op.

    ``X`` is a 2-D array [n_signals, length] or a list of 1-D signals; ``fs`` [Hz] and ``bpfo``
    [Hz] are scalars or one value per signal.  ``decision_function`` = ln(score / threshold);
    ``predict_proba`` = logistic(decision / temperature), columns (healthy, outer).
    """

    def __init__(self, threshold: float | None = None, n_harmonics: int = 3, tol: float = 0.02,
                 nlevel: int | None = None, temperature: float = 0.25):
        self.threshold = threshold
        self.n_harmonics = n_harmonics
        self.tol = tol
        self.nlevel = nlevel
        self.temperature = temperature
        self.classes_ = np.array([0, 1])
        self.threshold_ = threshold
        self.fs_ = None
        self.bpfo_ = None

    def get_params(self, deep: bool = True) -> dict:
        return {k: getattr(self, k) for k in ("threshold", "n_harmonics", "tol", "nlevel", "temperature")}

    def scores(self, X, fs=None, bpfo=None) -> np.ndarray:
        """Raw :func:`envelope_bpfo_score` of each signal."""
        sigs = _signals(X)
        fs = self.fs_ if fs is None else fs
        bpfo = self.bpfo_ if bpfo is None else bpfo
        if fs is None or bpfo is None:
            raise ParameterError("fs/bpfo", (fs, bpfo), "are needed (pass them or fit first)")
        fs_a = _per_signal(fs, len(sigs), "fs")
        bp_a = _per_signal(bpfo, len(sigs), "bpfo")
        return np.array([envelope_bpfo_score(s, f, b, n_harmonics=self.n_harmonics, tol=self.tol,
                                             nlevel=self.nlevel)
                         for s, f, b in zip(sigs, fs_a, bp_a)])

    def fit(self, X, y=None, fs=None, bpfo=None):
        self.fs_, self.bpfo_ = fs, bpfo
        if self.threshold is not None:
            self.threshold_ = float(self.threshold)
            return self
        y = np.asarray(y).ravel()
        s = self.scores(X, fs, bpfo)
        keep = (y == 0) | (y == 1)
        s, y = np.log(s[keep]), y[keep]
        if not (np.any(y == 0) and np.any(y == 1)):
            raise ParameterError("y", "one class", "fit needs labels 0 and 1 to choose a threshold; "
                                 "pass threshold= for a fixed one")
        u = np.unique(s)
        cands = np.concatenate([[u[0] - 1.0], (u[:-1] + u[1:]) / 2, [u[-1] + 1.0]])
        bal = [(np.mean(s[y == 1] > c) + np.mean(s[y == 0] <= c)) / 2 for c in cands]
        self.threshold_ = float(np.exp(cands[int(np.argmax(bal))]))
        return self

    def decision_function(self, X, fs=None, bpfo=None) -> np.ndarray:
        thr = PHYSICS_THRESHOLD if self.threshold_ is None else self.threshold_
        return np.log(self.scores(X, fs, bpfo)) - math.log(thr)

    def predict(self, X, fs=None, bpfo=None) -> np.ndarray:
        return (self.decision_function(X, fs, bpfo) > 0).astype(int)

    def predict_proba(self, X, fs=None, bpfo=None) -> np.ndarray:
        d = self.decision_function(X, fs, bpfo)
        p = 1.0 / (1.0 + np.exp(-np.clip(d / self.temperature, -50, 50)))
        return np.column_stack([1 - p, p])
