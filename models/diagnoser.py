"""Classical bearing diagnoser: kurtogram band, squared envelope spectrum, characteristic families.

:class:`ClassicalDiagnoser` is a scikit-learn classifier (``BaseEstimator`` + ``ClassifierMixin``)
on raw windows.  For every window:

1. **Band** — fast kurtogram (:func:`faultgen.analysis.kurtogram.fast_kurtogram`) among bands at
   least ``(n_harmonics + 1) x F_max`` wide (F_max the highest family fundamental below), so the
   envelope of the chosen band can carry every harmonic searched.
2. **Squared envelope spectrum** (SES) of that band
   (:func:`faultgen.analysis.features.envelope_spectrum`).
3. **Family scores** — for each fault family of the classes: the SES maximum within
   ``k·F (1 ± tol)`` (slip), k = 1..n_harmonics, over the median SES between 0.25·F and
   (n_harmonics + 1)·F (dimensionless, ≈ 2–3 for noise):

   * ``outer``: F = BPFO, the mean harmonic ratio (the score of
     :func:`faultgen.analysis.kurtogram.envelope_bpfo_score`, so :data:`PHYSICS_THRESHOLD` applies);
   * ``inner``: F = BPFI with sidebands at ±1× shaft speed (load-zone modulation): geometric mean of
     the mean harmonic ratio and the mean sideband ratio;
   * ``ball``: F = 2×BSF with sidebands at ±FTF (cage modulation): the same combination.
4. **Decision** — ``r_c = score_c / threshold_c``; healthy when no ``r_c`` exceeds 1, else the family
   with the largest ``r_c``.  Probabilities: softmax of the logits 0 (healthy) and ``ln(r_c) / T``
   (``temperature``); in the binary task ``p_outer = logistic(ln(score / threshold) / T)``.

**Multi-label** (``y`` a 0/1 indicator over fault families, ``label_names`` naming its columns,
e.g. ``["outer", "inner"]``): every family decides on its own — family ``c`` present when
``r_c > 1``, probability ``logistic(ln(r_c) / T)``; its threshold maximises the balanced accuracy
of "has ``c``" vs "has not" on the training windows.  A combined fault is then the set of families
that stand out; healthy when none does.

Only the thresholds are fitted (:meth:`ClassicalDiagnoser.fit`): per family, the threshold on the
training scores that maximises the balanced accuracy of "this family vs every other training class"
(geometric midpoint between neighbouring scores).  Fit it on synthetic training data only.

Input ``X`` [n, 5 + window]: per row :data:`FREQ_COLUMNS` (``rpm`` and the characteristic
frequencies in Hz, as the dataset rows carry them), then the window's samples at ``fs``
(:func:`pack`).  Labels are class names: ``healthy`` plus any of ``outer``, ``inner``, ``ball``.
"""
from __future__ import annotations

import hashlib
import math
from collections import OrderedDict

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from faultgen.analysis.features import LINE_FAMILIES
from faultgen.physics.faults import REGISTRY
from faultgen.errors import ParameterError

#: Per-row inputs in front of the samples: shaft speed [rev/min] and characteristic frequencies [Hz].
FREQ_COLUMNS = ("rpm", "bpfo_hz", "bpfi_hz", "bsf_hz", "ftf_hz")
N_META = len(FREQ_COLUMNS)
HEALTHY = "healthy"
#: family -> (column of the fundamental, multiple of it, sideband: None / 'shaft' / column), the
#: bearing-fault families of :data:`faultgen.analysis.features.LINE_FAMILIES` (not the cage)
FAMILIES = {fam: (f"{key}_hz", mult, sb if sb in (None, "shaft") else f"{sb}_hz")
            for fam, (key, mult, sb) in LINE_FAMILIES.items() if REGISTRY[fam].diagnosable}


def pack(X, rpm, freqs_hz) -> np.ndarray:
    """``X`` [n, window] samples, ``rpm`` [n], ``freqs_hz`` [n, 4] (BPFO, BPFI, BSF, FTF) -> the
    diagnoser's input [n, 5 + window] (unknown frequencies become 0)."""
    X = np.asarray(X, dtype=np.float64)
    meta = np.column_stack([np.asarray(rpm, dtype=float), np.asarray(freqs_hz, dtype=float)])
    meta = np.where(np.isfinite(meta), meta, 0.0)
    return np.hstack([meta, X])


#: Family scores already computed in this process, by window and settings (:func:`family_scores`):
#: the expert features of the feature models, the trained envelope diagnoser and the untrained
#: expert read the same windows with the same settings.  Least recently used first; at most
#: :data:`SCORE_MEMO_SIZE` entries (a few hundred bytes each).
_SCORE_MEMO: OrderedDict = OrderedDict()
SCORE_MEMO_SIZE = 1 << 16


