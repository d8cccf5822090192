"""Current-control laws and tether types, solved inside the OML model (docs/electrical.md,
"Current laws" and "Tether types"; current_laws.py is the registry and builds the header).

A law picks the emitter entry (oml_layout, EMIT_*) at each instant: a fixed resistor and
supply (EMIT_FIXED with R(t), W_e(t)), or a held emitter current (EMIT_CURRENT, from which the
resistor or the supply that realises it follows through phi_E = phi_C - r i_C + w / i_C). The
same law code serves the straight tether (path PATH_STRAIGHT: fast tables where the emitter is
the block's own, closed forms or the compiled solver otherwise) and the segment-wise tether
(PATH_PIECES: the caller solves the final emitter once more while recording the segments).

Normalised units (oml_layout): i = I / (sigma A |E|), phi = V / (|E| L*), r = R sigma A / L*,
w = W / (sigma A E^2 L*).

Laws with state. station_keeping is evaluated on the instantaneous energy semi-major axis
a_E = -mu / (2 eps), eps = v^2/2 - U with U the point-mass plus J2 potential: constant under
the zonal field, so it moves only with drag and thrust and serves as the orbit mean without
averaging (no controller state). Its throttle is continuous in a_E, so the adaptive
integrator sees a smooth right-hand side. The libration control is no current law: its factor
(``libration_control_factor``, one function for every librating model) multiplies the current
the law delivers.
"""
import math

import numpy as np

from edt_exudyn.constants import SECONDS_PER_DAY
from edt_exudyn.physics.kernels._generated_laws import law_fraction
from edt_exudyn.physics.kernels.jit import njit
from edt_exudyn.physics.kernels.oml_closed import crossing_current_set, lwt_floating, oml_solve, segments_solve
from edt_exudyn.physics.kernels.oml_layout import (EMIT_CURRENT, EMIT_FIXED, EMIT_FLOATING, H_C_NEG, H_ECLIPSE_BLOCK,
                         H_GM, H_HARVEST_MAX, H_I_LIMIT, H_I_SET, H_J_PHOTO, H_J_THERMIONIC, H_JD0, H_KSTAR,
                         H_LAW, H_LAW_SOLVED, H_LB, H_LINS, H_MU, H_PERIMETER, H_PV_POWER, H_R, H_R_HARDWARE, H_RTOL,
                         H_S_NEG, H_SHADOW, H_SIGMA_A, H_T_NEG, H_T_POS, H_SK_BAND, H_SK_J2, H_SK_TARGET, H_TYPE, H_VC, H_W_MAX, T_DY, T_NY, T_X0, T_Y0,
                         H_WE, H_WRONG, LAW_CONSTANT_CURRENT, LAW_CURRENT_LIMIT,
                         LAW_HARVEST_OPTIMAL,
                         LAW_STANDARD, LIBRATION_ENERGY_RATE_SMOOTH, LIBRATION_ENERGY_SWITCH, LAW_STATION_KEEPING, STATUS_EMITTING,
                         STATUS_FLOATING, STATUS_ZERO, TYPE_BARE, TYPE_BPT, TYPE_LWT)
from edt_exudyn.physics.kernels.oml_roots import illinois_point, illinois_update
from edt_exudyn.physics.kernels.oml_shooting import solve_floating, solve_pieces, straight_pieces
from edt_exudyn.physics.kernels.oml_tables import _active_anodic, _active_cathodic, _table_eval, oml_fast
from edt_exudyn.physics.kernels.shadow import EARTH_RADIUS_M, SHADOW_NONE, sunlit_fraction_at

PATH_STRAIGHT = 0
PATH_PIECES = 1
_GOLDEN = 0.5 * (math.sqrt(5.0) - 1.0)


