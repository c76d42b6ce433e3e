"""Measurement chain between the housing motion and the recorded accelerometer signal.

    housing acceleration (from the ODE) x transmission gain -> structural modes of the path from
    the bearing to the sensor (:func:`transfer_path`) + other rig components (shaft harmonics,
    modulated coloured noise, tones, aperiodic impacts) -> structural/mounting resonance
    (base-excited SDOF) -> + white sensor noise -> anti-alias FIR + decimation to fs -> ADC

Each ball hitting a spall excites the resonance, which rings: the impulsive, band-limited
signature that envelope analysis looks for in real housing-accelerometer data.
"""
from __future__ import annotations

import math

import numpy as np

from faultgen.core.signals import add_sine_tables, lfilter, resample_poly
from faultgen.parameters import PARAMETERS, PATH_MODES


def sensor_resonance(a_base: np.ndarray, fs: float, f_n: float, zeta: float) -> np.ndarray:
    """Absolute acceleration of an SDOF (f_n [Hz], damping ratio zeta) on a base moving with
    ``a_base`` [m/s^2]: H(s) = (2 zeta w s + w^2) / (s^2 + 2 zeta w s + w^2), discretised by the
    bilinear transform pre-warped at f_n.  Needs f_n < fs / 2.
    """
    if not 0 < f_n < fs / 2:
        raise ValueError(f"sensor resonance {f_n} Hz must lie below the internal Nyquist {fs / 2} Hz")
    b, a = resonance_coefficients(f_n, zeta, fs)
    return lfilter(b, a, a_base)


def resonance_coefficients(f_n: float, zeta: float, fs: float):
    """``(b, a)`` of :func:`sensor_resonance`'s digital filter: H(s) = (b1 s + b0) / (s^2 + a1 s + a0)
    with b1 = a1 = 2 zeta w, b0 = a0 = w^2, w = 2 pi f_n, through the bilinear transform
    s = K (1 - z^-1) / (1 + z^-1) pre-warped at f_n (K = w / tan(pi f_n / fs) replaces 2 fs), in
    closed form (what scipy.signal.bilinear computes for a second-order section, ~200x faster)."""
    k, c1, c0, den = _prewarped_section(f_n, zeta, fs)
    num = np.array([c0 + c1 * k, 2 * c0, c0 - c1 * k])
    return num / den[0], den / den[0]


def _prewarped_section(f_n: float, zeta: float, fs: float):
    """``(K, c1, c0, den)`` of a second-order section with poles s^2 + c1 s + c0 (c1 = 2 zeta w,
    c0 = w^2, w = 2 pi f_n) through s = K (1 - z^-1) / (1 + z^-1), K = w / tan(pi f_n / fs):
    den = [K^2 + c1 K + c0, 2 (c0 - K^2), K^2 - c1 K + c0] (not normalised)."""
    w = 2 * math.pi * f_n
    k = w / math.tan(math.pi * f_n / fs)
    c1, c0 = 2 * zeta * w, w * w
    return k, c1, c0, np.array([k * k + c1 * k + c0, 2 * (c0 - k * k), k * k - c1 * k + c0])


def path_modes(sc) -> tuple:
    """The Scenario's structural path modes that act, as ``((f_k [Hz], zeta_k, g_k), ...)``:
    a mode acts when its frequency and its gain are > 0."""
    modes = ((getattr(sc, f"path_mode{k}_frequency"), getattr(sc, f"path_mode{k}_damping"),
              getattr(sc, f"path_mode{k}_gain")) for k in PATH_MODES)
    return tuple(m for m in modes if m[0] > 0 and m[2] > 0)


def path_mode_coefficients(f_n: float, zeta: float, fs: float):
    """``(b, a)`` of one mode's band-pass R(s) = c1 s / (s^2 + c1 s + c0), c1 = 2 zeta w,
    c0 = w^2, w = 2 pi f_n (unit gain at f_n, half-power width 2 zeta f_n), through the bilinear
    transform pre-warped at f_n (the poles of :func:`resonance_coefficients`)."""
    k, c1, _, den = _prewarped_section(f_n, zeta, fs)
    num = np.array([c1 * k, 0.0, -c1 * k])
    return num / den[0], den / den[0]


