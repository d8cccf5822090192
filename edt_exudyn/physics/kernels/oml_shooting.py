"""Shooting solver of the normalised OML equations on a piece array (docs/electrical.md).

The unknown is the tip bias phi0 = phi(0). The system is cooperative (di/dxi grows with phi,
dphi/dxi grows with i), so i and phi at the emitter grow monotonically with phi0 and every
emitter residual (oml_layout, EMIT_*) has a single sign change; it is bracketed by doubling
and solved with Brent's method. Integration is an adaptive Dormand-Prince 5(4) pair restarted
at every piece boundary (where a, e, the emission or the bare/insulated flag jump), with a
tighter test on steps where phi changes sign (the sqrt law switches there). When no emitting
solution exists (W_e = 0 and the emitter end would need i_C <= 0, e.g. |V_C| above the whole
EMF, or a wrong-polarity tether) the tether floats: i = 0 at both ends, electrons collected on
the anodic part and ions (or, on a low-work-function tether, emitted electrons) on the
cathodic part; without either that current is zero.
"""
import math

import numpy as np

from edt_exudyn.physics.kernels.jit import njit
from edt_exudyn.physics.kernels.oml_layout import (E_ISET, E_KIND, E_PHI_C, E_R, E_W, EMIT_CURRENT, EMIT_FIXED, EMIT_FLOATING,
                         PIECE_BARE, PIECE_DENSITY, PIECE_EMF, PIECE_EMISSION, PIECE_LEN, PIECE_SIZE,
                         STATUS_EMITTING, STATUS_FLOATING, STATUS_ZERO)

_BIG = 1e12         # |phi| or |i| beyond this: the residual's sign is settled, stop integrating
_MAX_STEPS = 200000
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
def _collect(phi, a, mu, em):
    """di/dxi on a bare piece: OML electron (phi > 0) or ion (phi < 0) collection, and on
    cathodic parts the bias-independent emission em of a low-work-function coating."""
    if phi > 0.0:
        return 0.75 * a * math.sqrt(phi)
    if phi < 0.0:
        return -0.75 * a * mu * math.sqrt(-phi) - em
    return 0.0


@njit
def _bare_piece(i, phi, q0, q1, length, a, e, mu, em, rtol, h, mi, mphi):
    """Integrate a bare piece of normalised length ``length`` (adaptive DOPRI5).

    q0 += integral of i, q1 += integral of i * x_local (x_local from the piece's tip side).
    mi, mphi: running maxima of |i|, |phi| that set the error scale (phi crosses zero).
    Returns (i, phi, q0, q1, h_next, mi, mphi).
    """
    x = 0.0
    k1i = _collect(phi, a, mu, em)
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
        k2i = _collect(p2, a, mu, em)
        k2p = i2 - e
        i3 = i + h * (_A31 * k1i + _A32 * k2i)
        p3 = phi + h * (_A31 * k1p + _A32 * k2p)
        k3i = _collect(p3, a, mu, em)
        k3p = i3 - e
        i4 = i + h * (_A41 * k1i + _A42 * k2i + _A43 * k3i)
        p4 = phi + h * (_A41 * k1p + _A42 * k2p + _A43 * k3p)
        k4i = _collect(p4, a, mu, em)
        k4p = i4 - e
        i5 = i + h * (_A51 * k1i + _A52 * k2i + _A53 * k3i + _A54 * k4i)
        p5 = phi + h * (_A51 * k1p + _A52 * k2p + _A53 * k3p + _A54 * k4p)
        k5i = _collect(p5, a, mu, em)
        k5p = i5 - e
        i6 = i + h * (_A61 * k1i + _A62 * k2i + _A63 * k3i + _A64 * k4i + _A65 * k5i)
        p6 = phi + h * (_A61 * k1p + _A62 * k2p + _A63 * k3p + _A64 * k4p + _A65 * k5p)
        k6i = _collect(p6, a, mu, em)
        k6p = i6 - e
        inew = i + h * (_B1 * k1i + _B3 * k3i + _B4 * k4i + _B5 * k5i + _B6 * k6i)
        pnew = phi + h * (_B1 * k1p + _B3 * k3p + _B4 * k4p + _B5 * k5p + _B6 * k6p)
        k7i = _collect(pnew, a, mu, em)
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
def profile_row(prof, row, xi, i, phi):
    """Row ``row`` of a profile array: (xi from the far tip, i, phi)."""
    prof[row, 0] = xi
    prof[row, 1] = i
    prof[row, 2] = phi


