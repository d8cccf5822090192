"""The flexible tether as a run mode: ``tether.attitude = "lumped_mass" | "ancf"``.

``run_flexible(case, blocks, y0)`` builds the exudyn system of builder.py from the case, puts the
environment loads on it through the one ``extra_loads`` hook of loads.py, runs it with solve.py
and returns a trajectory with the same contract as the point-mass propagator's (``t_s``, ``y``
the centre-of-mass state, ``status``, ``message``, ``nfev``, ``wall_s``, ``success``) plus the
flexible time-series columns and the arrays saved as nodes.npz.

Model from the case
-------------------
- ``satellite.mass_kg`` is the total system mass M_s (physics.md): the mother satellite gets
  M_s - m_tether - m_end, so the orbit carries the same mass as on the point-mass path.
- Tether: ``tether.length_m`` + ``electric.insulated_length_m`` long (the whole conductor), cross
  section from the tape or round dimensions, mass per length rho A, EA from
  ``tether.youngs_modulus_Pa``, bending stiffness E I_min (ANCF only), N = ``tether.elements``,
  ``tether.deployment``, material damping ``tether.damping_ratio`` (of the first axial mode,
  builder.FlexibleTetherModel), initial libration ``tether.libration_*_deg``; started
  straight, pre-stretched and turning with the orbit (builder.py), its centre of mass at y0.
- End mass ``tether.end_mass_kg`` at the far tip. Attachments at the bodies' centres of mass.

Loads (one compiled call per right-hand-side evaluation, ``FlexibleLoads``)
---------------------------------------------------------------------------
- Central gravity in C++ (builder.py); J2 or the harmonics (``perturbations.gravity``) through
  loads.py, expanded to first order about the centre of mass (loads.py: exact total force,
  relative error ~(L/r)^2 across the tether).
- Lorentz force (``perturbations.lorentz``): the tether's polyline (lumped: the chain points; ANCF:
  the cable nodes, chords between them) goes to the segment-wise OML solver
  (kernels/oml.oml_segments) with each segment's own direction u_k, relative velocity
  v_rel,k = v_k - omega_E z x r_k, field B_k and density N0_k at its midpoint; node 0 (the mother)
  is the emitter end. Segment k's force J0_k u_k x B_k (J0_k = integral of I ds over it) goes to
  its two receiving points (lumped: its end nodes; ANCF: the element's Gauss points) with the
  weights that keep its total and its first moment J1_k (so the torque is kept too). With 8
  segments or more, B_k and N0_k come from first-order expansions about the tether's centre
  (B linear, ln N0 linear; 7 evaluations of each per call whatever N) unless ``exact_fields``:
  relative errors ~1e-7 for B ((L/r)^2) and at most 2.3e-5 for N0 (measured at 144 points of a
  day of EM1's orbit on a 2 km tether bowed by 300 m; the curvature of the vertical profile).
- Drag (``perturbations.drag``): -1/2 rho C_D A_s |v_rel| v_rel on the mother (A_s = M_s/beta_s);
  the end mass has no drag area in the case files. Tether drag (``perturbations.tether_drag``):
  per segment -1/2 rho C_D w l_perp |v_rel| v_rel, l_perp the segment length normal to v_rel,
  w the tape width or the diameter, halved onto its two receiving points.
- Every one of these is evaluated at every right-hand-side evaluation, never held over a step.

Current on/off law (``electric.libration_limit_deg`` > 0)
---------------------------------------------------------
At every output step the libration amplitude is estimated from the state with linear theory:
A_in = sqrt(theta^2 + (theta' / (sqrt(3) n))^2), A_out = sqrt(phi^2 + (phi' / (2 n))^2), theta, phi
the in-plane and out-of-plane angles of the mother-to-end line, rates relative to the orbital
frame, n = |r x v| / r^2; A = max(A_in, A_out). The current is off (I = 0 on every segment) until
the next output step whenever A > limit, and on otherwise. A sampled bang-bang law: the
controller acts at the output step, like an on-board one at its own period. 0: always on.

Solvers: ``simulation.flex_solver`` (verlet | rk44 | generalized_alpha) with
``simulation.flex_step_s`` (0: the stable explicit step, or 0.5 s for generalized_alpha;
solve.py). generalized-alpha at 0.5 s (full Newton) is the one for long runs: explicit steps are
bounded by the axial wave (~0.01-0.06 s) and pay the Python loads at every step (bench.py has the
measured speeds and accuracies). The run is sampled every ``simulation.output_step_s``, shortened
if needed so that the samples end at the duration (duration / ceil(duration / step));
``simulation.stop_altitude_km`` is checked on the centre of mass at every output step. Ctrl-C ends
the run cleanly with what was computed (status 2).

What to expect on EM1's hardware: the Lorentz force (~0.07 N on the 2 km tape) is comparable to the
gravity-gradient tension (~0.1 N with the 15 kg end mass), so the tether bows by 100-250 m within
minutes and the Lorentz torque drives the libration by degrees per ten minutes (an uncontrolled
EDT is dynamically unstable): use ``electric.libration_limit_deg`` for long runs.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import CaseError
from ..kernels import oml as K
from ..kernels.env_tables import electron_density_table_m3, neutral_density_table_kg_m3
from ..kernels.forces import geodetic_position, relative_velocity
from ..kernels.jit import njit
from ..kernels.layout import (BLK_ATMOSPHERE, BLK_ELECTRICAL, BLK_FORCE, BLK_GRAVITY, BLK_IONOSPHERE,
                              BLK_MAGNETIC, FORCE_GMST0, FORCE_OMEGA)
from ..kernels.magnetic_sh import field_eci_T
from .builder import FlexibleTetherModel, build
from .solve import Sample, simulate

STATUS_DONE = 0
STATUS_ALTITUDE = 1
STATUS_INTERRUPTED = 2
STATUS_ERROR = -2
MESSAGES = {
    STATUS_DONE: "duration: reached simulation.duration_days",
    STATUS_ALTITUDE: "altitude: fell below simulation.stop_altitude_km",
    STATUS_INTERRUPTED: "interrupted: stopped by the user (Ctrl-C); the output holds what was computed",
}
OML_RTOL = 1e-7          # integrator tolerance of the segment-wise OML solver (i_av to ~1e-8)
FIELD_STEP_M = 100.0     # central-difference step of the B and N0 expansions
EXPANSION_MIN_SEGMENTS = 8   # fewer segments: B and N0 exactly at every midpoint (as cheap)

# params of the load kernel
P_LORENTZ, P_DRAG, P_TETHER_DRAG, P_SAT_CDA, P_TETHER_CDW, P_RTOL, P_EXACT_FIELDS = range(7)
P_SIZE = 7
# state of the load kernel (written by the kernel and by the controller)
S_PHI0, S_CURRENT_ON = range(2)
S_SIZE = 2
# diagnostics of segment_electrics
D_IAV, D_IC, D_IAV_A, D_EREF, D_LSTAR, D_NREF, D_FX, D_FY, D_FZ, D_STATUS, D_PHI0 = range(11)
D_SIZE = 11


# ---- compiled loads ----------------------------------------------------------------------------
@njit
def _log_density(t_s, r, theta, fb, iblk):
    lat, lon, h = geodetic_position(r, theta, fb)
    return math.log(electron_density_table_m3(t_s, lat, lon, h, iblk))


@njit
def _field_expansion(t_s, mid, theta, blocks, B, N0):
    """B and N0 at the segment midpoints from first-order expansions about their centroid:
    B linear, ln N0 linear, gradients by central differences (7 evaluations of each)."""
    fb = blocks[BLK_FORCE]
    mblk = blocks[BLK_MAGNETIC]
    iblk = blocks[BLK_IONOSPHERE]
    n = mid.shape[0]
    c = np.zeros(3)
    for k in range(n):
        for j in range(3):
            c[j] += mid[k, j] / n
    b0 = field_eci_T(t_s, c, theta, mblk)
    l0 = _log_density(t_s, c, theta, fb, iblk)
    grad = np.empty((3, 3))
    lgrad = np.empty(3)
    for j in range(3):
        c[j] += FIELD_STEP_M
        bp = field_eci_T(t_s, c, theta, mblk)
        lp = _log_density(t_s, c, theta, fb, iblk)
        c[j] -= 2.0 * FIELD_STEP_M
        bm = field_eci_T(t_s, c, theta, mblk)
        lm = _log_density(t_s, c, theta, fb, iblk)
        c[j] += FIELD_STEP_M
        for i in range(3):
            grad[i, j] = (bp[i] - bm[i]) / (2.0 * FIELD_STEP_M)
        lgrad[j] = (lp - lm) / (2.0 * FIELD_STEP_M)
    for k in range(n):
        d0 = mid[k, 0] - c[0]
        d1 = mid[k, 1] - c[1]
        d2 = mid[k, 2] - c[2]
        for i in range(3):
            B[k, i] = b0[i] + grad[i, 0] * d0 + grad[i, 1] * d1 + grad[i, 2] * d2
        N0[k] = math.exp(l0 + lgrad[0] * d0 + lgrad[1] * d1 + lgrad[2] * d2)


@njit
def segment_electrics(t_s, P, V, blocks, rtol, exact_fields, guess, B, N0, vrel, J0, J1, Ek, diag):
    """Segment-wise OML state of the polyline P (n+1, 3) (node 0 at the emitter) moving with V.

    Fills B (n, 3), N0 (n,), vrel (n, 3) at the segment midpoints, J0, J1 (n,) (oml_segments),
    Ek (n,) = (v_rel,k x B_k) . u_k and diag (D_*): i_av, I_C (A), I_av (A), E_ref (length-weighted
    mean E_k, V/m), L* (m) and N0_ref of the normalisation, the Lorentz force (N), the solver's
    status and tip bias. guess: the previous tip bias (NaN: none).
    """
    fb = blocks[BLK_FORCE]
    omega = fb[FORCE_OMEGA]
    theta = fb[FORCE_GMST0] + omega * t_s
    n = P.shape[0] - 1
    mid = np.empty((n, 3))
    for k in range(n):
        for j in range(3):
            mid[k, j] = 0.5 * (P[k, j] + P[k + 1, j])
        vm = 0.5 * (V[k] + V[k + 1])
        vr = relative_velocity(mid[k], vm, omega)
        for j in range(3):
            vrel[k, j] = vr[j]
    if exact_fields or n < EXPANSION_MIN_SEGMENTS:
        for k in range(n):
            b = field_eci_T(t_s, mid[k], theta, blocks[BLK_MAGNETIC])
            for j in range(3):
                B[k, j] = b[j]
            lat, lon, h = geodetic_position(mid[k], theta, fb)
            N0[k] = electron_density_table_m3(t_s, lat, lon, h, blocks[BLK_IONOSPHERE])
    else:
        _field_expansion(t_s, mid, theta, blocks, B, N0)
    F = np.zeros(3)
    T = np.zeros(3)
    eb = blocks[BLK_ELECTRICAL]
    i_av, i_c, i_av_a, phi0, status = K.oml_segments(P, vrel, B, N0, eb, P[0], guess, rtol, J0, J1, F, T)
    ltot = 0.0
    esum = 0.0
    nsum = 0.0
    for k in range(n):
        d = P[k + 1] - P[k]
        lk = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        cx = vrel[k, 1] * B[k, 2] - vrel[k, 2] * B[k, 1]
        cy = vrel[k, 2] * B[k, 0] - vrel[k, 0] * B[k, 2]
        cz = vrel[k, 0] * B[k, 1] - vrel[k, 1] * B[k, 0]
        Ek[k] = (cx * d[0] + cy * d[1] + cz * d[2]) / lk
        ltot += lk
        esum += Ek[k] * lk
        nsum += N0[k] * lk
    eref = esum / ltot
    nref = nsum / ltot
    diag[D_IAV] = i_av
    diag[D_IC] = i_c
    diag[D_IAV_A] = i_av_a
    diag[D_EREF] = eref
    diag[D_LSTAR] = eb[K.H_KSTAR] * (abs(eref) / (nref * nref)) ** (1.0 / 3.0) if nref > 0.0 else math.inf
    diag[D_NREF] = nref
    diag[D_FX] = F[0]
    diag[D_FY] = F[1]
    diag[D_FZ] = F[2]
    diag[D_STATUS] = status
    diag[D_PHI0] = phi0
    return phi0


@njit
def tether_loads(t_s, x, v, blocks, nodes, receivers, receiver_xi, params, state, forces, diag):
    """Lorentz and drag forces (N) on the load points x (n_points, 3) moving with v, into ``forces``.

    nodes (N+1,): the polyline's load points, mother (emitter) first; receivers (N, 2) and
    receiver_xi (2,): where each segment's load goes (loads.LoadPoints). params (P_*), state
    (S_*: tip-bias seed, current switch). The electrical state lands in diag (D_*), zeroed when the
    current is off or the Lorentz force is not on.
    """
    fb = blocks[BLK_FORCE]
    omega = fb[FORCE_OMEGA]
    theta = fb[FORCE_GMST0] + omega * t_s
    n = nodes.shape[0] - 1
    for i in range(forces.shape[0]):
        for j in range(3):
            forces[i, j] = 0.0
    for j in range(diag.shape[0]):
        diag[j] = 0.0
    P = np.empty((n + 1, 3))
    V = np.empty((n + 1, 3))
    for k in range(n + 1):
        for j in range(3):
            P[k, j] = x[nodes[k], j]
            V[k, j] = v[nodes[k], j]
    xa = receiver_xi[0]
    xb = receiver_xi[1]
    if params[P_LORENTZ] != 0.0 and state[S_CURRENT_ON] != 0.0:
        B = np.empty((n, 3))
        N0 = np.empty(n)
        vrel = np.empty((n, 3))
        J0 = np.empty(n)
        J1 = np.empty(n)
        Ek = np.empty(n)
        phi0 = segment_electrics(t_s, P, V, blocks, params[P_RTOL], params[P_EXACT_FIELDS] != 0.0,
                                 state[S_PHI0], B, N0, vrel, J0, J1, Ek, diag)
        if phi0 == phi0:
            state[S_PHI0] = phi0
        for k in range(n):
            d = P[k + 1] - P[k]
            lk = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            fx = (d[1] * B[k, 2] - d[2] * B[k, 1]) / lk
            fy = (d[2] * B[k, 0] - d[0] * B[k, 2]) / lk
            fz = (d[0] * B[k, 1] - d[1] * B[k, 0]) / lk
            # point weights with the segment's total J0 and first moment J1 (lever rule)
            wb = (J1[k] - J0[k] * xa * lk) / ((xb - xa) * lk)
            wa = J0[k] - wb
            ia = receivers[k, 0]
            ib = receivers[k, 1]
            forces[ia, 0] += wa * fx
            forces[ia, 1] += wa * fy
            forces[ia, 2] += wa * fz
            forces[ib, 0] += wb * fx
            forces[ib, 1] += wb * fy
            forces[ib, 2] += wb * fz
    if params[P_DRAG] != 0.0:
        lat, lon, h = geodetic_position(x[0], theta, fb)
        rho = neutral_density_table_kg_m3(t_s, lat, lon, h, blocks[BLK_ATMOSPHERE])
        vr = relative_velocity(x[0], v[0], omega)
        speed = math.sqrt(vr[0] * vr[0] + vr[1] * vr[1] + vr[2] * vr[2])
        c = -0.5 * rho * params[P_SAT_CDA] * speed
        for j in range(3):
            forces[0, j] += c * vr[j]
    if params[P_TETHER_DRAG] != 0.0:
        for k in range(n):
            m = 0.5 * (P[k] + P[k + 1])
            vr = relative_velocity(m, 0.5 * (V[k] + V[k + 1]), omega)
            speed = math.sqrt(vr[0] * vr[0] + vr[1] * vr[1] + vr[2] * vr[2])
            if speed == 0.0:
                continue
            d = P[k + 1] - P[k]
            lk = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            cos_a = (d[0] * vr[0] + d[1] * vr[1] + d[2] * vr[2]) / (lk * speed)
            l_perp = lk * math.sqrt(max(0.0, 1.0 - cos_a * cos_a))
            lat, lon, h = geodetic_position(m, theta, fb)
            rho = neutral_density_table_kg_m3(t_s, lat, lon, h, blocks[BLK_ATMOSPHERE])
            c = -0.25 * rho * params[P_TETHER_CDW] * l_perp * speed     # half on each receiver
            for j in range(3):
                forces[receivers[k, 0], j] += c * vr[j]
                forces[receivers[k, 1], j] += c * vr[j]


# ---- Python side -------------------------------------------------------------------------------
def tether_model(case) -> FlexibleTetherModel:
    """The FlexibleTetherModel of a case (module docstring: masses, lengths, stiffness)."""
    t = case.values["tether"]
    if t["cross_section"] == "tape":
        area = t["width_m"] * t["thickness_m"]
        inertia = t["width_m"] * t["thickness_m"] ** 3 / 12.0
    else:
        area = math.pi * t["radius_m"] ** 2
        inertia = math.pi * t["radius_m"] ** 4 / 4.0
    length = t["length_m"] + case["electric.insulated_length_m"]
    tether_mass = t["density_kg_m3"] * area * length
    mother = case["satellite.mass_kg"] - tether_mass - t["end_mass_kg"]
    if not mother > 0.0:
        raise CaseError(case.path, "tether.end_mass_kg",
                        f"satellite.mass_kg ({case['satellite.mass_kg']:g} kg, the whole system) must exceed the "
                        f"tether ({tether_mass:.3g} kg) plus the end mass ({t['end_mass_kg']:g} kg)")
    attitude = t["attitude"]
    return FlexibleTetherModel(
        mother_mass_kg=mother, end_mass_kg=t["end_mass_kg"], length_m=length, area_m2=area,
        density_kg_m3=t["density_kg_m3"], youngs_modulus_Pa=t["youngs_modulus_Pa"],
        axial_damping_ratio=t["damping_ratio"],
        bending_stiffness_N_m2=t["youngs_modulus_Pa"] * inertia if attitude == "ancf" else 0.0,
        elements=t["elements"], discretisation=attitude, deployment=t["deployment"])


class FlexibleLoads:
    """The ``extra_loads`` hook of a case: one compiled ``tether_loads`` call per evaluation.

    ``calls`` counts evaluations and ``times`` (when ``record`` is set) keeps their t_s;
    ``state[S_CURRENT_ON]`` is the current switch (1 on, 0 off).
    """

    def __init__(self, case, blocks, *, exact_fields=False, rtol=OML_RTOL):
        from ..environment import tether_width_m
        p = case.values["perturbations"]
        sat = case.values["satellite"]
        self.blocks = blocks
        self.params = np.zeros(P_SIZE)
        self.params[P_LORENTZ] = float(p["lorentz"])
        self.params[P_DRAG] = float(p["drag"])
        self.params[P_TETHER_DRAG] = float(p["tether_drag"])
        self.params[P_SAT_CDA] = sat["drag_coefficient"] * sat["mass_kg"] / sat["ballistic_coefficient_kg_m2"]
        self.params[P_TETHER_CDW] = sat["drag_coefficient"] * tether_width_m(case)
        self.params[P_RTOL] = rtol
        self.params[P_EXACT_FIELDS] = float(exact_fields)
        self.state = np.array([math.nan, 1.0])
        self.diag = np.zeros(D_SIZE)
        self.calls = 0
        self.record = False
        self.times = []
        self.active = any(self.params[[P_LORENTZ, P_DRAG, P_TETHER_DRAG]])
        # the electrical outputs need the field and plasma blocks (environment.needs_environment)
        self.has_environment = blocks[BLK_MAGNETIC].size > 1 and blocks[BLK_IONOSPHERE].size > 1

    def attach(self, load_points):
        """Take the builder's load points (their polyline and receivers)."""
        self.nodes = np.ascontiguousarray(load_points.tether_nodes, dtype=np.int64)
        self.receivers = np.ascontiguousarray(load_points.segment_receivers, dtype=np.int64)
        self.receiver_xi = np.ascontiguousarray(load_points.receiver_xi, dtype=float)
        self.forces = np.zeros((load_points.interpolation.shape[0], 3))

    def __call__(self, t_s, positions, velocities):
        self.calls += 1
        if self.record:
            self.times.append(t_s)
        tether_loads(t_s, positions, velocities, self.blocks, self.nodes, self.receivers, self.receiver_xi,
                     self.params, self.state, self.forces, self.diag)
        return self.forces

    def electrics(self, t_s, polyline_m, polyline_velocity_m_s):
        """diag (D_*) and E_k (N,) of the polyline at one instant (outputs), the switch applied."""
        n = polyline_m.shape[0] - 1
        diag = np.zeros(D_SIZE)
        ek = np.full(n, np.nan)
        if not self.has_environment:
            return diag, ek
        B, N0, vrel = np.empty((n, 3)), np.empty(n), np.empty((n, 3))
        J0, J1, ek = np.empty(n), np.empty(n), np.empty(n)
        segment_electrics(t_s, np.ascontiguousarray(polyline_m, dtype=float),
                          np.ascontiguousarray(polyline_velocity_m_s, dtype=float), self.blocks,
                          self.params[P_RTOL], self.params[P_EXACT_FIELDS] != 0.0, self.state[S_PHI0],
                          B, N0, vrel, J0, J1, ek, diag)
        if self.state[S_CURRENT_ON] == 0.0:
            diag[[D_IAV, D_IC, D_IAV_A, D_FX, D_FY, D_FZ]] = 0.0
        return diag, ek


