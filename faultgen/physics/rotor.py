"""Flexible shaft as Euler–Bernoulli beam finite elements, disks as lumped masses, condensed
(Guyan) onto mass stations: the "multimass rotor" of eq. 1, in the x–z and y–z planes.

Per plane each FE node carries (w, beta) = (lateral displacement [m], slope dw/dz [rad]).
The reduced model keeps, per plane, the translations of every *station* (the two bearings and
the disks) and the slopes at the disks (so disk rotary inertia and gyroscopic coupling are
kept); all other DOFs are condensed statically.  Reduced DOF order (n = 2 (S + D)):

    [x_station_0..x_station_{S-1}, bx_disk_0..,  y_station_0..y_station_{S-1}, by_disk_0..]

The shaft's own rotary inertia and gyroscopics are neglected (slender shaft, L/d = 17.5).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from faultgen.errors import ParameterError, check_range


def beam_element(E, I, rho, A, le):
    """Euler–Bernoulli element matrices (K, M) [4x4] for DOFs (w1, b1, w2, b2), consistent mass."""
    k = E * I / le ** 3 * np.array([
        [12, 6 * le, -12, 6 * le],
        [6 * le, 4 * le ** 2, -6 * le, 2 * le ** 2],
        [-12, -6 * le, 12, -6 * le],
        [6 * le, 2 * le ** 2, -6 * le, 4 * le ** 2]])
    m = rho * A * le / 420 * np.array([
        [156, 22 * le, 54, -13 * le],
        [22 * le, 4 * le ** 2, 13 * le, -3 * le ** 2],
        [54, 13 * le, 156, -22 * le],
        [-13 * le, -3 * le ** 2, -22 * le, 4 * le ** 2]])
    return k, m


@dataclass(frozen=True)
class Shaft:
    """Uniform solid shaft: length [m], diameter [m], Young's modulus [Pa], density [kg/m^3]."""

    length: float
    diameter: float
    youngs_modulus: float = 210e9
    density: float = 7850.0

    def __post_init__(self):
        check_range("shaft.length", self.length, 0.0, 20.0, lo_open=True)
        check_range("shaft.diameter", self.diameter, 0.0, 2.0, lo_open=True)
        check_range("shaft.youngs_modulus", self.youngs_modulus, 1e8, 1e13)
        from faultgen.parameters import PARAMETERS, check

        check(PARAMETERS["shaft_density"], self.density, "shaft.density")  # the table's range

    @property
    def area(self):
        return math.pi * self.diameter ** 2 / 4

    @property
    def second_moment(self):
        return math.pi * self.diameter ** 4 / 64

    @property
    def mass(self):
        return self.density * self.area * self.length


@dataclass(frozen=True)
class Disk:
    """Rigid disk: position as a fraction of the bearing span, mass [kg], diameter, thickness [m]."""

    position: float
    mass: float
    diameter: float
    thickness: float

    def __post_init__(self):
        check_range("disk.position", self.position, 0.0, 1.0, lo_open=True, hi_open=True)
        check_range("disk.mass", self.mass, 0.0, None)
        check_range("disk.diameter", self.diameter, 0.0, None)
        check_range("disk.thickness", self.thickness, 0.0, None)

    @property
    def polar_inertia(self):
        """I_p = m r^2 / 2 [kg m^2]."""
        return self.mass * self.diameter ** 2 / 8

    @property
    def diametral_inertia(self):
        """I_d = m (3 r^2 + t^2) / 12 [kg m^2]."""
        return self.mass * (3 * (self.diameter / 2) ** 2 + self.thickness ** 2) / 12


def fe_model(shaft: Shaft, disks, elements: int = 24):
    """Full per-plane FE model of shaft + disks with bearings at z=0 and z=L.

    Returns (K, M, Gd, z_nodes, station_nodes) with 2 DOFs (w, beta) per node; ``Gd`` maps the disk
    polar inertias onto the slope DOFs (for the gyroscopic matrix); ``station_nodes`` lists node
    indices of [bearing_left, disk_0.., bearing_right] in axial order of the disks given.
    """
    if not isinstance(elements, int) or elements < 2:
        raise ParameterError("elements", elements, "must be an integer >= 2")
    L = shaft.length
    z_fixed = [0.0, L] + [d.position * L for d in disks]
    z = np.linspace(0.0, L, elements + 1)
    # put a node exactly at each disk: snap the nearest interior grid node onto it, or insert one
    for zf in z_fixed[2:]:
        i = int(np.argmin(np.abs(z - zf)))
        if 0 < i < z.size - 1 and abs(z[i] - zf) < 0.25 * L / elements:
            z[i] = zf
        else:
            z = np.sort(np.append(z, zf))
    if np.min(np.diff(z)) < 1e-6 * L:
        raise ParameterError("disk positions", z_fixed[2:], "must not coincide with each other or the bearings")
    n_nodes = z.size
    K = np.zeros((2 * n_nodes, 2 * n_nodes))
    M = np.zeros_like(K)
    for e in range(n_nodes - 1):
        le = z[e + 1] - z[e]
        ke, me = beam_element(shaft.youngs_modulus, shaft.second_moment, shaft.density, shaft.area, le)
        sl = slice(2 * e, 2 * e + 4)
        K[sl, sl] += ke
        M[sl, sl] += me
    Gd = np.zeros_like(K)
    disk_nodes = []
    for d in disks:
        i = int(np.argmin(np.abs(z - d.position * L)))
        disk_nodes.append(i)
        M[2 * i, 2 * i] += d.mass
        M[2 * i + 1, 2 * i + 1] += d.diametral_inertia
        Gd[2 * i + 1, 2 * i + 1] += d.polar_inertia
    station_nodes = [0] + disk_nodes + [n_nodes - 1]
    return K, M, Gd, z, station_nodes


