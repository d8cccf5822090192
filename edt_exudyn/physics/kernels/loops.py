"""The compiled integration loops of one attitude model, compiled only when a run needs them.

The loop sources (integrators.py, rk45.py, radau.py) call ``rhs.derivative``, which
dispatches at run time over every compiled attitude model, so compiling one loop compiled
all of them: on a cold cache the rigid bar and the spinning model were 13 s of the 63 s a
PER1 (point-mass) run spent compiling. A run integrates one model with one integrator.

:func:`loops_for` loads the same loop sources again as the modules of a package of that
model's own, ``edt_exudyn.physics.kernels._loops_<model>``, whose ``rhs`` is the model's
``derivative`` and stop event alone; their other imports (frames, layout, ...) are the
package's shared kernel modules. numba keys its disk cache by source file and function,
not by the globals a kernel freezes at compile time, so each model's loops keep their
machine code in a cache directory of their own (physics/kernels/jit.py ``cache_subdir``): sharing
one would load another model's code. Each loop (dop853, rk4, rk45, radau) still compiles
on its first call only.

``kernels.integrators``, ``rk45`` and ``radau`` imported as themselves remain the generic
loops over every model (tests call them through the generic dispatch).
"""
from __future__ import annotations

import functools
import importlib
import importlib.util
import sys
import types
from pathlib import Path

from edt_exudyn.physics.kernels.jit import cache_subdir, njit

LOOP_MODULES = ("integrators", "rk45", "radau")     # in import order: rk45 imports integrators, radau both
_HERE = Path(__file__).parent


@njit(inline="always")
def never_stops(y, blocks):
    """The stop event of a model that has none."""
    return False


@functools.lru_cache(maxsize=None)
def loops_for(attitude: str) -> types.SimpleNamespace:
    """``integrators``, ``rk45`` and ``radau`` of the compiled attitude model ``attitude``
    (a name in attitude.ATTITUDES), each a module whose loops integrate that model only.

    The model's kernels are read from the generated dispatch (physics/kernels/_generated_attitudes.py,
    which forces.compose checks against the registry), the compiled side's copy of the registry."""
    from edt_exudyn.physics.kernels import _generated_attitudes as GA

    if attitude not in GA.COMPILED_NAMES:
        raise ValueError(f"attitude model {attitude!r} is not compiled: it has no integration loops")
    index = GA.COMPILED_NAMES.index(attitude)
    derivative, event = GA.DERIVATIVES[index], GA.EVENTS[index]
    package = f"{__package__}._loops_{attitude}"
    pkg = types.ModuleType(package, f"the integration loops of the {attitude!r} attitude model (physics/kernels/loops.py)")
    pkg.__path__ = []
    sys.modules[package] = pkg
    rhs = types.ModuleType(f"{package}.rhs", f"the right-hand side of the {attitude!r} model alone")
    rhs.derivative = derivative
    rhs.stop_event = event if event is not None else never_stops
    sys.modules[rhs.__name__] = rhs
    for source in sorted(_HERE.glob("*.py")):
        name = source.stem
        if name not in LOOP_MODULES and name not in ("rhs", "__init__"):
            sys.modules[f"{package}.{name}"] = importlib.import_module(f"{__package__}.{name}")
    out = {}
    with cache_subdir(f"loops_{attitude}"):
        for name in LOOP_MODULES:
            spec = importlib.util.spec_from_file_location(f"{package}.{name}", _HERE / f"{name}.py")
            module = importlib.util.module_from_spec(spec)
            sys.modules[spec.name] = module
            spec.loader.exec_module(module)
            out[name] = module
    return types.SimpleNamespace(**out)


def loop_kernel(attitude: str, qualified_name: str):
    """The loop ``module.function`` (e.g. ``"integrators.dop853"``) of the model ``attitude``."""
    module, function = qualified_name.split(".")
    return getattr(getattr(loops_for(attitude), module), function)
