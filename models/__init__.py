"""Classifiers trained on faultgen datasets: a WDCNN-style 1-D CNN and classical baselines.

Public API
----------
* :func:`models.train.train` — train one or all models on ``DIR/data/{train,validation,test}``
  shards for the manifest's ``classes`` (default healthy, outer), write ``out_dir/<model>/`` plus
  ``metrics.json``, ``report.md`` and PNG plots.
* :func:`models.train.evaluate` — metrics of a saved model on one split of a dataset.
* :func:`models.train.predict` — per-recording class probabilities (``p_<class>``) for the rows of
  one Parquet file.
* :func:`models.artifacts.load_model` — load a saved model folder.
* scikit-learn estimators: :class:`models.cnn.CNNClassifier` (torch, raw windows),
  :class:`models.diagnoser.ClassicalDiagnoser` (kurtogram + squared envelope spectrum, training-free
  but for its thresholds), :func:`models.baselines.make_pipeline` (``logreg``, ``forest``,
  ``gboost`` feature pipelines).

A dataset whose classes include a combined fault (``inner+outer``) is trained multi-label: one
probability per fault kind (:mod:`models.classes`).

Model names: ``cnn``, ``logreg``, ``forest``, ``gboost``, ``envelope`` (the classical diagnoser)
(:data:`MODEL_NAMES`).  Loading model folders: :data:`models.artifacts.TRUST_NOTE`.
"""

# The names live in models.artifacts so that nothing depends on this file being executed (an
# editable install made before this file existed treats ``models`` as a namespace package).
from .artifacts import MODEL_NAMES  # noqa: E402,F401
