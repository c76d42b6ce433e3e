"""Reading faultgen datasets and row files for the models.

Dataset layout (Hugging Face style)::

    DIR/manifest.json                             # at least "channels"; "window", "fs" optional
    DIR/data/{split}-{i:05d}-of-{n:05d}.parquet   # split in train / validation / test

One Parquet row = one recording in the :mod:`faultgen.io.schema` row schema.  Only the columns a
model needs are read: the signal channel plus the scalar metadata below.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from faultgen.errors import FaultgenError
from faultgen.io.parquet import read_json

SPLITS = ("train", "validation", "test")

#: Scalar columns read along with the signal (those present in the file).
META_COLUMNS = ("recording_id", "source", "label", "fault", "fs", "rpm", "bpfo_hz", "n_balls",
                "ball_diameter", "pitch_diameter", "contact_angle", "defect_width", "snr_db",
                "duration", "seed")

#: Default channel preference when the manifest names none: the housing accelerometer a real rig
#: has, else the vertical shaft acceleration at the test bearing (an acceleration like a real
#: sensor's; the envelope baseline works markedly better on it than on displacement), else the
#: vertical shaft displacement, else the first channel.
CHANNEL_PREFERENCE = ("accel", "ay", "y")

_SHARD_RE = re.compile(r"^(?P<split>[a-z]+)-(?P<i>\d{5})-of-(?P<n>\d{5})\.parquet$")


def load_manifest(data_dir) -> dict:
    """``DIR/manifest.json`` as a dict (FaultgenError if missing or not JSON)."""
    d = Path(data_dir)
    if not d.is_dir():
        raise FaultgenError(f"dataset folder {d} does not exist")
    p = d / "manifest.json"
    if not p.is_file():
        raise FaultgenError(f"{p} not found: is {d} a faultgen dataset (faultgen generate ... --out {d})?")
    m = read_json(p)
    if not isinstance(m, dict):
        raise FaultgenError(f"{p} must hold a JSON object")
    return m


def split_files(data_dir, split: str) -> list[Path]:
    """Shard files of ``split``, sorted; FaultgenError when none exist or shards are missing."""
    if split not in SPLITS:
        raise FaultgenError(f"split = {split!r} is invalid: must be one of {SPLITS}")
    d = Path(data_dir) / "data"
    files = []
    totals = set()
    for p in sorted(d.glob(f"{split}-*-of-*.parquet")):
        m = _SHARD_RE.match(p.name)
        if m and m["split"] == split:
            files.append((int(m["i"]), p))
            totals.add(int(m["n"]))
    if not files:
        raise FaultgenError(f"no '{split}' shards in {d} (expected {split}-00000-of-NNNNN.parquet)")
    if len(totals) != 1:
        raise FaultgenError(f"'{split}' shards in {d} disagree on the shard count: {sorted(totals)}")
    n = totals.pop()
    have = sorted(i for i, _ in files)
    if have != list(range(n)):
        missing = sorted(set(range(n)) - set(have))
        raise FaultgenError(f"'{split}' split in {d} is incomplete: shards {missing[:5]} of {n} missing")
    return [p for _, p in sorted(files)]


def file_columns(path) -> list[str]:
    try:
        return pq.read_schema(path).names
    except (OSError, pa.ArrowException) as e:
        raise FaultgenError(f"cannot read Parquet file {path}: {e}") from None


def default_channel(manifest: dict | None, columns) -> str:
    """Channel a model uses unless told otherwise.

    The manifest's ``"default_channel"`` (or ``"channel"``) wins if it names an available column;
    otherwise the first of :data:`CHANNEL_PREFERENCE` present, otherwise the first signal channel.
    """
    from faultgen.io.schema import CHANNELS

    columns = list(columns)
    manifest = manifest or {}
    avail = [c for c in manifest.get("channels", columns) if c in columns] or \
        [c for c in CHANNELS if c in columns]
    for key in ("default_channel", "channel"):
        c = manifest.get(key)
        if isinstance(c, str) and c in columns:
            return c
    for c in CHANNEL_PREFERENCE:
        if c in avail:
            return c
    if avail:
        return avail[0]
    raise FaultgenError(f"no signal channel ({', '.join(CHANNELS)}) among the columns {columns}")


@dataclass
class RowBatch:
    """Recordings read from Parquet: scalar metadata (one DataFrame row per recording) and the
    chosen channel's signals (float32 arrays, one per recording)."""

    meta: pd.DataFrame
    signals: list
    channel: str

    def __len__(self) -> int:
        return len(self.signals)


