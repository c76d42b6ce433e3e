"""``faultgen train | evaluate | predict`` — registered into faultgen's CLI by :func:`register`."""
from __future__ import annotations

import argparse
import json
import sys
import textwrap


from faultgen.cli import add_overwrite_flag, int_at_least

from faultgen.analysis.features import ENVELOPE_BANDS

from .artifacts import CNN_INPUTS, TRUST_NOTE

TRUST = textwrap.fill(TRUST_NOTE, 90)

MODELS = ("cnn", "logreg", "forest", "gboost", "envelope", "all")
#: Row columns ``train --target`` regresses (models.regression.TARGETS).
REGRESSION_TARGETS = ("rul_s", "time_s", "defect_width", "inner_defect_width", "ball_defect_width")


def cmd_train(a):
    from faultgen.io.paths import check_output_folder

    from .train import train

    check_output_folder(a.out, inputs=(a.data,))
    if a.target is not None:  # a regressor: per model test MAE, RMSE, R2 (and the PHM 2012 score of RUL)
        m = train(a.data, model=a.model, out_dir=a.out, seed=a.seed, channel=a.channel, window=a.window, hop=a.hop,
                  envelope_band=a.envelope_band, progress=not a.quiet, target=a.target, epochs=a.epochs,
                  batch_size=a.batch_size, lr=a.lr, patience=a.patience)
        print(json.dumps({"out": a.out, "mode": "regression", "target": a.target,
                          "models": {n: {k: r["test"].get(k) for k in ("mae", "rmse", "r2", "phm2012_score")}
                                     for n, r in m["models"].items()}}, indent=2))
        return
    m = train(a.data, model=a.model, out_dir=a.out, seed=a.seed, epochs=a.epochs, batch_size=a.batch_size,
              lr=a.lr, patience=a.patience, prewhiten=a.prewhiten, cnn_input=a.cnn_input, cnn_networks=a.cnn_networks, min_visibility=a.min_visibility,
              envelope_band=a.envelope_band, time_features=a.time_features,
              band_time_features=a.band_time_features, ball_spot_features=a.ball_spot_features,
              expert_features=a.expert_features,
              channel=a.channel, window=a.window, hop=a.hop, progress=not a.quiet, multi_label=a.multi_label)
    summary = {}
    for name, r in m["models"].items():
        rec = r["test"]["recording"]
        summary[name] = {"test_recording_accuracy": rec["accuracy"],
                         "test_recording_balanced_accuracy": rec["balanced_accuracy"],
                         "test_recording_macro_f1": rec["macro_f1"],
                         "test_window_balanced_accuracy": r["test"]["window"]["balanced_accuracy"],
                         "train_seconds": r["timing"]["train_seconds"]}
        if m["mode"] == "multilabel":
            summary[name].update(test_recording_subset_accuracy=rec["subset_accuracy"],
                                 test_recording_hamming_loss=rec["hamming_loss"],
                                 test_recording_per_kind_f1=rec["per_kind_f1"])
    print(json.dumps({"out": a.out, "mode": m["mode"], "models": summary}, indent=2))


def cmd_evaluate(a):
    from .train import evaluate

    print(json.dumps(evaluate(a.model, a.data, a.split, channel=a.channel, trust_pickle=a.trust_pickle), indent=2))


def cmd_predict(a):
    from .train import predict

    from pathlib import Path

    from faultgen.io.parquet import atomic_write
    from faultgen.io.paths import check_output, starts_with

    if a.out:  # before any work: never the input, the model folder or one of its files
        model = Path(a.model)
        check_output(a.out, inputs=(a.input, model, *(model.iterdir() if model.is_dir() else ())),
                     overwrite=a.overwrite, owned=starts_with(PREDICTION_HEADER))
    from faultgen.cli_data import _import_bearing

    from faultgen.physics.bearing import get_bearing

    bearing = _import_bearing(a)  # checked before any work
    bearing = get_bearing(bearing) if isinstance(bearing, str) else bearing
    df = predict(a.model, a.input, channel=a.channel, allow_resample=a.allow_resample, refine_speed=a.refine_speed,
                 trust_pickle=a.trust_pickle, bearing=bearing)
    if a.out:
        atomic_write(a.out, lambda tmp: df.to_csv(tmp, index=False))  # no partial CSV, normal permissions
        print(json.dumps({"out": a.out, "recordings": len(df),
                          "predicted": {str(k): int(v) for k, v in df["prediction"].value_counts().items()}}),
              file=sys.stderr)
    else:
        df.to_csv(sys.stdout, index=False)