# ---- context of a law: sunlight and the orbit ---------------------------------------------------
@njit
def energy_semi_major_axis(r, v, gm, j2):
    """a_E = -mu / (2 eps), eps = v^2/2 - mu/r (1 - J2 (R_e/r)^2 P2(sin lat)) (m): the semi-major
    axis of the total orbital energy in the zonal field, constant without drag and thrust."""
    rn = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    sl = r[2] / rn
    u = gm / rn * (1.0 - j2 * (EARTH_RADIUS_M / rn) ** 2 * 0.5 * (3.0 * sl * sl - 1.0))
    eps = 0.5 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) - u
    return -gm / (2.0 * eps)


@njit
def law_context(t_s, r, v, blk):
    """(sunlit fraction, energy semi-major axis in m) that the block's tether type and law read,
    at time t_s (s from the epoch) and inertial r (m), v (m/s); 1 and NaN where unused."""
    sunlit = 1.0
    typ = blk[H_TYPE]
    if (typ == TYPE_LWT or typ == TYPE_BPT) and blk[H_SHADOW] != SHADOW_NONE:
        sunlit = sunlit_fraction_at(blk[H_JD0] + t_s / SECONDS_PER_DAY, r, int(blk[H_SHADOW]))
    a_m = math.nan
    if blk[H_LAW] == LAW_STATION_KEEPING:
        a_m = energy_semi_major_axis(r, v, blk[H_GM], blk[H_SK_J2])
    return sunlit, a_m


SK_GAIN_BAND = 0.2      # the throttle's proportional band, as a fraction of the hold band


@njit
def station_keeping_throttle(a_m, target_m, band_m):
    """Supply fraction in [0, 1]: a proportional law centred on the target, 1 at
    target - SK_GAIN_BAND band / 2 and below, 0 at target + SK_GAIN_BAND band / 2 and above, so
    that thrust balances drag close to the target, well inside the hold band."""
    if not a_m == a_m:
        return 0.0
    return min(1.0, max(0.0, 0.5 + (target_m - a_m) / (SK_GAIN_BAND * band_m)))


@njit
def rigid_mode_energy(cos2_theta, cos2_phi, rate2, n):
    """Libration energy of the rigid mode (the measure of the libration control on every model):
    the Jacobi integral of a rigid dumbbell on a circular orbit, time in units of 1/n, zero at rest
    on the local vertical, E = |u'|^2/(2 n^2) + (1 - cos^2 phi)/2 + 3 (1 - cos^2 theta cos^2 phi)/2,
    with u' (|u'|^2 = rate2, rad^2/s^2) the rate of the tether axis relative to the orbital frame,
    theta, phi the in-plane and out-of-plane angles and n (rad/s) the orbit rate. A pure in-plane
    swing of amplitude A has E = 3/2 sin^2 A, a pure out-of-plane one 2 sin^2 A."""
    return 0.5 * rate2 / (n * n) + 0.5 * (1.0 - cos2_phi) + 1.5 * (1.0 - cos2_theta * cos2_phi)


@njit
def libration_control_factor(law, energy, power, energy_off, energy_on, power_width, mode):
    """The libration control (electric.libration_law; docs/models.md, "Libration control"): the
    factor in [0, 1] that multiplies the current of the current law, and the switch's new mode.

    energy: the rigid mode's libration energy (``rigid_mode_energy``); power: the libration power
    of the Lorentz torque per unit torque, in units of the orbit rate (the rate of the tether axis
    along the torque's direction over n; > 0: the current pumps the libration); energy_off,
    energy_on: the energies of in-plane swings of the limit and of the limit minus the hysteresis;
    mode: 1 while the switch controls (energy_switch only; the other laws return it unchanged).

    - LIBRATION_ENERGY_SWITCH (Corsi & Iess 2001; Williams 2006): on/off. The current is on below
      energy_off; from energy_off until the energy is back to energy_on the switch controls: the
      current is on only while power <= 0. Needs its mode held between steps (a pre-step hook).
    - LIBRATION_ENERGY_RATE_SMOOTH: stateless and continuous, for a compiled right-hand side:
      the pumping current tapers from 1 at energy_on to 0 at energy_off (the hysteresis band is the
      taper), the damping current always flows, and the switch on the power's sign is a tanh ramp
      of width power_width: f = 1 - (1 - g(E)) (1 + tanh(power / power_width)) / 2.
    """
    if law == LIBRATION_ENERGY_SWITCH:
        if mode == 0.0 and energy >= energy_off:
            mode = 1.0
        elif mode == 1.0 and energy <= energy_on:
            mode = 0.0
        if mode == 1.0 and power > 0.0:
            return 0.0, mode
        return 1.0, mode
    if law == LIBRATION_ENERGY_RATE_SMOOTH:
        if energy <= energy_on:
            return 1.0, mode
        if energy >= energy_off:
            taper = 0.0
        else:
            taper = (energy_off - energy) / (energy_off - energy_on)
        if not power_width > 0.0:
            pumping = 1.0 if power > 0.0 else 0.0
        else:
            pumping = 0.5 * (1.0 + math.tanh(power / power_width))
        return 1.0 - (1.0 - taper) * pumping, mode
    return 1.0, mode


