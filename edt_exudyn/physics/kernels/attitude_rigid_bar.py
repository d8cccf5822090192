"""The rigid-bar (dumbbell) attitude: the mother satellite, a straight tether of uniform mass and
the end mass as one rigid slender body, librating in and out of the orbital plane.

State (10,): the centre of mass's inertial [r, v] (m, m/s), then the attitude scaled by a
length S (blocks[BLK_ATTITUDE][ATT_STATE_SCALE], edt_exudyn/physics/rigid_bar.STATE_SCALE_M), so that
the integrator's one atol (m, m/s) bounds the libration's local error at atol / S (rad, rad/s):

    y[6] = S theta, y[7] = S phi, y[8] = S p, y[9] = S q.

theta (in-plane, towards the flight direction) and phi (out of the plane, towards the orbit
normal) place the bar's upward axis d in the orbital frame (e_r = r/|r|, e_n = h/|h|,
e_t = e_n x e_r) of the centre of mass:

    d = cos(phi) cos(theta) e_r + cos(phi) sin(theta) e_t + sin(phi) e_n,

the same angles as the flexible tether's libration columns; u_t = d deployed up, -d down.
(p, q) are the bar's inertial angular velocity Omega = p b_theta + q b_phi on the transverse
axes b_theta = e_n x d / cos(phi), b_phi = d x b_theta. Because the rates are inertial, the
equations need the orbital frame's angular velocity only, never its angular acceleration (which
would need the time derivative of the perturbing forces):

    omega_f   = (r (a . e_n) / |h|) e_r + (|h| / r^2) e_n         (a: the centre of mass's acceleration)
    theta'    = (q - omega_f . b_phi) / cos(phi),    phi' = -p + omega_f . b_theta
    kappa     = theta' sin(phi) + omega_f . d                      (the turn of b_theta, b_phi about d)
    p'        = -Q . b_phi / I + q kappa,            q'   = Q . b_theta / I - p kappa

with I the bar's transverse moment of inertia about the centre of mass and Q = integral of
sigma dF the first moment of the external forces along the bar (sigma: the distance from the
centre of mass along d), so that the torque is d x Q (slender body: I dOmega/dt = torque;
Kane & Levinson, Spacecraft Dynamics, 1983, ch. 2; Beletsky & Levin, Dynamics of Space Tether
Systems, 1993, ch. 2 for the dumbbell). The chart is singular with the bar along the orbit
normal (cos phi = 0), which a tumbling bar may pass near; the step control takes it there.

Loads on the bar:
- gravity: the point-mass force on the centre of mass (as for ALV) and the gradient torque of
  the whole field (central, J2 and the harmonics of perturbations.gravity), Q = I (grad g) d
  by a central difference of the field along d (step ATT_GG_STEP; the quadratic term of the
  expansion, relative error ~(L/r)^2);
- the Lorentz force of the straight tether along u_t (the fast-path OML current at the centre
  of mass, exactly the ALV force for u_t = +-r/|r|) and its moment about the centre of mass,
  (s_I - s_cm) F with s_I the centroid of the current along the tether from the emitter
  (the first moment of the OML current over its integral, tabulated by ``tabulate_centroid``
  from the segment-wise solver's J1/J0), s_cm the distance of the centre of mass from the
  emitter (the mother satellite, at the emitter end);
- drag: the satellite's at the mother, the tether's (when on) at the tether's midpoint;
  the end mass has no drag area.

Libration control (``electric.libration_limit_deg``, ``electric.libration_law``; docs/models.md,
"Libration control"): the one factor of physics/kernels/oml_laws.libration_control_factor, from the same
measure as on the flexible tether, the rigid mode's libration energy (oml_laws.rigid_mode_energy),
and the libration power of the bar's Lorentz torque per unit torque. The rates are the law's own
estimate, relative to the Keplerian frame (theta' = q / cos(phi) - n, phi' = -p). Evaluated inside
the right-hand side, so only the stateless law (energy_rate_smooth) runs here: a discontinuous
right-hand side makes the adaptive step crawl where the state slides along the switch, and the
on/off switch's hysteresis needs a mode held between steps (case.py refuses energy_switch on the
bar). The factor multiplies the current of the case's current law (cap, harvest, ...): the force,
its moment and the current columns (rigid_bar.rigid_bar_columns).
"""
import math

