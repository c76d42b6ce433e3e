"""A Scenario: every physical and numerical parameter of one recording, as plain SI values.

A recording is a pure function of its Scenario (the seed included).  ``Scenario.to_dict()``
gives the metadata columns of the Parquet row 1:1.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass, fields, replace

from faultgen.physics.bearing import Bearing, get_bearing
from faultgen.errors import ParameterError, check_range

#: Defect centre at the bottom of the outer race (angles from +x, counter-clockwise; y is up):
#: gravity loads the bottom, so this is the load zone ("@6" in CWRU's notation).
LOAD_ZONE_ANGLE = 1.5 * math.pi

#: Localized fault kinds; a scenario's ``fault`` is 'healthy' or a non-empty set of kinds, sorted
#: and joined by '+' (e.g. 'inner+outer'): combined faults in the same (test) bearing.
FAULT_KINDS = ("ball", "cage", "inner", "outer")
FAULTS = ("healthy",) + tuple("+".join(c) for r in range(1, len(FAULT_KINDS) + 1)
                              for c in itertools.combinations(FAULT_KINDS, r))
INTEGRATORS = ("dopri", "rk4")
PROFILES = ("rectangular", "geometric")


@dataclass(frozen=True)
class Scenario:
    """One recording.  Units: SI (m, s, N, rad) unless the name says otherwise (rpm, _db).

    rig / disk_positions / shaft_density: the rotor (see faultgen.physics.rig).
    bearing: catalog name of both bearings; ball_diameter, pitch_diameter, n_balls, clearance
        override the test bearing's catalog values (None = catalog).
    fault: 'healthy' or a '+'-joined sorted set of 'ball', 'inner', 'outer' (e.g. 'inner+outer');
        outer race: defect_width W, defect_depth H [m], defect_angle: centre of the spall [rad,
        3 pi/2 = bottom = load zone]; inner race: inner_defect_width, inner_defect_depth [m],
        inner_defect_angle: centre of the spall at t = 0 [rad] (it turns with the shaft);
        ball: ball_defect_width, ball_defect_depth [m] of a spot on ball number defect_ball
        (0 .. Z-1, ball j sits at cage_angle0 + 2 pi j / Z at t = 0), ball_defect_phase: angle of
        the spot's centre from that ball's outward radial direction at t = 0 [rad];
        defect_profile (all kinds): 'rectangular' (eqs. 9–10) or 'geometric' (over the edges);
        cage: a cage irregularity once per cage revolution, the cage angle running ahead/behind
        by cage_irregularity [rad] (amplitude) with phase cage_irregularity_phase [rad].
    radial_load: extra downward load on the test bearing [N]; disk_eccentricity [m] (imbalance
        of each disk, in phase); damping_ratio: modal damping of the linearized rotor [-];
        contact_damping: Hunt–Crossley lubricant-film factor lambda [s/m]; cage_angle0 [rad].
    duration [s] of the output after settle_time [s]; fs: output sampling rate [Hz].
    integrator 'dopri' (adaptive, rtol) or 'rk4' (fixed step dt).
    snr_db: white measurement noise on the shaft channels, relative to each channel (None = none);
        seed: seed of noise, ball jitter and background.

    Measurement chain (the housing accelerometer ``accel``; off when housing_mass = 0):
    housing_mass [kg] of outer ring + housing on a support spring tuned to housing_frequency [Hz],
    coupled to the shaft through the contact forces; sensor_frequency [Hz] / sensor_damping [-]:
    the structural/mounting resonance between housing and accelerometer (0 = none);
    accel_gain: transmission factor [-]; background_rms [m/s^2]: other rig components (shaft
    harmonics + pink noise); accel_noise_rms [m/s^2]: white sensor noise; adc_bits: quantisation
    (0 = none).  Kinematic irregularity: slip [-] slows the cage by that fraction; ball_jitter [-]
    is the std of each ball's angular position as a fraction of the ball spacing;
    speed_fluctuation [-] / speed_fluctuation_hz: sinusoidal shaft-speed modulation (random phase).
    """

    rpm: float = 1500.0
    fault: str = "healthy"
    rig: str = "paper"
    disk_positions: tuple = (1 / 3, 2 / 3)
    shaft_density: float | None = None
    bearing: str = "paper"
    ball_diameter: float | None = None
    pitch_diameter: float | None = None
    n_balls: int | None = None
    clearance: float | None = None
    defect_width: float = 1.0e-3
    defect_depth: float = 0.2e-3
    defect_angle: float = LOAD_ZONE_ANGLE
    defect_profile: str = "rectangular"
    inner_defect_width: float = 1.0e-3
    inner_defect_depth: float = 0.2e-3
    inner_defect_angle: float = LOAD_ZONE_ANGLE
    ball_defect_width: float = 1.0e-3
    ball_defect_depth: float = 0.2e-3
    defect_ball: int = 0
    ball_defect_phase: float = 0.0
    cage_irregularity: float = 0.02
    cage_irregularity_phase: float = 0.0
    radial_load: float = 0.0
    disk_eccentricity: float = 10e-6
    damping_ratio: float = 0.05
    contact_damping: float = 10.0
    cage_angle0: float = 0.0
    duration: float = 1.0
    settle_time: float = 0.1
    fs: float = 20000.0
    integrator: str = "dopri"
    rtol: float = 1e-6
    dt: float = 1e-6
    snr_db: float | None = None
    seed: int = 0
    housing_mass: float = 0.0
    housing_frequency: float = 1500.0
    sensor_frequency: float = 0.0
    sensor_damping: float = 0.05
    accel_gain: float = 1.0
    background_rms: float = 0.0
    accel_noise_rms: float = 0.0
    adc_bits: int = 0
    slip: float = 0.0
    ball_jitter: float = 0.0
    speed_fluctuation: float = 0.0
    speed_fluctuation_hz: float = 0.5

    def __post_init__(self):
        check_range("rpm", self.rpm, 0.0, 30000.0, lo_open=True)
        if self.fault not in FAULTS:
            raise ParameterError("fault", self.fault, f"must be 'healthy' or a '+'-joined sorted set of {FAULT_KINDS}: "
                                 f"one of {FAULTS}")
        if self.defect_profile not in PROFILES:
            raise ParameterError("defect_profile", self.defect_profile, f"must be one of {PROFILES}")
        if self.integrator not in INTEGRATORS:
            raise ParameterError("integrator", self.integrator, f"must be one of {INTEGRATORS}")
        check_range("radial_load", self.radial_load, 0.0, 1e5)
        check_range("disk_eccentricity", self.disk_eccentricity, 0.0, 1e-3)
        check_range("damping_ratio", self.damping_ratio, 0.0, 1.0, hi_open=True)
        check_range("contact_damping", self.contact_damping, 0.0, 1e4)
        check_range("duration", self.duration, 0.0, 3600.0, lo_open=True)
        check_range("settle_time", self.settle_time, 0.0, 60.0)
        check_range("rtol", self.rtol, 1e-13, 1e-2)
        check_range("dt", self.dt, 1e-9, 1e-3)
        fs_max = 1.0 / self.dt if self.integrator == "rk4" else 1e6
        what = f"1/dt = {fs_max:g} Hz (one RK4 step per sample at most)" if self.integrator == "rk4" else "1 MHz"
        check_range("fs", self.fs, 100.0, fs_max, hi_open=False)
        if self.fs > fs_max:
            raise ParameterError("fs", self.fs, f"must be <= {what}")
        if self.duration * self.fs < 16:
            raise ParameterError("duration", self.duration, f"must hold at least 16 samples at fs = {self.fs:g} Hz")
        if self.snr_db is not None:
            check_range("snr_db", self.snr_db, -40.0, 200.0)
        check_range("housing_mass", self.housing_mass, 0.0, 1000.0)
        check_range("housing_frequency", self.housing_frequency, 10.0, 50000.0)
        check_range("sensor_frequency", self.sensor_frequency, 0.0, 100000.0)
        check_range("sensor_damping", self.sensor_damping, 0.001, 1.0)
        check_range("accel_gain", self.accel_gain, 0.0, 1e6)
        check_range("background_rms", self.background_rms, 0.0, 1e6)
        check_range("accel_noise_rms", self.accel_noise_rms, 0.0, 1e6)
        check_range("slip", self.slip, 0.0, 0.1)
        check_range("ball_jitter", self.ball_jitter, 0.0, 0.2)
        check_range("speed_fluctuation", self.speed_fluctuation, 0.0, 0.2)
        check_range("speed_fluctuation_hz", self.speed_fluctuation_hz, 0.01, 1000.0)
        if not isinstance(self.adc_bits, int) or not 0 <= self.adc_bits <= 32:
            raise ParameterError("adc_bits", self.adc_bits, "must be an integer 0 (off) .. 32")
        if self.sensor_frequency > 0 and self.housing_mass == 0:
            raise ParameterError("sensor_frequency", self.sensor_frequency,
                                 "needs a housing (housing_mass > 0): the sensor sits on the housing")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError("seed", self.seed, "must be a non-negative integer")
        b = self.test_bearing()  # validates geometry overrides
        kinds = self.fault_kinds
        if "outer" in kinds:
            check_range("defect_width", self.defect_width, 0.0, 0.05, lo_open=True)
            check_range("defect_depth", self.defect_depth, 0.0, 0.05, lo_open=True)
            spacing = b.ball_spacing_angle * b.outer_race_diameter / 2
            if self.defect_width >= spacing:
                raise ParameterError(
                    "defect_width", self.defect_width,
                    f"must be smaller than the ball spacing on the outer race, {spacing * 1e3:.3f} mm "
                    f"(one ball at a time in the spall)")
        if "inner" in kinds:
            spacing = b.ball_spacing_angle * b.inner_race_diameter / 2
            w_max = min(spacing, b.ball_diameter)
            check_range("inner_defect_width", self.inner_defect_width, 0.0, w_max, lo_open=True, hi_open=True)
            check_range("inner_defect_depth", self.inner_defect_depth, 0.0, 0.05, lo_open=True)
            check_range("inner_defect_angle", self.inner_defect_angle, 0.0, 2 * math.pi)
        if "ball" in kinds:
            r = b.ball_diameter / 2
            # spot narrower than the ball radius: it never faces both races (span W / r < pi)
            check_range("ball_defect_width", self.ball_defect_width, 0.0, r, lo_open=True)
            check_range("ball_defect_depth", self.ball_defect_depth, 0.0, r, lo_open=True, hi_open=True)
            check_range("ball_defect_phase", self.ball_defect_phase, 0.0, 2 * math.pi)
            if (not isinstance(self.defect_ball, int) or isinstance(self.defect_ball, bool)
                    or not 0 <= self.defect_ball < b.n_balls):
                raise ParameterError("defect_ball", self.defect_ball,
                                     f"must be an integer ball index 0 .. {b.n_balls - 1}")
        if "cage" in kinds:
            check_range("cage_irregularity", self.cage_irregularity, 0.0, 0.2, lo_open=True)
            check_range("cage_irregularity_phase", self.cage_irregularity_phase, 0.0, 2 * math.pi)

    @property
    def fault_kinds(self) -> tuple:
        """The fault kinds of ``fault`` (empty for 'healthy')."""
        return () if self.fault == "healthy" else tuple(self.fault.split("+"))

    def test_bearing(self) -> Bearing:
        base = get_bearing(self.bearing)
        over = {k: getattr(self, k) for k in ("ball_diameter", "pitch_diameter", "n_balls", "clearance")
                if getattr(self, k) is not None}
        return base.with_(name=base.name if not over else "custom", **over) if over else base

    @property
    def label(self) -> int:
        return 0 if self.fault == "healthy" else 1

    def replace(self, **kw) -> "Scenario":
        return replace(self, **kw)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["disk_positions"] = ",".join(f"{p:.6g}" for p in self.disk_positions)
        return d

    @classmethod
    def field_names(cls):
        return [f.name for f in fields(cls)]
