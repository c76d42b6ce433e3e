"""Report (not a tuning target): simulated counterparts of every CWRU dev file, beside the recording.

For every row of ``$REALDATA/index.csv`` (default ../shared/realdata) the documented CWRU test is
simulated through a CWRU-like measurement chain (:data:`CHAIN`, the centre of the sim-to-real
recipe's ranges, or a calibrated rig TOML given with ``--chain``) and compared with the recording:

* bearing: the faulty bearing (``faulty_bearing`` of the index): drive end -> 6205-2RS on the DE
  channel, fan end -> 6203-2RS on the FE channel (the FE accelerometer sits at 12:00 on the
  fan-end housing as the DE one does on the drive end, so the same chain is used);
* speed: the file's ``X<nnn>RPM`` (3001 and 3005 have none: the nominal 1797 rev/min);
* spall: an EDM notch of the documented diameter (as the notch width along the race, or across the
  ball) and depth 0.011 in = 0.28 mm (CWRU's EDM depth);
* position of an outer-race spall: the documented clock position on the housing, in the project's
  angle convention (from +x counter-clockwise, y up, gravity along -y; :data:`CLOCK_ANGLE`):
  6:00 = 270 deg (the load zone), 12:00 = 90 deg, 3:00 = 0 deg (the rig is symmetric about the
  vertical under gravity, so 3:00 and 9:00 differ only by the sense of rotation);
* sampling rate: the recording's (12 kHz, 48 kHz for 135);
* healthy counterpart: the same chain without a spall, per (channel, sampling rate): 97's DE
  channel resampled to 12 kHz, at its own 48 kHz, and its FE channel resampled to 12 kHz, each
  against a simulated healthy recording at that rate with that bearing.

Per file (real / simulated): the fault/healthy RMS ratio, the kurtosis, and the envelope
prominence [dB] of the fault's own lines (:func:`faultgen.analysis.visibility.envelope_prominence_db`:
BPFO, BPFI or 2 x BSF, harmonics 1-3).  A cell matches when the simulated value is within 2x of
the real one (ratio in [1/2, 2]; prominence within 6 dB).  The summary counts every fault cell;
197-200 (0.014 in outer, not diagnosable in the recordings: Smith & Randall 2015) are counted and
also listed apart.  The MFPT file of the index is a different rig with no healthy recording and no
documented spall size: listed, not simulated, not counted.

Writes a Markdown table (``--out``, default docs/cwru_counterpart.md) and a figure (``--figure``,
default docs/figures/cwru_counterpart.png: the real and the simulated squared-envelope spectra side
by side for one file per fault kind).  ``--set KEY=VALUE`` (recipe keys, repeatable) changes the
scenario of every simulated recording (a physics option to measure), ``--json`` writes the numbers.
Without the realdata folder it prints a message and exits 0.

Run: ``.venv/bin/python benchmarks/cwru_counterpart.py`` (``make bench``).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import scipy.signal as ssig

from faultgen.analysis.features import envelope_spectrum, time_features
from faultgen.analysis.visibility import N_HARMONICS, envelope_prominence_db, line_frequency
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
#: Clock position on the housing -> defect_angle [rad] (from +x counter-clockwise, y up).
CLOCK_ANGLE = {"6:00": 1.5 * math.pi, "12:00": 0.5 * math.pi, "3:00": 0.0}
#: Bearing and channel of the faulty bearing (index.csv ``faulty_bearing``).
SENSOR = {"drive_end": ("DE", "6205-2RS"), "fan_end": ("FE", "6203-2RS")}
NOMINAL_RPM = 1797.0
#: Not diagnosable in the recordings (Smith & Randall 2015): counted, and listed apart.
NOT_DIAGNOSABLE = {"197", "198", "199", "200"}
#: One file per fault kind for the figure.
FIGURE_FILES = {"outer": "130", "inner": "105", "ball": "222"}
SIM_DURATION = 2.0
#: Physics options of the report's configuration (recipe keys), each adopted by the rule of
#: docs/decisions/0282 (``--baseline``: none of them): 0286 the ball spot's wandering spin axis, as
#: 0303 has it: the spot's pit at an offset uniform in [-r, r] across the track per spin revolution
#: (ball_spot_offset = isotropic, in place of 0286's 0/1 gate ball_off_track = 0.5);
#: 0288 CWRU's documented load, gravity only (the model rotor's weight + 20 N: a 2 hp motor's rotor
#: of 5-7 kg), and a wave-spring axial preload of 125 N (SKF's F = k d, k = 0.005 kN/mm, d = 25 mm);
#: 0289 a housing cross stiffness of 0.2 x its direct stiffness (principal axes not aligned with
#: gravity: stiffnesses 2:3 at 45 deg, or 1:2 tilted 18 deg); 0293 the housing pair at the healthy
#: 97's structural resonances (housing_frequency 3 kHz in place of the chain's 1.5 kHz: assembled pair
#: 2.65 / 3.23 kHz, 97's 2.69 / 3.25 kHz; benchmarks/cwru_housing_modes.py); 0296 CWRU's EDM faults as
#: circular pits of the documented diameter, narrower than the Hertz contact ellipse (2a ~ 1 mm at the
#: preload's ball load), which unload their ball only partly (defect_shape = pit).
PHYSICS = {"ball_spot_offset": "isotropic", "radial_load": 20.0, "axial_preload": 125.0, "housing_coupling": 0.2,
           "housing_frequency": 3000.0, "defect_shape": "pit"}
#: The chain fitted to the healthy 97 on each channel (faultgen calibrate's fit) in place of the
#: recipe centre's mounting resonance and background (docs/decisions/0287).
CALIBRATE = False
MEASURES = ("rms_ratio", "kurtosis", "prominence_db")


def _by_key(key):
    return next(p for p in PARAMETERS.values() if p.key == key)


#: SKF catalogue bore d and width B [m] of the report's bearings, for ``inner_ring_mass = catalog``
#: (each bearing's inner ring on the shaft: :meth:`faultgen.physics.bearing.Bearing.inner_ring_mass`).
RING_SECTION = {"6205-2RS": (0.025, 0.015), "6203-2RS": (0.017, 0.012)}


def _scenario(case, chain, overrides):
    if overrides.get("inner_ring_mass") == "catalog":
        ring = get_bearing(case["bearing"]).inner_ring_mass(*RING_SECTION[case["bearing"]])
        overrides = {**overrides, "inner_ring_mass": ring}
    kw = {_by_key(k).name: from_key_value(_by_key(k), v) for k, v in chain.items()}
    kw.update(case.get("calibration", {}))  # Scenario fields fitted to the healthy 97 (SI)
    kw.update({_by_key(k).name: from_key_value(_by_key(k), v) for k, v in overrides.items()})
    kw.update(bearing=case["bearing"], rpm=case["rpm"], fault=case["fault"], fs=case["fs"],
              duration=SIM_DURATION, settle_time=0.1, seed=case["seed"])
    fault = case["fault"]
    if fault != "healthy":
        prefix = "" if fault == "outer" else f"{fault}_"
        kw[f"{prefix}defect_width"] = case["size_m"]
        kw[f"{prefix}defect_depth"] = EDM_DEPTH_M
        if fault == "outer":
            kw["defect_angle"] = CLOCK_ANGLE[case["clock"] or "6:00"]
    return Scenario(**{k: v for k, v in kw.items() if k in Scenario.field_names()})


def _line(case):
    kind = case["fault"] if case["fault"] != "healthy" else "outer"
    return line_frequency(kind, get_bearing(case["bearing"]).frequencies(case["rpm"]))


def _measures(x, case):
    x = np.asarray(x, float)
    return {"rms": float(np.std(x)), "kurtosis": float(time_features(x)["kurtosis"][0]),
            "prominence_db": envelope_prominence_db(x, case["fs"], _line(case))}


def _envelope(x, case):
    """Squared-envelope spectrum in the band of the prominence measure, up to 4.5 x the line."""
    line, fs = _line(case), case["fs"]
    lo = min(10 * N_HARMONICS * line, fs / 4)
    f, s = envelope_spectrum(np.asarray(x, float)[None, :], fs, band=(lo, 0.45 * fs))
    keep = f <= 4.5 * line
    return f[keep], s[0][keep]


def _simulate(case, chain, overrides, want_envelope):
    t0 = time.perf_counter()
    rec = simulate(_scenario(case, chain, overrides))
    x = rec.channels["accel"]
    out = {"sim": _measures(x, case), "seconds": time.perf_counter() - t0}
    if want_envelope:
        out["envelope"] = [a.tolist() for a in _envelope(x, case)]
    return out


def _cases(root):
    """One case per index row: real signal measures and what to simulate."""
    with open(root / "index.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    cases, others = [], []
    for r in rows:
        stem = Path(r["path"]).stem
        if r["dataset"] != "CWRU" or r["fault"] not in INDEX_FAULT:
            others.append(r)
            continue
        fault = INDEX_FAULT[r["fault"]]
        faulty = r["faulty_bearing"] if fault != "healthy" else "drive_end"
        channel, bearing = SENSOR[faulty]
        cases.append({"file": stem, "path": str(root / r["path"]), "fault": fault, "channel": channel,
                      "bearing": bearing, "size_in": r["fault_size_in"],
                      "size_m": float(r["fault_size_in"] or 0.0) * IN, "clock": r["fault_location"],
                      "fs_file": float(r["fs_hz"]), "seed": int(stem)})
    healthy = [c for c in cases if c["fault"] == "healthy"]
    faults = [c for c in cases if c["fault"] != "healthy"]
    if len(healthy) != 1:
        raise SystemExit(f"expected one healthy CWRU file in the index, found {len(healthy)}")
    return healthy[0], faults, others


def _real(case, fs):
    rec = import_cwru(case["path"], channel=case["channel"], bearing=case["bearing"])
    x = np.asarray(rec["accel"], float)
    if int(rec["fs"]) != int(fs):
        x = ssig.resample_poly(x, int(fs), int(rec["fs"]))
    return x, float(rec["rpm"]), rec.get("rpm_source", "")


def _calibration(hc):
    """Chain fitted by ``faultgen calibrate``'s fit to 97 on the healthy case's channel, at its own
    rate (48 kHz), for simulations at the case's rate: Scenario fields [SI]."""
    from faultgen.realdata.calibrate import fit_chain

    rec = import_cwru(hc["path"], channel=hc["channel"], bearing=hc["bearing"])
    return fit_chain(np.asarray(rec["accel"], float), float(rec["fs"]), float(rec["rpm"]), hc["bearing"],
                     target_fs=hc["fs"]).parameters()


