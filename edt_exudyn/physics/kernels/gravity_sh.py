"""Earth gravity kernels: point mass, analytic J2, fully normalised spherical harmonics.

All SI: positions in m, accelerations in m/s^2, potential in m^2/s^2 (positive convention,
U = mu/r (1 + ...)). The field is described by a flat float64 parameter block built by
``edt_exudyn.physics.gravity.gravity_block``; its layout (T(n) = (n+1)(n+2)/2 is the size of a
triangle of degrees 0..n, and entry (n, m) of a triangle sits at n(n+1)/2 + m):

    [0] kind          0 = kepler, 1 = j2, 2 = harmonics
    [1] mu            gravitational parameter (m^3/s^2)
    [2] R             reference radius of the coefficients (m)
    [3] nmax          maximum degree N
    [4] mmax          maximum order M (coefficients with m > M are zero)
    C   T(N)          fully normalised C_nm (C_00 = 1; for kind j2, C_20 = -J2/sqrt(5))
    S   T(N)          fully normalised S_nm
    A   T(N+1)        V-W recursion: column factor a_nm (n > m), diagonal factor d_m (n = m)
    B   T(N+1)        V-W recursion: column factor b_nm (0 for n < m + 2)
    F1  T(N)          acceleration factor on V_{n+1,m+1}, W_{n+1,m+1}
    F2  T(N)          acceleration factor on V_{n+1,m-1}, W_{n+1,m-1} (0 for m = 0)
    F3  T(N)          acceleration factor on V_{n+1,m},   W_{n+1,m}

The tables A..F3 are pure functions of (n, m), precomputed by the shell so that the hot loop
has no square roots. The recursion is Montenbruck & Gill, "Satellite Orbits" (2000),
eqs. 3.29-3.33, rewritten for fully normalised V_nm = N_nm (R/r)^(n+1) P_nm(sin phi) cos(m lambda)
(W with sin), N_nm = sqrt((2 - delta_m0)(2n + 1)(n - m)!/(n + m)!): the unnormalised
quantities overflow long before degree 120, the normalised ones stay O(1).
"""
import math

import numpy as np

from edt_exudyn.physics.kernels.jit import njit
from edt_exudyn.physics.kernels.layout import GRAVITY_KIND, GRAVITY_MMAX, GRAVITY_MU, GRAVITY_NMAX, GRAVITY_RADIUS

KIND_KEPLER = 0
KIND_J2 = 1
KIND_HARMONICS = 2
HEADER = 5


@njit
def tri(n):
    """Number of (n', m') pairs with 0 <= m' <= n' <= n."""
    return (n + 1) * (n + 2) // 2


@njit
def _fill_vw(x, y, z, R, nrec, mrec, A, B, V, W):
    """Fill V, W (triangles of degree nrec) for orders 0..mrec at the ECEF point (x, y, z) (m)."""
    r2 = x * x + y * y + z * z
    x0 = x * R / r2
    y0 = y * R / r2
    z0 = z * R / r2
    rho2 = R * R / r2
    V[0] = R / math.sqrt(r2)
    W[0] = 0.0
    for m in range(mrec + 1):
        d = m * (m + 1) // 2 + m          # index of (m, m)
        if m > 0:
            p = d - m - 1                 # (m-1, m-1)
            V[d] = A[d] * (x0 * V[p] - y0 * W[p])
            W[d] = A[d] * (x0 * W[p] + y0 * V[p])
        # walk down the column carrying the last two terms in registers: the recursion is a
        # dependency chain, and reloading from memory lengthens it
        v2 = 0.0
        w2 = 0.0
        v1 = V[d]
        w1 = W[d]
        i = d
        for n in range(m + 1, nrec + 1):
            i += n                        # (n, m) from (n-1, m)
            a = A[i] * z0
            b = B[i] * rho2
            v = a * v1 - b * v2
            w = a * w1 - b * w2
            V[i] = v
            W[i] = w
            v2 = v1
            w2 = w1
            v1 = v
            w1 = w


@njit
def _harmonics_accel_xyz(x, y, z, block, VW):
    """ECEF acceleration (m/s^2) of the harmonic field, as a tuple; VW is scratch of 2 T(N+1)."""
    mu = block[GRAVITY_MU]
    R = block[GRAVITY_RADIUS]
    nmax = int(block[GRAVITY_NMAX])
    mmax = int(block[GRAVITY_MMAX])
    t0 = tri(nmax)
    t1 = tri(nmax + 1)
    oC = HEADER
    oS = oC + t0
    oA = oS + t0
    oB = oA + t1
    oF1 = oB + t1
    oF2 = oF1 + t0
    oF3 = oF2 + t0
    V = VW[:t1]
    W = VW[t1:]
    _fill_vw(x, y, z, R, nmax + 1, mmax + 1, block[oA:oB], block[oB:oF1], V, W)
    ax = 0.0
    ay = 0.0
    az = 0.0
    for n in range(nmax + 1):
        k = n * (n + 1) // 2              # (n, 0)
        j = k + n + 1                     # (n+1, 0)
        c = block[oC + k]
        ax -= block[oF1 + k] * c * V[j + 1]
        ay -= block[oF1 + k] * c * W[j + 1]
        az -= block[oF3 + k] * c * V[j]
        for m in range(1, min(n, mmax) + 1):
            c = block[oC + k + m]
            s = block[oS + k + m]
            f1 = block[oF1 + k + m]
            f2 = block[oF2 + k + m]
            f3 = block[oF3 + k + m]
            jp = j + m + 1
            jm = j + m - 1
            ax += f1 * (-c * V[jp] - s * W[jp]) + f2 * (c * V[jm] + s * W[jm])
            ay += f1 * (-c * W[jp] + s * V[jp]) + f2 * (-c * W[jm] + s * V[jm])
            az -= f3 * (c * V[j + m] + s * W[j + m])
    g = mu / (R * R)
    return g * ax, g * ay, g * az


