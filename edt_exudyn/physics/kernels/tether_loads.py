"""Compiled loads of the flexible tether (edt_exudyn/physics/tether/): one call per right-hand-side evaluation.

``generalized_loads`` is the whole load path of a case in one compiled call: exudyn's node
coordinates -> load points (a sparse interpolation) -> non-central gravity (J2 or harmonics),
the distributed forms of the switched-on force terms (edt_exudyn/engine/forces.py FORCES: the
segment-wise Lorentz force and drag of physics/kernels/tether_forces.py, a per-mass term at every
point), lateral damping -> generalized forces (the transpose of the interpolation, virtual work). The per-step kernels of the solver side
(tension-only set, libration measure and current switch, gravity-gradient torque on the
end bodies) are here too, so that no per-segment or per-point work runs in Python.

Arrays named ``x, v`` are load-point positions and velocities (n_points, 3), inertial, SI;
``nodes`` (N+1,) indexes the tether's polyline among them (node 0 at the mother, the emitter
end), ``receivers`` (N, 2) and ``receiver_xi`` (2,) say where segment k's load goes
(physics/tether/loads.py ``LoadPoints``). Parameter and state vectors are indexed by the P_*, S_*, D_*
and C_* names below.
"""
import math

import numpy as np

from edt_exudyn.physics.kernels._generated_terms import flexible_loads
from edt_exudyn.physics.kernels.forces import relative_velocity
from edt_exudyn.physics.kernels.gravity_sh import gravity_accel_eci
from edt_exudyn.physics.kernels.jit import njit
from edt_exudyn.physics.kernels.layout import BLK_FORCE, BLK_MAGNETIC, FORCE_GMST0, FORCE_OMEGA
from edt_exudyn.physics.kernels.magnetic_sh import field_eci_T
from edt_exudyn.physics.kernels.tether_forces import (D_EREF, D_FEASIBLE, D_FX, D_FY, D_FZ, D_IAV, D_IAV_A, D_IC, D_LSTAR, D_NREF,  # noqa: F401
                            D_PHARVEST, D_PHI0, D_PLORENTZ, D_R_OHM, D_SIZE, D_STATUS, D_WE, EXPANSION_MIN_SEGMENTS,
                            FIELD_STEP_M, P_EXACT_FIELDS, P_LATERAL_RATE, P_RAMP_S, P_RTOL, P_SAT_CDA, P_SIZE,
                            P_TETHER_CDW, S_CURRENT_ON, S_PHI0, S_SIZE, centre_of_mass, current_factor,
                            scale_current, segment_electrics, segment_electrics_at)

GRADIENT_STEP_M = 100.0      # central-difference step of the gravity expansion
# gravity modes of generalized_loads
GRAVITY_NONE, GRAVITY_EXACT, GRAVITY_LINEAR = 0, 1, 2
# libration measure (libration_measure's output)
(L_THETA, L_PHI, L_ENERGY, L_UX, L_UY, L_UZ, L_RATE_X, L_RATE_Y, L_RATE_Z, L_MEAN_MOTION, L_CX, L_CY,
 L_CZ, L_VCX, L_VCY, L_VCZ) = range(16)
L_SIZE = 16
# libration switch: parameters and state
C_ENERGY_OFF, C_ENERGY_ON, C_ENABLED = range(3)
C_PARAM_SIZE = 3
C_MODE, C_ON, C_ENERGY, C_POWER = range(4)
C_STATE_SIZE = 4


# ---- load points -------------------------------------------------------------------------------
@njit
def apply_interpolation(ptr, cols, vals, blocks_m, offset):
    """Sparse rows (CSR: ptr, cols, vals) times blocks (n_blocks, 3), plus offset blocks when given."""
    n = ptr.shape[0] - 1
    out = np.zeros((n, 3))
    with_offset = offset.shape[0] == blocks_m.shape[0]
    for k in range(n):
        for e in range(ptr[k], ptr[k + 1]):
            b = cols[e]
            w = vals[e]
            for j in range(3):
                out[k, j] += w * (blocks_m[b, j] + (offset[b, j] if with_offset else 0.0))
    return out


@njit
def scatter(ptr, cols, vals, forces, generalized):
    """generalized (n_blocks, 3) += interpolation^T forces (n_points, 3): virtual work."""
    for k in range(ptr.shape[0] - 1):
        for e in range(ptr[k], ptr[k + 1]):
            b = cols[e]
            w = vals[e]
            for j in range(3):
                generalized[b, j] += w * forces[k, j]