def _within(real, sim, what):
    if not (np.isfinite(real) and np.isfinite(sim)):
        return False
    if what == "prominence_db":
        return abs(real - sim) <= 6.0
    return real > 0 and sim > 0 and 0.5 <= sim / real <= 2.0


def _figure(path, panels):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(panels), 2, figsize=(11, 2.8 * len(panels)), squeeze=False)
    for i, (case, real_env, sim_env) in enumerate(panels):
        line = _line(case)
        for j, (who, (f, s)) in enumerate((("real", real_env), ("simulated", sim_env))):
            ax = axes[i][j]
            f, s = np.asarray(f), np.asarray(s)
            ax.plot(f, s / np.median(s[f > 0.5 * line]), lw=0.6, color="k" if j == 0 else "tab:blue")
            for h in range(1, N_HARMONICS + 2):
                ax.axvline(h * line, color="tab:red", lw=0.5, ls=":")
            ax.set_yscale("log")
            ax.set_xlim(0, f[-1])
            ax.set_title(f"{case['fault']} {case['size_in']} in, file {case['file']} ({case['rpm']:.0f} rpm): {who}",
                         fontsize=9)
            ax.set_xlabel("envelope frequency [Hz]  (dotted: 1-4 x the fault line)", fontsize=8)
            ax.set_ylabel("squared envelope / median", fontsize=8)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)




