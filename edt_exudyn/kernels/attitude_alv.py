"""The point-mass system with its tether aligned with the local vertical (ALV): the state
is the centre of mass's inertial position and velocity, y = [r, v] (kernels/layout.py)."""
from .force_sum import force_context, total_accel
from .forces import tether_direction
from .jit import njit
from .layout import BLK_FORCE


@njit
def derivative(t, y, blocks, dy):
    """dy/dt of [r, v], written into ``dy`` (6,)."""
    r = y[0:3]
    v = y[3:6]
    ctx = force_context(t, r, tether_direction(r, blocks[BLK_FORCE]), blocks)
    a = total_accel(t, r, v, ctx, blocks)
    dy[0] = y[3]
    dy[1] = y[4]
    dy[2] = y[5]
    dy[3] = a[0]
    dy[4] = a[1]
    dy[5] = a[2]
