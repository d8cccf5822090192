"""The centre of mass's initial orbit state, shared by every attitude model (attitude.py and
the case-side modules it registers, such as rigid_bar.py, which sit below the registry)."""
from __future__ import annotations

import numpy as np

from . import constants as C
from .kernels.frames import state_from_elements


def orbit_state(case) -> np.ndarray:
    """The centre of mass's initial inertial [r, v] from the case's orbital elements."""
    o = case.orbit
    r, v = state_from_elements(o.semi_major_axis_m, o.eccentricity, o.inclination_rad, o.raan_rad, o.argp_rad,
                               o.ta_rad, C.MU_EARTH_M3_S2)
    return np.concatenate([r, v])