#: How every prediction CSV starts (an existing ``--out`` starting so is faultgen's own).
PREDICTION_HEADER = "recording_id,"


def _trust_pickle_option(s):
    s.add_argument("--trust-pickle", action="store_true",
                   help="load a model folder with a pickled model.joblib (written before skops); a pickle "
                        "can run code when loaded: only for folders you trust")


def _refine_speed_option(s):
    from faultgen.analysis.speed import MAX_ERROR

    from .data import NOMINAL_MAX_ERROR

    s.add_argument("--refine-speed", nargs="?", type=float, const=MAX_ERROR, default=None, metavar="MAX_ERROR",
                   help="read every recording's shaft speed from its own spectrum (shaft harmonics) within "
                        f"rpm x (1 +- MAX_ERROR), default {MAX_ERROR:g}, before the models see it; a record "
                        "without clear shaft lines keeps its rpm. Without this option only the rows whose "
                        f"rpm_source is 'nominal' are read so (within +-{NOMINAL_MAX_ERROR:g})")
    s.add_argument("--no-refine-speed", dest="refine_speed", action="store_const", const=False,
                   help="keep every given rpm, nominal ones included")


_positive_int = int_at_least(1)
_nonneg_int = int_at_least(0)


def register(sub):
    """Add ``train``, ``evaluate`` and ``predict`` to faultgen's argparse subparsers."""
    fmt = argparse.RawDescriptionHelpFormatter
    s = sub.add_parser(
        "train", help="train classifiers on a generated dataset; writes models, metrics.json, report.md",
        formatter_class=fmt,
        description="Train on DIR/data/train-*.parquet, select/early-stop on validation, evaluate on test.\n"
                    "Classes: the manifest's 'classes' (default healthy, outer). When a class is combined\n"
                    "(e.g. inner+outer) every model is multi-label: one sigmoid per fault kind, a kind\n"
                    "present when its probability > 0.5 (--multi-label / --no-multi-label force it on / off).\n"
                    "Writes OUT/<model>/ (cnn: model.pt + config.json; logreg/forest/gboost: model.skops +\n"
                    "config.json; envelope (classical diagnoser): config.json), OUT/metrics.json, OUT/report.md\n"
                    "and PNG plots.\n\n"
                    + TRUST)
    s.add_argument("--data", required=True, metavar="DIR", help="dataset folder (manifest.json + data/*.parquet)")
    s.add_argument("--model", default="all", choices=MODELS, help="which model to train (default: all)")
    s.add_argument("--out", required=True, metavar="runs/NAME", help="output folder")
    s.add_argument("--epochs", type=_positive_int, default=None, help="CNN: maximum epochs (default 30)")
    s.add_argument("--batch-size", type=_positive_int, default=None, help="CNN: batch size (default 64)")
    s.add_argument("--lr", type=float, default=None, help="CNN: Adam learning rate (default 1e-3)")
    s.add_argument("--patience", type=_positive_int, default=None,
                   help="CNN: epochs without validation-loss improvement before stopping (default 5)")
    s.add_argument("--prewhiten", action="store_true", default=None,
                   help="CNN: whiten each window's spectrum first (invariance to the transfer path; used by make sim2real)")
    s.add_argument("--cnn-input", default=None, choices=CNN_INPUTS,
                   help="CNN: 'raw' windows (default); 'orders': each window's squared envelope spectrum on a "
                        "shaft-order axis (kurtogram band; needs rpm; independent of speed, rate and transfer path); "
                        "'families': the same spectrum in multiples of BPFO, BPFI and 2 BSF, one "
                        "channel each (needs the bearing's orders too; independent of the bearing)")
    s.add_argument("--cnn-networks", type=_positive_int, default=None, metavar="N",
                   help="CNN: a seed ensemble of N networks (seeds seed .. seed+N-1, each early-stopped on "
                        "its own), probabilities averaged (default 1; make sim2real: 5)")
    s.add_argument("--envelope-band", default=None, choices=ENVELOPE_BANDS,
                   help="logreg/forest/gboost: envelope features of the whole band ('full', default) or of each "
                        "window's fast-kurtogram band ('kurtogram')")
    s.add_argument("--time-features", action=argparse.BooleanOptionalAction, default=None,
                   help="logreg/forest/gboost: with (default) or without (--no-time-features: envelope-line "
                        "ratios only) the time-domain features crest, kurtosis, skewness, impulse, shape and "
                        "clearance factors")
    s.add_argument("--band-time-features", action="store_true", default=None,
                   help="logreg/forest/gboost: append the same time-domain features of each window's "
                        "kurtogram band (needs --envelope-band kurtogram)")
    s.add_argument("--ball-spot-features", action=argparse.BooleanOptionalAction, default=None,
                   help="logreg/forest/gboost, classes with ball: with or without the envelope lines of a ball "
                        "spot (FTF comb round 2 BSF, odd BSF multiples, cage lines; default: with; --no-ball-spot-features: the "
                        "input before them)")
    s.add_argument("--expert-features", action=argparse.BooleanOptionalAction, default=None,
                   help="logreg/forest/gboost: with or without the untrained expert's per-family envelope scores "
                        "as inputs (default: with for classes with ball, without otherwise)")
    s.add_argument("--min-visibility", type=float, default=None, metavar="FRACTION",
                   help="drop faulty train/validation recordings whose static fault visibility (share of the "
                        "ball load lost in the spall) is below this; the test split stays whole")
    s.add_argument("--seed", type=_nonneg_int, default=0, help="seed of every model (default 0)")
    s.add_argument("--channel", default=None,
                   help="signal channel (default: manifest's, else accel, else ay, else y)")
    s.add_argument("--window", type=_positive_int, default=None,
                   help="window length in samples (default: manifest 'window', else 2048)")
    s.add_argument("--hop", type=_positive_int, default=None, help="window hop in samples (default window/2)")
    s.add_argument("--multi-label", action=argparse.BooleanOptionalAction, default=None,
                   help="train multi-label (one probability per fault kind, targets multi-hot; healthy = none) "
                        "or not; default: multi-label exactly when a class of the dataset is combined (a+b)")
    s.add_argument("--target", default=None, choices=REGRESSION_TARGETS,
                   help="train regressors of this row column instead of classifiers (--model gboost: on the "
                        "feature models' features; cnn: the CNN with a regression head; all: both; degradation "
                        "datasets: rul_s, time_s, the spall widths); evaluated "
                        "on the test split's held-out runs with MAE, RMSE, R2 and the PHM 2012 score")
    s.add_argument("--quiet", action="store_true", help="no progress output on stderr")
    s.set_defaults(func=cmd_train)

    s = sub.add_parser(
        "evaluate", help="metrics (JSON) of a trained model on one split of a dataset", formatter_class=fmt,
        description="Confusion matrix, per-class recall, accuracy, balanced accuracy and macro-F1 (binary:\n"
                    "also ROC AUC) per window and per recording (mean window probability), with SNR / speed /\n"
                    "defect-width / visibility breakdowns. Multi-label models: also per-kind precision,\n"
                    "recall, F1, subset accuracy and Hamming loss (confusion matrix over the decoded classes).\n\n"
                    + TRUST)
    s.add_argument("--model", required=True, metavar="runs/NAME/MODEL", help="a model folder written by train")
    s.add_argument("--data", required=True, metavar="DIR", help="dataset folder")
    s.add_argument("--split", default="test", choices=["train", "validation", "test"], help="split (default test)")
    s.add_argument("--channel", default=None, help="read this channel instead of the model's (e.g. accel)")
    _trust_pickle_option(s)
    s.set_defaults(func=cmd_evaluate)

    s = sub.add_parser(
        "predict", help="per-recording class probabilities for the rows of a Parquet file (CSV)",
        formatter_class=fmt,
        description="Columns: recording_id, p_<class> for every class of the model (mean window\n"
                    "probability), prediction (the most probable class). Multi-label models: p_<kind> per\n"
                    "fault kind, prediction = the kinds above 0.5 joined with '+' (none: healthy). Rows at a higher sampling rate are\n"
                    "resampled to the model's; lower rates are refused unless --allow-resample. Every row\n"
                    "needs rpm and bpfo_hz (or bearing geometry); models with inner / ball classes also\n"
                    "bpfi_hz, bsf_hz, ftf_hz (or the geometry).\n\n"
                    + TRUST)
    s.add_argument("--model", required=True, metavar="runs/NAME/MODEL", help="a model folder written by train")
    s.add_argument("--input", required=True, metavar="FILE.parquet",
                   help="rows in faultgen's row schema, or a real-data folder with an index.csv (docs/realdata.md)")
    s.add_argument("--out", default=None, metavar="PRED.csv", help="write CSV here (default: stdout)")
    s.add_argument("--channel", default=None, help="read this channel instead of the model's (e.g. accel)")
    s.add_argument("--allow-resample", action="store_true",
                   help="accept rows sampled below the model's rate (upsampled: their Nyquist is below the "
                        "model's band, predictions are unreliable)")
    s.add_argument("--bearing", default=None, metavar="NAME",
                   help="the bearing of every row (catalog name), replacing the rows' geometry")
    s.add_argument("--geometry", default=None, metavar="N,BALL_MM,PITCH_MM,CONTACT_DEG",
                   help="the bearing of every row by its geometry (e.g. 9,7.94,39.04,0), replacing the rows'")
    _refine_speed_option(s)
    _trust_pickle_option(s)
    add_overwrite_flag(s)
    s.set_defaults(func=cmd_predict)

    def _sim2real_eval(a):
        from faultgen.io.paths import check_output_folder

        from .sim2real.cli import cmd_sim2real_eval

        if a.out is not None:
            check_output_folder(a.out, inputs=(a.run, a.realdata, a.data))
        cmd_sim2real_eval(a)

    s = sub.add_parser(
        "sim2real-eval", help="evaluate simulator-trained models on real recordings (CWRU, MFPT)",
        formatter_class=fmt,
        description="Apply every saved model of RUN (and the untrained kurtogram/envelope expert baseline)\n"
                    "to the real recordings of DIR (index.csv + .mat files): balanced accuracy, ROC AUC and\n"
                    "confusion matrices per window and per recording for CWRU 130-133/234-237 vs 97,\n"
                    "197-200 vs 97 and all outer vs 97. Writes OUT/real_metrics.json, OUT/real_report.md\n"
                    "and PNGs. A missing DIR skips the evaluation (exit 0).\n\n" + TRUST)
    s.add_argument("--run", required=True, metavar="runs/NAME", help="training run folder (RUN/<model>/)")
    s.add_argument("--realdata", required=True, metavar="DIR", help="real-data folder (index.csv, cwru/, mfpt/)")
    s.add_argument("--data", default=None, metavar="DATASET_DIR",
                   help="training dataset: a synthetic healthy/outer test row for the envelope-spectrum plot")
    s.add_argument("--out", default=None, metavar="DIR", help="output folder (default RUN/real_eval)")
    s.add_argument("--quiet", action="store_true", help="no progress output on stderr")
    s.add_argument("--score-part", action="append", default=None, metavar="RECORDING_ID=START,STOP",
                   help="score only that part of a record, fractions (repeatable): the rest trained the models, "
                        "e.g. cwru-97-DE=0.5,1 when the first half was a calibration's recorded background")
    _refine_speed_option(s)
    s.set_defaults(func=_sim2real_eval)

    from .twin import register as register_twin

    register_twin(sub)  # faultgen twin: healthy recording(s) -> calibrated twin -> model + report

    from .adapt import register as register_adapt

    register_adapt(sub)  # faultgen adapt: a run adapted to unlabeled target recordings
