"""From a case to the flexible tether: the model, its loads and the built exudyn system.

- ``satellite.mass_kg`` is the total system mass M_s (docs/physics.md: the point-mass path's mass):
  the mother satellite gets M_s - m_tether - m_end, so the orbit carries the same mass as on the
  point-mass path.
- Tether: ``tether.length_m`` + ``electric.insulated_length_m`` long (the whole conductor), cross
  section from the tape or round dimensions, mass per length rho A, EA from
  ``tether.youngs_modulus_Pa``, bending stiffness E I_min (ANCF only), N = ``tether.elements``,
  ``tether.deployment``, axial material damping ``tether.damping_ratio`` (of the first axial
  mode, builder.FlexibleTetherModel), lateral damping ``tether.lateral_damping_ratio`` (below),
  initial libration ``tether.libration_*_deg``; started straight, pre-stretched and turning with
  the orbit (builder.py), its centre of mass at y0, or (``tether.initial_shape = "equilibrium"``)
  in the static bow under the loads at t = 0 (statics.py; a case whose tether cannot hold them
  taut is refused). The default stays "straight": it needs no taut equilibrium (a light end mass
  under the full current has none) and keeps earlier runs and benchmarks as they were; a start
  with the full current and no ramp should take "equilibrium" (the straight one rings the string
  modes with the static bow as amplitude, tests/test_flexible_dynamics.py).
- End bodies: the mother's inertia tensor and tether attachment point from the satellite model
  (``satellite.inertia_kg_m2``, ``satellite.tether_attachment_m``), the end mass's from the tether
  model (``tether.end_inertia_kg_m2``, ``tether.end_attachment_m``), in the body frames of
  builder.FlexibleTetherModel (x along the tether towards the end mass at the start).

Loads (``FlexibleLoads``: one compiled call per right-hand-side evaluation, physics/kernels/tether_loads.py
``generalized_loads``)
- Central gravity in C++ (builder.py); J2 or the harmonics (``perturbations.gravity``) expanded to
  first order about the centre of mass (exact total force, relative error ~(L/r)^2 across it).
- The force terms of forces.FORCES that the case switches on, each by its distributed form
  (physics/kernels/tether_forces.py; generated dispatch ``flexible_loads``); a term with none is refused
  at case load (forces.check_terms). Of the shipped ones:
- Lorentz force (``perturbations.lorentz``): the tether's polyline (lumped: the chain points; ANCF:
  the cable nodes) goes to the segment-wise OML solver with each segment's own direction, relative
  velocity, field B_k and density N0_k (expansions about the centre with 8 segments or more);
  segment k's force J0_k u_k x B_k goes to its two receiving points with the weights that keep its
  total and first moment (so the torque is kept too). The current is the switch
  (physics/tether/control.py) times the start ramp min(1, t / ``electric.current_ramp_s``).
- Drag (``perturbations.drag``) on the mother, tether drag per segment (``perturbations.tether_drag``).
- Lateral damping: mass-proportional damping of the motion relative to the best rigid motion
  (physics/kernels/tether_loads.add_lateral_damping), rate 2 zeta omega_1 with zeta =
  ``tether.lateral_damping_ratio`` of the first string mode omega_1 = (pi / L) sqrt(T_mid / rho A),
  T_mid the gravity-gradient tension at mid-length. A mode at omega_k gets zeta omega_1 / omega_k:
  the damping ratio falls with frequency (no growth past what the step resolves), and the rigid
  motion (orbit and libration) is not damped.
"""
from __future__ import annotations

import math

import numpy as np

from edt_exudyn.errors import CaseError
from edt_exudyn.physics.kernels import tether_loads as TL
from edt_exudyn.physics.kernels._generated_terms import FLEXIBLE_TERMS
from edt_exudyn.physics.kernels.gravity_sh import KIND_KEPLER
from edt_exudyn.physics.kernels.layout import (BLK_FORCE, BLK_GRAVITY, BLK_IONOSPHERE, BLK_MAGNETIC, BLK_TERMS, FORCE_GMST0,
                                               FORCE_OMEGA, GRAVITY_KIND)
from edt_exudyn.physics.tether.builder import FlexibleTetherModel, build
from edt_exudyn.physics.tether.relative_frame import ComFrame
from edt_exudyn.physics.tether.statics import StaticsError, equilibrium_shape

OML_RTOL = 1e-7          # integrator tolerance of the segment-wise OML solver (i_av to ~1e-8)


def _inertia(values):
    """Principal moments (3 values) or a row-major tensor (9 values) -> what the model takes."""
    v = tuple(float(x) for x in values)
    return v if len(v) == 3 else (v[0:3], v[3:6], v[6:9])


