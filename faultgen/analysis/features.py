"""Vectorised, model-free vibration features (numpy/scipy only).

All functions take a 2-D array ``windows`` of shape ``[n_windows, length]`` (a 1-D signal is
treated as one window) sampled at ``fs`` [Hz]; signals may be in any unit (the simulator's m/s^2,
a real file's g ...).  Outputs are 1-D arrays with one value per window.

Conventions
-----------
* Time features use the raw samples for ``rms``/``peak`` (no mean removal) and the mean-removed
  samples for ``std``, ``kurtosis`` and ``skewness``.  Kurtosis is the *non-excess* one:
  Gaussian = 3, sine = 1.5.
* :func:`envelope_spectrum` returns the amplitude spectrum of the **squared** envelope
  (``|x + j H[x]|^2``, mean removed, Hann window, single-sided amplitude scaling) by default;
  ``squared=False`` gives the plain envelope ``|x + j H[x]|``.
* :func:`order_harmonics` and :func:`feature_matrix` are **scale-free** (ratios), so features of
  simulated SI signals and of real recordings in any unit are comparable.  The only scale-dependent
  feature, ``log10_rms`` (log10 of the rms in the input unit), is left out unless asked for.
"""
from __future__ import annotations

import functools
import warnings

import numpy as np

from faultgen.errors import ParameterError
from faultgen.physics.faults import REGISTRY


def _as_windows(windows) -> np.ndarray:
    w = np.asarray(windows, dtype=np.float64)
    if w.ndim == 1:
        w = w[None, :]
    if w.ndim != 2 or w.shape[1] < 2:
        raise ParameterError("windows", getattr(windows, "shape", None),
                             "must be a 2-D array [n_windows, length] with length >= 2")
    return w


def _div(a, b):
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.true_divide(a, b)
    return np.where(b > 0, out, np.nan)


def window_signal(x, length: int, hop: int | None = None, copy: bool = False) -> np.ndarray:
    """Cut a 1-D signal into windows ``[n_windows, length]`` starting every ``hop`` samples.

    ``hop`` defaults to ``length`` (no overlap); a trailing partial window is dropped.  Returns a
    read-only strided view of ``x`` unless ``copy=True``.
    """
    x = np.asarray(x)
    if x.ndim != 1:
        raise ParameterError("x", x.shape, "must be a 1-D signal")
    length = int(length)
    hop = length if hop is None else int(hop)
    if length < 1:
        raise ParameterError("length", length, "must be >= 1")
    if hop < 1:
        raise ParameterError("hop", hop, "must be >= 1")
    if x.size < length:
        raise ParameterError("length", length, f"must not exceed the signal length {x.size}")
    w = np.lib.stride_tricks.sliding_window_view(x, length)[::hop]
    return w.copy() if copy else w


#: Windows per block of :func:`time_features`: each row's reductions are those of the whole array
#: (bit-identical), but the float64 temporaries of a block (64 x 8192 x 8 B = 4 MiB) stay small
#: instead of several arrays the size of the whole window stack (page faults, memory traffic).
TIME_FEATURE_CHUNK = 64


def time_features(windows) -> dict:
    """Statistical time-domain features per window.

    Returns a dict of 1-D arrays: ``rms`` = sqrt(mean x^2) and ``peak`` = max|x| [input unit],
    ``std`` [input unit], and the dimensionless ``crest_factor`` = peak/rms,
    ``kurtosis`` = E[(x-mu)^4]/std^4 (Gaussian 3), ``skewness`` = E[(x-mu)^3]/std^3,
    ``impulse_factor`` = peak/mean|x|, ``shape_factor`` = rms/mean|x|,
    ``clearance_factor`` = peak/mean(sqrt|x|)^2.  Zero-energy windows give NaN ratios.
    """
    w = _as_windows(windows)
    n = w.shape[0]
    rms, peak, mean_abs, m2, m3, m4, mean_sqrt = (np.empty(n) for _ in range(7))
    for lo in range(0, n, TIME_FEATURE_CHUNK):  # row blocks: the temporaries stay in cache, same values
        x = w[lo:lo + TIME_FEATURE_CHUNK]
        rows = slice(lo, lo + x.shape[0])
        a = np.abs(x)
        rms[rows] = np.sqrt(np.mean(x * x, axis=1))
        peak[rows] = a.max(axis=1)
        mean_abs[rows] = a.mean(axis=1)
        mean_sqrt[rows] = np.mean(np.sqrt(a), axis=1)
        c = x - x.mean(axis=1, keepdims=True)
        m2[rows] = np.mean(c * c, axis=1)
        m3[rows] = np.mean(c ** 3, axis=1)
        m4[rows] = np.mean((c * c) ** 2, axis=1)
    std = np.sqrt(m2)
    return {
        "rms": rms,
        "peak": peak,
        "std": std,
        "crest_factor": _div(peak, rms),
        "kurtosis": _div(m4, m2 * m2),
        "skewness": _div(m3, m2 ** 1.5),
        "impulse_factor": _div(peak, mean_abs),
        "shape_factor": _div(rms, mean_abs),
        "clearance_factor": _div(peak, mean_sqrt ** 2),
    }