@njit
def emission_normalised(blk, sunlit, Lstar, absE):
    """LWT emission p (j_th + nu j_ph) L* / (sigma A |E|) of the cathodic bare part (normalised)."""
    j = blk[H_J_THERMIONIC] + sunlit * blk[H_J_PHOTO]
    return blk[H_PERIMETER] * j * Lstar / (blk[H_SIGMA_A] * absE)


# ---- the two solves a law uses ---------------------------------------------------------------
@njit
def _zero_current(s, w, blk):
    return s < 0.0 and w == 0.0 and (blk[H_WRONG] == 0.0 or blk[H_MU] == 0.0)


@njit
def _solve_fixed(path, Em, N0, blk, tblk, native, pieces, xi_b, xi_ins, s, phi_C, r, w, mu, rtol, guess):
    """Fixed resistor r and supply w. native: (r, w) are those of the table block tblk.
    Returns (i_av over the whole length, i_C, phi0 (NaN from the tables), status)."""
    if path == PATH_PIECES:
        if _zero_current(s, w, blk):
            return 0.0, 0.0, math.nan, STATUS_ZERO
        phi0, iC, phiE, q0, status = segments_solve(pieces, (EMIT_FIXED, phi_C, r, w, 0.0), mu, rtol, guess, s,
                                                    np.empty((0, 2)), 1, np.empty((0, 3)))
        return q0 / (xi_b + xi_ins), iC, phi0, status
    if native:
        i_av, iC, a, b, c = oml_fast(Em, N0, tblk)
        status = STATUS_EMITTING if iC > 0.0 else (STATUS_ZERO if i_av == 0.0 else STATUS_FLOATING)
        return i_av, iC, math.nan, status
    if s < 0.0 and w > 0.0 and mu == 0.0 and tblk[H_C_NEG] >= 0.0 and tblk[H_S_NEG] >= 0.0:
        X = math.log(xi_b)
        i_av, iC, done = _active_cathodic(tblk, X, xi_b, xi_ins, phi_C, r, w, guess)
        if not done:
            i_av, iC, done = _active_anodic(tblk, X, xi_b, xi_ins, phi_C, r, w, guess)
        if done:
            return i_av, iC, math.nan, STATUS_EMITTING
    i_av, iC, phi0, phiE, status = oml_solve(xi_b, xi_ins, s, phi_C, r, w, mu, blk[H_WRONG], rtol, guess)
    return i_av, iC, phi0, status


