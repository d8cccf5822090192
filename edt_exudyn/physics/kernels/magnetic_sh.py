"""Geomagnetic field kernels: spherical-harmonic (IGRF, centred dipole) and displaced dipole.

The field block is a flat float64 array built by ``edt_exudyn.physics.magnetic.field_block``
(its layout is documented there and repeated here):

    block[0]  kind: 0 = spherical harmonics, 1 = displaced (eccentric) dipole
    block[1]  nmax, highest degree (1 for the dipole kinds)
    block[2]  reference radius a (m), 6371.2 km
    kind 0, with K = (nmax + 1)(nmax + 2)/2 and index i(n, m) = n(n + 1)/2 + m:
      block[3      : 3 + K ]  g_n^m at the epoch (T), Schmidt semi-normalised (i = 0 unused, 0)
      block[3 + K  : 3 + 2K]  h_n^m at the epoch (T)
      block[3 + 2K : 3 + 3K]  dg_n^m/dt (T/s)
      block[3 + 3K : 3 + 4K]  dh_n^m/dt (T/s)
    kind 1:
      block[3:6]  mu0 m / (4 pi), the dipole moment in ECEF axes (T m^3)
      block[6:9]  dipole centre in ECEF (m)

Spherical harmonics: V = a sum_n (a/r)^(n+1) sum_m (g cos m phi + h sin m phi) P_n^m(cos theta),
B = -grad V, geocentric colatitude theta and longitude phi. The Legendre functions are
built column by column (fixed m, rising n) with the standard three-term recursion of the
Schmidt functions, which is stable for any degree used here and needs only scalars: no
arrays are allocated for P. For m >= 1 the recursion carries P_n^m / sin(theta) instead of
P_n^m (same recursion, the sin^m factor is common), so B_phi has no 1/sin(theta) and the
poles are regular.
"""
import math

import numpy as np

from edt_exudyn.physics.kernels.jit import njit
from edt_exudyn.physics.kernels.layout import MAGNETIC_CENTRE, MAGNETIC_DIPOLE, MAGNETIC_KIND, MAGNETIC_NMAX, MAGNETIC_RADIUS

KIND_SPHERICAL_HARMONICS = 0.0
KIND_DISPLACED_DIPOLE = 1.0
HEADER = 3
NMAX = 13


