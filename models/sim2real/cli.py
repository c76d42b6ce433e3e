"""``faultgen sim2real-eval`` (registered by :mod:`models.cli`)."""
from __future__ import annotations

from pathlib import Path

from .evaluate import METRICS_FILE, evaluate_real, parse_score_part
from .report import REPORT_FILE, format_summary


def cmd_sim2real_eval(a) -> None:
    """``faultgen sim2real-eval``: skipped (exit 0) when the real-data folder does not exist."""
    real = Path(a.realdata)
    if not real.is_dir():
        print(f"real-data evaluation skipped: {real} does not exist (pass --realdata DIR with the real "
              "recordings)")
        return
    out = a.out if a.out else Path(a.run) / "real_eval"
    score_part = parse_score_part(getattr(a, "score_part", None))
    m = evaluate_real(a.run, real, out_dir=out, dataset_dir=a.data, progress=not getattr(a, "quiet", False),
                      refine_speed=getattr(a, "refine_speed", None), score_part=score_part)
    print(format_summary(m))
    print(f"wrote {Path(out) / METRICS_FILE} and {Path(out) / REPORT_FILE}")