@njit
def _table_root(blk, o, X, y_lo, y_hi, target, along_y):
    """Root in z of q0(z) = target on the table at offset o, q0 increasing in z: z = X (1-D table,
    along_y False) or z = Y at fixed X (along_y True), bracketed by [y_lo, y_hi] (Illinois).
    Returns (q1, q2, z, ok) at the root."""
    za = y_lo
    zb = y_hi
    fa = 0.0
    fb = 0.0
    for end in range(2):
        z = za if end == 0 else zb
        v0, v1, v2, ok, flagged = _table_eval(blk, o, X if along_y else z, z if along_y else 0.0)
        if not ok or flagged or not (v0 == v0):
            return 0.0, 0.0, 0.0, False
        if end == 0:
            fa = v0 - target
        else:
            fb = v0 - target
    if not (fa <= 0.0 <= fb):
        return 0.0, 0.0, 0.0, False
    side = 0
    z = za
    v1 = 0.0
    v2 = 0.0
    for _ in range(60):
        zl = z
        z = illinois_point(za, fa, zb, fb)
        v0, v1, v2, ok, flagged = _table_eval(blk, o, X if along_y else z, z if along_y else 0.0)
        if not ok or flagged or not (v0 == v0 and v1 == v1 and v2 == v2):
            return 0.0, 0.0, 0.0, False
        f = v0 - target
        if f == 0.0 or abs(z - zl) < 1e-13 * (1.0 + abs(z)):
            break
        za, fa, zb, fb, side = illinois_update(za, fa, zb, fb, z, f, side)
    return v1, v2, z, True


@njit
def _active_current_set(blk, xi_b, xi_ins, i_set):
    """Active mode without ions holding i_C = i_set, from the tables of the fast path: a cathodic
    tip is the (0, 0) trajectory at collecting length l = xi_b + phi0 with i(l) = i_set; an anodic
    tip the shooting map's i_C(xi_b, P) = i_set. Returns (i_av, phi_E, phi0, ok)."""
    oc = int(blk[H_C_NEG])
    osm = int(blk[H_S_NEG])
    if oc < 0 or osm < 0:
        return 0.0, 0.0, 0.0, False
    X = math.log(xi_b)
    target = math.log(i_set)
    v1, v2, z, ok = _table_root(blk, oc, 0.0, blk[oc + T_X0], X, target, False)
    if ok:
        phi0 = math.exp(z) - xi_b
    else:
        Pmax = blk[osm + T_Y0] + (blk[osm + T_NY] - 1.0) * blk[osm + T_DY]
        v1, v2, z, ok = _table_root(blk, osm, X, 0.0, Pmax, target, True)
        if not ok:
            return 0.0, 0.0, 0.0, False
        phi0 = z * z * xi_b
    phiE = math.exp(v1) + (i_set + 1.0) * xi_ins
    return (math.exp(v2) + i_set * xi_ins) / (xi_b + xi_ins), phiE, phi0, True


@njit
def _solve_current(path, pieces, xi_b, xi_ins, s, phi_C, r, w, i_set, mu, rtol, guess, tblk):
    """Emitter current held at i_set. Returns (i_av over the whole length, phi_E, phi0)."""
    if path == PATH_STRAIGHT:
        if s > 0.0 and mu == 0.0:
            phi0, phiE, q, ok = crossing_current_set(xi_b, xi_ins, i_set)
            if ok:
                return q / (xi_b + xi_ins), phiE, phi0
        if s < 0.0 and mu == 0.0:
            i_av, phiE, phi0, ok = _active_current_set(tblk, xi_b, xi_ins, i_set)
            if ok:
                return i_av, phiE, phi0
        pieces = straight_pieces(xi_b, xi_ins, s)
    phi0, iC, phiE, q0, status = solve_pieces(pieces, (EMIT_CURRENT, phi_C, r, w, i_set), mu, rtol, guess)
    return q0 / (xi_b + xi_ins), phiE, phi0


@njit
def _harvest(path, pieces, xi_b, xi_ins, s, phi_C, r0, w, i_hat, mu, rtol, guess, tblk):
    """Power in the load resistor when the emitter current is i_hat (normalised): i (phi_C +
    w/i - phi_E - r0 i), the drop across the load times the current. Returns (P, q, phi0)."""
    q, phiE, phi0 = _solve_current(path, pieces, xi_b, xi_ins, s, phi_C, r0, w, i_hat, mu, rtol, guess, tblk)
    return i_hat * (phi_C - phiE - r0 * i_hat) + w, q, phi0


