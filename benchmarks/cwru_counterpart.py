"""Report (not a tuning target): simulated counterparts of the CWRU 12 kHz drive-end dev files.

For every CWRU file of ``$REALDATA/index.csv`` (default ../shared/realdata) whose fault kind the
simulator has, simulate the documented test: 6205-2RS drive-end bearing at the file's rpm, an EDM
spall of the documented diameter (as the spall width) and depth 0.011 in = 0.28 mm (CWRU's EDM
depth for the 0.007-0.021 in faults), outer-race spalls centred at 6:00 (the load zone), through a
CWRU-like measurement chain (:data:`CHAIN`, the values of the sim-to-real recipe's centre, or a
calibrated rig TOML given with ``--chain``).  The healthy counterpart is the same chain without a
spall at the healthy file's rpm.  Prints and writes (``--out``, Markdown) per file:
fault/healthy RMS ratio, kurtosis and envelope prominence [dB] of the fault's own lines, real vs
simulated.  Run: ``.venv/bin/python benchmarks/cwru_counterpart.py --out docs/cwru_counterpart.md``.
"""
from __future__ import annotations

import argparse
import csv
import math
import os
import sys
import tomllib
from pathlib import Path

import numpy as np
import scipy.signal as ssig

from faultgen.analysis.features import time_features
from faultgen.analysis.visibility import envelope_prominence_db, line_frequency
from faultgen.parameters import PARAMETERS, fault_names, from_key_value
from faultgen.physics.bearing import get_bearing
from faultgen.physics.scenario import Scenario
from faultgen.physics.simulate import simulate
from faultgen.realdata.importers import import_cwru

IN = 0.0254
EDM_DEPTH_M = 0.011 * IN
#: CWRU-like chain (recipe keys): housing 2 kg at 1.5 kHz, mounting resonance 3.5 kHz, background
#: 0.7 m/s^2 (the healthy DE RMS), 200 N radial load -- the centre of the sim2real ranges.
CHAIN = {"housing_mass": 2.0, "housing_frequency": 1500.0, "sensor_frequency": 3500.0, "sensor_damping": 0.05,
         "background_rms": 0.7, "accel_noise_rms": 0.05, "radial_load": 200.0, "clearance_um": 4.0}
INDEX_FAULT = {"normal": "healthy", "outer_race": "outer", "inner_race": "inner", "ball": "ball"}


def _scenario(fault, rpm, size_m, chain, seed):
    kw = {_by_key(k).name: from_key_value(_by_key(k), v) for k, v in chain.items()}
    kw.update(bearing="6205-2RS", rpm=rpm, fault=fault, fs=12000.0, duration=2.0, settle_time=0.1, seed=seed)
    if fault != "healthy":
        for kind in fault.split("+"):
            prefix = "" if kind == "outer" else f"{kind}_"
            kw[f"{prefix}defect_width"] = size_m
            kw[f"{prefix}defect_depth"] = EDM_DEPTH_M
        kw["defect_angle"] = 1.5 * math.pi  # 6:00, bottom of the race
    return Scenario(**{k: v for k, v in kw.items() if k in Scenario.field_names()})


def _by_key(key):
    return next(p for p in PARAMETERS.values() if p.key == key)


def _measures(x, fs, fault, rpm):
    x = np.asarray(x, float)
    fr = get_bearing("6205-2RS").frequencies(rpm)
    kind = fault.split("+")[0] if fault != "healthy" else "outer"
    return {"rms": float(np.std(x)), "kurtosis": float(time_features(x)["kurtosis"][0]),
            "prominence_db": envelope_prominence_db(x, fs, line_frequency(kind, fr))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--realdata", default=os.environ.get("REALDATA", "../shared/realdata"))
    ap.add_argument("--chain", default=None, help="calibrated rig TOML ([parameters] in recipe keys)")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    root = Path(a.realdata)
    if not (root / "index.csv").is_file():
        print(f"no {root}/index.csv: nothing to compare", file=sys.stderr)
        return 0
    chain = dict(CHAIN)
    if a.chain:
        chain.update(tomllib.loads(Path(a.chain).read_text())["parameters"])
    with open(root / "index.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["dataset"] == "CWRU"]
    known = set(fault_names())
    healthy = next(r for r in rows if r["fault"] == "normal")
    h_real = import_cwru(root / healthy["path"])
    x_h = ssig.resample_poly(np.asarray(h_real["accel"], float), 12000, int(h_real["fs"]))
    h_meas = _measures(x_h, 12000.0, "healthy", h_real["rpm"])
    h_sim = simulate(_scenario("healthy", h_real["rpm"], 0.0, chain, 0))
    hs_meas = _measures(h_sim.channels["accel"], 12000.0, "healthy", h_real["rpm"])
    lines = ["| file | fault | size [in] | rpm | RMS ratio real / sim | kurtosis real / sim | "
             "prominence [dB] real / sim |", "|---|---|---|---|---|---|---|",
             f"| {Path(healthy['path']).stem} | healthy | - | {h_real['rpm']:.0f} | 1 / 1 | "
             f"{h_meas['kurtosis']:.2f} / {hs_meas['kurtosis']:.2f} | {h_meas['prominence_db']:.1f} / "
             f"{hs_meas['prominence_db']:.1f} |"]
    skipped = []
    for r in rows:
        fault = INDEX_FAULT[r["fault"]]
        if fault == "healthy":
            continue
        if fault not in known:
            skipped.append(Path(r["path"]).stem)
            continue
        real = import_cwru(root / r["path"])
        size = float(r["fault_size_in"]) * IN
        m_real = _measures(real["accel"], real["fs"], fault, real["rpm"])
        sim = simulate(_scenario(fault, real["rpm"], size, chain, int(Path(r["path"]).stem)))
        m_sim = _measures(sim.channels["accel"], sim.fs, fault, real["rpm"])
        lines.append(f"| {Path(r['path']).stem} | {fault} | {r['fault_size_in']} | {real['rpm']:.0f} | "
                     f"{m_real['rms'] / h_meas['rms']:.1f} / {m_sim['rms'] / hs_meas['rms']:.1f} | "
                     f"{m_real['kurtosis']:.1f} / {m_sim['kurtosis']:.1f} | "
                     f"{m_real['prominence_db']:.1f} / {m_sim['prominence_db']:.1f} |")
        print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    if skipped:
        text += f"\nNot simulated (fault kind not in the physics): {', '.join(skipped)}\n"
    print(text)
    if a.out:
        Path(a.out).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
