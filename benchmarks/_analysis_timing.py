"""Worker of bench_analysis.py: wall seconds of the real-data evaluation's analysis hot spots on the
tree first on PYTHONPATH; prints one JSON line (timings and a digest of every output).

    _analysis_timing.py N_WINDOWS N_RECORDINGS [N_TIME_WINDOWS]

* ``kurtogram_s``: :func:`faultgen.analysis.kurtogram.fast_kurtogram` of ``N_WINDOWS`` windows of
  8192 samples at 12 kHz (noise with a resonance-filtered impact train, seeded), as every envelope
  feature, family input and diagnoser window takes it;
* ``bootstrap_s``: :func:`models.sim2real.scoring.score_groups` (bootstrap intervals of balanced
  accuracy and macro-F1 per group) of ``N_RECORDINGS`` fabricated 4-class recordings;
* ``time_features_s``: :func:`faultgen.analysis.features.time_features` of ``N_TIME_WINDOWS``
  (default 8000) float32 windows of 4096 samples, as `faultgen train` takes them for every feature
  model (a 2 000-recording binary dataset has 16 000 such windows).
"""
import hashlib
import json
import sys
import time

import numpy as np
from scipy.signal import lfilter

from faultgen.analysis.features import time_features
from faultgen.analysis.kurtogram import fast_kurtogram
from models.sim2real.scoring import score_groups

n_windows, n_rec = int(sys.argv[1]), int(sys.argv[2])
n_time = int(sys.argv[3]) if len(sys.argv) > 3 else 8000
rng = np.random.default_rng(7)
fs, n = 12000.0, 8192
X = rng.standard_normal((n_windows, n))
imp = np.zeros(n)
imp[::110] = 8.0
r, f0 = 0.995, 3000.0 / fs
X += lfilter([1.0], [1.0, -2 * r * np.cos(2 * np.pi * f0), r * r], imp)[None, :] * rng.random((n_windows, 1))

t0 = time.perf_counter()
out = [fast_kurtogram(x, fs, min_bandwidth_hz=400.0) for x in X]
kurtogram_s = time.perf_counter() - t0
h = hashlib.sha256()
for kmap, fc, bw in out:
    h.update(np.ascontiguousarray(kmap).tobytes())
    h.update(np.array([fc, bw]).tobytes())

classes = ["healthy", "outer", "inner", "ball"]
y = rng.integers(0, 4, n_rec)
yhat = np.where(rng.random(n_rec) < 0.6, y, rng.integers(0, 4, n_rec))
recs = [{"recording_id": f"r{i}", "fault": classes[k], "fault_size_in": [0.007, 0.014, 0.021][i % 3] if k else 0.0,
         "fault_position": "6:00" if k == 1 else None, "load_hp": i % 4, "dataset": "CWRU" if i % 5 else "MFPT",
         "channel": "DE" if i % 2 else "FE", "fault_elsewhere": None} for i, k in enumerate(y)]
t0 = time.perf_counter()
groups = score_groups(recs, y, yhat, classes)
bootstrap_s = time.perf_counter() - t0
T = (rng.standard_normal((n_time, 4096)) * rng.uniform(0.1, 3.0, (n_time, 1))).astype(np.float32)
t0 = time.perf_counter()
tf = time_features(T)
time_features_s = time.perf_counter() - t0
ht = hashlib.sha256()
for k in sorted(tf):
    ht.update(np.ascontiguousarray(tf[k]).tobytes())
print(json.dumps({"kurtogram_s": kurtogram_s, "bootstrap_s": bootstrap_s, "groups": len(groups),
                  "time_features_s": time_features_s, "time_features_sha256": ht.hexdigest(),
                  "kurtogram_sha256": h.hexdigest(),
                  "bootstrap_sha256": hashlib.sha256(json.dumps(groups, sort_keys=True).encode()).hexdigest()}))
