"""Parallel dataset generation: recipe -> Parquet shards + manifest.json + README.md card.

Layout (Hugging Face style): ``OUT/data/{split}-{i:05d}-of-{n:05d}.parquet``, ``OUT/manifest.json``,
``OUT/README.md`` and ``OUT/card/*.png``.  One shard is one job: its recordings are simulated in
index order and the shard is written to a temporary name, then renamed, then its provenance
sidecar ``data/.{shard}.json`` (build fingerprint = recipe + faultgen + schema version, sha256,
failed recordings).  The manifest is written last, so a dataset without a manifest is incomplete
and a rerun finishes only the missing shards; the sidecars are removed once the manifest is in
place (the manifest then holds the same information).

Safety: ``OUT`` must be empty, or a dataset faultgen recognises (manifest.json with a recipe
fingerprint, or the state file of an unfinished run).  Every file in it must be one faultgen wrote
(shards listed in the manifest / of this run, the card files whose sha256 the manifest records,
temp files, sidecars); anything else is refused with a message naming it, with or without
``--overwrite``, and ``--overwrite`` removes only faultgen's files.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from faultgen.errors import FaultgenError, ParameterError
from faultgen.dataset.recipe import SPLITS, Recipe
from faultgen.parameters import KIND_SIZE_PARAMETERS

STATE_FILE = ".faultgen-recipe.json"  # present while a run is unfinished: the folder is faultgen's
MANIFEST = "manifest.json"
CARD_README = "README.md"
SIDECAR = ".{name}.json"  # data/.{shard}.json: provenance of a shard written by an unfinished run
TIGHTER_RTOL = 10.0  # a recording that fails is retried once with rtol / TIGHTER_RTOL
MIN_RTOL = 1e-12


def build_fingerprint(recipe: Recipe) -> str:
    """Recipe fingerprint + faultgen version + digest of faultgen's source + row-schema version:
    what a resumed shard (and a reused dataset) must match — a shard written by other code is
    regenerated, even at the same version number."""
    from faultgen import __version__
    from faultgen.io.schema import SCHEMA_VERSION

    text = json.dumps({"recipe": recipe.fingerprint(), "faultgen": __version__, "source": source_digest(),
                       "schema": SCHEMA_VERSION})
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@functools.lru_cache(maxsize=1)
def source_digest() -> str:
    """sha256 of faultgen's Python source (every ``*.py`` of the package, by relative path)."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()[:16]


@dataclass(frozen=True)
class ShardPlan:
    split: str
    index: int
    count: int
    recordings: tuple  # recording indices
    faults: tuple = ()  # fault of each recording (so a task carries only its own shard's labels)
    order: int = 0  # position in the manifest

    @property
    def filename(self) -> str:
        return f"{self.split}-{self.index:05d}-of-{self.count:05d}.parquet"


