"""Ball-bearing geometry, kinematic frequencies and Hertzian load–deflection constant (eqs. 2–3).

All lengths in metres, angles in radians. A :class:`Bearing` is validated on construction.

Conventions
-----------
* ``clearance`` is the *radial* clearance ``C_r`` of eq. 4: the gap between a ball and the races,
  per side, with the inner ring centred.  The groove-bottom (raceway) diameters follow from
  pitch diameter, ball diameter and clearance:
  ``d_i = D_p - D - C_r`` and ``d_o = D_p + D + C_r`` so that ``(d_o - d_i)/2 - D = C_r``.
* Groove curvature factors ``f = r_groove / D`` (the paper is silent; 0.52 is the usual
  deep-groove value, see README "Assumptions").
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

from faultgen.errors import ParameterError, check_range


def _table(name: str, value, field: str | None = None):
    """``value`` [SI] checked against the parameter table's range of ``name`` (one rule per fact)."""
    from faultgen.parameters import PARAMETERS, check

    return check(PARAMETERS[name], value, field)

IN = 0.0254  # one inch in metres

#: Assumed material when a catalog entry gives none: AISI 52100 bearing steel.
STEEL_E = 208e9  # Pa
STEEL_NU = 0.3
STEEL_RHO = 7810.0  # kg/m^3
#: Assumed groove curvature factor r/D for both races (paper silent).
DEFAULT_GROOVE_CURVATURE = 0.52


