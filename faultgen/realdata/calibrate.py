"""Fit the measurement chain and rig background to ONE healthy recording of a target machine.

``faultgen calibrate HEALTHY.parquet --bearing NAME --rpm R --out rig.toml`` (or ``--geometry
N,BALL_MM,PITCH_MM,CONTACT_DEG`` for a bearing not in the catalog) writes a TOML fragment
whose ``[parameters]`` table (recipe keys) a recipe includes with ``calibration = "rig.toml"`` in
its ``[dataset]`` table.  Only a healthy recording may be used (the project's protocol: real fault
recordings never inform training, selection or thresholds); the fit refuses any other.

Model of the recorded healthy signal (the simulator's chain, :mod:`faultgen.physics.sensors`), as a
one-sided power spectral density S(f):

    S(f) = A f^-alpha |H(f; f_n, zeta)|^2  [f >= f_cut]  +  lines  +  N

* ``A f^-alpha`` -- the broadband rig background before the mounting resonance
  (``background_slope`` = alpha, ``background_low_cut`` = f_cut), which dominates a healthy machine;
* ``|H|^2 = (1 + (2 zeta r)^2) / ((1 - r^2)^2 + (2 zeta r)^2)``, r = f / f_n -- the base-excited SDOF
  mounting/structural resonance (``sensor_frequency``, ``sensor_damping``);
* lines -- shaft harmonics 1-5x (``background_harmonic_share``) and every other narrow line, taken
  as the comb of higher shaft orders that a real machine's periodic forcing makes
  (``background_comb_share``, :func:`faultgen.physics.sensors.shaft_comb`), both referred back
  through |H|^2 to the input of the resonance (the simulator cannot put single tones where the
  recording has them; a comb of hundreds of lines passes the resonance with its mean gain, so the
  level is stable from seed to seed; ``background_tone_share`` is set to 0);
* N -- the white sensor-noise floor (``accel_noise_rms``).

Method
------
1. Welch PSD (Hann, 50 % overlap, ~6 Hz resolution); a running median over ~+-45 Hz gives the
   line-free broadband part S_s (the median ignores narrow lines); a bin is a line where
   S > 4 S_s.
2. Shape: non-linear least squares (soft-L1, so a secondary resonance does not pull the fit) of
   the log10 band powers in 1/3-octave bands over [1.5 x shaft rate, 0.8 x Nyquist] of the spectrum
   (harmonics 1-5x removed, lines kept: the shape distributes the power as the recording does),
   started from each of the three dominant peaks of f S: the peak frequency, and its half-power
   bandwidth (zeta = (f_2 - f_1) / (2 f_n)), 0.03 and 0.1 as starting dampings; the lowest cost wins.
3. Low cut (the real sensor's or structure's high-pass): fitted with the shape, as a smooth
   24th-order high-pass 1 / (1 + (f_c / f)^24) standing in for the simulator's brick wall; no cut
   when f_c is below 1.2 x the band's lower edge.
4. Levels: broadband input variance = line-free output power (S_s minus the floor) divided by the
   mean power gain of an f^-alpha input generated up to the simulator's internal Nyquist
   (decimation removes what lies above fs / 2); shaft-harmonic power = (S - S_s) summed over each
   line 1-5x, divided by |H|^2 there; comb power = the other lines' power divided by the comb's
   mean gain; noise rms = sqrt(N q fs / 2) (the simulator adds it on its q-times oversampled grid).
5. Check by simulation: the chain alone (background -> resonance -> noise -> decimation, the
   simulator's own functions) is run for several seeds; ``background_rms`` is rescaled so the mean
   output variance matches the recording's (minus the noise), and the impact share is raised from
   0 by bisection only when the recording is more impulsive (kurtosis) than the calibrated chain.

Not identifiable from a healthy recording, so not written: the transmission gain ``accel_gain``
and the housing (``housing_mass``, ``housing_frequency``) shape only the bearing's own vibration,
which in a healthy machine is hidden below the background (CWRU-like chain: 0.054 of 0.7 m/s^2 RMS,
0.6 % of the power); the recipe keeps its own ranges for them.  The impact rate is not separable
from the impact share by kurtosis alone and keeps its default.
"""
from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from faultgen.errors import FaultgenError, ParameterError, check_span
from faultgen.io.parquet import atomic_write
from faultgen.parameters import PARAMETERS, from_key_value

