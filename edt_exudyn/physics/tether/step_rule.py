"""generalized-alpha's default step in the centre-of-mass frame, chosen by the libration the loads can drive
(issue 23 item 4: "the step is chosen by accuracy, not by the axial wave").

What the step's error follows (measured: docs/exudyn-notes.md, "The frame's default step"): not the string
modes (a light end mass lowers the tension and so slows them; the long step gives up their phase, the shape,
at no cost to the centre of mass), nor the end mass's own pendulum on the last element (omega^2 = 3 n^2 L / L_e
whatever its mass), but the tether's rotation as a whole, which the Lorentz torque drives: without it a light
end mass is as exact at 20 s as a heavy one; with it a light system that the gravity gradient cannot hold turns
over, and the step's second-order error grows as the cube of that rotation's rate.

So the step keeps the second-order phase error that rotation accumulates per orbit at a fixed level,

    Omega^2 = 3 n^2 + tau_L / I,    (Omega h)^2 Omega / n = PHASE_ERROR,    step = min(RELATIVE_STEP_S, h),

(Omega h)^2 the error per radian of a second-order method (generalized-alpha's: up to its constant) and
Omega / n the radians per orbit; 3 n^2 the in-plane gravity-gradient libration (the Lorentz-free case:
Omega = sqrt(3) n, above the cap at 600 km) and tau_L / I the angular acceleration of the Lorentz torque's
scale on the tether's moment of inertia about the system's centre of mass: the current at its ohmic limit
sigma A E_m (E_m = (v + omega_E r) B at perigee, the dipole's polar field 2 B_0 (R / r_p)^3), or the law's cap
(``electric.control = "current_limit"``), along the whole conductor: tau_L = I_c B (s_c^2 + (L - s_c)^2) / 2.
A scale, not the run's torque (the OML current of a passive bare tape is well below the ohmic limit):
PHASE_ERROR is set on measurements and leaves PER1-flexible at the cap. A fixed fraction of the period
2 pi / Omega (a fixed error per radian, not per orbit) cannot do both: with the error growing as Omega^3, a
fraction that leaves PER1-flexible at 20 s left the light end-mass case's tension peaks at the issue's bound.
The libration switch is not counted (it bounds the amplitude, not the torque).
"""
from __future__ import annotations

import math

from edt_exudyn import constants as C

PHASE_ERROR = 0.01           # (Omega h)^2 Omega / n (docs/exudyn-notes.md: step against error)
DIPOLE_FIELD_T = 3.0e-5      # the geomagnetic dipole's equatorial surface field (IGRF 2000-2020: 29.8-30.1 uT)
DIPOLE_RADIUS_M = 6371200.0  # IGRF's reference radius


def tether_inertia_kg_m2(model):
    """Moment of inertia (kg m^2) of the straight tether with its bodies (points) about the system's centre
    of mass; and s_c, the centre of mass's distance from the mother along the tether (m)."""
    big_l, rho_a = model.length_m, model.mass_per_length_kg_m
    s_c = (model.end_mass_kg * big_l + model.tether_mass_kg * big_l / 2) / model.total_mass_kg
    inertia = (model.mother_mass_kg * s_c ** 2 + model.end_mass_kg * (big_l - s_c) ** 2
               + rho_a * ((big_l - s_c) ** 3 + s_c ** 3) / 3.0)
    return inertia, s_c


def lorentz_torque_scale_N_m(model, perigee_m, perigee_speed_m_s, conductivity_S_m, current_cap_A=math.inf):
    """tau_L (N m): the ohmic-limit current (or the cap) along the whole tether in the dipole's polar field at
    perigee, about the system's centre of mass (module docstring)."""
    field_T = 2.0 * DIPOLE_FIELD_T * (DIPOLE_RADIUS_M / perigee_m) ** 3
    emf_V_m = (perigee_speed_m_s + C.OMEGA_EARTH_RAD_S * perigee_m) * field_T
    current_A = min(conductivity_S_m * model.area_m2 * emf_V_m, current_cap_A)
    s_c = tether_inertia_kg_m2(model)[1]
    return current_A * field_T * (s_c ** 2 + (model.length_m - s_c) ** 2) / 2.0


def libration_rate_rad_s(model, mean_motion_rad_s, lorentz_torque_N_m):
    """Omega (rad/s): the fastest rotation of the tether as a whole that the loads drive (module docstring)."""
    inertia = tether_inertia_kg_m2(model)[0]
    return math.sqrt(3.0 * mean_motion_rad_s ** 2 + lorentz_torque_N_m / inertia)


def frame_step_s(libration_rate, mean_motion_rad_s, cap_s):
    """generalized-alpha's default step (s) in the frame: (Omega h)^2 Omega / n = PHASE_ERROR, at most ``cap_s``
    (relative_frame.RELATIVE_STEP_S)."""
    return min(cap_s, math.sqrt(PHASE_ERROR * mean_motion_rad_s / libration_rate ** 3))
