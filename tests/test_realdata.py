"""Real-data importers: synthetic CWRU/MFPT-like .mat files always; the shared real files if present.

The real recordings live outside the repository, in ``../shared/realdata`` next to the repo root
(override with the environment variable REALDATA; a relative value is taken from the repo root).
"""
import csv
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import scipy.io
from scipy.signal import resample_poly

from faultgen.physics.bearing import get_bearing
from faultgen.errors import FaultgenError, ParameterError
from faultgen.parameters import fault_names
from faultgen.physics.scenario import Scenario
from faultgen.analysis.features import time_features
from faultgen.realdata.importers import (CWRU_FILES, G, IN, fault_label, import_cwru, import_mfpt, read_rows, write_rows)
from faultgen.io.schema import CORE_COLUMNS, SCHEMA_VERSION

from conftest import realdata_dir  # tests/ is on sys.path (pytest rootdir conftest)


REAL = realdata_dir()
needs_real = pytest.mark.skipif(
    not (REAL / "cwru").is_dir(),
    reason=f"real recordings not found at {REAL} (set REALDATA to the shared/realdata folder)")


def cwru_mat(path, number, n=2400, channels=("DE", "FE", "BA"), rpm=1796, seed=0, var=None):
    """Write a CWRU-like file: X<var>_<CH>_time column vectors in g and X<var>RPM."""
    rng = np.random.default_rng(seed)
    var = number if var is None else var
    d = {f"X{var:03d}_{ch}_time": rng.normal(0, 0.1, (n, 1)) for ch in channels}
    if rpm is not None:
        d[f"X{var:03d}RPM"] = np.array([[rpm]], dtype=np.uint16)
    scipy.io.savemat(str(path), d)
    return d


# -- CWRU table ------------------------------------------------------------------------------------
def test_cwru_table_facts():
    assert len(CWRU_FILES) == 161
    assert CWRU_FILES[97]["fs"] == 48000.0 and CWRU_FILES[97]["fault"] == "healthy"
    assert {CWRU_FILES[n]["fs"] for n in (97, 98, 99, 100)} == {48000.0}
    e = CWRU_FILES[130]
    assert (e["fs"], e["fault"], e["fault_position"], e["load_hp"], e["nominal_rpm"],
            e["faulty_bearing"]) == (12000.0, "outer", "6:00", 0, 1797.0, "drive_end")
    assert e["fault_size"] == pytest.approx(0.007 * IN)
    assert CWRU_FILES[237]["load_hp"] == 3 and CWRU_FILES[237]["nominal_rpm"] == 1730.0
    assert CWRU_FILES[135]["fs"] == 48000.0 and CWRU_FILES[135]["fault"] == "outer"
    assert CWRU_FILES[3001]["fault"] == "inner" and CWRU_FILES[3001]["fault_size"] == pytest.approx(0.028 * IN)
    assert CWRU_FILES[217]["load_hp"] == 3 and 216 not in CWRU_FILES
    assert CWRU_FILES[313]["faulty_bearing"] == "fan_end" and CWRU_FILES[313]["fault_position"] == "6:00"
    assert CWRU_FILES[318]["fault_position"] == "3:00" and CWRU_FILES[318]["load_hp"] == 3
    assert CWRU_FILES[258]["fault_position"] == "12:00"
    assert {e["fs"] for e in CWRU_FILES.values()} == {12000.0, 48000.0}
    assert {e["fault"] for e in CWRU_FILES.values()} == {"healthy", "inner", "ball", "outer"}


def test_de_bearing_documented_multiples():
    fr = 1796 / 60
    f = get_bearing("6205-2RS").frequencies(1796)
    assert f["bpfo"] / fr == pytest.approx(3.5848, rel=1e-4)
    assert f["bpfi"] / fr == pytest.approx(5.4152, rel=1e-4)
    assert f["ftf"] / fr == pytest.approx(0.39828, rel=1e-4)
    assert get_bearing("6203-2RS").frequencies(1796)["bpfo"] / fr == pytest.approx(3.0530, rel=1e-3)


