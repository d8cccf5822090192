"""A tether spinning in the orbital plane at a prescribed rate: the state is the centre of
mass's [r, v] (6,), the tether direction a function of time,

    d(t) = cos(psi) e_r + sin(psi) e_t,   psi(t) = psi_0 + Omega_s t,   u_t = +-d (deployment),

psi measured in the orbital frame of the centre of mass (physics/kernels/attitude_rigid_bar.orbital_frame)
from the local vertical towards the flight direction, psi_0 = tether.libration_inplane_deg,
Omega_s = tether.spin_rate_deg_s. At Omega_s = 0 and psi_0 = 0 this is ALV exactly.

With ``ATT_SPIN_POINTS`` = M > 0 the terms that depend on the tether direction (every term but
gravity: the Lorentz force, the tether's drag) are averaged over one turn, M directions psi + 2 pi k/M
(the trapezoidal rule of a periodic function): the spin-averaged force, so that the orbit
integrator does not resolve the spin (a spin much faster than the orbit).
"""
import math

import numpy as np

from edt_exudyn.physics.kernels.attitude_rigid_bar import orbital_frame
from edt_exudyn.physics.kernels._generated_terms import TERM_GRAVITY
from edt_exudyn.physics.kernels.force_sum import FORCE_FINITE, N_TERMS, force_context, force_failure, orbit_derivative, term_accel
from edt_exudyn.physics.kernels.jit import njit
from edt_exudyn.physics.kernels.layout import ATT_SPIN_ANGLE0, ATT_SPIN_POINTS, ATT_SPIN_RATE, BLK_ATTITUDE, BLK_FORCE, BLK_TERMS, CTX_HEIGHT, \
    CTX_LAT, CTX_LON, CTX_THETA, CTX_U, \
    FORCE_TETHER_SIGN


@njit
def spin_angle(t, ab):
    """psi(t) (rad), unwrapped."""
    return ab[ATT_SPIN_ANGLE0] + ab[ATT_SPIN_RATE] * t


@njit
def spin_direction(psi, r, v, sign):
    """u_t = sign (cos psi e_r + sin psi e_t)."""
    er, et, en, rn, hn = orbital_frame(r, v)
    c = math.cos(psi)
    s = math.sin(psi)
    return np.array([sign * (c * er[0] + s * et[0]), sign * (c * er[1] + s * et[1]), sign * (c * er[2] + s * et[2])])


@njit
def spinning_accel(t, r, v, blocks):
    """Acceleration of the centre of mass: the registered terms along the spinning u_t, the
    direction-dependent ones averaged over a turn when ATT_SPIN_POINTS > 0."""
    ab = blocks[BLK_ATTITUDE]
    sign = blocks[BLK_FORCE][FORCE_TETHER_SIGN]
    psi = spin_angle(t, ab)
    u0 = spin_direction(psi, r, v, sign)
    ctx = force_context(t, r, u0[0], u0[1], u0[2], blocks)
    m = int(ab[ATT_SPIN_POINTS])
    on = blocks[BLK_TERMS]
    a = np.zeros(3)
    for i in range(N_TERMS):
        if on[i] != 0.0:
            if m <= 0 or i == TERM_GRAVITY:
                a += term_accel(i, t, r, v, ctx, blocks)
            else:
                acc = np.zeros(3)
                for k in range(m):
                    u = spin_direction(psi + 2.0 * math.pi * k / m, r, v, sign)
                    ctx_k = (ctx[CTX_THETA], ctx[CTX_LAT], ctx[CTX_LON], ctx[CTX_HEIGHT], u[0], u[1], u[2])
                    acc += term_accel(i, t, r, v, ctx_k, blocks)
                a += acc / m
    return a


@njit(inline="always")
def derivative(t, y, blocks, dy):
    """dy/dt of [r, v], written into ``dy`` (6,); returns its status (force_sum.force_status)."""
    a = spinning_accel(t, y[0:3], y[3:6], blocks)
    orbit_derivative(y, a[0], a[1], a[2], dy)
    if math.isfinite(a[0]) and math.isfinite(a[1]) and math.isfinite(a[2]):
        return FORCE_FINITE
    return spinning_failure(t, y[0:3], y[3:6], blocks)


@njit
def spinning_failure(t, r, v, blocks):
    """force_sum.force_failure along the spinning u_t (the failure path only)."""
    u0 = spin_direction(spin_angle(t, blocks[BLK_ATTITUDE]), r, v, blocks[BLK_FORCE][FORCE_TETHER_SIGN])
    return force_failure(t, r, v, force_context(t, r, u0[0], u0[1], u0[2], blocks), blocks)


@njit
def spin_directions(t_s, y, psi0, rate, sign, out):
    """u_t (n, 3) at the rows (t_s (n,), y (n, >= 6)) of a tether spinning from psi0 at ``rate``."""
    for k in range(t_s.size):
        u = spin_direction(psi0 + rate * t_s[k], y[k, 0:3], y[k, 3:6], sign)
        for j in range(3):
            out[k, j] = u[j]