class ShardPlanner:
    """The shards of a recipe, made on demand: a 10 M-recording recipe with shard_size 1 costs a few
    int8/int64 arrays (~100 MB), not 10 M ShardPlan objects up front."""

    def __init__(self, recipe: Recipe):
        faults, splits = recipe.classes_and_splits()
        self.classes = recipe.classes  # a recording's fault is stored as its class index
        self.faults = np.fromiter((self.classes.index(f) for f in faults), dtype=np.int16, count=len(faults))
        split_codes = np.fromiter((SPLITS.index(s) for s in splits), dtype=np.int8, count=len(splits))
        del faults, splits
        self.S = int(recipe.dataset["shard_size"])
        self.idx = {sp: np.flatnonzero(split_codes == k) for k, sp in enumerate(SPLITS)}
        del split_codes
        self.count = {sp: (-(-len(v) // self.S) if len(v) else 0) for sp, v in self.idx.items()}
        self.offset, o = {}, 0
        for sp in SPLITS:
            self.offset[sp] = o
            o += self.count[sp]
        self.n_shards = o

    def __len__(self):
        return self.n_shards

    def plan(self, split: str, k: int) -> ShardPlan:
        rec = self.idx[split][k * self.S:(k + 1) * self.S]
        return ShardPlan(split, k, self.count[split], tuple(int(i) for i in rec),
                         tuple(self.classes[c] for c in self.faults[rec]), self.offset[split] + k)

    def __iter__(self):
        for sp in SPLITS:
            for k in range(self.count[sp]):
                yield self.plan(sp, k)

    def by_name(self, name: str):
        from faultgen.io.dataset import SHARD_RE

        m = SHARD_RE.match(name)
        if not m or m["split"] not in SPLITS:
            return None
        sp, k, n = m["split"], int(m["i"]), int(m["n"])
        if n != self.count[sp] or not 0 <= k < n:
            return None
        return self.plan(sp, k)

    def class_counts(self) -> dict:
        counts = {}
        for sp in SPLITS:
            f = self.faults[self.idx[sp]]
            counts[sp] = {c: int((f == k).sum()) for k, c in enumerate(self.classes)}
        return counts


def plan_shards(recipe: Recipe):
    """All shard plans (a list; for small recipes and tests — :class:`ShardPlanner` is the lazy one)."""
    planner = ShardPlanner(recipe)
    faults, splits = recipe.classes_and_splits()
    return list(planner), faults, splits


def simulate_recording(recipe: Recipe, i: int, fault: str, split: str, rtol: float | None = None) -> dict:
    """Row of recording i (pure function of recipe and i; ``rtol`` overrides the recipe's)."""
    from dataclasses import replace

    from faultgen.physics.simulate import simulate

    sc, drawn = recipe.scenario(i, fault)
    if rtol is not None:
        sc = replace(sc, rtol=rtol)
    rid = f"{recipe.dataset['name']}-{i:06d}"
    rec = simulate(sc, recording_id=rid, channels=recipe.dataset["channels"], background=recipe.background())
    row = rec.to_row()
    for c in ("x", "y", "ax", "ay", "accel"):
        if c not in recipe.dataset["channels"]:
            row.pop(c, None)
    row["split"] = split
    row["recording_index"] = i
    row["label"] = recipe.label_of(fault)  # index into the dataset's classes (manifest)
    row.update(recipe.row_columns(i))  # run_id, bearing_id, time_s, rul_s of a degradation run (else none)
    if len(recipe.fault_kinds) > 1:  # multi-label view: one 0/1 column per fault kind of the class list
        for kind, hot in zip(recipe.fault_kinds, recipe.multi_hot(fault)):
            row[f"has_{kind}"] = hot
    present = set(fault.split("+"))
    for kind, names in KIND_SIZE_PARAMETERS.items():  # kinds not simulated: sizes 0, not unused defaults
        if kind not in present:
            for name in names:
                row[name] = 0.0
    for k in ("integrator_steps", "integrator_rejected"):
        row[k] = int(row[k])
    return row


def _simulate_with_retry(recipe: Recipe, i: int, fault: str, split: str):
    """(row, None, retried) or (None, failure record, True): a SimulationError is retried once with
    a tighter tolerance; a second failure is recorded with the parameters and both reasons."""
    from faultgen.errors import SimulationError

    try:
        return simulate_recording(recipe, i, fault, split), None, False
    except SimulationError as e1:
        rtol = max(MIN_RTOL, recipe.dataset["rtol"] / TIGHTER_RTOL)
        try:
            return simulate_recording(recipe, i, fault, split, rtol=rtol), None, True
        except SimulationError as e2:
            _, drawn = recipe.scenario(i, fault)
            return None, {"recording_index": int(i), "recording_id": f"{recipe.dataset['name']}-{i:06d}",
                          "split": split, "fault": fault, "parameters": _plain(drawn),
                          "reason": str(e2), "first_reason": str(e1), "retry_rtol": rtol}, True


def _plain(d):
    out = {}
    for k, v in d.items():
        if isinstance(v, (np.floating, np.integer)):
            v = v.item()
        out[k] = v if isinstance(v, (int, float, str, bool)) or v is None else str(v)
    return out


#: Recordings per worker task.  A shard is simulated in parts of this many recordings and written by
#: the parent once all its parts are in, so the workers share the last shards too: with whole
#: shards as tasks (a few per split, recordings of 12–48 kHz costing 1–4x) one worker idled while
#: the other finished, and 2 jobs ran 1.24x faster than 1 on 200 sim2real recordings.
PART_SIZE = 4


def shard_parts(plan: ShardPlan):
    """(plan, lo, hi): the parts of a shard, recordings ``plan.recordings[lo:hi]``."""
    n = len(plan.recordings)
    return [(plan, lo, min(lo + PART_SIZE, n)) for lo in range(0, n, PART_SIZE)]


_PART_RECIPES: dict = {}  # JSON text of a recipe dict -> its Recipe (this process's last few)


def part_recipe(recipe_dict: dict) -> Recipe:
    """``Recipe.from_dict(recipe_dict)``, validated once per process and recipe (a worker gets the
    same recipe with each of its parts; validating it took ~16 ms a part)."""
    key = json.dumps(recipe_dict, sort_keys=True, default=repr)
    recipe = _PART_RECIPES.get(key)
    if recipe is None:
        recipe = Recipe.from_dict(recipe_dict)
        if len(_PART_RECIPES) >= 4:
            _PART_RECIPES.pop(next(iter(_PART_RECIPES)))
        _PART_RECIPES[key] = recipe
    return recipe


def simulate_part(recipe_dict: dict, plan: ShardPlan, lo: int, hi: int, parent_pid: int | None = None) -> dict:
    """Worker: the rows of recordings ``plan.recordings[lo:hi]`` (failed ones recorded, a failure
    retried once with a tighter tolerance); nothing is written here.  ``parent_pid``: the
    generating process; a worker process ends when it dies (:func:`faultgen.dataset.workers.watch_parent`)."""
    from faultgen.dataset.workers import watch_parent

    watch_parent(parent_pid)
    recipe = part_recipe(recipe_dict)
    t0 = time.perf_counter()
    rows, failed, retried = [], [], []
    for i, fault in zip(plan.recordings[lo:hi], plan.faults[lo:hi]):
        row, fail, was_retried = _simulate_with_retry(recipe, i, fault, plan.split)
        if row is not None:
            rows.append(row)
            if was_retried:
                retried.append(int(i))
        else:
            failed.append(fail)
    return {"file": plan.filename, "lo": lo, "hi": hi, "rows": rows, "failed": failed, "retried": retried,
            "sim_wall_s": time.perf_counter() - t0}


class _ShardWriter:
    """Collects the parts of each shard (in any order) and, once a shard's parts are all in, writes
    it atomically with its provenance sidecar; returns its manifest entry (with the failed
    recordings, if any; a shard whose every recording failed is not written)."""

    def __init__(self, recipe: Recipe, out: Path, build_fp: str):
        self.recipe, self.out, self.build_fp = recipe, out, build_fp
        self.parts: dict[str, dict] = {}
        self.plans: dict[str, ShardPlan] = {}

    def expect(self, plan: ShardPlan):
        self.plans[plan.filename] = plan
        self.parts[plan.filename] = {}

    def add(self, part: dict) -> dict | None:
        name = part["file"]
        got = self.parts[name]
        got[part["lo"]] = part
        plan = self.plans[name]
        if sum(p["hi"] - p["lo"] for p in got.values()) < len(plan.recordings):
            return None
        del self.parts[name], self.plans[name]
        return self._write(plan, [got[lo] for lo in sorted(got)])

    def _write(self, plan: ShardPlan, parts: list) -> dict:
        from faultgen.io.parquet import sha256_file, write_json_atomic, write_rows

        t0 = time.perf_counter()
        rows = [r for p in parts for r in p["rows"]]
        failed = [f for p in parts for f in p["failed"]]
        retried = [i for p in parts for i in p["retried"]]
        t_sim = sum(p["sim_wall_s"] for p in parts)
        path = self.out / "data" / plan.filename
        entry = {"file": f"data/{plan.filename}", "split": plan.split, "rows": len(rows), "sha256": None,
                 "sim_wall_s": t_sim,
                 "simulated_s": sum(r["duration"] + self.recipe.dataset["settle_time"] for r in rows),
                 "failed": failed, "retried": retried}
        if rows:
            write_rows(rows, path, classes=self.recipe.classes)  # the label's class names stored with it
            entry["sha256"] = sha256_file(path)
        write_json_atomic(path.with_name(SIDECAR.format(name=plan.filename)),
                          {"build_fingerprint": self.build_fp,
                           **{k: entry[k] for k in ("file", "rows", "sha256", "failed", "retried")}})
        entry["total_wall_s"] = t_sim + time.perf_counter() - t0
        return entry


def _sha256(path) -> str:
    from faultgen.io.parquet import sha256_file

    return sha256_file(path)


# -- what in OUT is faultgen's -------------------------------------------------------------------
def _card_is_ours(out: Path, manifest: dict | None, rel: str) -> bool:
    rec = (manifest or {}).get("card_files")
    p = out / rel
    if isinstance(rec, dict):
        return rel in rec and p.is_file() and _sha256(p) == rec[rel]
    # manifests before card checksums: the card's own header / figure names
    if manifest is None:
        return False
    if rel == CARD_README:
        try:
            with open(p, encoding="utf-8") as f:
                return f.readline().startswith("# Dataset card: ")
        except (OSError, UnicodeDecodeError):
            return False
    return rel in ("card/examples.png", "card/parameters.png")


def _inventory(out: Path, planner: "ShardPlanner | None", manifest: dict | None, partial: bool):
    """(owned files, first foreign file or None): everything under ``out`` sorted into what this
    faultgen dataset (complete: manifest; unfinished: state file) wrote and what it did not."""
    owned, foreign = [], None
    listed = {Path(e["file"]).name for e in (manifest or {}).get("shards", []) if isinstance(e, dict)
              and isinstance(e.get("file"), str)}
    for p in sorted(out.rglob("*")):
        rel = p.relative_to(out).as_posix()
        if p.is_dir() and not p.is_symlink():
            if rel in ("data", "card"):
                continue
            ok = False
        elif rel in (MANIFEST, STATE_FILE) or (rel.startswith(".") and rel.endswith(".tmp") and "/" not in rel):
            ok = p.is_file() and not p.is_symlink()
        elif rel.startswith("data/"):
            name = rel[5:]
            if p.is_symlink() or "/" in name:
                ok = False
            elif name.startswith(".") and (name.endswith(".tmp") or (name.endswith(".parquet.json"))):
                ok = True  # temp files of a killed writer, provenance sidecars
            elif name.endswith(".parquet"):
                ok = name in listed or (partial and planner is not None and _is_faultgen_parquet(p))
            else:
                ok = False
        elif rel == CARD_README or rel.startswith("card/"):
            ok = _card_is_ours(out, manifest, rel)
        else:
            ok = False
        if ok:
            owned.append(p)
        elif foreign is None:
            foreign = p
    return owned, foreign


def _is_faultgen_parquet(p: Path) -> bool:
    """A Parquet file faultgen wrote (its key-value metadata), readable or not."""
    import pyarrow.parquet as pq

    try:
        return b"faultgen_schema_version" in (pq.read_schema(p).metadata or {})
    except Exception:  # noqa: BLE001 - a truncated shard of a killed run has no footer
        sc = p.with_name(SIDECAR.format(name=p.name))
        return sc.exists()


def _first_file(out: Path):
    """The first thing under ``out`` other than empty folders (None: nothing)."""
    for dirpath, dirnames, filenames in os.walk(out):
        for n in sorted(filenames):
            return Path(dirpath) / n
        for n in sorted(dirnames):
            if os.path.islink(os.path.join(dirpath, n)):
                return Path(dirpath) / n
    return None


def _refuse_foreign(out: Path, foreign: Path, what: str):
    kind = "folder" if foreign.is_dir() else "file"
    raise FaultgenError(f"{out} holds {kind} {foreign} that faultgen did not write; {what} "
                        "(faultgen only removes or replaces what it wrote: move it away or choose another --out)")


def _remove(owned, out: Path):
    for p in sorted(owned, key=lambda q: len(q.parts), reverse=True):
        if p.is_file() or p.is_symlink():
            p.unlink()
    for sub in ("card", "data"):
        d = out / sub
        if d.is_dir() and not any(d.iterdir()):
            d.rmdir()


def _check_scheduler(scheduler: str):
    """Fail fast (a few seconds, one line) when the Dask scheduler cannot be reached."""
    import socket
    from urllib.parse import urlparse

    u = urlparse(scheduler if "://" in scheduler else f"tcp://{scheduler}")
    try:
        host, port = u.hostname, u.port
    except ValueError:
        host = port = None
    if u.scheme not in ("tcp", "tls") or not host or not port:
        raise ParameterError("scheduler", scheduler, "must be a Dask scheduler address tcp://HOST:PORT")
    try:
        with socket.create_connection((host, port), timeout=SCHEDULER_TIMEOUT_S) as s:
            if u.scheme == "tcp":
                _check_handshake(s, scheduler)
    except OSError as e:
        raise FaultgenError(f"cannot reach the Dask scheduler at {scheduler}: {e.strerror or e}") from None


#: Seconds the TCP connect and the scheduler's first message may take each.
SCHEDULER_TIMEOUT_S = 3.0


def _check_handshake(s, scheduler: str):
    """A Dask scheduler speaks first: an 8-byte message length, an 8-byte frame count, then the
    frames (all little-endian).  A server that says nothing within :data:`SCHEDULER_TIMEOUT_S`
    (an HTTP server waits for a request) or whose first bytes are no such header is refused."""
    import socket
    import struct

    head = b""
    try:
        while len(head) < 16:
            chunk = s.recv(16 - len(head))
            if not chunk:
                break
            head += chunk
    except socket.timeout:
        pass
    if len(head) < 16:
        raise FaultgenError(f"{scheduler} is not a Dask scheduler: it sent no handshake within "
                            f"{SCHEDULER_TIMEOUT_S:g} s (an HTTP or other server?)")
    length, n_frames = struct.unpack("<QQ", head)
    if not (16 <= length < 1 << 20 and 1 <= n_frames <= 64):
        raise FaultgenError(f"{scheduler} is not a Dask scheduler: its first bytes {head[:8]!r} are not a "
                            "Dask handshake")


def generate(recipe: Recipe, out, jobs: int = 1, backend: str = "loky", scheduler: str | None = None,
             overwrite: bool = False, progress: bool = True, make_card: bool = True,
             max_failures: int | None = None, log=None) -> dict:
    """Generate the dataset of ``recipe`` into ``out``; returns the manifest (dict).

    Deterministic: the same recipe gives byte-identical shards whatever ``jobs``/``backend``.
    Resumable: a shard of an unfinished run is kept only if its sidecar's build fingerprint (recipe,
    faultgen version, schema version) and sha256 match; otherwise the reason is logged and the
    shard is regenerated.  Safe: ``out`` must be empty or a faultgen dataset; ``overwrite`` removes
    only what faultgen wrote; anything else in ``out`` is refused, naming it.
    Failures: a recording whose simulation fails twice (second try with a tighter tolerance) is
    listed under ``manifest["failed"]``; more than ``max_failures`` aborts (FaultgenError) with the
    finished shards kept for a resume.
    """
    if log is None:
        def log(msg):
            print(f"faultgen generate: {msg}", file=sys.stderr)
    if backend not in ("loky", "dask", "sequential"):
        raise ParameterError("backend", backend, "must be 'loky', 'dask' or 'sequential'")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ParameterError("jobs", jobs, "must be an integer >= 1")
    if max_failures is not None and (isinstance(max_failures, bool) or not isinstance(max_failures, int)
                                     or max_failures < 0):
        raise ParameterError("max_failures", max_failures, "must be an integer >= 0")
    from faultgen.io.sizes import check_recipe_disk, check_recipe_fits

    if scheduler is not None and backend != "dask":
        raise ParameterError("scheduler", scheduler, "needs --backend dask")
    check_recipe_fits(recipe, jobs if scheduler is None else 0)  # before anything is created
    check_recipe_disk(recipe, out)
    client = None
    if scheduler is not None:
        client = _connect_scheduler(scheduler)  # before anything is written: fail fast, no partial output
    try:
        return _generate(recipe, out, jobs, backend, client, overwrite, progress, make_card, max_failures, log)
    finally:
        if client is not None:
            client.close()


class _NoBar:
    """Stands in for the progress bar when there is none (tqdm is not imported then)."""

    def update(self, n=1):
        pass

    def set_postfix(self, **kw):
        pass

    def close(self):
        pass


def _warm_up(recipe: Recipe, pending: ShardPlan, in_process: bool, log):
    """Compile the numba core here once (or find it cached) before any worker starts.  With
    workers (``in_process`` False) a cached core is checked without importing the simulator
    (scipy: ~2 CPU s that the starting workers would compete with on a small machine)."""
    if not in_process:
        try:
            from faultgen.core.dynamics import cache_ready
            from faultgen.core.signals import KERNELS

            if cache_ready(recipe.scenario(pending.recordings[0], pending.faults[0])[0].integrator, also=KERNELS):
                return
        except Exception:  # noqa: BLE001 - the core's cache check moved or failed: warm_up decides
            pass
    from faultgen.physics.simulate import warm_up

    try:
        warm_up(recipe.scenario(pending.recordings[0], pending.faults[0])[0], log=log)
    except Exception:  # noqa: BLE001 - a recording that cannot simulate fails in its worker, as before
        pass


def _generate(recipe, out, jobs, backend, client, overwrite, progress, make_card, max_failures, log):
    from faultgen.io.parquet import check_output_dir, write_json_atomic

    out = Path(out)
    manifest_path = out / MANIFEST
    state_path = out / STATE_FILE
    fp, bfp = recipe.fingerprint(), build_fingerprint(recipe)
    if out.exists() and not out.is_dir():
        raise FaultgenError(f"output folder {out} is a file")

    planner = ShardPlanner(recipe)
    old_manifest = None
    if manifest_path.is_file():
        from faultgen.io.parquet import read_json

        old_manifest = read_json(manifest_path)
        if not isinstance(old_manifest, dict) or "recipe_fingerprint" not in old_manifest:
            _refuse_foreign(out, manifest_path, "it is not a faultgen manifest")
    partial = state_path.is_file()
    if out.is_dir() and old_manifest is None and not partial:
        foreign = _first_file(out)  # not a faultgen dataset: it must be empty
        if foreign is not None:
            _refuse_foreign(out, foreign, "it is not a faultgen dataset (no manifest.json), refusing to write here")
    elif out.is_dir():
        owned, foreign = _inventory(out, planner, old_manifest, partial)
        if foreign is not None:
            _refuse_foreign(out, foreign, "refusing to write here" if not overwrite else "not overwriting")
        if old_manifest is not None and not overwrite:
            raise FaultgenError(f"{out} already holds a complete dataset (manifest.json); pass --overwrite to replace it")
        if partial and not overwrite:
            from faultgen.io.parquet import read_json

            prev = read_json(state_path)
            if not isinstance(prev, dict) or prev.get("fingerprint") != fp:
                src = prev.get("source") if isinstance(prev, dict) else None
                raise FaultgenError(f"{out} holds a partial dataset of another recipe ({src}); "
                                    f"pass --overwrite to discard it or choose another --out")
        if overwrite:
            if not os.access(out, os.W_OK | os.X_OK):
                raise FaultgenError(f"output folder {out} is read-only")
            try:
                _remove(owned, out)
            except OSError as e:
                raise FaultgenError(f"cannot remove the old dataset in {out}: {e.strerror} ({e.filename})") from None
    check_output_dir(out / "data")
    data = out / "data"
    for tmp in data.glob(".*.tmp"):  # leftovers of a killed writer
        tmp.unlink()
    for tmp in out.glob(".*.tmp"):
        tmp.unlink()
    write_json_atomic(state_path, {"fingerprint": fp, "build_fingerprint": bfp, "source": recipe.source})

    # resume: accept a shard only with a matching sidecar (build fingerprint, sha256)
    done, todo_names = [], set()
    present = {p.name for p in data.glob("*.parquet")} | {p.name[1:-5] for p in data.glob(".*.parquet.json")}
    for name in sorted(present):
        plan = planner.by_name(name)
        shard, sc = data / name, data / SIDECAR.format(name=name)
        if plan is None:  # a faultgen shard of another plan (another recipe)
            log(f"removing {shard}: not a shard of this recipe")
            shard.unlink(missing_ok=True)
            sc.unlink(missing_ok=True)
            continue
        reason = _resume_problem(shard, sc, bfp, len(plan.recordings))
        if reason is None:
            from faultgen.io.parquet import read_json

            meta = read_json(sc)
            done.append({"file": f"data/{name}", "split": plan.split, "rows": meta["rows"], "sha256": meta["sha256"],
                         "failed": meta.get("failed", []), "retried": meta.get("retried", []), "resumed": True})
        else:
            log(f"regenerating {shard}: {reason}")
            shard.unlink(missing_ok=True)
            sc.unlink(missing_ok=True)
            todo_names.add(name)
    done_names = {Path(e["file"]).name for e in done}
    n_total = recipe.dataset["recordings"]
    n_done = sum(len(planner.by_name(Path(e["file"]).name).recordings) for e in done)
    t0 = time.perf_counter()
    entries = list(done)
    n_failed = [sum(len(e["failed"]) for e in done)]
    if max_failures is not None and n_failed[0] > max_failures:
        raise FaultgenError(f"{n_failed[0]} recordings failed in the resumed shards, more than --max-failures "
                            f"{max_failures}")
    rd = recipe.to_dict()
    writer = _ShardWriter(recipe, out, bfp)

    def parts():  # every part of every shard to do, in shard order
        for p in planner:
            if p.filename not in done_names:
                writer.expect(p)
                yield from shard_parts(p)

    in_process = backend == "sequential" or (jobs == 1 and backend == "loky")
    pending = next((p for p in planner if p.filename not in done_names), None)
    if pending is not None:
        _warm_up(recipe, pending, in_process, log)
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=n_total, initial=n_done, unit="rec", desc=f"generate {recipe.dataset['name']}",
                   smoothing=0.1, dynamic_ncols=True)
    else:
        bar = _NoBar()
    try:
        if True:  # parts() is empty when everything was resumed
            if in_process:
                results = (simulate_part(rd, *task) for task in parts())
                _consume(results, writer, entries, bar, n_failed, max_failures)
            elif backend == "loky":
                import joblib

                tasks = (joblib.delayed(simulate_part)(rd, *task, parent_pid=os.getpid()) for task in parts())
                par = joblib.Parallel(n_jobs=jobs, backend="loky", return_as="generator_unordered")
                _consume(par(tasks), writer, entries, bar, n_failed, max_failures)
            else:
                import joblib

                tasks = (joblib.delayed(simulate_part)(rd, *task) for task in parts())
                _run_dask(tasks, jobs, client, writer, entries, bar, n_failed, max_failures)
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    manifest = _manifest(recipe, planner, entries, wall)
    if make_card and any(e["rows"] for e in entries):
        from faultgen.dataset.card import write_card

        try:
            write_card(out, manifest)
        except OSError as e:
            raise FaultgenError(f"cannot write the dataset card in {out}: {e.strerror} ({e.filename})") from None
        manifest["card_files"] = {p.relative_to(out).as_posix(): _sha256(p)
                                  for p in [out / CARD_README, *sorted((out / "card").glob("*"))] if p.is_file()}
    write_json_atomic(manifest_path, manifest)
    for sc in data.glob(".*.parquet.json"):
        sc.unlink()
    state_path.unlink(missing_ok=True)
    return manifest


def _resume_problem(shard: Path, sidecar: Path, bfp: str, n_planned: int) -> str | None:
    """Why an existing shard cannot be kept (None = keep it)."""
    from faultgen.io.parquet import read_json

    if not sidecar.is_file():
        return "no provenance record (written by a writer that was killed, or not by this run)"
    try:
        meta = read_json(sidecar)
    except FaultgenError:
        return "its provenance record is unreadable"
    if not isinstance(meta, dict):
        return "its provenance record is not a JSON object"
    if meta.get("build_fingerprint") != bfp:
        return "written by another recipe or faultgen/schema version (build fingerprint differs)"
    rows, sha = meta.get("rows"), meta.get("sha256")
    if not isinstance(rows, int) or rows + len(meta.get("failed", [])) != n_planned:
        return "its provenance record does not match the planned recordings"
    if rows == 0:
        return None if not shard.exists() else "a shard of failed recordings should not exist"
    if not shard.is_file():
        return "the shard file is missing"
    if _sha256(shard) != sha:
        return "checksum mismatch (truncated or modified)"
    return None


def _consume(results, writer, entries, bar, n_failed, max_failures):
    """Feed the parts to ``writer`` as they come in; one manifest entry per shard written."""
    for part in results:
        bar.update(len(part["rows"]) + len(part["failed"]))
        e = writer.add(part)
        if e is not None:
            entries.append(e)
            if e.get("sim_wall_s") and e["total_wall_s"] > 0:
                bar.set_postfix(sim_s_per_wall_s=f"{e['simulated_s'] / e['total_wall_s']:.1f}")
        n_failed[0] += len(part["failed"])
        if max_failures is not None and n_failed[0] > max_failures:
            if hasattr(results, "close"):
                results.close()
            f = part["failed"][-1]
            raise FaultgenError(
                f"aborted: {n_failed[0]} recordings failed to simulate, more than --max-failures {max_failures} "
                f"(last: {f['recording_id']}: {f['reason']}); the {len(entries)} finished shards are kept, "
                "rerun the same command to resume")


def _connect_scheduler(scheduler: str):
    """A Dask client of ``scheduler`` or a one-line FaultgenError within ~8 s (TCP probe, then the
    Dask handshake with a timeout; whatever the handshake raises — a non-Dask server can make it
    ask for exabytes — is reported, not raised)."""
    _check_scheduler(scheduler)
    from dask.distributed import Client

    try:
        return Client(scheduler, timeout=5)
    except Exception as e:  # noqa: BLE001 - OSError, TimeoutError, MemoryError from a foreign server...
        msg = str(e).splitlines()[0][:200] if str(e) else ""
        raise FaultgenError(f"cannot connect to the Dask scheduler at {scheduler} "
                            f"({type(e).__name__}{': ' + msg if msg else ''}); is it a Dask scheduler?") from None


def _run_dask(tasks, jobs, client, writer, entries, bar, n_failed, max_failures):
    import joblib
    from dask.distributed import Client, LocalCluster

    cluster = None
    if client is None:
        cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        with joblib.parallel_config(backend="dask"):
            par = joblib.Parallel(n_jobs=-1, return_as="generator_unordered")
            _consume(par(tasks), writer, entries, bar, n_failed, max_failures)
    finally:
        if cluster is not None:  # a client of the user's scheduler is closed by generate()
            client.close()
            cluster.close()


def _versions() -> dict:
    import numba
    import numpy
    import pyarrow
    import scipy

    from faultgen import __version__

    return {"faultgen": __version__, "python": platform.python_version(), "numpy": numpy.__version__,
            "scipy": scipy.__version__, "numba": numba.__version__, "pyarrow": pyarrow.__version__}


def _manifest(recipe, planner, entries, wall) -> dict:
    from faultgen.io.schema import CHANNELS, SCHEMA_VERSION

    def order(e):
        return planner.by_name(Path(e["file"]).name).order

    entries = sorted(entries, key=order)
    new = [e for e in entries if not e.get("resumed")]
    sim_s = sum(e.get("simulated_s", 0.0) for e in new)
    sim_wall = sum(e.get("sim_wall_s", 0.0) for e in new)
    tot_wall = sum(e.get("total_wall_s", 0.0) for e in new)
    failed = [f for e in entries for f in e.get("failed", [])]
    m = {
        "name": recipe.dataset["name"],
        "recipe": recipe.to_dict(),
        "recipe_source": recipe.source,
        "recipe_fingerprint": recipe.fingerprint(),
        "build_fingerprint": build_fingerprint(recipe),
        "versions": _versions(),
        "schema_version": SCHEMA_VERSION,
        "channels": recipe.dataset["channels"],
        "channel_units": {c: CHANNELS[c][0] for c in recipe.dataset["channels"]},
        "fs": recipe.dataset["fs"],
        "window": recipe.dataset["window"],
        "recordings": recipe.dataset["recordings"],
        "classes": recipe.classes,
        "fault_kinds": recipe.fault_kinds,
        "class_counts": planner.class_counts(),
        "shards": [{k: e[k] for k in ("file", "split", "rows", "sha256")} for e in entries if e["rows"]],
        "generation": {
            "wall_s": wall, "shards_written": len(new), "shards_resumed": len(entries) - len(new),
            "simulated_s": sim_s, "simulated_s_per_wall_s": sim_s / wall if wall > 0 else None,
            "fraction_outside_simulation": (1 - sim_wall / tot_wall) if tot_wall > 0 else None,
        },
    }
    if failed:
        m["failed"] = failed
        m["failed_shards"] = [e["file"] for e in entries if not e["rows"]]
        m["recordings_written"] = sum(e["rows"] for e in entries)
        for f in failed:  # class counts describe what is in the shards
            m["class_counts"][f["split"]][f["fault"]] -= 1
    retried = sorted(i for e in entries for i in e.get("retried", []))
    if retried:
        m["retried_with_tighter_tolerance"] = retried
    return m


def summary(manifest: dict) -> str:
    g = manifest["generation"]
    lines = [f"dataset '{manifest['name']}': {manifest['recordings']} recordings in {len(manifest['shards'])} shards"]
    for s, c in manifest["class_counts"].items():
        lines.append(f"  {s:10s} " + "  ".join(f"{k} {n:6d}" for k, n in c.items()))
    rate = g["simulated_s_per_wall_s"]
    lines.append(f"  wall {g['wall_s']:.1f} s, {g['shards_written']} shards written, {g['shards_resumed']} resumed"
                 + (f", {rate:.2f} simulated s per wall s" if rate else ""))
    failed = manifest.get("failed", [])
    if failed:
        lines.append(f"  {len(failed)} recording(s) FAILED to simulate (retried once with a tighter tolerance); "
                     "listed under 'failed' in manifest.json:")
        for f in failed[:10]:
            lines.append(f"    {f['recording_id']} ({f['split']}, {f['fault']}): {f['reason']}")
        if len(failed) > 10:
            lines.append(f"    ... and {len(failed) - 10} more")
    return "\n".join(lines)


def verify(out) -> list[str]:
    """Problems found when checking the shards against the manifest (empty list = fine)."""
    from faultgen.io.dataset import forget_verified, open_dataset

    forget_verified()
    try:
        open_dataset(out, verify=True)
    except FaultgenError as e:
        return [str(e)]
    return []


if __name__ == "__main__":  # pragma: no cover
    sys.exit("use: faultgen generate RECIPE --out DIR")
