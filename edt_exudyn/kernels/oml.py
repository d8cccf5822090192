"""Bare-tether OML electrical kernels: normalised shooting solver, fast table path,
segment-wise (curved tether) solver and the straight-tether Lorentz force.

physics.md, "Bare-tether electrical model (OML)" is the contract; Sanmartin et al. (1993),
Ahedo & Sanmartin (2002) for the equations. Every kernel works in SI or in the normalised
variables of physics.md:

    xi = x/L*,  i = I/(sigma |E_m| A),  phi = DeltaV/(|E_m| L*),

x measured from the far (bare) tip, xi = 0, towards the emitter end. One set of equations
covers every mode, written with s = sign(E_m) (s = +1 passive, s = -1 active):

    bare:       di/dxi = a (3/4) sqrt(phi)           phi > 0  (OML electrons)
                       = -a (3/4) mu_i sqrt(-phi)     phi < 0  (OML ions; mu_i = 0 ignores them)
                dphi/dxi = i - e                      (e = s for a straight tether)
    insulated:  di/dxi = 0,  dphi/dxi = i - e
    i(0) = 0,   phi_E = phi_C - r i_C + w / i_C       (emitter end, i_C > 0)

a = N0_k/N0_ref and e = E_k/|E_ref| are 1 and s on a straight tether; they carry the local
plasma density and motional field of segment k on a curved one. For s = -1 this is exactly
physics.md's active mode (dphi/dxi = i + 1, then the insulated segment, phi_E = phi_C + w/i_B,
plus an optional series resistor).

Current sign convention (all kernels): I(s) > 0 flows along +u_t, i.e. from the emitter end
towards the far tip inside the tether (electrons collected at the anodic far segment travel
to the emitter). The Lorentz force is then F = integral I u x B ds and
F . v_rel = -E_m integral I ds: a drag in passive mode (E_m > 0, I > 0), a thrust in active mode.

Shooting: the unknown is the tip bias phi0 = phi(0). The system is cooperative (di/dxi grows
with phi, dphi/dxi grows with i), so i and phi at the emitter grow monotonically with phi0 and
the emitter residual has a single sign change; it is bracketed by doubling and solved with
Brent's method. Integration is an adaptive Dormand-Prince 5(4) pair restarted at every piece
boundary (where a, e or the bare/insulated flag jump), with a tighter test on steps where phi
changes sign (the sqrt law switches there). When no emitting solution exists (W_e = 0 and the
emitter end would need i_C <= 0, e.g. |V_C| above the whole EMF, or a wrong-polarity tether)
the tether floats: i = 0 at both ends, electrons collected on the anodic part and ions on the
cathodic part; without ion collection that current is zero.

Near the short-circuit equilibrium (i, phi) = (1, 0) of a long passive tether shooting on phi0
cannot resolve the solution (the plateau family has phi0 = 1 exactly; its neighbours phi0 = 1 -+
1e-16); there closed forms from the first integrals take over (see "closed-form solutions").

Fast path (oml_fast): per hardware set, ln i_av, ln i_C and phi0 are tabulated on
(ln xi_b, a second normalised coordinate) and interpolated by C1 bicubic Hermite patches;
every cell is certified at build time and flagged cells, points off the tables and the kink
of active mode at phi0 = 0 go to exact 1-D roots on tabulated trajectories or to the solver.
electrical.build_block documents the tables and their bounds.
"""
import math

import numpy as np

from .jit import njit

# ---- solution status -------------------------------------------------------------------
STATUS_EMITTING = 0   # the emitter carries i_C > 0
STATUS_FLOATING = 1   # i = 0 at both ends (ion collection on): the emitter does not emit
STATUS_ZERO = 2       # zero current: fully cathodic without ions, or wrong polarity "zero"
STATUS_UNIFORM_EQUIVALENT = 3  # curved tether solved as the uniform one with mean values (see _segments_solve)

# ---- flat hardware / table block (float64) ---------------------------------------------
# The header describes one hardware set on one cross section; tables follow it.
H_MAGIC = 0         # BLOCK_MAGIC, guards against passing another array
H_LB = 1            # bare length L_b (m)
H_LINS = 2          # insulated length L_ins next to the emitter (m)
H_SIGMA_A = 3       # sigma A (S m)
H_KSTAR = 4         # L* = KSTAR (|E_m| / N0^2)^(1/3), KSTAR = (2A/p)^(2/3) (9 pi^2 m_e sigma^2 / (128 e^3))^(1/3)
H_VC = 5            # emitter drop V_C <= 0 (V)
H_R = 6             # series resistance R (ohm)
H_WE = 7            # supply power W_e (W)
H_MU = 8            # mu_i = sqrt(m_e/m_i) if ion collection is on, else 0
H_WRONG = 9         # wrong polarity (E_m < 0, W_e = 0): 0 = zero current, 1 = floating tether
H_RTOL = 10         # relative tolerance of the compiled fallback solver
H_T_POS = 11        # offset of the E_m > 0 table (-1: none, always use the solver)
H_T_NEG = 12        # offset of the E_m < 0 table (active mode, W_e > 0)
H_F_POS = 13        # offset of the E_m > 0 floating table (ions on, V_C < 0, W_e = 0)
H_F_NEG = 14        # offset of the E_m < 0 floating table (ions on, wrong polarity floating)
H_C_NEG = 15        # offset of the E_m < 0 cathodic-tip trajectory table (active, no ions)
H_S_NEG = 16        # offset of the E_m < 0 shooting-map table (active, no ions, anodic tip)
H_SIZE = 20
H_TABLE_SLOTS = (H_T_POS, H_T_NEG, H_F_POS, H_F_NEG, H_C_NEG, H_S_NEG)   # -1 when absent
BLOCK_MAGIC = 4242.0

# table header, at the table's offset o; node data, then cell flags, follow at o + T_HEAD
T_NX = 0            # nodes along X = ln(xi_b)
T_NY = 1            # nodes along Y (1: a 1-D table)
T_X0 = 2
T_DX = 3
T_Y0 = 4
T_DY = 5
T_YTYPE = 6         # meaning of Y, one of the Y_* below
T_HEAD = 8
# node (ix, iy), quantity q (T_NQ = 3), k in (f, df/dX, df/dY, d2f/dXdY):
#   o + T_HEAD + ((ix * ny + iy) * T_NQ + q) * 4 + k
# then one flag per cell (ix, iy) (iy = 0 for 1-D tables), 1.0 where the build-time check at
# the cell centre missed the tolerance (the cell then seeds the solver instead of answering):
#   o + T_HEAD + 4 T_NQ nx ny + ix * max(ny - 1, 1) + iy
# main tables:     q0 = ln i_av, q1 = ln i_C, q2 = phi0 (tip bias, the solver's seed)
# floating tables: q0 = ln |i_av|, q1 = ln |phi_thr|, q2 = phi0; phi_thr = emitter-end bias of
#                  the floating tether (negative for E_m > 0: emission needs phi_C < phi_thr)
T_NQ = 3
Y_NONE = 0          # 1-D in xi_b (V_C = 0 and W_e = 0, so phi_C = w = 0; r is proportional to xi_b)
Y_THRESHOLD = 1     # Y = ln(-ln(1 - q)), q = phi_C/phi_thr in [0, 1) (W_e = 0): ln q for small q, and
                    # ln ln(1/(1 - q)) towards the no-emission threshold q = 1, both power laws in q
Y_LOG_E = 2         # Y = ln |E_m| (E_m in V/m; W_e > 0, no threshold)
# cathodic-tip trajectory table (1-D, X = ln l): the active-mode solution that starts at
# (i, phi) = (0, 0), at bare length l: q0 = ln i, q1 = ln phi, q2 = ln integral_0^l i
Y_SQRT_TIP = 3      # shooting-map table: X = ln xi_b, Y = P = sqrt(phi0/xi_b) (active, anodic tip);
                    # q0 = ln i_C, q1 = ln phi_b (bare end), q2 = ln integral of i over the bare part