def guyan(K, M, masters):
    """Static (Guyan) condensation onto ``masters``: returns (K_r, M_r, T) with u = T u_m."""
    n = K.shape[0]
    masters = np.asarray(masters)
    slaves = np.setdiff1d(np.arange(n), masters)
    T = np.zeros((n, masters.size))
    T[masters, np.arange(masters.size)] = 1.0
    if slaves.size:
        T[slaves, :] = -np.linalg.solve(K[np.ix_(slaves, slaves)], K[np.ix_(slaves, masters)])
    return T.T @ K @ T, T.T @ M @ T, T


@dataclass
class ReducedRotor:
    """Reduced two-plane rotor matrices and the DOF map (see module docstring)."""

    M: np.ndarray          # [n x n] kg, kg m^2
    K: np.ndarray          # [n x n] shaft stiffness only (bearings are the nonlinear contacts)
    G: np.ndarray          # [n x n] gyroscopic matrix, multiply by Omega [rad/s]
    n_stations: int
    n_disks: int
    station_z: np.ndarray  # axial position of each station [m]
    gravity_load: np.ndarray  # [n] consistent nodal gravity load per unit g (kg), y DOFs only

    @property
    def n(self):
        return self.M.shape[0]

    @property
    def n_plane(self):
        return self.n_stations + self.n_disks

    def x(self, station):
        return station

    def y(self, station):
        return self.n_plane + station

    def bx(self, disk):
        return self.n_stations + disk

    def by(self, disk):
        return self.n_plane + self.n_stations + disk


def reduce_rotor(shaft: Shaft, disks, elements: int = 24) -> ReducedRotor:
    """Build the two-plane reduced model of shaft + disks, bearings at the shaft ends.

    Stations in axial order: bearing left (0), disks (1..D), bearing right (D+1).
    """
    disks = sorted(disks, key=lambda d: d.position)
    K, M, Gd, z, st_nodes = fe_model(shaft, disks, elements)
    st_sorted = [st_nodes[0]] + st_nodes[1:-1] + [st_nodes[-1]]
    masters = [2 * i for i in st_sorted] + [2 * i + 1 for i in st_nodes[1:-1]]
    Kr, Mr, T = guyan(K, M, masters)
    Gr = T.T @ Gd @ T
    # consistent gravity load: f = M_full * (unit translation field) reduced by T^T
    unit = np.zeros(K.shape[0])
    unit[0::2] = 1.0
    grav = T.T @ (M @ unit)
    p = len(masters)
    n = 2 * p
    Mf = np.zeros((n, n))
    Kf = np.zeros((n, n))
    Gf = np.zeros((n, n))
    Mf[:p, :p] = Mr
    Mf[p:, p:] = Mr
    Kf[:p, :p] = Kr
    Kf[p:, p:] = Kr
    S, D = len(st_sorted), len(disks)
    # gyroscopic coupling between slopes: Id b''x + Omega Ip b'y = ..., Id b''y - Omega Ip b'x = ...
    Gs = Gr[S:, S:]
    Gf[S:p, p + S:] = Gs
    Gf[p + S:, S:p] = -Gs
    g = np.zeros(n)
    g[p:] = grav
    return ReducedRotor(M=Mf, K=Kf, G=Gf, n_stations=S, n_disks=D, station_z=z[st_sorted], gravity_load=g)


def natural_frequencies(M, K, G=None, omega=0.0, n_modes=6):
    """Undamped natural frequencies [Hz] of M u'' + Omega G u' + K u = 0.

    Without gyroscopics: generalized symmetric eigenproblem.  With them: first-order state-space
    eigenvalues; returns (freqs_hz, whirl) where whirl is +1 forward / -1 backward / 0 planar.
    """
    n = M.shape[0]
    if G is None or omega == 0.0:
        import scipy.linalg as sla

        w2 = sla.eigh(K, M, eigvals_only=True)
        f = np.sqrt(np.clip(w2, 0, None)) / (2 * math.pi)
        return f[:n_modes], np.zeros(min(n_modes, n), dtype=int)
    Minv = np.linalg.inv(M)
    Asys = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -omega * Minv @ G]])
    lam, vec = np.linalg.eig(Asys)
    keep = lam.imag > 1e-6
    lam, vec = lam[keep], vec[:n, keep]
    order = np.argsort(lam.imag)
    return lam.imag[order][:n_modes] / (2 * math.pi), vec[:, order][:, :n_modes]
