"""The point-mass system with its tether aligned with the local vertical (ALV): the state
is the centre of mass's inertial position and velocity, y = [r, v] (physics/kernels/layout.py)."""
import math

from edt_exudyn.physics.kernels.force_sum import force_context, force_status, orbit_derivative, total_accel
from edt_exudyn.physics.kernels.jit import njit
from edt_exudyn.physics.kernels.layout import BLK_FORCE, FORCE_TETHER_SIGN


@njit(inline="always")
def derivative(t, y, blocks, dy):
    """dy/dt of [r, v], written into ``dy`` (6,); returns its status (force_sum.force_status)."""
    r = y[0:3]
    v = y[3:6]
    # u_t = +r/|r| deployed up, -r/|r| down (physics/kernels/forces.tether_direction)
    k = blocks[BLK_FORCE][FORCE_TETHER_SIGN] / math.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2])
    ctx = force_context(t, r, k * y[0], k * y[1], k * y[2], blocks)
    ax, ay, az = total_accel(t, r, v, ctx, blocks)
    orbit_derivative(y, ax, ay, az, dy)
    return force_status(t, r, v, ctx, blocks, ax, ay, az)