_BIG = 1e12         # |phi| or |i| beyond this: the residual's sign is settled, stop integrating
_MAX_STEPS = 200000
_KINK_LO = -0.1        # active mode: tip biases phi0/xi_b in [_KINK_LO, _KINK_HI) use the 1-D paths
_KINK_HI = 1.0         # (the (X, ln E) table errs up to ~3e-3 there, from the phi0^(3/2) onset of tip collection)
_CROSS_FACTOR = 100.0  # tolerance tightening on steps where phi changes sign
_IFLOOR = 0.01          # error floor of i relative to the bias scale (see _bare_piece)

# Dormand-Prince 5(4) coefficients (Dormand & Prince 1980; Hairer, Norsett & Wanner I, II.5)
_C2, _C3, _C4, _C5 = 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0
_A21 = 1.0 / 5.0
_A31, _A32 = 3.0 / 40.0, 9.0 / 40.0
_A41, _A42, _A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
_A51, _A52, _A53, _A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
_A61, _A62, _A63, _A64, _A65 = 9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0
_B1, _B3, _B4, _B5, _B6 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
_E1, _E3, _E4, _E5, _E6, _E7 = (71.0 / 57600.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0,
                                22.0 / 525.0, -1.0 / 40.0)


@njit
def _collect(phi, a, mu):
    """di/dxi on a bare piece: OML electron (phi > 0) or ion (phi < 0) collection."""
    if phi > 0.0:
        return 0.75 * a * math.sqrt(phi)
    if phi < 0.0:
        return -0.75 * a * mu * math.sqrt(-phi)
    return 0.0


@njit
def _bare_piece(i, phi, q0, q1, length, a, e, mu, rtol, h, mi, mphi):
    """Integrate a bare piece of normalised length ``length`` (adaptive DOPRI5).

    q0 += integral of i, q1 += integral of i * x_local (x_local from the piece's tip side).
    mi, mphi: running maxima of |i|, |phi| that set the error scale (phi crosses zero).
    Returns (i, phi, q0, q1, h_next, mi, mphi).
    """
    x = 0.0
    k1i = _collect(phi, a, mu)
    k1p = i - e
    nsteps = 0
    hprop = h                      # proposed step; the last step of a piece is clipped, not hprop
    while x < length:
        last = False
        h = hprop
        if h >= length - x:
            h = length - x
            last = True
        # stages (i, phi); the quadratures use the stage values of i
        i2 = i + h * _A21 * k1i
        p2 = phi + h * _A21 * k1p
        k2i = _collect(p2, a, mu)
        k2p = i2 - e
        i3 = i + h * (_A31 * k1i + _A32 * k2i)
        p3 = phi + h * (_A31 * k1p + _A32 * k2p)
        k3i = _collect(p3, a, mu)
        k3p = i3 - e
        i4 = i + h * (_A41 * k1i + _A42 * k2i + _A43 * k3i)
        p4 = phi + h * (_A41 * k1p + _A42 * k2p + _A43 * k3p)
        k4i = _collect(p4, a, mu)
        k4p = i4 - e
        i5 = i + h * (_A51 * k1i + _A52 * k2i + _A53 * k3i + _A54 * k4i)
        p5 = phi + h * (_A51 * k1p + _A52 * k2p + _A53 * k3p + _A54 * k4p)
        k5i = _collect(p5, a, mu)
        k5p = i5 - e
        i6 = i + h * (_A61 * k1i + _A62 * k2i + _A63 * k3i + _A64 * k4i + _A65 * k5i)
        p6 = phi + h * (_A61 * k1p + _A62 * k2p + _A63 * k3p + _A64 * k4p + _A65 * k5p)
        k6i = _collect(p6, a, mu)
        k6p = i6 - e
        inew = i + h * (_B1 * k1i + _B3 * k3i + _B4 * k4i + _B5 * k5i + _B6 * k6i)
        pnew = phi + h * (_B1 * k1p + _B3 * k3p + _B4 * k4p + _B5 * k5p + _B6 * k6p)
        k7i = _collect(pnew, a, mu)
        k7p = inew - e
        erri = h * (_E1 * k1i + _E3 * k3i + _E4 * k4i + _E5 * k5i + _E6 * k6i + _E7 * k7i)
        errp = h * (_E1 * k1p + _E3 * k3p + _E4 * k4p + _E5 * k5p + _E6 * k6p + _E7 * k7p)
        # i starts from 0 with an (x - x0)^1.5 law wherever collection sets in: a purely relative
        # test on i would shrink the step without bound there, so i shares the bias scale
        sp = 1e-300 + rtol * max(mphi, abs(phi), abs(pnew))
        si = max(1e-300 + rtol * max(mi, abs(i), abs(inew)), _IFLOOR * sp)
        err = max(abs(erri) / si, abs(errp) / sp)
        if (phi > 0.0) != (pnew > 0.0):
            # the collection law switches (sqrt) inside the step: the embedded estimate is as
            # poor as the solution there, so a crossing step must meet a tighter tolerance
            err *= _CROSS_FACTOR
        nsteps += 1
        if err <= 1.0 or h <= 1e-13 * length or nsteps > _MAX_STEPS:
            # accepted: 5th-order quadratures of i and i * x_local on the stage abscissae
            # (for an ODE y' = g(x) DOPRI5's b-weights are a 5th-order quadrature rule)
            q0 += h * (_B1 * i + _B3 * i3 + _B4 * i4 + _B5 * i5 + _B6 * i6)
            q1 += h * (_B1 * i * x + _B3 * i3 * (x + _C3 * h) + _B4 * i4 * (x + _C4 * h)
                       + _B5 * i5 * (x + _C5 * h) + _B6 * i6 * (x + h))
            x = length if last else x + h
            i = inew
            phi = pnew
            k1i = k7i
            k1p = k7p
            mi = max(mi, abs(i))
            mphi = max(mphi, abs(phi))
            if abs(phi) > _BIG or abs(i) > _BIG:
                break
            fac = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** -0.2))
            hprop = max(hprop, h * fac) if last else h * fac
        else:
            hprop = h * max(0.2, 0.9 * err ** -0.2)
    return i, phi, q0, q1, hprop, mi, mphi


@njit
def _integrate(phi0, plen, pa, pe, pbare, mu, rtol, rec, nsub, prof):
    """Integrate from the far tip (xi = 0) through pieces 0..n-1 (tip first).

    rec (n, 2) if rec.shape[0] == n: per piece (integral of i, integral of i * x_local).
    prof ((n nsub + 1), 3) if prof.shape[0] > 0: (xi, i, phi) at nsub equal sub-steps per piece.
    Returns (i_C, phi_E, integral of i over the whole length).
    """
    n = plen.shape[0]
    i = 0.0
    phi = phi0
    q0 = 0.0
    mi = 0.0
    mphi = abs(phi0)
    h = min(0.25, plen[0]) if plen[0] > 0.0 else 0.25
    xi = 0.0
    want_rec = rec.shape[0] == n
    want_prof = prof.shape[0] > 0
    if want_prof:
        prof[0, 0] = 0.0
        prof[0, 1] = 0.0
        prof[0, 2] = phi0
    row = 1
    blown = False
    for k in range(n):
        sub = plen[k] / nsub
        pq0 = 0.0
        pq1 = 0.0
        for j in range(nsub):
            if blown:
                pass
            elif pbare[k] > 0.0 and sub > 0.0:
                a0 = 0.0
                a1 = 0.0
                i, phi, a0, a1, h, mi, mphi = _bare_piece(i, phi, a0, a1, sub, pa[k], pe[k], mu, rtol, h, mi, mphi)
                pq0 += a0
                pq1 += a1 + j * sub * a0
                if abs(phi) > _BIG or abs(i) > _BIG:
                    blown = True
            else:
                # insulated: i constant, phi linear
                pq0 += i * sub
                pq1 += i * sub * (j * sub + 0.5 * sub)
                phi += (i - pe[k]) * sub
            xi += sub
            if want_prof:
                prof[row, 0] = xi
                prof[row, 1] = i
                prof[row, 2] = phi
                row += 1
        q0 += pq0
        if want_rec:
            rec[k, 0] = pq0
            rec[k, 1] = pq1
    return i, phi, q0


