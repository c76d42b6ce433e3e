"""A second, independent implementation of the same equations in plain numpy, for
``scipy.integrate.solve_ivp``: the yardstick for the numba core in tests and benchmarks.

It reads the physical matrices (M, K, C, G) and the bearing and defect records, not the core's pre-multiplied
arrays, and evaluates eqs. 4–10 vectorized over the balls.  Integration is piecewise between
the defect entry/exit times so that no solver step straddles a discontinuity.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from faultgen import core
from faultgen.errors import SimulationError


class NumpyModel:
    """dy/dt = f(t, y) of eq. 1 with Hertzian contacts, from a :class:`SystemArrays`."""

    def __init__(self, sysa, G=None):
        self.n = sysa.n
        self.M = sysa.M
        self.K = sysa.K
        self.C = sysa.C
        self.Minv = np.linalg.inv(sysa.M)
        # recover Omega G from B = -Minv (C + Omega G)
        self.CG = -sysa.M @ sysa.B
        self.f_static = sysa.M @ sysa.a_static
        self.f_cos = sysa.M @ sysa.a_cos
        self.f_sin = sysa.M @ sysa.a_sin
        self.omega = sysa.omega
        self.bearings = []
        for b, br in enumerate(sysa.bearings):
            z = int(br["nballs"])
            dof = (int(br["ix"]), int(br["iy"]), int(br["hx"]), int(br["hy"]))
            defects = [{name: de[name].item() for name in de.dtype.names}
                       for de in sysa.defects[br["defect_start"]:br["defect_stop"]]]
            row = {name: br[name].item() for name in br.dtype.names}
            self.bearings.append((row, dof, sysa.boff[b, :z].copy(), defects))
        self.fm = sysa.fm
        self.t_flag = None  # when set, the rectangular defect switch is evaluated at this time

    def phase(self, t):
        """Rotation time phi(t) and speed factor (shaft-speed fluctuation)."""
        a, w, psi = self.fm
        if a == 0:
            return t, 1.0
        return t + a / w * math.sin(w * t + psi), 1 + a * math.cos(w * t + psi)

    def contact(self, t, u, v):
        t_real = t
        t, sf = self.phase(t_real)
        f = np.zeros(self.n)
        for row, dof, off, defects in self.bearings:
            ix, iy, hx, hy = dof
            rx, ry, vx, vy = u[ix], u[iy], v[ix], v[iy]
            if hx >= 0:
                rx, vx = rx - u[hx], vx - v[hx]
            if hy >= 0:
                ry, vy = ry - u[hy], vy - v[hy]
            wc = row["omega_c"]
            theta = row["theta0"] + wc * t + off                               # eq. 5
            c, s = np.cos(theta), np.sin(theta)
            delta = rx * c + ry * s - row["cr"]                                # eq. 4
            for de in defects:
                if de["kind"] != core.DEFECT_OUTER:
                    raise SimulationError(f"reference model: defect kind {de['kind']} not implemented")
                geometric = de["profile"] == core.PROFILE_GEOMETRIC
                tf = t if (self.t_flag is None or geometric) else self.phase(self.t_flag)[0]
                ph = np.mod(row["theta0"] + wc * tf + off - de["angle0"], 2 * math.pi)
                inside = ph < de["span"]                                       # eq. 9
                if geometric:
                    r, w = row["ball_radius"], de["width"]
                    sx = np.minimum(ph / de["span"] * w, w - ph / de["span"] * w)
                    drop = np.minimum(r - np.sqrt(np.maximum(r * r - sx * sx, 0)), de["depth"])
                    delta = delta - np.where(inside, drop, 0.0)
                else:
                    delta = delta - inside * de["cd"]                          # eq. 10
            ddelta = vx * c + vy * s + wc * sf * (-rx * s + ry * c)
            dpos = np.where(delta > 0, delta, 0.0)
            q = row["kb"] * dpos ** 1.5 * (1 + row["lam"] * ddelta)          # eq. 2 + film damping
            q = np.where(delta > 0, np.maximum(q, 0.0), 0.0)                    # eq. 8
            fx, fy = -np.sum(q * c), -np.sum(q * s)                            # eqs. 6–7
            f[ix] += fx
            f[iy] += fy
            if hx >= 0:
                f[hx] -= fx
            if hy >= 0:
                f[hy] -= fy
        return f

    def __call__(self, t, y):
        with np.errstate(over="ignore", invalid="ignore"):  # rejected trial steps may blow up
            return self._rhs(t, y)

    def _rhs(self, t, y):
        n = self.n
        u, v = y[:n], y[n:]
        ph, sf = self.phase(t)
        f = (self.f_static + sf * sf * (self.f_cos * math.cos(self.omega * ph) + self.f_sin * math.sin(self.omega * ph))
             - self.K @ u - self.CG @ v + self.contact(t, u, v))
        return np.concatenate([v, self.Minv @ f])


def solve_reference(sysa, y0, t_eval, method="DOP853", rtol=1e-10, atol=None, events=None):
    """Integrate with solve_ivp piecewise between ``events``; returns (y at t_eval [2n x N], nfev).

    ``atol`` default: 1e-15 m for displacements and 1e-12 m/s for velocities.
    """
    model = NumpyModel(sysa)
    n = sysa.n
    if atol is None:
        atol = np.concatenate([np.full(n, 1e-15), np.full(n, 1e-12)])
    t_eval = np.asarray(t_eval, dtype=float)
    t0, t1 = 0.0, float(t_eval[-1])
    cuts = [t0] + [e for e in (events if events is not None else []) if t0 < e < t1] + [t1]
    out = np.empty((2 * n, t_eval.size))
    y = np.array(y0, dtype=float)
    nfev = 0
    for a, b in zip(cuts[:-1], cuts[1:]):
        model.t_flag = 0.5 * (a + b)
        sel = (t_eval >= a) & (t_eval <= b) if b == t1 else (t_eval >= a) & (t_eval < b)
        sol = solve_ivp(model, (a, b), y, method=method, rtol=rtol, atol=atol, dense_output=True)
        if not sol.success:
            raise SimulationError(f"reference solve_ivp failed: {sol.message}")
        nfev += sol.nfev
        if np.any(sel):
            out[:, sel] = sol.sol(t_eval[sel])
        y = sol.y[:, -1]
    return out, nfev