#: Welch resolution aimed at [Hz]: resolves shaft harmonics from 300 rpm (5 Hz) and the narrowest
#: resonance the fit reports (zeta 0.005 at 1 kHz: half-power bandwidth 10 Hz).
PSD_RESOLUTION = 6.0
#: ... and at least this many bins per shaft-rate spacing (a Hann line is ~4 bins wide).
LINE_RESOLUTION = 12
#: Half-width of the running median that separates narrow lines from the broadband part [Hz].
MEDIAN_HALF_WIDTH = 45.0
#: Fit band: from this many shaft orders (the harmonics 1-5x are replaced by the broadband part)
#: to this fraction of Nyquist (below the recorder's anti-alias roll-off).
FIT_LOW_ORDERS, FIT_HIGH_NYQUIST = 1.5, 0.8
#: Fit residuals: log10 of the band powers in fractional-octave bands.
FIT_BANDS_PER_OCTAVE = 3
#: A bin belongs to a narrow line when S exceeds the broadband part by this factor.
LINE_FACTOR = 4.0
#: Order of the smooth high-pass that stands in for the low cut in the fit; a fitted cut below
#: LOW_CUT_MIN x the fit band's lower edge is no cut.
HP_ORDER, LOW_CUT_MIN = 24, 1.2
#: Seeds of the chain-only check simulations, and their length [s].
CHECK_SEEDS, CHECK_DURATION = 8, 1.0
#: Impact share raised only if the recording's kurtosis exceeds the chain's by this much (the per-seed
#: scatter of a healthy chain is about +-0.8; the bearing's own ball passes add some too).
KURTOSIS_MARGIN = 1.0
#: Shortest recording accepted: this many Welch segments.
MIN_SEGMENTS = 8


@dataclass
class Calibration:
    """Fitted chain (SI, per parameter) and diagnostics."""

    sensor_frequency: float
    sensor_damping: float
    background_rms: float
    background_slope: float
    background_low_cut: float
    background_harmonic_share: float
    background_tone_share: float
    background_comb_share: float
    background_impact_share: float
    accel_noise_rms: float
    fs: float                       # rate the levels are for (noise rms depends on it)
    info: dict = field(default_factory=dict)

    def parameters(self) -> dict:
        return {k: v for k, v in asdict(self).items() if k not in ("info", "fs")}


def h2(f, fn, zeta):
    """|H|^2 of the base-excited SDOF (absolute acceleration / base acceleration)."""
    r = np.asarray(f, float) / fn
    d = (2 * zeta * r) ** 2
    return (1 + d) / ((1 - r * r) ** 2 + d)