@njit
def _residual(kind, phi0, plen, pa, pe, pbare, mu, rtol, phi_C, r, w, empty2, empty3):
    """Emitter-end residual, increasing in phi0.

    kind 0 (w = 0):  phi_E + r i_C - phi_C
    kind 1 (w > 0):  max(i_C, 0) (phi_E + r i_C - phi_C) - w   (same sign as kind 0 minus w/i_C
                     where i_C > 0, and -w < 0 where i_C <= 0: the supply voltage W_e/I is infinite)
    kind 2:          i_C  (floating tether, i = 0 at the emitter end)
    """
    iC, phiE, q0 = _integrate(phi0, plen, pa, pe, pbare, mu, rtol, empty2, 1, empty3)
    if kind == 0:
        return phiE + r * iC - phi_C
    if kind == 1:
        return max(iC, 0.0) * (phiE + r * iC - phi_C) - w
    return iC


@njit
def _bracket(kind, x0, d, plen, pa, pe, pbare, mu, rtol, phi_C, r, w, e2, e3, grow=2.0):
    """Find a < b with f(a) <= 0 <= f(b) by steps growing by ``grow`` from [x0 - d, x0 + d]."""
    a = x0 - d
    b = x0 + d
    fa = _residual(kind, a, plen, pa, pe, pbare, mu, rtol, phi_C, r, w, e2, e3)
    fb = _residual(kind, b, plen, pa, pe, pbare, mu, rtol, phi_C, r, w, e2, e3)
    for _ in range(200):
        if fa > 0.0:
            b, fb = a, fa
            d *= grow
            a = b - d
            fa = _residual(kind, a, plen, pa, pe, pbare, mu, rtol, phi_C, r, w, e2, e3)
        elif fb < 0.0:
            a, fa = b, fb
            d *= grow
            b = a + d
            fb = _residual(kind, b, plen, pa, pe, pbare, mu, rtol, phi_C, r, w, e2, e3)
        else:
            break
    return a, fa, b, fb


@njit
def _brent(kind, xpre, fpre, xcur, fcur, xtol, plen, pa, pe, pbare, mu, rtol, phi_C, r, w, e2, e3):
    """Brent's method on the bracket [xpre, xcur] (a port of scipy's brentq, Brent 1973).

    Returns the bracket end with the smaller |f|: the residual may jump (at phi0 = 1 when
    phi_C = r = w = 0 and xi_t > 4), and this keeps the answer on the emitting side."""
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    xblk = 0.0
    fblk = 0.0
    spre = 0.0
    scur = 0.0
    for _ in range(300):
        if fpre != 0.0 and fcur != 0.0 and ((fpre < 0.0) != (fcur < 0.0)):
            xblk = xpre
            fblk = fpre
            spre = xcur - xpre
            scur = spre
        if abs(fblk) < abs(fcur):
            xpre = xcur
            xcur = xblk
            xblk = xpre
            fpre = fcur
            fcur = fblk
            fblk = fpre
        delta = 0.5 * (xtol + 4.0e-16 * abs(xcur))
        sbis = 0.5 * (xblk - xcur)
        if fcur == 0.0 or abs(sbis) < delta:
            break
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre = scur
                scur = stry
            else:
                spre = sbis
                scur = sbis
        else:
            spre = sbis
            scur = sbis
        xpre = xcur
        fpre = fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0.0 else -delta
        fcur = _residual(kind, xcur, plen, pa, pe, pbare, mu, rtol, phi_C, r, w, e2, e3)
    return xcur


@njit
def solve_pieces(plen, pa, pe, pbare, phi_C, r, w, mu, rtol, guess, seed_width=0.02):
    """Normalised OML boundary-value problem on pieces ordered from the far tip.

    plen (n,) normalised lengths; pa (n,) N0_k/N0_ref; pe (n,) E_k/|E_ref|; pbare (n,) 1 bare,
    0 insulated; phi_C, r, w as in physics.md; mu = mu_i (0: no ions); rtol of the integrator;
    guess: tip bias to start the bracket from (NaN: none), with relative half-width seed_width
    (0.02 for table neighbours and interpolated seeds; ~1e-5 for the previous time step).
    Returns (phi0, i_C, phi_E, integral of i dxi, status).
    """
    e2 = np.empty((0, 2))
    e3 = np.empty((0, 3))
    emf = 0.0
    for k in range(plen.shape[0]):
        emf += pe[k] * plen[k]
    scale = abs(emf) + abs(phi_C) + 1e-300
    kind = 1 if w > 0.0 else 0
    grow = 2.0
    if guess == guess:
        x0 = guess
        d = seed_width * (abs(guess) + 0.05 * min(scale, 1.0))
        grow = 2.0 if seed_width >= 0.01 else 8.0
    else:
        # short-tether estimate: phi0 = phi_C + emf when little current flows; <= 1 in passive
        x0 = min(phi_C + emf, 1.0) if emf > 0.0 else phi_C + emf
        d = 0.25 * min(scale, 1.0)
    # the tip bias to far better than the integration (i ~ phi0^1.5 near the threshold)
    xtol = max(1e-15, 1e-3 * rtol) * scale
    a, fa, b, fb = _bracket(kind, x0, d, plen, pa, pe, pbare, mu, rtol, phi_C, r, w, e2, e3, grow)
    phi0 = _brent(kind, a, fa, b, fb, xtol, plen, pa, pe, pbare, mu, rtol, phi_C, r, w, e2, e3)
    iC, phiE, q0 = _integrate(phi0, plen, pa, pe, pbare, mu, rtol, e2, 1, e3)
    if w > 0.0 or iC > 0.0:
        return phi0, iC, phiE, q0, STATUS_EMITTING
    if mu == 0.0:
        # no ions: i = 0 on a tether that is nowhere anodic; the profile with phi_E = phi_C
        return phi0, 0.0, phiE, 0.0, STATUS_ZERO
    # the emitter would have to absorb current: the tether floats, i_C = 0
    phi0, phiE, q0 = solve_floating(plen, pa, pe, pbare, mu, rtol, phi0)
    return phi0, 0.0, phiE, q0, STATUS_FLOATING


@njit
def solve_floating(plen, pa, pe, pbare, mu, rtol, lo):
    """Floating tether (mu > 0): tip bias with i = 0 at the emitter end as well.
    lo: a tip bias with i_C <= 0 (NaN: none). Returns (phi0, phi_E, integral of i dxi)."""
    e2 = np.empty((0, 2))
    e3 = np.empty((0, 3))
    scale = 0.0
    for k in range(plen.shape[0]):
        scale += abs(pe[k]) * plen[k]
    d = 0.1 * min(scale, 1.0) + 1e-12
    x0 = lo + d if lo == lo else 0.0
    a, fa, b, fb = _bracket(2, x0, d, plen, pa, pe, pbare, mu, rtol, 0.0, 0.0, 0.0, e2, e3)
    phi0 = _brent(2, a, fa, b, fb, 1e-15 * scale, plen, pa, pe, pbare, mu, rtol, 0.0, 0.0, 0.0, e2, e3)
    iC, phiE, q0 = _integrate(phi0, plen, pa, pe, pbare, mu, rtol, e2, 1, e3)
    return phi0, phiE, q0


