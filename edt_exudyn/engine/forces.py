"""Force terms and how a case switches them on: the registry both the point-mass and the
flexible paths read.

``FORCES`` is the registry the engine reads. A term is a compiled kernel
``accel(t_s, r_eci, v_eci, ctx, blocks) -> a (3,)`` in m/s^2 (physics/kernels/forces.py; ``ctx`` is
described in physics/kernels/layout.py) plus one :class:`ForceTerm` that declares all the engine needs
of it: the case switches that turn it on, whether it needs the environment tables, the
geodetic position or a tether, and its form on the flexible tether (``flexible``):

- a compiled distributed form ``<name>_loads(t_s, x, v, P, V, blocks, receivers, receiver_xi,
  mass, params, state, forces, diag, electrics, reuse)`` that adds its forces on the load points
  (physics/kernels/tether_forces.py: the segment-wise Lorentz force, the satellite and tether drag);
- ``PER_MASS``: the point kernel itself at every load point, times the mass the point stands
  for (a field or a uniform acceleration: each point is a point mass);
- ``BUILT_IN``: the flexible model carries it itself (gravity: the central term in exudyn's
  C++ connectors, the rest in physics/kernels/tether_loads.generalized_loads);
- ``None``: point-mass only; a flexible run with it switched on is refused (``point_mass_only``
  says why).

The compiled sums, ``total_accel`` of the point mass and ``flexible_loads`` of the flexible
tether (physics/kernels/_generated_terms.py), are generated from this registry by
edt_exudyn/engine/dispatch.py, each term called by name behind its switch (blocks[BLK_TERMS], filled by
:func:`compose`). Adding a term is the kernel, the entry (or :func:`register` from the term's
own module), ``python -m edt_exudyn.engine.dispatch`` and its tests: the integrators, the flexible
loads, the recorder and the CLI do not change.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from edt_exudyn import constants as C
from edt_exudyn.physics import environment
from edt_exudyn.errors import CaseError
from edt_exudyn.physics.kernels import forces as kforces
from edt_exudyn.physics.kernels import layout as L
from edt_exudyn.physics.kernels import tether_forces as ktether
from edt_exudyn.physics.kernels.frames import gmst_rad

EMPTY = np.zeros(1)
PER_MASS = "per_mass"      # ForceTerm.flexible: the point kernel at every load point, times its mass
BUILT_IN = "built_in"      # ForceTerm.flexible: carried by the flexible model itself (gravity)


@dataclass(frozen=True)
class ForceTerm:
    kernel: object                    # compiled accel(t_s, r, v, ctx, blocks)
    description: str
    switches: tuple = ()              # perturbations.<key> (bool) that switch it on; (): always on
    needs_geodetic: bool = False      # reads ctx's latitude, longitude and height
    needs_environment: bool = False   # reads the field, plasma or air tables (environment.DensityTables)
    needs_tether: tuple = ()          # those of its switches that need tether.enabled
    flexible: object = None           # form on the flexible tether: a compiled loads kernel, PER_MASS, BUILT_IN or None
    point_mass_only: str = ""         # flexible None: why the term has no distributed form (the refusal's reason)
    # position of the distributed form in the flexible sum (lower first, then registry order): the
    # Lorentz force before the drag, the order of the hand-written loads, keeps the runs bit-identical
    flexible_rank: int = 100
    # the case keys the term brings ("section.key" -> keys.Key: its switch, its parameters), which
    # join the case's keys (case.schema); a key of SCHEMA is never redeclared
    case_keys: dict = field(default_factory=dict, compare=False)
    # those of its keys (numbers) that the kernel reads: their SI values at
    # blocks[BLK_FORCE][parameter_slot(name, key)], after the named FORCE_* entries
    parameters: tuple = ()

    def switched_on(self, perturbations: dict) -> bool:
        """On for these perturbations values (the case's ``values["perturbations"]``)."""
        return not self.switches or any(perturbations[k] for k in self.switches)

    def enabled(self, case) -> bool:
        return self.switched_on(case.values["perturbations"])


FORCES = {
    "gravity": ForceTerm(kforces.accel_gravity, "Kepler, J2 or spherical harmonics (perturbations.gravity)",
                         flexible=BUILT_IN),
    "drag": ForceTerm(kforces.accel_drag, "aerodynamic drag of the satellite and, switchable, the tether "
                      "(co-rotating air)", switches=("drag", "tether_drag"), needs_geodetic=True,
                      needs_environment=True, needs_tether=("tether_drag",), flexible=ktether.drag_loads,
                      flexible_rank=1),
    "lorentz": ForceTerm(kforces.accel_lorentz, "Lorentz force of the OML current on a straight tether along the "
                         "attitude's u_t; segment-wise on the flexible tether", switches=("lorentz",),
                         needs_geodetic=True, needs_environment=True, needs_tether=("lorentz",),
                         flexible=ktether.lorentz_loads, flexible_rank=0),
}


def register(name: str, term: ForceTerm):
    """Add a force term from its own module (then ``python -m edt_exudyn.engine.dispatch``, as for an entry
    written here: every run refuses generated dispatch that does not match FORCES)."""
    if not name.isidentifier() or name in FORCES:
        raise ValueError(f"force term name {name!r}: must be a new Python identifier (have {', '.join(FORCES)})")
    if term.flexible is None and not term.point_mass_only:
        raise ValueError(f"force term {name!r}: give its flexible form or say why it is point-mass only")
    undeclared = [k for k in term.parameters if k not in term.case_keys]
    if undeclared:
        raise ValueError(f"force term {name!r}: parameters {undeclared} are not among its case_keys")
    FORCES[name] = term


def parameter_slot(name: str, key: str) -> int:
    """The index in blocks[BLK_FORCE] of the registered term ``name``'s parameter ``key`` (one of
    its ``parameters``): after FORCE_SIZE, the terms' parameters in registry order, so a term's
    slots stay where they are when later terms register."""
    before = 0
    for other, term in FORCES.items():
        if other == name:
            return L.FORCE_SIZE + before + term.parameters.index(key)
        before += len(term.parameters)
    raise KeyError(f"no force term {name!r}")


def flexible_order() -> list:
    """The names of the terms with a distributed form, in the order the flexible sum adds them."""
    names = list(FORCES)
    own = [n for n in names if FORCES[n].flexible is not None and FORCES[n].flexible != BUILT_IN]
    return sorted(own, key=lambda n: (FORCES[n].flexible_rank, names.index(n)))


def needs_environment(perturbations: dict) -> bool:
    """A switched-on term reads the environment tables (case.needs_environment)."""
    return any(t.needs_environment and t.switched_on(perturbations) for t in FORCES.values())


def check_terms(path, values: dict, flexible: bool):
    """The switched-on terms' checks at case load (case.load_case): a switch that needs a tether
    has one, and a flexible run (``flexible``: the attitude model's declaration) has no
    point-mass-only term. CaseError naming the key and the reason."""
    p, attitude = values["perturbations"], values["tether"]["attitude"]
    for name, term in FORCES.items():
        if not term.switched_on(p):
            continue
        for key in term.needs_tether:
            if p[key] and not values["tether"]["enabled"]:
                raise CaseError(path, f"perturbations.{key}", "needs a tether (tether.enabled = true or tether.model)")
        if flexible and term.flexible is None:
            on = [f"perturbations.{k}" for k in term.switches if p[k]]
            raise CaseError(path, on[0] if on else "tether.attitude",
                            f"the force term {name!r} acts on a point mass only ({term.point_mass_only}): switch it "
                            f"off or choose a point-mass attitude, not the flexible {attitude!r}")


def terms_block(case) -> np.ndarray:
    """blocks[BLK_TERMS]: 1.0 for every registered term the case switches on, in FORCES order."""
    return np.array([1.0 if term.enabled(case) else 0.0 for term in FORCES.values()])


def force_block(case) -> np.ndarray:
    """Switches and scalars of blocks[BLK_FORCE] (physics/kernels/layout.py)."""
    from edt_exudyn.engine.attitude import attitude_index

    fb = np.zeros(L.FORCE_SIZE + sum(len(term.parameters) for term in FORCES.values()))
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
    for name, term in FORCES.items():
        for key in term.parameters:
            fb[parameter_slot(name, key)] = case.si_value(key)
    return fb


def compose(case) -> tuple:
    """The tuple of parameter blocks the right-hand side reads (physics/kernels/layout.py), their
    environment tables at their first window (a run whose tables grow with it takes them
    from :func:`compose_with_tables`, or context.build_context)."""
    return compose_with_tables(case)[0]


def compose_with_tables(case) -> tuple:
    """(blocks as :func:`compose`, the environment.DensityTables that made their table windows,
    or None when the case needs no environment)."""
    from edt_exudyn.physics.gravity import gravity_block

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
    from edt_exudyn.engine.attitude import ATTITUDES
    model = ATTITUDES[case.tether.attitude]
    if model.parameters is not None:
        blocks[L.BLK_ATTITUDE] = model.parameters(case, blocks)
    if case.tether.thermal:               # the temperature follows the model's state (physics/kernels/thermal_loop.py)
        from edt_exudyn.physics.thermal import thermal_block
        blocks[L.BLK_THERMAL] = thermal_block(case, model.state_size, model.thermal_axis)
    return tuple(np.ascontiguousarray(b, dtype=np.float64) for b in blocks), tables
