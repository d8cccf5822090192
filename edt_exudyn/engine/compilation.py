"""The first run's compile of the kernels: known before it starts, said while it runs.

numba compiles a kernel on its first call and keeps the machine code on disk
(physics/kernels/jit.py). A run's own signal handling only sets a flag between chunks, so a compile
inside the run could not be stopped with Ctrl-C, and a bare progress bar would sit still
for a minute. So :func:`compile_for_run`, called before the run:

- asks numba's own cache index whether the kernels the run enters are compiled for this
  install (:func:`is_cached`: the index file of the source file at this path, its stamp and
  numba's version, this CPU; a second clone or a wheel install has its own), and returns at
  once when they are;
- otherwise says so on stderr with the elapsed time and an estimate (the last compile
  measured on this machine for that attitude model, else :data:`DEFAULT_ESTIMATE_S`),
  compiles the integration loop in a second process (the loop is most of the compile; physics/kernels/loops.py) while this one
  compiles the environment and electrical kernels on a short copy of the run, then finishes
  that copy with everything loaded from the cache. Ctrl-C ends it at once (exit 130; SIGTERM 143).

:func:`announce_compiles` is the safety net inside the run: any kernel numba does compile
there (a signature nobody foresaw) is named on stderr, never a silent pause.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

DEFAULT_ESTIMATE_S = 60.0     # a cold PER1 compile on an idle 2-core machine (docs/performance.md)
WARMUP_S = 60.0               # the short copy of the run that compiles what the loop calls from Python


def jit_enabled() -> bool:
    from edt_exudyn.physics.kernels import jit
    return jit.numba is not None


def is_cached(dispatcher) -> bool:
    """Whether numba's disk cache holds machine code of ``dispatcher`` (a kernel) that this
    process would load: an index for its source file at this path whose stamp (mtime, size)
    and numba version match, with an entry for this CPU and this function's bytecode."""
    import hashlib
    cache = getattr(dispatcher, "_cache", None)
    index_file = getattr(cache, "_cache_file", None)
    if index_file is None:
        return False
    try:
        index = index_file._load_index()
    except Exception:           # a damaged index: numba would recompile
        return False
    magic = dispatcher.targetctx.codegen().magic_tuple()
    code = hashlib.sha256(dispatcher.py_func.__code__.co_code).hexdigest()
    return any(key[1] == magic and key[2][0] == code for key in index)


LOOP = "integration loop"      # entry_kernels' name of a compiled model's loop (compiled by the helper)


def entry_kernels(case) -> dict:
    """{name: kernel} of the kernels a run of ``case`` calls first (the rest compile inside them)."""
    from edt_exudyn.engine.attitude import ATTITUDES
    from edt_exudyn.engine.propagator import INTEGRATORS
    from edt_exudyn.physics.kernels.loops import loop_kernel
    model = ATTITUDES[case.tether.attitude]
    out = {}
    if model.compiled:
        out[LOOP] = loop_kernel(case.tether.attitude, INTEGRATORS[case.simulation.integrator].loop)
    for name, kernel in model.entry_kernels():
        out[name] = kernel
    if case.needs_environment:
        from edt_exudyn.physics.kernels.forces import sample_environment
        out["forces.sample_environment"] = sample_environment
    return out


def missing_kernels(case) -> list:
    """Names of the run's entry kernels that would compile (empty without JIT)."""
    if not jit_enabled():
        return []
    return [name for name, kernel in entry_kernels(case).items() if not is_cached(kernel)]


# ---------------------------------------------------------------- the estimate

def _timing_file() -> Path:
    from edt_exudyn.physics.kernels import jit
    return Path(jit.numba.config.CACHE_DIR).parent / "compile-seconds.json"   # beside every kernel version


def _timings() -> dict:
    try:
        data = json.loads(_timing_file().read_text())
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def estimate_s(attitude: str) -> tuple:
    """(seconds, where from): the last compile of this attitude model's run measured on this
    machine, else DEFAULT_ESTIMATE_S, measured on an idle 2-core machine."""
    seconds = _timings().get(attitude)
    if isinstance(seconds, (int, float)) and seconds > 0:
        return float(seconds), "the last compile on this machine"
    return DEFAULT_ESTIMATE_S, "an idle 2-core machine"


def _record(attitude: str, seconds: float) -> None:
    data = _timings()
    data[attitude] = round(seconds, 1)
    try:
        _timing_file().parent.mkdir(parents=True, exist_ok=True)
        _timing_file().write_text(json.dumps(data))
    except OSError:
        pass


# ---------------------------------------------------------------- what the user sees

