"""Cost of the circular-pit contact (``defect_shape``): CPU seconds per simulated second of
``integrate`` for CWRU-like 6205 counterparts (0.021 in notches of each kind, 1797 rpm, housing,
fs_int 24 kHz), best of 3, on the tree first on PYTHONPATH; prints one JSON line.

    PYTHONPATH=TREE .venv/bin/python benchmarks/pit_timing.py SIM_SECONDS groove,pit
    (``old``: a tree without the parameter, the same cases without setting it)
"""
import json, sys
from _option_timing import cost
T = float(sys.argv[1]); shapes = sys.argv[2].split(",")
W, H = 0.533e-3, 0.28e-3
base = dict(bearing="6205-2RS", rpm=1797.0, housing_mass=2.0, housing_frequency=1500.0, radial_load=200.0,
            settle_time=0.0, duration=T)
kinds = {"outer": dict(fault="outer", defect_width=W, defect_depth=H),
         "inner": dict(fault="inner", inner_defect_width=W, inner_defect_depth=H),
         "ball": dict(fault="ball", ball_defect_width=W, ball_defect_depth=H)}
print(json.dumps(cost(base, kinds, {s: ({} if s == "old" else {"defect_shape": s}) for s in shapes}, T)))
