"""Force terms of the compiled path and how a case switches them on.

``FORCES`` is the registry the engine reads: the compiled sum (kernels/force_sum.py, generated
from this registry by edt_exudyn/dispatch.py) adds, in this order, the kernel of every term
whose switch (blocks[BLK_TERMS], filled by :func:`compose`) is on.
A term is a compiled kernel ``accel(t_s, r_eci, v_eci, ctx, blocks) -> a (3,)`` in m/s^2
(kernels/forces.py; ``ctx`` is described in kernels/layout.py) plus one entry here. Adding
a term is the kernel, the entry, ``python -m edt_exudyn.dispatch`` and its tests: the
integrators, the recorder and the CLI do not change. The exudyn path calls the same kernels,
so the two paths cannot drift.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import constants as C
from . import environment
from .kernels import forces as kforces
from .kernels import layout as L
from .kernels.frames import gmst_rad

EMPTY = np.zeros(1)


@dataclass(frozen=True)
class ForceTerm:
    kernel: object                    # compiled accel(t_s, r, v, ctx, blocks)
    enabled: Callable                 # case -> bool
    needs_geodetic: bool              # reads ctx's latitude, longitude and height
    description: str


FORCES = {
    "gravity": ForceTerm(kforces.accel_gravity, lambda case: True, False,
                         "Kepler, J2 or spherical harmonics (perturbations.gravity)"),
    "drag": ForceTerm(kforces.accel_drag, lambda case: case.perturbations.drag or case.perturbations.tether_drag, True,
                      "aerodynamic drag of the satellite and, switchable, the tether (co-rotating air)"),
    "lorentz": ForceTerm(kforces.accel_lorentz, lambda case: case.perturbations.lorentz, True,
                         "Lorentz force of the OML current on a straight tether along the attitude's u_t"),
}


def terms_block(case) -> np.ndarray:
    """blocks[BLK_TERMS]: 1.0 for every registered term the case switches on, in FORCES order."""
    return np.array([1.0 if term.enabled(case) else 0.0 for term in FORCES.values()])


def force_block(case) -> np.ndarray:
    """Switches and scalars of blocks[BLK_FORCE] (kernels/layout.py)."""
    from .attitude import attitude_index

    fb = np.zeros(L.FORCE_SIZE)
    fb[L.FORCE_GMST0] = gmst_rad(case.epoch_jd)
    fb[L.FORCE_OMEGA] = C.OMEGA_EARTH_RAD_S
    sat = case.satellite
    fb[L.FORCE_SYSTEM_MASS] = sat.mass_kg
    fb[L.FORCE_DRAG_COEF] = sat.drag_coefficient / sat.ballistic_coefficient_kg_m2
    fb[L.FORCE_TETHER_SIGN] = 1.0 if case.tether.deployment == "up" else -1.0
    fb[L.FORCE_WGS84_A] = C.WGS84_A_M
    fb[L.FORCE_WGS84_F] = C.WGS84_F
    p = case.perturbations
    fb[L.FORCE_DRAG_ON] = float(p.drag)
    fb[L.FORCE_TETHER_DRAG_ON] = float(p.tether_drag)
    fb[L.FORCE_NEEDS_GEODETIC] = float(any(t.enabled(case) and t.needs_geodetic for t in FORCES.values()))
    fb[L.FORCE_ATTITUDE] = attitude_index(case.tether.attitude)
    if p.tether_drag:
        fb[L.FORCE_TETHER_DRAG_AREA] = (sat.drag_coefficient * case.tether_drag_width_m
                                        * case.tether_total_length_m / sat.mass_kg)
    return fb


def check_dispatch():
    """Refuse to run with generated dispatch (kernels/_generated_*.py, written by
    edt_exudyn/dispatch.py) that does not match the registries, a registry entry added or removed
    without regenerating: the kernels they call, in registry order."""
    from .attitude import ATTITUDES, compiled_derivatives, compiled_events
    from .kernels import _generated_attitudes as GA
    from .kernels import _generated_terms as GT

    if (GT.TERM_NAMES != tuple(FORCES) or GT.TERM_KERNELS != tuple(t.kernel for t in FORCES.values())
            or GA.COMPILED_NAMES != tuple(n for n, m in ATTITUDES.items() if m.compiled)
            or GA.DERIVATIVES != compiled_derivatives() or GA.EVENTS != compiled_events()):
        raise RuntimeError("the generated kernel dispatch does not match forces.FORCES / attitude.ATTITUDES: "
                           "run `python -m edt_exudyn.dispatch` (docs/extending.md)")


def compose(case) -> tuple:
    """The tuple of parameter blocks the right-hand side reads (kernels/layout.py), their
    environment tables at their first window (a run whose tables grow with it takes them
    from :func:`compose_with_tables`, or context.build_context)."""
    return compose_with_tables(case)[0]


def compose_with_tables(case) -> tuple:
    """(blocks as :func:`compose`, the environment.DensityTables that made their table windows,
    or None when the case needs no environment)."""
    from .gravity import gravity_block

    check_dispatch()

    p = case.perturbations
    blocks = [EMPTY] * L.N_BLOCKS
    blocks[L.BLK_FORCE] = force_block(case)
    blocks[L.BLK_TERMS] = terms_block(case)
    if p.gravity == "harmonics":
        blocks[L.BLK_GRAVITY] = gravity_block("harmonics", p.gravity_degree, p.gravity_order)
    else:
        blocks[L.BLK_GRAVITY] = gravity_block(p.gravity)
    tables = None
    if case.needs_environment:
        blocks[L.BLK_MAGNETIC] = environment.magnetic_block(case)
        tables = environment.DensityTables(case)
        blocks[L.BLK_IONOSPHERE], blocks[L.BLK_ATMOSPHERE], _ = tables.blocks_for(0.0, 0.0)
    if case.tether.enabled:
        blocks[L.BLK_ELECTRICAL] = environment.electrical_block(case)
    from .attitude import ATTITUDES
    model = ATTITUDES[case.tether.attitude]
    if model.parameters is not None:
        blocks[L.BLK_ATTITUDE] = model.parameters(case, blocks)
    return tuple(np.ascontiguousarray(b, dtype=np.float64) for b in blocks), tables
