"""Parquet helpers: atomic writes (temp name + rename) so no partial file is ever left behind."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from faultgen.io import schema

#: zstd, one recording per row group: random access to a recording decodes only that recording.
COMPRESSION = "zstd"
ROW_GROUP_SIZE = 1


def write_table_atomic(table: pa.Table, path, row_group_size: int = ROW_GROUP_SIZE) -> Path:
    """Write ``table`` to ``path`` via a temporary file in the same folder, then rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        pq.write_table(table, tmp, compression=COMPRESSION, row_group_size=row_group_size)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_rows(rows, path) -> Path:
    """Rows (dicts, signals as arrays) -> one Parquet file in faultgen's schema, atomically."""
    return write_table_atomic(schema.rows_to_table(list(rows)), path)


def read_rows(path, columns=None) -> list[dict]:
    """Parquet file -> list of row dicts with channels as float32 numpy arrays."""
    import numpy as np

    table = pq.read_table(path, columns=columns)
    rows = table.to_pylist()
    for r in rows:
        for c in schema.CHANNELS:
            if r.get(c) is not None:
                r[c] = np.asarray(r[c], dtype=np.float32)
    return rows


def read_json(path):
    """A JSON file -> object; a missing or corrupt file is a FaultgenError naming it."""
    import json

    from faultgen.errors import FaultgenError

    try:
        return json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise FaultgenError(f"{path} is not a readable JSON file ({type(e).__name__}: {e})") from None
