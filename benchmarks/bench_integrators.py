"""Integrator speed and accuracy, side by side, on the `paper` rig at 1500 rpm with a defect.

    make bench            (or: .venv/bin/python benchmarks/bench_integrators.py [--sim 0.2] [--baseline 77a5289])

Times wall seconds per simulated second for: the numba adaptive Dormand–Prince 5(4) (output from
its continuous extension, and with the previous output path, cubic Hermite state + one full
right-hand side per sample), the numba RK4 at 1 us, and scipy solve_ivp RK45 (rtol 1e-6) on the
plain-numpy implementation of the same equations; accuracy of displacement and acceleration of
each against solve_ivp DOP853 at rtol 1e-10 on the same window; the ratios (goal: the core >= 250x
solve_ivp RK45); the core of this tree against the baseline commit's, alternating subprocesses
(paper rig and sim2real recordings); start-up (first call compiling vs cached) and peak memory
for a 10 s recording.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from faultgen import core
from faultgen.physics.reference import NumpyModel, solve_reference
from faultgen.physics.scenario import Scenario
from faultgen.physics.simulate import DISP_SCALE, VEL_SCALE, build_system, defect_events, integrate


def timed(fn, repeat=1):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def startup(cmd_env):
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([sys.executable, "-m", "faultgen", "simulate", "--duration", "1", "--fault", "outer",
                        "--out", os.path.join(d, "r.parquet")], check=True, capture_output=True, env=cmd_env)
    return time.perf_counter() - t0


def peak_memory_10s():
    code = ("import resource;from faultgen.physics.scenario import Scenario;from faultgen.physics.simulate import simulate;"
            "r=simulate(Scenario(fault='outer',duration=10.0));"
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)")
    base = ("import resource,numpy,scipy,numba,pyarrow;import faultgen.physics.simulate;"
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)")
    full = int(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    imp = int(subprocess.run([sys.executable, "-c", base], capture_output=True, text=True, check=True).stdout)
    return full / 1024, imp / 1024


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sim", type=float, default=0.2, help="simulated seconds per timing")
    p.add_argument("--skip-startup", action="store_true")
    p.add_argument("--baseline", default=None, help="commit to compare the core with (default: baseline.DEFAULT_BASELINE; 'none' skips)")
    a = p.parse_args(argv)
    T = a.sim
    sc = Scenario(fault="outer", settle_time=0.0, duration=T)
    sysa = build_system(sc)
    fs_int = 40000.0
    y0 = np.concatenate([sysa.u0, np.zeros(sysa.n)])
    n_out = int(round(T * fs_int))
    te = np.arange(n_out) / fs_int
    ev = defect_events(sysa, 0.0, te[-1])
    integrate(sysa, sc.replace(duration=0.01), t_start=0, t_stop=0.01, fs_int=fs_int)  # warm-up / compile
    integrate(sysa, sc.replace(integrator="rk4", duration=0.01), t_start=0, t_stop=0.01, fs_int=fs_int)

    t_ref, (ref_full, nfev_ref) = timed(lambda: solve_reference(sysa, y0, te, events=ev))
    ref = ref_full[sysa.out_dofs]
    scale = np.ptp(ref, axis=1, keepdims=True)
    model = NumpyModel(sysa)  # reference acceleration: the numpy right-hand side at the DOP853 states
    aref = np.array([model(t, ref_full[:, k])[sysa.n + sysa.out_dofs] for k, t in enumerate(te)]).T
    ascale = np.ptp(aref, axis=1, keepdims=True)

    def err(d):
        return float(np.max(np.abs(d - ref) / scale))

    def aerr(a):
        return float(np.max(np.abs(a - aref) / ascale))

    rows = []
    for name, scx, mode in [("numba dopri5(4) rtol 1e-6", sc, core.EMIT_DENSE),
                            ("  same, previous output (Hermite + full RHS)", sc, core.EMIT_HERMITE_RHS),
                            ("numba dopri5(4) rtol 1e-7", sc.replace(rtol=1e-7), core.EMIT_DENSE),
                            ("numba rk4 dt 1us", sc.replace(integrator="rk4", dt=1e-6), core.EMIT_DENSE)]:
        t, r = timed(lambda: integrate(sysa, scx, t_start=0.0, t_stop=T, fs_int=fs_int, emit_mode=mode), repeat=3)
        rows.append({"method": name.strip(), "wall_per_sim_s": t / T, "max_rel_err": err(r.disp),
                     "max_rel_err_acc": aerr(r.acc), "steps": int(r.steps)})
    for rtol in (1e-6,):
        # same error scales as the numba integrator: atol = rtol * (10 um, 10 mm/s)
        atol = np.concatenate([np.full(sysa.n, rtol * DISP_SCALE), np.full(sysa.n, rtol * VEL_SCALE)])
        t, (yy, nfev) = timed(lambda: solve_reference(sysa, y0, te, method="RK45", rtol=rtol, atol=atol, events=ev))
        acc = np.array([model(t, yy[:, k])[sysa.n + sysa.out_dofs] for k, t in enumerate(te)]).T
        rows.append({"method": f"scipy solve_ivp RK45 rtol {rtol:g} (numpy RHS)", "wall_per_sim_s": t / T,
                     "max_rel_err": err(yy[sysa.out_dofs]), "max_rel_err_acc": aerr(acc), "steps": int(nfev // 6)})
    scipy_t = rows[-1]["wall_per_sim_s"]
    print(f"paper rig, 1500 rpm, outer-race spall 1 mm x 0.2 mm, {T:g} s simulated, output at 40 kHz; reference: "
          f"solve_ivp DOP853 rtol 1e-10 ({t_ref / T:.1f} wall-s per sim-s)")
    print(f"{'method':48s} {'wall-s/sim-s':>12s} {'err disp':>9s} {'err acc':>9s} {'steps':>7s} {'vs scipy':>9s}")
    for r in rows:
        r["speedup_vs_scipy_rk45"] = scipy_t / r["wall_per_sim_s"]
        print(f"{r['method']:48s} {r['wall_per_sim_s']:12.4f} {r['max_rel_err']:9.2e} {r['max_rel_err_acc']:9.2e} "
              f"{r['steps']:7d} {r['speedup_vs_scipy_rk45']:8.0f}x")
    print(f"output sampling: continuous extension vs Hermite + full RHS {rows[1]['wall_per_sim_s'] / rows[0]['wall_per_sim_s']:.2f}x faster")
    print(f"GOAL core >= 250x solve_ivp RK45 at equal accuracy: {rows[0]['speedup_vs_scipy_rk45']:.0f}x "
          f"({'met' if rows[0]['speedup_vs_scipy_rk45'] >= 250 else 'not met'})")
    out = {"sim_seconds": T, "rows": rows}
    if a.baseline != "none":
        import baseline as bl

        commit = a.baseline or bl.DEFAULT_BASELINE
        trees = {"baseline": bl.checkout(commit), "this tree": bl.ROOT}
        for label, args in [("paper rig, 40 kHz", (T,)), ("sim2real recordings 0-5, own rates", (T, "sim2real", 6))]:
            res = bl.best_of(trees, "_core_timing.py", args, 3, "cpu_per_sim_s")
            b, c = res["baseline"]["cpu_per_sim_s"], res["this tree"]["cpu_per_sim_s"]
            bw, cw = res["baseline"]["wall_per_sim_s"], res["this tree"]["wall_per_sim_s"]
            print(f"core, {label}: baseline {commit} {b:.4f} CPU-s per sim-s, this tree {c:.4f}: {b / c:.2f}x "
                  f"(wall {bw:.4f} vs {cw:.4f}: {bw / cw:.2f}x; alternating subprocesses, best of 3x3)")
            out.setdefault("vs_baseline", {})[label] = {"commit": commit, "baseline_cpu": b, "this_tree_cpu": c,
                                                        "ratio_cpu": b / c, "ratio_wall": bw / cw}
    if not a.skip_startup:
        env = dict(os.environ)
        with tempfile.TemporaryDirectory() as cache:
            env["NUMBA_CACHE_DIR"] = cache
            first = startup(env)
            second = startup(env)
        cached = startup(dict(os.environ))
        mem, mem_imports = peak_memory_10s()
        print(f"start-up 'faultgen simulate --duration 1': first call (empty numba cache) {first:.1f} s, "
              f"second call {second:.1f} s, with the project cache {cached:.1f} s")
        print(f"peak resident memory, 10 s recording at 20 kHz: {mem:.0f} MiB (imports alone {mem_imports:.0f} MiB)")
        out.update(startup_first_s=first, startup_second_s=second, peak_rss_10s_mib=mem, rss_imports_mib=mem_imports)
    os.makedirs("benchmarks/results", exist_ok=True)
    with open("benchmarks/results/integrators.json", "w") as f:
        json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