def tether_model(case) -> FlexibleTetherModel:
    """The FlexibleTetherModel of a case (module docstring: masses, lengths, stiffness, bodies)."""
    t, sat = case.tether, case.satellite
    area = case.tether_geometry.area_m2      # the one tether geometry of the case
    if t.cross_section == "tape":
        inertia = t.width_m * t.thickness_m ** 3 / 12.0
    else:
        inertia = math.pi * t.radius_m ** 4 / 4.0
    length = case.tether_total_length_m
    tether_mass = t.density_kg_m3 * area * length
    mother = sat.mass_kg - tether_mass - t.end_mass_kg
    if not mother > 0.0:
        raise CaseError(case.path, "tether.end_mass_kg",
                        f"satellite.mass_kg ({sat.mass_kg:g} kg, the whole system) must exceed the "
                        f"tether ({tether_mass:.3g} kg) plus the end mass ({t.end_mass_kg:g} kg)")
    try:
        return FlexibleTetherModel(
            mother_mass_kg=mother, end_mass_kg=t.end_mass_kg, length_m=length, area_m2=area,
            density_kg_m3=t.density_kg_m3, youngs_modulus_Pa=t.youngs_modulus_Pa,
            axial_damping_ratio=t.damping_ratio,
            bending_stiffness_N_m2=t.youngs_modulus_Pa * inertia if t.attitude == "ancf" else 0.0,
            elements=t.elements, discretisation=t.attitude, deployment=t.deployment,
            mother_inertia_kg_m2=_inertia(sat.inertia_kg_m2), end_inertia_kg_m2=_inertia(t.end_inertia_kg_m2),
            mother_attachment_m=tuple(sat.tether_attachment_m), end_attachment_m=tuple(t.end_attachment_m))
    except ValueError as exc:
        name = str(exc).split("`")[1] if "`" in str(exc) else ""
        key = {"mother_inertia_kg_m2": "satellite.inertia_kg_m2", "end_inertia_kg_m2": "tether.end_inertia_kg_m2",
               "mother_attachment_m": "satellite.tether_attachment_m",
               "end_attachment_m": "tether.end_attachment_m"}.get(name, "tether")
        raise CaseError(case.path, key, str(exc)) from None


def first_string_mode_rad_s(model, mu, radius_m):
    """omega_1 = (pi / L) sqrt(T_mid / rho A) of the taut string, T_mid the gravity-gradient
    tension at mid-length, 3 n^2 [m_end (L - s_c) + rho A ((L - s_c)^2 - (L/2 - s_c)^2) / 2]."""
    n2 = mu / radius_m ** 3
    big_l, rho_a = model.length_m, model.mass_per_length_kg_m
    s_c = (model.end_mass_kg * big_l + model.tether_mass_kg * big_l / 2) / model.total_mass_kg
    tension = 3.0 * n2 * (model.end_mass_kg * (big_l - s_c) + 0.5 * rho_a * ((big_l - s_c) ** 2 - (big_l / 2 - s_c) ** 2))
    return math.pi / big_l * math.sqrt(max(tension, 0.0) / rho_a)


