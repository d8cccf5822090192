"""The one JIT decorator of the package.

Every kernel is compiled with ``cache=True`` so that the second process start reuses the
machine code from disk. numba's cache tracks each file on its own: a kernel that inlines
a function from another file would keep stale code when only that other file changes. So
the cache lives in a directory named after a hash of all kernel sources
(``$EDT_EXUDYN_CACHE/numba/<hash>``, default ``~/.cache/edt_exudyn``): any change to any
kernel recompiles everything once. The registries that choose which kernels are compiled
together (forces.py, attitude.py) are part of the hash. Set ``EDT_EXUDYN_NOJIT=1`` to run the kernels as plain
Python when debugging.
"""
import hashlib
import os
from contextlib import contextmanager
from pathlib import Path


def _cache_dir() -> str:
    h = hashlib.sha1()
    here = Path(__file__).parent
    registries = [here.parents[1] / "engine" / "forces.py", here.parents[1] / "engine" / "attitude.py"]
    for f in sorted(here.glob("*.py")) + registries:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    root = Path(os.environ.get("EDT_EXUDYN_CACHE", Path.home() / ".cache" / "edt_exudyn"))
    return str(root / "numba" / h.hexdigest()[:16])


if os.environ.get("EDT_EXUDYN_NOJIT") == "1":
    numba = None

    def njit(*args, **kwargs):
        if len(args) == 1 and callable(args[0]) and not kwargs:
            return args[0]
        return lambda f: f
else:
    import numba

    numba.config.CACHE_DIR = _cache_dir()

    def njit(*args, **kwargs):
        kwargs.setdefault("cache", True)
        kwargs.setdefault("fastmath", False)
        kwargs.setdefault("error_model", "numpy")
        if len(args) == 1 and callable(args[0]):
            return numba.njit(**kwargs)(args[0])
        return numba.njit(*args, **kwargs)


@contextmanager
def cache_subdir(name: str):
    """Kernels decorated within the block keep their machine code in ``<cache>/<name>``
    (numba reads its CACHE_DIR when a kernel is decorated): for a second instance of the
    same source file (physics/kernels/loops.py), whose cache entries would collide with the first's."""
    if numba is None:
        yield
        return
    base = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = str(Path(base) / name)
    try:
        yield
    finally:
        numba.config.CACHE_DIR = base