def welch_psd(x: np.ndarray, fs: float, fr: float | None = None):
    """Welch PSD at ~PSD_RESOLUTION, finer (fr / LINE_RESOLUTION) at low shaft speeds so that narrow
    lines of a comb at the shaft rate fill at most a third of the bins (the running median then sees
    the broadband part between them); at least ~MIN_SEGMENTS segments."""
    res = PSD_RESOLUTION if not fr else min(PSD_RESOLUTION, fr / LINE_RESOLUTION)
    nper = int(2 ** math.ceil(math.log2(fs / res)))
    nper = min(nper, 2 * x.size // (MIN_SEGMENTS + 1))
    nper = int(2 ** math.floor(math.log2(max(nper, 64))))
    from scipy.signal import welch

    f, p = welch(x - x.mean(), fs=fs, nperseg=nper, window="hann")
    return f, p


def _running_median(p, f):
    from scipy.ndimage import median_filter

    df = f[1] - f[0]
    size = max(3, 2 * int(round(MEDIAN_HALF_WIDTH / df)) + 1)
    return median_filter(p, size=size, mode="nearest")


def _internal_q(fn: float, fs: float) -> int:
    from faultgen.physics.simulate import OVERSAMPLE

    return max(OVERSAMPLE, math.ceil(3.0 * fn / fs)) if fn > 0 else OVERSAMPLE


def _power_integral(alpha, lo, hi):
    """integral of max(f, 1)^-alpha from lo to hi (the simulator's noise is flat below 1 Hz)."""
    tot = 0.0
    if lo < 1.0:
        tot += min(hi, 1.0) - lo
        lo = 1.0
    if hi > lo:
        tot += math.log(hi / lo) if abs(alpha - 1) < 1e-9 else (hi ** (1 - alpha) - lo ** (1 - alpha)) / (1 - alpha)
    return tot


def _model(theta, f):
    """A f^-alpha |H|^2 HP + N; HP = 1 / (1 + (f_c / f)^HP_ORDER), a smooth stand-in for the
    simulator's brick-wall low cut."""
    log_a, alpha, log_fn, log_z, log_n, log_fc = theta
    hp = 1.0 / (1.0 + (10 ** log_fc / f) ** HP_ORDER)
    return 10 ** log_a * f ** -alpha * h2(f, 10 ** log_fn, 10 ** log_z) * hp + 10 ** log_n


def _half_power_zeta(f, flat, k):
    half = flat[k] / 2
    i = k
    while i > 0 and flat[i] > half:
        i -= 1
    j = k
    while j < flat.size - 1 and flat[j] > half:
        j += 1
    return float(np.clip((f[j] - f[i]) / (2 * f[k]), 0.003, 0.4))


def fit_spectrum(f, ps, fs, fr):
    """Least-squares fit of the spectral shape (see module doc).  Returns (theta, band, diagnostics)."""
    from scipy.optimize import least_squares
    from scipy.signal import find_peaks

    band = (f >= max(FIT_LOW_ORDERS * fr, 4 * (f[1] - f[0]))) & (f <= FIT_HIGH_NYQUIST * fs / 2) & (ps > 0)
    if band.sum() < 20:
        raise FaultgenError("calibrate: too few frequency bins in the fit band; the recording is too short or fs too low")
    fb, pb = f[band], ps[band]
    pbs = _octave_smooth(f, ps)[band]  # for the starting values and the report
    # residuals: log band powers in 1/3-octave bands (every octave weighs the same; lines count
    # with their power, so the fitted shape distributes the energy over frequency as the recording)
    edges = fb[0] * 2 ** (np.arange(0, math.log2(fb[-1] / fb[0]) * FIT_BANDS_PER_OCTAVE + 1) / FIT_BANDS_PER_OCTAVE)
    which = np.clip(np.searchsorted(edges, fb, side="right") - 1, 0, None)
    keep = np.bincount(which, minlength=edges.size) > 0
    d_band = np.bincount(which, weights=pb, minlength=edges.size)[keep]
    lp = np.log10(d_band)

    def resid(th):
        m = np.bincount(which, weights=_model(th, fb), minlength=edges.size)[keep]
        return np.log10(m) - lp
    flat = pbs * fb  # whitened for a pink-ish input
    peaks, prop = find_peaks(np.log10(flat), prominence=0.1)
    if peaks.size == 0:
        peaks = np.array([int(np.argmax(flat))])
    order = peaks[np.argsort(-flat[peaks])][:3]
    n0 = float(np.percentile(pbs[fb > 0.6 * fs / 2], 10)) if np.any(fb > 0.6 * fs / 2) else float(pbs.min())
    # reported: total-variation distance between the model's and the recording's octave-band power
    # fractions (the quantity the simulated rig must reproduce)
    octave = np.clip(np.floor(np.log2(fb / fb[0])).astype(int), 0, None)
    d_oct = np.bincount(octave, weights=pb)
    d_oct = d_oct / d_oct.sum()

    def tv(th):
        m = np.bincount(octave, weights=_model(th, fb), minlength=d_oct.size)
        return 0.5 * float(np.abs(m / m.sum() - d_oct).sum())

    best, best_tv = None, np.inf
    lo = [-30, -3.0, math.log10(fb[0]), math.log10(0.002), -30, math.log10(fb[0] / 4)]
    hi = [10, 3.0, math.log10(0.95 * fs / 2), math.log10(0.5), 10, math.log10(fb[-1] / 4)]
    for k in order:
        fn0 = float(fb[k])
        for z0 in sorted({_half_power_zeta(fb, flat, k), 0.03, 0.1}):
            for fc0 in (fb[0] / 2, min(4 * fb[0], fn0 / 4)):
                f_ref = fb[max(0, np.searchsorted(fb, fn0 / 3) - 1)]
                a0 = float(np.interp(f_ref, fb, pbs)) * f_ref / h2(f_ref, fn0, z0)
                th0 = np.clip([math.log10(max(a0, 1e-30)), 1.0, math.log10(fn0), math.log10(z0),
                               math.log10(max(n0 / 3, 1e-30)), math.log10(fc0)],
                              np.array(lo) + 1e-9, np.array(hi) - 1e-9)
                res = least_squares(resid, th0, bounds=(lo, hi), loss="soft_l1", f_scale=0.1)
                if best is None or res.cost < best.cost:
                    best = res
    theta = best.x
    best_tv = tv(theta)
    ratio = pbs / _model(theta, fb)
    # secondary resonances, for the report: peaks of the data above the fitted model
    sec, _ = find_peaks(np.log10(ratio), prominence=0.3)
    sec = sec[np.argsort(-ratio[sec])][:3]
    diag = {"fit_rms_log10": float(np.sqrt(np.mean(best.fun ** 2))), "fit_octave_tv": best_tv,
            "fit_band_hz": [float(fb[0]), float(fb[-1])],
            "start_peaks_hz": [float(fb[k]) for k in order],
            "other_peaks_hz": [float(fb[k]) for k in sec],
            "other_peaks_excess": [float(ratio[k]) for k in sec]}
    return theta, band, diag


def _octave_smooth(f, p, frac: float = 1 / 6):
    """Mean of p over [f 2^-frac/2, f 2^frac/2] at every f (power-preserving smoothing)."""
    c = np.concatenate([[0.0], np.cumsum(p)])
    lo = np.searchsorted(f, f * 2 ** (-frac / 2), side="left")
    hi = np.searchsorted(f, f * 2 ** (frac / 2), side="right")
    hi = np.maximum(hi, lo + 1)
    return (c[hi] - c[lo]) / (hi - lo)


def _line_power(f, p, ps, mask):
    df = f[1] - f[0]
    return float(np.sum(np.maximum(p[mask] - ps[mask], 0.0)) * df)


def chain_only(cal: "Calibration", rpm: float, fs: float, seed: int, duration: float = CHECK_DURATION,
               impact_share=None) -> np.ndarray:
    """The calibrated chain without the bearing: background -> resonance -> noise -> decimation,
    with the simulator's own functions (as in ``faultgen.physics.simulate.simulate``)."""
    from faultgen.physics import sensors
    from faultgen.physics.simulate import decimate

    q = _internal_q(cal.sensor_frequency, fs)
    fs_int = q * fs
    n = int(round(duration * fs_int))
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0xACC]))
    a = sensors.rig_background(n, fs_int, rpm, cal.background_rms, rng,
                               impact_share=cal.background_impact_share if impact_share is None else impact_share,
                               harmonic_share=cal.background_harmonic_share, tone_share=cal.background_tone_share,
                               slope=cal.background_slope, low_cut=cal.background_low_cut,
                               comb_share=cal.background_comb_share)
    a = sensors.sensor_resonance(a, fs_int, cal.sensor_frequency, cal.sensor_damping)
    a = a + cal.accel_noise_rms * rng.standard_normal(n)
    return decimate(a, q)


