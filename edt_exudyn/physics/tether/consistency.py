"""Consistency guard of a flexible run: the tether's centre of mass against a point-mass orbit.

Every step of a flexible run can report "converged" while the tether's centre of mass (COM)
drifts away from the orbit (issue 23: 4.8 km after 0.05 days with 20 ANCF elements on the
default solver). ``ComConsistency`` integrates, independently of exudyn, the orbit of a point
mass with the system's total mass M under the same force model: the case's whole gravity
(physics/kernels/gravity_sh.gravity_accel_eci, the point-mass propagator's kernel) at the COM, plus the
resultant of the tether's non-gravitational loads (Lorentz, drag: the compiled load path,
physics/kernels/tether_loads.tether_loads, evaluated afresh at each output sample's load points on copies
of its state, and between samples as the run applied it, kept every LOAD_RECORD_STEP_S by a step
hook, :class:`LoadResultant`; linear between these knots). It is
compared with the flexible COM at every output sample.

What may legitimately separate the two (the bound ``allowed_m``, grown from the anchor):

- the gravity gradient across the extended body. Expanding central gravity about the COM, the
  first-order terms cancel in the mass sum and the second-order one is at most
  3 mu |d|^2 / r^4 per unit mass at offset d, so the COM's acceleration departs from the point's
  by at most eps_gg = 3 mu I_c / (M r^4), I_c = sum m |d|^2 the polar second moment about the COM
  (the straight tether with its bodies, stretched by tension.MAX_STRETCH: a bowed tether has a
  smaller one), times GRADIENT_SAFETY for the harmonics' share. On EM1-tape (I_c / M ~ 1.2e5 m^2)
  eps_gg ~ 4e-8 m/s^2, ~0.3 m over 0.05 days;
- the loads between knots: the linear interpolation's error, at most |second difference| / 8
  of the recorded resultant on each knot interval (with the samples only, no LoadResultant: of the
  sampled resultant, or the whole jump when the current switch changed state between two
  samples). Sampled at 600 s rows only, a switched, ramped, capped current is far from linear
  between them: PER1-flexible's correct chain was 6-540 m off that reference and stopped at 3.97
  days (docs/flexible-convergence.md); with the recorded resultant, 0.2-1.6 m;
- the flexible solver's own orbit error (generalized-alpha at 0.5 s: ~1 m per orbit,
  docs/exudyn-notes.md) and the reference's: the stated tolerance
  ``simulation.flex_com_tolerance_m`` (default DEFAULT_TOLERANCE_M).

An acceleration error e(s) moves a nearby orbit by at most the integral of |Phi_rv(t - s)| |e(s)|
ds, Phi_rv the position-from-velocity block of the Clohessy-Wiltshire transition matrix
(circular orbit at the anchor's mean motion; |Phi_rv(t)| ~ t early, ~3 t after an orbit, the
along-track drift). The bound is that integral over the sample intervals since the anchor
plus the tolerance. The reference is re-anchored on the flexible COM every ``window_s``
(default one orbital period), so the bound stays tight over long runs: the guard stops a COM
that drifts faster than the tolerance per window, not the slow, legitimate phase error of a
month-long run.
"""
from __future__ import annotations

import copy
import math

import numpy as np

from edt_exudyn.physics.kernels.dop853_arc import dop853_tableau, gravity_force_arc
from edt_exudyn.physics.kernels.layout import BLK_FORCE, BLK_GRAVITY, FORCE_GMST0, FORCE_OMEGA, GRAVITY_MU
from edt_exudyn.physics.kernels.status import STATUS_INCONSISTENT
from edt_exudyn.physics.kernels.tether_loads import S_CURRENT_ON, tether_loads
from edt_exudyn.physics.tether.tension import MAX_STRETCH

DEFAULT_TOLERANCE_M = 10.0   # the solvers' own COM error allowance per window (module docstring)
GRADIENT_SAFETY = 1.5        # harmonics and body offsets on top of the central-gravity bound
# the loads' resultant between samples is kept at the steps of the run, at most this often (s)
LOAD_RECORD_STEP_S = 1.0
KNOT_MAX_STEP_S = 10.0       # the reference's DOP853 substep, at most (_propagate; its error: < 1e-9 m a substep)


