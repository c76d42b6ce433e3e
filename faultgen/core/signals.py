"""Numba kernels for the measurement chain's signals (plain floats and arrays only), and the
filters built on them that the generator needs without ``scipy.signal`` (whose import costs a
generate process about a second).

:func:`add_sine_tables` accumulates sums of sinusoids from the block tables of
:func:`faultgen.physics.sensors.sines`: one pass over the output for every component, no complex
temporaries (the rig background draws up to 10 sinusoids per recording).

:func:`lfilter` (an IIR filter, direct form II transposed) and :func:`resample_poly` (polyphase
Kaiser FIR resampling, linear end extension) compute what ``scipy.signal.lfilter`` and
``scipy.signal.resample_poly`` (``padtype`` "line" or "constant") compute, with the same operations in the same
order, so the same bytes (tests/test_signals.py compares them with scipy).
"""
from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit

from faultgen.core.jit import KERNEL


@njit(**KERNEL)
def add_sine_tables(out, amps, outer_re, outer_im, inner_re, inner_im):
    """``out[B b + j] += amps[i] * Im(outer[i, b] * inner[i, j])`` for every component i in turn
    (B = ``inner_re.shape[1]``, samples past ``out.size`` dropped): with ``outer[i, b] =
    e^{i (w_i B b + phase_i)}`` and ``inner[i, j] = e^{i w_i j}`` the sum of the sinusoids
    amps[i] sin(w_i k + phase_i).  The imaginary part is formed as ``o.re * n.im + o.im * n.re``
    (one product per table pair); components are added in order, as a loop of ``out += a * s``."""
    n = out.size
    blocks = outer_re.shape[1]
    width = inner_re.shape[1]
    for i in range(amps.size):
        a = amps[i]
        for b in range(blocks):
            ore = outer_re[i, b]
            oim = outer_im[i, b]
            base = b * width
            stop = min(width, n - base)
            for j in range(stop):
                out[base + j] += a * (ore * inner_im[i, j] + oim * inner_re[i, j])
    return out


@njit(**KERNEL)
def _tdf2(b, a, x):
    """y[k] of a[0] y[k] = sum_i b[i] x[k-i] - sum_{i>0} a[i] y[k-i] with a[0] = 1 and
    len(a) = len(b) >= 2, zero initial state, in the transposed direct form II:
    y = z_0 + b_0 x, z_i = z_{i+1} + x b_{i+1} - y a_{i+1}, z_last = x b_last - y a_last."""
    nb = b.size
    z = np.zeros(nb - 1)
    y = np.empty(x.size)
    for k in range(x.size):
        xk = x[k]
        yk = z[0] + b[0] * xk
        y[k] = yk
        for i in range(nb - 2):
            z[i] = z[i + 1] + xk * b[i + 1] - yk * a[i + 1]
        z[nb - 2] = xk * b[nb - 1] - yk * a[nb - 1]
    return y


def lfilter(b, a, x) -> np.ndarray:
    """The IIR filter b(z) / a(z) applied to the 1-D signal ``x`` from rest (``scipy.signal.lfilter``
    without initial conditions): coefficients normalised by a[0], the shorter one zero-padded."""
    b = np.asarray(b, dtype=np.float64)
    a = np.asarray(a, dtype=np.float64)
    x = np.require(x, np.float64, ["C", "W"])  # one kernel signature: a read-only input is copied
    if x.ndim != 1 or a.ndim != 1 or b.ndim != 1 or a.size == 0 or b.size == 0 or a[0] == 0:
        raise ValueError("lfilter needs 1-D b, a (a[0] != 0) and a 1-D signal")
    n = max(a.size, b.size)
    bb, aa = np.zeros(n), np.zeros(n)
    bb[:b.size], aa[:a.size] = b, a
    bb, aa = bb / aa[0], aa / aa[0]
    if n == 1:
        return x * bb[0]
    return _tdf2(bb, aa, x)


