"""Closed-form OML solutions of a uniform passive tether near the short-circuit equilibrium,
and the straight-tether solver built on them (docs/electrical.md).

Near the short-circuit equilibrium (i, phi) = (1, 0) of a long passive tether, shooting on
phi0 cannot resolve the solution (the plateau family has phi0 = 1 exactly; its neighbours
phi0 = 1 -+ 1e-16); there the closed forms from the first integrals below take over.
"""
import math

import numpy as np

from edt_exudyn.physics.kernels.jit import njit
from edt_exudyn.physics.kernels.oml_layout import (E_KIND, E_PHI_C, E_R, E_W, EMIT_FIXED, PIECE_BARE, PIECE_DENSITY, PIECE_EMF, PIECE_EMISSION,
                         PIECE_LEN, STATUS_EMITTING, STATUS_FLOATING, STATUS_UNIFORM_EQUIVALENT, STATUS_ZERO)
from edt_exudyn.physics.kernels.oml_roots import illinois_point, illinois_update, newton_bisect_step
from edt_exudyn.physics.kernels.oml_shooting import _integrate, oml_profile, profile_row, record_floating, solve_pieces, straight_pieces


# ---- closed-form solutions near the short-circuit equilibrium (passive, uniform) -------------
# sqrt(phi) is not Lipschitz at phi = 0, so on a uniform passive tether (i, phi) = (1, 0) is an
# equilibrium that is reached in finite length and can be left at any point xi_1 (Sanmartin's
# solution: phi0 = 1 reaches it at xi = 4):
#   xi <= 4:            phi = (1 - xi/4)^4,            i = 1 - (1 - xi/4)^3
#   4 <= xi <= xi_1:    phi = 0,                       i = 1                   (short-circuit plateau)
#   xi_1 <= xi <= xi_b: phi = k u^4, i = 1 + k u^3,    u = (xi - xi_1)/4
# with k = 1 (anodic departure: OML electrons) or k = -mu_i^2 (cathodic departure: OML ions,
# from (1 - i)^2 = mu_i (-phi)^(3/2)). Every member has phi0 = 1, so shooting on phi0 cannot
# reach this PLATEAU family; the emitter condition picks its member t = (xi_b - xi_1)/4.
# Tip biases just above 1 (a BOUNCE: i = 1 at phi = m^4 > 0, then growing) are as unreachable:
# the bounce point moves like (phi0 - 1)^(1/6), so phi0 - 1 < 1e-16 covers a bounce shift of
# 0.01. There the first integral (i - 1)^2 = phi^(3/2) - m^6 gives the lengths in closed form,
# m H(phi/m^4) from the bounce to bias phi, H(Y) = integral_1^Y dy / sqrt(y^(3/2) - 1), and the
# emitter condition picks m in (0, _M_SMALL]. Tip biases just below 1 with a cathodic end are
# the mirror image, a CROSSING of phi = 0 at i = 1 - n^3: the first integral
# (1 - i)^2 = phi^(3/2) + n^6 gives the anodic length n J(phi0/n^4), J(Y) = integral_0^Y
# dy / sqrt(1 + y^(3/2)); beyond the crossing i is constant without ions, and with ions
# (1 - i)^2 = n^6 + mu_i (-phi)^(3/2) gives the length n mu_i^(-2/3) J(-phi mu_i^(2/3)/n^4).
# Outside m, n <= _M_SMALL the tip bias is 1 -+ more than 6e-7 and shooting is well conditioned.
SPECIAL_NONE = 0
SPECIAL_PLATEAU = 1     # parameters (t, k)
SPECIAL_BOUNCE = 2      # parameters (m, D), D = xi of the bounce
SPECIAL_CROSSING = 3    # parameters (n, X_B), X_B = xi of the crossing
_M_SMALL = 0.1
# lim 4 Y^(1/4) - H(Y) = 4 G(5/6) sqrt(pi)/G(1/3) and lim 4 Y^(1/4) - J(Y) = 4 G(5/6) G(2/3)/sqrt(pi)
# (Beta integrals continued to a = -1/6, substituting u = y^(-3/2))
_K_H = 4.0 * math.gamma(5.0 / 6.0) * math.sqrt(math.pi) / math.gamma(1.0 / 3.0)
_K_J = 4.0 * math.gamma(5.0 / 6.0) * math.gamma(2.0 / 3.0) / math.sqrt(math.pi)
_GL16_X, _GL16_W = np.polynomial.legendre.leggauss(16)
_GL5_X, _GL5_W = np.polynomial.legendre.leggauss(5)