@dataclass(frozen=True)
class Bearing:
    """A deep-groove ball bearing, outer race stationary.

    Parameters (SI)
    ---------------
    name: catalog name or 'custom'.
    pitch_diameter: D_p [m]; ball_diameter: D [m]; n_balls: Z [-];
    contact_angle: alpha [rad], 0 <= alpha < pi/2; clearance: C_r [m] (radial, per side, >= 0);
    inner_groove_curvature, outer_groove_curvature: f_i, f_o = r/D, in (0.5, 0.6];
    youngs_modulus [Pa], poisson_ratio [-] of balls and races (same material).
    """

    name: str
    pitch_diameter: float
    ball_diameter: float
    n_balls: int
    contact_angle: float = 0.0
    clearance: float = 10e-6
    inner_groove_curvature: float = DEFAULT_GROOVE_CURVATURE
    outer_groove_curvature: float = DEFAULT_GROOVE_CURVATURE
    youngs_modulus: float = STEEL_E
    poisson_ratio: float = STEEL_NU
    note: str = field(default="", compare=False)

    def __post_init__(self):
        _table("pitch_diameter", self.pitch_diameter, "bearing.pitch_diameter")
        _table("ball_diameter", self.ball_diameter, "bearing.ball_diameter")
        if not isinstance(self.n_balls, int) or isinstance(self.n_balls, bool):
            raise ParameterError("bearing.n_balls", self.n_balls, "must be an integer")
        _table("n_balls", self.n_balls, "bearing.n_balls")
        check_range("bearing.contact_angle", self.contact_angle, 0.0, math.pi / 2, hi_open=True)
        _table("clearance", self.clearance, "bearing.clearance")
        for f in ("inner_groove_curvature", "outer_groove_curvature"):
            check_range(f"bearing.{f}", getattr(self, f), 0.5, 0.6, lo_open=True)
        check_range("bearing.youngs_modulus", self.youngs_modulus, 1e9, 1e13)
        check_range("bearing.poisson_ratio", self.poisson_ratio, 0.0, 0.5, hi_open=True)
        D, Dp, Z = self.ball_diameter, self.pitch_diameter, self.n_balls
        if self.inner_race_diameter <= 0:
            raise ParameterError(
                "bearing.ball_diameter", D,
                f"must be < pitch_diameter - clearance = {Dp - self.clearance:.6g} m (inner raceway would vanish)")
        # balls must fit around the pitch circle: chord between neighbours > D
        chord = Dp * math.sin(math.pi / Z)
        if D >= chord:
            raise ParameterError(
                "bearing.n_balls", Z,
                f"{Z} balls of {D * 1e3:.3f} mm do not fit on a {Dp * 1e3:.3f} mm pitch circle "
                f"(need D < D_p sin(pi/Z) = {chord * 1e3:.3f} mm)")

    # -- construction from race diameters -------------------------------------------------
    @classmethod
    def from_races(cls, name, inner_race_diameter, outer_race_diameter, ball_diameter, n_balls, **kw):
        """Build from groove-bottom raceway diameters d_i, d_o [m]; the clearance follows.

        Raises ParameterError when the ball does not fit in the gap between the races.
        """
        di = check_range("bearing.inner_race_diameter", inner_race_diameter, 0.0, None, lo_open=True)
        do = check_range("bearing.outer_race_diameter", outer_race_diameter, 0.0, None, lo_open=True)
        if do <= di:
            raise ParameterError("bearing.outer_race_diameter", do, f"must exceed inner_race_diameter = {di}")
        gap = (do - di) / 2
        if ball_diameter > gap:
            raise ParameterError(
                "bearing.ball_diameter", ball_diameter,
                f"must not exceed the radial gap between the races (d_o - d_i)/2 = {gap * 1e3:.4g} mm")
        return cls(name=name, pitch_diameter=(di + do) / 2, ball_diameter=ball_diameter,
                   n_balls=n_balls, clearance=gap - ball_diameter, **kw)

    # -- derived geometry ------------------------------------------------------------------
    @property
    def inner_race_diameter(self) -> float:
        """Groove-bottom diameter of the inner raceway d_i [m]."""
        return self.pitch_diameter - self.ball_diameter - self.clearance

    @property
    def outer_race_diameter(self) -> float:
        """Groove-bottom diameter of the outer raceway d_o [m]."""
        return self.pitch_diameter + self.ball_diameter + self.clearance

    def inner_ring_mass(self, bore: float, width: float, density: float = STEEL_RHO) -> float:
        """Mass [kg] of the inner ring as a steel annulus from the bore d [m] to the groove-bottom
        diameter d_i, of width B [m]: rho pi (d_i^2 - d^2) B / 4 (the shoulders above the groove
        bottom left out: a lower bound). SKF catalogue: 6205 d = 25 mm, B = 15 mm (0.031 kg);
        6203 d = 17 mm, B = 12 mm."""
        d_i = self.inner_race_diameter
        if not 0.0 < bore < d_i:
            raise ParameterError("bore", bore, f"must lie in (0, d_i = {d_i * 1e3:.4g} mm)")
        if width <= 0.0:
            raise ParameterError("width", width, "must be > 0")
        return density * math.pi * (d_i ** 2 - bore ** 2) * width / 4

    @property
    def ball_spacing_angle(self) -> float:
        """Angle between neighbouring balls 2*pi/Z [rad]."""
        return 2 * math.pi / self.n_balls

    # -- kinematics ------------------------------------------------------------------------
    def frequency_factors(self) -> dict:
        """Defect frequencies as multiples of the shaft frequency (outer race fixed, no slip)."""
        g = self.ball_diameter / self.pitch_diameter * math.cos(self.contact_angle)
        Z = self.n_balls
        return {
            "ftf": 0.5 * (1 - g),
            "bpfo": 0.5 * Z * (1 - g),
            "bpfi": 0.5 * Z * (1 + g),
            "bsf": 0.5 * self.pitch_diameter / self.ball_diameter * (1 - g * g),
        }

    def frequencies(self, rpm: float) -> dict:
        """FTF, BPFO, BPFI, BSF [Hz] for shaft speed ``rpm`` [rev/min]."""
        rpm = _table("rpm", rpm)
        fr = rpm / 60.0
        return {k: v * fr for k, v in self.frequency_factors().items()}

    def cage_speed(self, shaft_speed: float) -> float:
        """Cage angular speed omega_c [rad/s] for shaft angular speed [rad/s] (eq. 5)."""
        return shaft_speed * self.frequency_factors()["ftf"]

    # -- Hertz contact (eqs. 2–3) ------------------------------------------------------------
    def contact_curvatures(self, race: str):
        """Effective radii (R_x rolling direction, R_y transverse) [m] of the ball–race contact."""
        D, Dp, a = self.ball_diameter, self.pitch_diameter, self.contact_angle
        gamma = D * math.cos(a) / Dp
        if race == "inner":
            rx = D / 2 * (1 - gamma)
            f = self.inner_groove_curvature
        elif race == "outer":
            rx = D / 2 * (1 + gamma)
            f = self.outer_groove_curvature
        else:
            raise ValueError("race must be 'inner' or 'outer'")
        ry = f * D / (2 * f - 1)
        return rx, ry

    @property
    def effective_modulus(self) -> float:
        """E' = E / (1 - nu^2) for two bodies of the same material [Pa] (Hamrock's E' = 2/(...))."""
        return self.youngs_modulus / (1 - self.poisson_ratio ** 2)

    def race_stiffness(self, race: str) -> float:
        """Hertz constant K of one ball–race contact, Q = K delta^1.5 [N/m^1.5].

        Hamrock–Brewe (1983) approximations of the elliptic integrals:
        k = 1.0339 (R_y/R_x)^0.636, E = 1.0003 + 0.5968 R_x/R_y, F = 1.5277 + 0.6023 ln(R_y/R_x),
        delta = F [ 9/(2 E R) (Q/(pi k E'))^2 ]^(1/3)  =>  K = pi k E' sqrt(2 E R / 9) / F^1.5.
        """
        rx, ry = self.contact_curvatures(race)
        k, e_int, f_int = hamrock_brewe(rx, ry)
        r = 1.0 / (1.0 / rx + 1.0 / ry)
        return math.pi * k * self.effective_modulus * math.sqrt(2 * e_int * r / 9) / f_int ** 1.5

    def contact_ellipse(self, race: str, load: float):
        """Semi-axes (a transverse to the rolling direction, b along it) [m] of the Hertz contact
        ellipse of one ball on ``race`` under ``load`` Q [N], Hamrock–Brewe (1983):
        a = (6 k^2 E R Q / (pi E'))^(1/3), b = (6 E R Q / (pi k E'))^(1/3), so a, b ~ Q^(1/3)."""
        rx, ry = self.contact_curvatures(race)
        k, e_int, _ = hamrock_brewe(rx, ry)
        r = 1.0 / (1.0 / rx + 1.0 / ry)
        c = 6.0 * e_int * r * load / (math.pi * self.effective_modulus)
        return (c * k * k) ** (1.0 / 3.0), (c / k) ** (1.0 / 3.0)

    @property
    def k_inner(self) -> float:
        return self.race_stiffness("inner")

    @property
    def k_outer(self) -> float:
        return self.race_stiffness("outer")

    @property
    def load_deflection_constant(self) -> float:
        """k_b of eq. 3: inner and outer contacts in series, n = 3/2 [N/m^1.5]."""
        n = 1.5
        return (1.0 / ((1 / self.k_inner) ** (1 / n) + (1 / self.k_outer) ** (1 / n))) ** n

    # -- axial preload ------------------------------------------------------------------------------
    def axial_preload(self, axial_load: float) -> dict:
        """Ball loads of a pure axial load ``axial_load`` F_a [N] (a wave spring's preload; Harris &
        Kotzalas, *Rolling Bearing Analysis*, ch. 7): the rings shift axially until every ball
        carries Q = F_a / (Z sin alpha) along a contact line at the loaded contact angle alpha, the
        root of F_a = Z K (A (cos alpha_0 / cos alpha - 1))^1.5 sin alpha, with A = (f_i + f_o - 1) D
        the distance between the groove curvature centres, cos alpha_0 = 1 - C_r / A (the contact
        angle at which the radial clearance C_r is taken up) and K = :attr:`load_deflection_constant`.

        Returns ``{"contact_angle": alpha [rad], "ball_load": Q [N], "approach": A (cos alpha_0 /
        cos alpha - 1) [m] (normal approach of each ball), "radial_interference": delta_0 [m]}``:
        delta_0 = (Q cos alpha / K)^(2/3) is the radial interference at which the radial-plane
        contact law of eq. 4 gives every ball the radial part Q cos alpha of its preload (the
        clearance C_r is then -delta_0: :func:`faultgen.physics.simulate.bearing_record`).
        """
        from scipy.optimize import brentq

        _table("axial_preload", axial_load)
        check_range("axial_preload", axial_load, 0.0, None, lo_open=True)
        A = (self.inner_groove_curvature + self.outer_groove_curvature - 1.0) * self.ball_diameter
        cos0 = 1.0 - self.clearance / A
        if not cos0 > 0:
            raise ParameterError("bearing.clearance", self.clearance,
                                 f"must be < the groove-centre distance (f_i + f_o - 1) D = {A:.3g} m")
        a0 = math.acos(min(cos0, 1.0))
        K, Z = self.load_deflection_constant, self.n_balls

        def excess(alpha):
            return Z * K * max(A * (cos0 / math.cos(alpha) - 1.0), 0.0) ** 1.5 * math.sin(alpha) - axial_load

        hi = math.radians(80.0)
        if excess(hi) < 0:
            raise ParameterError("axial_preload", axial_load, "exceeds what the bearing carries below an 80 deg contact angle")
        alpha = brentq(excess, a0, hi, xtol=1e-15, rtol=1e-13, maxiter=200)
        q = axial_load / (Z * math.sin(alpha))
        return {"contact_angle": alpha, "ball_load": q, "approach": A * (cos0 / math.cos(alpha) - 1.0),
                "radial_interference": (q * math.cos(alpha) / K) ** (2.0 / 3.0)}

    def raceway_control(self, axial_load: float) -> dict:
        """The ball's rotation axis under a pure axial load F_a [N] by raceway control (Jones 1960;
        Harris & Kotzalas 2007, *Advanced Concepts of Bearing Technology*, ch. 2): the ball rolls
        without pivoting on the controlling race, its axis (relative to the cage) at beta from the
        bearing axis, tan beta = sin alpha / (cos alpha + D / d_m) (outer control) or
        sin alpha / (cos alpha - D / d_m) (inner control), alpha the loaded contact angle of
        :meth:`axial_preload`.  Jones' criterion: outer control iff Q_o a_o E_o cos(alpha_o - alpha_i)
        > Q_i a_i E_i, which with alpha_o = alpha_i and Q_o = Q_i (no centrifugal load in this model)
        is a_o E_o > a_i E_i (a the transverse semi-axis, E the Hamrock–Brewe elliptic integral of
        the contact; the ratio does not depend on Q).  The contact points then lie at heights
        +-s along the ball's axis, s = r sin(alpha - beta) (the outer contact at +s).

        Returns ``{"contact_angle": alpha [rad], "control": "outer" | "inner", "beta": beta [rad],
        "tilt": s [m]}``."""
        pre = self.axial_preload(axial_load)
        alpha, q = pre["contact_angle"], pre["ball_load"]
        ae = {race: self.contact_ellipse(race, q)[0] * hamrock_brewe(*self.contact_curvatures(race))[1]
              for race in ("outer", "inner")}
        control = "outer" if ae["outer"] > ae["inner"] else "inner"
        g = self.ball_diameter / self.pitch_diameter
        beta = math.atan(math.sin(alpha) / (math.cos(alpha) + (g if control == "outer" else -g)))
        return {"contact_angle": alpha, "control": control, "beta": beta,
                "tilt": self.ball_diameter / 2 * math.sin(alpha - beta)}

    # -- lubrication (EHL) ------------------------------------------------------------------------
    def film_thickness(self, rpm: float, ball_load: float, race: str = "inner",
                       viscosity: float = 0.05, pressure_viscosity: float = 2.0e-8) -> float:
        """Minimum elastohydrodynamic film thickness h_min [m] of one ball–race contact
        (Hamrock–Dowson 1977): h_min = 3.63 R_x U^0.68 G^0.49 W^-0.073 (1 - exp(-0.68 k)).

        rpm: shaft speed (outer race fixed); ball_load: Q [N]; viscosity: eta_0 [Pa s] (0.05 ~ ISO VG
        68 at 40 C); pressure_viscosity: alpha [1/Pa].  U = eta_0 u / (E' R_x), G = alpha E',
        W = Q / (E' R_x^2) with u the mean entrainment speed of the balls.
        """
        rpm = _table("rpm", rpm)
        check_range("ball_load", ball_load, 0.0, 1e7, lo_open=True)
        check_range("viscosity", viscosity, 0.0, 10.0, lo_open=True)
        check_range("pressure_viscosity", pressure_viscosity, 0.0, 1e-6)
        rx, ry = self.contact_curvatures(race)
        e_p = self.effective_modulus
        w_shaft = rpm * 2 * math.pi / 60
        g = self.ball_diameter * math.cos(self.contact_angle) / self.pitch_diameter
        u = self.pitch_diameter * w_shaft / 4 * (1 - g * g)  # mean rolling speed, outer race fixed
        k = hamrock_brewe(rx, ry)[0]
        U = viscosity * u / (e_p * rx)
        G = pressure_viscosity * e_p
        W = ball_load / (e_p * rx * rx)
        return 3.63 * rx * U ** 0.68 * G ** 0.49 * W ** -0.073 * (1 - math.exp(-0.68 * k))

    # -- misc --------------------------------------------------------------------------------
    def with_(self, **changes) -> "Bearing":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def to_dict(self) -> dict:
        d = asdict(self)
        d.pop("note")
        return d


