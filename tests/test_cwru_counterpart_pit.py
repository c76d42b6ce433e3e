"""The report's configuration (benchmarks/cwru_counterpart.py PHYSICS, decision 0296) simulates CWRU's
EDM faults as circular pits: every defect row of a report scenario carries the contact-ellipse constant
of the race it meets, and at the preload's ball load the pit takes the share of the load 0296 states; a
ball spot's pit wanders across the track (0303: spot_wander = the ball radius, no 0/1 gate)."""
import math
import sys
from pathlib import Path

import pytest

from faultgen.core.dynamics import _drop_pit
from faultgen.physics.simulate import scenario_defects

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import cwru_counterpart as cc  # noqa: E402


def _rows(fault, size_in, overrides):
    case = {"bearing": "6205-2RS", "rpm": 1796.0, "fault": fault, "fs": 12000.0, "seed": 3,
            "size_m": size_in * cc.IN, "clock": "6:00"}
    sc = cc._scenario(case, cc.CHAIN, overrides)
    return sc, scenario_defects(sc, sc.test_bearing(), sc.rpm * 2 * math.pi / 60)


@pytest.mark.parametrize("fault", ["outer", "inner", "ball"])
def test_report_faults_are_pits_and_baseline_grooves(fault):
    _, rows = _rows(fault, 0.021, cc.PHYSICS)
    assert rows and all(r["pit_a1"] > 0 for r in rows)
    r_ball = cc._scenario({"bearing": "6205-2RS", "rpm": 1796.0, "fault": "healthy", "fs": 12000.0, "seed": 3},
                          cc.CHAIN, {}).test_bearing().ball_diameter / 2
    if fault == "ball":  # a ball spot meets both races: the inner race's ellipse too; it wanders (0303)
        assert all(r["pit_a1_inner"] > 0 for r in rows)
        assert all(r["spot_wander"] == r_ball and r["off_track"] == 0 for r in rows)
    else:
        assert all(r["spot_wander"] == 0 for r in rows)
    _, grooves = _rows(fault, 0.021, {})  # --baseline: the groove across the track
    assert grooves and all(r["pit_a1"] == 0 and r["pit_a1_inner"] == 0 and r["spot_wander"] == 0 for r in grooves)


@pytest.mark.parametrize("size_in, share", [(0.007, 0.27), (0.014, 0.52), (0.021, 0.74), (0.028, 0.90)])
def test_pit_share_at_the_preload_ball_load(size_in, share):
    """0296's shares f = (3u - u^3) / 2, u = (W / 2) / a, of a 6205 ball's load on the outer race at
    delta = 3.3 um (Q ~ 56 N, the preload's): the core's equivalent drop d (1 - (1 - f)^(2/3))."""
    sc, rows = _rows("outer", size_in, cc.PHYSICS)
    kb = sc.test_bearing().load_deflection_constant
    d = 3.3e-6
    drop = _drop_pit(d, kb, float(rows[0]["pit_a1"]), 0.5 * size_in * cc.IN, 0.0)
    f = 1.0 - (1.0 - drop / d) ** 1.5
    assert f == pytest.approx(share, abs=0.01)