import numpy as np

from edt_exudyn.physics.kernels.env_tables import neutral_density_table_kg_m3
from edt_exudyn.physics.kernels._generated_terms import TERM_LORENTZ
from edt_exudyn.physics.kernels.force_sum import FORCE_FINITE, N_TERMS, force_context, force_failure, orbit_derivative, term_accel
from edt_exudyn.physics.kernels.forces import relative_velocity, tether_state_at
from edt_exudyn.physics.kernels.gravity_sh import gravity_accel_eci
from edt_exudyn.physics.kernels.jit import njit
from edt_exudyn.physics.kernels.layout import (ATT_CM_FROM_EMITTER, ATT_GG_STEP, ATT_ENERGY_OFF, ATT_ENERGY_ON, ATT_INERTIA, ATT_LENGTH,
                     ATT_LIBRATION_LAW, ATT_LOCKED, ATT_POWER_WIDTH,
                     ATT_STATE_SCALE, ATT_STOP_ON_TUMBLE,
                     ATT_Q_DX, ATT_Q_DY, ATT_Q_NEG, ATT_Q_NX, ATT_Q_NY, ATT_Q_POS, ATT_Q_X0, ATT_Q_Y0, BLK_ATMOSPHERE,
                     BLK_ATTITUDE, BLK_ELECTRICAL, BLK_FORCE, BLK_GRAVITY, BLK_TERMS, CTX_HEIGHT, CTX_LAT, CTX_LON,
                     CTX_THETA, FORCE_DRAG_COEF, FORCE_DRAG_ON, FORCE_OMEGA, FORCE_SYSTEM_MASS,
                     FORCE_TETHER_DRAG_AREA, FORCE_TETHER_DRAG_ON, FORCE_TETHER_SIGN, BLK_THERMAL, TH_FACTOR, TH_INDEX,
                     TH_ON)
from edt_exudyn.physics.kernels.oml import H_LB, H_LINS, oml_segments
from edt_exudyn.physics.kernels.oml_laws import libration_control_factor, rigid_mode_energy
from edt_exudyn.physics.kernels.oml_layout import LIBRATION_NONE
from edt_exudyn.physics.kernels.thermal import conductivity_factor, sigma_factor

SQRT3 = math.sqrt(3.0)
MIN_COS_PHI = 1e-12       # the chart's pole (bar along the orbit normal)


@njit
def orbital_frame(r, v):
    """(e_r, e_t, e_n, |r|, |h|) of the orbit through (r, v). e_r = r * (1/|r|), computed as the
    ALV tether direction is (physics/kernels/forces.tether_direction), so that the two agree bitwise."""
    rn = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    inv = 1.0 / rn
    er = np.array([inv * r[0], inv * r[1], inv * r[2]])
    hx = r[1] * v[2] - r[2] * v[1]
    hy = r[2] * v[0] - r[0] * v[2]
    hz = r[0] * v[1] - r[1] * v[0]
    hn = math.sqrt(hx * hx + hy * hy + hz * hz)
    en = np.array([hx / hn, hy / hn, hz / hn])
    et = np.array([en[1] * er[2] - en[2] * er[1], en[2] * er[0] - en[0] * er[2], en[0] * er[1] - en[1] * er[0]])
    return er, et, en, rn, hn


