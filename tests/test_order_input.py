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


# -- the same spectrum in multiples of each fault family's rate (cnn_input "families") -------------
#: Shaft orders (BPFO, BPFI, BSF, FTF) of two bearings: the CWRU drive end (6205) and fan end (6203).
ORDERS_6205 = np.array([3.5848, 5.4152, 2.3568, 0.3983])
ORDERS_6203 = np.array([3.0530, 4.9469, 1.9935, 0.3817])


@pytest.mark.parametrize("fs,rpm,orders", [(12000.0, 1797.0, ORDERS_6205), (48000.0, 900.0, ORDERS_6203),
                                           (25600.0, 3000.0, ORDERS_6205)])
@pytest.mark.parametrize("family,column,mult", [("outer", 0, 1.0), ("inner", 1, 1.0), ("ball", 2, 2.0)])
def test_a_fault_family_lands_on_one_of_its_own_channel(fs, rpm, orders, family, column, mult):
    from faultgen.analysis.features import FAMILY_BINS, FAMILY_CHANNELS, FAMILY_TOP, family_envelope_spectrum

    x = impact_train(fs, rpm, orders[column] * mult)
    S = family_envelope_spectrum(x, fs, rpm, orders)
    assert S.shape == (1, len(FAMILY_CHANNELS) * FAMILY_BINS) and S.dtype == np.float32
    S = S[0].reshape(len(FAMILY_CHANNELS), FAMILY_BINS)
    u = np.arange(FAMILY_BINS) * FAMILY_TOP / FAMILY_BINS
    own = S[FAMILY_CHANNELS.index(family)]
    for h in (1, 2):  # its harmonics stand > 3x above the median level on its own channel
        assert own[np.argmin(np.abs(u - h))] > 0.5
    one = np.argmin(np.abs(u - 1.0))
    for other in ("outer", "inner", "ball"):  # and 5x weaker at every other family's first line
        if other != family:
            assert own[one] - S[FAMILY_CHANNELS.index(other)][one] > 0.7
    # scale-free
    np.testing.assert_allclose(family_envelope_spectrum(40.0 * x, fs, rpm, orders)[0],
                               S.ravel(), atol=1e-4)


def test_family_spectrum_refuses_bad_input_and_zeroes_unknown_families():
    from faultgen.analysis.features import FAMILY_BINS, family_envelope_spectrum

    x = np.random.default_rng(3).standard_normal((3, 4096))
    o = np.tile(ORDERS_6205, (3, 1))
    o[1, 1] = np.nan  # no BPFI known for window 1
    S = family_envelope_spectrum(x, 12000.0, 1800.0, o)
    assert np.all(S[1, FAMILY_BINS:2 * FAMILY_BINS] == 0.0) and np.any(S[0, FAMILY_BINS:2 * FAMILY_BINS] != 0.0)
    assert abs(float(np.median(S))) < 0.15 and float(S.max()) < 1.0  # noise: no line 10x the median
    with pytest.raises(ParameterError, match="orders"):
        family_envelope_spectrum(x, 12000.0, 1800.0, o[:, :3])
    o[2, :3] = np.nan  # a window of a bearing without kinematics: refused, not a silent zero input
    with pytest.raises(ParameterError, match="window 2 has no positive finite BPFO"):
        family_envelope_spectrum(x, 12000.0, 1800.0, o)
    with pytest.raises(ParameterError, match="rpm"):
        family_envelope_spectrum(x, 12000.0, -1.0, o)


def _toy_bearing(rng):
    """Shaft orders (BPFO, BPFI, BSF, FTF) of a random deep-groove bearing: 7-12 balls, d/D 0.15-0.3."""
    z, g = int(rng.integers(7, 13)), float(rng.uniform(0.15, 0.3))
    return np.array([z / 2 * (1 - g), z / 2 * (1 + g), (1 - g * g) / (2 * g), (1 - g) / 2])


def _toy_machines(n, seed, orders=None, fs=12000.0, n_win=4096):
    """Outer-race faults (impacts at BPFO) and healthy bearings with a fault elsewhere (impacts at
    2.5-7 shaft orders, > 8 % away from the first three lines of every family of the bearing): the
    same range of shaft orders in both classes, so only the bearing's own rates tell them apart."""
    from models.windows import Windows, WindowSpec

    rng = np.random.default_rng(seed)
    X, y, rpm, O = [], [], [], []
    for i in range(n):
        o = _toy_bearing(rng) if orders is None else orders
        lines = np.array([o[0], o[1], 2 * o[2]])
        rate = o[0]
        if i % 2 == 0:
            while np.any(np.abs(rate / lines[:, None] - np.arange(1, 4)[None, :]) <= 0.08):
                rate = float(rng.uniform(2.5, 7.0))
        r = float(rng.uniform(900, 3000))
        X.append(impact_train(fs, r, rate, seconds=n_win / fs, f_ring=float(rng.uniform(2000, 4500)),
                              seed=seed + i)[:n_win])
        y.append(i % 2)
        rpm.append(r)
        O.append(o)
    O = np.array(O)
    return Windows(np.array(X), np.array([f"m{seed}-{i}" for i in range(n)]), np.array(y), np.array(rpm),
                   O[:, 0], WindowSpec("accel", fs, n_win, n_win), None, O, ("healthy", "outer"))


def test_cnn_on_family_spectra_transfers_to_another_bearing(tmp_path):
    """Trained on random bearings, tested on one it never saw (6203): with lines at the same shaft
    orders in both classes, the families input finds the fault at u = 1 of the BPFO channel; the
    shaft-order input cannot know which order is the bearing's."""
    from models.artifacts import CNNModel, load_model

    train, val, other = _toy_machines(128, 0), _toy_machines(32, 1000), _toy_machines(48, 2000, ORDERS_6203)
    acc = {}
    for cnn_input in ("families", "orders"):
        m = CNNModel("cnn", train.spec, ("healthy", "outer"), cnn_input=cnn_input, epochs=12, batch_size=16, seed=0)
        m.fit(train, val)
        acc[cnn_input] = float(np.mean(np.argmax(m.predict_proba(other), axis=1) == other.label))
        if cnn_input == "families":
            assert m.clf.channels == 3
            m.save(tmp_path / "cnn")
            back = load_model(tmp_path / "cnn")
            assert back.cnn_input == "families"
            np.testing.assert_allclose(back.predict_proba(other), m.predict_proba(other), atol=1e-5)
    assert acc["families"] >= 0.85, acc
    assert acc["families"] >= acc["orders"] + 0.15, acc
