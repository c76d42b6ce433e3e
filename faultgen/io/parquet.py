"""The one Parquet I/O module: row files and dataset shards are written and read only here.

Writes are atomic (temporary name in the destination folder + ``os.replace``) so no partial file
is ever left behind, and the result has normal permissions (``0666 & ~umask``, like ``open``).
Every failure to write or read is a :class:`~faultgen.errors.FaultgenError` naming the file.
Reading whole datasets (manifest, completeness, checksums) is :mod:`faultgen.io.dataset`.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from faultgen.errors import FaultgenError
from faultgen.io import schema

#: One recording per row group: random access to a recording decodes only that recording.  The
#: signal columns (lists) are dictionary-encoded and zstd-compressed (the ADC's levels repeat); the
#: scalar columns, one value per column chunk, are stored plain and uncompressed, with statistics
#: (a dictionary page and a zstd frame per value cost half a shard's write time and add bytes).
COMPRESSION = "zstd"
ROW_GROUP_SIZE = 1


def write_options(schema_: pa.Schema) -> dict:
    """``pq.write_table`` keywords for a table of ``schema_``: compression and dictionary encoding
    per column (see :data:`COMPRESSION`), keyed by Parquet leaf path (a list column's values are
    ``NAME.list.element`` in the compliant nested layout pyarrow writes)."""
    def is_list(t):
        return pa.types.is_list(t) or pa.types.is_large_list(t) or pa.types.is_fixed_size_list(t)
    paths = {f.name: f"{f.name}.list.element" if is_list(f.type) else f.name for f in schema_}
    lists = [paths[f.name] for f in schema_ if is_list(f.type)]
    return {"compression": {p: COMPRESSION if p in lists else "none" for p in paths.values()},
            "use_dictionary": lists}


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def _os_reason(e: OSError) -> str:
    return e.strerror or type(e).__name__


def _probe(folder: Path, target: Path):
    """Really try to create (and at once remove) a folder in ``folder``: ``os.access`` says yes to
    root on read-only mounts and /sys.  Leaves nothing behind."""
    try:
        d = tempfile.mkdtemp(prefix=".faultgen-probe-", dir=folder)
        os.rmdir(d)
    except OSError as e:
        raise FaultgenError(f"cannot write {target}: folder {folder} is not writable ({_os_reason(e)})") from None


def check_output_file(path, create: bool = False) -> Path:
    """FaultgenError (one line) unless ``path`` can be created as a regular file: not a folder, the
    parent not a file, the nearest existing folder writable.  ``create`` makes the missing parent
    folders (otherwise nothing is created: a check before any work)."""
    path = Path(path)
    if path.is_dir():
        raise FaultgenError(f"output {path} is a directory; give a file name (e.g. {path}/rows.parquet)")
    parent = path.parent
    for p in [parent, *parent.parents]:
        if p.exists():
            if not p.is_dir():
                raise FaultgenError(f"cannot write {path}: {p} is a file, not a folder")
            if not os.access(p, os.W_OK | os.X_OK):
                raise FaultgenError(f"cannot write {path}: folder {p} is read-only")
            if not create:
                _probe(p, path)
            break
    if not create:
        return path
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise FaultgenError(f"cannot create folder {parent} for {path}: {_os_reason(e)}") from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise FaultgenError(f"cannot write {path}: folder {parent} is read-only")
    return path


def check_output_dir(path, create: bool = True) -> Path:
    """FaultgenError (one line) unless ``path`` is (or can be created as) a writable folder;
    ``create=False`` only checks."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise FaultgenError(f"output folder {path} is a file")
    for p in path.parents:
        if p.exists():
            if not p.is_dir():
                raise FaultgenError(f"cannot create {path}: {p} is a file, not a folder")
            if not path.exists() and not os.access(p, os.W_OK | os.X_OK):
                raise FaultgenError(f"cannot create {path}: folder {p} is read-only")
            break
    if not create:
        _probe(path if path.is_dir() else next(q for q in path.parents if q.exists()), path)
        return path
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise FaultgenError(f"cannot create output folder {path}: {_os_reason(e)}") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise FaultgenError(f"output folder {path} is read-only")
    return path


def atomic_write(path, write, mode: int = 0o666) -> Path:
    """Call ``write(tmp_path)`` then move ``tmp_path`` onto ``path``; the temp file is removed on
    any failure.  The final file gets ``mode & ~umask`` (mkstemp alone would give 0600)."""
    path = check_output_file(path, create=True)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as e:
        raise FaultgenError(f"cannot write {path}: {_os_reason(e)}") from None
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, mode & ~_umask())
        os.replace(tmp, path)
    except OSError as e:
        _unlink(tmp)
        raise FaultgenError(f"cannot write {path}: {_os_reason(e)}") from None
    except BaseException:
        _unlink(tmp)
        raise
    return path