def kurtosis(x) -> float:
    x = np.asarray(x, float) - np.mean(x)
    return float(np.mean(x ** 4) / np.mean(x ** 2) ** 2)


def fit_chain(x, fs: float, rpm: float, bearing: str | None = None, target_fs: float | None = None) -> Calibration:
    """Fit the chain to a healthy signal ``x`` [m/s^2] sampled at ``fs`` (see the module doc).

    ``target_fs`` is the sampling rate the calibrated recipe will simulate at (default ``fs``): the
    noise rms and the internal grid depend on it; the spectral fit itself uses the recording.
    """
    x = np.asarray(x, float)
    target_fs = float(fs if target_fs is None else target_fs)
    fr = rpm / 60.0
    f, p = welch_psd(x, fs, fr)
    ps = _running_median(p, f)
    df = f[1] - f[0]
    harm = np.zeros(f.size, bool)
    for k in range(1, 6):
        harm |= np.abs(f - k * fr) <= max(2.5 * df, 0.005 * k * fr)
    # spectral shape: all content but the shaft harmonics 1-5x, power-averaged over 1/6 octave
    p_nh = np.where(harm, ps, p)
    theta, band, diag = fit_spectrum(f, p_nh, fs, fr)
    log_a, alpha, log_fn, log_z, log_n, log_fc = theta
    # low cut (the sensor's or structure's high-pass), when the fitted one lies inside the band
    low_cut = float(10 ** log_fc) if 10 ** log_fc > LOW_CUT_MIN * f[band][0] else 0.0
    fn, zeta, n_floor = 10 ** log_fn, 10 ** log_z, 10 ** log_n
    fn = min(fn, 0.49 * target_fs * _internal_q(fn, target_fs))
    # lines: shaft harmonics 1-5x, then every other narrow line (not the bearing's own lines)
    g = h2(f, fn, zeta)
    p_h = 0.0
    for k in range(1, 6):
        m = np.abs(f - k * fr) <= max(2.5 * df, 0.005 * k * fr)
        p_h += _line_power(f, p, ps, m) / float(h2(k * fr, fn, zeta))
    own = np.zeros(f.size, bool)
    if bearing:
        from faultgen.realdata.importers import _resolve_bearing

        for name, hz in _resolve_bearing(bearing).frequencies(rpm).items():
            if name in ("bpfo", "bpfi", "bsf", "ftf"):
                for k in range(1, 4):
                    own |= np.abs(f - k * hz) <= 2.5 * df
    lines = (p > LINE_FACTOR * ps) & ~harm & ~own & (f >= max(20.0, low_cut)) & (f <= FIT_HIGH_NYQUIST * fs / 2)
    # every other narrow line is the comb of high shaft orders (sensors.shaft_comb): refer its power
    # back to the input through the comb's mean power gain (envelope f^-alpha, |H|^2, 0 above fs/2)
    q = _internal_q(fn, target_fs)
    p_lines = _line_power(f, p, ps, lines)
    from faultgen.physics.sensors import COMB_FIRST_ORDER

    f_c = np.arange(COMB_FIRST_ORDER, int(0.5 * q * target_fs / fr) + 1) * fr
    w_c = f_c ** -alpha
    comb_gain = float(np.sum(w_c * np.where(f_c < target_fs / 2, h2(f_c, fn, zeta), 0.0)) / np.sum(w_c))
    p_c = p_lines / comb_gain
    # broadband input variance, on the internal grid of the target simulation: the line-free part
    # of the recording (above the noise floor) over the mean power gain of an f^-alpha input
    # (over the fit band only: the lowest bins are too coarse for a steep spectrum, the fitted shape
    # extrapolates it)
    inb = (f >= max(low_cut, f[band][0])) & (f <= FIT_HIGH_NYQUIST * fs / 2)
    p_bb_out = float(np.sum(np.maximum(ps[inb] - n_floor, 0.0)) * df)
    gain_bb = float(np.sum(f[inb] ** -alpha * g[inb]) * df) / _power_integral(alpha, low_cut, q * target_fs / 2)
    p_bb = p_bb_out / gain_bb
    total = p_bb + p_h + p_c
    cal = Calibration(sensor_frequency=fn, sensor_damping=zeta, background_rms=math.sqrt(total),
                      background_slope=float(alpha), background_low_cut=low_cut,
                      background_harmonic_share=p_h / (total - p_c), background_tone_share=0.0,
                      background_comb_share=p_c / total, background_impact_share=0.0,
                      accel_noise_rms=math.sqrt(n_floor * q * target_fs / 2), fs=target_fs)
    # check by simulation at the recording's rate: level, then impulsiveness
    var_x = float(np.var(x))
    noise_out = n_floor * fs / 2
    cal_rec = Calibration(**{**asdict(cal), "accel_noise_rms": math.sqrt(n_floor * _internal_q(fn, fs) * fs / 2),
                             "fs": fs})
    sims = [chain_only(cal_rec, rpm, fs, s) for s in range(CHECK_SEEDS)]
    v_sim = float(np.mean([np.var(s) for s in sims]))
    scale = math.sqrt(max(var_x - noise_out, 1e-30) / max(v_sim - noise_out, 1e-30))
    cal.background_rms *= scale
    cal_rec.background_rms *= scale
    k_x = kurtosis(x)

    def k_chain(share):
        return float(np.median([kurtosis(chain_only(cal_rec, rpm, fs, s, impact_share=share))
                                for s in range(CHECK_SEEDS)]))

    k0 = k_chain(0.0)
    share = 0.0
    if k_x > k0 + KURTOSIS_MARGIN:
        lo_s, hi_s = 0.0, 0.5
        for _ in range(12):
            mid = 0.5 * (lo_s + hi_s)
            if k_chain(mid) < k_x:
                lo_s = mid
            else:
                hi_s = mid
        share = 0.5 * (lo_s + hi_s)
    cal.background_impact_share = share
    cal.info = {"fs_recording_hz": fs, "rpm": rpm, "bearing": _bearing_text(bearing),
                "rms": math.sqrt(var_x), "kurtosis": k_x, "chain_kurtosis_without_impacts": k0,
                "noise_floor_psd": n_floor, "level_rescale": scale, **diag}
    return cal