def transfer_path(a: np.ndarray, fs: float, modes) -> np.ndarray:
    """The bearing's vibration ``a`` [m/s^2] carried to the sensor through structural modes
    (modal superposition): H(s) = 1 + sum_k g_k R_k(s), R_k of :func:`path_mode_coefficients`,
    so |H(f_k)| ~ 1 + g_k at an isolated mode and H -> 1 far from every mode.  ``modes``:
    ``((f_k, zeta_k, g_k), ...)``, each f_k below fs / 2; none returns ``a`` itself."""
    out = a
    for f_n, zeta, gain in modes:
        if not 0 < f_n < fs / 2:
            raise ValueError(f"path mode {f_n} Hz must lie below the internal Nyquist {fs / 2} Hz")
        b, den = path_mode_coefficients(f_n, zeta, fs)
        out = out + gain * lfilter(b, den, a)
    return out


def pink_noise(n: int, fs: float, rng: np.random.Generator, f_min: float = 1.0, slope: float = 1.0,
               low_cut: float = 0.0) -> np.ndarray:
    """Unit-RMS coloured noise: power spectral density ~ f^-slope above f_min (slope 1 = pink),
    flat below f_min, and none below ``low_cut`` [Hz] (0 = no cut)."""
    spec = np.fft.rfft(rng.standard_normal(n))
    f = np.fft.rfftfreq(n, 1 / fs)
    spec *= np.maximum(f, f_min) ** (-0.5 * slope)
    spec[0] = 0.0
    if low_cut > 0:
        spec[f < low_cut] = 0.0
    x = np.fft.irfft(spec, n)
    return x / (np.std(x) or 1.0)


#: Default share of the rig background's power in aperiodic impacts: none.  A healthy machine's
#: housing vibration is close to Gaussian (kurtosis ~ 3 is the textbook healthy value of condition
#: monitoring; impulsiveness is what damage adds: bearing spalls, gear cracks, looseness, rubs,
#: cavitation).  The impacts model such damage in *other* components, so a healthy machine has none.
#: They are strongly non-Gaussian: an impact train of rate lambda whose rings decay in tau has excess
#: kurtosis ~ 4.5 / (lambda tau) (shot noise), ~ 700 for 10 impacts/s ringing 0.6 ms, and a share w
#: of the power adds ~ w^2 times that -- more where the rings fall on the mounting resonance, which
#: amplifies them (measured: w = 1 % already gives kurtosis up to 10 at 12 kHz through a 3.5 kHz
#: resonance).  Recipes randomize the share (e.g. 0–0.3) so that impulsiveness alone is no fault.
DEFAULT_IMPACT_SHARE = PARAMETERS["background_impact_share"].default
#: Default mean rate of the aperiodic impacts [1/s] (Poisson times).
DEFAULT_IMPACT_RATE = PARAMETERS["background_impact_rate"].default
#: The other background shape defaults, from the parameter table (one value per fact).
_BG = {k: PARAMETERS[f"background_{k}"].default for k in ("slope", "low_cut", "comb_share", "comb_jitter",
                                                            "periodic_share", "periodic_order")}


def background_options(sc) -> dict:
    """The Scenario's ``background_*`` shape parameters as :func:`rig_background` keywords."""
    return dict(impact_share=sc.background_impact_share, impact_rate=sc.background_impact_rate,
                harmonic_share=sc.background_harmonic_share, tone_share=sc.background_tone_share,
                slope=sc.background_slope, low_cut=sc.background_low_cut, comb_share=sc.background_comb_share,
                periodic_share=sc.background_periodic_share, periodic_order=sc.background_periodic_order,
                comb_jitter=sc.background_comb_jitter)


