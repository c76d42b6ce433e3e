"""The row schema's one signal decoder (faultgen.io.schema.signal_arrays), used by the shard
reader, the model data path and the row reader alike."""
import numpy as np
import pyarrow as pa
import pytest

from faultgen.io.schema import SIGNAL_TYPE, rows_to_table, signal_arrays


def _column():
    a = pa.array([[1.0, 2.0, 3.0], None, [4.5]], SIGNAL_TYPE)
    b = pa.array([[], [6.0, 7.0]], pa.large_list(pa.float32()))
    return pa.chunked_array([a, b.cast(SIGNAL_TYPE)])


def test_decoder_rows_nulls_and_chunks():
    out = signal_arrays(_column())
    assert [None if v is None else v.tolist() for v in out] == [[1.0, 2.0, 3.0], None, [4.5], [], [6.0, 7.0]]
    assert all(v.dtype == np.float32 for v in out if v is not None)
    sliced = signal_arrays(pa.array([[1.0], [2.0, 3.0], [4.0]], SIGNAL_TYPE).slice(1, 2))  # offsets of a slice
    assert [v.tolist() for v in sliced] == [[2.0, 3.0], [4.0]]
    with_null_sample = signal_arrays(pa.array([[1.0, None]], SIGNAL_TYPE))
    assert np.isnan(with_null_sample[0][1]) and with_null_sample[0][0] == 1.0
    with pytest.raises(ValueError, match="expected list<float32>"):
        signal_arrays(pa.chunked_array([pa.array([1.0, 2.0])]))


def test_readers_share_the_decoder(tmp_path):
    """The row reader, the shard reader and the model data path give the same samples."""
    from faultgen.dataset.loader import list_column_arrays
    from faultgen.io.parquet import table_rows

    x = np.sin(np.arange(64, dtype=np.float32))
    t = rows_to_table([{"recording_id": "r0", "fs": 1000.0, "accel": x}, {"recording_id": "r1", "fs": 1000.0,
                                                                          "accel": 2 * x}])
    rows = table_rows(t)
    views = list_column_arrays(t.column("accel"))
    for r, v, want in zip(rows, views, (x, 2 * x)):
        np.testing.assert_array_equal(r["accel"], want)
        np.testing.assert_array_equal(v, want)
    rows[0]["accel"][0] = 99.0  # a row owns its samples
    assert views[0][0] != 99.0


def test_parameter_columns_take_type_and_si_unit_from_the_table():
    """A row's parameter columns are typed by the parameter table, not guessed from the first row:
    an optional float that is None in every row is still a float column, and each carries its SI
    unit; the simulator's derived columns are declared too."""
    from faultgen.io.schema import CORE_COLUMNS, PARAMETER_KIND_TYPES, column_spec
    from faultgen.parameters import SCENARIO_PARAMETERS

    row = {"recording_id": "r", "fs": 1000.0, "rpm": 1500.0, "defect_width": 1e-3, "defect_angle_unused": 1,
           "background_tone_share": None, "hertz_kb": 1e10, "accel": np.zeros(16, np.float32)}
    t = rows_to_table([row, {**row, "recording_id": "s"}])
    assert t.schema.field("background_tone_share").type == pa.float64()  # None in every row: still float
    assert t.schema.field("defect_width").metadata == {b"unit": b"m"}
    assert t.schema.field("rpm").metadata == {b"unit": b"rev/min"}
    assert t.schema.field("hertz_kb").metadata == {b"unit": b"N/m^1.5"}
    assert t.schema.field("defect_angle_unused").type == pa.int64()  # undeclared: inferred
    for name, p in SCENARIO_PARAMETERS.items():
        if name in CORE_COLUMNS:  # the row's core columns (rpm, n_balls, ...) keep their declared type
            continue
        typ, unit = column_spec(name)
        assert typ == PARAMETER_KIND_TYPES[p.kind], name
        if p.suffix in ("mm", "um"):
            assert unit == "m", name
        elif p.suffix == "deg":
            assert unit == "rad", name
        elif p.suffix == "us":
            assert unit == "s", name
        else:
            assert unit == p.unit, name


def test_label_indexes_the_class_names_stored_with_it(tmp_path):
    """Every file stores the names its ``label`` indexes on the label field: a dataset's shards its
    recipe's classes (as the manifest), a simulated or imported row the canonical list; the name
    at a row's label is the row's fault, real rows included."""
    import json

    import pyarrow.parquet as pq

    from faultgen.dataset.generate import generate
    from faultgen.dataset.recipe import Recipe
    from faultgen.io.parquet import write_rows
    from faultgen.io.schema import stored_classes
    from faultgen.parameters import fault_names
    from faultgen.physics.scenario import Scenario
    from faultgen.physics.simulate import simulate
    from faultgen.realdata.importers import real_row

    classes = ["inner", "healthy", "outer"]  # not the canonical order: the stored list must say so
    out = tmp_path / "ds"
    generate(Recipe.from_dict({"dataset": {"recordings": 6, "duration": 0.05, "settle_time": 0.02, "window": 256,
                                           "shard_size": 3, "classes": classes, "channels": ["ay"]},
                               "parameters": {}}), out, progress=False, make_card=False)
    manifest = json.loads((out / "manifest.json").read_text())
    shards = sorted((out / "data").glob("*.parquet"))
    assert shards
    for p in shards:
        t = pq.read_table(p, columns=["label", "fault"])
        names = stored_classes(t.schema)
        assert names == classes == manifest["classes"]
        assert all(names[lab] == f for lab, f in zip(t.column("label").to_pylist(), t.column("fault").to_pylist()))
    sim = write_rows([simulate(Scenario(fault="inner", duration=0.02, settle_time=0.01)).to_row()], tmp_path / "s.parquet")
    real = [{**real_row(f"r{k}", "lab", f, 1000.0, 1500.0, 64, Scenario().test_bearing()),
             "accel": np.zeros(64, np.float32), **({"extra": 1.0} if k else {})}  # two column sets: the union path
            for k, f in enumerate(["ball", "unknown"])]
    imp = write_rows(real, tmp_path / "r.parquet")
    for p in (sim, imp):
        t = pq.read_table(p, columns=["label", "fault"])
        names = stored_classes(t.schema)
        assert names == list(fault_names())
        for lab, f in zip(t.column("label").to_pylist(), t.column("fault").to_pylist()):
            assert (lab == -1 and f not in names) or names[lab] == f