class FlexibleLoads:
    """The ``extra_loads`` hook of a case: one compiled ``generalized_loads`` call per evaluation.

    ``calls`` counts evaluations and ``times`` (when ``record`` is set) keeps their t_s;
    ``state[S_CURRENT_ON]`` is the current switch (1 on, 0 off), written by physics/tether/control.py.
    ``forces`` holds the point forces of the last evaluation.

    Within one step of the implicit solver (``generalized(..., same_step=True)``, set by
    solve.simulate) the Newton iterations after the first one at a time t reuse that first call's
    OML solution (each segment's J0, J1 and B, ``oml_solution``) and recompute everything else: the
    iterations differ from the predicted state by the Newton correction (~1e-4 m at 0.5 s), which
    changes the current by ~1e-9 of itself, far below the OML tolerance (1e-7), while the OML solve
    is ~3/4 of a load call (measured: 50 of 70 us).
    """

    def __init__(self, case, blocks, *, exact_fields=False, rtol=OML_RTOL, lateral_rate=0.0, tables=None):
        sat = case.satellite
        self.blocks = blocks
        self.tables = tables        # environment.DensityTables whose windows ``blocks`` hold, or None
        self.params = np.zeros(TL.P_SIZE)
        self.params[TL.P_SAT_CDA] = sat.drag_coefficient * sat.mass_kg / sat.ballistic_coefficient_kg_m2
        self.params[TL.P_TETHER_CDW] = sat.drag_coefficient * case.tether_drag_width_m
        self.params[TL.P_RTOL] = rtol
        self.params[TL.P_EXACT_FIELDS] = float(exact_fields)
        self.params[TL.P_RAMP_S] = case.electric.current_ramp_s
        self.params[TL.P_LATERAL_RATE] = lateral_rate
        self.state = np.array([math.nan, 1.0])
        self.diag = np.zeros(TL.D_SIZE)
        self.calls = 0
        self.record = False
        self.times = []
        # the switched-on force terms' distributed forms (forces.FORCES, blocks[BLK_TERMS]) or the damping
        self.active = any(blocks[BLK_TERMS][i] != 0.0 for i in FLEXIBLE_TERMS) or lateral_rate != 0.0
        # the electrical outputs need the field and plasma blocks (the environment tables)
        self.has_environment = blocks[BLK_MAGNETIC].size > 1 and blocks[BLK_IONOSPHERE].size > 1
        self.geometry = None
        self.t_electrics = math.nan    # time of the OML solution held in ``oml_solution``
        self.frame = None              # relative_frame.ComFrame: exudyn's coordinates relative to the centre of mass

    def attach(self, load_points):
        """Take the builder's load points (their polyline, receivers and masses)."""
        self.nodes = np.ascontiguousarray(load_points.tether_nodes, dtype=np.int64)
        self.receivers = np.ascontiguousarray(load_points.segment_receivers, dtype=np.int64)
        self.receiver_xi = np.ascontiguousarray(load_points.receiver_xi, dtype=float)
        self.mass = np.ascontiguousarray(load_points.mass_kg, dtype=float)
        self.forces = np.zeros((load_points.interpolation.shape[0], 3))
        self.oml_solution = np.zeros((self.nodes.size - 1, 5))

    def bind(self, ptr, cols, vals, reference, mass, gravity, gravity_mode):
        """The load object's interpolation and gravity (physics/tether/loads.py), for ``generalized``."""
        self.geometry = (ptr, cols, vals, reference, mass, gravity, int(gravity_mode))

    def generalized(self, t_s, q, q_t, theta, same_step=False):
        """Generalized forces (flat) at the nodes' displacement coordinates q, rates q_t; with
        ``same_step``, a second call at the same t reuses the first one's OML solution (class docstring).
        With a centre-of-mass ``frame``, q and q_t are relative and so are the loads (relative_frame.py)."""
        if self.frame is not None:
            return self.frame.generalized(self._generalized, t_s, q, q_t, theta, same_step)
        return self._generalized(t_s, q, q_t, theta, same_step)

    def _generalized(self, t_s, q, q_t, theta, same_step):
        self.calls += 1
        if self.record:
            self.times.append(t_s)
        reuse = same_step and t_s == self.t_electrics
        self.t_electrics = t_s
        ptr, cols, vals, reference, mass, gravity, mode = self.geometry
        return TL.generalized_loads(t_s, q, q_t, ptr, cols, vals, reference, mass, theta, gravity, mode, self.blocks,
                                    self.nodes, self.receivers, self.receiver_xi, self.params, self.state,
                                    self.forces, self.diag, self.oml_solution, reuse)

    def jacobian_terms(self):
        """In a centre-of-mass frame, the terms Newton's matrix needs at its long steps
        (relative_frame.ComFrame.jacobian: a function of q, f_ODE2, f_ODE2_t); None otherwise."""
        if self.frame is None:
            return None
        return self.frame.jacobian(float(self.params[TL.P_LATERAL_RATE]))

    def points(self, q, q_t):
        """Load-point positions and velocities (n, 3) of displacement coordinates q and rates q_t."""
        ptr, cols, vals, reference, _, _, _ = self.geometry
        x = TL.apply_interpolation(ptr, cols, vals, reference, q.reshape(-1, 3))
        v = TL.apply_interpolation(ptr, cols, vals, q_t.reshape(-1, 3), np.zeros((0, 3)))
        if self.frame is not None:     # relative coordinates: at the frame's synchronised state
            return self.frame.absolute(x, v)
        return x, v

    def __call__(self, t_s, positions, velocities):
        """Point forces (n, 3) at load points given directly (tests, outputs)."""
        TL.tether_loads(t_s, positions, velocities, self.blocks, self.nodes, self.receivers, self.receiver_xi,
                        self.mass, self.params, self.state, self.forces, self.diag, np.zeros_like(self.oml_solution),
                        False)
        return self.forces

    def electrics(self, t_s, polyline_m, polyline_velocity_m_s, cm_state=None):
        """diag (D_*) and E_k (N,) of the polyline at one instant (outputs), the current applied.
        cm_state: (position, velocity) of the centre of mass, the current law's context as in the
        run (None: the emitter end's)."""
        n = polyline_m.shape[0] - 1
        diag = np.zeros(TL.D_SIZE)
        ek = np.full(n, np.nan)
        if not self.has_environment:
            return diag, ek
        B, N0, vrel = np.empty((n, 3)), np.empty(n), np.empty((n, 3))
        J0, J1, ek = np.empty(n), np.empty(n), np.empty(n)
        P = np.ascontiguousarray(polyline_m, dtype=float)
        V = np.ascontiguousarray(polyline_velocity_m_s, dtype=float)
        r_law, v_law = (P[0], V[0]) if cm_state is None else (np.ascontiguousarray(c, dtype=float) for c in cm_state)
        TL.segment_electrics_at(t_s, P, V, r_law, v_law, self.blocks, self.params[TL.P_RTOL],
                                self.params[TL.P_EXACT_FIELDS] != 0.0, self.state[TL.S_PHI0], B, N0, vrel, J0, J1,
                                ek, diag)
        scale = TL.current_factor(t_s, self.params, self.state)
        TL.scale_current(diag, scale)
        return diag, ek