def _recursion_coefficients(nmax):
    """Schmidt recursion factors, tabulated once because sqrt and division dominate the loop.

    P_n^m = A[i] cos(theta) P_{n-1}^m - B[i] P_{n-2}^m, with A = (2n-1)/sqrt(n^2-m^2) and
    B = sqrt(((n-1)^2-m^2)/(n^2-m^2)) at i(n, m) = n(n+1)/2 + m; P_m^m = S[m] sin P_{m-1}^{m-1}
    with S[1] = 1 and S[m] = sqrt((2m-1)/(2m)).
    """
    k = (nmax + 1) * (nmax + 2) // 2
    a = np.zeros(k)
    b = np.zeros(k)
    for n in range(1, nmax + 1):
        for m in range(n):
            a[n * (n + 1) // 2 + m] = (2.0 * n - 1.0) / math.sqrt(n * n - m * m)
            b[n * (n + 1) // 2 + m] = math.sqrt(((n - 1.0) ** 2 - m * m) / (n * n - m * m))
    s = np.ones(nmax + 1)
    for m in range(2, nmax + 1):
        s[m] = math.sqrt((2.0 * m - 1.0) / (2.0 * m))
    return a, b, s


# module globals: numba freezes them into the compiled code as constants
_A, _B, _S = _recursion_coefficients(NMAX)


# FMA contraction only (no reassociation): about 20 % faster here, results change in the
# last bits (< 1e-10 nT)
@njit(fastmath={"contract"})
def sh_field_ecef_T(t_s, x, y, z, block):
    """Spherical-harmonic field (T) at the ECEF point (x, y, z) (m), ``t_s`` (s) after the epoch.

    Returns the ECEF components as a tuple (Bx, By, Bz). Coefficients are
    g(t) = g + dg/dt * t_s (block layout in the module docstring).

    Numeric kernel: one pass over (n, m) runs the associated Legendre recursion and sums the
    field with it, its running values in scalars (no array per degree), at every field evaluation.
    """
    nmax = int(block[MAGNETIC_NMAX])
    k = (nmax + 1) * (nmax + 2) // 2
    ig = HEADER
    ih = HEADER + k
    igd = HEADER + 2 * k
    ihd = HEADER + 3 * k

    rho = math.sqrt(x * x + y * y)
    r = math.sqrt(rho * rho + z * z)
    c = z / r
    s = rho / r
    if rho > 0.0:
        cp = x / rho
        sp = y / rho
    else:               # on the axis: any longitude gives the same Cartesian vector
        cp = 1.0
        sp = 0.0
    ar = block[MAGNETIC_RADIUS] / r
    ar2 = ar * ar
    c_ar = c * ar

    br = 0.0
    bt = 0.0
    bp = 0.0
    p_mm = 1.0          # sectoral P_m^m and dP_m^m/dtheta
    dp_mm = 0.0
    cm = 1.0            # cos(m phi), sin(m phi)
    sm = 0.0
    ar_m = ar2          # (a/r)^(m+2)
    for m in range(nmax + 1):
        if m >= 1:
            q_mm = _S[m] * p_mm                     # P_m^m / sin(theta)
            dp_mm = _S[m] * (c * p_mm + s * dp_mm)
            p_mm = s * q_mm
            cm, sm = cm * cp - sm * sp, sm * cp + cm * sp
            ar_m *= ar
            f = s       # P = f q
        else:
            q_mm = 1.0
            f = 1.0
        # column m, rising n. q and dp carry the radial factor (a/r)^(n+2), which folds
        # into the recursion as c -> c a/r and B -> B (a/r)^2.
        q = q_mm * ar_m
        dp = dp_mm * ar_m
        q1 = 0.0
        dp1 = 0.0
        sf_ar = s * f * ar
        # sums over n of g and h times the three radial/latitude factors; the longitude
        # factors cos(m phi), sin(m phi) are applied once per column
        gr = hr = gt = ht = gp = hp = 0.0
        i = m * (m + 3) // 2                        # i(m, m)
        for n in range(m, nmax + 1):
            if n > m:
                i += n                              # i(n, m) = i(n-1, m) + n
                b2 = _B[i] * ar2
                q_new = _A[i] * c_ar * q - b2 * q1
                dp_new = _A[i] * (c_ar * dp - sf_ar * q) - b2 * dp1
                q1 = q
                q = q_new
                dp1 = dp
                dp = dp_new
            gnm = block[ig + i] + block[igd + i] * t_s
            hnm = block[ih + i] + block[ihd + i] * t_s
            w = (n + 1.0) * q
            gr += gnm * w
            hr += hnm * w
            gt += gnm * dp
            ht += hnm * dp
            gp += gnm * q
            hp += hnm * q
        # B_r = -dV/dr, B_theta = -dV/(r dtheta), B_phi = -dV/(r sin(theta) dphi)
        br += f * (cm * gr + sm * hr)
        bt -= cm * gt + sm * ht
        bp += m * (sm * gp - cm * hp)
    bx = (br * s + bt * c) * cp - bp * sp
    by = (br * s + bt * c) * sp + bp * cp
    bz = br * c - bt * s
    return bx, by, bz


@njit
def displaced_dipole_ecef_T(x, y, z, block):
    """Exact field (T) of the dipole of moment block[3:6] (T m^3) centred at block[6:9] (m).

    B = (3 (k . u) u - k) / d^3, with d = |r - r0|, u = (r - r0)/d, k = mu0 m / (4 pi).
    """
    dx = x - block[MAGNETIC_CENTRE]
    dy = y - block[MAGNETIC_CENTRE + 1]
    dz = z - block[MAGNETIC_CENTRE + 2]
    d2 = dx * dx + dy * dy + dz * dz
    d = math.sqrt(d2)
    kd = (block[MAGNETIC_DIPOLE] * dx + block[MAGNETIC_DIPOLE + 1] * dy + block[MAGNETIC_DIPOLE + 2] * dz) / d2
    inv_d3 = 1.0 / (d2 * d)
    return ((3.0 * kd * dx - block[MAGNETIC_DIPOLE]) * inv_d3,
            (3.0 * kd * dy - block[MAGNETIC_DIPOLE + 1]) * inv_d3,
            (3.0 * kd * dz - block[MAGNETIC_DIPOLE + 2]) * inv_d3)


@njit
def field_eci_T(t_s, r_eci, theta, block):
    """Geomagnetic field B (T), shape (3,), in the inertial frame.

    t_s: time after the block's epoch (s), drives the secular variation;
    r_eci: inertial position (m), shape (3,); theta: Earth rotation angle (rad) taking
    ECI to ECEF; block: see the module docstring.
    """
    # the rotations written out on scalars: this runs at every right-hand-side call, and
    # the (3,) temporaries of eci_to_ecef/ecef_to_eci cost a quarter of the evaluation
    c = math.cos(theta)
    s = math.sin(theta)
    x = c * r_eci[0] + s * r_eci[1]
    y = -s * r_eci[0] + c * r_eci[1]
    if block[MAGNETIC_KIND] == KIND_SPHERICAL_HARMONICS:
        bx, by, bz = sh_field_ecef_T(t_s, x, y, r_eci[2], block)
    else:
        bx, by, bz = displaced_dipole_ecef_T(x, y, r_eci[2], block)
    b = np.empty(3)
    b[0] = c * bx - s * by
    b[1] = s * bx + c * by
    b[2] = bz
    return b


@njit
def field_eci_many_T(t_s, r_eci, gmst0, omega, block):
    """``field_eci_T`` at N points: t_s (N,) s, r_eci (N, 3) m, theta = gmst0 + omega t_s."""
    n = t_s.shape[0]
    out = np.empty((n, 3))
    for j in range(n):
        out[j, :] = field_eci_T(t_s[j], r_eci[j], gmst0 + omega * t_s[j], block)
    return out