@njit
def _integrate(phi0, pieces, mu, rtol, rec, nsub, prof):
    """Integrate from the far tip (xi = 0) through pieces 0..n-1 (tip first).

    rec (n, 2) if rec.shape[0] == n: per piece (integral of i, integral of i * x_local).
    prof ((n nsub + 1), 3) if prof.shape[0] > 0: (xi, i, phi) at nsub equal sub-steps per piece.
    Returns (i_C, phi_E, integral of i over the whole length).
    """
    n = pieces.shape[0]
    i = 0.0
    phi = phi0
    q0 = 0.0
    mi = 0.0
    mphi = abs(phi0)
    l0 = pieces[0, PIECE_LEN]
    h = min(0.25, l0) if l0 > 0.0 else 0.25
    xi = 0.0
    want_rec = rec.shape[0] == n
    want_prof = prof.shape[0] > 0
    if want_prof:
        profile_row(prof, 0, 0.0, 0.0, phi0)
    row = 1
    blown = False
    for k in range(n):
        sub = pieces[k, PIECE_LEN] / nsub
        ek = pieces[k, PIECE_EMF]
        pq0 = 0.0
        pq1 = 0.0
        for j in range(nsub):
            if blown:
                pass
            elif pieces[k, PIECE_BARE] > 0.0 and sub > 0.0:
                a0 = 0.0
                a1 = 0.0
                i, phi, a0, a1, h, mi, mphi = _bare_piece(i, phi, a0, a1, sub, pieces[k, PIECE_DENSITY], ek, mu,
                                                          pieces[k, PIECE_EMISSION], rtol, h, mi, mphi)
                pq0 += a0
                pq1 += a1 + j * sub * a0
                if abs(phi) > _BIG or abs(i) > _BIG:
                    blown = True
            else:
                # insulated: i constant, phi linear
                pq0 += i * sub
                pq1 += i * sub * (j * sub + 0.5 * sub)
                phi += (i - ek) * sub
            xi += sub
            if want_prof:
                profile_row(prof, row, xi, i, phi)
                row += 1
        q0 += pq0
        if want_rec:
            rec[k, 0] = pq0
            rec[k, 1] = pq1
    return i, phi, q0


@njit
def _residual(phi0, pieces, mu, rtol, emitter, empty2, empty3):
    """Emitter-end residual, increasing in phi0, for the emitter entry (kind, phi_C, r, w, i_set).

    EMIT_FIXED, w = 0:  phi_E + r i_C - phi_C
    EMIT_FIXED, w > 0:  max(i_C, 0) (phi_E + r i_C - phi_C) - w   (same sign as w = 0 minus w/i_C
                        where i_C > 0, and -w < 0 where i_C <= 0: the supply voltage W_e/I is infinite)
    EMIT_FLOATING:      i_C  (floating tether, i = 0 at the emitter end)
    EMIT_CURRENT:       i_C - i_set
    """
    iC, phiE, q0 = _integrate(phi0, pieces, mu, rtol, empty2, 1, empty3)
    kind = emitter[E_KIND]
    if kind == EMIT_FIXED:
        phi_C = emitter[E_PHI_C]
        r = emitter[E_R]
        w = emitter[E_W]
        if w > 0.0:
            return max(iC, 0.0) * (phiE + r * iC - phi_C) - w
        return phiE + r * iC - phi_C
    if kind == EMIT_CURRENT:
        return iC - emitter[E_ISET]
    return iC


@njit
def _bracket(x0, d, pieces, mu, rtol, emitter, e2, e3, grow=2.0):
    """Find a < b with f(a) <= 0 <= f(b) by steps growing by ``grow`` from [x0 - d, x0 + d]."""
    a = x0 - d
    b = x0 + d
    fa = _residual(a, pieces, mu, rtol, emitter, e2, e3)
    fb = _residual(b, pieces, mu, rtol, emitter, e2, e3)
    for _ in range(200):
        if fa > 0.0:
            b, fb = a, fa
            d *= grow
            a = b - d
            fa = _residual(a, pieces, mu, rtol, emitter, e2, e3)
        elif fb < 0.0:
            a, fa = b, fb
            d *= grow
            b = a + d
            fb = _residual(b, pieces, mu, rtol, emitter, e2, e3)
        else:
            break
    return a, fa, b, fb


