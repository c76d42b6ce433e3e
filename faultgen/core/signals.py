"""Numba kernels for the measurement chain's synthetic signals (plain floats and arrays only).

:func:`add_sine_tables` accumulates sums of sinusoids from the block tables of
:func:`faultgen.physics.sensors.sines`: one pass over the output for every component, no complex
temporaries (the rig background draws up to 10 sinusoids per recording).
"""
from __future__ import annotations

from numba import njit


@njit(cache=True)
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
