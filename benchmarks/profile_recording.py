"""Where the wall time of sim2real recordings goes, stage by stage (this tree).

    .venv/bin/python benchmarks/profile_recording.py [--recordings 12]

Wraps the stages of :func:`faultgen.physics.simulate.simulate` with timers over the first N
recordings of datasets/sim2real.toml (after one warm-up recording and write): static equilibrium (inside
build_system), the rest of build_system, integration, rig background, sensor resonance,
decimation, the rest (metadata, noise, quantisation); then writing the rows to Parquet, and the
start-up of a fresh worker process (imports and numba cache load, up to its first recording).
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import faultgen.physics.sensors as sensors
import faultgen.physics.simulate as simmod
from faultgen.dataset.generate import simulate_recording
from faultgen.dataset.recipe import Recipe
from faultgen.io.parquet import write_rows

T = defaultdict(float)


def timed(name, fn):
    def wrapper(*a, **k):
        t0 = time.perf_counter()
        try:
            return fn(*a, **k)
        finally:
            T[name] += time.perf_counter() - t0
    return wrapper


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--recordings", type=int, default=12)
    a = p.parse_args(argv)
    recipe = Recipe.load(Path(__file__).resolve().parents[1] / "datasets" / "sim2real.toml")
    faults, splits = recipe.classes_and_splits()
    warm = simulate_recording(recipe, 0, faults[0], splits[0])  # warm-up (numba cache, imports)
    with tempfile.TemporaryDirectory() as d:  # pyarrow's one-off set-up of the first write (~0.25 s)
        write_rows([warm], Path(d) / "w.parquet")
    simmod.static_equilibrium = timed("static equilibrium", simmod.static_equilibrium)
    simmod.build_system = timed("build_system (incl. equilibrium)", simmod.build_system)
    simmod.integrate = timed("integration", simmod.integrate)
    simmod.decimate = timed("FIR decimation", simmod.decimate)
    sensors.rig_background = timed("rig background", sensors.rig_background)
    sensors.sensor_resonance = timed("sensor resonance", sensors.sensor_resonance)
    rows, sim_s = [], 0.0
    t0 = time.perf_counter()
    for i in range(1, a.recordings + 1):
        rows.append(simulate_recording(recipe, i, faults[i], splits[i]))
        sim_s += rows[-1]["duration"] + recipe.dataset["settle_time"]
    total = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        t1 = time.perf_counter()
        write_rows(rows, Path(d) / "x.parquet")
        T["Parquet write"] = time.perf_counter() - t1
    T["build_system (incl. equilibrium)"] -= T["static equilibrium"]
    T["build_system, rest"] = T.pop("build_system (incl. equilibrium)")
    T["other (metadata, noise, ADC)"] = total - sum(v for k, v in T.items() if k != "Parquet write")
    code = ("import time;t=time.perf_counter();from pathlib import Path;from faultgen.dataset.recipe import Recipe;"
            "from faultgen.dataset.generate import simulate_recording;"
            f"r=Recipe.load(Path({str(Path(__file__).resolve().parents[1] / 'datasets' / 'sim2real.toml')!r}));"
            "t1=time.perf_counter();print(t1-t)")
    start = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    code2 = code.replace("print(t1-t)", "simulate_recording(r,0,'healthy','train');print(time.perf_counter()-t)")
    first = float(subprocess.run([sys.executable, "-c", code2], capture_output=True, text=True, check=True).stdout)
    whole = total + T["Parquet write"]
    print(f"{a.recordings} sim2real recordings, {sim_s:.1f} simulated s, {whole:.2f} wall s "
          f"({whole / sim_s:.3f} wall-s per simulated s)")
    for k, v in sorted(T.items(), key=lambda kv: -kv[1]):
        print(f"  {k:34s} {v:7.3f} s  {v / whole:6.1%}")
    print(f"process start-up (imports) {start:.2f} s; imports + numba cache load + first recording {first:.2f} s")


if __name__ == "__main__":
    main()