def clear_score_memo() -> None:
    """Forget every remembered family score (e.g. before timing inference)."""
    _SCORE_MEMO.clear()


def family_scores(x, fs: float, freqs: dict, families, n_harmonics: int = 3, tol: float = 0.02,
                  nlevel: int | None = None) -> dict:
    """Family score of one signal ``x`` (see module doc); ``freqs`` maps :data:`FREQ_COLUMNS` to
    values (rpm in rev/min, the rest in Hz).  Returns ``{family: score}``.  Remembered per window
    (its float64 samples' BLAKE2 digest) and settings, so a second call with the same input
    returns the first call's scores without computing them (:data:`_SCORE_MEMO`)."""
    x = np.asarray(x, dtype=np.float64).ravel()
    key = (hashlib.blake2b(np.ascontiguousarray(x).view(np.uint8), digest_size=16).digest(), x.size,
           float(fs), tuple((c, float(freqs[c])) for c in FREQ_COLUMNS if c in freqs), tuple(sorted(families)),
           int(n_harmonics), float(tol), None if nlevel is None else int(nlevel))
    hit = _SCORE_MEMO.get(key)  # the scores depend on the set of families (the band's width), not their order
    if hit is not None:
        _SCORE_MEMO.move_to_end(key)
        return {f: hit[f] for f in families}
    out = _family_scores(x, fs, freqs, families, n_harmonics, tol, nlevel)
    _SCORE_MEMO[key] = dict(out)
    if len(_SCORE_MEMO) > SCORE_MEMO_SIZE:
        _SCORE_MEMO.popitem(last=False)
    return out


def _family_scores(x, fs: float, freqs: dict, families, n_harmonics: int, tol: float, nlevel) -> dict:
    """:func:`family_scores`, computed (``x`` float64, 1-D)."""
    from faultgen.analysis.features import envelope_spectrum, peak_near
    from faultgen.analysis.kurtogram import auto_nlevel, fast_kurtogram

    fr = freqs["rpm"] / 60.0
    fund = {f: FAMILIES[f][1] * freqs[FAMILIES[f][0]] for f in families}
    f_max = max(fund.values())
    if (n_harmonics + 1) * f_max >= fs / 2:
        raise ParameterError("fs", fs, f"harmonics up to {n_harmonics + 1} x {f_max:.4g} Hz must stay below "
                             "fs/2: use a higher sampling rate or fewer harmonics")
    min_bw = (n_harmonics + 1) * f_max
    nlevel = auto_nlevel(x.size) if nlevel is None else int(nlevel)
    nlev = max(0, min(nlevel, int(math.floor(math.log2(fs / 2 / min_bw))) + 1))
    _, fc, bw = fast_kurtogram(x, fs, nlev, min_bandwidth_hz=min_bw)
    f, ses = envelope_spectrum(x, fs, band=(fc - bw / 2, fc + bw / 2), squared=True)

    def peaks(targets):  # the SES maximum near each target [Hz], in one call
        t = np.asarray(targets, dtype=float)
        return peak_near(f, np.broadcast_to(ses, (t.size, ses.shape[1])), t, tol)

    ks = np.arange(1, n_harmonics + 1)
    out = {}
    for fam in families:
        F = fund[fam]
        ref = (f >= 0.25 * F) & (f <= (n_harmonics + 1) * F)
        bg = float(np.median(ses[0, ref]))
        if not bg > 0:
            out[fam] = float("nan")
            continue
        main = np.mean(peaks([k * F for k in ks.tolist()]) / bg)
        side_col = FAMILIES[fam][2]
        if side_col is None:
            out[fam] = float(main)
            continue
        S = fr if side_col == "shaft" else freqs[side_col]
        below, above = peaks([k * F - S for k in ks.tolist()]), peaks([k * F + S for k in ks.tolist()])
        side = np.mean((below + above) / (2 * bg))
        out[fam] = float(math.sqrt(max(main, 0.0) * max(side, 0.0)))
    return out


def _threshold(scores, positive) -> float:
    """Threshold maximising the balanced accuracy of ``score > t`` for ``positive`` (log midpoints)."""
    s = np.log(np.clip(scores, 1e-300, None))
    u = np.unique(s)
    cands = np.concatenate([[u[0] - 1.0], (u[:-1] + u[1:]) / 2, [u[-1] + 1.0]])
    bal = [(np.mean(s[positive] > c) + np.mean(s[~positive] <= c)) / 2 for c in cands]
    return float(np.exp(cands[int(np.argmax(bal))]))