@njit
def _zonal_accel_xyz(x, y, z, block):
    """Point mass or analytic J2 acceleration (m/s^2): the same in any frame sharing the z axis."""
    mu = block[GRAVITY_MU]
    r2 = x * x + y * y + z * z
    k = -mu / (r2 * math.sqrt(r2))
    if int(block[GRAVITY_KIND]) == KIND_KEPLER:
        return k * x, k * y, k * z
    R = block[GRAVITY_RADIUS]
    j2 = -math.sqrt(5.0) * block[HEADER + 3]      # C_20 sits at index 3 of C
    q = 1.5 * j2 * R * R / r2
    s = 5.0 * z * z / r2
    kxy = k * (1.0 + q * (1.0 - s))
    return kxy * x, kxy * y, k * (1.0 + q * (3.0 - s)) * z


@njit
def gravity_accel_ecef(r_ecef, block):
    """Gravitational acceleration (3,) (m/s^2) in the Earth-fixed frame at r_ecef (3,) (m)."""
    out = np.empty(3)
    if int(block[GRAVITY_KIND]) == KIND_HARMONICS:
        VW = np.empty(2 * tri(int(block[GRAVITY_NMAX]) + 1))
        out[0], out[1], out[2] = _harmonics_accel_xyz(r_ecef[0], r_ecef[1], r_ecef[2], block, VW)
    else:
        out[0], out[1], out[2] = _zonal_accel_xyz(r_ecef[0], r_ecef[1], r_ecef[2], block)
    return out


@njit
def gravity_accel_eci(r_eci, theta, block):
    """Gravitational acceleration (3,) (m/s^2) in the inertial frame.

    r_eci (3,) position (m); theta Earth rotation angle (rad), used only by the harmonics, which
    are evaluated in ECEF and rotated back. Kepler and J2 are symmetric about the rotation axis,
    so they skip both rotations. Equations: docs/physics.md, Gravity; Montenbruck & Gill 3.2.
    """
    out = np.empty(3)
    if int(block[GRAVITY_KIND]) != KIND_HARMONICS:
        out[0], out[1], out[2] = _zonal_accel_xyz(r_eci[0], r_eci[1], r_eci[2], block)
        return out
    # the rotation of frames.eci_to_ecef / ecef_to_eci, written out so that sin and cos are
    # evaluated once and no temporaries are allocated (tests check the two agree)
    c = math.cos(theta)
    s = math.sin(theta)
    VW = np.empty(2 * tri(int(block[GRAVITY_NMAX]) + 1))
    ax, ay, az = _harmonics_accel_xyz(c * r_eci[0] + s * r_eci[1], c * r_eci[1] - s * r_eci[0],
                                      r_eci[2], block, VW)
    out[0] = c * ax - s * ay
    out[1] = s * ax + c * ay
    out[2] = az
    return out


@njit
def gravity_accel_eci_many(r_eci, theta, block):
    """gravity_accel_eci over rows: r_eci (N, 3) (m), theta (N,) (rad) -> (N, 3) (m/s^2)."""
    out = np.empty_like(r_eci)
    for i in range(r_eci.shape[0]):
        out[i] = gravity_accel_eci(r_eci[i], theta[i], block)
    return out


@njit
def gravity_potential(r_ecef, block):
    """Gravitational potential U (m^2/s^2), U = mu/r (1 + ...) > 0, at r_ecef (3,) (m)."""
    kind = int(block[GRAVITY_KIND])
    mu = block[GRAVITY_MU]
    R = block[GRAVITY_RADIUS]
    x, y, z = r_ecef[0], r_ecef[1], r_ecef[2]
    r2 = x * x + y * y + z * z
    r = math.sqrt(r2)
    if kind == KIND_KEPLER:
        return mu / r
    if kind == KIND_J2:
        j2 = -math.sqrt(5.0) * block[HEADER + 3]
        return mu / r * (1.0 - j2 * R * R / r2 * 0.5 * (3.0 * z * z / r2 - 1.0))
    nmax = int(block[GRAVITY_NMAX])
    mmax = int(block[GRAVITY_MMAX])
    t0 = tri(nmax)
    t1 = tri(nmax + 1)
    oC = HEADER
    oS = oC + t0
    oA = oS + t0
    oB = oA + t1
    # the recursion tables are laid out for degree N + 1; a degree-N triangle is their prefix
    V = np.empty(t0)
    W = np.empty(t0)
    _fill_vw(x, y, z, R, nmax, mmax, block[oA:oB], block[oB:oB + t1], V, W)
    u = 0.0
    for n in range(nmax + 1):
        k = n * (n + 1) // 2
        for m in range(min(n, mmax) + 1):
            u += block[oC + k + m] * V[k + m] + block[oS + k + m] * W[k + m]
    return mu / R * u
