"""CNN input on a shaft-order axis (faultgen.analysis.features.order_envelope_spectrum): a line lands
on its order whatever the speed, sampling rate and gain; the CNN learns on it and keeps the choice."""
import json

import numpy as np
import pytest

from faultgen.analysis.features import ORDER_BINS, ORDER_STEP, order_envelope_spectrum
from faultgen.errors import FaultgenError, ParameterError


def impact_train(fs, rpm, order, seconds=0.35, f_ring=3000.0, seed=0):
    """Decaying rings at ``order`` x the shaft rate in white noise (closed-form impact times)."""
    rng = np.random.default_rng(seed)
    n = int(fs * seconds)
    x = 0.2 * rng.standard_normal(n)
    rate = order * rpm / 60.0
    ring = np.exp(-np.arange(int(0.004 * fs)) / (0.0007 * fs)) * np.sin(2 * np.pi * f_ring * np.arange(int(0.004 * fs)) / fs)
    for k in range(int(seconds * rate) + 1):
        i = int(round(k * fs / rate))
        m = min(ring.size, n - i)
        if m > 0:
            x[i:i + m] += ring[:m]
    return x


@pytest.mark.parametrize("fs,rpm", [(12000.0, 1797.0), (12000.0, 1200.0), (48000.0, 2400.0), (25600.0, 3000.0)])
def test_an_impact_train_lands_on_its_order(fs, rpm):
    order = 3.585
    S = order_envelope_spectrum(impact_train(fs, rpm, order), fs, rpm)
    assert S.shape == (1, ORDER_BINS) and S.dtype == np.float32
    lo, hi = int(1.0 / ORDER_STEP), int(10.0 / ORDER_STEP)
    peak = (lo + int(np.argmax(S[0, lo:hi]))) * ORDER_STEP
    assert peak == pytest.approx(order, rel=0.015)
    assert S[0, int(round(order / ORDER_STEP))] > 0.5  # > 3x the median level
    # scale-free: a sensor gain changes nothing
    np.testing.assert_allclose(order_envelope_spectrum(250.0 * impact_train(fs, rpm, order), fs, rpm), S, atol=1e-4)


def test_featureless_noise_is_flat_and_bad_rpm_is_refused():
    x = np.random.default_rng(3).standard_normal((4, 4096))
    S = order_envelope_spectrum(x, 12000.0, 1800.0)
    assert abs(float(np.median(S[:, 20:]))) < 0.05 and float(S[:, 20:].max()) < 1.0
    with pytest.raises(ParameterError, match="rpm"):
        order_envelope_spectrum(x, 12000.0, 0.0)
    with pytest.raises(ParameterError, match="band"):
        order_envelope_spectrum(x, 12000.0, 1800.0, band="whitened")


def test_cnn_on_order_spectra_learns_rates_and_round_trips(tmp_path):
    """Outer (BPFO 3.585) vs healthy machines with a fault elsewhere (another order): raw impulsiveness
    cannot tell them apart, the order axis can."""
    from models.artifacts import CNNModel, load_model
    from models.windows import Windows, WindowSpec

    fs, n_win = 12000.0, 4096
    rng = np.random.default_rng(7)
    X, y, rpm = [], [], []
    for i in range(96):
        r = float(rng.uniform(900, 3000))
        fault = i % 2
        order = 3.585 if fault else float(rng.choice([2.2, 4.6, 6.3, 8.1]))
        X.append(impact_train(fs, r, order, seconds=n_win / fs, f_ring=float(rng.uniform(2000, 4500)), seed=i)[:n_win])
        y.append(fault)
        rpm.append(r)
    X, y, rpm = np.array(X), np.array(y), np.array(rpm)
    spec = WindowSpec("accel", fs, n_win, n_win)

    def windows(sl):
        m = np.zeros(len(X), bool)
        m[sl] = True
        ids = np.array([f"r{i}" for i in range(len(X))])[m]
        return Windows(X[m], ids, y[m], rpm[m], np.full(m.sum(), 3.585), spec, None, None, ("healthy", "outer"))

    tr, te = windows(slice(0, 64)), windows(slice(64, 96))
    m = CNNModel("cnn", spec, ("healthy", "outer"), cnn_input="orders", epochs=12, batch_size=16, seed=0)
    m.fit(tr, te)
    acc = np.mean(np.argmax(m.predict_proba(te), axis=1) == te.label)
    assert acc >= 0.85
    m.save(tmp_path / "cnn")
    back = load_model(tmp_path / "cnn")
    assert back.cnn_input == "orders"
    np.testing.assert_allclose(back.predict_proba(te), m.predict_proba(te), atol=1e-5)
    cfg = json.loads((tmp_path / "cnn" / "config.json").read_text())
    cfg["cnn_input"] = "spectrogram"
    (tmp_path / "cnn" / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(FaultgenError, match="cnn_input"):
        load_model(tmp_path / "cnn")
    with pytest.raises(ParameterError, match="prewhiten"):
        CNNModel("cnn", spec, ("healthy", "outer"), cnn_input="orders", prewhiten=True)
    with pytest.raises(ParameterError, match="cnn_input"):
        CNNModel("cnn", spec, ("healthy", "outer"), cnn_input="mel")