@njit
def _plateau_g(t, k, xi_ins, phi_C, r, w):
    """Emitter condition on the family member t: phi_E(t) - (phi_C - r i_C + w / i_C)."""
    t3 = t * t * t
    iC = 1.0 + k * t3
    return k * t3 * t + k * t3 * xi_ins + r * iC - w / iC - phi_C


@njit
def _plateau_member(xi_b, xi_ins, phi_C, r, w, mu):
    """(t, k) of the plateau family member meeting the emitter condition, t in
    [0, (xi_b - 4)/4], or (NaN, 0) when the solution is not in the family."""
    tmax = 0.25 * (xi_b - 4.0)
    g0 = r - w - phi_C
    if tmax < 0.0 or (g0 > 0.0 and mu == 0.0):
        return math.nan, 0.0
    if g0 == 0.0:
        return 0.0, 1.0
    k = 1.0
    if g0 > 0.0:
        k = -mu * mu
        tmax = min(tmax, 0.999 * mu ** (-2.0 / 3.0))   # keep i_C = 1 - mu^2 t^3 > 0
    # g runs from g0 at t = 0 to the other sign at t* if the family holds the solution
    if (_plateau_g(tmax, k, xi_ins, phi_C, r, w) > 0.0) == (g0 > 0.0):
        return math.nan, 0.0
    lo = 0.0
    hi = tmax
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if (_plateau_g(mid, k, xi_ins, phi_C, r, w) > 0.0) == (g0 > 0.0):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi), k


@njit
def _H_v(v):
    """H(Z^4) with Z = 1 + v^2, and dH/dv (H rises like sqrt(Z - 1) from Z = 1)."""
    z = 1.0 + v * v
    if z >= 5.0:
        # large Z: 4Z - K_H - 0.4 Z^-5 - (3/22) Z^-11 (expanding (1 - z^-6)^(-1/2); next term 1e-13)
        z5 = z ** -5
        return 4.0 * z - _K_H - 0.4 * z5 - (3.0 / 22.0) * z5 * z5 / z, 8.0 * v * z ** 3 / math.sqrt(z ** 6 - 1.0)
    h = 0.0
    for j in range(16):
        vv = 0.5 * v * (_GL16_X[j] + 1.0)
        zz = 1.0 + vv * vv
        z6m1 = vv * vv * (6.0 + vv * vv * (15.0 + vv * vv * (20.0 + vv * vv * (15.0 + vv * vv * (6.0 + vv * vv)))))
        h += _GL16_W[j] * 8.0 * vv * zz ** 3 / math.sqrt(z6m1) if vv > 0.0 else 0.0
    dh = 8.0 * z ** 3 / math.sqrt(6.0 + v * v * (15.0 + v * v * (20.0 + v * v * (15.0 + v * v * (6.0 + v * v)))))
    return 0.5 * v * h, dh


@njit
def _H_inverse(y):
    """Z >= 1 with H(Z^4) = y >= 0 (Newton in v = sqrt(Z - 1), bisection-safeguarded)."""
    if y <= 0.0:
        return 1.0
    v = math.sqrt(max(0.25 * (y + _K_H) - 1.0, 0.0)) if y > 4.0 else y * math.sqrt(6.0) / 8.0
    lo = 0.0
    hi = math.sqrt(0.25 * (y + _K_H) + 1.0)
    for _ in range(60):
        h, dh = _H_v(v)
        v, lo, hi, done = newton_bisect_step(v, h - y, dh, lo, hi)
        if done:
            break
    return 1.0 + v * v


