"""Ball-spot envelope features (FTF comb round 2 x BSF, odd BSF, cage lines) and the untrained
expert's family scores as inputs of the feature models: the lines read, the models with the new
inputs, and model folders written before the options."""
from __future__ import annotations

import json

import numpy as np
import pytest

import fabricated as fab
from faultgen.analysis.features import ball_spot_features
from faultgen.errors import ParameterError
from models import baselines
from models.artifacts import FeatureModel, load_model
from models.data import read_split
from models.sim2real import shift
from models.windows import WindowSpec, make_windows

FS, N, RPM = 12000.0, 8192, 1800.0
#: The feature models' input before docs/decisions/0050 and 0051.
OLD_INPUT = {"ball_spot_features": False, "expert_features": False}
BSF, FTF = 2.357, 0.398  # shaft orders (CWRU 6205 drive end)


def spot(burst_hz: float, seed: int, duty: float = 0.35) -> np.ndarray:
    """Unit noise plus a ringing impact at every 2 x BSF strike that falls in the first ``duty`` of
    each period of ``burst_hz`` (a ball spot in the load zone once per cage turn for burst_hz = FTF)."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=N)
    k = np.arange(48)
    ring = 3.0 * np.exp(-0.05 * k) * np.sin(2 * np.pi * 3000.0 * k / FS)
    rate = 2 * BSF * RPM / 60.0
    for t in np.arange(rng.uniform(0, 1 / rate), N / FS, 1 / rate):
        if (t * burst_hz + 0.3) % 1.0 < duty:
            i = int(t * FS)
            m = min(ring.size, N - i)
            x[i:i + m] += ring[:m]
    return x


@pytest.mark.parametrize("seed", range(4))
def test_cage_rate_bursts_of_2bsf_give_the_comb_and_the_cage_line(seed):
    fr = RPM / 60.0
    o = {"bsf": BSF, "ftf": FTF}
    ball = ball_spot_features(spot(FTF * fr, seed), FS, RPM, o)
    shaft = ball_spot_features(spot(fr, seed), FS, RPM, o)  # same strikes, bursts at the shaft rate
    healthy = ball_spot_features(np.random.default_rng(seed).normal(size=N), FS, RPM, o)
    assert ball["ball_sb1"][0] > 3.0 and ball["cage_h1"][0] > 4.5
    for other in (shaft, healthy):
        assert other["ball_sb1"][0] < 3.0 and other["cage_h1"][0] < 4.0
    assert set(ball) == {"ball_sb1", "ball_sb2", "bsf_odd", "bsf_odd_sb", "cage_h1", "cage_h2", "cage_h3"}


def test_ball_spot_lines_above_nyquist_are_nan_and_bad_orders_refused():
    x = np.random.default_rng(0).normal(size=(2, 4096))
    f = ball_spot_features(x, 2000.0, 3000.0, {"bsf": np.array([2.4, 30.0]), "ftf": 0.4})
    assert np.isfinite(f["ball_sb1"][0]) and np.isnan(f["ball_sb1"][1]) and np.isfinite(f["cage_h1"][1])
    with pytest.raises(ParameterError, match="orders"):
        ball_spot_features(x, FS, RPM, {"bsf": BSF})
    with pytest.raises(ParameterError, match="ftf"):
        ball_spot_features(x, FS, RPM, {"bsf": BSF, "ftf": 0.0})


@pytest.fixture(scope="module")
def fab_windows(tmp_path_factory):
    root = fab.build(tmp_path_factory.mktemp("ball_spot_ds"), window=4096)
    spec = WindowSpec("accel", fab.FS, 4096, 2048)
    return root, {s: make_windows(read_split(root, s, "accel"), spec, require_labels=True, classes=fab.CLASSES)
                  for s in ("train", "validation", "test")}


def test_feature_models_with_the_new_inputs_train_predict_and_reload(fab_windows, tmp_path):
    _, W = fab_windows
    base = FeatureModel("logreg", W["train"].spec, fab.CLASSES, envelope_band="kurtogram", **OLD_INPUT).fit(
        W["train"], W["validation"])
    m = FeatureModel("logreg", W["train"].spec, fab.CLASSES, envelope_band="kurtogram", ball_spot_features=True,
                     expert_features=True).fit(W["train"], W["validation"])
    added = m.feature_names[len(base.feature_names):]
    assert m.feature_names[:len(base.feature_names)] == base.feature_names
    assert added == ["log10_ball_sb1", "log10_ball_sb2", "log10_bsf_odd", "log10_bsf_odd_sb", "log10_cage_h1",
                     "log10_cage_h2", "log10_cage_h3", "expert_outer", "expert_inner", "expert_ball"]
    X = m.features(W["test"])[0]
    assert np.isfinite(X[:, -10:]).all()
    y = W["test"].class_names()
    ball, healthy = y == "ball", y == "healthy"
    for name in ("log10_cage_h1", "expert_ball"):  # the fabricated ball fault is cage-modulated 2 x BSF
        j = m.feature_names.index(name)
        assert np.median(X[ball, j]) > np.median(X[healthy, j]) + 0.2
    P = m.predict_proba(W["test"])
    assert P.shape == (len(W["test"]), 4) and np.allclose(P.sum(axis=1), 1.0)
    m.save(tmp_path / "logreg")
    cfg = json.loads((tmp_path / "logreg" / "config.json").read_text())
    assert cfg["ball_spot_features"] is True and cfg["expert_features"] is True
    back = load_model(tmp_path / "logreg")
    np.testing.assert_array_equal(back.predict_proba(W["test"]), P)


def test_binary_classes_get_no_ball_spot_columns_and_the_outer_expert_score(fab_windows):
    _, W = fab_windows
    spec = W["train"].spec
    cls = ("healthy", "outer")
    a = FeatureModel("logreg", spec, cls, envelope_band="kurtogram").features(W["test"])[1]
    b = FeatureModel("logreg", spec, cls, envelope_band="kurtogram", ball_spot_features=True,
                     expert_features=True).features(W["test"])[1]
    assert b == a + ["expert_outer"]
    with pytest.raises(ParameterError, match="expert_features"):
        FeatureModel("logreg", spec, cls, expert_features=1)


def test_a_folder_written_before_the_options_predicts_unchanged(fab_windows, tmp_path):
    """A model folder whose config.json has no ball_spot_features / expert_features keys loads
    without them and predicts what it predicted when saved."""
    _, W = fab_windows
    m = FeatureModel("forest", W["train"].spec, fab.CLASSES, envelope_band="kurtogram", **OLD_INPUT).fit(
        W["train"], W["validation"])
    P = m.predict_proba(W["test"])
    d = m.save(tmp_path / "forest")
    cfg = json.loads((d / "config.json").read_text())
    for k in ("ball_spot_features", "expert_features"):
        cfg.pop(k)
        cfg["info"].pop(k)
    (d / "config.json").write_text(json.dumps(cfg))
    back = load_model(d)
    assert back.ball_spot_features is False and back.expert_features is False
    assert back.feature_names == m.feature_names
    np.testing.assert_array_equal(back.predict_proba(W["test"]), P)


def test_shift_candidates_are_feature_model_inputs(fab_windows):
    _, W = fab_windows
    for name in ("ball-spot-features", "expert-features", "ball-spot-expert-features"):
        m = FeatureModel("gboost", W["train"].spec, fab.CLASSES, envelope_band="kurtogram",
                         **{**OLD_INPUT, **shift.CANDIDATES[name]})
        names = m.features(W["test"])[1]
        assert ("log10_cage_h1" in names) is ("ball-spot" in name)
        assert ("expert_ball" in names) is ("expert" in name)


def test_train_cli_with_the_new_inputs(fab_windows, tmp_path):
    from faultgen.cli import main as faultgen_main

    root, _ = fab_windows
    out = tmp_path / "run"
    faultgen_main(["train", "--data", str(root), "--model", "logreg", "--envelope-band", "kurtogram",
                   "--ball-spot-features", "--expert-features", "--out", str(out), "--quiet"])
    cfg = json.loads((out / "logreg" / "config.json").read_text())
    assert cfg["ball_spot_features"] is True and "log10_ball_sb1" in cfg["feature_names"]
    assert cfg["expert_features"] is True and "expert_ball" in cfg["feature_names"]



def test_the_shipped_input_has_the_ball_spot_lines_and_expert_scores_wherever_there_is_a_ball_class(
        fab_windows, tmp_path):
    """docs/decisions/0050, 0051: both on by default for classes with ball (the 4-class task); off
    (``faultgen train --no-ball-spot-features --no-expert-features``) gives the input before them; a
    binary model keeps the input before them."""
    from faultgen.cli import main as faultgen_main

    root, W = fab_windows
    spec = W["train"].spec
    on = FeatureModel("logreg", spec, fab.CLASSES, envelope_band="kurtogram")
    off = FeatureModel("logreg", spec, fab.CLASSES, envelope_band="kurtogram", **OLD_INPUT)
    assert on.ball_spot_features is True and on.expert_features is True
    names_on, names_off = on.features(W["test"])[1], off.features(W["test"])[1]
    assert names_on == names_off + [f"log10_{k}" for k in ("ball_sb1", "ball_sb2", "bsf_odd", "bsf_odd_sb",
                                                              "cage_h1", "cage_h2", "cage_h3")] + [
        "expert_outer", "expert_inner", "expert_ball"]
    binary = FeatureModel("logreg", spec, ("healthy", "outer"), envelope_band="kurtogram")
    assert binary.ball_spot_features is False and binary.expert_features is False
    out = tmp_path / "old_input"
    faultgen_main(["train", "--data", str(root), "--model", "logreg", "--envelope-band", "kurtogram",
                   "--no-ball-spot-features", "--no-expert-features", "--out", str(out), "--quiet"])
    cfg = json.loads((out / "logreg" / "config.json").read_text())
    assert cfg["ball_spot_features"] is False and cfg["expert_features"] is False
    assert cfg["feature_names"] == names_off
