"""faultgen command line: thin argument parsing over library calls.

Every command is a function a user can call from Python too; errors faultgen raises on purpose
are printed as one line (no traceback) with exit status 2.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time


def _floats(text):
    try:
        return tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def cmd_frequencies(a):
    from faultgen.physics.bearing import get_bearing

    freqs = get_bearing(a.bearing).frequencies(a.rpm)
    print(json.dumps(freqs, indent=2))


def _default_bearing_stiffness(rig_kw):
    from faultgen.physics.scenario import Scenario
    from faultgen.physics.simulate import bearing_stiffness_matrix, build_system

    sysa = build_system(Scenario(**rig_kw, duration=0.01, settle_time=0.0))
    kb = bearing_stiffness_matrix(sysa, sysa.u0)
    iy = int(sysa.bearings[1]["iy"])
    return float(kb[iy, iy])


def _rig_kw(a):
    kw = {"rig": a.rig}
    if a.disk_positions is not None:
        kw["disk_positions"] = a.disk_positions
    if a.shaft_density is not None:
        kw["shaft_density"] = a.shaft_density
    return kw


def cmd_modes(a):
    from faultgen.physics.rig import get_rig, linear_modes

    rig_kw = _rig_kw(a)
    rig = get_rig(a.rig, disk_positions=a.disk_positions, shaft_density=a.shaft_density)
    k = a.bearing_stiffness
    k_note = "given"
    if k is None:
        k = _default_bearing_stiffness(rig_kw)
        k_note = "vertical contact stiffness of the test bearing, linearized at the static equilibrium"
    modes = linear_modes(rig, k, a.rpm or 0.0, a.n_modes)
    out = dict(rig.to_dict())
    out.update({
        "bearing_stiffness_n_per_m": k,
        "bearing_stiffness_source": k_note,
        "rpm": a.rpm or 0.0,
        "natural_frequencies_hz": [m["frequency_hz"] for m in modes],
        "whirl": [m["whirl"] for m in modes],
    })
    print(json.dumps(out, indent=2))
    if a.plot:
        a.out = a.plot
        cmd_campbell(a, k=k)


def cmd_campbell(a, k=None):
    from faultgen.physics.plots import campbell_plot

    rig_kw = _rig_kw(a)
    if k is None:
        k = a.bearing_stiffness or _default_bearing_stiffness(rig_kw)
    path = campbell_plot(rig_kw, k, bearing=a.bearing, rpm_max=a.rpm_max, out=a.out)
    print(f"wrote {path}")


def cmd_simulate(a):
    from faultgen.io.parquet import write_rows
    from faultgen.physics.scenario import Scenario
    from faultgen.physics.simulate import simulate

    kw = dict(rpm=a.rpm, fault="outer" if a.fault == "outer" else "healthy", rig=a.rig,
              bearing=a.bearing, duration=a.duration, fs=a.fs, seed=a.seed, integrator=a.integrator,
              radial_load=a.radial_load, damping_ratio=a.damping_ratio, snr_db=a.snr_db,
              settle_time=a.settle_time, defect_profile=a.defect_profile)
    if a.defect_width_mm is not None:
        kw["defect_width"] = a.defect_width_mm * 1e-3
    if a.defect_depth_mm is not None:
        kw["defect_depth"] = a.defect_depth_mm * 1e-3
    if a.defect_angle_deg is not None:
        kw["defect_angle"] = math.radians(a.defect_angle_deg)
    if a.clearance_um is not None:
        kw["clearance"] = a.clearance_um * 1e-6
    if a.disk_positions is not None:
        kw["disk_positions"] = a.disk_positions
    if a.shaft_density is not None:
        kw["shaft_density"] = a.shaft_density
    sc = Scenario(**kw)
    t0 = time.perf_counter()
    rec = simulate(sc, recording_id=a.recording_id)
    wall = time.perf_counter() - t0
    write_rows([rec.to_row()], a.out)
    print(json.dumps({"out": str(a.out), "fault": sc.fault, "samples": rec.n_samples, "fs": rec.fs,
                      "bpfo_hz": rec.meta["bpfo_hz"], "wall_s": round(wall, 3),
                      "integrator_steps": rec.meta["integrator_steps"]}))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="faultgen", description=__doc__.splitlines()[0])
    from faultgen import __version__

    p.add_argument("--version", action="version", version=f"faultgen {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub.add_parser("frequencies", help="kinematic bearing frequencies (JSON, Hz)",
                       description="Print FTF, BPFO, BPFI and BSF in Hz as JSON.")
    s.add_argument("--bearing", required=True, help="catalog name: paper, 6205-2RS, 6203-2RS, mfpt")
    s.add_argument("--rpm", required=True, type=float, help="shaft speed [rev/min]")
    s.set_defaults(func=cmd_frequencies)

    def rig_args(s):
        s.add_argument("--rig", default="paper", help="rig preset (default: paper)")
        s.add_argument("--disk-positions", type=_floats, default=None, metavar="F1,F2",
                       help="disk positions as fractions of the bearing span (default 1/3,2/3)")
        s.add_argument("--shaft-density", type=float, default=None, metavar="KG_M3",
                       help="shaft density (default: the paper's stated 1.094 kg shaft mass)")

    s = sub.add_parser("modes", help="natural frequencies of the linear rotor (JSON)",
                       description="Lowest lateral natural frequencies, bearings as isotropic springs.")
    rig_args(s)
    s.add_argument("--bearing-stiffness", type=float, default=None, metavar="N_PER_M",
                   help="bearing spring [N/m] (default: Hertz contact linearized at the static load)")
    s.add_argument("--rpm", type=float, default=0.0, help="speed for gyroscopic splitting [rev/min]")
    s.add_argument("--n-modes", type=int, default=6, help="number of modes (pairs) to list")
    s.add_argument("--plot", default=None, metavar="PNG", help="also draw the Campbell diagram here")
    s.add_argument("--bearing", default="paper", help="bearing whose BPFO lines the plot shows")
    s.add_argument("--rpm-max", type=float, default=6000.0, help="Campbell diagram speed range")
    s.set_defaults(func=cmd_modes)

    s = sub.add_parser("campbell", help="Campbell diagram (PNG) with 1x, BPFO and harmonic lines",
                       description="Whirl frequencies vs speed, with the 1x and BPFO k-x excitation lines.")
    rig_args(s)
    s.add_argument("--bearing-stiffness", type=float, default=None, metavar="N_PER_M")
    s.add_argument("--bearing", default="paper")
    s.add_argument("--rpm-max", type=float, default=6000.0)
    s.add_argument("--out", default="campbell.png")
    s.set_defaults(func=cmd_campbell)

    s = sub.add_parser("simulate", help="simulate one recording into a one-row Parquet file",
                       description="Simulate the rotor-bearing model and write one recording (one row).")
    rig_args(s)
    s.add_argument("--rpm", type=float, default=1500.0, help="shaft speed [rev/min]")
    s.add_argument("--fault", choices=["outer", "none"], default="none", help="outer-race spall or healthy")
    s.add_argument("--bearing", default="paper", help="bearing catalog name")
    s.add_argument("--defect-width-mm", type=float, default=None, help="spall width W [mm] (default 1)")
    s.add_argument("--defect-depth-mm", type=float, default=None, help="spall depth H [mm] (default 0.2)")
    s.add_argument("--defect-angle-deg", type=float, default=None,
                   help="spall centre, degrees from +x counter-clockwise (default 270 = bottom, load zone)")
    s.add_argument("--defect-profile", choices=["rectangular", "geometric"], default="rectangular")
    s.add_argument("--clearance-um", type=float, default=None, help="radial clearance [um]")
    s.add_argument("--radial-load", type=float, default=0.0, help="extra downward load on the test bearing [N]")
    s.add_argument("--damping-ratio", type=float, default=0.05, help="modal damping ratio of the rotor")
    s.add_argument("--snr-db", type=float, default=None, help="add white noise at this SNR [dB]")
    s.add_argument("--duration", type=float, default=1.0, help="output length after settling [s]")
    s.add_argument("--settle-time", type=float, default=0.1, help="discarded start-up [s]")
    s.add_argument("--fs", type=float, default=20000.0, help="output sampling rate [Hz]")
    s.add_argument("--integrator", choices=["dopri", "rk4"], default="dopri")
    s.add_argument("--seed", type=int, default=0, help="noise seed")
    s.add_argument("--recording-id", default=None)
    s.add_argument("--out", required=True, metavar="FILE.parquet")
    s.set_defaults(func=cmd_simulate)

    _register_extra(sub)
    return p


def _register_extra(sub):
    """Commands of the later stages (generator, models, importers) register here if present."""
    import importlib

    for mod in ("faultgen.cli_data", "models.cli"):
        try:
            m = importlib.import_module(mod)
        except ModuleNotFoundError as e:
            if e.name in (mod, mod.rsplit(".", 1)[0]):
                continue
            raise
        m.register(sub)


def main(argv=None) -> int:
    from faultgen.errors import FaultgenError

    parser = build_parser()
    a = parser.parse_args(argv)
    try:
        a.func(a)
    except FaultgenError as e:
        print(f"faultgen {a.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"faultgen {a.command}: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