@njit
def _J(Z):
    """J(Z^4) = integral_0^Z 4 z^3 / sqrt(1 + z^6) dz and its derivative in Z."""
    dJ = 4.0 * Z ** 3 / math.sqrt(1.0 + Z ** 6)
    if Z >= 5.0:
        z5 = Z ** -5
        return 4.0 * Z - _K_J + 0.4 * z5 - (3.0 / 22.0) * z5 * z5 / Z, dJ
    total = 0.0
    a = 0.0
    for b in (0.8, 1.6, Z):                   # panels where the integrand turns from 4 z^3 to 4
        b = min(b, Z)
        if b > a:
            for j in range(16):
                z = a + 0.5 * (b - a) * (_GL16_X[j] + 1.0)
                total += 0.5 * (b - a) * _GL16_W[j] * 4.0 * z ** 3 / math.sqrt(1.0 + z ** 6)
            a = b
    return total, dJ


@njit
def _J_inverse(y):
    """Z >= 0 with J(Z^4) = y >= 0 (Newton, bisection-safeguarded)."""
    if y <= 0.0:
        return 0.0
    Z = 0.25 * (y + _K_J) if y > 4.0 else y ** 0.25
    lo = 0.0
    hi = 0.25 * (y + _K_J) + 1.0
    for _ in range(60):
        f, df = _J(Z)
        Z, lo, hi, done = newton_bisect_step(Z, f - y, df, lo, hi)
        if done:
            break
    return Z


@njit
def _crossing_tip(n):
    """(phi0, X_B) of the crossing with i = 1 - n^3 at phi = 0: tip bias and crossing position."""
    phi0 = (1.0 - n ** 6) ** (2.0 / 3.0)
    return phi0, n * _J(phi0 ** 0.25 / n)[0]


@njit
def _crossing_end(n, XB, xi_b, mu):
    """(i_C, phi_b) at the bare end xi_b >= X_B of the crossing (n, X_B)."""
    if mu == 0.0:
        return 1.0 - n ** 3, -n ** 3 * (xi_b - XB)
    m23 = mu ** (2.0 / 3.0)
    psi = n ** 4 / m23 * _J_inverse((xi_b - XB) * m23 / n) ** 4
    return 1.0 - math.sqrt(n ** 6 + mu * psi ** 1.5), -psi


@njit
def _crossing_g(n, xi_b, xi_ins, phi_C, r, w, mu):
    phi0, XB = _crossing_tip(n)
    iC, phib = _crossing_end(n, XB, xi_b, mu)
    return phib + (iC - 1.0) * xi_ins + r * iC - w / iC - phi_C


@njit
def _bounce_tip(m):
    """(phi0, D) of the bounce with minimum bias m^4: tip bias and bounce position."""
    phi0 = (1.0 + m ** 6) ** (2.0 / 3.0)
    return phi0, m * (4.0 * phi0 ** 0.25 / m - _K_H) if phi0 ** 0.25 >= 10.0 * m else m * _H_v(math.sqrt(phi0 ** 0.25 / m - 1.0))[0]


@njit
def _bounce_end(m, D, xi_b):
    """(i_C, phi_b) at the bare end xi_b >= D of the bounce (m, D)."""
    Z = _H_inverse((xi_b - D) / m)
    return 1.0 + m ** 3 * math.sqrt(Z ** 6 - 1.0), m ** 4 * Z ** 4


@njit
def _bounce_g(m, xi_b, xi_ins, phi_C, r, w):
    phi0, D = _bounce_tip(m)
    iC, phib = _bounce_end(m, D, xi_b)
    return phib + (iC - 1.0) * xi_ins + r * iC - w / iC - phi_C


