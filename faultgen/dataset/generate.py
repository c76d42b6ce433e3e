"""Parallel dataset generation: recipe -> Parquet shards + manifest.json + README.md card.

Layout (Hugging Face style): ``OUT/data/{split}-{i:05d}-of-{n:05d}.parquet``, ``OUT/manifest.json``,
``OUT/README.md`` and ``OUT/card/*.png``.  One shard is one job: its recordings are simulated in
index order and the shard is written to a temporary name, then renamed.  The manifest is written
last, so a dataset without a manifest is incomplete and a rerun finishes only the missing shards.
"""
from __future__ import annotations

import hashlib
import json
import os
import platform
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from faultgen.errors import FaultgenError, ParameterError
from faultgen.dataset.recipe import SPLITS, Recipe

STATE_FILE = ".faultgen-recipe.json"


@dataclass(frozen=True)
class ShardPlan:
    split: str
    index: int
    count: int
    recordings: tuple  # recording indices

    @property
    def filename(self) -> str:
        return f"{self.split}-{self.index:05d}-of-{self.count:05d}.parquet"


def plan_shards(recipe: Recipe):
    faults, splits = recipe.classes_and_splits()
    S = recipe.dataset["shard_size"]
    plans = []
    for split in SPLITS:
        idx = [i for i, s in enumerate(splits) if s == split]
        n = max(1, -(-len(idx) // S)) if idx else 0
        for k in range(n):
            plans.append(ShardPlan(split, k, n, tuple(idx[k * S:(k + 1) * S])))
    return plans, faults, splits


def simulate_recording(recipe: Recipe, i: int, fault: str, split: str) -> dict:
    """Row of recording i (pure function of recipe and i)."""
    from faultgen.physics.simulate import simulate

    sc, drawn = recipe.scenario(i, fault)
    rid = f"{recipe.dataset['name']}-{i:06d}"
    rec = simulate(sc, recording_id=rid)
    row = rec.to_row()
    for c in ("x", "y", "ax", "ay", "accel"):
        if c not in recipe.dataset["channels"]:
            row.pop(c, None)
    row["split"] = split
    row["recording_index"] = i
    if fault == "healthy":  # no spall: record the defect parameters as 0, not the unused defaults
        row["defect_width"] = 0.0
        row["defect_depth"] = 0.0
    for k in ("integrator_steps", "integrator_rejected"):
        row[k] = int(row[k])
    return row


def build_shard(recipe_dict: dict, plan: ShardPlan, faults, splits, out_dir: str) -> dict:
    """Worker: simulate one shard and write it atomically. Returns its manifest entry."""
    from faultgen.io.parquet import write_rows

    recipe = Recipe.from_dict(recipe_dict)
    t0 = time.perf_counter()
    rows = [simulate_recording(recipe, i, faults[i], splits[i]) for i in plan.recordings]
    t_sim = time.perf_counter() - t0
    path = Path(out_dir) / "data" / plan.filename
    write_rows(rows, path)
    return {"file": f"data/{plan.filename}", "split": plan.split, "rows": len(rows),
            "sha256": _sha256(path), "sim_wall_s": t_sim, "total_wall_s": time.perf_counter() - t0,
            "simulated_s": sum(r["duration"] + recipe.dataset["settle_time"] for r in rows)}


def _sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _existing_ok(path: Path, rows: int) -> bool:
    import pyarrow.parquet as pq

    try:
        return pq.ParquetFile(path).metadata.num_rows == rows
    except Exception:
        return False


def generate(recipe: Recipe, out, jobs: int = 1, backend: str = "loky", scheduler: str | None = None,
             overwrite: bool = False, progress: bool = True, make_card: bool = True) -> dict:
    """Generate the dataset of ``recipe`` into ``out``; returns the manifest (dict).

    Deterministic: the same recipe gives byte-identical shards whatever ``jobs``/``backend``.
    Resumable: complete shards of an interrupted run with the same recipe are kept.
    """
    import joblib
    from tqdm.auto import tqdm

    if backend not in ("loky", "dask", "sequential"):
        raise ParameterError("backend", backend, "must be 'loky', 'dask' or 'sequential'")
    if not isinstance(jobs, int) or jobs < 1:
        raise ParameterError("jobs", jobs, "must be an integer >= 1")
    out = Path(out)
    manifest_path = out / "manifest.json"
    state_path = out / STATE_FILE
    fp = recipe.fingerprint()
    if manifest_path.exists() and not overwrite:
        raise FaultgenError(f"{out} already holds a complete dataset (manifest.json); pass --overwrite to replace it")
    if overwrite and out.exists():
        for sub in ("data", "card"):
            shutil.rmtree(out / sub, ignore_errors=True)
        for f in (manifest_path, out / "README.md", state_path):
            f.unlink(missing_ok=True)
    if state_path.exists():
        prev = json.loads(state_path.read_text())
        if prev.get("fingerprint") != fp:
            raise FaultgenError(f"{out} holds a partial dataset of another recipe ({prev.get('source')}); "
                                f"pass --overwrite to discard it or choose another --out")
    (out / "data").mkdir(parents=True, exist_ok=True)
    for tmp in (out / "data").glob(".*.tmp"):  # leftovers of a killed writer
        tmp.unlink()
    state_path.write_text(json.dumps({"fingerprint": fp, "source": recipe.source}))

    plans, faults, splits = plan_shards(recipe)
    expected = {p.filename for p in plans}
    for f in (out / "data").glob("*.parquet"):
        if f.name not in expected:
            raise FaultgenError(f"{f} does not belong to this recipe; pass --overwrite or use an empty --out")
    todo, done = [], []
    for p in plans:
        path = out / "data" / p.filename
        if path.exists() and _existing_ok(path, len(p.recordings)):
            done.append({"file": f"data/{p.filename}", "split": p.split, "rows": len(p.recordings),
                         "sha256": _sha256(path), "resumed": True})
        else:
            todo.append(p)
    n_total = recipe.dataset["recordings"]
    n_done = sum(e["rows"] for e in done)
    t0 = time.perf_counter()
    entries = list(done)
    rd = recipe.to_dict()
    bar = tqdm(total=n_total, initial=n_done, unit="rec", desc=f"generate {recipe.dataset['name']}",
               disable=not progress, smoothing=0.1, dynamic_ncols=True)
    try:
        if todo:
            tasks = (joblib.delayed(build_shard)(rd, p, faults, splits, str(out)) for p in todo)
            if backend == "sequential" or (jobs == 1 and backend == "loky"):
                results = (build_shard(rd, p, faults, splits, str(out)) for p in todo)
                _consume(results, entries, bar)
            elif backend == "loky":
                par = joblib.Parallel(n_jobs=jobs, backend="loky", return_as="generator_unordered")
                _consume(par(tasks), entries, bar)
            else:
                _run_dask(tasks, jobs, scheduler, entries, bar)
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    manifest = _manifest(recipe, out, plans, faults, splits, entries, wall)
    if make_card:
        from faultgen.dataset.card import write_card

        write_card(out, manifest)
    _write_json_atomic(manifest_path, manifest)
    state_path.unlink(missing_ok=True)
    return manifest


def _consume(results, entries, bar):
    for e in results:
        entries.append(e)
        bar.update(e["rows"])
        if e.get("sim_wall_s"):
            bar.set_postfix(sim_s_per_wall_s=f"{e['simulated_s'] / e['total_wall_s']:.1f}")


def _run_dask(tasks, jobs, scheduler, entries, bar):
    import joblib
    from dask.distributed import Client, LocalCluster

    if scheduler:
        client = Client(scheduler)
        cluster = None
    else:
        cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        with joblib.parallel_config(backend="dask"):
            par = joblib.Parallel(n_jobs=-1, return_as="generator_unordered")
            _consume(par(tasks), entries, bar)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _versions() -> dict:
    import numba
    import numpy
    import pyarrow
    import scipy

    from faultgen import __version__

    return {"faultgen": __version__, "python": platform.python_version(), "numpy": numpy.__version__,
            "scipy": scipy.__version__, "numba": numba.__version__, "pyarrow": pyarrow.__version__}


def _manifest(recipe, out, plans, faults, splits, entries, wall) -> dict:
    from faultgen.io.schema import CHANNELS, SCHEMA_VERSION

    order = {p.filename: k for k, p in enumerate(plans)}
    entries = sorted(entries, key=lambda e: order[Path(e["file"]).name])
    counts = {s: {"healthy": 0, "outer": 0} for s in SPLITS}
    for f, s in zip(faults, splits):
        counts[s][f] += 1
    new = [e for e in entries if not e.get("resumed")]
    sim_s = sum(e.get("simulated_s", 0.0) for e in new)
    sim_wall = sum(e.get("sim_wall_s", 0.0) for e in new)
    tot_wall = sum(e.get("total_wall_s", 0.0) for e in new)
    return {
        "name": recipe.dataset["name"],
        "recipe": recipe.to_dict(),
        "recipe_source": recipe.source,
        "recipe_fingerprint": recipe.fingerprint(),
        "versions": _versions(),
        "schema_version": SCHEMA_VERSION,
        "channels": recipe.dataset["channels"],
        "channel_units": {c: CHANNELS[c][0] for c in recipe.dataset["channels"]},
        "fs": recipe.dataset["fs"],
        "window": recipe.dataset["window"],
        "recordings": recipe.dataset["recordings"],
        "class_counts": counts,
        "shards": [{k: e[k] for k in ("file", "split", "rows", "sha256")} for e in entries],
        "generation": {
            "wall_s": wall, "shards_written": len(new), "shards_resumed": len(entries) - len(new),
            "simulated_s": sim_s, "simulated_s_per_wall_s": sim_s / wall if wall > 0 else None,
            "fraction_outside_simulation": (1 - sim_wall / tot_wall) if tot_wall > 0 else None,
        },
    }


def _write_json_atomic(path: Path, obj):
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(obj, indent=2, default=str))
    os.replace(tmp, path)


def summary(manifest: dict) -> str:
    g = manifest["generation"]
    lines = [f"dataset '{manifest['name']}': {manifest['recordings']} recordings in {len(manifest['shards'])} shards"]
    for s, c in manifest["class_counts"].items():
        lines.append(f"  {s:10s} healthy {c['healthy']:6d}  outer {c['outer']:6d}")
    rate = g["simulated_s_per_wall_s"]
    lines.append(f"  wall {g['wall_s']:.1f} s, {g['shards_written']} shards written, {g['shards_resumed']} resumed"
                 + (f", {rate:.2f} simulated s per wall s" if rate else ""))
    return "\n".join(lines)


def verify(out) -> list[str]:
    """Problems found when checking the shards against the manifest (empty list = fine)."""
    out = Path(out)
    m = json.loads((out / "manifest.json").read_text())
    problems = []
    for e in m["shards"]:
        p = out / e["file"]
        if not p.exists():
            problems.append(f"missing {e['file']}")
        elif _sha256(p) != e["sha256"]:
            problems.append(f"checksum mismatch {e['file']}")
    return problems


if __name__ == "__main__":  # pragma: no cover
    sys.exit("use: faultgen generate RECIPE --out DIR")