def libration_amplitude_deg(sample, deployment):
    """(A_in, A_out) (deg): linear-theory libration amplitudes of a solve.Sample (module docstring)."""
    lower, upper = sample.body_positions_m[0], sample.body_positions_m[1]
    vlower, vupper = sample.body_velocities_m_s[0], sample.body_velocities_m_s[1]
    if deployment == "down":
        lower, upper, vlower, vupper = upper, lower, vupper, vlower
    d, dd = upper - lower, vupper - vlower
    ell = np.linalg.norm(d)
    u = d / ell
    du = (dd - u * np.dot(u, dd)) / ell
    r, v = sample.cm_position_m, sample.cm_velocity_m_s
    h = np.cross(r, v)
    e_r = r / np.linalg.norm(r)
    e_n = h / np.linalg.norm(h)
    e_t = np.cross(e_n, e_r)
    n = np.linalg.norm(h) / np.dot(r, r)
    x, y, z = np.dot(u, e_r), np.dot(u, e_t), np.dot(u, e_n)
    xd = np.dot(du, e_r) + n * y
    yd = np.dot(du, e_t) - n * x
    theta = math.atan2(y, x)
    theta_dot = (x * yd - y * xd) / (x * x + y * y)
    phi = math.asin(max(-1.0, min(1.0, z)))
    phi_dot = np.dot(du, e_n) / max(math.cos(phi), 1e-12)
    a_in = math.hypot(theta, theta_dot / (math.sqrt(3.0) * n))
    a_out = math.hypot(phi, phi_dot / (2.0 * n))
    return math.degrees(a_in), math.degrees(a_out)