def background_shares(rng: np.random.Generator, impact_share: float, harmonic_share=None, tone_share=None):
    """Power shares of (shaft harmonics, coloured noise, tones, impacts), summing to 1.

    Given shares are kept (normalised if they add up to more than 1); the power left over goes to
    the components not given, split by a Dirichlet(2, 2, 1) draw (harmonics, noise, tones).  The
    draw is always made, so the random stream does not depend on which shares are given.
    """
    split = rng.dirichlet([2.0, 2.0, 1.0])
    given = {0: harmonic_share, 2: tone_share, 3: impact_share}
    given = {k: float(v) for k, v in given.items() if v is not None}
    total = sum(given.values())
    if total > 1.0:
        given = {k: v / total for k, v in given.items()}
        total = 1.0
    free = [k for k in range(3) if k not in given]  # noise (1) is always free unless shares fill 1
    w = np.zeros(4)
    for k, v in given.items():
        w[k] = v
    rest = 1.0 - total
    if free and rest > 0:
        s = sum(split[k] for k in free)
        for k in free:
            w[k] = rest * split[k] / s
    return w


#: Block length of :func:`sines` (samples).
SINE_BLOCK = 1024


def sine(f: float, phase: float, n: int, fs: float) -> np.ndarray:
    """sin(2 pi f k / fs + phase), k = 0..n-1: :func:`sines` of one component."""
    return sines([f], [phase], [1.0], n, fs)


