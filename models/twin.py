"""``faultgen twin``: from healthy recordings of one machine to a trained diagnosis model.

One command runs, into one folder ``OUT``:

1. **calibrate** — :func:`faultgen.realdata.calibrate.calibrate` on every healthy recording
   (``OUT/calibration/healthy-<k>.toml``), merged into ``OUT/calibration.toml`` (each fitted key a
   uniform range over every recording's range; one recording: its fragment's ranges);
2. **recipe** — ``OUT/recipe.toml``: the machine's bearing (catalog name or geometry), its speed
   ± :data:`RPM_SPREAD`, the recordings' sampling rate, the classes, fault sizes, the
   unidentifiable housing and transmission randomized, and ``calibration = "calibration.toml"``
   (docs/datasets.md "Calibration"): the fitted chain and background replace the recipe's;
3. **generate** — :func:`faultgen.dataset.generate.generate` into ``OUT/dataset`` (without the
   dataset card, whose figures take longer than a small twin's simulation: this report stands in
   for it; ``faultgen generate OUT/recipe.toml --out DIR`` makes one);
4. **train** — :func:`models.train.train` into ``OUT`` (model folders ``OUT/<model>/``, ``OUT/metrics.json``,
   the training report ``OUT/training_report.md``);
5. **report** — ``OUT/report.md``: what was fitted, the synthetic test scores and the twin's healthy
   statistics (RMS, kurtosis, crest factor) beside the recordings'.

Then ``faultgen predict --model OUT/<model> --input NEW`` diagnoses new recordings of the machine.

Resumable: ``OUT/twin.json`` records each step's inputs (a digest: the healthy files' sha256 and
the settings) and outputs (sha256); a step whose outputs exist and match is skipped, and a changed
input reruns that step and the ones after it (generation also resumes per shard).  ``OUT`` must be
empty, new, or a twin folder (``twin.json``); bad input is one line naming the field, exit status
2, and nothing written.
"""
from __future__ import annotations

import hashlib
import json
import math
import shutil
import time
from pathlib import Path

import numpy as np

from faultgen.errors import FaultgenError, ParameterError

from .progress import logger

STATE_FILE = "twin.json"
REPORT_FILE = "report.md"
TRAINING_REPORT = "training_report.md"
RECIPE_FILE = "recipe.toml"
CALIBRATION_FILE = "calibration.toml"
DATASET_DIR = "dataset"
STATE_VERSION = 1
DEFAULT_CLASSES = ("healthy", "outer", "inner", "ball")
#: The twin's shaft speed: the given rpm +- this fraction (a machine's speed wanders with its load;
#: the shaft-speed estimator searches the same +-5 %).
RPM_SPREAD = 0.05
#: Outer-race spalls in the load zone of a stationary outer race (270 deg = bottom) +- 40 deg, so a
#: small twin dataset has no statically invisible spalls (no --min-visibility needed).
OUTER_ANGLE_DEG = (230.0, 310.0)
#: Window aimed at [s] (4096 samples at 12 kHz: the sim-to-real binary task's), a power of two.
WINDOW_S = 0.34


def _sha(path) -> str:
    from faultgen.io.parquet import sha256_file

    return sha256_file(path)


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()


def _row_digest(row: dict) -> str:
    """A healthy row's digest: its scalar columns and its signal's bytes."""
    h = hashlib.sha256(json.dumps({k: v for k, v in row.items() if not isinstance(v, np.ndarray)},
                                  sort_keys=True, default=str).encode())
    h.update(np.ascontiguousarray(np.asarray(row["accel"], np.float32)).tobytes())
    return h.hexdigest()