@dataclass
class FlexibleTrajectory:
    """What ``run_flexible`` returns: the propagator.Trajectory contract plus columns and arrays."""
    t_s: np.ndarray
    y: np.ndarray                 # (n, 6) centre-of-mass inertial state
    status: int
    message: str
    nfev: int                     # evaluations of the load hook (0 without Python loads)
    wall_s: float
    columns: dict = field(default_factory=dict)
    arrays: dict = field(default_factory=dict)
    run: object = None            # the solve.TetherRun

    @property
    def success(self):
        return self.status in (STATUS_DONE, STATUS_ALTITUDE)


def build_case_system(case, blocks, y0, *, exact_fields=False, gravity_expansion="linear", rtol=OML_RTOL):
    """(model, mbs, handles, loads) of a case at the centre-of-mass state y0 (6,)."""
    model = tether_model(case)
    loads = FlexibleLoads(case, blocks, exact_fields=exact_fields, rtol=rtol)
    t = case.values["tether"]
    gravity = blocks[BLK_GRAVITY]
    mbs, handles = build(model, y0[:3], y0[3:], libration_deg=(t["libration_inplane_deg"], t["libration_outplane_deg"]),
                         gravity_block=gravity, earth_angle_rad=float(blocks[BLK_FORCE][FORCE_GMST0]),
                         extra_loads=loads if loads.active else None, gravity_expansion=gravity_expansion)
    loads.attach(handles.load_points)
    return model, mbs, handles, loads