@njit
def _illinois(which, a, fa, b, fb, xi_b, xi_ins, phi_C, r, w, mu):
    """Root of _small_fn(which, .) on the bracket [a, b] (regula falsi, Illinois variant)."""
    side = 0
    x = a
    for _ in range(100):
        xl = x
        x = illinois_point(a, fa, b, fb)
        f = _small_fn(which, x, xi_b, xi_ins, phi_C, r, w, mu)
        if f == 0.0 or abs(x - xl) <= 1e-15 * abs(x):
            break
        a, fa, b, fb, side = illinois_update(a, fa, b, fb, x, f, side)
    return x


@njit
def _small_fn(which, m, xi_b, xi_ins, phi_C, r, w, mu):
    """0: bounce position D(m) - xi_b; 1: bounce emitter condition; 2: crossing position
    X_B(n) - xi_b; 3: crossing emitter condition."""
    if which == 0:
        return _bounce_tip(m)[1] - xi_b
    if which == 1:
        return _bounce_g(m, xi_b, xi_ins, phi_C, r, w)
    if which == 2:
        return _crossing_tip(m)[1] - xi_b
    return _crossing_g(m, xi_b, xi_ins, phi_C, r, w, mu)


@njit
def _small_member(crossing, xi_b, xi_ins, phi_C, r, w, mu):
    """m (bounce) or n (crossing) in (0, _M_SMALL] meeting the emitter condition, or NaN. The
    bounce or crossing must lie on the bare part (its position falls from 4 as m, n grow)."""
    wp = 2 if crossing else 0
    wg = wp + 1
    m_lo = 0.0
    if xi_b < 4.0:
        d_hi = _small_fn(wp, _M_SMALL, xi_b, xi_ins, phi_C, r, w, mu)
        if d_hi > 0.0:
            return math.nan
        m_lo = _illinois(wp, 0.0, 4.0 - xi_b, _M_SMALL, d_hi, xi_b, xi_ins, phi_C, r, w, mu)
        g_lo = _small_fn(wg, m_lo, xi_b, xi_ins, phi_C, r, w, mu)
    else:
        # m, n -> 0 is the plateau member t = (xi_b - 4)/4 (k = -mu^2 for a crossing)
        g_lo = _plateau_g(0.25 * (xi_b - 4.0), -mu * mu if crossing else 1.0, xi_ins, phi_C, r, w)
    g_hi = _small_fn(wg, _M_SMALL, xi_b, xi_ins, phi_C, r, w, mu)
    # the bounce raises phi_E with m (g < 0 -> > 0), the crossing lowers it with n
    if not (g_lo * g_hi < 0.0 and (g_lo < 0.0) != crossing):
        return math.nan
    return _illinois(wg, m_lo, g_lo, _M_SMALL, g_hi, xi_b, xi_ins, phi_C, r, w, mu)


@njit
def _special_state(xi, kind, p1, p2, xi_b, iC, phib, mu):
    """(i, phi) of a closed-form solution at xi; beyond xi_b the insulated part."""
    if xi > xi_b:
        return iC, phib + (iC - 1.0) * (xi - xi_b)
    if kind == SPECIAL_PLATEAU:
        xi1 = xi_b - 4.0 * p1
        if xi <= 4.0:
            u = 1.0 - 0.25 * xi
            return 1.0 - u * u * u, u ** 4
        if xi <= xi1:
            return 1.0, 0.0
        u = 0.25 * (xi - xi1)
        return 1.0 + p2 * u * u * u, p2 * u ** 4
    if kind == SPECIAL_BOUNCE:
        m = p1
        Z = _H_inverse(abs(xi - p2) / m)
        di = m ** 3 * math.sqrt(Z ** 6 - 1.0)
        return (1.0 - di if xi < p2 else 1.0 + di), m ** 4 * Z ** 4
    n = p1
    if xi < p2:
        phi = n ** 4 * _J_inverse((p2 - xi) / n) ** 4
        return 1.0 - math.sqrt(phi ** 1.5 + n ** 6), phi
    return _crossing_end(n, p2, xi, mu)