def _write_text(path: Path, text: str):
    from faultgen.io.parquet import atomic_write

    def w(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
    atomic_write(path, w)


# -- arguments ------------------------------------------------------------------------------------------
def _machine_bearing(bearing, geometry):
    """(recipe keys of the bearing, Bearing, text) from ``bearing`` (catalog name) xor ``geometry``."""
    from faultgen.physics.bearing import bearing_from_geometry, get_bearing

    if (bearing is None) == (geometry is None):
        raise ParameterError("--bearing", bearing, "give exactly one of --bearing NAME and --geometry "
                                                   "N,BALL_MM,PITCH_MM,CONTACT_DEG")
    if geometry is None:
        b = get_bearing(bearing)
        return {"bearing": bearing}, b, bearing
    b = bearing_from_geometry(geometry)
    if b.contact_angle != 0.0:
        raise ParameterError("--geometry", geometry, "the simulator's contact is radial: the contact angle must be 0 "
                                                     "(e.g. 9,7.94,39.04,0)")
    # the geometry replaces a deep-groove bearing's (its clearance and groove curvatures stay)
    keys = {"bearing": "6205-2RS", "n_balls": b.n_balls, "ball_diameter_mm": round(b.ball_diameter * 1e3, 6),
            "pitch_diameter_mm": round(b.pitch_diameter * 1e3, 6)}
    return keys, b, geometry


def _classes(classes) -> list[str]:
    from faultgen.parameters import fault_names

    names = [c.strip() for c in (classes.split(",") if isinstance(classes, str) else classes)]
    allowed = [n for n in fault_names() if "+" not in n]
    if len(names) < 2 or "healthy" not in names or len(set(names)) != len(names) \
            or any(n not in allowed for n in names):
        raise ParameterError("--classes", ",".join(names), f"must be healthy and one or more of {allowed[1:]}, "
                                                           "comma-separated, each once")
    return names


def window_for(fs: float, duration: float) -> int:
    """Window [samples]: the power of two nearest :data:`WINDOW_S` x fs, halved until a recording
    holds at least two."""
    w = 2 ** int(round(math.log2(WINDOW_S * fs)))
    while w > 64 and w > duration * fs / 2:
        w //= 2
    return int(w)


def _healthy_rows(healthy, rpm) -> list[tuple[Path, dict]]:
    """(path, row) of every healthy input: a one-row Parquet (``faultgen import``), or a real-data
    folder (index.csv) — each of its healthy rows.  Read and checked before anything is written."""
    from faultgen.realdata.calibrate import load_healthy

    if isinstance(healthy, (str, Path)):
        healthy = [healthy]
    if not healthy:
        raise ParameterError("--healthy", None, "is required: a healthy recording (one-row Parquet from faultgen "
                                                "import, or a folder with an index.csv)")
    out = []
    for h in healthy:
        p = Path(h)
        if p.is_dir():
            from faultgen.realdata.folder import import_realdata

            rows = [r for r in import_realdata(p) if r.get("fault") == "healthy" and not r.get("fault_elsewhere")]
            if not rows:
                raise ParameterError("--healthy", str(p), "must hold a healthy recording (index.csv fault = healthy)")
            out += [(p, r) for r in rows]
        else:
            out.append((p, load_healthy(p)))
    for p, r in out:
        fs = r.get("fs")
        if fs is None or not (isinstance(fs, (int, float)) and math.isfinite(fs) and fs > 0):
            raise ParameterError(f"--healthy {p}: fs", fs, "must be the recording's sampling rate in Hz")
    return out


# -- steps ----------------------------------------------------------------------------------------------
def merge_calibrations(fragments: list[Path]) -> str:
    """One calibration fragment from several: every ``[parameters]`` key a uniform range from the
    lowest to the highest value any fragment allows (a plain value where all agree); the
    ``[calibration]`` table lists the fragments."""
    import tomllib

    from faultgen.realdata.calibrate import TOML_HEADER

    params, order = {}, []
    for f in fragments:
        t = tomllib.loads(Path(f).read_text(encoding="utf-8"))
        for k, v in t.get("parameters", {}).items():
            lo, hi = (v["low"], v["high"]) if isinstance(v, dict) else (v, v)
            if k not in params:
                order.append(k)
                params[k] = (lo, hi)
            else:
                params[k] = (min(params[k][0], lo), max(params[k][1], hi))
    lines = [TOML_HEADER, f"# (merged by `faultgen twin` from {len(fragments)} healthy recordings: each key "
             "spans every recording's range)", "[calibration]",
             "fragments = [" + ", ".join(json.dumps(Path(f).as_posix()) for f in fragments) + "]", "", "[parameters]"]
    for k in order:
        lo, hi = params[k]
        lines.append(f"{k} = {lo:.6g}" if lo == hi else f'{k} = {{ dist = "uniform", low = {lo:.6g}, high = {hi:.6g} }}')
    return "\n".join(lines) + "\n"


def recipe_text(bearing_keys: dict, bearing_text: str, rpm: float, fs: float, classes, recordings: int,
                duration: float, window: int, seed: int) -> str:
    """The twin's recipe (TOML): see the module doc."""
    def v(x):
        return json.dumps(x) if isinstance(x, str) else (f"{x:.6g}" if isinstance(x, float) else str(x))

    def uni(lo, hi, dist="uniform"):
        return f'{{ dist = "{dist}", low = {lo:.6g}, high = {hi:.6g} }}'

    p = [f"{k} = {v(x)}" for k, x in bearing_keys.items()]
    p += [f"fs = {fs:.6g}",
          f"rpm = {uni(rpm * (1 - RPM_SPREAD), rpm * (1 + RPM_SPREAD))}",
          f"radial_load = {uni(20.0, 2000.0, 'loguniform')}",
          f"clearance_um = {uni(0.0, 8.0)}",
          f"disk_eccentricity_um = {uni(2.0, 100.0, 'loguniform')}",
          f"damping_ratio = {uni(0.02, 0.1)}",
          f"contact_damping = {uni(0.0, 30.0)}",
          f"cage_angle0_deg = {uni(0.0, 360.0)}",
          f"slip = {uni(0.005, 0.02)}",
          f"ball_jitter = {uni(0.0, 0.02)}",
          "# not identifiable from a healthy recording (faultgen calibrate): randomized",
          f"housing_mass = {uni(0.5, 10.0, 'loguniform')}",
          f"housing_frequency = {uni(500.0, 5000.0, 'loguniform')}",
          f"accel_gain = {uni(0.3, 3.0, 'loguniform')}",
          f"speed_fluctuation = {uni(0.0, 0.01)}",
          f"speed_fluctuation_hz = {uni(0.2, 5.0, 'loguniform')}",
          "background_periodic_share = { dist = \"choice\", values = [0.0, 0.0, 0.05, 0.2] }",
          f"background_comb_jitter = {uni(0.001, 0.02, 'loguniform')}"]
    if "outer" in classes:
        p += [f"defect_width_mm = {uni(0.1, 3.0, 'loguniform')}",
              f"defect_depth_mm = {uni(0.01, 1.0, 'loguniform')}",
              f"defect_angle_deg = {uni(*OUTER_ANGLE_DEG)}",
              'defect_profile = { dist = "choice", values = ["rectangular", "geometric"] }']
    if "inner" in classes:
        p += [f"inner_defect_width_mm = {uni(0.1, 3.0, 'loguniform')}",
              f"inner_defect_depth_mm = {uni(0.01, 1.0, 'loguniform')}",
              f"inner_defect_angle_deg = {uni(0.0, 360.0)}"]
    if "ball" in classes:
        p += [f"ball_defect_width_mm = {uni(0.1, 2.0, 'loguniform')}",
              f"ball_defect_depth_mm = {uni(0.01, 1.0, 'loguniform')}",
              f"ball_defect_phase_deg = {uni(0.0, 360.0)}"]
    head = ["# Digital twin of one machine, written by `faultgen twin` (docs/realdata.md): its bearing",
            f"# ({bearing_text}) and speed ({rpm:g} rev/min +- {RPM_SPREAD:.0%}), the measurement chain and rig",
            "# background fitted to its healthy recording(s) (calibration.toml overrides these [parameters]),",
            "# fault sizes and the housing randomized.",
            "[dataset]", 'name = "twin"', f"recordings = {recordings}",
            "classes = [" + ", ".join(json.dumps(c) for c in classes) + "]",
            "class_weights = [" + ", ".join("1" for _ in classes) + "]",
            f"duration = {duration:.6g}", "settle_time = 0.05", f"fs = {fs:.6g}", f"window = {window}",
            'channels = ["accel"]', "splits = { train = 0.7, validation = 0.15, test = 0.15 }",
            f"seed = {seed}", f'calibration = "{CALIBRATION_FILE}"', "", "[parameters]"]
    return "\n".join(head + p) + "\n"


def _time_stats(x: np.ndarray, n: int) -> dict:
    """RMS, kurtosis and crest factor (peak / RMS) of ``x`` over segments of ``n`` samples (the
    median over segments, so records of different lengths compare)."""
    x = np.asarray(x, float)
    n = max(16, min(int(n), x.size))
    segs = [x[i:i + n] for i in range(0, x.size - n + 1, n)]
    rms, kur, crest = [], [], []
    for s in segs:
        s = s - s.mean()
        r = float(np.sqrt(np.mean(s * s)))
        rms.append(r)
        kur.append(float(np.mean(s ** 4) / r ** 4) if r > 0 else float("nan"))
        crest.append(float(np.max(np.abs(s)) / r) if r > 0 else float("nan"))
    return {"rms": float(np.median(rms)), "kurtosis": float(np.median(kur)), "crest": float(np.median(crest)),
            "segments": len(segs)}


def _twin_healthy_stats(dataset: Path, n: int) -> list[dict]:
    from .data import read_split

    out = []
    for split in ("train", "validation", "test"):
        try:
            b = read_split(dataset, split, "accel")
        except FaultgenError:
            continue
        for rid, fault, x in zip(b.meta["recording_id"], b.meta["fault"], b.signals):
            if fault == "healthy":
                out.append({"recording_id": str(rid), **_time_stats(x, n)})
    return out


def _write_report(out: Path, state: dict, log) -> Path:
    import tomllib

    cal = tomllib.loads((out / CALIBRATION_FILE).read_text(encoding="utf-8"))
    metrics = json.loads((out / "metrics.json").read_text())
    s = state["settings"]
    seg = int(round(s["duration"] * s["fs"]))
    L = ["# Digital twin report", "",
         f"Machine: bearing {s['bearing']}, {s['rpm']:g} rev/min; classes {', '.join(s['classes'])}; "
         f"{s['recordings']} synthetic recordings of {s['duration']:g} s at {s['fs']:g} Hz "
         f"(`{RECIPE_FILE}`, `{DATASET_DIR}/`). Diagnose a new recording of this machine with "
         f"`faultgen predict --model {out.name}/{s['models'][0]} --input NEW.parquet` (a `faultgen import`"
         " row, or a folder with an index.csv).", "",
         "## What was fitted", "",
         f"`faultgen calibrate` on each healthy recording (`calibration/`), merged into `{CALIBRATION_FILE}`, "
         "whose ranges the recipe uses. Not identifiable from a healthy recording and randomized instead: "
         "the housing (mass, frequency) and the transmission gain.", "",
         "| recording | file | fs [Hz] | rpm | " + " | ".join(k for k in state["fitted_keys"]) + " |",
         "|---" * (4 + len(state["fitted_keys"])) + "|"]
    for h in state["healthy"]:
        frag = tomllib.loads((out / h["fragment"]).read_text(encoding="utf-8"))["calibration"]
        L.append(f"| {h['recording_id']} | `{h['file']}` | {h['fs']:g} | {frag.get('rpm', float('nan')):g} | "
                 + " | ".join(f"{frag.get('fitted_' + k, float('nan')):.4g}" for k in state["fitted_keys"]) + " |")
    L += ["", "Recipe ranges (`calibration.toml` `[parameters]`):", "", "| key | value or range |", "|---|---|"]
    for k, v in cal["parameters"].items():
        L.append(f"| {k} | {v['low']:.4g} – {v['high']:.4g} |" if isinstance(v, dict) else f"| {k} | {v:.4g} |")
    L += ["", "## Synthetic test scores", "",
          "Per recording on the synthetic test split (mean window probability; never on the real recordings): "
          f"the full training report is [{TRAINING_REPORT}]({TRAINING_REPORT}).", "",
          "| model | balanced accuracy | macro-F1 | accuracy | per-window balanced accuracy |", "|---|---|---|---|---|"]

    def f(x):
        return "n/a" if x is None else f"{x:.3f}"

    for name, r in metrics["models"].items():
        rec, win = r["test"]["recording"], r["test"]["window"]
        L.append(f"| {name} | {f(rec.get('balanced_accuracy'))} | {f(rec.get('macro_f1'))} | "
                 f"{f(rec.get('accuracy'))} | {f(win.get('balanced_accuracy'))} |")
    twin_stats = _twin_healthy_stats(out / DATASET_DIR, seg)
    L += ["", "## Healthy statistics: the twin beside the recordings", "",
          f"Housing accelerometer `accel` [m/s²], each value the median over segments of {s['duration']:g} s "
          "(the twin's recording length, so the crest factors compare); the twin: its healthy synthetic "
          "recordings (median, and the 5–95 % range over them).", "",
          "| | n | RMS [m/s²] | kurtosis | crest factor |", "|---|---|---|---|---|"]
    for h in state["healthy"]:
        st = h["stats"]
        L.append(f"| recording {h['recording_id']} | {st['segments']} seg. | {st['rms']:.4g} | {st['kurtosis']:.3g} | "
                 f"{st['crest']:.3g} |")
    if twin_stats:
        def col(k):
            v = np.array([t[k] for t in twin_stats])
            lo, md, hi = np.nanpercentile(v, [5, 50, 95])
            return f"{md:.4g} [{lo:.4g}, {hi:.4g}]"
        L.append(f"| twin (healthy, synthetic) | {len(twin_stats)} rec. | {col('rms')} | {col('kurtosis')} | "
                 f"{col('crest')} |")
    L += ["", "## Steps", "", "| step | seconds | skipped (output matched) |", "|---|---|---|"]
    for name, st in state["steps"].items():
        if name.startswith("5"):
            continue
        L.append(f"| {name} | {st.get('seconds', 0.0):.1f} | {'yes' if st.get('skipped') else 'no'} |")
    state["report_stats"] = {"twin_healthy": twin_stats}
    path = out / REPORT_FILE
    _write_text(path, "\n".join(L) + "\n")
    log(f"wrote {path}")
    return path


# -- the command ----------------------------------------------------------------------------------------
def _check_out(out: Path, inputs) -> dict | None:
    """The twin folder: new, empty, or one with ``twin.json`` (its state is returned)."""
    from faultgen.io.paths import check_output_folder
    from faultgen.io.parquet import read_json

    check_output_folder(out, inputs=inputs)
    if not out.exists():
        return None
    if not out.is_dir():
        raise FaultgenError(f"--out {out} is a file; give a folder")
    state_path = out / STATE_FILE
    if state_path.is_file():
        st = read_json(state_path)
        if not isinstance(st, dict) or st.get("version") != STATE_VERSION:
            raise FaultgenError(f"{state_path} is not a faultgen twin state (version {STATE_VERSION}); "
                                "choose another --out")
        return st
    first = next(iter(sorted(out.iterdir())), None)
    if first is not None:
        raise FaultgenError(f"--out {out} holds {first.name}, which faultgen twin did not write (no {STATE_FILE}); "
                            "choose an empty or new folder")
    return None


def twin(healthy, out, bearing: str | None = None, geometry: str | None = None, rpm: float | None = None,
         recordings: int = 400, model="logreg", duration: float = 1.0, fs: float | None = None,
         classes=DEFAULT_CLASSES, seed: int = 0, jobs: int = 1, spread: float = 0.1,
         progress: bool = True) -> dict:
    """Run the twin's steps (module doc) into ``out``; returns the state (``OUT/twin.json``).

    ``healthy``: one or more healthy recordings (one-row Parquet from ``faultgen import``, or real-data
    folders with an index.csv: their healthy rows).  ``bearing`` (catalog name) or ``geometry``
    (``'n,ball_mm,pitch_mm,0'``); ``rpm`` [rev/min] the machine's speed; ``recordings`` synthetic
    recordings of ``duration`` s at ``fs`` (default: the first healthy recording's rate);
    ``model``: a model name of ``faultgen train`` or a list (``'all'``: every one); ``spread``: the
    calibration's relative range half-width; ``jobs``: generation workers."""
    from faultgen.dataset.generate import MANIFEST, generate
    from faultgen.dataset.recipe import Recipe, check_fs_for_bearing
    from faultgen.io.parquet import read_json, write_json_atomic, write_rows
    from faultgen.parameters import PARAMETERS, from_key_value
    from faultgen.realdata.calibrate import calibrate

    from .train import _resolve_models, train

    log = logger("faultgen twin", progress)
    out = Path(out)
    # -- every input checked before anything is written ------------------------------------------------
    keys, bobj, btext = _machine_bearing(bearing, geometry)
    if rpm is None:
        raise ParameterError("--rpm", None, f"is required: the machine's shaft speed, {PARAMETERS['rpm'].describe_range()}")
    rpm = from_key_value(PARAMETERS["rpm"], rpm, "--rpm")
    classes = _classes(classes)
    names = _resolve_models(model)
    if isinstance(recordings, bool) or not isinstance(recordings, int) or recordings < 4 * len(classes):
        raise ParameterError("--recordings", recordings, f"must be an integer >= {4 * len(classes)} "
                                                         f"(4 per class: every split needs each class)")
    for name, v, lo, hi in (("--duration", duration, 0.05, 600.0), ("--spread", spread, 0.0, 0.5)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
            raise ParameterError(name, v, f"must be a number in [{lo:g}, {hi:g}]")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ParameterError("--jobs", jobs, "must be an integer >= 1")
    rows = _healthy_rows(healthy, rpm)
    state = _check_out(out, inputs=[p for p, _ in rows])
    fs = float(rows[0][1]["fs"]) if fs is None else from_key_value(PARAMETERS["fs"], fs, "--fs")
    check_fs_for_bearing(fs, bobj, rpm * (1 + RPM_SPREAD), "--fs")
    window = window_for(fs, duration)
    text = recipe_text(keys, btext, rpm, fs, classes, recordings, float(duration), window, int(seed))
    import tomllib

    d = tomllib.loads(text)
    d["dataset"].pop("calibration")
    Recipe.from_dict(d, "faultgen twin")  # the recipe's own checks (bearing limits, fs, window) up front
    healthy_ids = [r["recording_id"] for _, r in rows]
    if len(set(healthy_ids)) != len(healthy_ids):
        raise ParameterError("--healthy", healthy_ids, "must be different recordings (each id once)")

    settings = {"bearing": btext, "rpm": rpm, "fs": fs, "classes": classes, "recordings": recordings,
                "duration": float(duration), "window": window, "seed": int(seed), "spread": float(spread),
                "models": names}
    created = not out.exists()
    state = state or {"version": STATE_VERSION, "steps": {}}
    prev_steps = state.get("steps", {})
    state.update(settings=settings, steps={})
    log(f"{out}: twin of a machine with bearing {btext} at {rpm:g} rev/min from {len(rows)} healthy recording(s)")

    def done(step, key, outputs, t0, skipped):
        state["steps"][step] = {"key": key, "outputs": {str(p.relative_to(out)): _sha(p) for p in outputs},
                                "seconds": time.perf_counter() - t0, "skipped": skipped}
        write_json_atomic(out / STATE_FILE, state)

    def unchanged(step, key) -> bool:
        st = prev_steps.get(step)
        if not st or st.get("key") != key or not st.get("outputs"):
            return False
        return all((out / rel).is_file() and _sha(out / rel) == sha for rel, sha in st["outputs"].items())

    try:
        out.mkdir(parents=True, exist_ok=True)
        # 1. calibrate ---------------------------------------------------------------------------------
        t0 = time.perf_counter()
        cal_dir = out / "calibration"
        inputs = []
        for k, (p, r) in enumerate(rows):
            if p.is_dir():  # a folder's healthy row: kept as a one-row Parquet (calibrate reads one)
                src = cal_dir / f"healthy-{k}.parquet"
                inputs.append((src, r, f"{p.as_posix()} ({r.get('path')})"))
            else:
                inputs.append((p, r, p.as_posix()))
        key = _digest({"recordings": [_row_digest(r) for _, r, _ in inputs],
                       "bearing": btext, "rpm": rpm, "fs": fs, "spread": spread})
        step = "1 calibrate"
        if unchanged(step, key) and state.get("healthy"):
            log(f"step {step}: outputs match, skipped")
            done(step, key, [out / rel for rel in prev_steps[step]["outputs"]], t0, True)
        else:
            cal_dir.mkdir(exist_ok=True)
            frags, healthy_info = [], []
            for k, (p, r, label) in enumerate(inputs):
                if not p.is_file():
                    write_rows([r], p)
                frag = cal_dir / f"healthy-{k}.toml"
                log(f"step {step}: fitting the chain to {r['recording_id']} ({label})")
                rpm_k = r.get("rpm") if isinstance(r.get("rpm"), (int, float)) and math.isfinite(r.get("rpm")) else rpm
                calibrate(p, frag, bearing=bobj if geometry is not None else keys["bearing"], rpm=rpm_k, fs=fs,
                          spread=spread, overwrite=True)
                frags.append(frag)
                healthy_info.append({"recording_id": r["recording_id"], "file": label, "fs": float(r["fs"]),
                                     "fragment": str(frag.relative_to(out)),
                                     "stats": _time_stats(r["accel"], int(round(duration * float(r["fs"]))))})
            _write_text(out / CALIBRATION_FILE, _merged(out, frags))
            state["healthy"] = healthy_info
            done(step, key, [out / CALIBRATION_FILE, *frags], t0, False)
        state["fitted_keys"] = list(tomllib.loads((out / CALIBRATION_FILE).read_text())["parameters"])
        # 2. recipe --------------------------------------------------------------------------------------
        t0 = time.perf_counter()
        step = "2 recipe"
        rkey = _digest({"text": text, "calibration": _sha(out / CALIBRATION_FILE)})
        if unchanged(step, rkey) and (out / RECIPE_FILE).read_text(encoding="utf-8") == text:
            log(f"step {step}: {out / RECIPE_FILE} matches, skipped")
            skipped = True
        else:
            _write_text(out / RECIPE_FILE, text)
            log(f"step {step}: wrote {out / RECIPE_FILE}")
            skipped = False
        recipe = Recipe.load(out / RECIPE_FILE)
        done(step, rkey, [out / RECIPE_FILE], t0, skipped)
        # 3. generate ------------------------------------------------------------------------------------
        t0 = time.perf_counter()
        step = "3 generate"
        ds = out / DATASET_DIR
        gkey = recipe.fingerprint()
        man = read_json(ds / MANIFEST) if (ds / MANIFEST).is_file() else None
        if unchanged(step, gkey) and isinstance(man, dict) and man.get("recipe_fingerprint") == gkey:
            log(f"step {step}: {ds} holds this recipe's dataset, skipped")
            skipped = True
        else:
            log(f"step {step}: {recordings} recordings of {duration:g} s at {fs:g} Hz into {ds}")
            man = generate(recipe, ds, jobs=jobs, backend="sequential" if jobs == 1 else "loky",
                           overwrite=man is not None, progress=progress, make_card=False,
                           log=lambda msg: log(f"step {step}: {msg}"))
            if man.get("failed"):
                log(f"step {step}: {len(man['failed'])} recordings failed to simulate (listed in the manifest); "
                    "going on with the rest")
            skipped = False
        done(step, gkey, [ds / MANIFEST], t0, skipped)
        # 4. train ---------------------------------------------------------------------------------------
        t0 = time.perf_counter()
        step = "4 train"
        tkey = _digest({"manifest": _sha(ds / MANIFEST), "models": names, "seed": int(seed)})
        def outputs():  # every file of every model folder, the metrics and the training report
            return [f for n in names for f in sorted((out / n).rglob("*")) if f.is_file()] + \
                [out / "metrics.json", out / TRAINING_REPORT]
        if unchanged(step, tkey):
            log(f"step {step}: models {', '.join(names)} match, skipped")
            skipped = True
        else:
            log(f"step {step}: {', '.join(names)}")
            train(ds, model=names, out_dir=out, seed=int(seed), progress=progress)
            (out / "report.md").replace(out / TRAINING_REPORT)
            skipped = False
        done(step, tkey, outputs(), t0, skipped)
        # 5. report --------------------------------------------------------------------------------------
        t0 = time.perf_counter()
        state["steps"]["5 report"] = {"seconds": 0.0, "skipped": False}
        _write_report(out, state, log)
        state["steps"]["5 report"]["seconds"] = time.perf_counter() - t0
        write_json_atomic(out / STATE_FILE, state)
    except BaseException:
        if created and out.is_dir() and not (out / STATE_FILE).is_file():
            shutil.rmtree(out, ignore_errors=True)  # a new folder with no finished step: nothing left behind
        raise
    log(f"done: faultgen predict --model {out / names[0]} --input NEW.parquet")
    return state


def _merged(out: Path, frags: list[Path]) -> str:
    """The merged calibration (fragment paths relative to ``out``, where calibration.toml lives)."""
    return merge_calibrations([f.relative_to(out) for f in frags]) if len(frags) > 1 else \
        frags[0].read_text(encoding="utf-8")


# -- CLI ------------------------------------------------------------------------------------------------
def cmd_twin(a):
    st = twin(a.healthy, a.out, bearing=a.bearing, geometry=a.geometry, rpm=a.rpm, recordings=a.recordings,
              model=a.model, duration=a.duration, fs=a.fs, classes=a.classes, seed=a.seed, jobs=a.jobs,
              spread=a.spread, progress=not a.quiet)
    print(json.dumps({"out": str(a.out), "report": str(Path(a.out) / REPORT_FILE),
                      "models": [str(Path(a.out) / n) for n in st["settings"]["models"]],
                      "steps": {k: {"seconds": round(v.get("seconds", 0.0), 1), "skipped": v.get("skipped", False)}
                                for k, v in st["steps"].items()}}, indent=2))


def register(sub):
    import argparse

    from faultgen.cli import int_at_least

    from .cli import MODELS, TRUST

    s = sub.add_parser(
        "twin", help="healthy recording(s) of a machine -> calibrated twin dataset -> trained model + report",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="calibrate (each --healthy recording) -> a derived recipe (OUT/recipe.toml, calibration =\n"
                    "\"calibration.toml\") -> generate (OUT/dataset) -> train (OUT/<model>/) -> OUT/report.md (what\n"
                    "was fitted, synthetic test scores, healthy RMS / kurtosis / crest of the twin beside the\n"
                    "recording's). A rerun skips every step whose output exists and matches (OUT/twin.json).\n"
                    "Then: faultgen predict --model OUT/<model> --input NEW.parquet\n\n" + TRUST)
    s.add_argument("--healthy", action="append", required=True, metavar="REC",
                   help="a HEALTHY recording of the machine: one-row Parquet (faultgen import ...) or a folder with "
                        "an index.csv (its healthy rows); repeatable")
    s.add_argument("--bearing", default=None, help="the machine's bearing under the sensor (catalog name)")
    s.add_argument("--geometry", default=None, metavar="N,BALL_MM,PITCH_MM,0",
                   help="its geometry instead of --bearing (contact angle 0: the simulator's contact is radial)")
    s.add_argument("--rpm", type=float, required=True, help="shaft speed [rev/min]; the twin draws it +-5 %%")
    s.add_argument("--out", required=True, metavar="twin/", help="output folder (new, empty, or a twin folder to resume)")
    s.add_argument("--recordings", type=int_at_least(1), default=400, metavar="N",
                   help="synthetic recordings (default 400)")
    s.add_argument("--model", default="logreg", choices=MODELS, help="model to train (default logreg; all: every one)")
    s.add_argument("--classes", default=",".join(DEFAULT_CLASSES),
                   help=f"comma-separated classes (default {','.join(DEFAULT_CLASSES)})")
    s.add_argument("--duration", type=float, default=1.0, help="seconds per synthetic recording (default 1)")
    s.add_argument("--fs", type=float, default=None, help="sampling rate of the twin [Hz] (default: the recording's)")
    s.add_argument("--spread", type=float, default=0.1,
                   help="relative half-width of the calibrated ranges (default 0.1, faultgen calibrate --spread)")
    s.add_argument("--seed", type=int_at_least(0), default=0, help="recipe and model seed (default 0)")
    s.add_argument("--jobs", type=int_at_least(1), default=1, help="generation workers (default 1)")
    s.add_argument("--quiet", action="store_true", help="no progress output on stderr")
    s.set_defaults(func=cmd_twin)