def _static_loads(loads, blocks):
    """(point_loads, perturbing_gravity) of statics.equilibrium_shape at t = 0: the case's loads
    (tether_loads, without the lateral damping, which the rigid motion does not feel) on the
    statics' chain, and its non-central gravity."""
    if loads.tables is not None:           # the environment tables' window at the start
        blocks = loads.tables.update(0.0, blocks, 1.0)[0]
    params = loads.params.copy()
    params[TL.P_LATERAL_RATE] = 0.0
    state = loads.state.copy()
    theta = float(blocks[BLK_FORCE][FORCE_GMST0])
    gravity = np.ascontiguousarray(blocks[BLK_GRAVITY], dtype=float)

    def point_loads(x, v):
        n = x.shape[0]
        forces, diag = np.zeros((n, 3)), np.zeros(TL.D_SIZE)
        receivers = np.column_stack([np.arange(n - 1), np.arange(1, n)]).astype(np.int64)
        TL.tether_loads(0.0, np.ascontiguousarray(x), np.ascontiguousarray(v), blocks, np.arange(n, dtype=np.int64),
                        receivers, np.array([0.0, 1.0]), np.ones(n), params, state, forces, diag,
                        np.zeros((n - 1, 5)), False)
        return forces

    def perturbing_gravity(x, mass):
        return TL.perturbing_gravity_forces(np.ascontiguousarray(x), theta, np.ascontiguousarray(mass), gravity)
    non_central = int(gravity[GRAVITY_KIND]) != KIND_KEPLER
    return point_loads, perturbing_gravity if non_central else None


def build_case_system(case, blocks, y0, *, exact_fields=False, gravity_expansion="linear", rtol=OML_RTOL,
                      tables=None):
    """(model, mbs, handles, loads) of a case at the centre-of-mass state y0 (6,); ``tables`` the
    environment.DensityTables whose windows ``blocks`` hold (the run context's), or None."""
    model = tether_model(case)
    gravity = blocks[BLK_GRAVITY]
    mu = float(gravity[1])
    zeta = case.tether.lateral_damping_ratio
    rate = 2.0 * zeta * first_string_mode_rad_s(model, mu, float(np.linalg.norm(y0[:3]))) if zeta > 0.0 else 0.0
    loads = FlexibleLoads(case, blocks, exact_fields=exact_fields, rtol=rtol, lateral_rate=rate, tables=tables)
    t = case.tether
    libration = (math.degrees(t.libration_inplane_rad), math.degrees(t.libration_outplane_rad))
    shape = None
    if t.initial_shape == "equilibrium":
        try:
            shape = equilibrium_shape(model, y0[:3], y0[3:], libration, mu, *_static_loads(loads, blocks))
        except StaticsError as exc:
            raise CaseError(case.path, "tether.initial_shape",
                            f"{exc}; start 'straight' (with electric.current_ramp_s)") from None
    frame = None
    if case.simulation.flex_frame == "com_relative":
        force = blocks[BLK_FORCE]
        frame = loads.frame = ComFrame(y0, gravity, float(force[FORCE_GMST0]), float(force[FORCE_OMEGA]))
    mbs, handles = build(model, y0[:3], y0[3:], libration_deg=libration,
                         gravity_block=gravity, earth_angle_rad=float(blocks[BLK_FORCE][FORCE_GMST0]),
                         extra_loads=loads if (loads.active or frame is not None) else None,
                         gravity_expansion=gravity_expansion, initial_shape=shape, frame=frame)
    loads.attach(handles.load_points)
    if loads.geometry is None:      # no load object (central gravity, no loads): the points for the switch
        from edt_exudyn.physics.tether.loads import _csr
        ptr, cols, vals = _csr(handles.load_points.interpolation)
        loads.bind(ptr, cols, vals, np.ascontiguousarray(handles.load_points.reference_blocks_m, dtype=float),
                   loads.mass, np.zeros(5), TL.GRAVITY_NONE)
    return model, mbs, handles, loads