@njit
def _brent(xpre, fpre, xcur, fcur, xtol, pieces, mu, rtol, emitter, e2, e3):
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
        fcur = _residual(xcur, pieces, mu, rtol, emitter, e2, e3)
    return xcur


@njit
def solve_pieces(pieces, emitter, mu, rtol, guess, seed_width=0.02):
    """Normalised OML boundary-value problem on pieces ordered from the far tip.

    pieces (n, PIECE_SIZE) (oml_layout); emitter: the entry (kind, phi_C, r, w, i_set); mu =
    mu_i (0: no ions); rtol of the integrator; guess: tip bias to start the bracket from (NaN:
    none), with relative half-width seed_width (0.02 for table neighbours and interpolated
    seeds; ~1e-5 for the previous time step).
    Returns (phi0, i_C, phi_E, integral of i dxi, status).
    """
    e2 = np.empty((0, 2))
    e3 = np.empty((0, 3))
    if emitter[E_KIND] == EMIT_FLOATING:
        phi0, phiE, q0 = solve_floating(pieces, mu, rtol, math.nan)
        return phi0, 0.0, phiE, q0, STATUS_FLOATING
    phi_C = emitter[E_PHI_C]
    w = emitter[E_W] if emitter[E_KIND] == EMIT_FIXED else 0.0
    emf = 0.0
    for k in range(pieces.shape[0]):
        emf += pieces[k, PIECE_EMF] * pieces[k, PIECE_LEN]
    scale = abs(emf) + abs(phi_C) + 1e-300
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
    a, fa, b, fb = _bracket(x0, d, pieces, mu, rtol, emitter, e2, e3, grow)
    phi0 = _brent(a, fa, b, fb, xtol, pieces, mu, rtol, emitter, e2, e3)
    iC, phiE, q0 = _integrate(phi0, pieces, mu, rtol, e2, 1, e3)
    if w > 0.0 or iC > 0.0:
        return phi0, iC, phiE, q0, STATUS_EMITTING
    if mu == 0.0 and not _emits(pieces):
        # no ions: i = 0 on a tether that is nowhere anodic; the profile with phi_E = phi_C
        return phi0, 0.0, phiE, 0.0, STATUS_ZERO
    # the emitter would have to absorb current: the tether floats, i_C = 0
    phi0, phiE, q0 = solve_floating(pieces, mu, rtol, phi0)
    return phi0, 0.0, phiE, q0, STATUS_FLOATING


@njit
def _emits(pieces):
    """True when some bare piece emits on its cathodic part (an LWT coating)."""
    for k in range(pieces.shape[0]):
        if pieces[k, PIECE_EMISSION] > 0.0 and pieces[k, PIECE_BARE] > 0.0:
            return True
    return False


@njit
def mirrored(pieces):
    """The tether seen from its other end: rows reversed, EMF negated. x -> L - x, i -> -i,
    phi -> phi maps the equations onto themselves, so with i = 0 at both ends (floating) the
    mirrored problem is the same problem."""
    m = pieces.shape[0]
    out = np.empty_like(pieces)
    for k in range(m):
        for c in range(PIECE_SIZE):
            out[k, c] = pieces[m - 1 - k, c]
        out[k, PIECE_EMF] = -pieces[m - 1 - k, PIECE_EMF]
    return out


@njit
def net_emf(pieces):
    emf = 0.0
    for k in range(pieces.shape[0]):
        emf += pieces[k, PIECE_EMF] * pieces[k, PIECE_LEN]
    return emf


