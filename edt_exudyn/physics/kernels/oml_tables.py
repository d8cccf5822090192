"""Fast path of the straight-tether OML solution: certified bicubic tables of the normalised
solution per hardware set, exact 1-D roots on tabulated trajectories near the active-mode
kink, and the compiled solver as the fallback (docs/electrical.md; electrical.build_block
documents the tables and their bounds).

Per hardware set, ln i_av, ln i_C and phi0 are tabulated on (ln xi_b, a second normalised
coordinate) and interpolated by C1 bicubic Hermite patches; every cell is certified at build
time and flagged cells, points off the tables and the kink of active mode at phi0 = 0 go to
exact 1-D roots on tabulated trajectories or to the solver.
"""
import math

import numpy as np

from edt_exudyn.physics.kernels.jit import njit
from edt_exudyn.physics.kernels.oml_closed import oml_solve
from edt_exudyn.physics.kernels.oml_layout import (H_C_NEG, H_F_NEG, H_F_POS, H_KSTAR, H_LB, H_LINS, H_MU, H_R, H_RTOL, H_SIGMA_A,
                         H_S_NEG, H_T_NEG, H_T_POS, H_VC, H_WE, H_WRONG, PIECE_BARE, PIECE_DENSITY, PIECE_EMF,
                         PIECE_LEN, PIECE_SIZE, T_DX, T_DY, T_HEAD, T_NQ, T_NX, T_NY, T_X0, T_Y0, Y_LOG_E,
                         Y_THRESHOLD)
from edt_exudyn.physics.kernels.oml_roots import illinois_point, illinois_update
from edt_exudyn.physics.kernels.oml_shooting import _integrate, solve_floating, straight_pieces

_KINK_LO = -0.1        # active mode: tip biases phi0/xi_b in [_KINK_LO, _KINK_HI) use the 1-D paths
_KINK_HI = 1.0         # (the (X, ln E) table errs up to ~3e-3 there, from the phi0^(3/2) onset of tip collection)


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
def _hermite(t, d):
    """Cubic Hermite basis at t in [0, 1] of a cell of width d: the weights (h0, h1, g0, g1) of
    the values and slopes at its two nodes."""
    return ((2.0 * t - 3.0) * t * t + 1.0, (3.0 - 2.0 * t) * t * t, ((t - 2.0) * t + 1.0) * t * d,
            (t - 1.0) * t * t * d)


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
    hx0, hx1, gx0, gx1 = _hermite(tx - ix, blk[o + T_DX])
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
    hy0, hy1, gy0, gy1 = _hermite(ty - iy, blk[o + T_DY])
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
    pieces = np.zeros((n, PIECE_SIZE))
    pieces[0, PIECE_LEN] = ls[0]
    for k in range(1, n):
        pieces[k, PIECE_LEN] = ls[k] - ls[k - 1]
    for k in range(n):
        pieces[k, PIECE_DENSITY] = 1.0
        pieces[k, PIECE_EMF] = s
        pieces[k, PIECE_BARE] = 1.0
    rec = np.empty((n, 2))
    prof = np.empty((n + 1, 3))
    _integrate(0.0, pieces, 0.0, rtol, rec, 1, prof)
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
        z = illinois_point(za, ha, zb, hb)
        h, lc, qc, ok = _cathodic_tip(blk, o, z, xi_ins, phi_C, r, w)
        if abs(z - zlast) < 1e-11 or h == 0.0:
            break
        za, ha, zb, hb, side = illinois_update(za, ha, zb, hb, z, h, side)
    iC = math.exp(lc)
    return (math.exp(qc) + iC * xi_ins) / (xi_b + xi_ins), iC, True


@njit
def tabulate_shooting(xs, Ps, s, rtol, out):
    """Shooting map of a uniform bare tether: (ln i_C, ln phi_b, ln integral of i) at bare length
    exp(xs) for tip bias phi0 = Ps^2 exp(xs), into out (nx, nP, 3); NaN where a value is <= 0."""
    e2 = np.empty((0, 2))
    e3 = np.empty((0, 3))
    pieces = straight_pieces(1.0, 0.0, s)
    for ix in range(xs.shape[0]):
        xi_b = math.exp(xs[ix])
        pieces[0, PIECE_LEN] = xi_b
        for ip in range(Ps.shape[0]):
            iC, phib, q = _integrate(Ps[ip] ** 2 * xi_b, pieces, 0.0, rtol, e2, 1, e3)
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
        P = illinois_point(Pa, ha, Pb, hb)
        h, lc, qc, ok = _shooting_residual(blk, o, X, P, xi_ins, phi_C, r, w)
        if not ok:
            return 0.0, 0.0, False
        if abs(P - Plast) < 1e-12 or h == 0.0:
            break
        Pa, ha, Pb, hb, side = illinois_update(Pa, ha, Pb, hb, P, h, side)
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
            phi0, phiE, q0 = solve_floating(straight_pieces(xi_b, xi_ins, s), mu, rtol, math.nan)
            i_av = q0 / (xi_b + xi_ins)
            out[ix, 0, 0] = math.log(abs(i_av)) if i_av != 0.0 else math.nan
            out[ix, 0, 1] = math.log(abs(phiE)) if phiE != 0.0 else math.nan
            out[ix, 0, 2] = phi0
            continue
        phi_thr = -(xi_b + xi_ins)
        if ytype == Y_THRESHOLD and mu > 0.0:
            phi0, phi_thr, q0 = solve_floating(straight_pieces(xi_b, xi_ins, s), mu, rtol, math.nan)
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


@njit
def bench_fast(Em, N0, blk):
    """Sum of i_av over arrays of inputs: the timing loop for oml_fast (no Python per call)."""
    acc = 0.0
    for k in range(Em.shape[0]):
        acc += oml_fast(Em[k], N0[k], blk)[0]
    return acc