# -- CWRU importer on synthetic files --------------------------------------------------------------
def test_import_cwru_synthetic_outer(tmp_path):
    d = cwru_mat(tmp_path / "130.mat", 130, rpm=1796)
    r = import_cwru(tmp_path / "130.mat")
    assert set(CORE_COLUMNS) <= set(r)
    assert r["recording_id"] == "cwru-130-DE" and r["source"] == "cwru"
    assert (r["label"], r["fault"], r["fault_position"], r["load_hp"]) == (1, "outer", "6:00", 0)
    assert r["faulty_bearing"] == "drive_end" and r["file_number"] == 130 and r["channel"] == "DE"
    assert r["fs"] == 12000.0 and r["duration"] == pytest.approx(2400 / 12000)
    assert r["rpm"] == 1796.0 and r["rpm_source"] == "file"  # file value, not the nominal 1797
    assert r["fault_size"] == pytest.approx(0.007 * 0.0254)
    assert r["bearing"] == "6205-2RS" and r["n_balls"] == 9
    assert r["bpfo_hz"] == pytest.approx(3.5848 * 1796 / 60, rel=1e-4)
    assert r["seed"] == -1 and r["schema_version"] == SCHEMA_VERSION
    assert r["accel"].dtype == np.float32
    np.testing.assert_allclose(r["accel"], (d["X130_DE_time"].ravel() * 9.80665).astype(np.float32))


def test_import_cwru_number_from_variables_then_name(tmp_path):
    cwru_mat(tmp_path / "my_recording_130.mat", 97, channels=("DE", "FE"))
    r = import_cwru(tmp_path / "my_recording_130.mat")  # variables say 97, name says 130
    assert r["file_number"] == 97 and r["fs"] == 48000.0 and r["label"] == 0
    assert r["fault"] == "healthy" and r["faulty_bearing"] == "none" and r["fault_position"] == ""
    # 99.mat also ships X098_* arrays: the file name decides
    d = {**cwru_mat(tmp_path / "a.mat", 98), **cwru_mat(tmp_path / "b.mat", 99, seed=1)}
    scipy.io.savemat(str(tmp_path / "99.mat"), d)
    assert import_cwru(tmp_path / "99.mat")["file_number"] == 99
    # 174.mat holds X173_* arrays
    cwru_mat(tmp_path / "174.mat", 174, var=173)
    r = import_cwru(tmp_path / "174.mat")
    assert (r["file_number"], r["fs"], r["fault"], r["label"]) == (174, 48000.0, "inner", 2)


def test_import_cwru_rpm_and_overrides(tmp_path):
    cwru_mat(tmp_path / "98.mat", 98, rpm=None, channels=("DE", "FE"))
    r = import_cwru(tmp_path / "98.mat")
    assert r["rpm"] == 1772.0 and r["rpm_source"] == "nominal"
    r = import_cwru(tmp_path / "98.mat", rpm=1760, fs=12000, bearing="paper")
    assert (r["rpm"], r["rpm_source"], r["fs"], r["bearing"]) == (1760.0, "argument", 12000.0, "paper")
    assert r["bpfo_hz"] == pytest.approx(get_bearing("paper").frequencies(1760)["bpfo"])
    fe = import_cwru(tmp_path / "98.mat", channel="fe")
    assert fe["channel"] == "FE" and fe["bearing"] == "6203-2RS" and fe["n_balls"] == 8
    assert fe["recording_id"] == "cwru-98-FE"
    with pytest.raises(ParameterError):
        import_cwru(tmp_path / "98.mat", rpm=-5)
    with pytest.raises(ParameterError):
        import_cwru(tmp_path / "98.mat", bearing="no-such-bearing")


