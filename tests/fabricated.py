"""FABRICATED multi-class rows for the plumbing tests (not the simulator: its inner-race and ball
faults land later).

Each signal is white noise plus a decaying 3 kHz resonance struck at the fault's characteristic
frequency, in faultgen's row schema (``accel`` channel, m/s^2):

* ``healthy``: noise only;
* ``outer``: impacts at BPFO, constant amplitude;
* ``inner``: impacts at BPFI, amplitude-modulated at the shaft speed (load zone);
* ``ball``: impacts at 2×BSF, amplitude-modulated at the cage frequency FTF;
* a combined fault (``inner+outer``): the impact trains of its kinds added.

6205 geometry (9 balls, d = 7.94 mm, D = 39.04 mm, α = 0), 1500–2100 rpm, 20 kHz.  The classes
differ only by the timing of the impacts, which is what the classical diagnoser reads; they make
no claim about how a real or simulated inner-race / ball fault looks.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from faultgen.io.parquet import write_rows

FS = 20000.0
CLASSES = ["healthy", "outer", "inner", "ball"]
N_BALLS, D_BALL, D_PITCH = 9, 7.94e-3, 39.04e-3


def orders():
    g = D_BALL / D_PITCH
    return {"bpfo": N_BALLS / 2 * (1 - g), "bpfi": N_BALLS / 2 * (1 + g),
            "bsf": D_PITCH / (2 * D_BALL) * (1 - g * g), "ftf": (1 - g) / 2}


def signal(fault: str, rpm: float, seconds: float, rng, fs: float = FS, amp: float = 3.0,
           ring_hz: dict | None = None) -> np.ndarray:
    """Noise plus the impact train of each kind of ``fault`` (a combined fault such as
    ``inner+outer`` adds the trains of its kinds); ``ring_hz`` gives a kind its own resonance
    (default 3 kHz for every kind)."""
    n = int(fs * seconds)
    t = np.arange(n) / fs
    x = rng.normal(0.0, 1.0, n)
    if fault == "healthy":
        return x.astype(np.float32)
    fr = rpm / 60.0
    o = orders()
    ring_t = t[: int(0.004 * fs)]
    for kind in fault.split("+"):
        ring = np.exp(-1500.0 * ring_t) * np.sin(2 * np.pi * (ring_hz or {}).get(kind, 3000.0) * ring_t)
        rate, mod = {"outer": (o["bpfo"] * fr, None), "inner": (o["bpfi"] * fr, fr),
                     "ball": (2 * o["bsf"] * fr, o["ftf"] * fr)}[kind]
        phase = rng.uniform(0, 2 * np.pi)
        for t0 in np.arange(rng.uniform(0, 1 / rate), seconds, 1.0 / rate):
            a = amp * (1.0 if mod is None else 0.5 * (1 + np.cos(2 * np.pi * mod * t0 + phase)))
            i = int(t0 * fs)
            seg = ring[: n - i]
            x[i:i + seg.size] += a * seg
    return x.astype(np.float32)


def row(rid: str, fault: str, rpm: float, seconds: float, rng) -> dict:
    o = orders()
    fr = rpm / 60.0
    x = signal(fault, rpm, seconds, rng)
    return {"recording_id": rid, "source": "fabricated", "fault": fault,
            "label": {"healthy": 0, "outer": 1}.get(fault, -1), "fs": FS, "rpm": rpm,
            "duration": x.size / FS, "n_balls": N_BALLS, "ball_diameter": D_BALL, "pitch_diameter": D_PITCH,
            "contact_angle": 0.0, "bpfo_hz": o["bpfo"] * fr, "bpfi_hz": o["bpfi"] * fr, "bsf_hz": o["bsf"] * fr,
            "ftf_hz": o["ftf"] * fr, "snr_db": 10.0, "defect_width": 0.0 if fault == "healthy" else 1e-3,
            "seed": 0, "accel": x}


def build(root, per_class=(("train", 4), ("validation", 2), ("test", 2)), classes=CLASSES, seconds=0.6,
          seed=0, window=4096, manifest_classes=True) -> Path:
    """Dataset folder (manifest with ``classes`` + one shard per split), recordings per class and split."""
    root = Path(root)
    rng = np.random.default_rng(seed)
    for split, n in per_class:
        rows = [row(f"fab-{split}-{c}-{i}", c, float(rng.uniform(1500, 2100)), seconds, rng)
                for i in range(n) for c in classes]
        write_rows(rows, root / "data" / f"{split}-00000-of-00001.parquet")
    man = {"channels": ["accel"], "window": window, "hop": window // 2, "fs": FS}
    if manifest_classes:
        man["classes"] = list(classes)
    (root / "manifest.json").write_text(json.dumps(man))
    return root
