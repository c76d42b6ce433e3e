"""The family-score memo of models.diagnoser: the same window and settings are scored once per
process, and a remembered score equals a computed one."""
import numpy as np
import pytest

from models import diagnoser as dg

FS = 12000.0
FREQS = {"rpm": 1797.0, "bpfo_hz": 107.4, "bpfi_hz": 162.2, "bsf_hz": 70.6, "ftf_hz": 11.9}
FAMS = ("outer", "inner", "ball")


@pytest.fixture
def counted(monkeypatch):
    dg.clear_score_memo()
    calls = []
    compute = dg._family_scores

    def counting(*a, **k):
        calls.append(1)
        return compute(*a, **k)
    monkeypatch.setattr(dg, "_family_scores", counting)
    yield calls
    dg.clear_score_memo()


def test_a_window_is_scored_once_per_setting(counted):
    rng = np.random.default_rng(1)
    x = rng.standard_normal(8192).astype(np.float32).astype(np.float64)  # a float32 window, as read
    y = rng.standard_normal(8192)
    first = dg.family_scores(x, FS, FREQS, FAMS)
    again = dg.family_scores(x.astype(np.float32).astype(np.float64), FS, dict(FREQS), FAMS)
    assert again == first and len(counted) == 1
    again["outer"] = -1.0  # the caller's dict is its own
    assert dg.family_scores(x, FS, FREQS, FAMS) == first
    dg.family_scores(x, FS, FREQS, FAMS, n_harmonics=4)  # other settings, other window: computed
    dg.family_scores(x, FS, dict(FREQS, rpm=1750.0), FAMS)
    dg.family_scores(y, FS, FREQS, FAMS)
    dg.family_scores(x, FS, FREQS, ("outer",))
    assert len(counted) == 5
    assert list(dg.family_scores(x, FS, FREQS, FAMS[::-1])) == list(FAMS[::-1])  # the set's scores, asked order
    assert dg.family_scores(x, FS, FREQS, FAMS[::-1]) == first and len(counted) == 5
    dg.clear_score_memo()
    assert dg.family_scores(x, FS, FREQS, FAMS) == first and len(counted) == 6


def test_remembered_scores_equal_computed_ones(counted):
    """The untrained expert's probabilities are the same whether its scores were remembered (after
    the expert features of the same windows) or computed."""
    rng = np.random.default_rng(2)
    t = np.arange(8192) / FS
    X = rng.standard_normal((4, 8192))
    X[:2] += 8 * (np.sin(2 * np.pi * FREQS["bpfo_hz"] * t) > 0.995) * np.sin(2 * np.pi * 3000 * t)
    freqs = np.tile([FREQS[c] for c in dg.FREQ_COLUMNS[1:]], (4, 1))
    est = dg.ClassicalDiagnoser(fs=FS).set_fixed(["healthy", *FAMS], {f: 5.0 for f in FAMS})
    packed = dg.pack(X, np.full(4, FREQS["rpm"]), freqs)
    for row in X:
        dg.family_scores(row, FS, FREQS, FAMS)
    assert len(counted) == 4
    remembered = est.predict_proba(packed)
    assert len(counted) == 4  # every window came from the memo
    dg.clear_score_memo()
    np.testing.assert_array_equal(est.predict_proba(packed), remembered)
    assert len(counted) == 8