def _bearing_text(bearing) -> str:
    """A catalog name as it is; a geometry (:class:`~faultgen.physics.bearing.Bearing`) as
    ``n_balls,ball_mm,pitch_mm,contact_deg`` (the ``--geometry`` text)."""
    if not bearing:
        return ""
    if isinstance(bearing, str):
        return bearing
    return (f"{bearing.n_balls},{bearing.ball_diameter * 1e3:g},{bearing.pitch_diameter * 1e3:g},"
            f"{math.degrees(bearing.contact_angle):g}")


def row_bearing(row: dict):
    """The bearing of an imported row: its catalog name, or (``custom``: an import with
    ``--geometry``) a :class:`~faultgen.physics.bearing.Bearing` of the row's geometry."""
    from faultgen.physics.bearing import CATALOG, Bearing

    name = row.get("bearing")
    if name in CATALOG or name is None:
        return name
    try:
        return Bearing(name="custom", n_balls=int(row["n_balls"]), ball_diameter=float(row["ball_diameter"]),
                       pitch_diameter=float(row["pitch_diameter"]),
                       contact_angle=float(row.get("contact_angle") or 0.0))
    except (KeyError, TypeError, ValueError):
        raise ParameterError("recording.bearing", name, "must be a catalog name, or the row must carry its "
                             "geometry (n_balls, ball_diameter, pitch_diameter): pass --bearing") from None