def run_flexible(case, blocks, y0, *, progress=None, exact_fields=False, solver=None, step_s=None,
                 duration_s=None, output_step_s=None, **solver_options):
    """Run a case with the flexible tether; returns a ``FlexibleTrajectory``.

    ``blocks`` from forces.compose(case), ``y0`` (6,) the centre of mass's initial inertial state,
    ``progress(t_s)`` after every output step. solver, step_s, duration_s, output_step_s override
    the case's simulation.flex_solver, flex_step_s, duration_days and output_step_s (benchmarks);
    solver_options go to solve.simulate (spectral_radius, modified_newton).
    """
    sim = case.values["simulation"]
    solver = sim["flex_solver"] if solver is None else solver
    if step_s is None:
        step_s = sim["flex_step_s"] if sim["flex_step_s"] > 0.0 else None
    duration_s = sim["duration_days"] * 86400.0 if duration_s is None else duration_s
    output_step_s = sim["output_step_s"] if output_step_s is None else output_step_s
    # uniform samples that end at the duration: the step shrinks to duration / ceil(duration / step)
    output_step_s = duration_s / math.ceil(duration_s / output_step_s - 1e-9)
    model, mbs, handles, loads = build_case_system(case, blocks, np.asarray(y0, dtype=float),
                                                   exact_fields=exact_fields)
    fb = blocks[BLK_FORCE]
    limit = case["electric.libration_limit_deg"]
    stop_alt_m = sim["stop_altitude_km"] * 1e3 if sim["stop_altitude_km"] > 0 else -math.inf
    deployment = model.deployment
    log = {"current_on": [], "amplitude": [], "altitude_stop": False}

    def controller(sample):
        a_in, a_out = libration_amplitude_deg(sample, deployment)
        amplitude = max(a_in, a_out)
        on = 1.0 if (limit <= 0.0 or amplitude <= limit) else 0.0
        loads.state[S_CURRENT_ON] = on
        log["current_on"].append(on)
        log["amplitude"].append(amplitude)
        theta = fb[FORCE_GMST0] + fb[FORCE_OMEGA] * sample.time_s
        altitude = geodetic_position(np.ascontiguousarray(sample.cm_position_m), theta, fb)[2]
        if altitude < stop_alt_m:
            log["altitude_stop"] = True
            return True
        return False

    # the switch before the solver starts (its initial accelerations evaluate the loads): the tether
    # starts turning rigidly with the orbit, so its amplitude is the initial angle
    initial = max(abs(case["tether.libration_inplane_deg"]), abs(case["tether.libration_outplane_deg"]))
    loads.state[S_CURRENT_ON] = 1.0 if (limit <= 0.0 or initial <= limit) else 0.0
    wall0 = time.perf_counter()
    run = simulate(mbs, handles, duration_s, output_step_s, solver=solver, step_s=step_s, callback=controller,
                   progress=progress, stop_on_error=True, **solver_options)
    wall = time.perf_counter() - wall0
    if run.stop_reason == "interrupted":
        status, message = STATUS_INTERRUPTED, MESSAGES[STATUS_INTERRUPTED]
    elif run.stop_reason.startswith("error"):
        status, message = STATUS_ERROR, run.stop_reason
    elif log["altitude_stop"]:
        status, message = STATUS_ALTITUDE, MESSAGES[STATUS_ALTITUDE]
    else:
        status, message = STATUS_DONE, MESSAGES[STATUS_DONE]
    n_out = run.time_s.size
    # the controller saw every sample but, after a Ctrl-C, the last one: pad with the switch in force
    current_on = np.asarray(log["current_on"][:n_out], dtype=float)
    current_on = np.r_[current_on, np.full(n_out - current_on.size, current_on[-1] if current_on.size else 1.0)]
    amplitude = np.array([max(libration_amplitude_deg(_sample_of(run, k), deployment)) for k in range(n_out)])
    columns = flexible_columns(run, loads, current_on, amplitude)
    arrays = {
        "t_s": run.time_s, "node_positions_m": run.positions_m,
        "node_velocities_m_s": run.velocities_m_s.astype(np.float32),
        "body_positions_m": run.body_positions_m, "cm_position_m": run.cm_position_m,
        "cm_velocity_m_s": run.cm_velocity_m_s, "tension_N": run.tension_N.astype(np.float32),
        "current_on": current_on, "discretisation": np.array(model.discretisation),
        "deployment": np.array(model.deployment), "solver": np.array(run.solver), "step_s": np.array(run.step_s),
    }
    y = np.hstack([run.cm_position_m, run.cm_velocity_m_s])
    return FlexibleTrajectory(run.time_s, y, status, message, run.load_calls, wall, columns, arrays, run)