@njit
def bar_axes(theta, phi, er, et, en):
    """(d, b_theta, b_phi): the bar's upward axis and its transverse axes (module docstring)."""
    ct = math.cos(theta)
    st = math.sin(theta)
    cp = math.cos(phi)
    sp = math.sin(phi)
    d = np.empty(3)
    bt = np.empty(3)
    bp = np.empty(3)
    for j in range(3):
        d[j] = cp * ct * er[j] + cp * st * et[j] + sp * en[j]
        bt[j] = -st * er[j] + ct * et[j]
        bp[j] = -sp * ct * er[j] - sp * st * et[j] + cp * en[j]
    return d, bt, bp


@njit
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit
def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@njit
def _safe_cos(c):
    if abs(c) < MIN_COS_PHI:
        return MIN_COS_PHI if c >= 0.0 else -MIN_COS_PHI
    return c


# ---- the current centroid table -------------------------------------------------------------
@njit
def _catmull_rom(t):
    # weights of the C1 cubic convolution kernel (Keys 1981, a = -1/2) at offsets -1, 0, 1, 2
    t2 = t * t
    t3 = t2 * t
    return (-0.5 * t3 + t2 - 0.5 * t, 1.5 * t3 - 2.5 * t2 + 1.0, -1.5 * t3 + 2.0 * t2 + 0.5 * t, 0.5 * t3 - 0.5 * t2)


@njit
def current_centroid(em, n0, ab):
    """Centroid of the OML current along the tether, as a fraction of its length from the
    emitter: (integral I s ds) / (L integral I ds), interpolated (C1 cubic convolution) in
    (ln |E_m|, ln N0) from the table of ``tabulate_centroid``; inputs outside it are clamped
    to its edge. 0.5 where there is no table (no current in that polarity)."""
    o = int(ab[ATT_Q_POS]) if em > 0.0 else int(ab[ATT_Q_NEG])
    if o < 0 or not (n0 > 0.0) or em == 0.0:
        return 0.5
    nx = int(ab[ATT_Q_NX])
    ny = int(ab[ATT_Q_NY])
    x = (math.log(abs(em)) - ab[ATT_Q_X0]) / ab[ATT_Q_DX]
    y = (math.log(n0) - ab[ATT_Q_Y0]) / ab[ATT_Q_DY]
    x = min(max(x, 0.0), nx - 1.0)
    y = min(max(y, 0.0), ny - 1.0)
    i = min(int(x), nx - 2)
    j = min(int(y), ny - 2)
    wx = _catmull_rom(x - i)
    wy = _catmull_rom(y - j)
    acc = 0.0
    for a in range(4):
        ii = min(max(i - 1 + a, 0), nx - 1)
        row = 0.0
        for b in range(4):
            jj = min(max(j - 1 + b, 0), ny - 1)
            row += wy[b] * ab[o + ii * ny + jj]
        acc += wx[a] * row
    return acc


@njit
def tabulate_centroid(ln_em, ln_n0, sign, eb, rtol, out):
    """out[i, j]: the current centroid (fraction of L from the emitter) of a straight tether with
    E_m = sign exp(ln_em[i]) and N0 = exp(ln_n0[j]), from the segment-wise OML solver on one
    segment (its J1/J0, physics/kernels/oml.oml_segments); 0.5 where no current flows."""
    length = eb[H_LB] + eb[H_LINS]
    nodes = np.zeros((2, 3))
    nodes[1, 0] = length
    vrel = np.zeros((1, 3))
    vrel[0, 1] = 1.0
    B = np.zeros((1, 3))
    N0 = np.empty(1)
    J0 = np.empty(1)
    J1 = np.empty(1)
    F = np.empty(3)
    T = np.empty(3)
    ref = np.zeros(3)
    for i in range(ln_em.size):
        # (v_rel x B) . u = v_y B_z along u = +x
        B[0, 2] = sign * math.exp(ln_em[i])
        guess = math.nan
        for j in range(ln_n0.size):
            N0[0] = math.exp(ln_n0[j])
            res = oml_segments(nodes, vrel, B, N0, eb, ref, guess, rtol, J0, J1, F, T)
            if res[3] == res[3]:
                guess = res[3]
            out[i, j] = J1[0] / (length * J0[0]) if J0[0] != 0.0 else 0.5