# ---- the laws --------------------------------------------------------------------------------
@njit
def apply_law(path, Em, N0, blk, pieces, xi_b, xi_ins, s, phi_C, Lstar, absE, mu, rtol, guess, sunlit, a_m):
    """The law of the block at one instant, normalised as above.

    Returns (emitter, i_av, i_C, phi0, status, R_ohm, W_e_W, feasible): emitter the final entry
    (kind, phi_C, r, w, i_set); i_av (over the whole length), i_C, phi0, status of its solution
    (on PATH_PIECES i_av is NaN when no solve was needed: the caller solves the entry);
    R_ohm the series resistance and W_e_W the supply power in use; feasible = 0.0 where the
    law's set point could not be met (the nearest feasible value is then in use).

    Numeric kernel: one compiled function with a branch per law kind, called at every
    right-hand-side evaluation that needs the current; the branches share the normalisation
    above and the solves' work arrays (split per law only with the bench's RHS figures beside it).
    """
    sA = blk[H_SIGMA_A]
    Iunit = sA * absE
    Punit = Iunit * absE * Lstar
    Rscale = Lstar / sA                       # R = r L* / (sigma A)
    R0 = blk[H_R]
    r0 = R0 / Rscale
    W0 = blk[H_WE]
    law = blk[H_LAW]
    typ = blk[H_TYPE]
    tblk = blk
    native = True
    W = W0
    if typ == TYPE_BPT:
        # the photovoltaic segment is the supply: full power in sunlight, the unbiased tether's
        # own tables in the umbra, the compiled solver in the penumbra
        W = sunlit * blk[H_PV_POWER]
        if sunlit <= 0.0:
            o = int(blk[H_ECLIPSE_BLOCK])
            if o >= 0:
                tblk = blk[o:]
            else:
                native = False
        elif sunlit < 1.0:
            native = False
    w = W / Punit
    if typ == TYPE_LWT:
        # no emitter: the cathodic part of the tether emits, i = 0 at both ends
        emitter = (EMIT_FLOATING, phi_C, 0.0, 0.0, 0.0)
        if path == PATH_PIECES:
            return emitter, math.nan, 0.0, math.nan, STATUS_FLOATING, R0, 0.0, 1.0
        em = emission_normalised(blk, sunlit, Lstar, absE)
        if mu == 0.0 and em > 0.0:
            # closed form (the far tip reaches the short-circuit plateau, where shooting cannot
            # resolve it); E_m < 0 is its mirror image (x -> L - x, i -> -i)
            q, phi0, phiE = lwt_floating(xi_b, xi_ins, em)
            return emitter, s * q / (xi_b + xi_ins), 0.0, phi0 if s > 0.0 else phiE, STATUS_FLOATING, R0, 0.0, 1.0
        o = int(blk[H_T_POS]) if s > 0.0 else int(blk[H_T_NEG])
        if o >= 0 and em > 0.0:
            # the LWT table: ln |i_av| on (ln xi_b, ln emission), certified like the others
            v0, v1, v2, ok, flagged = _table_eval(blk, o, math.log(xi_b), math.log(em))
            if ok and not flagged and v0 == v0:
                return emitter, s * math.exp(v0), 0.0, v2, STATUS_FLOATING, R0, 0.0, 1.0
        pc = straight_pieces(xi_b, xi_ins, s, em)
        phi0, iC, phiE, q0, status = solve_pieces(pc, emitter, mu, rtol, guess)
        return emitter, q0 / (xi_b + xi_ins), 0.0, phi0, status, R0, 0.0, 1.0
    fixed = (EMIT_FIXED, phi_C, r0, w, 0.0)
    if law == LAW_STANDARD:
        if path == PATH_PIECES:
            return fixed, math.nan, 0.0, math.nan, STATUS_EMITTING, R0, W, 1.0
        q, iC, phi0, status = _solve_fixed(path, Em, N0, blk, tblk, native, pieces, xi_b, xi_ins, s, phi_C, r0, w,
                                           mu, rtol, guess)
        return fixed, q, iC, phi0, status, R0, W if iC > 0.0 else 0.0, 1.0
    if law == LAW_STATION_KEEPING:
        tau = station_keeping_throttle(a_m, blk[H_SK_TARGET], blk[H_SK_BAND])
        if s > 0.0 or tau == 0.0:
            # the switch is open: no drag from the tether, no thrust wanted
            return (EMIT_FIXED, phi_C, r0, 0.0, 0.0), 0.0, 0.0, math.nan, STATUS_ZERO, R0, 0.0, 1.0
        W = tau * (sunlit * blk[H_PV_POWER] if typ == TYPE_BPT else blk[H_W_MAX])
        if W <= 0.0:
            return (EMIT_FIXED, phi_C, r0, 0.0, 0.0), 0.0, 0.0, math.nan, STATUS_ZERO, R0, 0.0, 1.0
        w = W / Punit
        fixed = (EMIT_FIXED, phi_C, r0, w, 0.0)
        if path == PATH_PIECES:
            return fixed, math.nan, 0.0, math.nan, STATUS_EMITTING, R0, W, 1.0
        q, iC, phi0, status = _solve_fixed(path, Em, N0, blk, tblk, native and tau == 1.0, pieces, xi_b, xi_ins, s, phi_C, r0,
                                           w, mu, rtol, guess)
        return fixed, q, iC, phi0, status, R0, W, 1.0
    # the remaining laws start from the natural (standard) solution
    q, iC, phi0, status = _solve_fixed(path, Em, N0, blk, tblk, native, pieces, xi_b, xi_ins, s, phi_C, r0, w,
                                       mu, rtol, guess)
    natural = (fixed, q, iC, phi0, status, R0, W if iC > 0.0 else 0.0, 1.0)
    if law == LAW_CURRENT_LIMIT:
        i_lim = blk[H_I_LIMIT] / Iunit
        if not (status == STATUS_EMITTING and iC > i_lim):
            return natural
        q, phiE, phi0 = _solve_current(path, pieces, xi_b, xi_ins, s, phi_C, r0, w, i_lim, mu, rtol, phi0, tblk)
        r = (phi_C + w / i_lim - phiE) / i_lim
        return (EMIT_CURRENT, phi_C, r, w, i_lim), q, i_lim, phi0, STATUS_EMITTING, r * Rscale, W, 1.0
    if law == LAW_CONSTANT_CURRENT:
        i_set = blk[H_I_SET] / Iunit
        if s > 0.0:
            # passive: the variable resistor can only lower the natural current
            if not (status == STATUS_EMITTING and iC >= i_set):
                return fixed, q, iC, phi0, status, R0, W if iC > 0.0 else 0.0, 0.0
            q, phiE, phi0 = _solve_current(path, pieces, xi_b, xi_ins, s, phi_C, r0, w, i_set, mu, rtol, phi0, tblk)
            r = (phi_C + w / i_set - phiE) / i_set
            return (EMIT_CURRENT, phi_C, r, w, i_set), q, i_set, phi0, STATUS_EMITTING, r * Rscale, W, 1.0
        # active: the supply sets the current, up to the power available
        w_max = w
        if w_max <= 0.0:
            return fixed, q, iC, phi0, status, R0, W if iC > 0.0 else 0.0, 0.0
        qs, phiE, phis = _solve_current(path, pieces, xi_b, xi_ins, s, phi_C, r0, 0.0, i_set, mu, rtol, phi0, tblk)
        w_need = i_set * (phiE + r0 * i_set - phi_C)
        if w_need > w_max or w_need < 0.0:
            return fixed, q, iC, phi0, status, R0, W if iC > 0.0 else 0.0, 0.0
        return ((EMIT_CURRENT, phi_C, r0, w_need, i_set), qs, i_set, phis, STATUS_EMITTING, R0,
                w_need * Punit, 1.0)
    if law == LAW_HARVEST_OPTIMAL:
        if not (s > 0.0 and status == STATUS_EMITTING):
            return natural
        # P(i) vanishes at i = 0 and at the natural current (no load) and is unimodal between
        lo = 0.0
        hi = iC
        x1 = hi - _GOLDEN * (hi - lo)
        x2 = lo + _GOLDEN * (hi - lo)
        p1, q1, f1 = _harvest(path, pieces, xi_b, xi_ins, s, phi_C, r0, w, x1, mu, rtol, phi0, tblk)
        p2, q2, f2 = _harvest(path, pieces, xi_b, xi_ins, s, phi_C, r0, w, x2, mu, rtol, phi0, tblk)
        for _ in range(60):
            if hi - lo <= 1e-9 * iC:
                break
            if p1 < p2:
                lo, x1, p1 = x1, x2, p2
                x2 = lo + _GOLDEN * (hi - lo)
                p2, q2, f2 = _harvest(path, pieces, xi_b, xi_ins, s, phi_C, r0, w, x2, mu, rtol, phi0, tblk)
            else:
                hi, x2, p2 = x2, x1, p1
                x1 = hi - _GOLDEN * (hi - lo)
                p1, q1, f1 = _harvest(path, pieces, xi_b, xi_ins, s, phi_C, r0, w, x1, mu, rtol, phi0, tblk)
        i_opt = 0.5 * (lo + hi)
        p_opt, q, phi0 = _harvest(path, pieces, xi_b, xi_ins, s, phi_C, r0, w, i_opt, mu, rtol, phi0, tblk)
        p_max = blk[H_HARVEST_MAX] / Punit
        if p_opt > p_max:
            # capped: the larger current that harvests p_max (more drag, the deorbit's side)
            lo = i_opt
            hi = iC
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                pm, qm, fm = _harvest(path, pieces, xi_b, xi_ins, s, phi_C, r0, w, mid, mu, rtol, phi0, tblk)
                if pm > p_max:
                    lo = mid
                else:
                    hi = mid
                if hi - lo <= 1e-10 * iC:
                    break
            i_opt = 0.5 * (lo + hi)
            p_opt, q, phi0 = _harvest(path, pieces, xi_b, xi_ins, s, phi_C, r0, w, i_opt, mu, rtol, phi0, tblk)
        r = r0 + p_opt / (i_opt * i_opt) if i_opt > 0.0 else r0
        return (EMIT_CURRENT, phi_C, r0, w, i_opt), q, i_opt, phi0, STATUS_EMITTING, r * Rscale, W, 1.0
    f = law_fraction(law, blk, sunlit, a_m)       # a registered law (current_laws.register), else NaN
    if f == f:
        return _hold_fraction(f, natural, path, pieces, xi_b, xi_ins, s, phi_C, r0, w, mu, rtol, tblk, Rscale, Punit)
    return natural