# ---- gravity beyond the central term -----------------------------------------------------------
@njit
def _perturbing_accel(r, theta_rad, block):
    a = gravity_accel_eci(r, theta_rad, block)
    r2 = r[0] ** 2 + r[1] ** 2 + r[2] ** 2
    central = -block[1] / (r2 * np.sqrt(r2))
    for j in range(3):
        a[j] -= central * r[j]
    return a


@njit
def perturbing_gravity_forces(r_m, theta_rad, mass_kg, block):
    """Gravity of ``block`` minus its central term, times mass: forces (N), shape (n, 3).

    exudyn computes the central term -mu m r / r^3 in C++ (ObjectConnectorGravity), so only the
    rest (J2 or the harmonics) is evaluated here, with the point-mass propagator's kernel
    (physics/kernels/gravity_sh.py), so the two paths cannot drift.
    """
    out = np.empty_like(r_m)
    for i in range(r_m.shape[0]):
        a = _perturbing_accel(r_m[i], theta_rad, block)
        for j in range(3):
            out[i, j] = a[j] * mass_kg[i]
    return out


@njit
def perturbing_gravity_forces_linear(r_m, theta_rad, mass_kg, block):
    """``perturbing_gravity_forces`` from a first-order expansion about the mass centre.

    a(r) = a(c) + G (r - c), G by central differences (step GRADIENT_STEP_M): 7 field
    evaluations for any number of points; exact total force, gradient to O((r - c)^2 / r^2).
    """
    n = r_m.shape[0]
    c = np.zeros(3)
    total = 0.0
    for i in range(n):
        total += mass_kg[i]
        for j in range(3):
            c[j] += mass_kg[i] * r_m[i, j]
    for j in range(3):
        c[j] /= total
    a0 = _perturbing_accel(c, theta_rad, block)
    grad = np.empty((3, 3))       # grad[i, j] = d a_i / d r_j
    h = GRADIENT_STEP_M
    for j in range(3):
        c[j] += h
        ap = _perturbing_accel(c, theta_rad, block)
        c[j] -= 2.0 * h
        am = _perturbing_accel(c, theta_rad, block)
        c[j] += h
        for i in range(3):
            grad[i, j] = (ap[i] - am[i]) / (2.0 * h)
    out = np.empty_like(r_m)
    for k in range(n):
        d0 = r_m[k, 0] - c[0]
        d1 = r_m[k, 1] - c[1]
        d2 = r_m[k, 2] - c[2]
        for i in range(3):
            out[k, i] = mass_kg[k] * (a0[i] + grad[i, 0] * d0 + grad[i, 1] * d1 + grad[i, 2] * d2)
    return out


@njit
def gravity_load(q, q_t, ptr, cols, vals, reference, mass_kg, theta_rad, block, mode, with_velocity):
    """Load-point positions and velocities (n, 3) and generalized non-central gravity (n_blocks, 3).

    q, q_t: the nodes' displacement coordinates and rates (exudyn's, flat); mode GRAVITY_*.
    """
    x = apply_interpolation(ptr, cols, vals, reference, q.reshape((-1, 3)))
    if with_velocity:
        v = apply_interpolation(ptr, cols, vals, q_t.reshape((-1, 3)), np.zeros((0, 3)))
    else:
        v = np.zeros((0, 3))
    generalized = np.zeros_like(reference)
    if mode == GRAVITY_EXACT:
        scatter(ptr, cols, vals, perturbing_gravity_forces(x, theta_rad, mass_kg, block), generalized)
    elif mode == GRAVITY_LINEAR:
        scatter(ptr, cols, vals, perturbing_gravity_forces_linear(x, theta_rad, mass_kg, block), generalized)
    return x, v, generalized