def second_moment_kg_m2(model):
    """Polar second moment sum m |d|^2 (kg m^2) of the straight tether and its two bodies about their
    centre of mass: mother at -|its attachment|, tether on [0, L], end body at L + |its attachment|,
    plus the bodies' own (half the trace of their inertia tensors)."""
    length = model.length_m
    rho_a = model.mass_per_length_kg_m
    s_mother = -float(np.linalg.norm(model.mother_attachment_m))
    s_end = length + float(np.linalg.norm(model.end_attachment_m))
    mass = model.mother_mass_kg + model.end_mass_kg + rho_a * length
    s_c = (model.mother_mass_kg * s_mother + model.end_mass_kg * s_end + rho_a * length * length / 2) / mass
    rod = rho_a * ((length - s_c) ** 3 + s_c ** 3) / 3.0
    own = 0.5 * (np.trace(np.atleast_2d(model.mother_inertia_kg_m2)) + np.trace(np.atleast_2d(model.end_inertia_kg_m2)))
    return model.mother_mass_kg * (s_mother - s_c) ** 2 + model.end_mass_kg * (s_end - s_c) ** 2 + rod + float(own)


def cw_position_from_velocity_norm(t_s, mean_motion):
    """Spectral norm of the Clohessy-Wiltshire block Phi_rv(t) (s): the position (m) after t of a
    unit velocity (m/s) given at 0, for arrays of t (x radial, y along-track, z normal)."""
    x = np.asarray(t_s, dtype=float) * mean_motion
    a, b = np.sin(x), 2.0 * (1.0 - np.cos(x))
    d = 4.0 * np.sin(x) - 3.0 * x
    # in-plane block [[a, b], [-b, d]] / n; its largest singular value, then the normal sin(x) / n
    frob2, det = a * a + 2.0 * b * b + d * d, a * d + b * b
    sigma = np.sqrt(0.5 * (frob2 + np.sqrt(np.maximum(frob2 * frob2 - 4.0 * det * det, 0.0))))
    return np.maximum(sigma, np.abs(a)) / mean_motion


class LoadResultant:
    """A step hook (solve.TetherStepper's ``step_hooks``) that keeps the resultant (N) of the
    tether's non-gravitational loads as the run applied them, every LOAD_RECORD_STEP_S or every
    step if longer: at the start of a step ``loads.forces`` holds the last evaluation of the step
    before, i.e. the loads at the state of this instant. ``take(t0, t1)`` hands over the knots
    strictly inside (t0, t1) and forgets those up to t1.

    Why: sampled only at the output rows and interpolated linearly (as it was), the resultant of a
    switched, ramped and capped current is far from linear over a 600 s row (PER1-flexible near
    3.97 days: 0.047 N at one row, 0.003 N at the next), and the reference orbit took errors of
    metres (docs/flexible-convergence.md, "The guard at PER1-flexible's 3.97 days")."""

    def __init__(self, loads, record_step_s=LOAD_RECORD_STEP_S):
        self.loads, self.record_step_s = loads, float(record_step_s)
        self.clear()

    def clear(self):
        self.times, self.forces, self.next_s = [], [], -math.inf

    def __call__(self, mbs, t_s, q, q_t):
        # stamped with the time of the evaluation ``loads.forces`` holds (its OML solution's), not the
        # hook's t: exudyn passes the END time of the step about to be taken (relative_frame.py), one
        # step late, which at the centre-of-mass frame's 20 s steps shifted the guard's loads by 20 s
        evaluated_s = getattr(self.loads, "t_electrics", math.nan)
        t_s = float(evaluated_s) if math.isfinite(evaluated_s) and evaluated_s <= t_s else float(t_s)
        if t_s >= self.next_s:
            self.times.append(t_s)
            self.forces.append(np.sum(self.loads.forces, axis=0))
            self.next_s = t_s + self.record_step_s

    def take(self, t0_s, t1_s):
        times = np.array(self.times)
        inside = (times > t0_s + 1e-9) & (times < t1_s - 1e-9)
        knots = (times[inside], np.array(self.forces).reshape(-1, 3)[inside])
        keep = times > t1_s - 1e-9
        self.times = times[keep].tolist()
        self.forces = [f for f, k in zip(self.forces, keep) if k]
        return knots