@njit
def record_floating(phi0, phiE, pieces, mu, rtol, rec, nsub, prof):
    """_integrate's records (rec, prof) of a solved floating tether, integrated from its anodic
    end: from the far tip when the net EMF is positive, else on the mirrored pieces from the
    emitter end (the direction in which the shooting is well conditioned) and mapped back."""
    if net_emf(pieces) >= 0.0:
        _integrate(phi0, pieces, mu, rtol, rec, nsub, prof)
        return
    m = pieces.shape[0]
    recm = np.zeros((m, 2)) if rec.shape[0] == m else np.empty((0, 2))
    profm = np.empty_like(prof)
    _integrate(phiE, mirrored(pieces), mu, rtol, recm, nsub, profm)
    if rec.shape[0] == m:
        for k in range(m):
            j = m - 1 - k
            ln = pieces[k, PIECE_LEN]
            rec[k, 0] = -recm[j, 0]
            rec[k, 1] = recm[j, 1] - ln * recm[j, 0]     # x_local = len - x_local', i = -i'
    n = prof.shape[0]
    if n > 0:
        total = profm[n - 1, 0]
        for r in range(n):
            prof[r, 0] = total - profm[n - 1 - r, 0]
            prof[r, 1] = -profm[n - 1 - r, 1]
            prof[r, 2] = profm[n - 1 - r, 2]


@njit
def solve_floating(pieces, mu, rtol, lo):
    """Floating tether (ions or emission on): tip bias with i = 0 at the emitter end as well.
    lo: a tip bias with i_C <= 0 (NaN: none). Returns (phi0, phi_E, integral of i dxi).
    A tether of negative net EMF is shot from its emitter end (``mirrored``): from the far tip
    the solution runs into the short-circuit plateau backwards, where the tip bias cannot
    resolve it. Without ions and emission there is nothing to close the circuit: the answer is
    the zero-current tether (phi0 such that no part is anodic)."""
    if net_emf(pieces) < 0.0:
        phi0m, phiEm, q0m = _solve_floating(mirrored(pieces), mu, rtol, math.nan)
        return phiEm, phi0m, -q0m
    return _solve_floating(pieces, mu, rtol, lo)


@njit
def _solve_floating(pieces, mu, rtol, lo):
    e2 = np.empty((0, 2))
    e3 = np.empty((0, 3))
    scale = 0.0
    for k in range(pieces.shape[0]):
        scale += abs(pieces[k, PIECE_EMF]) * pieces[k, PIECE_LEN]
    d = 0.1 * min(scale, 1.0) + 1e-12
    x0 = lo + d if lo == lo else 0.0
    floating = (EMIT_FLOATING, 0.0, 0.0, 0.0, 0.0)
    a, fa, b, fb = _bracket(x0, d, pieces, mu, rtol, floating, e2, e3)
    phi0 = _brent(a, fa, b, fb, 1e-15 * scale, pieces, mu, rtol, floating, e2, e3)
    iC, phiE, q0 = _integrate(phi0, pieces, mu, rtol, e2, 1, e3)
    return phi0, phiE, q0


@njit
def straight_pieces(xi_b, xi_ins, s, emission=0.0):
    """Piece array of a straight tether: bare (with normalised emission), then insulated."""
    n = 2 if xi_ins > 0.0 else 1
    pieces = np.zeros((n, PIECE_SIZE))
    pieces[0, PIECE_LEN] = xi_b
    pieces[0, PIECE_BARE] = 1.0
    pieces[0, PIECE_EMISSION] = emission
    for k in range(n):
        pieces[k, PIECE_DENSITY] = 1.0
        pieces[k, PIECE_EMF] = s
    if n == 2:
        pieces[1, PIECE_LEN] = xi_ins
    return pieces


@njit
def oml_profile(phi0, pieces, mu, rtol, nsub, zero_current):
    """(xi, i, phi) at nsub points per piece for a solved tip bias phi0, shape (n nsub + 1, 3).
    zero_current: the status is STATUS_ZERO, i = 0 everywhere (no integration)."""
    n = pieces.shape[0]
    prof = np.empty((n * nsub + 1, 3))
    if zero_current:
        profile_row(prof, 0, 0.0, 0.0, phi0)
        xi = 0.0
        phi = phi0
        row = 1
        for k in range(n):
            for j in range(nsub):
                xi += pieces[k, PIECE_LEN] / nsub
                phi -= pieces[k, PIECE_EMF] * pieces[k, PIECE_LEN] / nsub
                profile_row(prof, row, xi, 0.0, phi)
                row += 1
        return prof
    _integrate(phi0, pieces, mu, rtol, np.empty((0, 2)), nsub, prof)
    return prof