# ---- loads and control ----------------------------------------------------------------------
@njit
def _accel_other_terms(t, r, v, ctx, blocks, a_lorentz):
    """The registered force terms' sum with the Lorentz term replaced by ``a_lorentz`` (the
    attitude's own, controlled, evaluation), in registry order as physics/kernels/force_sum.total_accel."""
    on = blocks[BLK_TERMS]
    a = np.zeros(3)
    for i in range(N_TERMS):
        if on[i] != 0.0:
            if i == TERM_LORENTZ:
                a += a_lorentz
            else:
                a += term_accel(i, t, r, v, ctx, blocks)
    return a


@njit
def gravity_gradient_moment(r, d, theta_e, inertia, step, gblk):
    """Q = I (grad g) d (N m) by a central difference of the field along d."""
    rp = np.empty(3)
    rm = np.empty(3)
    for j in range(3):
        rp[j] = r[j] + step * d[j]
        rm[j] = r[j] - step * d[j]
    gp = gravity_accel_eci(rp, theta_e, gblk)
    gm = gravity_accel_eci(rm, theta_e, gblk)
    k = inertia / (2.0 * step)
    return np.array([k * (gp[0] - gm[0]), k * (gp[1] - gm[1]), k * (gp[2] - gm[2])])


@njit
def drag_moment(t, r, v, u, ctx, blocks, arm_mother, arm_tether):
    """First moment (N m) of the drag forces: the satellite's at the mother (arm_mother along u_t
    from the centre of mass), the tether's at its midpoint (arm_tether)."""
    fb = blocks[BLK_FORCE]
    rho = neutral_density_table_kg_m3(t, ctx[CTX_LAT], ctx[CTX_LON], ctx[CTX_HEIGHT], blocks[BLK_ATMOSPHERE])
    vr = relative_velocity(r, v, fb[FORCE_OMEGA])
    speed = math.sqrt(_dot(vr, vr))
    arm = arm_mother * fb[FORCE_DRAG_COEF] * fb[FORCE_DRAG_ON]
    if fb[FORCE_TETHER_DRAG_ON] != 0.0 and speed > 0.0:
        cos_a = _dot(u, vr) / speed
        arm += arm_tether * fb[FORCE_TETHER_DRAG_AREA] * math.sqrt(max(0.0, 1.0 - cos_a * cos_a))
    k = -0.5 * rho * speed * arm * fb[FORCE_SYSTEM_MASS]
    return np.array([k * vr[0], k * vr[1], k * vr[2]])


@njit
def wrap_angle(theta):
    """theta in (-pi, pi]: a bar that has turned over counts as far from the vertical, whatever its turns."""
    return theta - 2.0 * math.pi * round(theta / (2.0 * math.pi))


@njit
def libration_amplitude2(theta, phi, theta_dot, phi_dot, n):
    """(A_in^2, A_out^2) (rad^2) of linear theory (the flexible tether's measure), theta wrapped."""
    theta = wrap_angle(theta)
    a = theta_dot / (SQRT3 * n)
    b = phi_dot / (2.0 * n)
    return theta * theta + a * a, phi * phi + b * b


@njit
def control_factor(theta, phi, p, q, n, cp, torque, bt, bp, ab):
    """The libration control's factor (physics/kernels/oml_laws.libration_control_factor) of the bar at
    (theta, phi, p, q) under the Lorentz torque ``torque`` (N m) of the uncontrolled current: the
    rigid mode's energy and the torque's libration power per unit torque over n (module docstring)."""
    theta_dot = q / cp - n
    phi_dot = -p
    torque_in = cp * _dot(torque, bp)
    torque_out = -_dot(torque, bt)
    size = math.sqrt(_dot(torque, torque))
    power = (torque_in * theta_dot + torque_out * phi_dot) / (size * n) if size > 0.0 else 0.0
    c2t = math.cos(theta) ** 2
    energy = rigid_mode_energy(c2t, cp * cp, cp * cp * theta_dot * theta_dot + phi_dot * phi_dot, n)
    return libration_control_factor(ab[ATT_LIBRATION_LAW], energy, power, ab[ATT_ENERGY_OFF], ab[ATT_ENERGY_ON],
                                    ab[ATT_POWER_WIDTH], 0.0)[0]