class ComConsistency:
    """The per-sample check: ``check(sample_time_s, cm_position_m, cm_velocity_m_s)`` returns None
    or (STATUS_INCONSISTENT, message). ``max_deviation_m`` and ``max_ratio`` (deviation over its
    bound) are kept for the summary; ``reference`` is the point-mass state at the last sample."""

    def __init__(self, blocks, model, loads, tolerance_m=DEFAULT_TOLERANCE_M, window_s=None, resultant=None):
        self.gravity = np.ascontiguousarray(blocks[BLK_GRAVITY], dtype=float)
        fb = blocks[BLK_FORCE]
        self.theta0, self.omega = float(fb[FORCE_GMST0]), float(fb[FORCE_OMEGA])
        self.mu = float(self.gravity[GRAVITY_MU])
        self.loads = loads
        self.resultant = resultant      # a LoadResultant fed by the run's steps, or None: the samples only
        self.mass_kg = float(np.sum(loads.mass)) if loads is not None else model.total_mass_kg
        self.second_moment = second_moment_kg_m2(model) * (1.0 + MAX_STRETCH) ** 2
        self.tolerance_m = float(tolerance_m)
        self.window_s = window_s
        self.max_deviation_m = 0.0
        self.max_ratio = 0.0
        self.anchor = None

    def _force_N(self, t_s, points):
        """The loads' resultant (N) and the current switch at the sample: evaluated afresh at the
        load points (x, v) when given, on copies of the loads' state (the run is not touched; an
        explicit solver's last load call is at a predicted stage, not the sampled state), else
        the last evaluation's forces."""
        loads = self.loads
        if loads is None or not getattr(loads, "active", False):
            return np.zeros(3), 1.0
        if points is None:
            return np.sum(loads.forces, axis=0), float(loads.state[S_CURRENT_ON])
        forces = np.zeros_like(loads.forces)
        tether_loads(t_s, np.ascontiguousarray(points[0]), np.ascontiguousarray(points[1]), loads.blocks, loads.nodes,
                     loads.receivers, loads.receiver_xi, loads.mass, loads.params, loads.state.copy(), forces,
                     np.zeros_like(loads.diag), np.zeros_like(loads.oml_solution), False)
        return np.sum(forces, axis=0), float(loads.state[S_CURRENT_ON])

    def _anchor(self, t_s, r, v, force, current_on):
        radius, speed2 = float(np.linalg.norm(r)), float(np.dot(v, v))
        semi_major = 1.0 / (2.0 / radius - speed2 / self.mu)
        self.mean_motion = math.sqrt(self.mu / abs(semi_major) ** 3)
        window = 2.0 * math.pi / self.mean_motion if self.window_s is None else self.window_s
        self.anchor = t_s
        self.until = t_s + window
        self.reference = np.r_[r, v]
        self.last = (t_s, force, current_on)
        self.previous_force = None
        self.intervals = []                  # (midpoint time s, length s, acceleration error bound m/s^2)

    def _propagate(self, times, forces):
        """The reference from times[0] to times[-1] under gravity and the resultant, linear between knots
        (compiled DOP853 at substeps of at most KNOT_MAX_STEP_S between knots: physics/kernels/dop853_arc.py).
        The force's kinks between knots (a ramp's end between two rows of a run without a LoadResultant)
        fall inside substeps: a kink of 1e-6 m/s^3 costs ~h^3/6 of it, 0.2 mm at 10 s."""
        tableau = dop853_tableau()
        return gravity_force_arc(np.ascontiguousarray(times, dtype=float), np.ascontiguousarray(forces, dtype=float),
                                 np.ascontiguousarray(self.reference, dtype=float), 1.0 / self.mass_kg,
                                 KNOT_MAX_STEP_S, self.theta0, self.omega, self.gravity,
                                 tableau.A, tableau.B, tableau.C)

    STATE_FIELDS = ("anchor", "until", "reference", "last", "previous_force", "intervals", "mean_motion",
                    "max_deviation_m", "max_ratio")

    def state(self):
        """Everything ``check`` changes, for ``restore`` (a row undone and retaken by the run)."""
        return {name: copy.deepcopy(getattr(self, name, None)) for name in self.STATE_FIELDS}

    def restore(self, state):
        for name, value in state.items():
            setattr(self, name, copy.deepcopy(value))
        if self.resultant is not None:       # the undone steps' knots
            self.resultant.clear()

    def allowed_m(self, t_s):
        """The bound (m) at t_s on the distance between the flexible COM and the reference."""
        if not self.intervals:
            return self.tolerance_m
        mid, length, eps = (np.array(c) for c in zip(*self.intervals))
        return self.tolerance_m + float(np.sum(eps * length * cw_position_from_velocity_norm(t_s - mid,
                                                                                             self.mean_motion)))

    def check(self, sample_time_s, cm_position_m, cm_velocity_m_s, load_points=None):
        """None, or (STATUS_INCONSISTENT, message); load_points (x, v) (n, 3): the loads' points
        at the sample (physics/tether/model.FlexibleLoads.points), for the loads' resultant."""
        r = np.asarray(cm_position_m, dtype=float)
        v = np.asarray(cm_velocity_m_s, dtype=float)
        force, current_on = self._force_N(sample_time_s, load_points)
        if self.anchor is None:
            self._anchor(sample_time_s, r, v, force, current_on)
            return None
        t0, f0, on0 = self.last
        gradient = 3.0 * GRADIENT_SAFETY * self.mu * self.second_moment / (self.mass_kg * float(r @ r) ** 2)
        self.intervals.append((0.5 * (t0 + sample_time_s), sample_time_s - t0, gradient))
        if self.resultant is not None:
            inner_t, inner_f = self.resultant.take(t0, sample_time_s)
            times, forces = np.r_[t0, inner_t, sample_time_s], np.vstack([f0, inner_f, force])
            self.reference = self._propagate(times, forces)
            # linear between knots: error at most |second difference| / 8 on each knot interval,
            # put at the row's start (the largest transition weight over the row)
            h = np.diff(times)
            second = np.linalg.norm(np.diff(forces, 2, axis=0), axis=1) if times.size > 2 else np.zeros(0)
            impulse = float(np.sum(second / 8.0 * 0.5 * (h[1:] + h[:-1])))
            self.intervals.append((t0, 1.0, impulse / self.mass_kg))
        else:
            self.reference = self._propagate(np.array([t0, sample_time_s]), np.vstack([f0, force]))
            if current_on != on0:            # switched at an unknown instant within the interval
                interpolation = float(np.linalg.norm(force - f0))
            elif self.previous_force is not None:
                interpolation = float(np.linalg.norm(force - 2.0 * f0 + self.previous_force)) / 8.0
            else:
                interpolation = 0.0
            self.intervals[-1] = (0.5 * (t0 + sample_time_s), sample_time_s - t0,
                                  gradient + interpolation / self.mass_kg)
        self.previous_force, self.last = f0, (sample_time_s, force, current_on)
        deviation = float(np.linalg.norm(r - self.reference[:3]))
        allowed = self.allowed_m(sample_time_s)
        self.max_deviation_m = max(self.max_deviation_m, deviation)
        self.max_ratio = max(self.max_ratio, deviation / allowed)
        if deviation <= allowed:
            if sample_time_s >= self.until - 1e-9:       # a new window from this sample's COM
                self._anchor(sample_time_s, r, v, force, current_on)
            return None
        return STATUS_INCONSISTENT, (
            f"the tether's centre of mass departed from its point-mass orbit at t = {sample_time_s:.6g} s: "
            f"{deviation:.4g} m from the orbit integrated from t = {self.anchor:.6g} s under the same gravity "
            f"and loads, above the bound of {allowed:.4g} m (simulation.flex_com_tolerance_m = "
            f"{self.tolerance_m:g} m plus the gravity-gradient and load-sampling allowance, "
            "physics/tether/consistency.py): the flexible solver is not resolving the orbit (elements, step or solver)")
