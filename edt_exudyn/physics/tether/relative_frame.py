"""The flexible tether relative to a non-rotating frame on its centre of mass (``simulation.flex_frame
= "com_relative"``, issue 23 item 1).

In inertial coordinates the orbit lives in exudyn's coordinates (7e6 m): generalized-alpha's own
orbit error grows with the step (~1 m per 2 orbits at 0.5 s, second order) and strains of 1e-6 are
lost against those coordinates, so the step is set by the orbit, not by the tether's physics
(docs/exudyn-notes.md). Here exudyn integrates only the relative motion x_i = r_i - R(t) of the
tether's points about a frame that translates with the centre of mass R(t), V(t):

    m_i x_i'' = m_i g(R + x_i) + F_i - m_i A_cm,     A_cm = (1/M) sum_j (m_j g(R + x_j) + F_j),

exact in a translating frame (no rotation: no Coriolis or centrifugal terms). The loads F_i (Lorentz,
drag, lateral damping) are evaluated at the absolute positions R + x_i and velocities V + x_i'; the
whole gravity (central term and harmonics) goes through the one load object (physics/tether/loads.py),
exudyn's C++ gravity connectors are not built (builder.build with ``frame``). Since the loads of
the relative system sum to zero at every evaluation, and generalized-alpha and RK44 are linear in
the forces, sum m_i x_i stays at its start (zero) to round-off: ``check_frame`` stops a run where it
does not.

The centre of mass's orbit R'' = A_cm(t) is integrated beside exudyn (``ComFrame``), as
R'' = g(R) + p(t), p = A_cm - g(R) (the tidal remainder and the loads' resultant over M: ~1e-4 m/s^2),
with g the case's whole gravity (gravity_sh.gravity_accel_eci, the point-mass propagator's kernel):

- within a step, the load calls at t > t_n take R(t) from a predicted arc from the last synchronised
  state (t_n, R_n, V_n), p extrapolated linearly from its last two step-end values (the tidal load
  depends on R only through the field's gradient, so a prediction error of millimetres is harmless);
- every load call records its A_cm; at the next step (the pre-step hook) or sample, the arc from
  t_n to the last call's time t_{n+1} is integrated again with p linear between p_n and the recorded
  p_{n+1}: the orbit follows the loads' resultant to second order in the step (trapezoidal), not the
  first-order splitting error of a force held over the step.

Arcs are classical Runge-Kutta in compiled code, substeps of at most ``SUBSTEP_S`` (its error on a
600 km orbit: ~1e-5 m per substep; docs/exudyn-notes.md has the measurements).
"""
from __future__ import annotations

import math

import numpy as np

from edt_exudyn.physics.kernels.gravity_sh import gravity_accel_eci
from edt_exudyn.physics.kernels.jit import njit
from edt_exudyn.physics.kernels.status import STATUS_INCONSISTENT

SUBSTEP_S = 2.5            # the corrected arc's Runge-Kutta substep (module docstring)
PREDICT_SUBSTEP_S = 30.0   # the predicted arc's: it only places the loads' points within a step
RELATIVE_STEP_S = 20.0     # the cap of generalized-alpha's default step in this frame (step_rule.py, docs/exudyn-notes.md)
FRAME_COM_TOLERANCE_M = 1e-3   # |sum m_i x_i| / M beyond which the relative system is not what it claims


@njit
def _arc_accel(r, t, t0, theta0, omega, gravity, p0, pdot):
    a = gravity_accel_eci(r, theta0 + omega * t, gravity)
    for j in range(3):
        a[j] += p0[j] + (t - t0) * pdot[j]
    return a


