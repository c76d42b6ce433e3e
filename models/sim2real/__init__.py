"""Sim-to-real evaluation: classifiers trained on simulated rows, applied to real recordings.

Modules: :mod:`.rates` (common band, model rate, rate audit), :mod:`.evaluate` (models and expert
on the real rows, ``real_metrics.json``), :mod:`.plots`, :mod:`.report` (``real_report.md``, console
summary), :mod:`.cli` (``faultgen sim2real-eval``).

* :func:`faultgen.realdata.folder.import_realdata` — every recording of a real-data folder (CWRU
  ``.mat`` files listed in its ``index.csv`` on the faulty bearing's accelerometer, MFPT files) as
  faultgen rows; :func:`faultgen.realdata.folder.group_members` — the recording groups below.
* :func:`evaluate_real` — every saved model of a training run (``cnn``, ``logreg``, ``forest``,
  ``gboost``, ``envelope``: whichever exist) plus the untrained classical expert baseline on those
  rows; writes ``real_metrics.json``, ``real_report.md`` and PNG plots.

Rates: :mod:`models.sim2real.rates`; groups: :mod:`faultgen.realdata.folder`; the expert
baseline: :mod:`models.sim2real.evaluate`.

Metrics per window and per recording (mean window probability), threshold 0.5:
:func:`models.metrics.classification_metrics` (balanced accuracy, ROC AUC where both classes
exist, confusion matrix [[TN, FP], [FN, TP]]).

Scores in the model's classes: :mod:`.scoring` — a real recording is scored iff its ``fault``
(healthy / outer / inner / ball) is one of the model's ``classes`` (others: "not scored"; for a
binary model the scored set is the label 0/1 set above); prediction = class of the largest mean
window probability; per group (overall, fault size, fault kind, position, load, dataset)
balanced accuracy and macro-F1 per recording with a stratified percentile bootstrap 95 % interval
over recordings (B = 2000, seed 0), per-window figures, and a confusion-matrix PNG per model.
Both tracks of ``make sim2real``: :mod:`.tracks`.

Protocol (what may use real data)
---------------------------------
The real recordings are an evaluation set. The only use of real data before evaluation is the
**healthy-calibrated track**, and it uses **only healthy recordings** of the target machine
(for CWRU: ``faultgen calibrate`` on 97): the measurement chain and background levels of a
recipe are fitted to them; no label and no fault recording enter. The **zero-shot track** uses no
real data at all before evaluation.

No real fault recording is used — in either track — for training, model or hyper-parameter
selection (``GridSearchCV`` runs on the synthetic validation split), decision thresholds (the
``envelope`` diagnoser's thresholds are fitted on the synthetic training split; the ``expert``
uses the fixed physics threshold; every trained model decides by 0.5 / argmax), or early stopping
(CNN: synthetic validation split). Test-time preprocessing (common band per source, resampling
to the model's rate, the CNN's spectral pre-whitening) uses only the recording's own signal and
its metadata (rate, speed, bearing), never a label. Every choice made after real results were seen is listed in
docs/realdata.md with what it changed.

Security: see :mod:`models.artifacts` (trust note).
"""
from __future__ import annotations

from .evaluate import EXPERT, METRICS_FILE, evaluate_real, expert_model
from .plots import PLOTS
from .rates import audit_rates, harmonize_rates, rows_to_batch
from .report import REPORT_FILE, format_summary, write_real_report
from .scoring import balanced_accuracy, bootstrap_interval, macro_f1, scored_mask

__all__ = ["EXPERT", "METRICS_FILE", "PLOTS", "REPORT_FILE", "audit_rates", "balanced_accuracy", "bootstrap_interval", "evaluate_real",
           "expert_model", "format_summary", "harmonize_rates", "macro_f1", "rows_to_batch", "scored_mask",
           "write_real_report"]