def file_study(prog, doc, argv, fs=12000.0):
    """The command line of a study of single 12 kHz drive-end fault files of the dev set
    (``cwru_band_power``, ``cwru_period_peaks``, ``cwru_ball_lines``): ``files``, ``--realdata``, ``--set KEY=VALUE``.
    Returns ``(files, physics overrides, healthy case, {file: case})``, or the exit status: 0 (a line
    on stderr) without the dev set, 2 for a file that is not such a fault file."""
    import argparse

    ap = argparse.ArgumentParser(prog=prog, description=doc.splitlines()[0])
    ap.add_argument("files", nargs="+", help="fault file stems of the index (12 kHz DE files)")
    ap.add_argument("--realdata", default=os.environ.get("REALDATA", "../shared/realdata"))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="recipe key (repeatable)")
    a = ap.parse_args(argv)
    root = Path(a.realdata)
    if not (root / "index.csv").is_file():
        print(f"{prog}: no {root}/index.csv (the real dev recordings): skipped", file=sys.stderr)
        return 0
    h0, faults, _ = _cases(root)
    by = {c["file"]: c for c in faults}
    bad = [f for f in a.files if f not in by or by[f]["fs_file"] != fs or by[f]["channel"] != "DE"]
    if bad:
        print(f"files: {', '.join(bad)} must be 12 kHz drive-end fault files of the index", file=sys.stderr)
        return 2
    return a.files, {**PHYSICS, **parse_sets(a.set)}, h0, by