@njit
def bar_state(y, ab):
    """(theta, phi, p, q) from the scaled state."""
    S = ab[ATT_STATE_SCALE]
    return y[6] / S, y[7] / S, y[8] / S, y[9] / S


@njit
def evaluate(t, y, blocks, dy):
    """dy/dt into ``dy`` (10,); returns (current factor c, theta', phi')."""
    fb = blocks[BLK_FORCE]
    ab = blocks[BLK_ATTITUDE]
    r = y[0:3]
    v = y[3:6]
    theta, phi, p, q = bar_state(y, ab)
    er, et, en, rn, hn = orbital_frame(r, v)
    d, bt, bp = bar_axes(theta, phi, er, et, en)
    sign = fb[FORCE_TETHER_SIGN]
    u = np.array([sign * d[0], sign * d[1], sign * d[2]])
    ctx = force_context(t, r, u[0], u[1], u[2], blocks)
    inertia = ab[ATT_INERTIA]
    length = ab[ATT_LENGTH]
    s_cm = ab[ATT_CM_FROM_EMITTER]
    n = hn / (rn * rn)
    cp = _safe_cos(math.cos(phi))
    Q = gravity_gradient_moment(r, d, ctx[CTX_THETA], inertia, ab[ATT_GG_STEP], blocks[BLK_GRAVITY])
    a_lorentz = np.zeros(3)
    factor = 1.0
    if blocks[BLK_TERMS][TERM_LORENTZ] != 0.0:
        # tether.thermal: the conductivity sigma(T)/sigma_ref = f of the bar's temperature (thermal_loop);
        # the centroid, a fraction of the length in the normalised OML solve, follows N0/f as the current does
        f = sigma_factor(blocks)
        B, n0, em, sol, F = tether_state_at(t, r, v, ctx[CTX_THETA], ctx[CTX_LAT], ctx[CTX_LON], ctx[CTX_HEIGHT],
                                            u, blocks, f)
        eb = blocks[BLK_ELECTRICAL]
        arm = sign * (current_centroid(em, n0 / f, ab) * (eb[H_LB] + eb[H_LINS]) - s_cm)
        QL = np.array([arm * F[0], arm * F[1], arm * F[2]])
        if ab[ATT_LIBRATION_LAW] != LIBRATION_NONE:
            factor = control_factor(theta, phi, p, q, n, cp, _cross(d, QL), bt, bp, ab)
        m = fb[FORCE_SYSTEM_MASS]
        for j in range(3):
            a_lorentz[j] = factor * F[j] / m
            Q[j] += factor * QL[j]
    a = _accel_other_terms(t, r, v, ctx, blocks, a_lorentz)
    if fb[FORCE_DRAG_ON] != 0.0 or fb[FORCE_TETHER_DRAG_ON] != 0.0:
        Q += drag_moment(t, r, v, u, ctx, blocks, -sign * s_cm, sign * (0.5 * length - s_cm))
    # the orbital frame's angular velocity (its e_r part from the normal acceleration)
    wr = rn * _dot(a, en) / hn
    wf = np.array([wr * er[0] + n * en[0], wr * er[1] + n * en[1], wr * er[2] + n * en[2]])
    theta_dot = (q - _dot(wf, bp)) / cp
    phi_dot = -p + _dot(wf, bt)
    kappa = theta_dot * math.sin(phi) + _dot(wf, d)
    orbit_derivative(y, a[0], a[1], a[2], dy)
    if ab[ATT_LOCKED] != 0.0:
        for j in range(6, 10):
            dy[j] = 0.0
        return factor, 0.0, 0.0
    S = ab[ATT_STATE_SCALE]
    dy[6] = S * theta_dot
    dy[7] = S * phi_dot
    dy[8] = S * (-_dot(Q, bp) / inertia + q * kappa)
    dy[9] = S * (_dot(Q, bt) / inertia - p * kappa)
    return factor, theta_dot, phi_dot