# -- file in, TOML out ------------------------------------------------------------------------------
def load_healthy(path, channel: str = "accel") -> dict:
    """The one healthy row of ``path``: a Parquet file (``faultgen import``) or a real-data folder
    whose ``index.csv`` lists exactly one healthy recording (:func:`faultgen.realdata.folder.import_realdata`);
    errors name the problem in one line."""
    from faultgen.io.parquet import read_rows

    path = Path(path)
    if path.is_dir():
        from faultgen.realdata.folder import import_realdata

        healthy = [r for r in import_realdata(path) if r.get("fault") == "healthy"]
        if len(healthy) != 1:
            raise ParameterError("recording.healthy_rows", [r["recording_id"] for r in healthy],
                                 f"must be exactly 1 healthy recording in {path} (one fit per recording: "
                                 "import the one to fit, or faultgen twin --healthy for several)")
        rows = healthy
    elif not path.is_file():
        raise ParameterError("recording", str(path), "must be an existing Parquet file (faultgen import ...)")
    else:
        try:
            rows = read_rows(path)
        except Exception as e:  # pyarrow raises several types for a non-Parquet file
            raise ParameterError("recording", str(path), f"must be a Parquet file ({type(e).__name__})") from None
    if len(rows) != 1:
        raise ParameterError("recording.rows", len(rows), "must be exactly 1 (one healthy recording)")
    row = rows[0]
    fault = row.get("fault")
    if fault != "healthy":
        raise ParameterError("recording.fault", fault,
                             "must be 'healthy': only healthy recordings may calibrate a machine")
    x = row.get(channel)
    if x is None:
        raise ParameterError("recording.channel", channel, "must be a signal column of the row (e.g. accel)")
    x = np.asarray(x, float)
    if not np.all(np.isfinite(x)) or x.size < 16 or np.std(x) == 0:
        raise ParameterError(f"recording.{channel}", f"{x.size} samples",
                             "must be finite, non-constant, and hold at least 16 samples")
    return row


#: First line of every fragment :func:`format_toml` writes (how an existing ``--out`` is recognised
#: as faultgen's own, :func:`faultgen.io.paths.check_output`).
TOML_HEADER = "# Measurement chain and rig background fitted to ONE healthy recording by `faultgen calibrate`"


def check_calibration_output(out, recording, overwrite: bool = False):
    """:func:`faultgen.io.paths.check_output` for the fragment ``out`` of ``recording``: before any work."""
    from faultgen.io.paths import check_output, starts_with

    return check_output(out, inputs=(recording,), overwrite=overwrite, owned=starts_with(TOML_HEADER))


