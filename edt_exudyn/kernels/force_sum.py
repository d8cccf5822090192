"""The sum of the registered force terms (edt_exudyn/forces.py FORCES), for any compiled
attitude model. The tuple of term kernels is read from the registry when this module is
imported; the kernel cache key includes the registry's source (kernels/jit.py)."""
import math

import numpy as np
from numba import literal_unroll

from ..forces import FORCES
from .forces import geodetic_position
from .jit import njit
from .layout import BLK_FORCE, BLK_TERMS, CTX_HEIGHT, CTX_LAT, CTX_LON, CTX_SIZE, CTX_THETA, CTX_U, FORCE_GMST0, \
    FORCE_NEEDS_GEODETIC, FORCE_OMEGA

TERM_KERNELS = tuple(term.kernel for term in FORCES.values())


@njit
def force_context(t, r, u, blocks):
    """The context of the force terms at (t, r) for a tether along ``u``: the Earth angle, the
    geodetic position (one conversion per evaluation, only when a switched-on term reads it)."""
    fb = blocks[BLK_FORCE]
    ctx = np.zeros(CTX_SIZE)
    ctx[CTX_THETA] = fb[FORCE_GMST0] + fb[FORCE_OMEGA] * t
    if fb[FORCE_NEEDS_GEODETIC] != 0.0:
        lat, lon, h = geodetic_position(r, ctx[CTX_THETA], fb)
        ctx[CTX_LAT] = lat
        ctx[CTX_LON] = lon
        ctx[CTX_HEIGHT] = h
    else:
        ctx[CTX_HEIGHT] = math.nan
    for j in range(3):
        ctx[CTX_U + j] = u[j]
    return ctx


@njit
def total_accel(t, r, v, ctx, blocks):
    """Sum of the switched-on terms' accelerations (m/s^2)."""
    on = blocks[BLK_TERMS]
    a = np.zeros(3)
    i = 0
    for term in literal_unroll(TERM_KERNELS):
        if on[i] != 0.0:
            a += term(t, r, v, ctx, blocks)
        i += 1
    return a