@njit(inline="always")
def derivative(t, y, blocks, dy):
    """dy/dt of the rigid bar's state (10,), written into ``dy`` (module docstring); returns its
    status (force_sum.force_status)."""
    evaluate(t, y, blocks, dy)
    if math.isfinite(dy[3]) and math.isfinite(dy[4]) and math.isfinite(dy[5]):
        return FORCE_FINITE
    return bar_failure(t, y, blocks)


@njit
def bar_failure(t, y, blocks):
    """force_sum.force_failure along the bar's u_t (the failure path only)."""
    r = y[0:3]
    v = y[3:6]
    theta, phi, p, q = bar_state(y, blocks[BLK_ATTITUDE])
    er, et, en, rn, hn = orbital_frame(r, v)
    d = bar_axes(theta, phi, er, et, en)[0]
    sign = blocks[BLK_FORCE][FORCE_TETHER_SIGN]
    return force_failure(t, r, v, force_context(t, r, sign * d[0], sign * d[1], sign * d[2], blocks), blocks)


@njit
def tumbled(y, blocks):
    """The stop event (physics/kernels/rhs.stop_event): the bar has passed the horizontal, d . e_r =
    cos(theta) cos(phi) < 0, and ATT_STOP_ON_TUMBLE is set."""
    ab = blocks[BLK_ATTITUDE]
    if ab[ATT_STOP_ON_TUMBLE] == 0.0:
        return False
    return math.cos(y[6] / ab[ATT_STATE_SCALE]) * math.cos(y[7] / ab[ATT_STATE_SCALE]) < 0.0


@njit
def bar_directions(y, scale, sign, out):
    """u_t (n, 3) of the rigid bar at the rows y (n, 10) (attitude scaled by ``scale``)."""
    for k in range(y.shape[0]):
        er, et, en, rn, hn = orbital_frame(y[k, 0:3], y[k, 3:6])
        d, bt, bp = bar_axes(y[k, 6] / scale, y[k, 7] / scale, er, et, en)
        for j in range(3):
            out[k, j] = sign * d[j]


@njit
def sample_rows(t_s, y, blocks, out):
    """Per output row: theta, phi (rad), theta', phi' (rad/s), A_in, A_out (rad), the current
    factor c and d . e_r into out (n, 8)."""
    dy = np.empty(y.shape[1])
    ab = blocks[BLK_ATTITUDE]
    th = blocks[BLK_THERMAL]
    for k in range(t_s.size):
        yk = y[k]
        if th[TH_ON] != 0.0:     # the row's own conductivity (tether.thermal; the loops keep the last step's)
            th[TH_FACTOR] = conductivity_factor(yk[int(th[TH_INDEX])], th)
        c, theta_dot, phi_dot = evaluate(t_s[k], yk, blocks, dy)
        theta, phi, p, q = bar_state(yk, ab)
        er, et, en, rn, hn = orbital_frame(yk[0:3], yk[3:6])
        d, bt, bp = bar_axes(theta, phi, er, et, en)
        n = hn / (rn * rn)
        ain2, aout2 = libration_amplitude2(theta, phi, theta_dot, phi_dot, n)
        out[k, 0] = theta
        out[k, 1] = phi
        out[k, 2] = theta_dot
        out[k, 3] = phi_dot
        out[k, 4] = math.sqrt(ain2)
        out[k, 5] = math.sqrt(aout2)
        out[k, 6] = c
        out[k, 7] = _dot(d, er)