@njit
def _hold_fraction(f, natural, path, pieces, xi_b, xi_ins, s, phi_C, r0, w, mu, rtol, tblk, Rscale, Punit):
    """The emitter current held at f times the natural one (apply_law's ``natural`` solution): by a
    variable resistor when passive, by the supply when active (libration_suppression and the
    registered laws' fractions); the natural solution at f >= 1 or when it does not emit."""
    fixed, q, iC, phi0, status, R0, W, feasible = natural
    if f >= 1.0 or status != STATUS_EMITTING:
        return natural
    if f <= 0.0:
        return (EMIT_FIXED, phi_C, r0, 0.0, 0.0), 0.0, 0.0, math.nan, STATUS_ZERO, R0, 0.0, 1.0
    i_t = f * iC
    if s > 0.0:
        q, phiE, phi0 = _solve_current(path, pieces, xi_b, xi_ins, s, phi_C, r0, w, i_t, mu, rtol, phi0, tblk)
        r = (phi_C + w / i_t - phiE) / i_t
        return (EMIT_CURRENT, phi_C, r, w, i_t), q, i_t, phi0, STATUS_EMITTING, r * Rscale, W, 1.0
    q, phiE, phi0 = _solve_current(path, pieces, xi_b, xi_ins, s, phi_C, r0, 0.0, i_t, mu, rtol, phi0, tblk)
    w_need = max(0.0, i_t * (phiE + r0 * i_t - phi_C))
    return (EMIT_CURRENT, phi_C, r0, w_need, i_t), q, i_t, phi0, STATUS_EMITTING, R0, w_need * Punit, 1.0