@njit
def _special_integrate(kind, p1, p2, xi_b, mu, pieces, rec, nsub, prof):
    """_integrate's contract for a closed-form solution on a uniform passive tether cut into
    pieces (bare pieces first): Gauss-Legendre (5 points) on sub-intervals of at most 0.25
    between the breakpoints, exact for the plateau family's piecewise cubic."""
    if kind == SPECIAL_PLATEAU:
        iC = 1.0 + p2 * p1 ** 3
        phib = p2 * p1 ** 4
        b1 = 4.0
        b2 = xi_b - 4.0 * p1
    elif kind == SPECIAL_BOUNCE:
        iC, phib = _bounce_end(p1, p2, xi_b)
        b1 = p2
        b2 = p2
    else:
        iC, phib = _crossing_end(p1, p2, xi_b, mu)
        b1 = p2
        b2 = p2
    n = pieces.shape[0]
    want_rec = rec.shape[0] == n
    want_prof = prof.shape[0] > 0
    if want_prof:
        profile_row(prof, 0, 0.0, 0.0, _special_state(0.0, kind, p1, p2, xi_b, iC, phib, mu)[1])
    row = 1
    xa = 0.0
    q0 = 0.0
    for kk in range(n):
        xb = xa + pieces[kk, PIECE_LEN]
        r0 = 0.0
        r1 = 0.0
        lo = xa
        for brk in (b1, b2, xi_b, xb):
            hi = min(max(brk, xa), xb)
            if hi > lo:
                nseg = int(math.ceil((hi - lo) / 0.25))
                hseg = (hi - lo) / nseg
                for jj in range(nseg):
                    for g in range(5):
                        x = lo + hseg * (jj + 0.5 * (_GL5_X[g] + 1.0))
                        iv = _special_state(x, kind, p1, p2, xi_b, iC, phib, mu)[0]
                        r0 += 0.5 * hseg * _GL5_W[g] * iv
                        r1 += 0.5 * hseg * _GL5_W[g] * iv * (x - xa)
                lo = hi
        q0 += r0
        if want_rec:
            rec[kk, 0] = r0
            rec[kk, 1] = r1
        if want_prof:
            for j in range(nsub):
                x = xa + (j + 1) * pieces[kk, PIECE_LEN] / nsub
                iv, pv = _special_state(x, kind, p1, p2, xi_b, iC, phib, mu)
                profile_row(prof, row, x, iv, pv)
                row += 1
        xa = xb
    return iC, _special_state(xa, kind, p1, p2, xi_b, iC, phib, mu)[1], q0


@njit
def solve_uniform(xi_b, xi_ins, s, phi_C, r, w, mu, rtol, guess):
    """Uniform straight tether (bare xi_b, then insulated xi_ins), normalised.
    Returns (phi0, i_C, phi_E, integral of i dxi, status, kind, p1, p2): kind/p1/p2 name a
    closed-form solution (see above), kind = SPECIAL_NONE when it comes from shooting."""
    if s > 0.0:
        t, k = _plateau_member(xi_b, xi_ins, phi_C, r, w, mu)
        if t == t:
            iC = 1.0 + k * t ** 3
            phib = k * t ** 4
            return (1.0, iC, phib + (iC - 1.0) * xi_ins, xi_b - 1.0 + phib + iC * xi_ins,
                    STATUS_EMITTING, SPECIAL_PLATEAU, t, k)
        # integral of (i - 1) over the bare part is phib - phi0 (dphi/dxi = i - 1)
        m = _small_member(False, xi_b, xi_ins, phi_C, r, w, mu)
        if m == m:
            phi0, D = _bounce_tip(m)
            iC, phib = _bounce_end(m, D, xi_b)
            return (phi0, iC, phib + (iC - 1.0) * xi_ins, xi_b + phib - phi0 + iC * xi_ins,
                    STATUS_EMITTING, SPECIAL_BOUNCE, m, D)
        n = _small_member(True, xi_b, xi_ins, phi_C, r, w, mu)
        if n == n:
            phi0, XB = _crossing_tip(n)
            iC, phib = _crossing_end(n, XB, xi_b, mu)
            return (phi0, iC, phib + (iC - 1.0) * xi_ins, xi_b + phib - phi0 + iC * xi_ins,
                    STATUS_EMITTING, SPECIAL_CROSSING, n, XB)
    pieces = straight_pieces(xi_b, xi_ins, s)
    phi0, iC, phiE, q0, status = solve_pieces(pieces, (EMIT_FIXED, phi_C, r, w, 0.0), mu, rtol, guess)
    return phi0, iC, phiE, q0, status, SPECIAL_NONE, 0.0, 0.0