class ClassicalDiagnoser(ClassifierMixin, BaseEstimator):
    """Kurtogram + squared envelope spectrum + characteristic-family decision (see module doc).

    Parameters (stored as given, validated by :meth:`fit`): ``fs`` sampling rate of the windows
    [Hz] (required), ``n_harmonics`` harmonics per family, ``tol`` relative search half-width for
    slip, ``nlevel`` kurtogram depth (None: from the window length), ``temperature`` of the
    probabilities, ``thresholds`` ``{family: threshold}`` to fix instead of fitting (None: fit all),
    ``label_names`` the family of each column of a multi-label ``y`` (required for one).

    After :meth:`fit`: ``classes_`` (sorted class names), ``families_`` (fault families in
    ``classes_`` order), ``thresholds_`` ``{family: threshold}``, ``n_features_in_``.
    """

    def __init__(self, fs: float | None = None, n_harmonics: int = 3, tol: float = 0.02,
                 nlevel: int | None = None, temperature: float = 0.25, thresholds: dict | None = None,
                 label_names=None):
        self.fs = fs
        self.n_harmonics = n_harmonics
        self.tol = tol
        self.nlevel = nlevel
        self.temperature = temperature
        self.thresholds = thresholds
        self.label_names = label_names

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.classifier_tags.poor_score = True
        tags.input_tags.string = False
        tags.classifier_tags.multi_label = True
        return tags

    # -- validation -------------------------------------------------------------------------------
    def _check_params(self):
        from faultgen.errors import check_range

        if self.fs is None:
            raise ParameterError("fs", None, "the sampling rate of the windows [Hz] is required")
        check_range("fs", self.fs, 0.0, 1e8, lo_open=True)
        if isinstance(self.n_harmonics, bool) or not isinstance(self.n_harmonics, (int, np.integer)) \
                or not 1 <= self.n_harmonics <= 20:
            raise ParameterError("n_harmonics", self.n_harmonics, "must be an integer between 1 and 20")
        check_range("tol", self.tol, 0.0, 0.2, lo_open=True)
        if self.nlevel is not None and (isinstance(self.nlevel, bool) or not isinstance(self.nlevel, (int, np.integer))
                                        or not 0 <= self.nlevel <= 12):
            raise ParameterError("nlevel", self.nlevel, "must be None or an integer between 0 and 12")
        check_range("temperature", self.temperature, 0.0, 100.0, lo_open=True)
        if self.thresholds is not None:
            if not isinstance(self.thresholds, dict) or any(
                    k not in FAMILIES or not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0)
                    for k, v in self.thresholds.items()):
                raise ParameterError("thresholds", self.thresholds,
                                     f"must map families {list(FAMILIES)} to positive numbers")

    def _unpack(self, X, reset: bool):
        from sklearn.utils.validation import validate_data

        X = validate_data(self, X, reset=reset, dtype=np.float64, ensure_all_finite=True)
        if X.shape[1] < N_META + 64:
            raise ParameterError("X", X.shape, f"needs {N_META} frequency columns {FREQ_COLUMNS} and at least "
                                 "64 samples per row (see models.diagnoser.pack)")
        return X[:, :N_META], X[:, N_META:]

    def _scores(self, meta, sig, families) -> np.ndarray:
        need = {"rpm"} | {FAMILIES[f][0] for f in families} | {FAMILIES[f][2] for f in families
                                                                if FAMILIES[f][2] not in (None, "shaft")}
        for j, col in enumerate(FREQ_COLUMNS):
            if col in need and not np.all(meta[:, j] > 0):
                bad = meta[:, j][~(meta[:, j] > 0)][0]
                raise ParameterError(col, float(bad), "must be a positive frequency for every window "
                                     f"(needed by the families {list(families)})")
        out = np.empty((len(sig), len(families)))
        for i in range(len(sig)):
            fr = dict(zip(FREQ_COLUMNS, meta[i]))
            sc = family_scores(sig[i], float(self.fs), fr, families, int(self.n_harmonics), float(self.tol),
                               self.nlevel)
            out[i] = [sc[f] for f in families]
        return np.where(np.isfinite(out), out, 0.0)

    # -- estimator API ------------------------------------------------------------------------------
    def set_fixed(self, classes, thresholds: dict | None = None, multilabel: bool = False) -> "ClassicalDiagnoser":
        """Ready to predict ``classes`` with fixed thresholds (``thresholds``, else the parameter
        ``thresholds``) and no training data; every fault family of ``classes`` needs one.  Used for
        the untrained expert baseline and to restore a saved model.  ``multilabel``: ``classes``
        are the families (labels) of a multi-label diagnoser."""
        self._check_params()
        thr = self.thresholds if thresholds is None else thresholds
        self.multilabel_ = bool(multilabel)
        if multilabel:
            self.classes_ = self._check_families(classes)
            self.families_ = self.classes_.tolist()
        else:
            self.classes_, self.families_ = self._check_classes(np.asarray(classes))
        missing = [f for f in self.families_ if f not in (thr or {})]
        if missing:
            raise ParameterError("thresholds", thr, f"needs a positive threshold for {missing}")
        if not all(isinstance(thr[f], (int, float)) and math.isfinite(thr[f]) and thr[f] > 0 for f in self.families_):
            raise ParameterError("thresholds", thr, "must be positive numbers")
        self.thresholds_ = {f: float(thr[f]) for f in self.families_}
        return self

    @staticmethod
    def _check_classes(y):
        classes = np.unique(y)
        allowed = [HEALTHY, *FAMILIES]
        bad = [c for c in classes.tolist() if c not in allowed]
        if bad or HEALTHY not in classes.tolist() or len(classes) < 2:
            raise ParameterError("y", classes.tolist()[:6], f"classes must be '{HEALTHY}' plus at least one of "
                                 f"{list(FAMILIES)}; got {len(classes)} class(es)")
        return classes, [c for c in classes.tolist() if c != HEALTHY]

    @staticmethod
    def _check_families(names):
        if names is None:
            raise ParameterError("label_names", None, f"must name the family ({list(FAMILIES)}) of every column "
                                 "of a multi-label y")
        out = np.asarray(list(names), dtype=object)
        if out.ndim != 1 or len(out) < 1 or len(set(out.tolist())) != len(out) or \
                any(f not in FAMILIES for f in out.tolist()):
            raise ParameterError("label_names", list(out.tolist()) if out.ndim == 1 else names,
                                 f"must be distinct fault families of {list(FAMILIES)}")
        return out

    def fit(self, X, y):
        """Validate, compute the family scores of the training windows, fit the free thresholds."""
        from sklearn.utils.multiclass import check_classification_targets, type_of_target

        self._check_params()
        meta, sig = self._unpack(X, reset=True)
        y = np.asarray(y)
        self.multilabel_ = y.ndim == 2 and type_of_target(y) == "multilabel-indicator"
        if self.multilabel_:
            self.classes_ = self._check_families(self.label_names)
            self.families_ = self.classes_.tolist()
            if y.shape != (len(sig), len(self.families_)):
                raise ParameterError("y", y.shape, f"must be a 0/1 indicator [{len(sig)}, {len(self.families_)}] "
                                     f"(one column per family of label_names)")
            positive = {f: y[:, j] == 1 for j, f in enumerate(self.families_)}
            if any(p.all() or not p.any() for p in positive.values()):
                raise ParameterError("y", [int(p.sum()) for p in positive.values()],
                                     "every label needs positive and negative training rows")
        else:
            if y.ndim != 1 or len(y) != len(sig):
                raise ParameterError("y", getattr(y, "shape", None), f"must hold one label per row ({len(sig)})")
            check_classification_targets(y)
            self.classes_, self.families_ = self._check_classes(y)
            positive = {f: y == f for f in self.families_}
        fixed = dict(self.thresholds or {})
        free = [f for f in self.families_ if f not in fixed]
        self.thresholds_ = {f: float(fixed[f]) for f in self.families_ if f in fixed}
        if free:
            S = self._scores(meta, sig, self.families_)
            for f in free:
                self.thresholds_[f] = _threshold(S[:, self.families_.index(f)], positive[f])
        return self

    def logits(self, X) -> np.ndarray:
        """[n, n_classes] logits in ``classes_`` order: 0 for healthy, ln(score / threshold) / T."""
        from sklearn.utils.validation import check_is_fitted

        check_is_fitted(self, "thresholds_")
        meta, sig = self._unpack(X, reset=False)
        S = self._scores(meta, sig, self.families_)
        thr = np.array([self.thresholds_[f] for f in self.families_])
        z = np.log(np.clip(S, 1e-300, None) / thr) / float(self.temperature)
        if getattr(self, "multilabel_", False):
            return z  # one logit per family (classes_ = families_)
        out = np.zeros((len(sig), len(self.classes_)))
        for j, f in enumerate(self.families_):
            out[:, self.classes_.tolist().index(f)] = z[:, j]
        return out

    def predict_proba(self, X) -> np.ndarray:
        """[n, n_classes] class probabilities; multi-label: [n, n_families] logistic(ln(r_c) / T)."""
        z = np.clip(self.logits(X), -50, 50)
        if getattr(self, "multilabel_", False):
            return np.clip(1.0 / (1.0 + np.exp(-z)), 1e-9, 1 - 1e-9)
        e = np.exp(z - z.max(axis=1, keepdims=True))
        return e / e.sum(axis=1, keepdims=True)

    def predict(self, X) -> np.ndarray:
        """Class names; multi-label: the [n, n_families] 0/1 indicator of r_c > 1."""
        z = self.logits(X)
        if getattr(self, "multilabel_", False):
            return (z > 0).astype(np.int64)
        return self.classes_[z.argmax(axis=1)]
