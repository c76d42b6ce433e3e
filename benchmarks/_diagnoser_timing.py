"""Worker of bench_diagnoser.py: wall seconds of the three consumers of the untrained expert's family
scores on the tree first on PYTHONPATH, as a 4-class real-data evaluation runs them on one window
stack; prints one JSON line (the timing and a digest of every output).

    _diagnoser_timing.py N_WINDOWS

``N_WINDOWS`` windows of 8192 samples at 12 kHz (noise, a third with a resonance-filtered BPFO
impact train, seeded), the 6205's frequencies at 1797 rpm: the expert features of the feature
models (:func:`models.diagnoser.family_scores` of every window, defaults), then the probabilities of
two diagnosers with the default settings (a trained envelope diagnoser's and the untrained expert's
fixed thresholds) on the packed windows.
"""
import hashlib
import json
import sys
import time

import numpy as np
from scipy.signal import lfilter

from models.diagnoser import FREQ_COLUMNS, ClassicalDiagnoser, family_scores, pack

n_windows = int(sys.argv[1])
rng = np.random.default_rng(11)
fs, n = 12000.0, 8192
freqs = {"rpm": 1797.0, "bpfo_hz": 107.36, "bpfi_hz": 162.19, "bsf_hz": 70.58, "ftf_hz": 11.93}
X = rng.standard_normal((n_windows, n)).astype(np.float32)
imp = np.zeros(n)
imp[np.round(np.arange(0, n, fs / freqs["bpfo_hz"])).astype(int)] = 6.0
r, f0 = 0.99, 3000.0 / fs
ring = lfilter([1.0], [1.0, -2 * r * np.cos(2 * np.pi * f0), r * r], imp)
X[::3] += ring.astype(np.float32)[None, :]
fams = ("outer", "inner", "ball")
packed = pack(X, np.full(n_windows, freqs["rpm"]), np.tile([freqs[c] for c in FREQ_COLUMNS[1:]], (n_windows, 1)))
classes = ["healthy", *fams]

t0 = time.perf_counter()
expert_features = np.array([[family_scores(x, fs, freqs, fams)[f] for f in fams] for x in X])
envelope = ClassicalDiagnoser(fs=fs).set_fixed(classes, {"outer": 4.0, "inner": 3.5, "ball": 3.0})
expert = ClassicalDiagnoser(fs=fs).set_fixed(classes, {f: 5.0 for f in fams})
p_envelope, p_expert = envelope.predict_proba(packed), expert.predict_proba(packed)
diagnoser_s = time.perf_counter() - t0
h = hashlib.sha256()
for a in (expert_features, p_envelope, p_expert):
    h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
print(json.dumps({"diagnoser_s": diagnoser_s, "sha256": h.hexdigest()}))
