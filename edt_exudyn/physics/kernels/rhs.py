"""The right-hand side every compiled integration loop calls: ``derivative(t, y, blocks, dy)``,
the compiled attitude model named by blocks[BLK_FORCE][FORCE_ATTITUDE], and its
``stop_event(y, blocks)``, both generated from the registry into physics/kernels/_generated_attitudes.py
(edt_exudyn/engine/dispatch.py).

Why a module of its own: the loop sources (integrators.py, rk45.py, radau.py) import these two
names from here, and physics/kernels/loops.py loads the same sources again with this module replaced
by one attitude model's own kernels, so that a run compiles its model's loops only.
"""
from edt_exudyn.physics.kernels._generated_attitudes import derivative, stop_event # noqa: F401