@njit
def record_uniform(phi0, kind, p1, p2, xi_b, s, pieces, mu, rtol, rec, nsub, prof):
    """_integrate on any partition of a uniform straight tether, closed-form solutions included
    (the pieces' density and EMF columns are taken as exactly 1 and s)."""
    if kind != SPECIAL_NONE:
        return _special_integrate(kind, p1, p2, xi_b, mu, pieces, rec, nsub, prof)
    uniform = pieces.copy()
    uniform[:, PIECE_DENSITY] = 1.0
    uniform[:, PIECE_EMF] = s
    return _integrate(phi0, uniform, mu, rtol,
                      rec, nsub, prof)


@njit
def oml_solve(xi_b, xi_ins, s, phi_C, r, w, mu, wrong_floating, rtol, guess):
    """Normalised straight tether. s = sign(E_m); wrong_floating: 1 floating, 0 zero current
    for a wrong-polarity tether (s < 0, w = 0). Returns (i_av, i_C, phi0, phi_E, status);
    i_av is averaged over bare + insulated length and signed with I along +u_t."""
    if s < 0.0 and w == 0.0 and (wrong_floating == 0.0 or mu == 0.0):
        # no emission possible; phi: the i = 0 profile ending at phi_C
        return 0.0, 0.0, phi_C + s * (xi_b + xi_ins), phi_C, STATUS_ZERO
    phi0, iC, phiE, q0, status, kind, p1, p2 = solve_uniform(xi_b, xi_ins, s, phi_C, r, w, mu, rtol, guess)
    return q0 / (xi_b + xi_ins), iC, phi0, phiE, status


@njit
def oml_straight_profile(xi_b, xi_ins, s, phi_C, r, w, mu, wrong_floating, rtol, nsub):
    """oml_solve plus the profile: returns (prof, i_av, i_C, phi0, phi_E, status) with prof
    ((n_pieces nsub + 1), 3) = (xi from the far tip, i, phi)."""
    pieces = straight_pieces(xi_b, xi_ins, s)
    if s < 0.0 and w == 0.0 and (wrong_floating == 0.0 or mu == 0.0):
        phi0 = phi_C + s * (xi_b + xi_ins)
        return oml_profile(phi0, pieces, mu, rtol, nsub, True), 0.0, 0.0, phi0, phi_C, STATUS_ZERO
    phi0, iC, phiE, q0, status, kind, p1, p2 = solve_uniform(xi_b, xi_ins, s, phi_C, r, w, mu, rtol, math.nan)
    if status == STATUS_ZERO:
        prof = oml_profile(phi0, pieces, mu, rtol, nsub, True)
    else:
        prof = np.empty((pieces.shape[0] * nsub + 1, 3))
        if status == STATUS_FLOATING:
            record_floating(phi0, phiE, pieces, mu, rtol, np.empty((0, 2)), nsub, prof)
        else:
            record_uniform(phi0, kind, p1, p2, xi_b, s, pieces, mu, rtol, np.empty((0, 2)), nsub, prof)
    return prof, q0 / (xi_b + xi_ins), iC, phi0, phiE, status


