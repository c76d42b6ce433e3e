"""The envelope-line heights of benchmarks/cwru_ball_lines.py against ringing impulse trains of known
structure: two equal impacts per spin revolution (2 x BSF only), alternating strengths (the odd BSF line
as well), and a train modulated at the cage rate (FTF and the 2 x BSF -+ FTF sidebands)."""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import cwru_ball_lines as cbl  # noqa: E402

FS = 12000.0
FREQS = {"ftf": 12.0, "shaft": 30.0, "bsf": 75.0}  # 2 x BSF = 150 Hz: 80 samples per half spin


def _train(second=1.0, cage_depth=0.0):
    """Impacts ringing at 3 kHz (1 ms decay) every half spin, every second one of size ``second``,
    all modulated by 1 + cage_depth cos(2 pi FTF t), in unit white noise."""
    rng = np.random.default_rng(5)
    n = int(2 * FS)
    t = np.arange(n) / FS
    x = 0.3 * rng.standard_normal(n)
    ring = np.exp(-np.arange(60) / FS / 1e-3) * np.sin(2 * np.pi * 3000.0 * np.arange(60) / FS)
    for i, s in enumerate(range(10, n - 60, 80)):
        amp = (1.0 if i % 2 == 0 else second) * (1 + cage_depth * np.cos(2 * np.pi * FREQS["ftf"] * t[s]))
        x[s:s + 60] += amp * ring
    return x


def test_equal_contacts_give_2bsf_and_no_odd_line():
    h = cbl.line_heights(_train(), FS, FREQS)
    assert h["2BSF"] > 20.0
    assert h["BSF"] < 10.0 and h["3BSF"] < 10.0  # the largest of 5 noise bins (~5 dB over the median): no odd line


def test_unequal_contacts_give_the_odd_line():
    h = cbl.line_heights(_train(second=0.3), FS, FREQS)
    assert h["BSF"] > 20.0 and h["3BSF"] > 20.0 and h["2BSF"] > 20.0


def test_cage_modulation_gives_ftf_and_its_sidebands():
    flat, mod = (cbl.line_heights(_train(cage_depth=c), FS, FREQS) for c in (0.0, 0.8))
    assert mod["FTF"] > 15.0 > flat["FTF"] + 6.0
    assert min(mod["2BSF-FTF"], mod["2BSF+FTF"]) > max(flat["2BSF-FTF"], flat["2BSF+FTF"]) + 10.0
