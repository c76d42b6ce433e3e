"""Which damping makes the paper rig's response converge? Adaptive integrator at rtol 1e-6 vs 1e-9,
1 s of the defective `paper` rig at 1500 rpm, for light/default structural and lubricant damping.

    .venv/bin/python benchmarks/sensitivity.py

Prints, relative to the peak-to-peak of y: the largest pointwise difference in the first 10 ms and
over the whole second, and the relative differences of the RMS and of the 1–5 x BPFO amplitudes.
"""
import numpy as np

from faultgen.physics.scenario import Scenario
from faultgen.physics.simulate import simulate


def bpfo_amplitudes(rec, ch="y"):
    x = rec.channels[ch] - rec.channels[ch].mean()
    f = np.fft.rfftfreq(x.size, 1 / rec.fs)
    X = np.abs(np.fft.rfft(x * np.hanning(x.size)))
    b = rec.meta["bpfo_hz"]
    return np.array([X[np.abs(f - k * b) < 1.5].max() for k in range(1, 6)]), float(np.std(x))


def main():
    print(f"{'modal zeta':>10s} {'lambda s/m':>10s} {'first 10 ms':>12s} {'whole 1 s':>10s} {'RMS':>9s} {'BPFO 1-5x':>10s}")
    for zeta in (0.02, 0.05, 0.10):
        for lam in (0.0, 10.0):
            base = Scenario(fault="outer", duration=1.0, damping_ratio=zeta, contact_damping=lam)
            a, b = simulate(base.replace(rtol=1e-6)), simulate(base.replace(rtol=1e-9))
            ha, ra = bpfo_amplitudes(a)
            hb, rb = bpfo_amplitudes(b)
            d = np.abs(a.channels["y"] - b.channels["y"]) / np.ptp(b.channels["y"])
            n10 = int(0.01 * a.fs)
            print(f"{zeta:10.2f} {lam:10.1f} {d[:n10].max():12.1e} {d.max():10.1e} {abs(ra - rb) / rb:9.1e} "
                  f"{np.max(np.abs(ha - hb) / hb):10.1e}")


if __name__ == "__main__":
    main()
