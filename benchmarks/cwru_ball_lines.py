"""Diagnosis (not a tuning target): the ball-spot lines of the squared envelope spectrum, real CWRU dev
recordings beside their simulated counterparts (:mod:`cwru_counterpart`'s scenarios, ``PHYSICS`` and
chain).

For each named 12 kHz drive-end fault file: the signal (the recording's first ``SIM_DURATION`` seconds,
the simulation's length, so both spectra have the same resolution) band-passed to :data:`BAND` (the housing pair
and the mounting resonance, where the fault energy lies: ``cwru_band_power``), its squared envelope's
spectrum (Hann window, the whole signal), and the height [dB] over the median of 5-500 Hz of the
largest bin within +-1 Hz of each line: the cage rate FTF, the shaft rate, BSF (the odd line: one
contact per spin revolution stronger than the other), 2 x BSF (both contacts alike), 2 x BSF -+ FTF
(the load zone's modulation) and 3 x BSF. One Markdown table.

    .venv/bin/python benchmarks/cwru_ball_lines.py 222 224 118 [--set KEY=VALUE ...]
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import scipy.signal as ssig

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cwru_counterpart as cc  # noqa: E402
from faultgen.physics.bearing import get_bearing  # noqa: E402
from faultgen.physics.simulate import simulate  # noqa: E402

FS = 12000.0
#: Band [Hz] of the envelope.
BAND = (2000.0, 4500.0)
LINES = ("FTF", "shaft", "BSF", "2BSF", "2BSF-FTF", "2BSF+FTF", "3BSF")


def line_heights(x, fs, freqs):
    """{line: height [dB] over the median of 5-500 Hz} of the squared envelope of ``x`` in :data:`BAND`;
    ``freqs`` = {'ftf', 'shaft', 'bsf'} [Hz]."""
    b, a = ssig.butter(4, [BAND[0] / (fs / 2), BAND[1] / (fs / 2)], "band")
    e = np.abs(ssig.hilbert(ssig.filtfilt(b, a, np.asarray(x, float) - np.mean(x)))) ** 2
    e -= e.mean()
    s = np.abs(np.fft.rfft(e * np.hanning(e.size))) ** 2
    f = np.fft.rfftfreq(e.size, 1 / fs)
    med = np.median(s[(f > 5) & (f < 500)])
    ftf, fr, bsf = freqs["ftf"], freqs["shaft"], freqs["bsf"]
    at = dict(zip(LINES, (ftf, fr, bsf, 2 * bsf, 2 * bsf - ftf, 2 * bsf + ftf, 3 * bsf)))
    return {k: float(10 * np.log10(s[np.abs(f - v) <= 1.0].max() / med)) for k, v in at.items()}


def main(argv=None):
    study = cc.file_study("cwru_ball_lines", __doc__, argv, FS)
    if isinstance(study, int):
        return study
    files, over, _, by = study
    rows = ["| signal | " + " | ".join(f"{k} [dB]" for k in LINES) + " |", "|---" * (len(LINES) + 1) + "|"]
    for fn in files:
        c = {**by[fn], "fs": FS}
        x, rpm, src = cc._real(c, FS)
        x = x[: int(round(cc.SIM_DURATION * FS))]
        c["rpm"] = rpm if src == "file" else cc.NOMINAL_RPM
        fq = get_bearing(c["bearing"]).frequencies(c["rpm"])
        freqs = {"ftf": fq["ftf"], "shaft": c["rpm"] / 60.0, "bsf": fq["bsf"]}
        label = f"{c['fault']} {c['size_in']} in"
        for who, sig in ((f"real {fn} ({label})", x),
                         (f"sim {fn}", simulate(cc._scenario(c, cc.CHAIN, over)).channels["accel"])):
            h = line_heights(sig, FS, freqs)
            rows.append(f"| {who} | " + " | ".join(f"{h[k]:.1f}" for k in LINES) + " |")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