def bandpass(windows, fs: float, band, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth band-pass (``sosfiltfilt``) along the last axis.

    ``band = (lo, hi)`` [Hz].  ``lo <= 0`` gives a low-pass at ``hi``, ``hi >= 0.99 fs/2`` a
    high-pass at ``lo``; both open gives the input unchanged.
    """
    nyq = fs / 2.0
    lo, hi = float(band[0]), float(band[1])
    if not (hi > lo):
        raise ParameterError("band", tuple(band), "must be (lo, hi) with hi > lo [Hz]")
    if lo >= nyq:
        raise ParameterError("band", tuple(band), f"lower edge must be below fs/2 = {nyq:g} Hz")
    lo_open, hi_open = lo <= 0, hi >= 0.99 * nyq
    x = np.asarray(windows, dtype=np.float64)
    if lo_open and hi_open:
        return x
    if lo_open:
        sos = _butter_sos(int(order), (hi,), "lowpass", float(fs))
    elif hi_open:
        sos = _butter_sos(int(order), (lo,), "highpass", float(fs))
    else:
        sos = _butter_sos(int(order), (lo, hi), "bandpass", float(fs))
    from scipy import signal as _sig  # imported on use: a generate process needs none of it (~1 s)

    return _sig.sosfiltfilt(sos.copy(), x, axis=-1)  # scipy wants a writable array


@functools.lru_cache(maxsize=4096)
def _butter_sos(order: int, edges: tuple, btype: str, fs: float) -> np.ndarray:
    """Butterworth second-order sections (read-only: callers copy), designed once per (order,
    edges, type, fs): the kurtogram bands of many windows repeat, and the design costs more than
    the filtering."""
    from scipy import signal as _sig

    sos = _sig.butter(order, edges[0] if len(edges) == 1 else list(edges), btype=btype, fs=fs, output="sos")
    sos.setflags(write=False)
    return sos


@functools.lru_cache(maxsize=64)
def _symmetric_window(window: str, n: int) -> np.ndarray:
    """``scipy.signal.get_window(window, n, fftbins=False)``, computed once per (window, n)
    (read-only: shared between calls)."""
    from scipy import signal as _sig

    w = _sig.get_window(window, n, fftbins=False)
    w.setflags(write=False)
    return w


def envelope_spectrum(windows, fs: float, band=None, squared: bool = True, window: str | None = "hann"):
    """Envelope spectrum of each window via the Hilbert transform.

    Optionally band-passed first (``band=(lo, hi)`` Hz, 4th-order Butterworth, zero phase).
    The envelope ``e = |x + j H[x]|`` (``squared=True``: ``e^2``, the default) has its mean removed,
    is Hann-windowed (``window=None``: rectangular) and Fourier transformed.

    Returns ``(freqs [Hz], amplitudes [n_windows, n_freqs])``: single-sided amplitude spectrum, so a
    sinusoidal envelope component ``A cos(2 pi f t)`` appears as a peak of height ~A at f
    (units: input unit^2 for the squared envelope, input unit for the plain one).
    """
    from scipy import signal as _sig

    w = _as_windows(windows)
    if band is not None:
        w = bandpass(w, fs, band)
    env = np.abs(_sig.hilbert(w, axis=-1))
    if squared:
        env = env * env
    env = env - env.mean(axis=1, keepdims=True)
    n = env.shape[1]
    taper = np.ones(n) if window is None else _symmetric_window(window, n)
    spec = np.abs(np.fft.rfft(env * taper, axis=1)) * (2.0 / taper.sum())
    spec[:, 0] /= 2.0
    return np.fft.rfftfreq(n, 1.0 / fs), spec


def peak_near(freqs, spec, targets, tol: float = 0.02, min_bins: int = 2) -> np.ndarray:
    """Max of ``spec`` within ``targets*(1 ± tol)`` (at least ± ``min_bins`` bins) per row.

    ``spec`` [n, n_freqs] on the uniform grid ``freqs``; ``targets`` [Hz], scalar or [n].
    Returns [n] (NaN where the window falls outside the grid).
    """
    spec = np.atleast_2d(spec)
    n, nf = spec.shape
    df = freqs[1] - freqs[0]
    t = np.broadcast_to(np.asarray(targets, dtype=float), (n,))
    half = np.maximum(np.abs(t) * tol, min_bins * df)
    # bins [lo, hi) of each row, clipped to the grid (np.minimum/maximum: np.clip costs more on short arrays)
    lo = np.minimum(np.maximum(np.floor((t - half) / df).astype(int), 0), nf)
    hi = np.minimum(np.maximum(np.ceil((t + half) / df).astype(int) + 1, 0), nf)
    out = np.full(n, np.nan)
    for i, (a, b) in enumerate(zip(lo.tolist(), hi.tolist())):  # each row's few bins, no mask over all
        if b > a:
            out[i] = spec[i, a:b].max()
    return np.where(np.isfinite(out), out, np.nan)


def order_harmonics(windows, fs: float, rpm, bpfo_order, n_harmonics: int = 5, band=None,
                    tol: float = 0.02, squared: bool = True) -> dict:
    """Scale-free envelope-spectrum amplitudes at the BPFO harmonics and at the shaft speed.

    ``rpm`` [rev/min] and ``bpfo_order`` (BPFO as a multiple of the shaft frequency, e.g. 3.5848 for
    the CWRU drive-end bearing) are scalars or per-window arrays.  For k = 1..n_harmonics the
    envelope spectrum (see :func:`envelope_spectrum`) is searched for its maximum within
    ``k*BPFO*(1 ± tol)`` (at least ±2 bins, to absorb slip); each maximum is divided by the
    *median* envelope-spectrum level between 0.5 x shaft and (n_harmonics + 1) x BPFO, so the values
    are dimensionless and ~1–3 for a featureless (noise) spectrum.

    Returns a dict of [n_windows] arrays: ``bpfo_h1`` … ``bpfo_h<n>``, ``bpfo_mean`` (mean of those),
    ``shaft_1x`` (same measure at 1 x shaft), and ``background`` (the median level used, in the
    envelope-spectrum unit — not scale-free).
    """
    w = _as_windows(windows)
    n = w.shape[0]
    fr = np.broadcast_to(np.asarray(rpm, dtype=float) / 60.0, (n,))
    order = np.broadcast_to(np.asarray(bpfo_order, dtype=float), (n,))
    if np.any(~(fr > 0)) or np.any(~(order > 0)):
        raise ParameterError("rpm/bpfo_order", (rpm, bpfo_order), "must be positive")
    if int(n_harmonics) < 1:
        raise ParameterError("n_harmonics", n_harmonics, "must be >= 1")
    bpfo = fr * order
    freqs, spec = envelope_spectrum(w, fs, band=band, squared=squared)
    f_hi = (int(n_harmonics) + 1) * bpfo
    ref_mask = (freqs[None, :] >= 0.5 * fr[:, None]) & (freqs[None, :] <= f_hi[:, None])
    bg = np.nanmedian(np.where(ref_mask, spec, np.nan), axis=1)
    out = {}
    harm = []
    for k in range(1, int(n_harmonics) + 1):
        v = _div(peak_near(freqs, spec, k * bpfo, tol), bg)
        out[f"bpfo_h{k}"] = v
        harm.append(v)
    out["bpfo_mean"] = np.mean(harm, axis=0)
    out["shaft_1x"] = _div(peak_near(freqs, spec, fr, tol), bg)
    out["background"] = bg
    return out


#: Names of the kinematic frequencies as shaft orders, in the column order every order array uses.
CHARACTERISTIC_ORDERS = ("bpfo", "bpfi", "bsf", "ftf")
#: Characteristic line families: name -> (order key, multiple of that order, sideband order key).
#: Inner race: BPFI, amplitude-modulated once per shaft turn (the spall turns through the load
#: zone) -> sidebands at +-1x; ball: 2 x BSF (the spot hits both races once per spin), modulated
#: at the cage rate as the ball travels through the load zone -> sidebands at +-FTF.
#: Each kind's family is its registry entry's ``line`` (:data:`faultgen.physics.faults.REGISTRY`).
LINE_FAMILIES = {name: kind.line for name, kind in REGISTRY.items()}


def _windows_and_orders(windows, rpm, orders, keys):
    """``(w, n, fr, o)``: the windows [n, samples], the shaft rate fr [Hz] per window and the shaft
    orders ``keys`` per window (``o[key]`` [n]), each checked positive (:class:`ParameterError`)."""
    w = _as_windows(windows)
    n = w.shape[0]
    fr = np.broadcast_to(np.asarray(rpm, dtype=float) / 60.0, (n,))
    if np.any(~(fr > 0)):
        raise ParameterError("rpm", rpm, "must be positive")
    o = {}
    for k in keys:
        if k not in orders:
            raise ParameterError("orders", sorted(orders), f"must give {', '.join(keys)} (shaft orders)")
        o[k] = np.broadcast_to(np.asarray(orders[k], dtype=float), (n,))
        if np.any(~(o[k] > 0)):
            raise ParameterError(f"orders.{k}", orders[k], "must be positive")
    return w, n, fr, o


def characteristic_features(windows, fs: float, rpm, orders: dict, n_harmonics: int = 3, band=None,
                            tol: float = 0.02) -> dict:
    """Machine-independent envelope features of every fault family (:data:`LINE_FAMILIES`).

    ``orders``: kinematic frequencies as multiples of the shaft frequency, keys ``bpfo``, ``bpfi``,
    ``bsf``, ``ftf`` (scalars or per-window arrays; a bearing's ``frequency_factors()`` gives them).
    One squared-envelope spectrum per window; each line ``h * m * f_order`` (h = 1..n_harmonics) is
    measured as in :func:`order_harmonics` (peak within ± tol, divided by the median level between
    0.5 x shaft and the highest line + 1 order), and for families with a modulation the mean of the
    two sidebands ``h m f ± f_mod`` is measured the same way.  Returns [n_windows] arrays
    ``<family>_h<h>``, ``<family>_mean`` and ``<family>_sb`` (mean sideband ratio over h), plus
    ``shaft_1x``: all ratios, ~1-3 for a featureless spectrum, so they compare across machines.
    """
    w, n, fr, o = _windows_and_orders(windows, rpm, orders, CHARACTERISTIC_ORDERS)
    o["shaft"] = np.ones(n)
    freqs, spec = envelope_spectrum(w, fs, band=band)
    top = np.max([m * o[key] for key, m, _ in LINE_FAMILIES.values()], axis=0) * (n_harmonics + 1) * fr
    ref = (freqs[None, :] >= 0.5 * fr[:, None]) & (freqs[None, :] <= top[:, None])
    bg = np.nanmedian(np.where(ref, spec, np.nan), axis=1)
    nyq = fs / 2
    out = {}
    for fam, (key, mult, sb) in LINE_FAMILIES.items():
        f0 = mult * o[key] * fr
        lines, sides = [], []
        for h in range(1, n_harmonics + 1):
            c = h * f0
            v = np.where(c < nyq, _div(peak_near(freqs, spec, c, tol), bg), np.nan)
            out[f"{fam}_h{h}"] = v
            lines.append(v)
            if sb is not None:
                fm = o[sb] * fr
                pair = [np.where((c + d) < nyq, _div(peak_near(freqs, spec, c + d, tol), bg), np.nan)
                        for d in (-fm, fm)]
                sides.append(np.nanmean(pair, axis=0))
        out[f"{fam}_mean"] = np.nanmean(lines, axis=0)
        if sides:
            out[f"{fam}_sb"] = np.nanmean(sides, axis=0)
    out["shaft_1x"] = _div(peak_near(freqs, spec, fr, tol), bg)
    return out


#: Envelope bands of :func:`feature_matrix` / :func:`band_limited_windows`: ``full`` (the whole band)
#: or ``kurtogram`` (each window's fast-kurtogram band, the classical choice of the band where the
#: impacts stand out of the background; Antoni & Randall 2006).
ENVELOPE_BANDS = ("full", "kurtogram")


def kurtogram_band(x, fs: float, min_bandwidth_hz: float):
    """``(lo, hi)`` [Hz] of the fast-kurtogram band of a 1-D window among bands at least
    ``min_bandwidth_hz`` wide (capped at 0.45 fs), or None when the best band is the whole band."""
    from faultgen.analysis.kurtogram import auto_nlevel, fast_kurtogram

    min_bw = min(float(min_bandwidth_hz), 0.45 * fs)
    nlev = max(0, min(auto_nlevel(np.asarray(x).size), int(np.floor(np.log2(fs / 2 / min_bw))) + 1))
    _, fc, bw = fast_kurtogram(x, fs, nlev, min_bandwidth_hz=min_bw)
    lo, hi = fc - bw / 2, fc + bw / 2
    return (lo, hi) if (lo > 0 or hi < 0.99 * fs / 2) else None


#: Windows per block of :func:`_band_groups` (bounds the memory of the grouped spectra).
BAND_BLOCK = 256


def _band_groups(w, fs: float, min_bandwidth_hz, band: str = "kurtogram"):
    """Per block of :data:`BAND_BLOCK` windows of ``w`` [n, length]: ``(band, rows)`` pairs, the
    rows (indices into ``w``) whose :func:`kurtogram_band` among bands at least
    ``min_bandwidth_hz[i]`` wide is ``band`` (None: the whole band; ``band="full"``: None for all).
    Filtering a group in one call gives each row the numbers it gets alone (the filters and
    transforms work row by row), with one filter design and set-up per group."""
    for start in range(0, w.shape[0], BAND_BLOCK):
        groups: dict = {}
        for i in range(start, min(start + BAND_BLOCK, w.shape[0])):
            b = kurtogram_band(w[i], fs, min_bandwidth_hz[i]) if band == "kurtogram" else None
            groups.setdefault(b, []).append(i)
        yield from ((b, np.asarray(rows)) for b, rows in groups.items())


def band_limited_windows(windows, fs: float, rpm, top_order: float) -> np.ndarray:
    """Each window band-passed to its own :func:`kurtogram_band`, among bands at least
    ``top_order`` shaft orders wide (so the envelope keeps every line up to that order).
    ``rpm`` and ``top_order`` scalars or [n_windows].  Returns a new [n_windows, length] array."""
    w = _as_windows(windows)
    fr = np.broadcast_to(np.asarray(rpm, dtype=float) / 60.0, (w.shape[0],))
    top = np.broadcast_to(np.asarray(top_order, dtype=float), (w.shape[0],))
    if np.any(~(fr > 0)):
        raise ParameterError("rpm", rpm, "must be positive for every window")
    if np.any(~(top > 0)):
        raise ParameterError("top_order", top_order, "must be positive for every window")
    out = np.empty_like(w)
    for b, rows in _band_groups(w, fs, top * fr):
        out[rows] = w[rows] if b is None else bandpass(w[rows], fs, b)
    return out


#: The time-domain columns of :func:`feature_matrix` (its first columns, in this order): they depend
#: on the transfer path and the background's impulsiveness, the envelope-line ratios do not.
TIME_FEATURE_NAMES = ("crest_factor", "log10_kurtosis", "skewness", "impulse_factor", "shape_factor",
                      "clearance_factor")


def time_feature_columns(t: dict) -> dict:
    """The :data:`TIME_FEATURE_NAMES` columns of :func:`feature_matrix` from :func:`time_features` ``t``
    (kurtosis as log10)."""
    t = dict(t, log10_kurtosis=np.log10(np.maximum(t["kurtosis"], 1e-12)))
    return {name: t[name] for name in TIME_FEATURE_NAMES}


def feature_matrix(windows, fs: float, rpm, bpfo_order, n_harmonics: int = 5, band=None,
                   include_level: bool = False, orders: dict | None = None, envelope_windows=None):
    """Feature matrix for scikit-learn baselines: ``(X [n_windows, n_features], names)``.

    Scale-invariant by construction: crest/impulse/shape/clearance factors, log10 kurtosis,
    skewness, and log10 of the :func:`order_harmonics` ratios; with ``orders`` (shaft orders of
    bpfo, bpfi, bsf, ftf) also the inner/ball/cage families of :func:`characteristic_features`
    (NaN lines above Nyquist count as featureless, ratio 1).  ``include_level=True`` appends
    ``log10_rms`` (log10 of the rms in the input unit), which is *not* scale-invariant — the
    simulator's SI accelerations and a real rig's may differ by orders of magnitude.
    ``envelope_windows`` (same shape, e.g. :func:`band_limited_windows`): the signals of the
    envelope features; the time features always use ``windows``.
    """
    t = time_features(windows)
    env = windows if envelope_windows is None else envelope_windows
    h = order_harmonics(env, fs, rpm, bpfo_order, n_harmonics=n_harmonics, band=band)
    tiny = 1e-12
    cols = time_feature_columns(t)
    for k in range(1, int(n_harmonics) + 1):
        cols[f"log10_bpfo_h{k}"] = np.log10(np.maximum(h[f"bpfo_h{k}"], tiny))
    cols["log10_bpfo_mean"] = np.log10(np.maximum(h["bpfo_mean"], tiny))
    cols["log10_shaft_1x"] = np.log10(np.maximum(h["shaft_1x"], tiny))
    if orders is not None:  # every fault family (multi-class): log10 of the characteristic ratios
        for k, v in characteristic_features(env, fs, rpm, orders, band=band).items():
            if not k.startswith("outer_") and k != "shaft_1x":  # BPFO lines are above already
                cols[f"log10_{k}"] = np.log10(np.maximum(np.nan_to_num(v, nan=1.0), tiny))
    if include_level:
        cols["log10_rms"] = np.log10(np.maximum(t["rms"], tiny))
    names = list(cols)
    return np.column_stack([cols[c] for c in names]), names


def _windows_and_shaft_rates(windows, rpm, band):
    """(windows [n, length], shaft rate [Hz] per window) for the envelope-spectrum inputs, with
    ``rpm`` (scalar or [n]) and ``band`` checked."""
    w = _as_windows(windows)
    fr = np.broadcast_to(np.asarray(rpm, dtype=float) / 60.0, (w.shape[0],))
    if np.any(~(fr > 0)):
        raise ParameterError("rpm", rpm, "must be positive for every window")
    if band not in ENVELOPE_BANDS:
        raise ParameterError("band", band, "must be 'kurtogram' or 'full'")
    return w, fr


#: Order axis of :func:`order_envelope_spectrum`: bins of 0.025 shaft orders up to 25.6 orders
#: (3 harmonics of the highest common characteristic order, BPFI ~ 5-8, plus sidebands).
ORDER_BINS = 1024
ORDER_STEP = 0.025


def order_envelope_spectrum(windows, fs: float, rpm, n_bins: int = ORDER_BINS, step: float = ORDER_STEP,
                            band: str = "kurtogram") -> np.ndarray:
    """Machine-independent input: the squared envelope spectrum of each window on an axis of shaft
    orders ``k * step`` (k = 0..n_bins-1), as log10 of its ratio to the median level between 0.5 and
    ``n_bins * step`` orders.  A line at order o (BPFO/shaft, a fault elsewhere, ...) lands on bin
    o/step whatever the speed, rate, gain or resonance.  ``band``: ``"kurtogram"`` — the window's
    fast-kurtogram band (:func:`faultgen.analysis.kurtogram.fast_kurtogram`) among bands at least
    ``n_bins * step`` orders wide, so its envelope carries every order of the axis; ``"full"`` — the
    whole band.  Between the spectrum's own
    bins values are linearly interpolated; above fs/2 they are the median (ratio 1).  ``rpm``
    scalar or [n_windows].  Returns [n_windows, n_bins] float32."""
    w, fr = _windows_and_shaft_rates(windows, rpm, band)
    n = w.shape[0]
    orders = np.arange(int(n_bins)) * float(step)
    top = orders[-1] + step
    out = np.empty((n, int(n_bins)), dtype=np.float32)
    for b, rows in _band_groups(w, fs, top * fr, band):
        freqs, specs = envelope_spectrum(w[rows], fs, band=b)
        for i, spec in zip(rows.tolist(), specs):
            o = freqs / fr[i]
            ref = (o >= 0.5) & (o <= orders[-1])
            bg = float(np.median(spec[ref])) if ref.any() else 0.0
            if not bg > 0:
                out[i] = 0.0
                continue
            v = np.interp(orders, o, spec, right=bg)
            out[i] = np.log10(np.maximum(v, 1e-6 * bg) / bg)
    return out


#: Axis of :func:`family_envelope_spectrum`: ``FAMILY_BINS`` bins from 0 to ``FAMILY_TOP`` multiples
#: of each channel's rate (3 harmonics and the sidebands around them, then the 4th).
FAMILY_BINS = 512
FAMILY_TOP = 4.0
#: Channels of :func:`family_envelope_spectrum`: the impact rate of each fault family of
#: :data:`LINE_FAMILIES` (BPFO, BPFI, 2 x BSF); no shaft-order channel, which would tell the bearing.
FAMILY_CHANNELS = ("outer", "inner", "ball")


def family_envelope_spectrum(windows, fs: float, rpm, orders, n_bins: int = FAMILY_BINS,
                             top: float = FAMILY_TOP, band: str = "kurtogram") -> np.ndarray:
    """Bearing-independent input: each window's squared envelope spectrum read on one axis per
    channel of :data:`FAMILY_CHANNELS`, in multiples u = k * top / n_bins (k = 0..n_bins-1) of that
    channel's rate (BPFO, BPFI, 2 x BSF of the bearing under the sensor), as
    log10 of its ratio to the median level between 0.5 x shaft and ``top`` x the highest rate.
    A fault's lines land on u = 1, 2, 3 of its own channel whatever the bearing, speed, sampling
    rate, gain or resonance; lines at another machine element's rate land between them.
    ``orders``: [n_windows, 4] or (4,) shaft orders (BPFO, BPFI, BSF, FTF), as
    :attr:`models.windows.Windows.orders`; a channel whose order is not finite and positive is 0
    (featureless).  ``band``: as :func:`order_envelope_spectrum` (the fast-kurtogram band at least
    ``top`` x the highest rate wide, or ``"full"``).  Linear interpolation between the spectrum's
    bins; above fs/2 the median (0).  Returns [n_windows, len(FAMILY_CHANNELS) * n_bins] float32,
    the channels one after the other (:class:`models.cnn.CNNClassifier`'s layout)."""
    w, fr = _windows_and_shaft_rates(windows, rpm, band)
    n = w.shape[0]
    o = np.asarray(orders, dtype=float)
    o = np.broadcast_to(o if o.ndim == 2 else o[None, :], (n, o.shape[-1]))
    if o.shape[1] != 4:
        raise ParameterError("orders", o.shape, "must be [n_windows, 4] shaft orders (BPFO, BPFI, BSF, FTF)")
    rates = np.column_stack([o[:, CHARACTERISTIC_ORDERS.index(LINE_FAMILIES[c][0])] * LINE_FAMILIES[c][1]
                             for c in FAMILY_CHANNELS]) * fr[:, None]
    rates = np.where(np.isfinite(rates) & (rates > 0), rates, np.nan)
    none = np.flatnonzero(np.all(np.isnan(rates), axis=1))
    if none.size:
        raise ParameterError("orders", o[none[0]].tolist(), f"window {int(none[0])} has no positive finite BPFO, "
                             "BPFI or BSF: the families input needs the bearing's characteristic frequencies "
                             "(its *_hz columns or its geometry)")
    u = np.arange(int(n_bins)) * (float(top) / int(n_bins))
    nb = int(n_bins)
    out = np.zeros((n, len(FAMILY_CHANNELS) * nb), dtype=np.float32)
    fmax = float(top) * np.nanmax(rates, axis=1)
    for b, rows in _band_groups(w, fs, fmax, band):
        freqs, specs = envelope_spectrum(w[rows], fs, band=b)
        for i, spec in zip(rows.tolist(), specs):
            ref = (freqs >= 0.5 * fr[i]) & (freqs <= fmax[i])
            bg = float(np.median(spec[ref])) if ref.any() else 0.0
            if not bg > 0:
                continue
            for c in range(len(FAMILY_CHANNELS)):
                if np.isfinite(rates[i, c]):
                    v = np.interp(u * rates[i, c], freqs, spec, right=bg)
                    out[i, c * nb:(c + 1) * nb] = np.log10(np.maximum(v, 1e-6 * bg) / bg)
    return out


#: Lines of :func:`ball_spot_features`: harmonics of 2 x BSF whose FTF comb is read, FTF sideband
#: orders k of that comb, odd BSF multiples and cage (FTF) harmonics.
BALL_SPOT_HARMONICS = 3
BALL_SPOT_SIDEBANDS = 2
BALL_SPOT_ODD = (1, 3)
BALL_SPOT_CAGE = 3


def ball_spot_features(windows, fs: float, rpm, orders: dict, band=None, tol: float = 0.02) -> dict:
    """Envelope features of a rolling-element (ball) spot beyond the 2 x BSF lines.

    A spot strikes the inner and the outer race once per ball spin (2 x BSF, or BSF when the two
    strikes differ), but only while the ball is in the load zone, and the spin axis wanders: the
    impacts come in bursts once per cage revolution.  The squared envelope spectrum then holds a
    comb of lines at ``h * 2 BSF +- k * FTF``, odd multiples of BSF with the same comb, and the cage
    rate FTF and its harmonics themselves (Randall & Antoni 2011, "Rolling element bearing
    diagnostics -- a tutorial", Mech. Syst. Signal Process. 25 (2011) 485-520: the ball-fault
    signature, BSF harmonics with FTF sidebands).

    ``orders``: shaft orders ``bsf`` and ``ftf`` (scalars or [n_windows]), ``rpm`` [rev/min].  Every
    line is measured as in :func:`characteristic_features` (peak within ``+- tol``, at least +-2 bins,
    over the median squared-envelope level between 0.5 x shaft and (BALL_SPOT_HARMONICS + 1) x 2 BSF),
    a sideband ``c +- d`` within ``+- min(tol (c + d), d / 2)`` (at least one bin), so its search never
    reaches the carrier or the next line of the comb; lines above fs/2 are NaN.  Returns [n_windows] ratio arrays (~1-3 for a featureless spectrum):

    * ``ball_sb<k>``: mean over h = 1..BALL_SPOT_HARMONICS of the mean of ``h 2BSF +- k FTF``;
    * ``bsf_odd``: mean of the lines at ``m BSF``, m in BALL_SPOT_ODD;
    * ``bsf_odd_sb``: mean over m of the mean of ``m BSF +- FTF``;
    * ``cage_h<j>``: the line at ``j FTF``, j = 1..BALL_SPOT_CAGE.
    """
    w, n, fr, o = _windows_and_orders(windows, rpm, orders, ("bsf", "ftf"))
    freqs, spec = envelope_spectrum(w, fs, band=band)
    bsf, ftf = o["bsf"] * fr, o["ftf"] * fr
    top = (BALL_SPOT_HARMONICS + 1) * 2.0 * bsf
    ref = (freqs[None, :] >= 0.5 * fr[:, None]) & (freqs[None, :] <= top[:, None])
    bg = np.nanmedian(np.where(ref, spec, np.nan), axis=1)
    nyq = fs / 2

    def line(c):
        return np.where(c < nyq, _div(peak_near(freqs, spec, c, tol), bg), np.nan)

    def pair(c, d):  # carrier and sidebands slip together: each search stays within d/2 of its line
        t = np.minimum(tol, 0.5 * d / (c + d))
        return np.nanmean([np.where(f < nyq, _div(peak_near(freqs, spec, f, t, min_bins=1), bg), np.nan)
                           for f in (c - d, c + d)], axis=0)

    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # an all-NaN mean: every line above fs/2
        for k in range(1, BALL_SPOT_SIDEBANDS + 1):
            out[f"ball_sb{k}"] = np.nanmean([pair(h * 2.0 * bsf, k * ftf)
                                             for h in range(1, BALL_SPOT_HARMONICS + 1)], axis=0)
        out["bsf_odd"] = np.nanmean([line(m * bsf) for m in BALL_SPOT_ODD], axis=0)
        out["bsf_odd_sb"] = np.nanmean([pair(m * bsf, ftf) for m in BALL_SPOT_ODD], axis=0)
        for j in range(1, BALL_SPOT_CAGE + 1):
            out[f"cage_h{j}"] = line(j * ftf)
    return out