@njit
def straight_pieces(xi_b, xi_ins, s):
    """Piece arrays (plen, pa, pe, pbare) of a straight tether: bare, then insulated."""
    n = 2 if xi_ins > 0.0 else 1
    plen = np.empty(n)
    pa = np.ones(n)
    pe = np.full(n, s)
    pbare = np.zeros(n)
    plen[0] = xi_b
    pbare[0] = 1.0
    if n == 2:
        plen[1] = xi_ins
    return plen, pa, pe, pbare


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
        if h > y:
            hi = v
        else:
            lo = v
        vn = v - (h - y) / dh
        if not (lo < vn < hi):
            vn = 0.5 * (lo + hi)
        if abs(vn - v) <= 1e-15 * (1.0 + v):
            v = vn
            break
        v = vn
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
        if f > y:
            hi = Z
        else:
            lo = Z
        Zn = Z - (f - y) / df
        if not (lo < Zn < hi):
            Zn = 0.5 * (lo + hi)
        if abs(Zn - Z) <= 1e-15 * (1.0 + Z):
            return Zn
        Z = Zn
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
        x = (a * fb - b * fa) / (fb - fa)
        f = _small_fn(which, x, xi_b, xi_ins, phi_C, r, w, mu)
        if f == 0.0 or abs(x - xl) <= 1e-15 * abs(x):
            break
        if (f > 0.0) == (fb > 0.0):
            b, fb = x, f
            if side == 1:
                fa *= 0.5
            side = 1
        else:
            a, fa = x, f
            if side == -1:
                fb *= 0.5
            side = -1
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
def _special_integrate(kind, p1, p2, xi_b, mu, plen, rec, nsub, prof):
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
    n = plen.shape[0]
    want_rec = rec.shape[0] == n
    want_prof = prof.shape[0] > 0
    if want_prof:
        prof[0, 0] = 0.0
        prof[0, 1] = 0.0
        prof[0, 2] = _special_state(0.0, kind, p1, p2, xi_b, iC, phib, mu)[1]
    row = 1
    xa = 0.0
    q0 = 0.0
    for kk in range(n):
        xb = xa + plen[kk]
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
                x = xa + (j + 1) * plen[kk] / nsub
                iv, pv = _special_state(x, kind, p1, p2, xi_b, iC, phib, mu)
                prof[row, 0] = x
                prof[row, 1] = iv
                prof[row, 2] = pv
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
    plen, pa, pe, pbare = straight_pieces(xi_b, xi_ins, s)
    phi0, iC, phiE, q0, status = solve_pieces(plen, pa, pe, pbare, phi_C, r, w, mu, rtol, guess)
    return phi0, iC, phiE, q0, status, SPECIAL_NONE, 0.0, 0.0