# ---- lateral damping and the rigid mode --------------------------------------------------------
@njit
def rigid_motion(x, v, mass):
    """Centre of mass c, its velocity w_c and the angular velocity w of the best rigid motion
    (solve I w = H, I and H the inertia and angular momentum about c; regularised along the
    tether axis, where a line of points has no inertia)."""
    c, vc = centre_of_mass(x, v, mass)
    inertia = np.zeros((3, 3))
    h = np.zeros(3)
    for i in range(x.shape[0]):
        d = x[i] - c
        dv = v[i] - vc
        d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        for a in range(3):
            inertia[a, a] += mass[i] * d2
            for b in range(3):
                inertia[a, b] -= mass[i] * d[a] * d[b]
        h[0] += mass[i] * (d[1] * dv[2] - d[2] * dv[1])
        h[1] += mass[i] * (d[2] * dv[0] - d[0] * dv[2])
        h[2] += mass[i] * (d[0] * dv[1] - d[1] * dv[0])
    trace = inertia[0, 0] + inertia[1, 1] + inertia[2, 2]
    for a in range(3):
        inertia[a, a] += 1e-9 * trace
    w = np.linalg.solve(inertia, h)
    return c, vc, w


@njit
def add_lateral_damping(x, v, mass, rate, forces):
    """forces -= rate m_i (v_i - v_rigid(x_i)): mass-proportional damping of the motion relative
    to the best rigid motion (rigid_motion). It leaves the orbit and the libration (the rigid
    mode) alone: zero total force and, to the regularisation, zero torque about c. Its damping
    ratio is rate / (2 omega_k) for a mode at omega_k, so it falls with frequency."""
    c, vc, w = rigid_motion(x, v, mass)
    for i in range(x.shape[0]):
        d = x[i] - c
        vr0 = vc[0] + w[1] * d[2] - w[2] * d[1]
        vr1 = vc[1] + w[2] * d[0] - w[0] * d[2]
        vr2 = vc[2] + w[0] * d[1] - w[1] * d[0]
        forces[i, 0] -= rate * mass[i] * (v[i, 0] - vr0)
        forces[i, 1] -= rate * mass[i] * (v[i, 1] - vr1)
        forces[i, 2] -= rate * mass[i] * (v[i, 2] - vr2)


# ---- the tether's environment loads -------------------------------------------------------------
@njit
def tether_loads(t_s, x, v, blocks, nodes, receivers, receiver_xi, mass, params, state, forces, diag, electrics,
                 reuse):
    """The switched-on force terms' distributed forms (edt_exudyn/engine/forces.py FORCES, ``flexible``;
    the generated ``flexible_loads``) and the lateral damping: forces (N) on the load points x
    (n_points, 3) moving with v.

    Written into ``forces``. mass (n_points,): the mass each load point stands for. params (P_*),
    state (S_*: tip-bias seed, current switch). The electrical state lands in diag (D_*), scaled
    with the current (current_factor: zero when off). electrics (N, 5) keeps each segment's
    J0, J1 and B of the OML solve; with ``reuse`` they are taken from it instead of solved again
    (and diag is left as it is): the implicit solver's later Newton iterations of a step, at the
    same time and a state that differs from the first one by the Newton correction (physics/tether/model.py
    FlexibleLoads). The segment directions, hence the force directions, are always the current ones.
    """
    n = nodes.shape[0] - 1
    for i in range(forces.shape[0]):
        for j in range(3):
            forces[i, j] = 0.0
    if not reuse:
        for j in range(diag.shape[0]):
            diag[j] = 0.0
    P = np.empty((n + 1, 3))
    V = np.empty((n + 1, 3))
    for k in range(n + 1):
        for j in range(3):
            P[k, j] = x[nodes[k], j]
            V[k, j] = v[nodes[k], j]
    flexible_loads(t_s, x, v, P, V, blocks, receivers, receiver_xi, mass, params, state, forces, diag, electrics,
                   reuse)
    if params[P_LATERAL_RATE] != 0.0:
        add_lateral_damping(x, v, mass, params[P_LATERAL_RATE], forces)


@njit
def generalized_loads(t_s, q, q_t, ptr, cols, vals, reference, mass, theta_rad, gravity, gravity_mode,
                      blocks, nodes, receivers, receiver_xi, params, state, forces, diag, electrics, reuse):
    """The whole load path of a case in one call: generalized forces (flat, 3 n_blocks,) of the
    non-central gravity and of ``tether_loads`` on the nodes' coordinates q (exudyn's
    displacements) moving with q_t. forces (n_points, 3) keeps the point forces of tether_loads;
    electrics and reuse as there."""
    x, v, generalized = gravity_load(q, q_t, ptr, cols, vals, reference, mass, theta_rad, gravity, gravity_mode,
                                     True)
    tether_loads(t_s, x, v, blocks, nodes, receivers, receiver_xi, mass, params, state, forces, diag, electrics,
                 reuse)
    scatter(ptr, cols, vals, forces, generalized)
    return generalized.reshape(-1)


