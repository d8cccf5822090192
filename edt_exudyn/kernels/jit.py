"""The one JIT decorator of the package.

Every kernel is compiled with ``cache=True`` so that the second process start reuses the
machine code from disk (``__pycache__`` next to the module). Set ``EDT_EXUDYN_NOJIT=1`` to run
the kernels as plain Python when debugging.
"""
import os

if os.environ.get("EDT_EXUDYN_NOJIT") == "1":
    def njit(*args, **kwargs):
        if len(args) == 1 and callable(args[0]) and not kwargs:
            return args[0]
        return lambda f: f
else:
    import numba

    def njit(*args, **kwargs):
        kwargs.setdefault("cache", True)
        kwargs.setdefault("fastmath", False)
        kwargs.setdefault("error_model", "numpy")
        if len(args) == 1 and callable(args[0]):
            return numba.njit(**kwargs)(args[0])
        return numba.njit(*args, **kwargs)