def hamrock_brewe(rx: float, ry: float):
    """(ellipticity k, second-kind integral E, first-kind integral F) for R_y/R_x >= 1."""
    ratio = ry / rx
    k = 1.0339 * ratio ** 0.636
    e_int = 1.0003 + 0.5968 / ratio
    f_int = 1.5277 + 0.6023 * math.log(ratio)
    return k, e_int, f_int


def _catalog() -> dict:
    paper_di, paper_do = 31e-3, 46.35e-3
    return {
        # Table 1 of the paper. Its d_i = 31 mm and d_o = 46.35 mm leave a radial gap of 7.675 mm,
        # less than the 7.9 mm ball, so they cannot be groove-bottom diameters (they are most
        # likely the land/shoulder diameters).  Their mean is taken as the pitch diameter
        # (38.675 mm), which reproduces the paper's BPFO of 89.53 Hz at 24.91 Hz shaft speed.
        "paper": Bearing("paper", pitch_diameter=(paper_di + paper_do) / 2, ball_diameter=7.9e-3,
                         n_balls=9, contact_angle=0.0, clearance=10e-6,
                         note="Table 1; d_i, d_o read as land diameters, D_p = their mean"),
        # SKF 6205-2RS JEM, CWRU drive end (CWRU bearing page): D = 0.3126 in, D_p = 1.537 in.
        # Radial clearance: ISO normal group 5–20 um total play -> 6 um per side (assumed).
        "6205-2RS": Bearing("6205-2RS", pitch_diameter=1.537 * IN, ball_diameter=0.3126 * IN,
                            n_balls=9, clearance=6e-6, note="CWRU drive end"),
        # SKF 6203-2RS JEM, CWRU fan end: D = 0.2656 in, D_p = 1.122 in, 8 balls (CWRU's
        # documented multiples BPFO 3.0530 / BPFI 4.9469 correspond to 8 balls).
        "6203-2RS": Bearing("6203-2RS", pitch_diameter=1.122 * IN, ball_diameter=0.2656 * IN,
                            n_balls=8, clearance=5e-6, note="CWRU fan end"),
        # MFPT Society test bearing: 8 elements, D = 0.235 in, D_p = 1.245 in, alpha = 0.
        "mfpt": Bearing("mfpt", pitch_diameter=1.245 * IN, ball_diameter=0.235 * IN,
                        n_balls=8, clearance=6e-6, note="MFPT challenge data"),
    }