@contextmanager
def elapsed_line(label: str, estimate: tuple, stream=None, write=None):
    """``label: 12 s (about 60 s: an idle 2-core machine)`` on stderr (``estimate``: (seconds,
    where from)), rewritten every second while the
    block runs; one line per 15 s through ``write`` (e.g. a progress bar's) or when stderr is
    not a terminal (CI logs)."""
    stream = sys.stderr if stream is None else stream
    tty = write is None and getattr(stream, "isatty", lambda: False)()
    done = threading.Event()
    t0 = time.perf_counter()

    def show(final=False):
        s = time.perf_counter() - t0
        text = f"{label}: {s:.0f} s" + ("" if final else f" (about {estimate[0]:.0f} s: {estimate[1]})")
        if write is not None:
            write(text)
            return
        if tty:
            stream.write("\r" + text.ljust(72) + ("\n" if final else ""))
        else:
            stream.write(text + "\n")
        stream.flush()

    def tick():
        period = 1.0 if tty else 15.0
        while not done.wait(period):
            show()

    thread = threading.Thread(target=tick, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()
        show(final=True)


def compile_for_run(case, stream=None, write=None) -> float:
    """Compile (or find compiled) every kernel a run of ``case`` needs, before the run starts;
    returns the seconds spent compiling (0 when all was in the cache). Messages go to
    ``stream`` (stderr), or through ``write`` (a progress bar's). Raises KeyboardInterrupt (the
    signal's name: "SIGINT", "SIGTERM") at once on a signal, with the helper process ended."""
    missing = missing_kernels(case)
    if not missing:
        return 0.0
    stream = sys.stderr if stream is None else stream
    estimate = estimate_s(case.tether.attitude)
    from edt_exudyn.engine.attitude import ATTITUDES
    solver = case.simulation.integrator if ATTITUDES[case.tether.attitude].compiled else case.simulation.flex_solver
    text = (f"compiling the kernels of this run ({case.tether.attitude} attitude, {solver}): "
            "the first run after an install or an update does this once; Ctrl-C stops")
    if write is not None:
        write(text)
    else:
        print(text, file=stream, flush=True)
    from edt_exudyn.interrupt import abandonable, stop_requests
    t0 = time.perf_counter()
    helper = None
    with elapsed_line("compiling", estimate, stream, write):
        # nothing here is kept: a signal raises KeyboardInterrupt (its name) at once wherever it lands, the
        # short run's too (run_driver.drive drops it), and whatever fails after one (an exudyn error from
        # the user function it hit) is that signal's
        with stop_requests() as request, abandonable():
            try:
                if LOOP in missing and (os.cpu_count() or 1) > 1:
                    helper = _start_loop_compile(case)
                from edt_exudyn.engine.simulation import run_case
                short = _short_copy(case)
                if helper is not None:
                    _record_start_row(short)    # environment, electrical and output kernels, beside the helper
                    _wait(helper)
                    helper = None
                run_case(short)                 # the rest, with the loop loaded from the cache
                if request:                     # its KeyboardInterrupt swallowed where it landed
                    raise KeyboardInterrupt(request.signal_name)
            except Exception:
                if request:
                    raise KeyboardInterrupt(request.signal_name) from None
                raise
            finally:
                if helper is not None and helper.poll() is None:
                    helper.kill()
                    helper.wait()
    seconds = time.perf_counter() - t0
    _record(case.tether.attitude, seconds)
    return seconds


def _record_start_row(case):
    """Compile what a run calls outside its integration loop: the blocks (environment tables,
    the OML fast path) and the recorder's columns of the start row."""
    import numpy as np
    from edt_exudyn.engine.context import build_context
    from edt_exudyn.engine.recorder import record
    from edt_exudyn.engine.status import Trajectory
    ctx = build_context(case)
    from edt_exudyn.engine.attitude import integrated_state
    y0 = integrated_state(case)
    record(ctx, Trajectory(np.zeros(1), y0[None, :], 0, "", 0, 0.0, {}))


def _short_copy(case):
    from edt_exudyn.engine.case import load_case
    days = min(case.simulation.duration_s, WARMUP_S) / 86400.0
    return load_case(case.path, list(case.overrides) + [f"simulation.duration_days={days!r}"])


def _start_loop_compile(case):
    """A process that compiles the run's integration loop into the cache (python -m
    edt_exudyn.engine.compilation); None where it cannot start (the loop then compiles here)."""
    spec = json.dumps({"case": str(case.path), "overrides": list(case.overrides)})
    try:
        return subprocess.Popen([sys.executable, "-m", "edt_exudyn.engine.compilation", spec],
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    except OSError:
        return None


def _wait(helper):
    _, err = helper.communicate()
    if helper.returncode != 0:
        # not fatal: whatever is not in the cache compiles in this process
        tail = err.decode(errors="replace").strip().splitlines()[-1:] if err else []
        print(f"(the compile helper process failed: {' '.join(tail) or helper.returncode}; compiling here)",
              file=sys.stderr)


def compile_loop(case_path: str, overrides) -> None:
    """Compile the integration loop of a case without running it (the helper process)."""
    import numpy as np
    from edt_exudyn.engine.attitude import ATTITUDES
    from edt_exudyn.engine.case import load_case
    from edt_exudyn.physics.kernels.layout import N_BLOCKS
    from edt_exudyn.engine.propagator import INTEGRATORS
    case = load_case(case_path, overrides)
    model = ATTITUDES[case.tether.attitude]
    # the loop's signature does not depend on the blocks' content: a tuple of 1-D float64 arrays
    blocks = tuple(np.zeros(1) for _ in range(N_BLOCKS))
    y0 = np.zeros(model.state_size)
    method = INTEGRATORS[case.simulation.integrator](0.0, y0, blocks, case.simulation, attitude=case.tether.attitude)
    method.compile_loop()


@contextmanager
def announce_compiles(write=None):
    """Within the block, every kernel numba compiles (a cache miss) is named through
    ``write`` (default: a line on stderr) when its compile starts."""
    if not jit_enabled():
        yield
        return
    from numba.core import event
    write = write or (lambda text: print(text, file=sys.stderr, flush=True))
    depth = [0]

    class Listener(event.Listener):
        def on_start(self, ev):
            if depth[0] == 0:
                f = ev.data["dispatcher"].py_func
                write(f"compiling {f.__module__.rsplit('.', 1)[-1]}.{f.__name__} (not in the kernel cache) ...")
            depth[0] += 1

        def on_end(self, ev):
            depth[0] -= 1

    with event.install_listener("numba:compile", Listener()):
        yield


if __name__ == "__main__":
    spec = json.loads(sys.argv[1])
    compile_loop(spec["case"], spec["overrides"])