def _sample_of(run, k):
    return Sample(run.time_s[k], run.positions_m[k], run.velocities_m_s[k], run.body_positions_m[k],
                  run.body_velocities_m_s[k], run.cm_position_m[k], run.cm_velocity_m_s[k], run.tension_N[k])


FLEX_COLUMNS = ("libration_inplane_deg", "libration_outplane_deg", "libration_amplitude_deg", "tension_max_N",
                "tether_length_m", "current_on")
ELECTRICAL_COLUMNS = ("Em_V_m", "Lstar_m", "xi_t", "phi_c", "i_av", "I_C_A", "Fx_N", "Fy_N", "Fz_N",
                      "Em_spread")


def flexible_columns(run, loads, current_on, amplitude):
    """Time-series columns of a TetherRun: libration, tension, length and the segment-wise electrics.

    Em_V_m is the length-weighted mean of the segments' E_m (the normalisation of the segment
    solver), Lstar_m and xi_t = L_b/L* follow from it and the mean N0, phi_c = V_C/(|E_m| L*),
    i_av, I_C_A and the total Lorentz force F are those of the current that flows (zero while the
    switch is off; computed, like the point-mass path's columns, whenever the environment is
    there, even with perturbations.lorentz off); Em_spread = (max E_k - min E_k)/|E_m|.
    """
    n_out = run.time_s.size
    cols = {
        "libration_inplane_deg": run.libration_inplane_deg,
        "libration_outplane_deg": run.libration_outplane_deg,
        "libration_amplitude_deg": amplitude,
        "tension_max_N": run.tension_N.max(axis=1),
        "tether_length_m": run.tether_length_m,
        "current_on": current_on,
    }
    out = {name: np.full(n_out, np.nan) for name in ELECTRICAL_COLUMNS}
    if loads.has_environment:
        eb = loads.blocks[BLK_ELECTRICAL]
        saved = loads.state[S_CURRENT_ON]
        for k in range(n_out):
            loads.state[S_CURRENT_ON] = current_on[k]
            diag, ek = loads.electrics(run.time_s[k], run.positions_m[k], run.velocities_m_s[k])
            eref, lstar = diag[D_EREF], diag[D_LSTAR]
            out["Em_V_m"][k] = eref
            out["Lstar_m"][k] = lstar
            out["xi_t"][k] = eb[K.H_LB] / lstar
            out["phi_c"][k] = eb[K.H_VC] / (abs(eref) * lstar) if eref != 0.0 else 0.0
            out["i_av"][k] = diag[D_IAV]
            out["I_C_A"][k] = diag[D_IC]
            out["Fx_N"][k], out["Fy_N"][k], out["Fz_N"][k] = diag[D_FX], diag[D_FY], diag[D_FZ]
            out["Em_spread"][k] = (ek.max() - ek.min()) / abs(eref) if eref != 0.0 else np.nan
        loads.state[S_CURRENT_ON] = saved
    cols.update(out)
    return cols