def _j_table(n=2001, z_max=5.0):
    """J(Z) and dJ/dZ on a uniform grid of [0, z_max] (Gauss-Legendre, 16 points per cell)."""
    z = np.linspace(0.0, z_max, n)
    x, w = np.polynomial.legendre.leggauss(16)
    a, b = z[:-1, None], z[1:, None]
    zz = 0.5 * (b - a) * (x + 1.0) + a
    cells = (0.5 * (b - a) * w * 4.0 * zz ** 3 / np.sqrt(1.0 + zz ** 6)).sum(axis=1)
    return np.stack([np.concatenate([[0.0], np.cumsum(cells)]), 4.0 * z ** 3 / np.sqrt(1.0 + z ** 6)], axis=1)


_J_TABLE = _j_table()
_J_DZ = 5.0 / (_J_TABLE.shape[0] - 1)


@njit
def _J_fast(Z):
    """J(Z^4) by cubic Hermite interpolation of _J_TABLE (exact derivatives; error ~1e-12),
    the asymptotic series beyond Z = 5: the current-law paths call it at every evaluation."""
    if Z >= 5.0:
        return _J(Z)[0]
    if Z < 0.4:
        # J = sum_k binom(-1/2, k) 4 Z^(6k+4) / (6k+4): relative error < 1e-13 here
        z6 = Z ** 6
        return Z ** 4 * (1.0 + z6 * (-0.2 + z6 * (0.09375 + z6 * (-0.056818181818181816
                                                                  + z6 * (0.0390625 - z6 * 0.028952205882352942)))))
    t = Z / _J_DZ
    k = min(int(t), _J_TABLE.shape[0] - 2)
    u = t - k
    h00 = (2.0 * u - 3.0) * u * u + 1.0
    h01 = (3.0 - 2.0 * u) * u * u
    h10 = ((u - 2.0) * u + 1.0) * u * _J_DZ
    h11 = (u - 1.0) * u * u * _J_DZ
    return (h00 * _J_TABLE[k, 0] + h10 * _J_TABLE[k, 1] + h01 * _J_TABLE[k + 1, 0] + h11 * _J_TABLE[k + 1, 1])


@njit
def crossing_current_set(xi_b, xi_ins, i_set):
    """Passive uniform tether without ions holding i_C = i_set in (0, 1) at a cathodic bare end:
    the crossing family in closed form. From the first integral (1 - i)^2 = phi^(3/2) + n^6 with
    i(0) = 0, the crossing of phi = 0 carries i = 1 - n^3 = i_set, so n^6 = (1 - i_set)^2, the tip
    bias is phi0 = (i_set (2 - i_set))^(2/3) and the crossing lies at X_B = n J(phi0/n^4); beyond
    it i is constant (no ions) and phi falls as -(1 - i_set)(xi - X_B). The integral of i over
    the anodic part is X_B - phi0 (dphi/dxi = i - 1, phi(X_B) = 0).
    Returns (phi0, phi_E, integral of i dxi, ok); ok = False when X_B > xi_b (the end is anodic)."""
    if not (0.0 < i_set < 1.0):
        return math.nan, math.nan, math.nan, False
    n = (1.0 - i_set) ** (1.0 / 3.0)
    phi0 = (i_set * (2.0 - i_set)) ** (2.0 / 3.0)
    XB = n * _J_fast(phi0 ** 0.25 / n)
    if XB > xi_b:
        return math.nan, math.nan, math.nan, False
    phib = -(1.0 - i_set) * (xi_b - XB)
    q = XB - phi0 + i_set * (xi_b - XB) + i_set * xi_ins
    return phi0, phib + (i_set - 1.0) * xi_ins, q, True


