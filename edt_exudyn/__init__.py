"""edt_exudyn: electrodynamic tether simulator.

    >>> import edt_exudyn as edt
    >>> case = edt.load_case("OPE9", {"simulation.duration_days": 0.1})
    >>> result = edt.run_case(case)
    >>> result["a_m"], result.summary["stop_reason"]
    >>> frame = result.to_pandas()          # indexed by UTC time; result.to_xarray() with units
"""
__version__ = "0.1.0"

from .case import load_case, shipped_cases  # noqa: E402
from .errors import CaseError  # noqa: E402
from . import outputs  # noqa: E402
from .simulation import Result, read_run, run_case  # noqa: E402
from .dataframes import read_sweep  # noqa: E402

__all__ = ["load_case", "run_case", "shipped_cases", "Result", "CaseError", "read_run", "read_sweep", "__version__"]