#: The bearing catalog data file: designation, n_balls, ball_mm, pitch_mm, contact_deg, source (one
#: published source per row; lines starting with '#' are comments).  Packaged with faultgen.
CATALOG_FILE = __import__("pathlib").Path(__file__).with_name("bearings.csv")


def load_catalog_file(path=CATALOG_FILE) -> dict:
    """Designation -> :class:`Bearing` of a catalog CSV (see :data:`CATALOG_FILE`); a row that is
    not a possible bearing is a ParameterError naming the file, the row and the field."""
    import csv

    out = {}
    with open(path, newline="", encoding="utf-8") as f:
        lines = [ln for ln in f if ln.strip() and not ln.lstrip().startswith("#")]
    for i, r in enumerate(csv.DictReader(lines), start=1):
        name = (r.get("designation") or "").strip()
        where = f"{path}: row {i} ({name or 'no designation'})"
        try:
            n, d, p, a = int(r["n_balls"]), float(r["ball_mm"]), float(r["pitch_mm"]), float(r["contact_deg"])
        except (KeyError, TypeError, ValueError):
            raise ParameterError(where, r, "needs integer n_balls and numbers ball_mm, pitch_mm, contact_deg") from None
        if not name or name in out or not (r.get("source") or "").strip():
            raise ParameterError(where, name, "needs a unique designation and a source")
        try:
            out[name] = Bearing(name, pitch_diameter=p * 1e-3, ball_diameter=d * 1e-3, n_balls=n,
                                contact_angle=math.radians(a), note=r["source"].strip())
        except ParameterError as e:
            raise ParameterError(f"{where} {e.field}", e.value, e.allowed) from None
    return out


