"""Libration control of the flexible tether: an on/off current switch evaluated at every step.

Law ("libration_onoff"; ``electric.libration_limit_deg`` > 0 switches it on): energy-rate
feedback with hysteresis, after the energy-based switching laws of the EDT literature (Corsi &
Iess, "Stability and control of electrodynamic tethers for de-orbiting applications", Acta
Astronautica 48, 2001; Williams, "Energy rate feedback for libration control of electrodynamic
tethers", J. Guidance, Control and Dynamics 29, 2006). An uncontrolled EDT is dynamically
unstable: the Lorentz torque pumps the libration (out of plane first on inclined orbits) until
the tether tumbles.

- Measure (physics/kernels/tether_loads.libration_measure): the rigid mode of the whole tether, the
  principal axis of the mass distribution and the angular velocity of the best rigid motion, so
  string and axial vibrations hardly enter it. Its libration energy (Jacobi integral of a rigid
  dumbbell on a circular orbit, in units of the orbit rate) is
  E = |u'|^2 / (2 n^2) + (1 - cos^2 phi) / 2 + 3 (1 - cos^2 theta cos^2 phi) / 2,
  conserved without the Lorentz torque; a pure in-plane swing of amplitude A has E = 3/2 sin^2 A.
- Thresholds: E_off = 3/2 sin^2(limit), E_on = 3/2 sin^2(limit - ``electric.libration_hysteresis_deg``).
  Below E_off the current is on. From E >= E_off until E <= E_on the switch controls: the current
  is on only while its torque takes energy out of the libration (its libration power
  -sign(E_m) B . (u x u') <= 0, physics/kernels/tether_loads.libration_switch), off while it would pump.
  So the current stays on whenever the libration allows and about half the time while it is
  being brought down; with the current off the libration energy is conserved, never raised.
- The current follows the switch at a limited rate: it goes from off to on (and back) over
  ``electric.current_ramp_s`` (0: at once), the time the start ramp takes too. A step change of
  the Lorentz load (~0.07 N on EM1's tape, against ~0.1 N of gravity-gradient tension) releases
  the tether's bow at once and can leave the chain slack (docs/performance.md, "The current
  ramp"); ramped over a few string periods the bow follows quasi-statically.
- Evaluated before every integration step (exudyn's pre-step hook), not at output rows; the
  duty cycle (the mean current factor over the steps since the previous row) is an output column.
"""
from __future__ import annotations

import math

import numpy as np

from edt_exudyn.physics.kernels import tether_loads as TL


def energy_of_amplitude(amplitude_rad):
    """Libration energy of a pure in-plane swing of the given amplitude: 3/2 sin^2 A."""
    return 1.5 * math.sin(min(abs(amplitude_rad), math.pi / 2)) ** 2


def amplitude_of_energy_deg(energy):
    """In-plane amplitude (deg) with the same libration energy (90 deg past a tumble's energy)."""
    return np.degrees(np.arcsin(np.sqrt(np.clip(np.asarray(energy) / 1.5, 0.0, 1.0))))


class LibrationSwitch:
    """Pre-step hook: sets ``loads.state[S_CURRENT_ON]`` from the state at every step."""

    def __init__(self, loads, limit_rad, hysteresis_rad, ramp_s=0.0):
        self.loads = loads
        self.ramp_s = ramp_s
        if limit_rad > 0.0:     # the switch's own rate limit replaces the kernel's start ramp
            loads.params[TL.P_RAMP_S] = 0.0
        self.factor = 0.0 if (ramp_s > 0.0 and limit_rad > 0.0) else 1.0
        self.t_prev = 0.0
        self.sums = np.zeros(2)        # steps, sum of the current factor
        self.params = np.zeros(TL.C_PARAM_SIZE)
        self.params[TL.C_ENABLED] = 1.0 if limit_rad > 0.0 else 0.0
        self.params[TL.C_ENERGY_OFF] = energy_of_amplitude(limit_rad)
        self.params[TL.C_ENERGY_ON] = energy_of_amplitude(max(limit_rad - hysteresis_rad, 0.0))
        self.state = np.zeros(TL.C_STATE_SIZE)
        self.state[TL.C_ON] = 1.0
        self.measure = np.zeros(TL.L_SIZE)
        self._last = (0.0, 0.0)
        loads.state[TL.S_CURRENT_ON] = self.factor

    def __call__(self, mbs, t, q, q_t):
        x, v = self.loads.points(q, q_t)
        target = TL.libration_switch(t, x, v, self.loads.mass, self.loads.blocks, self.params, self.state,
                                     self.measure)
        if self.params[TL.C_ENABLED] == 0.0:
            self.factor = 1.0
        elif self.ramp_s > 0.0:
            step = max(t - self.t_prev, 0.0) / self.ramp_s
            self.factor = min(max(target, self.factor - step), self.factor + step)
        else:
            self.factor = target
        self.t_prev = t
        self.sums += (1.0, self.factor)
        self.loads.state[TL.S_CURRENT_ON] = self.factor

    @property
    def enabled(self):
        """The switch runs at every step only when it controls (a limit is set)."""
        return self.params[TL.C_ENABLED] != 0.0

    def measure_points(self, x, v):
        """Libration measure (L_*) of load points x, v (outputs)."""
        out = np.zeros(TL.L_SIZE)
        TL.libration_measure(np.ascontiguousarray(x), np.ascontiguousarray(v), self.loads.mass, out)
        return out

    def duty_since_last(self):
        """Mean current factor over the steps since the previous call (NaN: no step)."""
        steps, on = self.sums
        d_steps, d_on = steps - self._last[0], on - self._last[1]
        self._last = (steps, on)
        return d_on / d_steps if d_steps > 0 else math.nan