@njit
def com_arc(t0, y0, t1, substep_s, theta0, omega, gravity, p0, pdot):
    """The centre of mass's state (6,) at t1 from y0 at t0 under R'' = g(R) + p0 + (t - t0) pdot:
    classical Runge-Kutta, ceil((t1 - t0) / substep_s) equal substeps."""
    n = max(1, int(math.ceil((t1 - t0) / substep_s - 1e-9)))
    h = (t1 - t0) / n
    y = y0.copy()
    for i in range(n):
        t = t0 + i * h
        r, v = y[:3], y[3:]
        k1v = _arc_accel(r, t, t0, theta0, omega, gravity, p0, pdot)
        k2r = v + 0.5 * h * k1v
        k2v = _arc_accel(r + 0.5 * h * v, t + 0.5 * h, t0, theta0, omega, gravity, p0, pdot)
        k3r = v + 0.5 * h * k2v
        k3v = _arc_accel(r + 0.5 * h * k2r, t + 0.5 * h, t0, theta0, omega, gravity, p0, pdot)
        k4r = v + h * k3v
        k4v = _arc_accel(r + h * k3r, t + h, t0, theta0, omega, gravity, p0, pdot)
        out = np.empty(6)
        out[:3] = r + h / 6.0 * (v + 2.0 * k2r + 2.0 * k3r + k4r)
        out[3:] = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        y = out
    return y


@njit
def to_absolute(q, q_t, position_blocks, r, v):
    """Flat coordinates and rates of the nodes' blocks with the frame's r, v added to the position blocks."""
    qa, qta = q.copy(), q_t.copy()
    for b in position_blocks:
        for j in range(3):
            qa[3 * b + j] += r[j]
            qta[3 * b + j] += v[j]
    return qa, qta


@njit
def relative_generalized(generalized, qa, reference, interpolation, mass, block_mass, position_blocks, mu):
    """The relative system's generalized loads (flat) from the inertial path's ``generalized`` (flat,
    without the central gravity) at absolute coordinates qa: plus the central gravity -mu m_i x_i / |x_i|^3
    at the load points x = interpolation (reference + qa), minus block_mass a_cm; and a_cm (3,)."""
    n_points, n_blocks = interpolation.shape
    out = generalized.copy()
    for k in range(n_points):
        x0 = x1 = x2 = 0.0
        for b in range(n_blocks):
            w = interpolation[k, b]
            if w != 0.0:
                x0 += w * (reference[b, 0] + qa[3 * b])
                x1 += w * (reference[b, 1] + qa[3 * b + 1])
                x2 += w * (reference[b, 2] + qa[3 * b + 2])
        scale = -mu * mass[k] / (x0 * x0 + x1 * x1 + x2 * x2) ** 1.5
        for b in range(n_blocks):
            w = interpolation[k, b]
            if w != 0.0:
                out[3 * b] += w * scale * x0
                out[3 * b + 1] += w * scale * x1
                out[3 * b + 2] += w * scale * x2
    a_cm = np.zeros(3)
    total = 0.0
    for b in position_blocks:
        total += block_mass[b]
        for j in range(3):
            a_cm[j] += out[3 * b + j]
    for j in range(3):
        a_cm[j] /= total
    for b in range(n_blocks):
        for j in range(3):
            out[3 * b + j] -= block_mass[b] * a_cm[j]
    return out, a_cm


def position_block_mask(model):
    """(n_blocks,) True for the load object's position blocks (exudyn's node coordinates in 3-blocks,
    builder.py): the chain's rigid ends and ANCF's rigid ends are (position, rotation vector), the
    cable nodes (position, slope), the chain's inner points positions only."""
    n = model.elements
    if model.discretisation == "lumped_mass":
        return np.r_[True, False, np.ones(n - 1, dtype=bool), True, False]
    pairs = [True, False] * (n + 1)
    if model.rigid_ends:
        pairs = [True, False] + pairs + [True, False]
    return np.array(pairs, dtype=bool)


