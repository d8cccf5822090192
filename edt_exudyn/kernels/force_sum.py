"""The sum of the registered force terms (edt_exudyn/forces.py FORCES), for any compiled
attitude model. The tuple of term kernels is read from the registry when this module is
imported; the kernel cache key includes the registry's source (kernels/jit.py).

The context is a tuple (CTX_* in kernels/layout.py), not an array, and the sum is kept in
scalars: the right-hand side is called ~10^5 times per simulated day, and a heap
allocation costs about as much as a Kepler acceleration.
"""
import math

from numba import literal_unroll

from ..forces import FORCES
from .forces import geodetic_position
from .jit import njit
from .layout import BLK_FORCE, BLK_TERMS, FORCE_GMST0, FORCE_NEEDS_GEODETIC, FORCE_OMEGA

TERM_KERNELS = tuple(term.kernel for term in FORCES.values())


@njit
def force_context(t, r, ux, uy, uz, blocks):
    """The context of the force terms at (t, r) for a tether along (ux, uy, uz): the Earth
    angle, the geodetic position (one conversion per evaluation, only when a switched-on
    term reads it) and u_t."""
    fb = blocks[BLK_FORCE]
    theta = fb[FORCE_GMST0] + fb[FORCE_OMEGA] * t
    if fb[FORCE_NEEDS_GEODETIC] != 0.0:
        lat, lon, h = geodetic_position(r, theta, fb)
    else:
        lat, lon, h = 0.0, 0.0, math.nan
    return (theta, lat, lon, h, ux, uy, uz)


@njit
def total_accel(t, r, v, ctx, blocks):
    """Sum of the switched-on terms' accelerations (m/s^2), as (ax, ay, az)."""
    on = blocks[BLK_TERMS]
    ax = 0.0
    ay = 0.0
    az = 0.0
    i = 0
    for term in literal_unroll(TERM_KERNELS):
        if on[i] != 0.0:
            a = term(t, r, v, ctx, blocks)
            ax += a[0]
            ay += a[1]
            az += a[2]
        i += 1
    return ax, ay, az
