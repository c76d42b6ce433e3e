"""Where the wall time of a one-job ``generate`` goes, stage by stage (this tree).

    .venv/bin/python benchmarks/profile_recording.py [--recordings 40] [--recipe PATH]

Runs in a fresh process what ``faultgen generate --jobs 1`` runs: the imports, ``generate`` of the
first N recordings of the recipe (default datasets/sim2real.toml; ``--recipe`` another .toml, e.g.
a baseline commit's) into a temporary folder, no card, with timers round its stages: imports of the
generator and of the simulator (numpy, scipy, numba, pyarrow), numba cache load (the first call of
each kernel: the first recording's integration and equilibrium less the second's), static
equilibrium (inside build_system), the rest of build_system, integration, rig background, path
modes and sensor resonance, decimation, static visibility, metadata, the per-recording set-up of
the generator (recipe draw, row assembly), Parquet (table, compression, checksum) and the
generator's own set-up and manifest.  Shares are of the whole wall time, imports included; each
stage's CPU seconds of the process are printed beside its wall seconds (on a shared machine the
CPU column is the steadier one, and its shares are of the process's CPU time).
"""
from __future__ import annotations

import time

T0 = time.perf_counter()
C0 = time.process_time()

import argparse  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from collections import defaultdict  # noqa: E402
from pathlib import Path  # noqa: E402

T = defaultdict(float)  # wall seconds per stage
C = defaultdict(float)  # CPU seconds of the process per stage
N = defaultdict(int)
_stack: list = []  # the running timed stages: a stage's time is its own, less the stages inside it


def timed(name, fn):
    def wrapper(*a, **k):
        t0, c0 = time.perf_counter(), time.process_time()
        _stack.append([0.0, 0.0])
        try:
            return fn(*a, **k)
        finally:
            dt, dc = time.perf_counter() - t0, time.process_time() - c0
            inner = _stack.pop()
            T[name] += dt - inner[0]
            C[name] += dc - inner[1]
            N[name] += 1
            if _stack:
                _stack[-1][0] += dt
                _stack[-1][1] += dc
    return wrapper


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--recordings", type=int, default=40)
    p.add_argument("--recipe", default=str(Path(__file__).resolve().parents[1] / "datasets" / "sim2real.toml"))
    a = p.parse_args(argv)
    t, c = time.perf_counter(), time.process_time()
    import faultgen.dataset.generate as gen
    from faultgen.dataset.recipe import Recipe
    T["imports: generator (recipe, numpy)"] = time.perf_counter() - t
    C["imports: generator (recipe, numpy)"] = time.process_time() - c
    t, c = time.perf_counter(), time.process_time()
    import faultgen.io.parquet as pqio
    import faultgen.physics.recording as recording
    import faultgen.physics.sensors as sensors
    import faultgen.physics.simulate as simmod
    T["imports: simulator (scipy, numba, pyarrow)"] = time.perf_counter() - t
    C["imports: simulator (scipy, numba, pyarrow)"] = time.process_time() - c

    simmod.static_equilibrium = timed("static equilibrium", simmod.static_equilibrium)
    simmod.build_system = timed("build_system, rest", simmod.build_system)
    simmod.integrate = timed("integration", simmod.integrate)
    simmod.decimate = timed("FIR decimation", simmod.decimate)
    simmod.static_visibility = timed("static visibility", simmod.static_visibility)
    simmod.speed_channels = timed("metadata, speed channels", simmod.speed_channels)
    recording.scenario_metadata = timed("metadata, speed channels", recording.scenario_metadata)
    sensors.rig_background = timed("rig background", sensors.rig_background)
    sensors.sensor_resonance = timed("path modes, sensor resonance", sensors.sensor_resonance)
    sensors.transfer_path = timed("path modes, sensor resonance", sensors.transfer_path)
    simmod.simulate = timed("simulate, rest (noise, ADC, arrays)", simmod.simulate)
    gen.simulate_recording = timed("generator: per-recording set-up, row", gen.simulate_recording)
    pqio.write_rows = timed("Parquet: table + zstd write", pqio.write_rows)
    pqio.sha256_file = timed("Parquet: sha256", pqio.sha256_file)

    recipe = Recipe.load(a.recipe).with_overrides(recordings=a.recordings)
    # numba cache load: the kernels' first calls (equilibrium and 2 ms of integration of the first
    # recording's scenario) less the same calls repeated; generate's own warm-up then finds them loaded
    sc = recipe.scenario(0, recipe.classes_and_splits()[0][0])[0]
    lap = []
    for _ in range(2):
        t, c = time.perf_counter(), time.process_time()
        simmod.integrate(simmod.build_system(sc), sc, t_start=0.0, t_stop=0.002)
        lap.append((time.perf_counter() - t, time.process_time() - c))
    for k in list(T):
        if not k.startswith("imports"):
            T[k] = C[k] = 0.0
    T["numba cache load (first calls)"] = lap[0][0] - lap[1][0]
    C["numba cache load (first calls)"] = lap[0][1] - lap[1][1]
    with tempfile.TemporaryDirectory() as d:
        t, c = time.perf_counter(), time.process_time()
        m = gen.generate(recipe, Path(d) / "out", jobs=1, progress=False, make_card=False, log=lambda msg: None)
        rest = ("imports", "numba")
        T["generator: set-up, manifest, rest"] = time.perf_counter() - t - sum(
            v for k, v in T.items() if not k.startswith(rest))
        C["generator: set-up, manifest, rest"] = time.process_time() - c - sum(
            v for k, v in C.items() if not k.startswith(rest))
    wall = time.perf_counter() - T0
    cpu = time.process_time() - C0
    T["recipe load, process rest"] = wall - sum(T.values())
    C["recipe load, process rest"] = cpu - sum(v for k, v in C.items() if k != "recipe load, process rest")
    sim_s = m["generation"]["simulated_s"]
    print(f"{a.recordings} recordings of {a.recipe}, {sim_s:.1f} simulated s, one job: {wall:.2f} wall s "
          f"({sim_s / wall:.2f} simulated s per wall s), {cpu:.2f} CPU s of the process")
    print(f"  {'stage':42s} {'wall s':>7s} {'share':>6s} {'CPU s':>7s} {'share':>6s}")
    for k, v in sorted(T.items(), key=lambda kv: -C[kv[0]]):
        print(f"  {k:42s} {v:7.3f} {v / wall:6.1%} {C[k]:7.3f} {C[k] / cpu:6.1%}")


if __name__ == "__main__":
    sys.exit(main())