def parse_sets(pairs) -> dict:
    """``--set KEY=VALUE`` pairs as recipe keys: a TOML value (number, boolean), else the string."""
    out = {}
    for kv in pairs:
        k, _, v = kv.partition("=")
        try:
            out[k.strip()] = tomllib.loads(f"v = {v.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            out[k.strip()] = v.strip()
    return out

def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--realdata", default=os.environ.get("REALDATA", "../shared/realdata"))
    ap.add_argument("--chain", default=None, help="calibrated rig TOML ([parameters] in recipe keys)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="recipe key applied to every simulated recording (repeatable)")
    ap.add_argument("--out", default="docs/cwru_counterpart.md", help="Markdown table ('' = none)")
    ap.add_argument("--figure", default="docs/figures/cwru_counterpart.png", help="PNG ('' = none)")
    ap.add_argument("--json", default=None, help="write the numbers as JSON")
    ap.add_argument("--jobs", type=int, default=2, help="parallel simulations (joblib processes)")
    ap.add_argument("--baseline", action="store_true",
                    help="without the adopted physics options (PHYSICS) and the calibration on 97")
    ap.add_argument("--calibrate", action="store_true", help="the chain fitted to 97 (see CALIBRATE)")
    ap.add_argument("--no-calibrate", action="store_true",
                    help="the recipe-centre chain (CHAIN) instead of the chain fitted to 97")
    a = ap.parse_args(argv)
    root = Path(a.realdata)
    if not (root / "index.csv").is_file():
        print(f"cwru_counterpart: no {root}/index.csv (the real dev recordings): skipped", file=sys.stderr)
        return 0
    chain = dict(CHAIN)
    if a.chain:
        chain.update(tomllib.loads(Path(a.chain).read_text())["parameters"])
    overrides = {} if a.baseline else dict(PHYSICS)
    calibrate = (CALIBRATE or a.calibrate) and not (a.baseline or a.no_calibrate)
    overrides.update(parse_sets(a.set))
    known = set(fault_names())
    t_start = time.perf_counter()

    h0, faults, others = _cases(root)
    faults = [c for c in faults if c["fault"] in known]
    groups = sorted({(c["channel"], c["bearing"], c["fs_file"]) for c in faults})
    healthy = {}
    for ch, bearing, fs in groups:
        hc = {**h0, "channel": ch, "bearing": bearing, "fs": fs, "seed": 0}
        x, rpm, _ = _real(hc, fs)
        hc["rpm"] = rpm
        hc["real"] = _measures(x, hc)
        if calibrate:
            hc["calibration"] = _calibration(hc)
        healthy[(ch, fs)] = hc
    for c in faults:
        c["fs"] = c["fs_file"]
        c["calibration"] = healthy[(c["channel"], c["fs"])].get("calibration", {})
        x, rpm, src = _real(c, c["fs"])
        c["rpm"], c["rpm_source"] = rpm, src
        if src != "file":
            c["rpm"] = NOMINAL_RPM
        c["real"] = _measures(x, c)
        if FIGURE_FILES.get(c["fault"]) == c["file"]:
            c["real_envelope"] = _envelope(x, c)

    todo = list(healthy.values()) + faults
    want = [FIGURE_FILES.get(c["fault"]) == c["file"] for c in todo]
    if a.jobs > 1:
        from joblib import Parallel, delayed

        res = Parallel(n_jobs=a.jobs)(delayed(_simulate)(c, chain, overrides, w) for c, w in zip(todo, want))
    else:
        res = [_simulate(c, chain, overrides, w) for c, w in zip(todo, want)]
    for c, r in zip(todo, res):
        c.update(r)

    config = ", ".join(f"`{k} = {v}`" for k, v in overrides.items()) or "none"
    lines = [f"Simulated counterparts of the CWRU dev recordings (`benchmarks/cwru_counterpart.py"
             f"{' --baseline' if a.baseline else ''}{' --no-calibrate' if a.no_calibrate else ''}"
             f"{' ' + ' '.join('--set ' + s for s in a.set) if a.set else ''}`; physics options: {config}; "
             f"chain: {'fitted to 97 per channel' if calibrate else 'the recipe centre'}): real / simulated; "
             "a cell is ✓ when the simulated value is within 2× of the real one (prominence: within 6 dB).",
             "", "Healthy 97 (each fault file is compared with the healthy recording of its channel and rate):", "",
             "| channel | bearing | fs [Hz] | rpm | kurtosis real / sim | kurtosis within 2× | "
             "prominence [dB] real / sim |", "|---|---|---|---|---|---|---|"]
    healthy_ok = True
    for (ch, fs), hc in healthy.items():
        ok = _within(hc["real"]["kurtosis"], hc["sim"]["kurtosis"], "kurtosis")
        healthy_ok &= ok
        lines.append(f"| {ch} | {hc['bearing']} | {fs:.0f} | {hc['rpm']:.0f} | {hc['real']['kurtosis']:.2f} / "
                     f"{hc['sim']['kurtosis']:.2f} | {'✓' if ok else '✗'} | {hc['real']['prominence_db']:.1f} / "
                     f"{hc['sim']['prominence_db']:.1f} |")
    lines += ["", "| file | fault | size [in] | at | channel | fs [Hz] | rpm | RMS ratio real / sim | "
              "kurtosis real / sim | prominence [dB] real / sim | matched |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    n_ok = n_all = n_ok_d = n_all_d = 0
    per_kind = {}
    for c in faults:
        hc = healthy[(c["channel"], c["fs"])]
        c["real"]["rms_ratio"] = c["real"]["rms"] / hc["real"]["rms"]
        c["sim"]["rms_ratio"] = c["sim"]["rms"] / hc["sim"]["rms"]
        marks = []
        for m in MEASURES:
            ok = _within(c["real"][m], c["sim"][m], m)
            marks.append(ok)
            n_all += 1
            n_ok += ok
            if c["file"] not in NOT_DIAGNOSABLE:
                n_all_d += 1
                n_ok_d += ok
            k = per_kind.setdefault((c["fault"], m), [0, 0])
            k[0] += ok
            k[1] += 1
        c["matched"] = marks
        cells = [f"{c['real'][m]:.1f} / {c['sim'][m]:.1f} {'✓' if ok else '✗'}" for m, ok in zip(MEASURES, marks)]
        note = " (n.d.)" if c["file"] in NOT_DIAGNOSABLE else ""
        lines.append(f"| {c['file']}{note} | {c['fault']} | {c['size_in']} | {c['clock'] or '-'} | {c['channel']} | "
                     f"{c['fs']:.0f} | {c['rpm']:.0f}{'' if c['rpm_source'] == 'file' else ' (nominal)'} | "
                     + " | ".join(cells) + f" | {sum(marks)}/3 |")
    for r in others:
        lines.append(f"| {Path(r['path']).stem} ({r['dataset']}) | {INDEX_FAULT.get(r['fault'], r['fault'])} | "
                     f"{r['fault_size_in'] or '?'} | - | - | {float(r['fs_hz']):.0f} | {r['nominal_rpm']} | "
                     "not simulated: another rig, no healthy recording of it, no documented spall size | | | |")
    h_line = "; ".join(f"{ch} {fs / 1000:.0f} kHz {hc['real']['kurtosis']:.2f} / {hc['sim']['kurtosis']:.2f}"
                       for (ch, fs), hc in healthy.items())
    summary = (f"**{n_ok} of {n_all} fault cells within 2× / 6 dB** ({100 * n_ok / n_all:.0f} %); "
               f"without 197–200 (not diagnosable): {n_ok_d} of {n_all_d}. Healthy kurtosis real / sim: "
               f"{h_line} ({'all within 2×' if healthy_ok else 'NOT all within 2×'}).")
    kinds = " ".join(f"{kind} {m}: {v[0]}/{v[1]};" for (kind, m), v in sorted(per_kind.items()))
    lines += ["", summary, "", f"Per kind and measure: {kinds}", "",
              f"{len(todo)} simulations of {SIM_DURATION:g} s, {sum(c['seconds'] for c in todo):.0f} s of "
              f"simulation in {time.perf_counter() - t_start:.0f} s wall ({a.jobs} jobs)."]
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out:
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.out).write_text(text)
    if a.figure:
        panels = [(c, c["real_envelope"], c["envelope"]) for c in faults if "real_envelope" in c]
        _figure(a.figure, panels)
    if a.json:
        keep = ("file", "fault", "size_in", "clock", "channel", "bearing", "fs", "rpm", "real", "sim", "matched")
        Path(a.json).write_text(json.dumps({
            "set": a.set, "physics": overrides, "calibrated": calibrate, "matched": n_ok, "cells": n_all, "matched_diagnosable": n_ok_d, "cells_diagnosable": n_all_d,
            "healthy": {f"{ch}@{fs:.0f}": {"real": hc["real"], "sim": hc["sim"]} for (ch, fs), hc in healthy.items()},
            "faults": [{k: c[k] for k in keep} for c in faults]}, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