@njit(**KERNEL)
def _polyphase(x, h_phases, up, down, first, n_out, line):
    """Outputs first .. first + n_out - 1 of upsampling ``x`` by ``up`` (zero insertion), filtering
    by h and keeping every ``down``-th sample, with x extended beyond both ends along the line
    through its first and last samples (``line``) or by zeros.  ``h_phases``: h zero-padded to a multiple of ``up`` and
    split into its ``up`` phases, each reversed (row p = h[p::up] backwards).  Output k is the sum,
    in order, of the phase (k down mod up)'s taps times x[j] for j = floor(k down / up) - taps + 1
    .. floor(k down / up)."""
    nx = x.size
    taps = h_phases.size // up
    last = nx + taps - 1  # no input reaches beyond it
    slope = (x[nx - 1] - x[0]) / (nx - 1) if nx > 1 else np.nan  # 0 / 0 for a single sample
    y = np.zeros(n_out)
    for m in range(n_out):
        k = first + m
        xi = (k * down) // up
        if xi >= last:
            break
        hi = ((k * down) % up) * taps
        acc = 0.0
        j0 = xi - taps + 1
        if j0 >= 0 and xi < nx:  # interior: no extension
            for j in range(j0, xi + 1):
                acc = acc + x[j] * h_phases[hi]
                hi += 1
        else:
            for j in range(j0, xi + 1):
                if 0 <= j < nx:
                    acc = acc + x[j] * h_phases[hi]
                elif line:
                    v = x[0] + j * slope if j < 0 else x[nx - 1] + (j - nx + 1) * slope
                    acc = acc + v * h_phases[hi]
                hi += 1  # zeros add nothing
        y[m] = acc
    return y


#: Kaiser window shape parameter of :func:`resample_poly`'s low-pass (scipy's default).
KAISER_BETA = 5.0


@functools.lru_cache(maxsize=32)
def _resample_filter(up: int, down: int):
    """``(h_phases, first)`` of :func:`resample_poly` for the reduced ratio up / down: the
    linear-phase low-pass of 2 * 10 max(up, down) + 1 taps, cut-off 1 / max(up, down) of Nyquist
    (windowed sinc, Kaiser window beta = :data:`KAISER_BETA`, unit gain at 0 Hz, times ``up``),
    zero-padded in front so that output 0 falls on input 0 (``first`` outputs dropped)."""
    rate = max(up, down)
    half = 10 * rate
    taps = 2 * half + 1
    m = np.arange(taps, dtype=np.float64) - 0.5 * (taps - 1)
    cut = 1.0 / rate
    h = cut * np.sinc(cut * m)
    alpha = (taps - 1) / 2.0
    win = np.i0(KAISER_BETA * np.sqrt(1 - ((np.arange(taps, dtype=np.float64) - alpha) / alpha) ** 2.0))
    h = h * (win / np.i0(KAISER_BETA))
    h = h / np.sum(h)
    h = h * up
    pre = down - half % down
    first = (half + pre) // down
    h = np.concatenate([np.zeros(pre), h])
    n_pad = h.size + (-h.size % up)
    hp = np.zeros(n_pad)
    hp[:h.size] = h
    h_phases = np.ascontiguousarray(hp.reshape(-1, up).T[:, ::-1]).ravel()
    return h_phases, first


def resample_poly(x, up: int, down: int, pad: str = "line") -> np.ndarray:
    """``x`` (last axis) resampled by up / down: ceil(n up / down) samples, zero phase, the signal
    extended beyond its ends along the line through its end samples (``pad="line"``) or by zeros
    (``"zero"``): what ``scipy.signal.resample_poly(x, up, down, axis=-1, padtype="line")`` (or
    the default ``padtype="constant"``) returns."""
    if pad not in ("line", "zero"):
        raise ValueError(f"pad must be 'line' or 'zero', not {pad!r}")
    x = np.asarray(x, dtype=np.float64)
    g = math.gcd(int(up), int(down))
    up, down = int(up) // g, int(down) // g
    if up < 1 or down < 1:
        raise ValueError("up and down must be >= 1")
    if up == down == 1:
        return x.copy()
    n_in = x.shape[-1]
    if n_in == 0:
        raise ValueError("resample_poly needs at least one sample")
    n_out = -(-n_in * up // down)
    h_phases, first = _resample_filter(up, down)
    rows = np.require(x.reshape(-1, n_in), requirements=["C", "W"])  # one kernel signature (read-only copied)
    out = np.empty((rows.shape[0], n_out))
    for i in range(rows.shape[0]):
        out[i] = _polyphase(rows[i], h_phases, up, down, first, n_out, pad == "line")
    return out.reshape(x.shape[:-1] + (n_out,))


#: The compiled kernels of this module (:func:`faultgen.physics.simulate.warm_up` compiles them once).
KERNELS = (add_sine_tables, _tdf2, _polyphase)


def compile_kernels():
    """Call every kernel of :data:`KERNELS` once on tiny inputs (compiles, or loads numba's cache)."""
    z = np.zeros((0, 1))
    add_sine_tables(np.zeros(1), np.zeros(0), z, z, z, z)
    _tdf2(np.array([1.0, 0.0]), np.array([1.0, 0.0]), np.zeros(1))
    _polyphase(np.zeros(2), np.zeros(2), 1, 2, 0, 1, True)