def sines(freqs, phases, amps, n: int, fs: float, out=None) -> np.ndarray:
    """``out`` (zeros if None) + sum_i amps[i] sin(2 pi freqs[i] k / fs + phases[i]), k = 0..n-1,
    as Im(e^{i (w B b + phase)} e^{i w j}) for k = B b + j: two short tables of complex exponentials
    per component and one product per sample instead of a sine per sample, summed in one numba
    pass per component (:func:`faultgen.core.signals.add_sine_tables`) without an array per
    sinusoid; equal to np.sin to rounding (the argument w k is formed in float64 either way)."""
    out = np.zeros(n) if out is None else out
    freqs, phases = np.asarray(freqs, float), np.asarray(phases, float)
    if freqs.size == 0 or n == 0:
        return out
    w = 2 * math.pi * freqs / fs
    blocks = -(-n // SINE_BLOCK)
    inner = np.exp(1j * w[:, None] * np.arange(SINE_BLOCK))
    outer = np.exp(1j * (w[:, None] * SINE_BLOCK * np.arange(blocks) + phases[:, None]))
    return add_sine_tables(out, np.asarray(amps, float), np.ascontiguousarray(outer.real),
                           np.ascontiguousarray(outer.imag), np.ascontiguousarray(inner.real),
                           np.ascontiguousarray(inner.imag))


def rig_background(n: int, fs: float, rpm: float, rms: float, rng: np.random.Generator,
                   harmonics: int = 5, *, impact_share: float = DEFAULT_IMPACT_SHARE,
                   impact_rate: float = DEFAULT_IMPACT_RATE, harmonic_share=None, tone_share=None,
                   slope: float = _BG["slope"], low_cut: float = _BG["low_cut"],
                   comb_share: float = _BG["comb_share"], comb_jitter: float = _BG["comb_jitter"],
                   periodic_share: float = _BG["periodic_share"], periodic_order: float = _BG["periodic_order"],
                   avoid_orders=()) -> np.ndarray:
    """Other rig components at the sensor, total RMS = ``rms`` [m/s^2], as four power shares
    (:func:`background_shares`):

    * shaft harmonics 1..k x (random amplitudes ~1/k and phases: imbalance, misalignment);
    * coloured noise (PSD ~ f^-slope, none below ``low_cut``), amplitude-modulated at the shaft
      rate (random depth 0..0.6);
    * 1–4 tones at random frequencies (electrical, fans, gears of other components);
    * aperiodic impacts (Poisson times at ``impact_rate`` per second, each ringing one random
      resonance at 5–20 % of fs, damping 2–10 %), with ``impact_share`` of the power: impulsiveness
      that is *not* at a bearing frequency.  The default share keeps a healthy machine near
      Gaussian (:data:`DEFAULT_IMPACT_SHARE`);
    * optionally (``comb_share`` > 0, taken first, the four above share the rest) a comb of shaft
      orders 6x and up (:func:`shaft_comb`, lines ``comb_jitter`` wide), the line spectrum of a real
      machine's periodic forcing;
    * optionally (``periodic_share`` > 0, taken before the comb) a **fault elsewhere**
      (:func:`periodic_impacts`): a periodic impact train at ``periodic_order`` x the shaft rate
      (0 = drawn by :func:`elsewhere_order`, away from ``avoid_orders``, the monitored bearing's own
      lines), another bearing's or a gear's damage that passes through the structure to this
      sensor.  The monitored bearing stays healthy: impulsiveness and envelope lines at a rate that is
      not this bearing's are not its fault.
    """
    if rms <= 0:
        return np.zeros(n)
    fr = rpm / 60

    def unit(x):
        sd = np.std(x)
        return x / sd if sd > 0 else x

    orders = [k for k in range(1, harmonics + 1) if k * fr < fs / 2]
    amp_phase = [(rng.rayleigh(1.0 / k), rng.uniform(0, 2 * math.pi)) for k in orders]  # amplitude, then phase
    h = sines([k * fr for k in orders], [p for _, p in amp_phase], [a for a, _ in amp_phase], n, fs)
    depth = rng.uniform(0.0, 0.6)
    noise = pink_noise(n, fs, rng, slope=slope, low_cut=low_cut)
    noise = noise * sines([fr], [rng.uniform(0, 2 * math.pi)], [depth], n, fs, out=np.ones(n))
    tone_fap = [(rng.uniform(20.0, 0.45 * fs), rng.rayleigh(1.0), rng.uniform(0, 2 * math.pi))
                for _ in range(int(rng.integers(1, 5)))]  # frequency, amplitude, phase
    tones = sines([f for f, _, _ in tone_fap], [p for _, _, p in tone_fap], [a for _, a, _ in tone_fap], n, fs)
    impacts = np.zeros(n)
    k_imp = rng.poisson(impact_rate * n / fs)
    if k_imp:
        impacts[rng.integers(0, n, k_imp)] = rng.standard_normal(k_imp)
        f_ring = rng.uniform(0.05, 0.2) * fs  # below the output Nyquist at the default 2x internal grid
        zeta = rng.uniform(0.02, 0.1)
        impacts = sensor_resonance(impacts, fs, f_ring, zeta)
    shares = background_shares(rng, impact_share, harmonic_share, tone_share)
    parts = [h, noise, tones, impacts]
    if comb_share > 0:  # drawn last: without a comb the random stream is the one of before
        shares = np.append((1.0 - min(comb_share, 1.0)) * shares, min(comb_share, 1.0))
        parts.append(shaft_comb(n, fs, fr, rng, slope=slope, jitter=comb_jitter))
    if periodic_share > 0:  # drawn after the comb, so recordings without it keep their stream
        order = periodic_order if periodic_order > 0 else elsewhere_order(rng, avoid_orders)
        shares = np.append((1.0 - min(periodic_share, 1.0)) * shares, min(periodic_share, 1.0))
        parts.append(periodic_impacts(n, fs, order * fr, rng, mod_rate=fr))
    x = sum(math.sqrt(w) * unit(c) for w, c in zip(shares, parts))
    return rms * unit(x)


#: Range of the fault-elsewhere impact rate [shaft orders]: the characteristic orders of common
#: rolling bearings (FTF ~0.4, BSF ~2-3, BPFO ~3-5, BPFI ~5-8 for 8-16 balls) and 2x of those.
ELSEWHERE_ORDERS = (0.35, 12.0)
#: Relative distance kept from every avoided order and its harmonics 1-3 (slip + the 2 % line search).
ELSEWHERE_GAP = 0.05


def elsewhere_order(rng: np.random.Generator, avoid_orders=(), gap: float = ELSEWHERE_GAP) -> float:
    """A rate [shaft orders], log-uniform in :data:`ELSEWHERE_ORDERS`, at least ``gap`` (relative)
    away from every ``h x o`` and ``o / h`` (h = 1..3) of ``avoid_orders``, so a fault elsewhere never
    sits on a line of the monitored bearing (rejection sampling; after 1000 tries the last draw)."""
    lo, hi = math.log(ELSEWHERE_ORDERS[0]), math.log(ELSEWHERE_ORDERS[1])
    lines = [h * o for o in avoid_orders for h in (1, 2, 3)] + [o / h for o in avoid_orders for h in (2, 3)]
    r = math.exp(rng.uniform(lo, hi))
    for _ in range(1000):
        if all(abs(r - l) > gap * l for l in lines if l > 0):
            break
        r = math.exp(rng.uniform(lo, hi))
    return r


def periodic_impacts(n: int, fs: float, rate: float, rng: np.random.Generator, mod_rate: float = 0.0) -> np.ndarray:
    """Unit-RMS train of impacts every 1/``rate`` s (random start, 1 % timing jitter like slip,
    random amplitudes 1 +- 0.3), amplitude-modulated at a random depth 0-1 at ``mod_rate`` [Hz]
    (the shaft rate in :func:`rig_background`: a damaged bearing or gear elsewhere on the machine
    meets its load zone, or a rotating load, once per shaft turn; 0 = no modulation), each ringing
    one random structural resonance at 5-20 % of fs with damping 2-10 %."""
    x = np.zeros(n)
    if rate <= 0:
        return x
    period = fs / rate
    t = rng.uniform(0, period) + period * np.arange(int(n / period) + 2)
    t = t + rng.normal(0.0, 0.01 * period, t.size)
    t = t[(t >= 0) & (t < n)]
    amp = 1.0 + 0.3 * rng.standard_normal(t.size)
    depth, phase = rng.uniform(0.0, 1.0), rng.uniform(0, 2 * math.pi)
    if mod_rate > 0:
        amp = amp * (1.0 + depth * np.cos(2 * math.pi * mod_rate * t / fs + phase))
    np.add.at(x, t.astype(int), amp)
    x = sensor_resonance(x, fs, rng.uniform(0.05, 0.2) * fs, rng.uniform(0.02, 0.1))
    sd = np.std(x)
    return x / sd if sd > 0 else x


#: Lowest shaft order of the comb (orders 1-5 are the ``harmonics`` component).
COMB_FIRST_ORDER = 6


def shaft_comb(n: int, fs: float, fr: float, rng: np.random.Generator, slope: float = 1.0,
               jitter: float = 0.0) -> np.ndarray:
    """Unit-RMS comb of shaft orders 6, 7, ... up to the Nyquist: the rig's periodic forcing at
    high shaft orders (motor slots and poles, couplings, fan blades), with Rayleigh amplitudes of
    mean-square ~ f^-slope (the same envelope as the broadband background: one forcing spectrum,
    periodic and random parts) and random phases.  Each line sits on the nearest FFT bin of the
    n-sample record (at most fs / 2n off).

    ``jitter`` > 0: each line is instead a narrow-band random process of the same power, spread
    uniformly over ``f_k (1 ± jitter)`` (at least its own bin) with independent complex Gaussian
    bins: lines of different sources (electrical, fans, couplings) and the speed wander of a real
    drive do not keep one phase relation over the record, so their products in the envelope do not
    line up at exact shaft orders.  ``jitter = 0`` is the exactly periodic comb (same random stream
    as without the argument)."""
    spec = np.zeros(n // 2 + 1, complex)
    k = np.arange(COMB_FIRST_ORDER, int(0.5 * fs / fr) + 1) if fr > 0 else np.arange(0)
    if k.size == 0:
        return np.zeros(n)
    f = k * fr
    amp = rng.rayleigh(1.0, k.size) * f ** (-0.5 * slope)
    phase = rng.uniform(0, 2 * np.pi, k.size)
    bins = np.clip(np.rint(f * n / fs).astype(int), 1, n // 2)
    if jitter > 0:  # drawn after the exact comb's draws
        var, covered = _comb_bin_power(bins, np.maximum(np.rint(jitter * f * n / fs).astype(int), 0), amp ** 2,
                                       n // 2)
        b = np.flatnonzero(covered)
        g = (rng.standard_normal(b.size) + 1j * rng.standard_normal(b.size)) / math.sqrt(2.0)
        spec[b] = np.sqrt(var[b]) * g
    else:
        np.add.at(spec, bins, amp * np.exp(1j * phase))
    x = np.fft.irfft(spec, n)
    sd = np.std(x)
    return x / sd if sd > 0 else x


def _comb_bin_power(bins, half, power, last):
    """Mean-square per FFT bin of lines at ``bins`` (1..``last``), line l spread evenly over the
    ``2 half_l + 1`` bins ``bins_l - half_l .. bins_l + half_l`` with total ``power_l``; a line's
    bins beyond 1 or ``last`` fall on that edge bin.  Returns (power per bin 0..last, bin is
    covered).  Where lines overlap their independent complex Gaussian bins add up to one complex
    Gaussian of the summed power, so :func:`shaft_comb` draws one per covered bin: O(n + lines),
    not one per (line, bin)."""
    dens = power / (2 * half + 1)
    lo, hi = bins - half, bins + half
    lo_c, hi_c = np.maximum(lo, 1), np.minimum(hi, last)
    d = np.zeros(last + 2)
    np.add.at(d, lo_c, dens)
    np.add.at(d, hi_c + 1, -dens)
    var = np.maximum(np.cumsum(d[:-1]), 0.0)
    cnt = np.zeros(last + 2, dtype=np.int64)
    np.add.at(cnt, lo_c, 1)
    np.add.at(cnt, hi_c + 1, -1)
    covered = np.cumsum(cnt[:-1]) > 0
    var[1] += float(np.sum(np.maximum(1 - lo, 0) * dens))
    var[last] += float(np.sum(np.maximum(hi - last, 0) * dens))
    var[~covered] = 0.0
    return var, covered


def quantize(x: np.ndarray, bits: int, headroom: float = 1.25) -> np.ndarray:
    """ADC quantisation with ``bits`` over a full scale of ``headroom`` x max|x| (0 bits = off)."""
    if bits <= 0:
        return x
    fsr = headroom * float(np.max(np.abs(x))) or 1.0
    q = 2 * fsr / 2 ** bits
    return np.round(x / q) * q


#: Samples of the recorded signal taken beyond each end of a segment before resampling (per unit of
#: the down factor), so that the resampling filter's edge transients fall outside the kept samples.
SEGMENT_MARGIN = 64


def recorded_segment(values: np.ndarray, fs_recorded: float, n: int, fs: float, offset: float) -> np.ndarray:
    """``n`` samples at ``fs`` [Hz] of a recorded signal ``values`` (at ``fs_recorded``), its mean
    removed.  The segment starts ``offset`` x the free room (the recording less the segment and the
    resampling margins) into the recording; it is resampled by a polyphase Kaiser FIR
    (:func:`faultgen.core.signals.resample_poly`, zero ends, the ratio fs / fs_recorded) from its own samples and
    :data:`SEGMENT_MARGIN` x down more at each end, so that no filter edge reaches a kept sample.  It
    never wraps round (a join could look like an impact): a recording too short is a ValueError."""
    from fractions import Fraction

    values = np.asarray(values, dtype=np.float64)
    ratio = Fraction(fs / fs_recorded).limit_denominator(1000)
    up, down = ratio.numerator, ratio.denominator
    need = -(-n * down // up)  # recorded samples that cover the segment
    margin = 0 if (up, down) == (1, 1) else SEGMENT_MARGIN * down
    room = values.size - need - 2 * margin
    if room < 0:
        raise ValueError(f"the recorded signal holds {values.size / fs_recorded:.3f} s, a segment "
                         f"needs {(need + 2 * margin) / fs_recorded:.3f} s")
    if not 0.0 <= offset <= 1.0:
        raise ValueError(f"segment offset {offset} must lie in [0, 1]")
    start = margin + int(offset * room)
    if margin == 0:
        seg = values[start:start + n]
    else:
        y = resample_poly(values[start - margin:start + need + margin], up, down, pad="zero")
        first = margin * up // down  # = SEGMENT_MARGIN * up: the segment's first sample, exactly
        seg = y[first:first + n]
    return seg - seg.mean()
