"""The right-hand side every compiled integrator calls: ``derivative(t, y, blocks, dy)``
dispatches to the compiled attitude model named by blocks[BLK_FORCE][FORCE_ATTITUDE]
(edt_exudyn/attitude.py ATTITUDES, compiled entries in registry order)."""
from numba import literal_unroll

from ..attitude import compiled_derivatives
from .jit import njit
from .layout import BLK_FORCE, FORCE_ATTITUDE

DERIVATIVES = compiled_derivatives()


@njit
def derivative(t, y, blocks, dy):
    kind = int(blocks[BLK_FORCE][FORCE_ATTITUDE])
    i = 0
    for model_derivative in literal_unroll(DERIVATIVES):
        if i == kind:
            model_derivative(t, y, blocks, dy)
        i += 1