@njit
def tabulate_lwt(blk, xs, ys, s, rtol, out):
    """LWT table values into out (nx, ny, 3): (ln |i_av|, ln |phi_E|, phi0) of the floating
    tether with emission exp(ys) at bare length exp(xs) (the block's insulated fraction)."""
    ratio_ins = blk[H_LINS] / blk[H_LB]
    for ix in range(xs.shape[0]):
        xi_b = math.exp(xs[ix])
        xi_ins = ratio_ins * xi_b
        for iy in range(ys.shape[0]):
            pc = straight_pieces(xi_b, xi_ins, s, math.exp(ys[iy]))
            phi0, phiE, q0 = solve_floating(pc, blk[H_MU], rtol, math.nan)
            i_av = q0 / (xi_b + xi_ins)
            out[ix, iy, 0] = math.log(abs(i_av)) if i_av != 0.0 else math.nan
            out[ix, iy, 1] = math.log(abs(phiE)) if phiE != 0.0 else math.nan
            out[ix, iy, 2] = phi0


@njit
def oml_law_fast(Em, N0, blk, sunlit, a_m):
    """Straight tether under the block's tether type and current law, SI in and out.

    Em (V/m), N0 (m^-3); sunlit, a_m from ``law_context``. Returns (i_av, i_C, phi_C, xi_t,
    L* m, R_ohm, W_e_W, P_harvest_W, feasible): the first five as oml_fast (i_av over the whole
    length, normalised with sigma |E_m| A, signed along +u_t), then the series resistance and
    supply power in use, the power dissipated in the resistance above the hardware's own
    (the harvested power), and 0.0 where the law's set point was infeasible.
    """
    if blk[H_TYPE] == TYPE_BARE and blk[H_LAW_SOLVED] == 0.0:
        # laws that are fixed hardware (current_laws.CurrentLaw.fixed_hardware): the tables, nothing else
        i_av, iC, phi_C, xi_t, Lstar = oml_fast(Em, N0, blk)
        I_C = iC * blk[H_SIGMA_A] * abs(Em)
        return (i_av, iC, phi_C, xi_t, Lstar, blk[H_R], blk[H_WE] if iC > 0.0 else 0.0,
                (blk[H_R] - blk[H_R_HARDWARE]) * I_C * I_C, 1.0)
    if not (Em != 0.0 and N0 > 0.0):
        return 0.0, 0.0, 0.0, 0.0, math.inf, blk[H_R], 0.0, 0.0, 1.0
    absE = abs(Em)
    Lstar = blk[H_KSTAR] * (absE / (N0 * N0)) ** (1.0 / 3.0)
    xi_b = blk[H_LB] / Lstar
    xi_ins = blk[H_LINS] / Lstar
    s = 1.0 if Em > 0.0 else -1.0
    phi_C = blk[H_VC] / (absE * Lstar)
    emitter, q, iC, phi0, status, R, W, feasible = apply_law(
        PATH_STRAIGHT, Em, N0, blk, np.empty((0, 5)), xi_b, xi_ins, s, phi_C, Lstar, absE, blk[H_MU], blk[H_RTOL],
        math.nan, sunlit, a_m)
    I_C = iC * blk[H_SIGMA_A] * absE
    return (q, iC, phi_C, xi_b, Lstar, R, W, (R - blk[H_R_HARDWARE]) * I_C * I_C, feasible)


@njit
def bench_law(Em, N0, blk, sunlit, a_m):
    """Sum of i_av over arrays of inputs: the timing loop for oml_law_fast."""
    acc = 0.0
    for k in range(Em.shape[0]):
        acc += oml_law_fast(Em[k], N0[k], blk, sunlit[k], a_m[k])[0]
    return acc