def _signal_arrays(col: pa.ChunkedArray, ids) -> list:
    out = []
    for chunk in col.chunks:
        if not (pa.types.is_list(chunk.type) or pa.types.is_large_list(chunk.type)):
            raise FaultgenError(f"signal column has type {chunk.type}, expected list<float32>")
        vals = chunk.values.to_numpy(zero_copy_only=False).astype(np.float32, copy=False)
        offs = chunk.offsets.to_numpy()
        valid = chunk.is_valid().to_numpy(zero_copy_only=False)
        for k in range(len(chunk)):
            out.append(vals[offs[k]:offs[k + 1]] if valid[k] else None)
    for s, rid in zip(out, ids):
        if s is None:
            raise FaultgenError(f"recording {rid!r} has no samples in the chosen channel")
    return out


def read_files(paths, channel: str | None = None, manifest: dict | None = None) -> RowBatch:
    """Read Parquet row files (same schema) into a :class:`RowBatch` of ``channel``.

    ``channel=None`` picks :func:`default_channel`.  Missing metadata columns become NaN/None.
    """
    paths = [Path(p) for p in ([paths] if isinstance(paths, (str, Path)) else paths)]
    if not paths:
        raise FaultgenError("no Parquet files to read")
    metas, signals = [], []
    for p in paths:
        if not p.is_file():
            raise FaultgenError(f"input file {p} does not exist")
        cols = file_columns(p)
        ch = channel or default_channel(manifest, cols)
        if ch not in cols:
            from faultgen.io.schema import CHANNELS

            have = [c for c in CHANNELS if c in cols]
            hint = f"; choose one of {have} with --channel" if have else ""
            raise FaultgenError(f"{p} has no channel {ch!r} (signal channels here: {have or 'none'}{hint})")
        channel = ch
        want = [c for c in META_COLUMNS if c in cols] + [ch]
        try:
            t = pq.read_table(p, columns=want)
        except (OSError, pa.ArrowException) as e:
            raise FaultgenError(f"cannot read Parquet file {p}: {e}") from None
        meta = t.drop_columns([ch]).to_pandas()
        if "recording_id" not in meta:
            meta["recording_id"] = [f"{p.stem}:{i}" for i in range(len(meta))]
        meta["recording_id"] = meta["recording_id"].astype(str)
        signals.extend(_signal_arrays(t.column(ch), meta["recording_id"]))
        metas.append(meta)
    meta = pd.concat(metas, ignore_index=True)
    for c in META_COLUMNS:
        if c not in meta:
            meta[c] = None if c in ("source", "fault") else np.nan
    if meta["label"].isna().any():
        fill = meta["fault"].map({"healthy": 0, "outer": 1}).fillna(-1)
        meta["label"] = meta["label"].fillna(fill)
    meta["label"] = pd.to_numeric(meta["label"], errors="coerce").fillna(-1).astype(int)
    for c in ("fs", "rpm", "bpfo_hz", "ball_diameter", "pitch_diameter", "contact_angle",
              "defect_width", "snr_db", "n_balls"):
        meta[c] = pd.to_numeric(meta[c], errors="coerce").astype(float)
    return RowBatch(meta, signals, channel)


def read_split(data_dir, split: str, channel: str | None = None) -> RowBatch:
    """All rows of one split of a dataset folder."""
    manifest = load_manifest(data_dir)
    return read_files(split_files(data_dir, split), channel=channel, manifest=manifest)


def manifest_fs(manifest: dict) -> float | None:
    fs = manifest.get("fs")
    try:
        fs = float(fs)
    except (TypeError, ValueError):
        return None
    return fs if math.isfinite(fs) and fs > 0 else None