# ---- the curved-tether cross-check (the paper's Fig. 6) ---------------------------------------
@dataclass
class CrosscheckResult:
    """``curved_tether_crosscheck``'s answer: ``table`` rows (dicts, one per N), the selected
    instants (s), the points of the figure and the path of the figure written."""
    table: list
    instants_s: np.ndarray
    n_instants_total: int
    points: dict                  # N -> (xi_t (n,), i_av (n,), i_av_law (n,))
    figure: object
    notes: str

    def format_table(self):
        head = ("N", "instants", "mean(i_av/law - 1)", "max|i_av/law - 1|", "uniform env: max|.|",
                "mean|i_av/i_av(Nmax) - 1|")
        lines = [" | ".join(head), " | ".join("---" for _ in head)]
        for r in self.table:
            lines.append(f"{r['N']} | {r['instants']} | {r['mean_dev']:+.3e} | {r['max_abs_dev']:.3e} | "
                         f"{r['uniform_max_abs_dev']:.3e} | {r['mean_abs_dev_vs_finest']:.3e}")
        return "\n".join(lines)


def resample_polyline(points, values, n):
    """n+1 points equally spaced in arc length along the polyline ``points`` (m+1, 3), with
    ``values`` (m+1, 3) interpolated linearly in arc length."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.r_[0.0, np.cumsum(seg)]
    t = np.linspace(0.0, s[-1], n + 1)
    p = np.column_stack([np.interp(t, s, points[:, j]) for j in range(3)])
    v = np.column_stack([np.interp(t, s, values[:, j]) for j in range(3)])
    return np.ascontiguousarray(p), np.ascontiguousarray(v)


def directional_spread(t_s, P, V, blocks):
    """(max - min)/|mean| of (v_rel,c x B_c) . u_k with v_rel and B taken at the tether's centre:
    the spread of E_m from the segments' directions alone (the paper's Fig. 6 filter)."""
    fb = blocks[BLK_FORCE]
    c = np.ascontiguousarray(P.mean(axis=0))
    theta = fb[FORCE_GMST0] + fb[FORCE_OMEGA] * t_s
    B = field_eci_T(t_s, c, theta, blocks[BLK_MAGNETIC])
    vr = relative_velocity(c, np.ascontiguousarray(V.mean(axis=0)), fb[FORCE_OMEGA])
    d = np.diff(P, axis=0)
    e = (d / np.linalg.norm(d, axis=1)[:, None]) @ np.cross(vr, B)
    return (e.max() - e.min()) / abs(e.mean()), B, vr


def curved_tether_crosscheck(case="EM1-tape", *, elements=(2, 5, 10, 20, 40), run_elements=40,
                             attitude="lumped_mass", duration_days=1.0, output_step_s=60.0, threshold=1e-4,
                             lorentz_dynamics=False, figure="curved_tether_fig6.png", overrides=(),
                             max_instants=None):
    """The paper's curved-tether cross-check (its Fig. 6) on the flexible tether.

    What is done:
    1. ``case`` (EM1-tape: passive, V_C = R = W_e = 0) runs with the flexible tether
       (``attitude``, ``run_elements`` elements, generalized-alpha at 0.5 s) for ``duration_days``,
       sampled every ``output_step_s``. With ``lorentz_dynamics=False`` (default) the Lorentz
       force is left out of the dynamics (the electrical state is still evaluated): on EM1's
       hardware the 2 km tape with a 15 kg end mass carries ~0.07 N of Lorentz force against
       ~0.1 N of gravity-gradient tension and bows by tens of degrees within minutes (measured:
       1 instant of 145, t = 0, passes the filter in 0.1 days), so only the uncoupled run gives
       a range of xi_t on a nearly straight tether, as the paper's DYNAT runs had.
    2. Instants are kept where the segments' E_m differ by less than ``threshold`` (0.01 %) in
       the paper's sense: the projections of the motional field at the tether's centre on the
       segment directions (``directional_spread``). The full per-segment E_m also carries the
       gradients of B and v_rel along 2 km, ~5e-4, so it never passes 1e-4 on a 2 km tether.
    3. Static evaluation at each kept instant, for each N in ``elements``: the sampled tether
       shape is resampled to N equal segments (arc length, positions and velocities linear) and
       the segment-wise OML solver runs with each segment's own u_k, v_rel,k, B_k and N0_k
       (exact, at the midpoints); its i_av and xi_t = L_b/L*(E_ref, N0_ref) are compared with the
       straight-tether law at the same (E_ref, N0_ref) (the accurate straight solver,
       kernels/oml.oml_accurate). "uniform env" repeats the solve with v_rel, B and N0 of the
       tether's centre on every segment (directions only).
    Returns a CrosscheckResult (table, instants, points) and writes ``figure`` (None: no figure).
    """
    from ..case import load_case
    from ..forces import compose
    from ..simulation import initial_state

    sets = list(overrides) + [f"tether.attitude={attitude}", f"tether.elements={run_elements}",
                              f"simulation.duration_days={duration_days}", f"simulation.output_step_s={output_step_s}",
                              "simulation.flex_solver=generalized_alpha", "simulation.flex_step_s=0.5",
                              f"perturbations.lorentz={'true' if lorentz_dynamics else 'false'}",
                              "environment.enabled=true"]
    case = load_case(case, sets)
    blocks = compose(case)
    traj = run_flexible(case, blocks, initial_state(case))
    run = traj.run
    eb = blocks[BLK_ELECTRICAL]
    rtol = 1e-9
    keep = []
    centre = {}
    for k in range(run.time_s.size):
        spread, B, vr = directional_spread(run.time_s[k], run.positions_m[k], run.velocities_m_s[k], blocks)
        if spread < threshold:
            keep.append(k)
            centre[k] = (B, vr)
    if max_instants is not None and len(keep) > max_instants:
        keep = [keep[i] for i in np.unique(np.linspace(0, len(keep) - 1, max_instants).round().astype(int))]
    fb = blocks[BLK_FORCE]
    points = {}
    uniform_dev = {}
    for n in elements:
        xi, iav, law, udev = [], [], [], []
        for k in keep:
            t = run.time_s[k]
            P, V = resample_polyline(run.positions_m[k], run.velocities_m_s[k], n)
            B, N0, vrel = np.empty((n, 3)), np.empty(n), np.empty((n, 3))
            J0, J1, ek, diag = np.empty(n), np.empty(n), np.empty(n), np.zeros(D_SIZE)
            segment_electrics(t, P, V, blocks, rtol, True, math.nan, B, N0, vrel, J0, J1, ek, diag)
            eref, lstar, nref = diag[D_EREF], diag[D_LSTAR], diag[D_NREF]
            law_iav = K.oml_accurate(eref, nref, eb, rtol)[0]
            xi.append(eb[K.H_LB] / lstar)
            iav.append(diag[D_IAV])
            law.append(law_iav)
            # directions only: the centre's v_rel, B and N0 on every segment
            Bc, vc = centre[k]
            c = np.ascontiguousarray(P.mean(axis=0))
            theta = fb[FORCE_GMST0] + fb[FORCE_OMEGA] * t
            lat, lon, h = geodetic_position(c, theta, fb)
            n0c = electron_density_table_m3(t, lat, lon, h, blocks[BLK_IONOSPHERE])
            F, T = np.zeros(3), np.zeros(3)
            u_iav = K.oml_segments(P, np.ascontiguousarray(np.tile(vc, (n, 1))),
                                   np.ascontiguousarray(np.tile(Bc, (n, 1))), np.full(n, n0c), eb, P[0], math.nan,
                                   rtol, J0, J1, F, T)[0]
            # its straight law: the centre's E_m along the mean direction and N0
            ebar = float(np.dot(np.cross(vc, Bc), (P[-1] - P[0]) / np.linalg.norm(P[-1] - P[0])))
            udev.append(u_iav / K.oml_accurate(ebar, n0c, eb, rtol)[0] - 1.0)
        points[n] = (np.array(xi), np.array(iav), np.array(law))
        uniform_dev[n] = np.array(udev)
    finest = max(elements)
    table = []
    for n in elements:
        xi, iav, law = points[n]
        dev = iav / law - 1.0 if iav.size else np.array([np.nan])
        vs_finest = np.abs(iav / points[finest][1] - 1.0) if iav.size else np.array([np.nan])
        table.append({"N": n, "instants": int(iav.size), "mean_dev": float(np.mean(dev)),
                      "max_abs_dev": float(np.max(np.abs(dev))),
                      "uniform_max_abs_dev": float(np.max(np.abs(uniform_dev[n]))) if iav.size else float("nan"),
                      "mean_abs_dev_vs_finest": float(np.mean(vs_finest))})
    notes = (f"{case.name}: flexible {attitude} run, {run_elements} elements, {duration_days:g} days, "
             f"Lorentz force {'in' if lorentz_dynamics else 'not in'} the dynamics; {len(keep)} of "
             f"{run.time_s.size} instants with directional E_m spread < {threshold:g}")
    path = None
    if figure is not None and keep:
        path = _crosscheck_figure(figure, points, eb, notes)
    return CrosscheckResult(table, run.time_s[keep], int(run.time_s.size), points, path, notes)


def straight_law_iav(xi_t, blk, rtol=1e-9):
    """i_av of the straight-tether law (V_C = R = W_e = 0 hardware) at each xi_t = L_b/L*."""
    out = []
    for x in np.atleast_1d(xi_t):
        out.append(K.oml_solve(float(x), 0.0, 1.0, 0.0, 0.0, 0.0, blk[K.H_MU], blk[K.H_WRONG], rtol, math.nan)[0])
    return np.array(out)


def _crosscheck_figure(path, points, blk, notes):
    from pathlib import Path
    from .plots import _plt
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    xs = [p[0] for p in points.values() if p[0].size]
    lo, hi = min(x.min() for x in xs), max(x.max() for x in xs)
    grid = np.geomspace(max(lo * 0.8, 1e-3), hi * 1.2, 200)
    axes[0].plot(grid, straight_law_iav(grid, blk), "k-", lw=1.5, label="straight-tether law (OML)")
    axes[0].plot(grid[grid < 1.0], 0.3 * grid[grid < 1.0] ** 1.5, "k:", lw=1, label=r"$0.3\,\xi_t^{3/2}$")
    axes[0].plot(grid[grid > 4.0], 1.0 - 1.0 / grid[grid > 4.0], "k--", lw=1, label=r"$1 - 1/\xi_t$")
    markers = "os^vD"
    for j, (n, (xi, iav, law)) in enumerate(points.items()):
        step = max(1, xi.size // 300)
        axes[0].plot(xi[::step], iav[::step], markers[j % 5], ms=3, mfc="none", label=f"flexible, N = {n}")
        order = np.argsort(xi)
        axes[1].plot(xi[order], (iav / law - 1.0)[order], markers[j % 5], ms=2, label=f"N = {n}")
    axes[0].set_xlabel(r"$\xi_t = L_b / L_*$")
    axes[0].set_ylabel(r"$i_{av}$")
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel(r"$\xi_t = L_b / L_*$")
    axes[1].set_ylabel(r"$i_{av}$ / straight law $- 1$")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(notes, fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