# ---- per-step kernels: tension-only set, libration measure and switch, gravity-gradient torque --
@njit
def chain_axial_forces(q, q_t, inner_index, inner_reference, ends, rest_length, stiffness, damping, out):
    """Axial force k (l - l0) + c dl/dt (N) of each element of the lumped chain, into out (N,).

    The inner points from the system's coordinates q, q_t at inner_index (3 per point, plus
    inner_reference); the end attachment points in ends (4, 3): mother and end position, mother
    and end velocity (physics/tether/tension.py ActiveSet)."""
    n = rest_length.shape[0]
    P = np.empty((n + 1, 3))
    V = np.empty((n + 1, 3))
    for j in range(3):
        P[0, j] = ends[0, j]
        P[n, j] = ends[1, j]
        V[0, j] = ends[2, j]
        V[n, j] = ends[3, j]
    for i in range(n - 1):
        for j in range(3):
            c = inner_index[3 * i + j]
            P[i + 1, j] = inner_reference[3 * i + j] + q[c]
            V[i + 1, j] = q_t[c]
    for k in range(n):
        d0 = P[k + 1, 0] - P[k, 0]
        d1 = P[k + 1, 1] - P[k, 1]
        d2 = P[k + 1, 2] - P[k, 2]
        length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        rate = (d0 * (V[k + 1, 0] - V[k, 0]) + d1 * (V[k + 1, 1] - V[k, 1]) + d2 * (V[k + 1, 2] - V[k, 2])) / length
        out[k] = stiffness * (length - rest_length[k]) + damping * rate


@njit
def libration_measure(x, v, mass, out):
    """Libration of the rigid mode of the load points x, v (mother first, far tip last), in out (L_*).

    The direction u is the principal axis of the points' second moment about their centre of
    mass (oriented from the mother to the far tip); its rate is w x u with w the angular
    velocity of the best rigid motion (rigid_motion): a mass-weighted fit, so string and axial
    vibrations, which carry little angular momentum, hardly enter it. Angles (rad) in the
    orbital frame of the centre of mass (e_r, e_t = e_n x e_r, e_n = h/|h|): in-plane
    theta = atan2(u.e_t, u.e_r), out-of-plane phi = asin(u.e_n). Rate u' relative to the orbital
    frame (L_RATE_*), n = |h|/r^2, the centre of mass and its velocity (L_C*, L_VC*), and the libration energy of a rigid dumbbell on a circular
    orbit (Jacobi integral, time in units of 1/n, zero at rest on the local vertical):
    E = |u'|^2/(2 n^2) + (1 - cos^2 phi)/2 + 3 (1 - cos^2 theta cos^2 phi)/2,
    so a pure in-plane swing of amplitude A has E = 3/2 sin^2 A, a pure out-of-plane one 2 sin^2 A.
    """
    c, vc, w = rigid_motion(x, v, mass)
    second = np.zeros((3, 3))
    for i in range(x.shape[0]):
        d = x[i] - c
        for a in range(3):
            for b in range(3):
                second[a, b] += mass[i] * d[a] * d[b]
    vals, vecs = np.linalg.eigh(second)
    u = vecs[:, 2].copy()
    tip = x[x.shape[0] - 1] - x[0]
    if u[0] * tip[0] + u[1] * tip[1] + u[2] * tip[2] < 0.0:
        u = -u
    h = np.cross(c, vc)
    r2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2]
    hn = math.sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2])
    n = hn / r2
    e_r = c / math.sqrt(r2)
    e_n = h / hn
    e_t = np.cross(e_n, e_r)
    # rate of u relative to the orbital frame (which turns with h / r^2)
    rate = np.cross(w - h / r2, u)
    cr = u[0] * e_r[0] + u[1] * e_r[1] + u[2] * e_r[2]
    ct = u[0] * e_t[0] + u[1] * e_t[1] + u[2] * e_t[2]
    cn = u[0] * e_n[0] + u[1] * e_n[1] + u[2] * e_n[2]
    cn = max(-1.0, min(1.0, cn))
    theta = math.atan2(ct, cr)
    phi = math.asin(cn)
    cos2_phi = 1.0 - cn * cn
    cos2_theta = cr * cr / max(cr * cr + ct * ct, 1e-300)
    kinetic = 0.5 * (rate[0] * rate[0] + rate[1] * rate[1] + rate[2] * rate[2]) / (n * n)
    out[L_THETA] = theta
    out[L_PHI] = phi
    out[L_ENERGY] = kinetic + 0.5 * (1.0 - cos2_phi) + 1.5 * (1.0 - cos2_theta * cos2_phi)
    for j in range(3):
        out[L_UX + j] = u[j]
        out[L_RATE_X + j] = rate[j]
        out[L_CX + j] = c[j]
        out[L_VCX + j] = vc[j]
    out[L_MEAN_MOTION] = n


