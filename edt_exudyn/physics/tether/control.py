"""The libration control on the flexible tether: its factor evaluated before every step.

The control of every librating model (docs/models.md, "Libration control"; the function is
physics/kernels/oml_laws.libration_control_factor, the laws energy_switch and energy_rate_smooth after the
energy-rate switching of Corsi & Iess, Acta Astronautica 48, 2001, and Williams, J. Guidance,
Control and Dynamics 29, 2006). An uncontrolled EDT is dynamically unstable: the Lorentz torque
pumps the libration (out of plane first on inclined orbits) until the tether tumbles.

- Measure (physics/kernels/tether_loads.libration_measure): the rigid mode of the whole tether, the
  principal axis of the mass distribution and the angular velocity of the best rigid motion about
  the centre of mass, so string and axial vibrations hardly enter it; its libration energy is
  physics/kernels/oml_laws.rigid_mode_energy, as on the rigid bar.
- Power: the libration power of the Lorentz torque per unit torque, over n, for a straight tether
  along the axis carrying the first moment of the last OML solve's current about the centre of mass
  (physics/kernels/tether_loads.current_first_moment: its sign turns when a heavy end mass moves the centre
  of mass past the current's centroid, which the rigid bar's torque has by construction).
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
from edt_exudyn.physics.kernels.oml_layout import LIBRATION_NONE


def amplitude_of_energy_deg(energy):
    """In-plane amplitude (deg) with the same libration energy (90 deg past a tumble's energy)."""
    return np.degrees(np.arcsin(np.sqrt(np.clip(np.asarray(energy) / 1.5, 0.0, 1.0))))


class LibrationSwitch:
    """Pre-step hook: sets ``loads.state[S_CURRENT_ON]`` from the state at every step."""

    def __init__(self, loads, control, ramp_s=0.0):
        """control: (law kind, energy_off, energy_on, power width), current_laws.libration_control."""
        self.loads = loads
        self.ramp_s = ramp_s
        self.params = np.zeros(TL.C_PARAM_SIZE)
        (self.params[TL.C_LAW], self.params[TL.C_ENERGY_OFF], self.params[TL.C_ENERGY_ON],
         self.params[TL.C_POWER_WIDTH]) = control
        if self.enabled:     # the switch's own rate limit replaces the kernel's start ramp
            loads.params[TL.P_RAMP_S] = 0.0
        self.factor = 0.0 if (ramp_s > 0.0 and self.enabled) else 1.0
        self.t_prev = 0.0
        self.sums = np.zeros(2)        # steps, sum of the current factor
        self.state = np.zeros(TL.C_STATE_SIZE)
        self.state[TL.C_ON] = 1.0
        self.measure = np.zeros(TL.L_SIZE)
        self._last = (0.0, 0.0)
        loads.state[TL.S_CURRENT_ON] = self.factor

    def __call__(self, mbs, t, q, q_t):
        x, v = self.loads.points(q, q_t)
        target = TL.libration_switch(t, x, v, self.loads.mass, self.loads.nodes, self.loads.oml_solution,
                                     self.loads.blocks, self.params, self.state, self.measure)
        if not self.enabled:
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
        return self.params[TL.C_LAW] != LIBRATION_NONE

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
