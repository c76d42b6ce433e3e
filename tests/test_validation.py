"""Bad input -> a clear error naming the field and the allowed range."""
import pytest

from faultgen.errors import ParameterError
from faultgen.physics.scenario import Scenario


@pytest.mark.parametrize("kw, field", [
    (dict(rpm=0.0), "rpm"),
    (dict(rpm=-100.0), "rpm"),
    (dict(clearance=-1e-6), "clearance"),
    (dict(n_balls=0), "n_balls"),
    (dict(ball_diameter=0.05), "ball_diameter"),
    (dict(fault="outer", defect_width=6e-3), "defect_width"),   # wider than the 13.5 mm? no: 6 mm < spacing
    (dict(fault="outer", defect_width=20e-3), "defect_width"),
    (dict(fault="outer", defect_depth=0.0), "defect_depth"),
    (dict(fault="rotor"), "fault"),
    (dict(fault="cage", cage_irregularity=0.5), "cage_irregularity"),
    (dict(fault="outer+inner"), "fault"),  # kinds must be sorted: 'inner+outer'
    (dict(fault="inner", inner_defect_width=8e-3), "inner_defect_width"),  # wider than the ball
    (dict(fault="inner", inner_defect_depth=0.0), "inner_defect_depth"),
    (dict(fault="ball", ball_defect_width=5e-3), "ball_defect_width"),  # wider than the ball radius
    (dict(fault="ball", defect_ball=9), "defect_ball"),  # the paper bearing has balls 0..8
    (dict(fault="ball+inner", defect_ball=1.5), "defect_ball"),
    (dict(integrator="rk4", dt=1e-5, fs=200000.0), "fs"),
    (dict(fs=5e6), "fs"),
    (dict(duration=0.0), "duration"),
    (dict(damping_ratio=-0.1), "damping_ratio"),
    (dict(snr_db=1000.0), "snr_db"),
    (dict(bearing="nope"), "bearing"),
])
def test_bad_scenario(kw, field):
    if field == "defect_width" and kw["defect_width"] == 6e-3:
        Scenario(**kw)  # 6 mm fits between balls spaced 13.5 mm apart: accepted
        return
    with pytest.raises(ParameterError, match=field) as e:
        Scenario(**kw)
    assert "must" in str(e.value)


def test_defect_wider_than_ball_spacing_message_gives_limit():
    with pytest.raises(ParameterError, match=r"ball spacing on the outer race, 1[0-9]\.\d+ mm"):
        Scenario(fault="outer", defect_width=0.02)
