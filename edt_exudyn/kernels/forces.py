"""The right-hand side of the point-mass propagator: the sum of the force terms a case
switches on (see edt_exudyn/forces.py for the registry and the term shape).

Every term has the shape ``accel_<name>(t_s, r_eci, v_eci, theta, blocks) -> a (3,)`` in
m/s^2; ``derivative`` adds the terms whose switch is set in ``blocks[BLK_FORCE]``.
"""
import numpy as np

from .gravity_sh import gravity_accel_eci
from .jit import njit
from .layout import BLK_FORCE, BLK_GRAVITY, FORCE_GMST0, FORCE_OMEGA


@njit
def accel_gravity(t_s, r, v, theta, blocks):
    """Gravity: Kepler, J2 or spherical harmonics (physics.md, Gravity)."""
    return gravity_accel_eci(r, theta, blocks[BLK_GRAVITY])


@njit
def derivative(t, y, blocks, dy):
    """dy/dt of the point-mass state, written into ``dy`` (6,)."""
    fb = blocks[BLK_FORCE]
    theta = fb[FORCE_GMST0] + fb[FORCE_OMEGA] * t
    r = y[0:3]
    v = y[3:6]
    a = accel_gravity(t, r, v, theta, blocks)
    dy[0] = y[3]
    dy[1] = y[4]
    dy[2] = y[5]
    dy[3] = a[0]
    dy[4] = a[1]
    dy[5] = a[2]
