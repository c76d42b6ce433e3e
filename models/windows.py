"""Rows -> fixed-length windows at the model's sampling rate.

A model is trained on windows of ``window`` samples (start every ``hop`` samples) of one channel
at one sampling rate ``fs``.  :func:`make_windows` turns a :class:`models.data.RowBatch` into such
windows: rows recorded at another rate are resampled (:func:`resample`, polyphase with a rational
approximation of ``fs / fs_row``), and every window keeps its recording's id, label, shaft speed and
characteristic orders (BPFO, BPFI, BSF, FTF as multiples of the shaft frequency) for the order
features and the classical diagnoser, and a class index into the model's class list
(:func:`models.classes.class_index`).

Order tracking.  A recording with a speed reference (a tachometer ``tach`` or a speed channel
``speed``, :attr:`models.data.RowBatch.references`) is windowed in the *order domain*: its signal,
at the model's rate, is read at equal shaft-angle steps (:func:`faultgen.analysis.orders.order_domain`)
as if the shaft turned at the constant rate of its slowest whole revolution, and its windows carry
that rate as their ``rpm``.  A fault line at order o then lands at o x rpm / 60 Hz in every window of
a run-up or coast-down, as in a constant-speed recording, so every feature, the CNN's order and
family inputs and the diagnoser need no change.  Recordings without a reference are windowed in time
as they are.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction
from typing import TYPE_CHECKING

import numpy as np

from faultgen.analysis.features import CHARACTERISTIC_ORDERS
from faultgen.errors import FaultgenError, ParameterError

from .classes import DEFAULT_CLASSES, class_index, check_classes

if TYPE_CHECKING:  # pandas and scipy.signal are imported where used: `faultgen --help` needs neither
    import pandas as pd

#: Characteristic frequencies carried per window, as orders of the shaft frequency.
ORDER_NAMES = CHARACTERISTIC_ORDERS

#: Largest denominator of the resampling ratio and the largest relative rate error accepted.
MAX_DENOMINATOR = 1000
MAX_RATE_ERROR = 1e-3


@dataclass(frozen=True)
class WindowSpec:
    """What a model eats: ``channel`` at ``fs`` [Hz], windows of ``window`` samples every ``hop``."""

    channel: str
    fs: float
    window: int
    hop: int

    def __post_init__(self):
        if not isinstance(self.channel, str) or not self.channel:
            raise ParameterError("channel", self.channel, "must be a channel name such as 'accel' or 'y'")
        if not (isinstance(self.fs, (int, float)) and math.isfinite(self.fs) and self.fs > 0):
            raise ParameterError("fs", self.fs, "must be a positive sampling rate [Hz]")
        if not isinstance(self.window, (int, np.integer)) or self.window < 128:
            raise ParameterError("window", self.window, "must be an integer >= 128 samples")
        if not isinstance(self.hop, (int, np.integer)) or self.hop < 1:
            raise ParameterError("hop", self.hop, "must be a positive integer number of samples")

    def to_dict(self) -> dict:
        return {"channel": self.channel, "fs": float(self.fs), "window": int(self.window), "hop": int(self.hop)}

    @classmethod
    def from_dict(cls, d: dict) -> "WindowSpec":
        try:
            return cls(str(d["channel"]), float(d["fs"]), int(d["window"]), int(d["hop"]))
        except (KeyError, TypeError, ValueError) as e:
            raise FaultgenError(f"window spec {d!r} is incomplete or invalid: {e}") from None


@dataclass
class Windows:
    """Windows of many recordings.

    ``X`` [n, window] float32; per window: ``recording_id``, ``label`` (index into ``classes``,
    -1 for a recording of no listed class), ``rpm``, ``bpfo_order`` and ``orders`` [n, 4]
    (:data:`ORDER_NAMES` per shaft revolution, NaN where neither the row's ``*_hz`` column nor the
    bearing geometry gives it); ``recordings`` = one row per recording (metadata + ``n_windows``),
    in input order.  ``cache`` holds derived arrays (features) keyed by the deriving code.
    """

    X: np.ndarray
    recording_id: np.ndarray
    label: np.ndarray
    rpm: np.ndarray
    bpfo_order: np.ndarray
    spec: WindowSpec
    recordings: pd.DataFrame
    orders: np.ndarray | None = None
    classes: tuple = DEFAULT_CLASSES
    cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        if self.orders is None:
            self.orders = np.column_stack([self.bpfo_order] + [np.full(len(self.bpfo_order), np.nan)] * 3)

    def __len__(self) -> int:
        return int(self.X.shape[0])

    @property
    def fs(self) -> float:
        return self.spec.fs

    def subset(self, mask) -> "Windows":
        import pandas as pd

        mask = np.asarray(mask)
        keep_ids = pd.unique(self.recording_id[mask])
        rec = self.recordings[self.recordings["recording_id"].isin(keep_ids)].reset_index(drop=True)
        return Windows(self.X[mask], self.recording_id[mask], self.label[mask], self.rpm[mask],
                       self.bpfo_order[mask], self.spec, rec, self.orders[mask], self.classes)

    def freqs_hz(self) -> np.ndarray:
        """[n, 4] characteristic frequencies [Hz] (:data:`ORDER_NAMES`) of every window."""
        return self.orders * (self.rpm / 60.0)[:, None]

    def class_names(self) -> np.ndarray:
        """Class name of every window (object array; '' for label -1)."""
        names = np.array(list(self.classes) + [""], dtype=object)
        return names[np.where(self.label >= 0, self.label, len(self.classes))]


def rate_ratio(fs_in: float, fs_out: float) -> tuple[int, int]:
    """(up, down) with up/down ≈ fs_out/fs_in (FaultgenError when no close ratio exists)."""
    r = Fraction(float(fs_out) / float(fs_in)).limit_denominator(MAX_DENOMINATOR)
    if r.numerator == 0 or abs(float(r) * fs_in / fs_out - 1.0) > MAX_RATE_ERROR:
        raise FaultgenError(f"cannot resample {fs_in:g} Hz to {fs_out:g} Hz with a rational factor "
                            f"(denominator <= {MAX_DENOMINATOR})")
    return r.numerator, r.denominator


def resample(x, fs_in: float, fs_out: float) -> np.ndarray:
    """Resample a 1-D signal from ``fs_in`` to ``fs_out`` [Hz] (scipy ``resample_poly``, Kaiser FIR
    anti-aliasing).  Returns float32; the input unchanged when the rates agree."""
    x = np.asarray(x, dtype=np.float32)
    if fs_in == fs_out:
        return x
    up, down = rate_ratio(fs_in, fs_out)
    if up == down:
        return x
    from scipy.signal import resample_poly

    return resample_poly(x.astype(np.float64), up, down, padtype="line").astype(np.float32)


def bpfo_order_of(row) -> float:
    """BPFO / shaft frequency from ``bpfo_hz`` and ``rpm``, else from the bearing geometry
    (n/2 · (1 - d/D · cos α)); NaN when neither is available."""
    rpm, bpfo = row.get("rpm"), row.get("bpfo_hz")
    if _finite_pos(rpm) and _finite_pos(bpfo):
        return float(bpfo) / (float(rpm) / 60.0)
    n, d, dp = row.get("n_balls"), row.get("ball_diameter"), row.get("pitch_diameter")
    a = row.get("contact_angle")
    a = 0.0 if a is None or not np.isfinite(a) else float(a)
    if _finite_pos(n) and _finite_pos(d) and _finite_pos(dp):
        return float(n) / 2.0 * (1.0 - float(d) / float(dp) * math.cos(a))
    return float("nan")


def orders_of(row) -> tuple:
    """(BPFO, BPFI, BSF, FTF) / shaft frequency of a row: from its ``*_hz`` columns and ``rpm``,
    else from the bearing geometry (ball count n, ball / pitch diameter d / D, contact angle α:
    BPFO = n/2 (1 - γ), BPFI = n/2 (1 + γ), BSF = D/(2d) (1 - γ²), FTF = (1 - γ)/2, γ = d/D cos α);
    NaN where neither is available."""
    fr = float(row["rpm"]) / 60.0 if _finite_pos(row.get("rpm")) else float("nan")
    n, d, dp = row.get("n_balls"), row.get("ball_diameter"), row.get("pitch_diameter")
    a = row.get("contact_angle")
    a = 0.0 if a is None or not np.isfinite(a) else float(a)
    geo = _finite_pos(n) and _finite_pos(d) and _finite_pos(dp)
    g = float(d) / float(dp) * math.cos(a) if geo else float("nan")
    from_geo = {"bpfo": float(n) / 2 * (1 - g) if geo else float("nan"),
                "bpfi": float(n) / 2 * (1 + g) if geo else float("nan"),
                "bsf": float(dp) / (2 * float(d)) * (1 - g * g) if geo else float("nan"),
                "ftf": (1 - g) / 2 if geo else float("nan")}
    out = []
    for name in ORDER_NAMES:
        hz = row.get(f"{name}_hz")
        out.append(float(hz) / fr if _finite_pos(hz) and math.isfinite(fr) else from_geo[name])
    return tuple(out)


def _finite_pos(v) -> bool:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return False
    return math.isfinite(v) and v > 0


def tracked_signal(x, fs_row: float, fs: float, reference: dict, rid=None) -> tuple[np.ndarray, float]:
    """``(signal, rpm)``: ``x`` (already at the model's rate ``fs``) in the order domain
    (:func:`faultgen.analysis.orders.order_domain`) from its speed ``reference`` (``{"tach": ...,
    "pulses_per_rev": k}`` or ``{"speed": ...}`` sampled at the row's rate ``fs_row``); ``rpm`` the
    reference rate of the result (the slowest whole revolution).  FaultgenError naming the recording
    when the reference cannot track it (too few tachometer edges, a shaft that stops or turns back)."""
    from faultgen.analysis import orders

    try:
        if "tach" in reference:
            ref = np.asarray(reference["tach"], dtype=float)
            angle = orders.shaft_angle_from_tach(ref, fs_row, int(reference.get("pulses_per_rev") or 1))
        else:
            ref = np.asarray(reference["speed"], dtype=float)
            if not np.all(np.isfinite(ref) & (ref > 0)):
                raise ValueError("the speed channel must be positive and finite")
            angle = orders.shaft_angle_from_speed(ref, fs_row)
        t = np.arange(x.size) / fs
        ok = np.isfinite(angle)
        t_row = np.arange(angle.size)[ok] / fs_row
        inside = (t >= t_row[0]) & (t <= t_row[-1])
        a = np.full(x.size, np.nan)
        a[inside] = np.interp(t[inside], t_row, angle[ok])
        y, rate = orders.order_domain(x, fs, a)
    except ValueError as e:
        raise FaultgenError(f"recording {rid!r}: order tracking from its {next(iter(reference))} channel "
                            f"failed: {e}") from None
    return y.astype(np.float32), 60.0 * rate


def make_windows(batch, spec: WindowSpec, require_labels: bool = False, classes=None,
                 order_tracking: bool = True) -> Windows:
    """Cut every recording of ``batch`` (a :class:`models.data.RowBatch`) into windows of ``spec``.

    Rows whose ``fs`` differs from ``spec.fs`` are resampled first.  With ``order_tracking`` a
    recording with a speed reference is windowed in the order domain (:func:`tracked_signal`, the
    module's docstring) and ``recordings`` gets the columns ``order_tracking`` (the reference
    channel, or None) and ``tracked_rpm``.  FaultgenError (naming the
    recording) for a recording without a usable ``rpm``, without bearing data for the BPFO order,
    with no ``fs``, or shorter than one window.  ``classes`` (default healthy, outer) gives each
    window its class index (:func:`models.classes.class_index`); ``require_labels=True`` drops rows
    of no listed class (counted in ``recordings.attrs['n_dropped_unlabelled']``).
    """
    from faultgen.analysis.features import window_signal

    classes = check_classes(DEFAULT_CLASSES if classes is None else classes)
    meta = batch.meta
    dup = meta["recording_id"][meta["recording_id"].duplicated()].unique()
    if len(dup):
        raise FaultgenError(f"recording ids must be unique, but {list(dup[:3])} occur more than once "
                            "(windows are aggregated per recording id)")
    n_dropped = 0
    xs, ids, labels, rpms, orders, allorders, nwin = [], [], [], [], [], [], []
    keep_rows, tracked = [], []
    refs = getattr(batch, "references", None) if order_tracking else None
    for i, sig in enumerate(batch.signals):
        row = meta.iloc[i].to_dict()
        rid = row["recording_id"]
        label = class_index(row, classes)
        if require_labels and label < 0:
            n_dropped += 1
            continue
        if not _finite_pos(row.get("rpm")):
            raise FaultgenError(f"recording {rid!r} has no shaft speed (rpm = {row.get('rpm')!r}); "
                                "the models need rpm for the BPFO order features")
        order = bpfo_order_of(row)
        if not _finite_pos(order):
            raise FaultgenError(f"recording {rid!r} has neither bpfo_hz nor the bearing geometry "
                                "(n_balls, ball_diameter, pitch_diameter) needed for the BPFO order")
        if not _finite_pos(row.get("fs")):
            raise FaultgenError(f"recording {rid!r} has no sampling rate (fs = {row.get('fs')!r})")
        x = resample(sig, float(row["fs"]), spec.fs)
        rpm = float(row["rpm"])
        ref = refs[i] if refs is not None else None
        if ref is not None:
            if not np.all(np.isfinite(x)):
                raise FaultgenError(f"recording {rid!r} contains NaN or infinite samples")
            x, rpm = tracked_signal(x, float(row["fs"]), spec.fs, ref, rid)
        tracked.append((next(iter(ref)), rpm) if ref is not None else (None, float("nan")))
        if x.size < spec.window:
            raise FaultgenError(
                f"recording {rid!r} is too short for one window: {x.size} samples at {spec.fs:g} Hz "
                f"({x.size / spec.fs:.4g} s) < window {spec.window} ({spec.window / spec.fs:.4g} s)")
        if not np.all(np.isfinite(x)):
            raise FaultgenError(f"recording {rid!r} contains NaN or infinite samples")
        w = window_signal(x, spec.window, spec.hop)
        xs.append(w)
        k = w.shape[0]
        ids.append(np.full(k, rid, dtype=object))
        labels.append(np.full(k, label, dtype=np.int64))
        rpms.append(np.full(k, rpm))
        orders.append(np.full(k, order))
        allorders.append(np.tile(np.array(orders_of(row), dtype=float), (k, 1)))
        nwin.append(k)
        keep_rows.append(i)
    if not xs:
        raise FaultgenError("no recordings to window" + (f" (none of the classes {list(classes)})" if n_dropped else ""))
    rec = meta.iloc[keep_rows].reset_index(drop=True).copy()
    rec["n_windows"] = nwin
    rec["bpfo_order"] = [o[0] for o in orders]
    if any(r is not None for r, _ in tracked):
        rec["order_tracking"] = [r for r, _ in tracked]
        rec["tracked_rpm"] = [v for _, v in tracked]
    rec.attrs["n_dropped_unlabelled"] = n_dropped
    return Windows(np.ascontiguousarray(np.concatenate(xs), dtype=np.float32), np.concatenate(ids),
                   np.concatenate(labels), np.concatenate(rpms), np.concatenate(orders), spec, rec,
                   np.concatenate(allorders), tuple(classes))