def test_import_cwru_labels(tmp_path):
    # label: the fault's index in the canonical class names (as a simulated recording's)
    for number, fault, label in [(105, "inner", 2), (118, "ball", 3), (97, "healthy", 0),
                                 (246, "outer", 1), (294, "outer", 1)]:
        cwru_mat(tmp_path / f"{number}.mat", number)
        r = import_cwru(tmp_path / f"{number}.mat")
        assert (r["fault"], r["label"]) == (fault, label), number
        assert fault_names()[label] == fault and Scenario(fault=fault).label == label
    assert import_cwru(tmp_path / "246.mat")["fault_position"] == "3:00"
    assert import_cwru(tmp_path / "294.mat")["faulty_bearing"] == "fan_end"
    assert import_cwru(tmp_path / "105.mat", fault="outer")["label"] == 1


def test_import_cwru_errors(tmp_path):
    cwru_mat(tmp_path / "97.mat", 97, channels=("DE", "FE"))
    with pytest.raises(FaultgenError, match=r"BA.*available channels: DE, FE"):
        import_cwru(tmp_path / "97.mat", channel="BA")
    (tmp_path / "junk.mat").write_bytes(np.random.default_rng(0).bytes(3000))
    with pytest.raises(FaultgenError, match="not a readable MATLAB"):
        import_cwru(tmp_path / "junk.mat")
    scipy.io.savemat(str(tmp_path / "other.mat"), {"signal": np.zeros(10)})
    with pytest.raises(FaultgenError, match="not a CWRU recording.*signal"):
        import_cwru(tmp_path / "other.mat")
    with pytest.raises(FaultgenError, match="no such file"):
        import_cwru(tmp_path / "missing.mat")
    cwru_mat(tmp_path / "555.mat", 555)
    with pytest.raises(FaultgenError, match="555.*pass fs"):
        import_cwru(tmp_path / "555.mat")
    r = import_cwru(tmp_path / "555.mat", fs=12000)
    assert (r["fault"], r["label"], r["load_hp"], r["rpm"]) == ("unknown", -1, -1, 1796.0)
    with pytest.raises(ParameterError):
        import_cwru(tmp_path / "555.mat", fs=12000, fault="cracked")


# -- MFPT ------------------------------------------------------------------------------------------
def mfpt_mat(path, n=3000, sr=97656, load=270, rate=25, seed=0):
    gs = np.random.default_rng(seed).normal(0, 0.2, n)
    scipy.io.savemat(str(path), {"bearing": {"gs": gs[:, None], "sr": sr, "load": load, "rate": rate}})
    return gs


def test_import_mfpt_synthetic(tmp_path):
    gs = mfpt_mat(tmp_path / "baseline_1.mat")
    r = import_mfpt(tmp_path / "baseline_1.mat")
    assert set(CORE_COLUMNS) <= set(r)
    assert (r["source"], r["fault"], r["label"], r["bearing"]) == ("mfpt", "healthy", 0, "mfpt")
    assert r["recording_id"] == "mfpt-baseline_1"
    assert (r["fs"], r["rpm"], r["load_lbs"]) == (97656.0, 1500.0, 270.0)
    assert r["duration"] == pytest.approx(3000 / 97656)
    assert r["bpfo_hz"] == pytest.approx(get_bearing("mfpt").frequencies(1500)["bpfo"])
    np.testing.assert_allclose(r["accel"], (gs * G).astype(np.float32))
    mfpt_mat(tmp_path / "OuterRaceFault_2.mat", sr=48828, load="150")  # load stored as text
    r = import_mfpt(tmp_path / "OuterRaceFault_2.mat")
    assert (r["fault"], r["label"], r["fs"], r["load_lbs"]) == ("outer", 1, 48828.0, 150.0)
    mfpt_mat(tmp_path / "InnerRaceFault_vload_3.mat")
    assert import_mfpt(tmp_path / "InnerRaceFault_vload_3.mat")["label"] == 2
    r = import_mfpt(tmp_path / "InnerRaceFault_vload_3.mat", fault="outer", fs=50000, rpm=1200)
    assert (r["label"], r["fs"], r["rpm"]) == (1, 50000.0, 1200.0)
    mfpt_mat(tmp_path / "mystery.mat")
    assert import_mfpt(tmp_path / "mystery.mat")["fault"] == "unknown"