@njit
def libration_switch(t_s, x, v, mass, blocks, cparams, cstate, measure):
    """One step of the libration current switch (physics/tether/control.py): returns the switch (0 or 1).

    Energy-rate feedback with hysteresis: below C_ENERGY_ON the current is on; once the libration
    energy reaches C_ENERGY_OFF the switch controls until the energy is back below C_ENERGY_ON,
    and while it controls the current is on only when its torque takes energy out of the
    libration. That torque is estimated for a straight tether carrying a current whose first
    moment about the centre of mass has the sign of E_m (true when the centre of mass is near
    the emitter end): tau ~ sign(E_m) u x (u x B), so its libration power is
    -sign(E_m) B . (u x u') with B at the centre of mass.
    """
    libration_measure(x, v, mass, measure)
    energy = measure[L_ENERGY]
    cstate[C_ENERGY] = energy
    if cparams[C_ENABLED] == 0.0:
        cstate[C_ON] = 1.0
        return 1.0
    if cstate[C_MODE] == 0.0 and energy >= cparams[C_ENERGY_OFF]:
        cstate[C_MODE] = 1.0
    elif cstate[C_MODE] == 1.0 and energy <= cparams[C_ENERGY_ON]:
        cstate[C_MODE] = 0.0
    on = 1.0
    if cstate[C_MODE] == 1.0:
        fb = blocks[BLK_FORCE]
        omega = fb[FORCE_OMEGA]
        theta = fb[FORCE_GMST0] + omega * t_s
        c = measure[L_CX:L_CX + 3].copy()
        u = measure[L_UX:L_UX + 3].copy()
        rate = measure[L_RATE_X:L_RATE_X + 3].copy()
        B = field_eci_T(t_s, c, theta, blocks[BLK_MAGNETIC])
        vr = relative_velocity(c, measure[L_VCX:L_VCX + 3].copy(), omega)
        em = ((vr[1] * B[2] - vr[2] * B[1]) * u[0] + (vr[2] * B[0] - vr[0] * B[2]) * u[1]
              + (vr[0] * B[1] - vr[1] * B[0]) * u[2])
        ur = np.cross(u, rate)
        power = -(1.0 if em >= 0.0 else -1.0) * (B[0] * ur[0] + B[1] * ur[1] + B[2] * ur[2])
        cstate[C_POWER] = power
        on = 1.0 if power <= 0.0 else 0.0
    else:
        cstate[C_POWER] = 0.0
    cstate[C_ON] = on
    return on


@njit
def rotation_matrix(psi):
    """Rotation matrix of the rotation vector psi (Rodrigues' formula)."""
    angle = math.sqrt(psi[0] * psi[0] + psi[1] * psi[1] + psi[2] * psi[2])
    out = np.eye(3)
    if angle == 0.0:
        return out
    k = psi / angle
    s = math.sin(angle)
    c1 = 1.0 - math.cos(angle)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return out + s * kx + c1 * (kx @ kx)


@njit
def gravity_gradient_torque(r, rotation, inertia_body, mu):
    """Gravity-gradient torque (N m, inertial) on a rigid body at r (m) with attitude ``rotation``
    (body to inertial) and inertia tensor ``inertia_body`` (kg m^2, body frame, about its centre
    of mass): tau = 3 mu / |r|^5 r x (I r), I = R I_b R^T (Hughes, Spacecraft Attitude Dynamics,
    1986, sec. 8.1)."""
    inertia = rotation @ inertia_body @ rotation.T
    ir = inertia @ r
    r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
    f = 3.0 * mu / (r2 * r2 * math.sqrt(r2))
    return f * np.cross(r, ir)