class ComFrame:
    """The centre of mass's orbit R(t), V(t) beside exudyn and the relative loads (module docstring).

    ``t``, ``y`` (R, V) the synchronised state, ``p`` the remainder acceleration there and ``pdot`` its
    rate over the last step; ``last_t``, ``last_p`` the last load call's."""

    def __init__(self, y0, gravity, theta0, omega, t0=0.0):
        self.gravity = np.ascontiguousarray(gravity, dtype=float)
        self.mu = float(self.gravity[1])
        self.theta0, self.omega = float(theta0), float(omega)
        self.t, self.y = float(t0), np.array(y0[:6], dtype=float)
        self.p, self.pdot = np.zeros(3), np.zeros(3)
        self.p_known = False       # p at the start: from the solver's first load call there
        self.last_t, self.last_p = math.nan, np.zeros(3)
        self.recorded = {}         # time -> p of the last load call at that time, after the synchronised one
        self.pending = None        # the end time of the step under way (exudyn's pre-step hook gets it)
        self.predicted = {}
        self.arcs = 0

    def bind(self, load_points, model):
        """The load points' dense interpolation, reference blocks (relative, m), masses (kg)."""
        self.interpolation = np.ascontiguousarray(load_points.interpolation, dtype=float)
        self.interpolation_t = np.ascontiguousarray(self.interpolation.T)
        self.reference = np.ascontiguousarray(load_points.reference_blocks_m, dtype=float)
        self.mass = np.ascontiguousarray(load_points.mass_kg, dtype=float)
        self.total_mass = float(self.mass.sum())
        self.block_mass = self.interpolation_t @ self.mass     # the frame's inertial load per unit acceleration
        self.positions = position_block_mask(model)
        self.position_index = np.flatnonzero(self.positions).astype(np.int64)
        if self.positions.size != self.reference.shape[0]:
            raise ValueError(f"position blocks {self.positions.size} != the load object's {self.reference.shape[0]}")

    # ---- the orbit -------------------------------------------------------------------------------
    def _g(self, r, t):
        return gravity_accel_eci(np.ascontiguousarray(r), self.theta0 + self.omega * t, self.gravity)

    def state_at(self, t):
        """(R, V) at t: the synchronised state, or a predicted arc from it (module docstring)."""
        if t == self.t:
            return self.y[:3], self.y[3:]
        y = self.predicted.get(t)
        if y is None:
            y = com_arc(self.t, self.y, t, PREDICT_SUBSTEP_S, self.theta0, self.omega, self.gravity, self.p,
                        self.pdot)
            if len(self.predicted) > 8:
                self.predicted.clear()
            self.predicted[t] = y
        return y[:3], y[3:]

    def record(self, t, r, a_cm):
        """A load call's centre-of-mass acceleration a_cm at t (R(t) = r): its remainder p (at the start, the
        synchronised state's own: without it the first arc would take p = 0 there, a velocity error of
        p h / 2, 1.4e-3 m/s on EM1-tape at 20 s)."""
        self.last_t, self.last_p = t, a_cm - self._g(r, t)
        if t > self.t:
            self.recorded[t] = self.last_p
        if not self.p_known and t == self.t:
            self.p, self.p_known = self.last_p.copy(), True

    def sync(self, t=None):
        """Integrate the orbit again from the synchronised state to t (default: the last load call's
        time) with the remainder linear between its value there and the last one recorded at t (an
        accepted step's end: a step that failed and was taken again shorter recorded other times);
        the new synchronised state. Returns (R, V)."""
        t = self.last_t if t is None else t
        if not t > self.t:
            return self.y[:3], self.y[3:]
        p_end = self.recorded.get(t)
        if p_end is None:
            p_end = self.p + (t - self.t) * self.pdot
        pdot = (p_end - self.p) / (t - self.t)
        self.y = com_arc(self.t, self.y, t, SUBSTEP_S, self.theta0, self.omega, self.gravity, self.p, pdot)
        self.t, self.p, self.pdot = float(t), p_end.copy(), pdot
        self.p_known = True
        self.predicted.clear()
        self.recorded = {k: v for k, v in self.recorded.items() if k > t}
        self.arcs += 1
        return self.y[:3], self.y[3:]

    def pre_step(self, mbs, t, q, q_t):
        """exudyn's pre-step hook (first of the hooks), called with the end time t of the step about to
        be taken: a later t than the last one means that step was accepted, so synchronise on it (an
        earlier one: it failed and is taken again shorter; its load calls are not used)."""
        if self.pending is not None and t > self.pending:
            self.sync(self.pending)
        self.pending = t

    def settle(self):
        """After exudyn returned (its last step accepted): synchronise on that step. Returns (R, V)."""
        if self.pending is not None and self.pending > self.t:
            return self.sync(self.pending)
        return self.y[:3], self.y[3:]

    @property
    def position(self):
        return self.y[:3]

    @property
    def velocity(self):
        return self.y[3:]

    def state(self):
        """What ``restore`` continues from: t, R, V, p, pdot (14,)."""
        return np.r_[self.t, self.y, self.p, self.pdot]

    def restore(self, state):
        state = np.asarray(state, dtype=float)
        self.t, self.y, self.p, self.pdot = float(state[0]), state[1:7].copy(), state[7:10].copy(), state[10:13].copy()
        self.p_known = True
        self.last_t, self.last_p = math.nan, np.zeros(3)
        self.recorded, self.pending = {}, None
        self.predicted.clear()

    # ---- the relative loads ----------------------------------------------------------------------
    def generalized(self, inertial, t, q, q_t, theta, same_step):
        """The relative system's generalized loads (flat) at exudyn's relative coordinates q, rates q_t:
        ``inertial(t, q, q_t, theta, same_step)`` (FlexibleLoads' path) at the absolute ones, plus the
        central gravity at the load points, minus the frame's inertial load m_i A_cm."""
        r, v = self.state_at(t)
        qa, qta = to_absolute(q, q_t, self.position_index, r, v)
        out, a_cm = relative_generalized(inertial(t, qa, qta, theta, same_step), qa, self.reference,
                                         self.interpolation, self.mass, self.block_mass, self.position_index, self.mu)
        self.record(t, r, a_cm)
        return out

    def jacobian(self, rate):
        """``jacobian(q, f_ode2, f_ode2_t) -> (k, 3) triplets`` of what Newton's matrix misses at this
        frame's long steps, added through the load object (loads.py; exudyn's left-hand-side sign): the
        lateral damping -rate m_i (v_i - v_rigid)'s lumped rate derivative rate m_i (its rigid part left
        out). Measured on PER1-flexible at 20 s: 6.5 Newton iterations a step with it, 6.9 without. (The
        chain springs' geometric stiffness added as well made it worse with either sign: 7.9-8.4 on
        EM1-tape's chain, against 6.7: exudyn's spring Jacobian has it.)"""
        blocks = np.flatnonzero(self.positions)
        rows = (3 * blocks[:, None] + np.arange(3)).reshape(-1)
        damping = rate * np.repeat(self.block_mass[blocks], 3)
        diagonal = np.column_stack([rows, rows, damping]).astype(float)

        def triplets(q, f_ode2, f_ode2_t):
            out = diagonal.copy()        # the rows and columns are fixed: only the values scale
            out[:, 2] *= f_ode2_t
            return out
        return triplets

    def absolute(self, x, v):
        """Load points or nodes (n, 3) relative -> absolute at the synchronised state."""
        return x + self.y[:3], v + self.y[3:]


def check_frame(frame, cm_position_m, time_s):
    """None, or (STATUS_INCONSISTENT, message) when the relative system's centre of mass left the frame's
    origin by more than FRAME_COM_TOLERANCE_M (its loads sum to zero: module docstring)."""
    offset = float(np.linalg.norm(np.asarray(cm_position_m) - frame.position))
    if offset <= FRAME_COM_TOLERANCE_M:
        return None
    return STATUS_INCONSISTENT, (
        f"the tether's centre of mass left the origin of its centre-of-mass frame at t = {time_s:.6g} s: "
        f"|sum m_i x_i| / M = {offset:.4g} m, above {FRAME_COM_TOLERANCE_M:g} m (the relative loads sum to zero, "
        "so this is the solver's failure: physics/tether/relative_frame.py)")