def test_import_mfpt_errors(tmp_path):
    scipy.io.savemat(str(tmp_path / "x.mat"), {"X097_DE_time": np.zeros((5, 1))})
    with pytest.raises(FaultgenError, match="no struct 'bearing'"):
        import_mfpt(tmp_path / "x.mat")
    scipy.io.savemat(str(tmp_path / "y.mat"), {"bearing": {"gs": np.zeros(100), "load": 0}})
    with pytest.raises(FaultgenError, match="sampling rate"):
        import_mfpt(tmp_path / "y.mat")
    (tmp_path / "z.mat").write_text("not a mat file at all")
    with pytest.raises(FaultgenError):
        import_mfpt(tmp_path / "z.mat")


# -- Parquet ---------------------------------------------------------------------------------------
def test_write_read_rows_roundtrip(tmp_path):
    cwru_mat(tmp_path / "130.mat", 130)
    mfpt_mat(tmp_path / "baseline_1.mat")
    rows = [import_cwru(tmp_path / "130.mat"), import_mfpt(tmp_path / "baseline_1.mat"),
            import_cwru(tmp_path / "130.mat", channel="FE")]
    out = tmp_path / "sub" / "real.parquet"
    assert write_rows(rows, out) == out
    write_rows(rows, out)  # overwriting works
    assert sorted(p.name for p in out.parent.iterdir()) == ["real.parquet"]  # no temp files left
    meta = pq.ParquetFile(out).metadata
    rg = meta.row_group(0)
    codecs = {rg.column(i).path_in_schema: rg.column(i).compression for i in range(rg.num_columns)}
    assert codecs["accel.list.element"] == "ZSTD"  # the signal compressed ...
    assert codecs["rpm"] == "UNCOMPRESSED"  # ... a scalar plain, with its statistics kept
    assert rg.column(meta.schema.names.index("rpm")).statistics.has_min_max
    t = pq.read_table(out)
    assert str(t.schema.field("label").type) == "int8"
    assert t.schema.metadata[b"faultgen_schema_version"] == str(SCHEMA_VERSION).encode()
    back = read_rows(out)
    assert [b["recording_id"] for b in back] == ["cwru-130-DE", "mfpt-baseline_1", "cwru-130-FE"]
    for a, b in zip(rows, back):
        assert b["accel"].dtype == np.float32
        np.testing.assert_array_equal(a["accel"], b["accel"])
        assert b["rpm"] == a["rpm"] and b["label"] == a["label"]
    assert back[1]["load_hp"] is None and back[0]["load_lbs"] is None  # extras of other sources
    assert back[0]["fault_position"] == "6:00"
    with pytest.raises(FaultgenError):
        write_rows([], tmp_path / "empty.parquet")


# -- the real files --------------------------------------------------------------------------------
#: index.csv's fault names -> faultgen's (written out here, independently of the importer).
INDEX_FAULT = {"normal": "healthy", "outer_race": "outer", "inner_race": "inner", "ball": "ball"}


def _index():
    with open(REAL / "index.csv", newline="") as f:
        return list(csv.DictReader(f))


