"""Force terms of the point-mass propagator and how a case switches them on.

A force term has one shape: a compiled kernel ``accel(t_s, r_eci, v_eci, theta, blocks) ->
a (3,)`` in m/s^2 (kernels/forces.py) and a block builder that turns the case and the
model objects into the flat float64 parameter block the kernel reads. ``FORCES`` is the
registry; ``compose`` fills the blocks for the terms a case switches on. The exudyn path
calls the same kernels, so the two paths cannot drift.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import constants as C
from . import environment
from .errors import CaseError
from .kernels import forces as kforces
from .kernels import layout as L
from .kernels.frames import gmst_rad

EMPTY = np.zeros(1)


@dataclass(frozen=True)
class ForceTerm:
    kernel: object
    enabled: object      # case -> bool
    description: str


FORCES = {
    "gravity": ForceTerm(kforces.accel_gravity, lambda case: True,
                         "Kepler, J2 or spherical harmonics (perturbations.gravity)"),
    "drag": ForceTerm(kforces.accel_drag, lambda case: case["perturbations.drag"] or case["perturbations.tether_drag"],
                      "aerodynamic drag of the satellite and, switchable, the tether (co-rotating air)"),
    "lorentz": ForceTerm(kforces.accel_lorentz, lambda case: case["perturbations.lorentz"],
                         "Lorentz force of the OML current on a tether along the local vertical"),
}


def force_block(case) -> np.ndarray:
    """Switches and scalars of blocks[BLK_FORCE] (kernels/layout.py)."""
    fb = np.zeros(L.FORCE_SIZE)
    fb[L.FORCE_GMST0] = gmst_rad(case.epoch_jd)
    fb[L.FORCE_OMEGA] = C.OMEGA_EARTH_RAD_S
    sat = case.values["satellite"]
    fb[L.FORCE_SYSTEM_MASS] = sat["mass_kg"]
    fb[L.FORCE_DRAG_COEF] = sat["drag_coefficient"] / sat["ballistic_coefficient_kg_m2"]
    fb[L.FORCE_TETHER_SIGN] = 1.0 if case["tether.deployment"] == "up" else -1.0
    fb[L.FORCE_WGS84_A] = C.WGS84_A_M
    fb[L.FORCE_WGS84_F] = C.WGS84_F
    p = case.values["perturbations"]
    fb[L.FORCE_DRAG_ON] = float(p["drag"])
    fb[L.FORCE_TETHER_DRAG_ON] = float(p["tether_drag"])
    fb[L.FORCE_LORENTZ_ON] = float(p["lorentz"])
    if p["tether_drag"]:
        fb[L.FORCE_TETHER_DRAG_AREA] = (sat["drag_coefficient"] * environment.tether_width_m(case)
                                        * environment.tether_total_length_m(case) / sat["mass_kg"])
    return fb


def compose(case) -> tuple:
    """The tuple of parameter blocks the right-hand side reads (kernels/layout.py)."""
    from .gravity import gravity_block

    p = case.values["perturbations"]
    blocks = [EMPTY] * L.N_BLOCKS
    blocks[L.BLK_FORCE] = force_block(case)
    if p["gravity"] == "harmonics":
        blocks[L.BLK_GRAVITY] = gravity_block("harmonics", p["gravity_degree"], p["gravity_order"])
    else:
        blocks[L.BLK_GRAVITY] = gravity_block(p["gravity"])
    if (p["lorentz"] or p["tether_drag"]) and not case["tether.enabled"]:
        key = "perturbations.lorentz" if p["lorentz"] else "perturbations.tether_drag"
        raise CaseError(case.path, key, "needs a tether (tether.enabled = true or tether.model)")
    if environment.needs_environment(case):
        blocks[L.BLK_MAGNETIC] = environment.magnetic_block(case)
        blocks[L.BLK_IONOSPHERE], blocks[L.BLK_ATMOSPHERE] = environment.density_blocks(case)
    if case["tether.enabled"]:
        blocks[L.BLK_ELECTRICAL] = environment.electrical_block(case)
    return tuple(np.ascontiguousarray(b, dtype=np.float64) for b in blocks)
