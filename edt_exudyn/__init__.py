"""edt_exudyn: electrodynamic tether simulator.

    >>> import edt_exudyn as edt
    >>> case = edt.load_case("OPE9", {"simulation.duration_days": 0.1})
    >>> result = edt.run_case(case)
    >>> result["a_m"], result.summary["stop_reason"]
    >>> frame = result.to_pandas()          # indexed by UTC time; result.to_xarray() with units
    >>> sweep = edt.sweep("OPE9", vary={"orbit.inclination_deg": [0, 45, 90]}, jobs=2)   # a DataFrame
"""
__version__ = "0.1.0"

from edt_exudyn.engine.case import load_case, shipped_cases # noqa: E402
from edt_exudyn.errors import CaseError # noqa: E402
from edt_exudyn.engine import outputs # noqa: E402
from edt_exudyn.engine.simulation import Result, read_run, run_case # noqa: E402
from edt_exudyn.engine.dataframes import read_sweep # noqa: E402
from edt_exudyn.apps.sweep_plots import plot_sweep # noqa: E402
from edt_exudyn.apps import sweep # noqa: E402  (a callable module: edt.sweep(case, vary=...) is sweep.sweep)

__all__ = ["load_case", "run_case", "shipped_cases", "Result", "CaseError", "read_run", "read_sweep", "sweep",
           "plot_sweep", "__version__"]
