"""The flexible tether as a run mode, in one import: the names of its modules.

- kernels/tether_loads.py: the compiled load path (gravity beyond the central term, segment-wise
  Lorentz force, drag, lateral damping) and the per-step kernels (libration
  measure and switch, gravity-gradient torque); the chain's tension-only set is tether/tension.py;
- tether/model.py: case -> model, loads and the built exudyn system;
- tether/driver.py: ``run_flexible``, the run with the libration switch (tether/control.py);
- tether/columns.py: the output columns.
"""
from ..kernels.tether_loads import (D_EREF, D_FX, D_FY, D_FZ, D_IAV, D_IAV_A, D_IC, D_LSTAR,  # noqa: F401
                                    D_NREF, D_PHI0, D_SIZE, D_STATUS, P_SIZE, S_CURRENT_ON, S_PHI0,
                                    segment_electrics, tether_loads)
from .columns import ELECTRICAL_COLUMNS, FLEX_COLUMNS, flexible_columns  # noqa: F401
from .control import LibrationSwitch  # noqa: F401
from .driver import FlexibleTrajectory, run_flexible  # noqa: F401
from .model import OML_RTOL, FlexibleLoads, build_case_system, tether_model  # noqa: F401