def format_toml(cal: Calibration, spread: float = 0.1, source: str = "", background: dict | None = None) -> str:
    """The TOML fragment: [calibration] (information) and [parameters] (recipe keys).

    Positive levels become uniform ranges of +-``spread`` (relative) around the fitted value, the
    slope +-``spread`` (absolute); shares and the low cut stay fixed; spread 0 gives plain values.
    ``background``: ``{"recording": path relative to the fragment, "span": [lo, hi], "share": p}``:
    a share p of the recordings take a segment of the recording's span as their rig background
    (``recorded_background_gain`` 1, at a uniform ``recorded_background_offset``), the others the
    fitted synthetic one.
    """
    def num(v):
        return f"{v:.6g}" if isinstance(v, float) else str(v)

    def rng(v, absolute=False):
        if spread == 0 or v == 0:
            return num(float(v))
        lo, hi = (v - spread, v + spread) if absolute else (v * (1 - spread), v * (1 + spread))
        return f'{{ dist = "uniform", low = {num(float(lo))}, high = {num(float(hi))} }}'

    fixed = {"background_low_cut", "background_harmonic_share", "background_tone_share", "background_comb_share",
             "background_impact_share"}
    lines = [TOML_HEADER,
             f"# ({source}).  Include it from a recipe: [dataset] calibration = \"<this file>\".",
             f"# Levels are for fs = {cal.fs:g} Hz (accel_noise_rms depends on the sampling rate).",
             "# Not fitted (not identifiable from a healthy recording): accel_gain, housing_mass, housing_frequency.",
             "[calibration]", f'source = "{source}"', f"fs = {num(float(cal.fs))}"]
    for k, v in cal.info.items():
        if isinstance(v, str):
            lines.append(f'{k} = "{v}"')
        elif isinstance(v, list):
            lines.append(f"{k} = [{', '.join(num(float(x)) for x in v)}]")
        else:
            lines.append(f"{k} = {num(float(v))}")
    for k, v in cal.parameters().items():
        lines.append(f"fitted_{k} = {num(float(v))}")
    if background:
        lo, hi = background["span"]
        lines += [f'background_recording = "{background["recording"]}"',
                  f"background_span = [{num(float(lo))}, {num(float(hi))}]"]
    lines += ["", "[parameters]"]
    for k, v in cal.parameters().items():
        p = PARAMETERS[k]
        val = float(v) / p.to_si
        from_key_value(p, val, f"parameters.{p.key}")  # the fitted value is a valid recipe value
        if k in fixed:
            lines.append(f"{p.key} = {num(val)}")
        else:
            lines.append(f"{p.key} = {rng(val, absolute=(k == 'background_slope'))}")
    if background:
        share = float(background["share"])
        lines += ["# a share of the recordings take a segment of the recording itself as their rig background",
                  f'recorded_background_gain = {{ dist = "choice", values = [0.0, 1.0], '
                  f"weights = [{num(1.0 - share)}, {num(share)}] }}",
                  'recorded_background_offset = { dist = "uniform", low = 0.0, high = 1.0 }']
    return "\n".join(lines) + "\n"


def calibrate(path, out, bearing=None, rpm: float | None = None, fs: float | None = None,
              spread: float = 0.1, channel: str = "accel", background_share: float = 0.0,
              background_span=(0.0, 1.0), overwrite: bool = False) -> Calibration:
    """Fit the chain to the healthy recording in ``path`` and write the TOML fragment ``out``
    atomically (nothing is written on error).  ``bearing``: a catalog name or a
    :class:`~faultgen.physics.bearing.Bearing` (``--geometry``); None: the row's.
    ``background_share`` > 0: that share of a calibrated recipe's recordings take segments of ``background_span`` (fractions of this recording) as their
    rig background (:func:`format_toml`; the fragment names the recording relative to itself).
    ``out`` is checked first (:func:`check_calibration_output`; ``overwrite`` replaces a file that
    faultgen did not write)."""
    check_calibration_output(out, path, overwrite)
    if isinstance(spread, bool) or not isinstance(spread, (int, float)) or not 0.0 <= spread <= 0.5:
        raise ParameterError("spread", spread, "must be a number in [0, 0.5]")
    if isinstance(background_share, bool) or not isinstance(background_share, (int, float)) \
            or not 0.0 <= background_share <= 1.0:
        raise ParameterError("background_share", background_share, "must be a number in [0, 1]")
    span = check_span("background_span", background_span)
    row = load_healthy(path, channel)
    if background_share > 0 and channel != "accel":
        raise ParameterError("channel", channel, "must be accel with background_share > 0 (the recorded background is accel)")
    if background_share > 0 and Path(path).is_dir():
        raise ParameterError("background_share", background_share, "must be 0 for a folder: the recorded "
                             "background is a one-row Parquet (faultgen import the healthy recording)")
    bearing = bearing if bearing is not None else row_bearing(row)
    if isinstance(bearing, str) or bearing is None:  # a catalog name; a Bearing is a --geometry
        bearing = from_key_value(PARAMETERS["bearing"], bearing, "bearing")
    rpm = rpm if rpm is not None else row.get("rpm")
    if rpm is None:
        raise ParameterError("rpm", None, f"is required (the row has none): {PARAMETERS['rpm'].describe_range()}")
    rpm = from_key_value(PARAMETERS["rpm"], rpm, "rpm")
    fs_rec = from_key_value(PARAMETERS["fs"], row.get("fs"), "recording.fs")
    fs = fs_rec if fs is None else from_key_value(PARAMETERS["fs"], fs, "fs")
    from faultgen.dataset.recipe import check_fs_for_bearing

    check_fs_for_bearing(fs, bearing, rpm, "fs")  # the calibrated recipe's own rule, before the fit
    x = np.asarray(row[channel], float)
    if x.size < MIN_SEGMENTS * 64 or x.size / fs_rec < MIN_SEGMENTS * 0.5 * 60 / rpm:
        raise ParameterError(f"recording.{channel}", f"{x.size / fs_rec:.3g} s",
                             f"must be at least {max(MIN_SEGMENTS * 64 / fs_rec, MIN_SEGMENTS * 0.5 * 60 / rpm):.3g} s long")
    cal = fit_chain(x, fs_rec, rpm, bearing, target_fs=fs)
    if cal.sensor_frequency >= 0.5 * _internal_q(cal.sensor_frequency, fs) * fs:
        raise ParameterError("fs", fs, f"is too low for the fitted resonance {cal.sensor_frequency:.0f} Hz")
    out = Path(out)
    background = None
    if background_share > 0:
        rel = Path(os.path.relpath(Path(path).resolve(), out.parent.resolve())).as_posix()
        background = {"recording": rel, "span": span, "share": background_share}
    text = format_toml(cal, spread, source=f"{row.get('recording_id', Path(path).name)}, {Path(path).name}",
                       background=background)
    def write(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
    atomic_write(out, write)  # no partial file, 0666 & ~umask
    return cal


def cmd_calibrate(a):
    import json

    from faultgen.cli_data import _import_bearing  # --bearing NAME or --geometry (not both), as import

    cal = calibrate(a.recording, a.out, bearing=_import_bearing(a), rpm=a.rpm, fs=a.fs, spread=a.spread,
                    channel=a.channel, background_share=a.background_share, background_span=a.background_span,
                    overwrite=a.overwrite)
    print(json.dumps({**{k: round(v, 6) for k, v in cal.parameters().items()}, "fs": cal.fs,
                      "rms": round(cal.info["rms"], 6), "kurtosis": round(cal.info["kurtosis"], 3),
                      "out": str(a.out)}))


def _fractions(text: str):
    """'0,0.5' -> (0.0, 0.5); argparse reports a bad value in one line."""
    import argparse

    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} must be two numbers START,STOP") from None
    if len(vals) != 2:
        raise argparse.ArgumentTypeError(f"{text!r} must be two numbers START,STOP")
    return vals


