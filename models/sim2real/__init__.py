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

Security: see :mod:`models.artifacts` (trust note).
"""
from __future__ import annotations

from .evaluate import EXPERT, METRICS_FILE, evaluate_real, expert_model
from .plots import PLOTS
from .rates import audit_rates, harmonize_rates, rows_to_batch
from .report import REPORT_FILE, format_summary, write_real_report

__all__ = ["EXPERT", "METRICS_FILE", "PLOTS", "REPORT_FILE", "audit_rates", "evaluate_real",
           "expert_model", "format_summary", "harmonize_rates", "rows_to_batch", "write_real_report"]
