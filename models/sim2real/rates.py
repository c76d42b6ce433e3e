"""Sampling rates of real recordings: one common band per source, then the model's rate, audited.

The CWRU healthy record 97 is sampled at 48 kHz and the fault records at 12 kHz.  Two things keep
the rate from leaking into the classes:

1. **Common band** — :func:`harmonize_rates` resamples the rows of one source to that source's
   lowest rate (``common_fs="min"``: 12 kHz for CWRU), so every CWRU record carries the same analog
   band (0–6 kHz).  Resampling 97 straight to a 20 kHz model would keep its 6–10 kHz content, a band
   the 12 kHz fault records do not have at all.
2. **Model rate** — :func:`models.windows.make_windows` then resamples every row to the model's
   rate (polyphase, :func:`models.windows.resample`).  :func:`audit_rates` recomputes, per
   recording, the number of windows that rate path must produce and raises if a model received a
   count that does not match (a row that was not resampled, or resampled from a wrong rate).
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from faultgen.errors import FaultgenError

from ..data import FREQ_COLUMNS, META_COLUMNS, RowBatch
from ..windows import WindowSpec, rate_ratio, resample


# -- rates ----------------------------------------------------------------------------------------------
def harmonize_rates(rows, common_fs="min") -> list[dict]:
    """Rows resampled to one rate per source (``common_fs='min'``: the source's lowest rate;
    a number: that rate for every row; None: unchanged).  Each returned row (a shallow copy) has
    ``fs`` = the new rate and ``fs_file`` = the file's rate."""
    out = []
    lowest = {}
    for r in rows:
        src = r.get("dataset", r.get("source"))
        lowest[src] = min(lowest.get(src, math.inf), float(r["fs"]))
    for r in rows:
        src = r.get("dataset", r.get("source"))
        fs_file = float(r.get("fs_file", r["fs"]))
        if common_fs is None:
            target = float(r["fs"])
        elif common_fs == "min":
            target = lowest[src]
        else:
            target = float(common_fs)
        new = dict(r)
        new["fs_file"] = fs_file
        if target != float(r["fs"]):
            new["accel"] = resample(r["accel"], float(r["fs"]), target)
            new["fs"] = target
            new["duration"] = new["accel"].size / target
        out.append(new)
    return out


def rows_to_batch(rows) -> RowBatch:
    """A :class:`models.data.RowBatch` of the ``accel`` channel of row dicts (as read_files makes)."""
    cols = tuple(META_COLUMNS) + tuple(c for c in FREQ_COLUMNS if c not in META_COLUMNS)
    meta = pd.DataFrame([{c: r.get(c) for c in cols} for r in rows])
    meta["recording_id"] = meta["recording_id"].astype(str)
    meta["label"] = pd.to_numeric(meta["label"], errors="coerce").fillna(-1).astype(int)
    for c in ("fs", "rpm", *FREQ_COLUMNS, "ball_diameter", "pitch_diameter", "contact_angle",
              "defect_width", "snr_db", "n_balls", "duration", "seed"):
        meta[c] = pd.to_numeric(meta[c], errors="coerce").astype(float)
    return RowBatch(meta, [np.asarray(r["accel"], dtype=np.float32) for r in rows], "accel")


def expected_windows(n: int, fs_in: float, spec: WindowSpec) -> int:
    """Windows of ``spec`` that ``n`` samples at ``fs_in`` give after resampling to ``spec.fs``."""
    if fs_in != spec.fs:
        up, down = rate_ratio(fs_in, spec.fs)
        n = -(-n * up // down)  # resample_poly output length: ceil(n * up / down)
    return 0 if n < spec.window else 1 + (n - spec.window) // spec.hop


def audit_rates(rows, windows, spec: WindowSpec) -> list[dict]:
    """Check that every recording reached the model at ``spec.fs`` through the expected resampling.

    Recomputes the window count each row must give after resampling from its own ``fs`` to
    ``spec.fs`` and compares it with ``windows.recordings['n_windows']``; raises FaultgenError on the
    first mismatch or when ``windows`` were cut at another rate.  Returns one entry per recording
    (fs_file, fs_common, fs_model, resampling ratio, n_windows)."""
    if windows.spec.fs != spec.fs or windows.spec.window != spec.window:
        raise FaultgenError(f"windows at {windows.spec.fs:g} Hz / {windows.spec.window} samples reached a "
                            f"model expecting {spec.fs:g} Hz / {spec.window}")
    got = dict(zip(windows.recordings["recording_id"], windows.recordings["n_windows"]))
    out = []
    for r in rows:
        rid = r["recording_id"]
        if rid not in got:
            continue
        fs_in = float(r["fs"])
        want = expected_windows(int(np.asarray(r["accel"]).size), fs_in, spec)
        if int(got[rid]) != want:
            raise FaultgenError(f"rate audit: {rid} gave {got[rid]} windows at {spec.fs:g} Hz, but "
                                f"{want} are expected after resampling from {fs_in:g} Hz: the model "
                                "would see a wrongly resampled (mixed-rate) recording")
        up, down = (1, 1) if fs_in == spec.fs else rate_ratio(fs_in, spec.fs)
        out.append({"recording_id": rid, "fs_file": float(r.get("fs_file", fs_in)), "fs_common": fs_in,
                    "fs_model": float(spec.fs), "resample": f"{up}/{down}", "n_windows": int(got[rid])})
    return out