@needs_real
def test_real_cwru_files_match_index():
    rows = [r for r in _index() if r["dataset"] == "CWRU"]
    assert rows
    for e in rows:
        r = import_cwru(REAL / e["path"])
        assert r["fs"] == float(e["fs_hz"]), e["path"]
        if e["shaft_rpm_in_file"]:  # the file's hand-written speed
            assert r["rpm"] == float(e["shaft_rpm_in_file"]) and r["rpm_source"] == "file", e["path"]
        else:  # no RPM variable (3001, 3005): the table's nominal speed for the load
            assert r["rpm"] == float(e["nominal_rpm"]) and r["rpm_source"] == "nominal", e["path"]
        assert r["accel"].size == int(e["n_samples"])
        assert r["fault"] == INDEX_FAULT[e["fault"]], e["path"]
        assert r["label"] == fault_label(r["fault"])
        assert r["faulty_bearing"] == e["faulty_bearing"]
        rms_g = float(np.std(r["accel"].astype(float))) / G  # index.csv: rms about the mean
        assert rms_g == pytest.approx(float(e["de_rms"]), rel=2e-3)
        kurt = time_features(r["accel"])["kurtosis"][0]
        assert kurt == pytest.approx(float(e["de_kurtosis"]), rel=2e-3)
        if e["fault_size_in"] and float(e["fault_size_in"]) > 0:
            assert r["fault_size"] == pytest.approx(float(e["fault_size_in"]) * IN)


@needs_real
def test_real_97_is_48k_and_130_uses_file_rpm():
    r = import_cwru(REAL / "cwru/normal_baseline/97.mat")
    assert (r["fs"], r["label"], r["rpm"]) == (48000.0, 0, 1796.0)
    assert r["duration"] == pytest.approx(5.082, abs=1e-3)
    r = import_cwru(REAL / "cwru/12k_drive_end/outer_race_at6/130.mat")
    assert (r["fs"], r["label"], r["rpm"], r["fault_position"]) == (12000.0, 1, 1796.0, "6:00")
    assert r["bpfo_hz"] == pytest.approx(3.5848 * 1796 / 60, rel=1e-4)
    raw = scipy.io.loadmat(str(REAL / "cwru/12k_drive_end/outer_race_at6/130.mat"))["X130_DE_time"]
    np.testing.assert_allclose(r["accel"], (raw.ravel() * 9.80665).astype(np.float32))
    with pytest.raises(FaultgenError, match="available channels: DE, FE"):
        import_cwru(REAL / "cwru/normal_baseline/97.mat", channel="BA")


@needs_real
def test_real_mfpt_file():
    p = REAL / "mfpt/InnerRaceFault_vload_1.mat"
    if not p.is_file():
        pytest.skip(f"{p} not present")
    r = import_mfpt(p)
    assert (r["fs"], r["rpm"], r["fault"], r["label"], r["bearing"]) == (48828.0, 1500.0, "inner", 2, "mfpt")
    assert r["accel"].size == 146484 and r["duration"] == pytest.approx(3.0, abs=1e-3)


@needs_real
def test_real_envelope_baseline_orders_fault_above_healthy():
    """130 (0.007 in) and 234 (0.021 in) outer-race faults score above the healthy 97.

    97.mat is at 48 kHz: it is resampled to 12 kHz (resample_poly 1/4, anti-aliased) first so the
    three records are analysed over the same 0–6 kHz band with the same kurtogram grid.
    """
    from faultgen.analysis.kurtogram import PHYSICS_THRESHOLD, envelope_bpfo_score

    def score(rel):
        r = import_cwru(REAL / rel)
        x, fs = r["accel"].astype(float), r["fs"]
        if fs == 48000.0:
            x, fs = resample_poly(x, 1, 4), 12000.0
        assert fs == 12000.0
        return envelope_bpfo_score(x, fs, r["bpfo_hz"])

    s97 = score("cwru/normal_baseline/97.mat")
    s130 = score("cwru/12k_drive_end/outer_race_at6/130.mat")
    s234 = score("cwru/12k_drive_end/outer_race_at6/234.mat")
    assert s97 < PHYSICS_THRESHOLD < min(s130, s234)
    assert min(s130, s234) > 3 * s97
