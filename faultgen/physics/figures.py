"""`make figures`: the paper's Figs. 3–5 (and a Campbell diagram) for the `paper` rig at 1500 rpm.

    python -m faultgen.physics.figures --out figures
"""
from __future__ import annotations

import argparse
from pathlib import Path


def make_figures(out="figures", duration=2.0):
    from faultgen.physics.plots import campbell_plot, response_figure, spectrum_figure
    from faultgen.physics.scenario import Scenario
    from faultgen.physics.simulate import simulate

    out = Path(out)
    base = Scenario(rpm=1500.0, duration=duration, fs=20000.0)
    healthy = simulate(base)
    defect = simulate(base.replace(fault="outer"))
    paths = [
        response_figure(healthy, out / "fig3_healthy_response.png", "Fig. 3 — good bearing, 1500 rpm"),
        response_figure(defect, out / "fig4_defect_response.png", "Fig. 4 — outer-race defect, 1500 rpm"),
        spectrum_figure(healthy, defect, out / "fig5_spectra.png"),
        campbell_plot({"rig": "paper"}, 2.0e7, out=out / "campbell_paper.png"),
    ]
    return paths


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default="figures")
    p.add_argument("--duration", type=float, default=2.0)
    a = p.parse_args(argv)
    for path in make_figures(a.out, a.duration):
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
