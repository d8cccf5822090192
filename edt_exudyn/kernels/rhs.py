"""The right-hand side every compiled integrator calls: ``derivative(t, y, blocks, dy)``
dispatches to the compiled attitude model named by blocks[BLK_FORCE][FORCE_ATTITUDE]
(edt_exudyn/attitude.py ATTITUDES, compiled entries in registry order)."""
from numba import literal_unroll

from ..attitude import compiled_derivatives, compiled_events
from .jit import njit
from .layout import BLK_FORCE, FORCE_ATTITUDE

DERIVATIVES = compiled_derivatives()


@njit
def _never(y, blocks):
    return False


EVENTS = tuple(_never if e is None else e for e in compiled_events())


@njit
def derivative(t, y, blocks, dy):
    kind = int(blocks[BLK_FORCE][FORCE_ATTITUDE])
    i = 0
    for model_derivative in literal_unroll(DERIVATIVES):
        if i == kind:
            model_derivative(t, y, blocks, dy)
        i += 1


@njit
def stop_event(y, blocks):
    """The compiled attitude model's own stop (e.g. a rigid bar that tumbled): True ends the run,
    located like the altitude stop (kernels/integrators._altitude)."""
    kind = int(blocks[BLK_FORCE][FORCE_ATTITUDE])
    i = 0
    fired = False
    for model_event in literal_unroll(EVENTS):
        if i == kind:
            fired = model_event(y, blocks)
        i += 1
    return fired