def _unlink(p):
    try:
        os.unlink(p)
    except FileNotFoundError:
        pass


def write_table_atomic(table: pa.Table, path, row_group_size: int = ROW_GROUP_SIZE) -> Path:
    """Write ``table`` to ``path`` (:func:`write_options`, ``row_group_size`` rows per group) atomically."""
    return atomic_write(path, lambda tmp: pq.write_table(table, tmp, row_group_size=row_group_size,
                                                         **write_options(table.schema)))


def write_json_atomic(path, obj) -> Path:
    text = json.dumps(obj, indent=2, default=str)

    def w(tmp):
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
    return atomic_write(path, w)


def rows_table(rows: list[dict], classes=None) -> pa.Table:
    """Row dicts -> Table in faultgen's schema.  Rows may carry different extra columns (real-data
    importers): the union of columns is taken, nulls where a row lacks one, original row order.
    ``classes``: the names the rows' ``label`` indexes (a dataset's; default the canonical list),
    stored on the ``label`` field (:func:`faultgen.io.schema.label_classes`)."""
    rows = list(rows)
    if not rows:
        raise FaultgenError("no rows to write")
    groups: dict[tuple, list] = {}
    for i, r in enumerate(rows):
        groups.setdefault(tuple(r), []).append(i)
    if len(groups) == 1:
        return schema.rows_to_table(rows, classes)
    tables = [schema.rows_to_table([rows[i] for i in idx], classes) for idx in groups.values()]
    t = pa.concat_tables(tables, promote_options="permissive")
    t = t.take(np.argsort(np.concatenate([np.asarray(v) for v in groups.values()]), kind="stable"))
    names = t.column_names
    order = ([c for c in schema.CORE_COLUMNS if c in names]
             + sorted(c for c in names if c not in schema.CORE_COLUMNS and c not in schema.CHANNELS)
             + [c for c in schema.CHANNELS if c in names])
    t = t.select(order).replace_schema_metadata({"faultgen_schema_version": str(schema.SCHEMA_VERSION)})
    return schema.with_label_classes(t, classes)


def write_rows(rows, path, row_group_size: int = ROW_GROUP_SIZE, classes=None) -> Path:
    """Rows (dicts, signals as arrays) -> one Parquet file in faultgen's schema, atomically.

    Used by dataset shards, ``faultgen simulate`` and the real-data importers alike.  Returns the
    path written.  FaultgenError for no rows or an unwritable path (naming it).
    """
    return write_table_atomic(rows_table(rows, classes), path, row_group_size=row_group_size)


def open_parquet(path, memory_map: bool = False) -> pq.ParquetFile:
    """``pq.ParquetFile`` of ``path``; a missing, truncated or non-Parquet file is a FaultgenError
    naming it."""
    path = Path(path)
    if not path.is_file():
        raise FaultgenError(f"{path}: no such file")
    try:
        return pq.ParquetFile(path, memory_map=memory_map)
    except (OSError, pa.ArrowException) as e:
        raise FaultgenError(f"{path} is not a readable Parquet file (truncated or corrupt: {e})") from None


def read_table(path, columns=None) -> pa.Table:
    """Whole file (or ``columns``) as a Table; errors name the file."""
    pf = open_parquet(path)
    if columns is not None:
        missing = [c for c in columns if c not in pf.schema_arrow.names]
        if missing:
            raise FaultgenError(f"{path} has no column(s) {missing}")
    try:
        return pf.read(columns=columns)
    except (OSError, pa.ArrowException) as e:
        raise FaultgenError(f"cannot read {path} (truncated or corrupt: {e})") from None


def read_schema_names(path) -> list[str]:
    return open_parquet(path).schema_arrow.names


def table_rows(table: pa.Table) -> list[dict]:
    """Table -> row dicts; list columns (signals) become float32 numpy arrays (nulls stay None)."""
    n = table.num_rows
    cols = {}
    for name in table.column_names:
        col = table.column(name)
        if pa.types.is_list(col.type) or pa.types.is_large_list(col.type):
            cols[name] = [None if v is None else v.copy() for v in schema.signal_arrays(col)]  # own memory per row
        else:
            cols[name] = col.to_pylist()
    return [{k: v[i] for k, v in cols.items()} for i in range(n)]


def read_rows(path, columns=None) -> list[dict]:
    """Parquet file -> list of row dicts with channels as float32 numpy arrays."""
    return table_rows(read_table(path, columns=columns))


def sha256_file(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def read_json(path):
    """A JSON file -> object; a missing or corrupt file is a FaultgenError naming it."""
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise FaultgenError(f"{path} is not a readable JSON file ({type(e).__name__}: {e})") from None