@njit
def segments_solve(pieces, emitter, mu, rtol, guess, s, rec, nsub, prof, seed_width=1e-5):
    """Solve and record (rec, prof as in _integrate) on curved-tether pieces for the emitter entry.

    Uniform pieces (equal N0 and E_m to 1e-9) are solved as a straight tether, which knows the
    plateau family. A non-uniform tether whose emitter condition shooting cannot meet (a
    near-plateau tether with a supply: the residual is then too steep to resolve in double
    precision) gets the solution of the uniform tether with the mean values instead, with
    status STATUS_UNIFORM_EQUIVALENT. Returns (phi0, i_C, phi_E, integral of i dxi, status).
    """
    m = pieces.shape[0]
    # the closed forms know only the fixed emitter on a bare tether without emission
    fixed = emitter[E_KIND] == EMIT_FIXED
    emission = False
    uniform = fixed
    xi_b = 0.0
    xi_ins = 0.0
    for j in range(m):
        if pieces[j, PIECE_EMISSION] != 0.0:
            emission = True
        if abs(pieces[j, PIECE_DENSITY] - 1.0) > 1e-9 or abs(pieces[j, PIECE_EMF] - s) > 1e-9 or emission:
            uniform = False
        if pieces[j, PIECE_BARE] > 0.0:
            xi_b += pieces[j, PIECE_LEN]
        else:
            xi_ins += pieces[j, PIECE_LEN]
    phi_C = emitter[E_PHI_C]
    r = emitter[E_R]
    w = emitter[E_W] if fixed else 0.0
    if not uniform:
        phi0, iC, phiE, q0, status = solve_pieces(pieces, emitter, mu, rtol, guess, seed_width)
        met = True
        if fixed and w > 0.0:
            met = abs(iC * (phiE + r * iC - phi_C) - w) <= 1e-6 * w
        if met or not fixed or emission:
            if status == STATUS_ZERO:
                return phi0, iC, phiE, q0, status
            if status == STATUS_FLOATING:
                record_floating(phi0, phiE, pieces, mu, rtol, rec, nsub, prof)
            else:
                _integrate(phi0, pieces, mu, rtol, rec, nsub, prof)
            return phi0, iC, phiE, q0, status
    phi0, iC, phiE, q0, st, kind, p1, p2 = solve_uniform(xi_b, xi_ins, s, phi_C, r, w, mu, rtol, guess)
    if st == STATUS_ZERO:
        return phi0, iC, phiE, q0, st
    record_uniform(phi0, kind, p1, p2, xi_b, s, pieces, mu, rtol, rec, nsub, prof)
    return phi0, iC, phiE, q0, st if uniform else STATUS_UNIFORM_EQUIVALENT


@njit
def lwt_floating(xi_b, xi_ins, em):
    """Floating bare tether without ions whose cathodic part emits em per unit length (an LWT),
    uniform, E_m > 0, in closed form. The anodic part from the far tip is the crossing family
    of the passive tether: phi0 = (1 - n^6)^(2/3), phi = 0 at X_B = n J(phi0/n^4) with
    i_B = 1 - n^3; beyond it i falls as i_B - em (xi - X_B) and must vanish at the bare end, so
    n solves 1 - n^3 = em (xi_b - X_B(n)) (bisection). When xi_b >= 4 + 1/em the solution is
    the plateau member (n = 0: phi0 = 1, i = 1 on [4, xi_b - 1/em]). The insulated part carries
    no current. Returns (integral of i over the bare part, phi0, phi_E)."""
    g0 = 1.0 - em * (xi_b - 4.0)
    if g0 <= 0.0:
        n = 0.0
        XB = xi_b - 1.0 / em
        phi0 = 1.0
    else:
        lo = 0.0
        hi = 1.0
        for _ in range(64):
            n = 0.5 * (lo + hi)
            phi0 = (1.0 - n ** 6) ** (2.0 / 3.0)
            XB = n * _J_fast(phi0 ** 0.25 / n) if n > 0.0 else 4.0
            if 1.0 - n ** 3 - em * (xi_b - XB) > 0.0:
                lo = n
            else:
                hi = n
            if hi - lo <= 1e-15:
                break
        n = 0.5 * (lo + hi)
        phi0 = (1.0 - n ** 6) ** (2.0 / 3.0)
        XB = n * _J_fast(phi0 ** 0.25 / n)
    iB = 1.0 - n ** 3
    Lc = xi_b - XB
    phib = (iB - 1.0) * Lc - 0.5 * em * Lc * Lc
    return XB - phi0 + 0.5 * iB * iB / em, phi0, phib - xi_ins