CATALOG = _catalog()
#: The data file's rows after the built-in ones (which keep their exact values: datasets carry them).
CATALOG.update({k: v for k, v in load_catalog_file().items() if k not in CATALOG})


def bearing_from_geometry(text, name: str = "custom") -> Bearing:
    """A bearing from ``'n_balls,ball_mm,pitch_mm,contact_deg'`` (``--geometry``), e.g.
    ``'9,7.94,39.04,0'``; the contact angle may be left out (0).  ParameterError naming
    ``--geometry`` otherwise."""
    allowed = "must be n_balls,ball_mm,pitch_mm[,contact_deg], e.g. 9,7.94,39.04,0"
    parts = [s.strip() for s in str(text).split(",")]
    if len(parts) not in (3, 4):
        raise ParameterError("--geometry", text, allowed)
    try:
        n = int(parts[0])
        d, p, a = (float(s) for s in (*parts[1:3], parts[3] if len(parts) == 4 else "0"))
    except ValueError:
        raise ParameterError("--geometry", text, allowed) from None
    if not all(math.isfinite(v) for v in (d, p, a)):
        raise ParameterError("--geometry", text, allowed)
    try:
        return Bearing(name, pitch_diameter=p * 1e-3, ball_diameter=d * 1e-3, n_balls=n,
                       contact_angle=math.radians(a), note="--geometry")
    except ParameterError as e:
        raise ParameterError(f"--geometry ({e.field})", e.value, e.allowed) from None


def get_bearing(name: str) -> Bearing:
    """Catalog lookup; unknown names give an error listing the known ones."""
    try:
        return CATALOG[name]
    except KeyError:
        raise ParameterError("bearing", name, f"must be one of {sorted(CATALOG)}") from None