@njit
def record_uniform(phi0, kind, p1, p2, xi_b, s, plen, pbare, mu, rtol, rec, nsub, prof):
    """_integrate on any partition of a uniform straight tether, closed-form solutions included."""
    if kind != SPECIAL_NONE:
        return _special_integrate(kind, p1, p2, xi_b, mu, plen, rec, nsub, prof)
    return _integrate(phi0, plen, np.ones(plen.shape[0]), np.full(plen.shape[0], s), pbare, mu, rtol,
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
    plen, pa, pe, pbare = straight_pieces(xi_b, xi_ins, s)
    if s < 0.0 and w == 0.0 and (wrong_floating == 0.0 or mu == 0.0):
        phi0 = phi_C + s * (xi_b + xi_ins)
        return oml_profile(phi0, plen, pa, pe, pbare, mu, rtol, nsub, True), 0.0, 0.0, phi0, phi_C, STATUS_ZERO
    phi0, iC, phiE, q0, status, kind, p1, p2 = solve_uniform(xi_b, xi_ins, s, phi_C, r, w, mu, rtol, math.nan)
    if status == STATUS_ZERO:
        prof = oml_profile(phi0, plen, pa, pe, pbare, mu, rtol, nsub, True)
    else:
        prof = np.empty((plen.shape[0] * nsub + 1, 3))
        record_uniform(phi0, kind, p1, p2, xi_b, s, plen, pbare, mu, rtol, np.empty((0, 2)), nsub, prof)
    return prof, q0 / (xi_b + xi_ins), iC, phi0, phiE, status


@njit
def oml_profile(phi0, plen, pa, pe, pbare, mu, rtol, nsub, zero_current):
    """(xi, i, phi) at nsub points per piece for a solved tip bias phi0, shape (n nsub + 1, 3).
    zero_current: the status is STATUS_ZERO, i = 0 everywhere (no integration)."""
    n = plen.shape[0]
    prof = np.empty((n * nsub + 1, 3))
    if zero_current:
        prof[0, 0] = 0.0
        prof[0, 1] = 0.0
        prof[0, 2] = phi0
        xi = 0.0
        phi = phi0
        row = 1
        for k in range(n):
            for j in range(nsub):
                xi += plen[k] / nsub
                phi -= pe[k] * plen[k] / nsub
                prof[row, 0] = xi
                prof[row, 1] = 0.0
                prof[row, 2] = phi
                row += 1
        return prof
    _integrate(phi0, plen, pa, pe, pbare, mu, rtol, np.empty((0, 2)), nsub, prof)
    return prof


# ---- normalised parameters of a hardware block --------------------------------------------
@njit
def normalised_parameters(Em, N0, blk):
    """(L* m, xi_b, xi_ins, s, phi_C, r, w) of the hardware in ``blk`` at E_m (V/m), N0 (m^-3)."""
    absE = abs(Em)
    Lstar = blk[H_KSTAR] * (absE / (N0 * N0)) ** (1.0 / 3.0)
    sA = blk[H_SIGMA_A]
    s = 1.0 if Em > 0.0 else -1.0
    return (Lstar, blk[H_LB] / Lstar, blk[H_LINS] / Lstar, s, blk[H_VC] / (absE * Lstar),
            blk[H_R] * sA / Lstar, blk[H_WE] / (absE * absE * sA * Lstar))


# ---- tables --------------------------------------------------------------------------------
@njit
def _table_eval(blk, o, X, Y):
    """C1 bicubic Hermite interpolation of the three quantities of the table at offset o.
    Returns (q0, q1, q2, inside, flagged); NaN nodes (failed or non-positive values) propagate."""
    nx = int(blk[o + T_NX])
    ny = int(blk[o + T_NY])
    tx = (X - blk[o + T_X0]) / blk[o + T_DX]
    if not (tx >= 0.0 and tx <= nx - 1):
        return 0.0, 0.0, 0.0, False, False
    ix = min(int(tx), nx - 2)
    u = tx - ix
    hx0 = (2.0 * u - 3.0) * u * u + 1.0
    hx1 = (3.0 - 2.0 * u) * u * u
    gx0 = ((u - 2.0) * u + 1.0) * u * blk[o + T_DX]
    gx1 = (u - 1.0) * u * u * blk[o + T_DX]
    base = o + T_HEAD
    flags = base + 4 * T_NQ * nx * ny
    if ny == 1:
        p0 = base + ix * 4 * T_NQ
        p1 = p0 + 4 * T_NQ
        v0 = hx0 * blk[p0] + gx0 * blk[p0 + 1] + hx1 * blk[p1] + gx1 * blk[p1 + 1]
        v1 = hx0 * blk[p0 + 4] + gx0 * blk[p0 + 5] + hx1 * blk[p1 + 4] + gx1 * blk[p1 + 5]
        v2 = hx0 * blk[p0 + 8] + gx0 * blk[p0 + 9] + hx1 * blk[p1 + 8] + gx1 * blk[p1 + 9]
        return v0, v1, v2, True, blk[flags + ix] != 0.0
    ty = (Y - blk[o + T_Y0]) / blk[o + T_DY]
    if not (ty >= 0.0 and ty <= ny - 1):
        return 0.0, 0.0, 0.0, False, False
    iy = min(int(ty), ny - 2)
    v = ty - iy
    hy0 = (2.0 * v - 3.0) * v * v + 1.0
    hy1 = (3.0 - 2.0 * v) * v * v
    gy0 = ((v - 2.0) * v + 1.0) * v * blk[o + T_DY]
    gy1 = (v - 1.0) * v * v * blk[o + T_DY]
    v0 = 0.0
    v1 = 0.0
    v2 = 0.0
    for cx in range(2):
        hx = hx0 if cx == 0 else hx1
        gx = gx0 if cx == 0 else gx1
        for cy in range(2):
            hy = hy0 if cy == 0 else hy1
            gy = gy0 if cy == 0 else gy1
            w0 = hx * hy
            w1 = gx * hy
            w2 = hx * gy
            w3 = gx * gy
            p = base + ((ix + cx) * ny + iy + cy) * 4 * T_NQ
            v0 += w0 * blk[p] + w1 * blk[p + 1] + w2 * blk[p + 2] + w3 * blk[p + 3]
            v1 += w0 * blk[p + 4] + w1 * blk[p + 5] + w2 * blk[p + 6] + w3 * blk[p + 7]
            v2 += w0 * blk[p + 8] + w1 * blk[p + 9] + w2 * blk[p + 10] + w3 * blk[p + 11]
    return v0, v1, v2, True, blk[flags + ix * (ny - 1) + iy] != 0.0


@njit
def table_values(blk, o, X, Y, out):
    """Interpolated quantities of the table at offset o at points (X, Y) into out (m, 3),
    NaN outside; cell flags are ignored (the build certifies the cells with it)."""
    for k in range(X.shape[0]):
        v0, v1, v2, ok, flagged = _table_eval(blk, o, X[k], Y[k])
        out[k, 0] = v0 if ok else math.nan
        out[k, 1] = v1 if ok else math.nan
        out[k, 2] = v2 if ok else math.nan


@njit
def tabulate_trajectory(ls, s, rtol, out):
    """(ln i, ln phi, ln integral of i) at bare lengths ls (increasing) along the uniform-tether
    trajectory that leaves (i, phi) = (0, 0) with dphi/dxi = i - s (s = -1: active mode)."""
    n = ls.shape[0]
    plen = np.empty(n)
    plen[0] = ls[0]
    for k in range(1, n):
        plen[k] = ls[k] - ls[k - 1]
    rec = np.empty((n, 2))
    prof = np.empty((n + 1, 3))
    _integrate(0.0, plen, np.ones(n), np.full(n, s), np.ones(n), 0.0, rtol, rec, 1, prof)
    q = 0.0
    for k in range(n):
        q += rec[k, 0]
        out[k, 0] = math.log(prof[k + 1, 1])
        out[k, 1] = math.log(prof[k + 1, 2])
        out[k, 2] = math.log(q)


@njit
def _cathodic_tip(blk, o, z, xi_ins, phi_C, r, w):
    """Emitter residual of the active solution whose collecting part has length l = exp(z),
    from the trajectory table at offset o, in log form: ln(i_C T) - ln w with
    T = phi_b + (i_C + 1) xi_ins + r i_C - phi_C > 0 (so the sign is that of _residual, kind 1),
    nearly linear in z. Returns (H, ln i_C, ln integral of i over the bare part, ok)."""
    v0, v1, v2, ok, flagged = _table_eval(blk, o, z, 0.0)
    if not ok or flagged:
        return 0.0, 0.0, 0.0, False
    iC = math.exp(v0)
    T = math.exp(v1) + (iC + 1.0) * xi_ins + r * iC - phi_C
    return v0 + math.log(T) - math.log(w), v0, v2, True


@njit
def _active_cathodic(blk, X, xi_b, xi_ins, phi_C, r, w, guess):
    """Active mode without ions when the tip is cathodic (phi0 <= 0): the first -phi0 of the
    tether carries no current and collects nothing, so the rest is the (0, 0) trajectory at
    length l = xi_b + phi0, and the emitter condition is a 1-D root in z = ln l (Illinois),
    bracketed around the tip bias ``guess`` when it is given (NaN: none).
    Returns (i_av, i_C, done): done = False when phi0 > 0 or l leaves the table."""
    o = int(blk[H_C_NEG])
    if o < 0:
        return 0.0, 0.0, False
    z_lo = blk[o + T_X0]
    zb = X
    hb, lb, qb, ok = _cathodic_tip(blk, o, zb, xi_ins, phi_C, r, w)
    if not ok or hb <= 0.0:
        return 0.0, 0.0, False          # the root has phi0 >= 0 (or xi_b is off the table)
    za = z_lo
    if guess == guess and xi_b + guess > 0.0:
        zg = math.log(xi_b + guess)
        d = 0.02
        za = max(zg - d, z_lo)
        if zg + d < zb:
            h, lc, qc, ok = _cathodic_tip(blk, o, zg + d, xi_ins, phi_C, r, w)
            if ok and h > 0.0:
                zb, hb = zg + d, h
    ha, la, qa, ok = _cathodic_tip(blk, o, za, xi_ins, phi_C, r, w)
    if ok and ha >= 0.0 and za > z_lo:
        za = z_lo                        # the guess was too high: full bracket
        ha, la, qa, ok = _cathodic_tip(blk, o, za, xi_ins, phi_C, r, w)
    if not ok or ha >= 0.0:
        return 0.0, 0.0, False          # l below the table
    side = 0
    z = zb
    lc = lb
    qc = qb
    for _ in range(60):
        zlast = z
        z = (za * hb - zb * ha) / (hb - ha)
        h, lc, qc, ok = _cathodic_tip(blk, o, z, xi_ins, phi_C, r, w)
        if abs(z - zlast) < 1e-11 or h == 0.0:
            break
        if (h > 0.0) == (hb > 0.0):
            zb, hb = z, h
            if side == 1:
                ha *= 0.5
            side = 1
        else:
            za, ha = z, h
            if side == -1:
                hb *= 0.5
            side = -1
    iC = math.exp(lc)
    return (math.exp(qc) + iC * xi_ins) / (xi_b + xi_ins), iC, True


@njit
def tabulate_shooting(xs, Ps, s, rtol, out):
    """Shooting map of a uniform bare tether: (ln i_C, ln phi_b, ln integral of i) at bare length
    exp(xs) for tip bias phi0 = Ps^2 exp(xs), into out (nx, nP, 3); NaN where a value is <= 0."""
    e2 = np.empty((0, 2))
    e3 = np.empty((0, 3))
    plen = np.empty(1)
    one = np.ones(1)
    ss = np.full(1, s)
    for ix in range(xs.shape[0]):
        xi_b = math.exp(xs[ix])
        plen[0] = xi_b
        for ip in range(Ps.shape[0]):
            iC, phib, q = _integrate(Ps[ip] ** 2 * xi_b, plen, one, ss, one, 0.0, rtol, e2, 1, e3)
            out[ix, ip, 0] = math.log(iC) if iC > 0.0 else math.nan
            out[ix, ip, 1] = math.log(phib) if phib > 0.0 else math.nan
            out[ix, ip, 2] = math.log(q) if q > 0.0 else math.nan


@njit
def _shooting_residual(blk, o, X, P, xi_ins, phi_C, r, w):
    """_cathodic_tip's log residual on the shooting-map table. Returns (H, ln i_C, ln q, ok)."""
    v0, v1, v2, ok, flagged = _table_eval(blk, o, X, P)
    if not ok or flagged or not (v0 == v0 and v1 == v1 and v2 == v2):
        return 0.0, 0.0, 0.0, False
    iC = math.exp(v0)
    T = math.exp(v1) + (iC + 1.0) * xi_ins + r * iC - phi_C
    return v0 + math.log(T) - math.log(w), v0, v2, True


@njit
def _active_anodic(blk, X, xi_b, xi_ins, phi_C, r, w, guess):
    """Active mode without ions, anodic tip (phi0 >= 0): the emitter condition as a 1-D root in
    P = sqrt(phi0/xi_b) on the shooting-map table (Illinois), bracketed around ``guess`` (tip
    bias, NaN: none). Smooth in P where the (X, ln E) table has the phi0^(3/2) kink.
    Returns (i_av, i_C, done): done = False when the root leaves the table."""
    o = int(blk[H_S_NEG])
    if o < 0:
        return 0.0, 0.0, False
    Pmax = blk[o + T_Y0] + (blk[o + T_NY] - 1.0) * blk[o + T_DY]
    Pa = 0.0
    Pb = Pmax
    if guess == guess and guess > 0.0:
        Pg = math.sqrt(guess / xi_b)
        Pa = max(Pg - 0.03, 0.0)
        Pb = min(Pg + 0.03, Pmax)
    ha, la, qa, oka = _shooting_residual(blk, o, X, Pa, xi_ins, phi_C, r, w)
    hb, lb, qb, okb = _shooting_residual(blk, o, X, Pb, xi_ins, phi_C, r, w)
    if oka and okb and not (ha <= 0.0 and hb > 0.0):
        Pa, Pb = 0.0, Pmax                # the guess missed: full bracket
        ha, la, qa, oka = _shooting_residual(blk, o, X, Pa, xi_ins, phi_C, r, w)
        hb, lb, qb, okb = _shooting_residual(blk, o, X, Pb, xi_ins, phi_C, r, w)
    if not (oka and okb and ha <= 0.0 and hb > 0.0):
        return 0.0, 0.0, False
    side = 0
    P = Pa
    lc = la
    qc = qa
    for _ in range(60):
        Plast = P
        P = (Pa * hb - Pb * ha) / (hb - ha)
        h, lc, qc, ok = _shooting_residual(blk, o, X, P, xi_ins, phi_C, r, w)
        if not ok:
            return 0.0, 0.0, False
        if abs(P - Plast) < 1e-12 or h == 0.0:
            break
        if (h > 0.0) == (hb > 0.0):
            Pb, hb = P, h
            if side == 1:
                ha *= 0.5
            side = 1
        else:
            Pa, ha = P, h
            if side == -1:
                hb *= 0.5
            side = -1
    iC = math.exp(lc)
    return (math.exp(qc) + iC * xi_ins) / (xi_b + xi_ins), iC, True


@njit
def oml_fast(Em, N0, blk):
    """Fast straight-tether OML solution for the hardware block ``blk`` (see electrical.build_block).

    Em: motional field along u_t (V/m); N0: electron density (m^-3).
    Returns (i_av, i_C, phi_C, xi_t, Lstar_m): i_av over bare + insulated length and i_C at
    the emitter, both normalised with sigma |E_m| A and signed with I along +u_t (so
    I_av = i_av sigma |E_m| A in A); phi_C = V_C/(|E_m| L*); xi_t = L_b/L*.
    Interpolates the block's tables where the point lies inside them. Active mode without
    ions near the kink at phi0 = 0 (or in a flagged cell) solves a 1-D root on the tabulated
    cathodic-tip trajectory or anodic-tip shooting map (exact to ~1e-7). Elsewhere in a
    flagged cell the compiled solver runs, seeded with the interpolated tip bias; off the
    tables it runs unseeded. Both are slower, never less accurate.
    E_m = 0 or N0 <= 0: zero current (there is no normalisation at E_m = 0; with a supply
    this measure-zero case is approximated by zero).
    """
    if not (Em != 0.0 and N0 > 0.0):
        return 0.0, 0.0, 0.0, 0.0, math.inf
    Lstar, xi_b, xi_ins, s, phi_C, r, w = normalised_parameters(Em, N0, blk)
    mu = blk[H_MU]
    if s < 0.0 and w == 0.0 and (blk[H_WRONG] == 0.0 or mu == 0.0):
        return 0.0, 0.0, phi_C, xi_b, Lstar
    X = math.log(xi_b)
    guess = math.nan
    if w == 0.0 and s < 0.0:
        o = int(blk[H_F_NEG])
        if o >= 0:
            v0, v1, v2, ok, flagged = _table_eval(blk, o, X, 0.0)
            if ok and not flagged and v0 == v0:
                return -math.exp(v0), 0.0, phi_C, xi_b, Lstar
    else:
        Y = 0.0
        o = int(blk[H_T_POS]) if s > 0.0 else int(blk[H_T_NEG])
        if w > 0.0:
            Y = math.log(abs(Em))
        elif phi_C != 0.0:
            # no-emission threshold phi_thr: exact without ions, from the floating table with ions
            i_float = 0.0
            if mu == 0.0:
                phi_thr = -(xi_b + xi_ins)
            else:
                phi_thr = math.nan
                of = int(blk[H_F_POS])
                if of >= 0:
                    v0, v1, v2, ok, flagged = _table_eval(blk, of, X, 0.0)
                    if ok and not flagged:
                        phi_thr = -math.exp(v1)
                        i_float = math.exp(v0)
            if phi_thr == phi_thr:
                q = phi_C / phi_thr
                if q >= 1.0:
                    return i_float, 0.0, phi_C, xi_b, Lstar
                Y = math.log(-math.log1p(-q))
            else:
                o = -1
        active = s < 0.0 and w > 0.0
        if o >= 0:
            v0, v1, v2, ok, flagged = _table_eval(blk, o, X, Y)
            # active mode: the (X, ln E) table is trusted only away from the kink at phi0 = 0
            near_kink = active and ok and _KINK_LO * xi_b <= v2 < _KINK_HI * xi_b
            if ok and not flagged and not near_kink and v0 == v0 and v1 == v1:
                return math.exp(v0), math.exp(v1), phi_C, xi_b, Lstar
            if ok and v2 == v2:
                guess = v2
        if active and mu == 0.0:
            # flagged cells straddle the kink at phi0 = 0: its cathodic side is one trajectory,
            # its anodic side a smooth shooting map; both give the emitter condition as a 1-D root
            i_av, iC, done = _active_cathodic(blk, X, xi_b, xi_ins, phi_C, r, w, guess)
            if not done:
                i_av, iC, done = _active_anodic(blk, X, xi_b, xi_ins, phi_C, r, w, guess)
            if done:
                return i_av, iC, phi_C, xi_b, Lstar
    i_av, iC, phi0, phiE, status = oml_solve(xi_b, xi_ins, s, phi_C, r, w, mu, blk[H_WRONG],
                                             blk[H_RTOL], guess)
    return i_av, iC, phi_C, xi_b, Lstar


@njit
def oml_accurate(Em, N0, blk, rtol):
    """Same contract as ``oml_fast`` without tables: the compiled shooting solver at ``rtol``."""
    if not (Em != 0.0 and N0 > 0.0):
        return 0.0, 0.0, 0.0, 0.0, math.inf
    Lstar, xi_b, xi_ins, s, phi_C, r, w = normalised_parameters(Em, N0, blk)
    i_av, iC, phi0, phiE, status = oml_solve(xi_b, xi_ins, s, phi_C, r, w, blk[H_MU], blk[H_WRONG],
                                             rtol, math.nan)
    return i_av, iC, phi_C, xi_b, Lstar


@njit
def tabulate(blk, xs, ys, ytype, s, floating, rtol, out):
    """Fill out (nx, ny, 2) with the table quantities at X = xs (ln xi_b), Y = ys.

    floating = False: main table (ln i_av, ln i_C, phi0); NaN where a value is not positive.
    floating = True:  floating tether (ln |i_av|, ln |phi_thr|, phi0); ys unused (ny = 1).
    Along Y the previous tip bias seeds the bracket (continuation), which keeps builds short.
    rtol: integrator tolerance of the solves.
    """
    mu = blk[H_MU]
    sA = blk[H_SIGMA_A]
    ratio_ins = blk[H_LINS] / blk[H_LB]
    for ix in range(xs.shape[0]):
        xi_b = math.exp(xs[ix])
        xi_ins = ratio_ins * xi_b
        Lstar = blk[H_LB] / xi_b
        r = blk[H_R] * sA / Lstar
        if floating:
            plen, pa, pe, pbare = straight_pieces(xi_b, xi_ins, s)
            phi0, phiE, q0 = solve_floating(plen, pa, pe, pbare, mu, rtol, math.nan)
            i_av = q0 / (xi_b + xi_ins)
            out[ix, 0, 0] = math.log(abs(i_av)) if i_av != 0.0 else math.nan
            out[ix, 0, 1] = math.log(abs(phiE)) if phiE != 0.0 else math.nan
            out[ix, 0, 2] = phi0
            continue
        phi_thr = -(xi_b + xi_ins)
        if ytype == Y_THRESHOLD and mu > 0.0:
            plen, pa, pe, pbare = straight_pieces(xi_b, xi_ins, s)
            phi0, phi_thr, q0 = solve_floating(plen, pa, pe, pbare, mu, rtol, math.nan)
        guess = math.nan
        for iy in range(ys.shape[0]):
            phi_C = 0.0
            w = 0.0
            if ytype == Y_THRESHOLD:
                phi_C = -math.expm1(-math.exp(ys[iy])) * phi_thr
            elif ytype == Y_LOG_E:
                absE = math.exp(ys[iy])
                phi_C = blk[H_VC] / (absE * Lstar)
                w = blk[H_WE] / (absE * absE * sA * Lstar)
            i_av, iC, phi0, phiE, status = oml_solve(xi_b, xi_ins, s, phi_C, r, w, mu, 1.0, rtol, guess)
            guess = phi0
            out[ix, iy, 0] = math.log(i_av) if i_av > 0.0 else math.nan
            out[ix, iy, 1] = math.log(iC) if iC > 0.0 else math.nan
            out[ix, iy, 2] = phi0


# ---- curved tether ------------------------------------------------------------------------
@njit
def segment_pieces(nodes, v_rel, B, N0, blk):
    """Normalised pieces of a polygonal tether (see oml_segments for the inputs).

    Returns (plen, pa, pe, pbare, pseg, ptb, lens, u, Ek, Lstar, Eref, Nref): pieces ordered
    from the far tip; pseg the segment of each piece; ptb the distance (m) of the piece's
    tip-side end from its segment's emitter-side node; lens (n,) m, u (n, 3), Ek (n,) V/m.
    Lstar = 0 when E_ref = 0 or N0_ref <= 0 (no solution is attempted then).
    """
    n = N0.shape[0]
    lens = np.empty(n)
    u = np.empty((n, 3))
    Ek = np.empty(n)
    Ltot = 0.0
    Esum = 0.0
    Nsum = 0.0
    for k in range(n):
        dx = nodes[k + 1, 0] - nodes[k, 0]
        dy = nodes[k + 1, 1] - nodes[k, 1]
        dz = nodes[k + 1, 2] - nodes[k, 2]
        lk = math.sqrt(dx * dx + dy * dy + dz * dz)
        lens[k] = lk
        u[k, 0] = dx / lk
        u[k, 1] = dy / lk
        u[k, 2] = dz / lk
        cx = v_rel[k, 1] * B[k, 2] - v_rel[k, 2] * B[k, 1]
        cy = v_rel[k, 2] * B[k, 0] - v_rel[k, 0] * B[k, 2]
        cz = v_rel[k, 0] * B[k, 1] - v_rel[k, 1] * B[k, 0]
        Ek[k] = cx * u[k, 0] + cy * u[k, 1] + cz * u[k, 2]
        Ltot += lk
        Esum += Ek[k] * lk
        Nsum += N0[k] * lk
    Eref = Esum / Ltot
    Nref = Nsum / Ltot
    plen = np.empty(n + 1)
    pa = np.empty(n + 1)
    pe = np.empty(n + 1)
    pbare = np.empty(n + 1)
    pseg = np.empty(n + 1, dtype=np.int64)
    ptb = np.empty(n + 1)
    if not (Eref != 0.0 and Nref > 0.0):
        return plen[:0], pa[:0], pe[:0], pbare[:0], pseg[:0], ptb[:0], lens, u, Ek, 0.0, Eref, Nref
    absEref = abs(Eref)
    Lstar = blk[H_KSTAR] * (absEref / (Nref * Nref)) ** (1.0 / 3.0)
    # insulated arc length next to the emitter: the hardware's fraction of the whole length
    s_ins = Ltot * blk[H_LINS] / (blk[H_LB] + blk[H_LINS])
    m = 0
    s_hi = Ltot                    # s: arc length from the emitter
    for k in range(n - 1, -1, -1):
        s_lo = s_hi - lens[k]
        s_mid = min(max(s_ins, s_lo), s_hi)
        if s_hi > s_mid:           # bare part of segment k: [s_mid, s_hi]
            plen[m] = (s_hi - s_mid) / Lstar
            pbare[m] = 1.0
            pseg[m] = k
            ptb[m] = lens[k]
            pa[m] = N0[k] / Nref
            pe[m] = Ek[k] / absEref
            m += 1
        if s_mid > s_lo:           # insulated part: [s_lo, s_mid]
            plen[m] = (s_mid - s_lo) / Lstar
            pbare[m] = 0.0
            pseg[m] = k
            ptb[m] = s_mid - s_lo
            pa[m] = N0[k] / Nref
            pe[m] = Ek[k] / absEref
            m += 1
        s_hi = s_lo
    return plen[:m], pa[:m], pe[:m], pbare[:m], pseg[:m], ptb[:m], lens, u, Ek, Lstar, Eref, Nref


@njit
def _segments_solve(plen, pa, pe, pbare, phi_C, r, w, mu, rtol, guess, s, rec, nsub, prof, seed_width=1e-5):
    """Solve and record (rec, prof as in _integrate) on curved-tether pieces.

    Uniform pieces (equal N0 and E_m to 1e-9) are solved as a straight tether, which knows the
    plateau family. A non-uniform tether whose emitter condition shooting cannot meet (a
    near-plateau tether with a supply: the residual is then too steep to resolve in double
    precision) gets the solution of the uniform tether with the mean values instead, with
    status STATUS_UNIFORM_EQUIVALENT. Returns (phi0, i_C, phi_E, integral of i dxi, status).
    """
    m = plen.shape[0]
    uniform = True
    xi_b = 0.0
    xi_ins = 0.0
    for j in range(m):
        if abs(pa[j] - 1.0) > 1e-9 or abs(pe[j] - s) > 1e-9:
            uniform = False
        if pbare[j] > 0.0:
            xi_b += plen[j]
        else:
            xi_ins += plen[j]
    status = STATUS_EMITTING
    if not uniform:
        phi0, iC, phiE, q0, status = solve_pieces(plen, pa, pe, pbare, phi_C, r, w, mu, rtol, guess, seed_width)
        met = True
        if w > 0.0:
            met = abs(iC * (phiE + r * iC - phi_C) - w) <= 1e-6 * w
        if met:
            if status == STATUS_ZERO:
                return phi0, iC, phiE, q0, status
            _integrate(phi0, plen, pa, pe, pbare, mu, rtol, rec, nsub, prof)
            return phi0, iC, phiE, q0, status
    phi0, iC, phiE, q0, st, kind, p1, p2 = solve_uniform(xi_b, xi_ins, s, phi_C, r, w, mu, rtol, guess)
    if st == STATUS_ZERO:
        return phi0, iC, phiE, q0, st
    record_uniform(phi0, kind, p1, p2, xi_b, s, plen, pbare, mu, rtol, rec, nsub, prof)
    return phi0, iC, phiE, q0, st if uniform else STATUS_UNIFORM_EQUIVALENT


@njit
def _segments_setup(nodes, v_rel, B, N0, blk):
    """segment_pieces plus the normalised emitter parameters and the wrong-polarity rule.
    Returns (..pieces.., phi_C, r, w, s, zero) with zero = True for a zero-current answer."""
    plen, pa, pe, pbare, pseg, ptb, lens, u, Ek, Lstar, Eref, Nref = segment_pieces(nodes, v_rel, B, N0, blk)
    if Lstar == 0.0:
        return plen, pa, pe, pbare, pseg, ptb, lens, u, Ek, Lstar, Eref, 0.0, 0.0, 0.0, 1.0, True
    absEref = abs(Eref)
    sA = blk[H_SIGMA_A]
    phi_C = blk[H_VC] / (absEref * Lstar)
    r = blk[H_R] * sA / Lstar
    w = blk[H_WE] / (absEref * absEref * sA * Lstar)
    s = 1.0 if Eref > 0.0 else -1.0
    zero = s < 0.0 and w == 0.0 and (blk[H_WRONG] == 0.0 or blk[H_MU] == 0.0)
    return plen, pa, pe, pbare, pseg, ptb, lens, u, Ek, Lstar, Eref, phi_C, r, w, s, zero


@njit
def oml_segments(nodes, v_rel, B, N0, blk, r_ref, phi0_guess, rtol, J0, J1, F, T):
    """Segment-wise OML solution on a polygonal tether, SI in and out.

    nodes (n+1, 3) m: node 0 at the emitter end, node n at the far tip; segment k joins nodes
    k and k+1, direction u_k = (nodes[k+1] - nodes[k]) / len_k. v_rel (n, 3) m/s, B (n, 3) T,
    N0 (n,) m^-3: values at each segment. blk: hardware block (only its header is used; L_b
    and L_ins set the insulated fraction L_ins/(L_b + L_ins) of the arc length next to the
    emitter). r_ref (3,) m: torque reference point. phi0_guess: normalised tip bias of a
    previous call to seed the bracket (NaN: none; the seed is taken as close, its bracket
    starts 1e-5 wide and grows 8x per miss). rtol: integrator tolerance (1e-7: i_av ~1e-8).

    E_k = (v_rel,k x B_k) . u_k. The normalisation uses E_ref = length-weighted mean E_k
    (signed; its sign selects passive/active/wrong polarity as on a straight tether) and
    N0_ref = length-weighted mean N0_k; each segment enters the ODEs with its own E_k, N0_k.
    Written in place: J0 (n,) = integral of I ds over each segment (A m); J1 (n,) = integral
    of I (s - s_k) ds (A m^2), s - s_k the distance from the segment's emitter-side node;
    F (3,) = sum J0_k u_k x B_k (N); T (3,) = torque about r_ref (N m).
    Returns (i_av, I_C_A, I_av_A, phi0, status): i_av = integral I ds / (sigma |E_ref| A L),
    I_av_A = integral I ds / L; I along +u_k (emitter to far tip).
    """
    n = N0.shape[0]
    for k in range(n):
        J0[k] = 0.0
        J1[k] = 0.0
    for c in range(3):
        F[c] = 0.0
        T[c] = 0.0
    (plen, pa, pe, pbare, pseg, ptb, lens, u, Ek, Lstar, Eref,
     phi_C, r, w, s, zero) = _segments_setup(nodes, v_rel, B, N0, blk)
    if zero:
        return 0.0, 0.0, 0.0, math.nan, STATUS_ZERO
    m = plen.shape[0]
    rec = np.zeros((m, 2))
    phi0, iC, phiE, q0, status = _segments_solve(plen, pa, pe, pbare, phi_C, r, w, blk[H_MU], rtol,
                                                 phi0_guess, s, rec, 1, np.empty((0, 3)))
    if status == STATUS_ZERO:
        return 0.0, 0.0, 0.0, phi0, status
    Iscale = blk[H_SIGMA_A] * abs(Eref)    # A per unit of i
    for j in range(m):
        k = pseg[j]
        j0 = rec[j, 0] * Iscale * Lstar
        # inside a piece x_local = ptb - (s - s_k), so integral I (s - s_k) ds = ptb J0 - integral I x_local ds
        J0[k] += j0
        J1[k] += ptb[j] * j0 - rec[j, 1] * Iscale * Lstar * Lstar
    total = 0.0
    for k in range(n):
        fx = u[k, 1] * B[k, 2] - u[k, 2] * B[k, 1]
        fy = u[k, 2] * B[k, 0] - u[k, 0] * B[k, 2]
        fz = u[k, 0] * B[k, 1] - u[k, 1] * B[k, 0]
        F[0] += J0[k] * fx
        F[1] += J0[k] * fy
        F[2] += J0[k] * fz
        # torque: integral of (r(s) - r_ref) x dF with r(s) = nodes[k] + u_k (s - s_k)
        ax = (nodes[k, 0] - r_ref[0]) * J0[k] + u[k, 0] * J1[k]
        ay = (nodes[k, 1] - r_ref[1]) * J0[k] + u[k, 1] * J1[k]
        az = (nodes[k, 2] - r_ref[2]) * J0[k] + u[k, 2] * J1[k]
        T[0] += ay * fz - az * fy
        T[1] += az * fx - ax * fz
        T[2] += ax * fy - ay * fx
        total += lens[k]
    return q0 * Lstar / total, iC * Iscale, q0 * Iscale * Lstar / total, phi0, status


@njit
def oml_segments_profile(nodes, v_rel, B, N0, blk, rtol, nsub):
    """Profile of the oml_segments solution: (prof, Ek, Lstar, Eref, phi0, status), prof
    ((n_pieces nsub + 1), 3) = (xi from the far tip, i, phi) normalised with E_ref, L*(E_ref, N0_ref)."""
    (plen, pa, pe, pbare, pseg, ptb, lens, u, Ek, Lstar, Eref,
     phi_C, r, w, s, zero) = _segments_setup(nodes, v_rel, B, N0, blk)
    m = plen.shape[0]
    if m == 0:
        return np.zeros((0, 3)), Ek, Lstar, Eref, math.nan, STATUS_ZERO
    status = STATUS_ZERO
    if zero:
        phi0 = phi_C
        for j in range(m):
            phi0 += pe[j] * plen[j]
    else:
        prof = np.empty((m * nsub + 1, 3))
        phi0, iC, phiE, q0, status = _segments_solve(plen, pa, pe, pbare, phi_C, r, w, blk[H_MU], rtol,
                                                     math.nan, s, np.empty((0, 2)), nsub, prof)
    if status == STATUS_ZERO:
        prof = oml_profile(phi0, plen, pa, pe, pbare, blk[H_MU], rtol, nsub, True)
    return prof, Ek, Lstar, Eref, phi0, status


# ---- force -------------------------------------------------------------------------------
@njit
def lorentz_force_straight(I_av_A, L_m, u_t, B):
    """Lorentz force (N) on a straight tether: F = (integral I ds) u_t x B = I_av L u_t x B.

    I_av_A: mean current over the whole length L_m (bare + insulated), positive along +u_t
    (from the emitter end to the far tip; passive mode gives I_av > 0). u_t (3,) unit vector
    from the emitter to the far tip; B (3,) T. Then F . v_rel = -E_m I_av L with
    E_m = (v_rel x B) . u_t: a drag when E_m I_av > 0.
    """
    c = I_av_A * L_m
    out = np.empty(3)
    out[0] = c * (u_t[1] * B[2] - u_t[2] * B[1])
    out[1] = c * (u_t[2] * B[0] - u_t[0] * B[2])
    out[2] = c * (u_t[0] * B[1] - u_t[1] * B[0])
    return out


@njit
def bench_fast(Em, N0, blk):
    """Sum of i_av over arrays of inputs: the timing loop for oml_fast (no Python per call)."""
    acc = 0.0
    for k in range(Em.shape[0]):
        acc += oml_fast(Em[k], N0[k], blk)[0]
    return acc