def register(sub):
    from faultgen.cli import add_overwrite_flag

    s = sub.add_parser("calibrate", help="fit the measurement chain + background to ONE healthy recording",
                       description="Fit the mounting resonance (frequency, damping), the rig background "
                                   "(level, spectral slope, low cut, shaft-harmonic / tone / impact shares) and "
                                   "the sensor-noise floor to one healthy recording (a one-row Parquet from "
                                   "'faultgen import'), and write a TOML fragment with a [parameters] table "
                                   "that a recipe includes with [dataset] calibration = \"rig.toml\".")
    s.add_argument("recording", help="one-row Parquet of a HEALTHY recording (faultgen import ...), or a folder "
                                     "whose index.csv lists exactly one healthy recording")
    s.add_argument("--bearing", default=None,
                   help="bearing under the sensor (catalog name; default: the row's, or its geometry)")
    s.add_argument("--geometry", default=None, metavar="N,BALL_MM,PITCH_MM,CONTACT_DEG",
                   help="bearing geometry instead of --bearing, e.g. 9,7.94,39.04,0 (as faultgen import)")
    s.add_argument("--rpm", type=float, default=None, help="shaft speed [rev/min] (default: the row's)")
    s.add_argument("--fs", type=float, default=None,
                   help="sampling rate the calibrated recipe simulates at [Hz] (default: the recording's)")
    s.add_argument("--spread", type=float, default=0.1,
                   help="relative half-width of the uniform ranges around the fitted values (0 = fixed; default 0.1)")
    s.add_argument("--channel", default="accel", help="signal column (default accel)")
    s.add_argument("--background-share", type=float, default=0.0, metavar="P",
                   help="share of the calibrated recipe's recordings whose rig background is a segment of this "
                        "recording itself instead of the fitted synthetic one (default 0)")
    s.add_argument("--background-span", type=_fractions, default=(0.0, 1.0), metavar="START,STOP",
                   help="fractions of the recording those segments come from (default 0,1; keep the rest "
                        "out to test on it)")
    s.add_argument("--out", required=True, metavar="RIG.toml")
    add_overwrite_flag(s)
    s.set_defaults(func=cmd_calibrate)
